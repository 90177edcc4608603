#!/usr/bin/env bash
# Builds pfp-net for aarch64 and runs its int8 unit tests under qemu-user, so that the NEON
# dot-product int8 kernel is checked against the portable loop on a CPU that has it (qemu's
# `max` CPU) and on one that lacks it (Cortex-A53, which must fall back).
#
# Needs (not part of the set-up or CI): `rustup target add aarch64-unknown-linux-gnu`, and
# the Debian packages gcc-aarch64-linux-gnu and qemu-user.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
target=aarch64-unknown-linux-gnu
sysroot=/usr/aarch64-linux-gnu
for tool in aarch64-linux-gnu-gcc qemu-aarch64; do
  command -v "$tool" >/dev/null || { echo "check_aarch64: $tool is missing (see the header)" >&2; exit 1; }
done
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target/cross}"
cd "$root"
cargo test -p pfp-net --lib --target "$target" --no-run
bin=$(cargo test -p pfp-net --lib --target "$target" --no-run --message-format=json 2>/dev/null \
  | python3 -c 'import json,sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("profile", {}).get("test") and m.get("executable"):
        print(m["executable"])' | tail -1)
for cpu in max cortex-a53; do
  echo "== qemu-aarch64 -cpu $cpu"
  out=$(qemu-aarch64 -cpu "$cpu" -L "$sysroot" "$bin" qgemm int8 --nocapture 2>&1)
  echo "$out"
  grep -q "test result: ok" <<<"$out"
  if [ "$cpu" = max ]; then grep -q NeonDot <<<"$out"; else ! grep -q NeonDot <<<"$out"; fi
done
echo "check_aarch64: the NEON dot-product kernel matched the portable loop, and a CPU without it fell back"
