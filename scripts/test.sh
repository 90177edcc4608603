#!/usr/bin/env bash
# The whole test suite: set up (idempotent), then the house's rules (ARCHITECTURE.md's layers
# against cargo metadata, file sizes and lengths), format check, clippy with warnings denied,
# and every test of the workspace, all in the one dev profile that the binary uses.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh"
cd "$root"
python3 scripts/check_house.py
python3 scripts/check_house.py --self-test
cargo fmt --all --check
cargo clippy --workspace --all-targets --quiet -- -D warnings
cargo test --workspace --quiet
