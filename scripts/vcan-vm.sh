#!/usr/bin/env bash
# vcan-vm.sh BINARY [ARGS...]
#
# Runs a statically linked test binary as root inside a throw-away Linux VM
# that has the vcan and can-raw modules and a vcan0 interface (MTU 72, CAN
# FD), and exits with the binary's exit status. The kernel here has no vcan
# module, so the VM boots Debian's generic kernel under qemu (TCG emulation:
# this kind of machine's /dev/kvm cannot boot a stock kernel).
#
# It installs what it needs on first use: qemu-system-x86, busybox-static,
# kmod and cpio from Debian, and the generic kernel's image and CAN modules
# (downloaded with apt-get download, unpacked into target/vcan-kernel).
# Adapted from ../shared/tools/vcan-vm/run-vcan-test.sh.
#
# Knobs: VM_TIMEOUT (seconds, default 240), ACCEL (tcg|kvm, default tcg
# unless the CPU shows vmx/svm), VCAN_IFACES (default vcan0), VCAN_MTU (72),
# VM_SMP (virtual CPUs, default 2), EXTRA_BINS (more static binaries to put
# on the guest's PATH, space-separated).
set -euo pipefail
export PATH="$PATH:/usr/local/sbin:/usr/sbin:/sbin"

[ $# -ge 1 ] || { echo "usage: $0 BINARY [ARGS...]" >&2; exit 2; }
BIN=$(readlink -f "$1"); shift
ROOT=$(cd "$(dirname "$0")/.." && pwd)
fail() { echo "vcan-vm: $*" >&2; exit 1; }

need=()
for pair in qemu-system-x86_64:qemu-system-x86 busybox:busybox-static modprobe:kmod cpio:cpio; do
  command -v "${pair%%:*}" >/dev/null 2>&1 || [ -x "/bin/${pair%%:*}" ] || need+=("${pair##*:}")
done
if [ ${#need[@]} -gt 0 ]; then
  echo "vcan-vm: installing ${need[*]}" >&2
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}") >/dev/null \
    || fail "could not install ${need[*]} (apt-get failed)"
fi
BUSYBOX=$(command -v busybox || echo /bin/busybox)

KROOT=$ROOT/target/vcan-kernel
if [ -z "$(find "$KROOT/lib/modules" -name 'vcan.ko*' -print -quit 2>/dev/null)" ]; then
  mkdir -p "$KROOT"
  pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
  if [ -z "$pkg" ]; then apt-get update -qq >/dev/null 2>&1 || true
    pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/{print $2; exit}'); fi
  [ -n "$pkg" ] || fail "cannot resolve Debian's generic kernel package (apt-cache depends linux-image-amd64)"
  echo "vcan-vm: fetching $pkg" >&2
  (cd "$KROOT" && apt-get download -qq "$pkg" >/dev/null 2>&1) || fail "apt-get download $pkg failed"
  deb=$(ls "$KROOT"/linux-image-*.deb | head -n1)
  dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$KROOT" --wildcards \
    './boot/vmlinuz-*' './lib/modules/*/kernel/net/can/*' './lib/modules/*/kernel/drivers/net/can/*' \
    './lib/modules/*/modules.builtin*' './lib/modules/*/modules.order' 2>/dev/null \
    || dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$KROOT" --wildcards \
    'boot/vmlinuz-*' 'lib/modules/*/kernel/net/can/*' 'lib/modules/*/kernel/drivers/net/can/*' \
    'lib/modules/*/modules.builtin*' 'lib/modules/*/modules.order' \
    || fail "could not unpack $deb"
  rm -f "$deb"
fi
KVER=$(ls -1 "$KROOT/lib/modules" | sort -V | tail -n1)
KERNEL=$(ls "$KROOT"/boot/vmlinuz-"$KVER" 2>/dev/null) || fail "no kernel image for $KVER in $KROOT"
depmod -b "$KROOT" "$KVER" || fail "depmod failed"

ACCEL=${ACCEL:-$(grep -Eq 'vmx|svm' /proc/cpuinfo && [ -w /dev/kvm ] && echo kvm || echo tcg)}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/vcanvm.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
R=$WORK/root
mkdir -p "$R"/{bin,sbin,usr/bin,usr/sbin,proc,sys,dev,tmp,run,mods}
cp "$BUSYBOX" "$R/bin/busybox"
cp "$BIN" "$R/test"
for extra in ${EXTRA_BINS:-}; do
  [ -x "$extra" ] || fail "extra binary $extra is missing"
  cp "$extra" "$R/bin/$(basename "$extra")"
done
: > "$R/mods/order"
for m in vcan can-raw; do
  modprobe -d "$KROOT" -S "$KVER" --show-depends "$m" | awk '$1=="insmod"{print $2}'
done | awk '!seen[$0]++' | while read -r ko; do
  base=$(basename "$ko"); base=${base%.xz}; base=${base%.zst}; base=${base%.gz}
  case "$ko" in
    *.xz) xz -dc "$ko" > "$R/mods/$base" ;;
    *.zst) zstd -qdc "$ko" > "$R/mods/$base" ;;
    *.gz) gzip -dc "$ko" > "$R/mods/$base" ;;
    *) cp "$ko" "$R/mods/$base" ;;
  esac
  echo "$base" >> "$R/mods/order"
done
{
  printf 'set --'
  for a in "$@"; do printf " '%s'" "$(printf %s "$a" | sed "s/'/'\\\\''/g")"; done
  echo
  printf "VCAN_IFACES='%s'\nVCAN_MTU='%s'\n" "${VCAN_IFACES:-vcan0}" "${VCAN_MTU:-72}"
} > "$R/test.env"
cat > "$R/init" <<'INIT'
#!/bin/busybox sh
/bin/busybox echo "@@VM-BOOTED@@"
/bin/busybox --install -s
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
for m in $(cat /mods/order); do insmod /mods/$m || echo "vm: insmod $m failed"; done
ip link set lo up
. /test.env
for i in $VCAN_IFACES; do
  ip link add dev "$i" type vcan && ip link set "$i" mtu "$VCAN_MTU" && ip link set "$i" up || echo "vm: could not create $i"
done
export PATH=/bin:/sbin:/usr/bin:/usr/sbin HOME=/tmp RUST_BACKTRACE=1
cd /tmp
/test "$@"
echo "@@VM-TEST-EXIT=$?@@"
poweroff -f
INIT
chmod +x "$R/init"
(cd "$R" && find . | cpio -o -H newc --quiet | gzip -1) > "$WORK/initrd.gz"

accel=(-accel tcg)
[ "$ACCEL" = kvm ] && accel=(-accel kvm -cpu qemu64)
set +e
timeout "${VM_TIMEOUT:-240}" qemu-system-x86_64 "${accel[@]}" -m 256M -smp "${VM_SMP:-2}" \
  -nodefaults -no-user-config -display none -no-reboot -serial stdio \
  -kernel "$KERNEL" -initrd "$WORK/initrd.gz" \
  -append "console=ttyS0 quiet loglevel=3 panic=-1 oops=panic" </dev/null 2>&1 | tr -d '\r' | tee "$WORK/log"
set -e
grep -q '@@VM-BOOTED@@' "$WORK/log" || fail "the VM did not boot (qemu-system-x86_64 with $ACCEL); see the output above"
rc=$(sed -n 's/.*@@VM-TEST-EXIT=\([0-9]*\)@@.*/\1/p' "$WORK/log" | tail -n1)
[ -n "$rc" ] || fail "the VM ended without the test's exit code (crash or VM_TIMEOUT)"
exit "$rc"
