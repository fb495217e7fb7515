# Sourced by the Cortex-M4F scripts (mcu-qemu.sh, mcu-profile.sh): installs
# what running the firmware under QEMU needs, qemu-system-arm (apt-get) and
# the thumbv7em-none-eabihf target (rustup), on first use. The caller defines
# `fail MESSAGE`.
ensure_mcu_tools() {
  if ! command -v qemu-system-arm >/dev/null 2>&1; then
    command -v apt-get >/dev/null 2>&1 || fail "qemu-system-arm is missing and apt-get is not available"
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq qemu-system-arm) >/dev/null \
      || fail "could not install qemu-system-arm (apt-get failed)"
  fi
  if ! grep -qx thumbv7em-none-eabihf <<<"$(rustup target list --installed)"; then
    rustup target add thumbv7em-none-eabihf
  fi
}
