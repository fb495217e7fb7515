#!/usr/bin/env bash
# The C library from C and C++: builds libmpcore (static and dynamic), then
# compiles examples/golden.c with cc against each and checks that it
# reproduces firmware-core's golden command hash, and compiles and runs the
# C++ control-loop example the README quotes.
set -euo pipefail
cd "$(dirname "$0")/.."

ffi=firmware-core/ffi
out=target/ffi-check
mkdir -p "$out"
cargo build --quiet -p core-ffi
lib=target/debug
# What the Rust standard library needs from the system when linked statically
# (`cargo rustc -p core-ffi --lib --crate-type staticlib -- --print native-static-libs`).
native="-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc"
# No contraction into fused multiply-adds: the program's own float arithmetic
# (the benchmark's perturbations) must round as the Rust fixtures do.
cflags="-std=c99 -Wall -Wextra -Werror -pedantic -ffp-contract=off -I$ffi/include"

cc $cflags "$ffi/examples/golden.c" "$lib/libmpcore.a" $native -o "$out/golden-static"
cc $cflags "$ffi/examples/golden.c" -L"$lib" -lmpcore -lm -o "$out/golden-dynamic"
c++ -std=c++17 -Wall -Wextra -Werror -I"$ffi/include" "$ffi/examples/control_loop.cpp" \
  "$lib/libmpcore.a" $native -o "$out/control-loop"

golden=$(tr -d '[:space:]' < firmware-core/tests/golden-hash.txt)
image="$ffi/tests/benchmark-policy.bin"
static_hash=$("$out/golden-static" "$image")
dynamic_hash=$(LD_LIBRARY_PATH="$lib" "$out/golden-dynamic" "$image")
for pair in "static:$static_hash" "dynamic:$dynamic_hash"; do
  if [[ "${pair#*:}" != "$golden" ]]; then
    echo "C program linked ${pair%%:*}ally: hash ${pair#*:}, golden $golden" >&2
    exit 1
  fi
done
echo "C program, static and dynamic library: golden hash $golden"
"$out/control-loop" "$image"
