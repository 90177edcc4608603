#!/usr/bin/env bash
# The whole test suite: set up (idempotent), then format check, clippy with warnings denied, and
# every test of the workspace, all in the one dev profile that the binary uses.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh"
cd "$root"
cargo fmt --all --check
cargo clippy --workspace --all-targets --quiet -- -D warnings
cargo test --workspace --quiet
