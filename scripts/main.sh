#!/usr/bin/env bash
# The main job: set up (idempotent), then headless benchmark runs on both domains, printing the
# success rates: the privileged oracle, the blind probe (the oracle's script on the nominal
# positions, which must fail), then the shipped int8 PFP (200 episodes each here; the model
# card's figures use 600), and the overview images of the first episode.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh"
pfp="$root/target/debug/pfp"
mkdir -p "$root/out"
for domain in train target; do
  "$pfp" eval --policy oracle --domain "$domain" --episodes 200 --seed 0 --json "$root/out/eval-oracle-$domain.json"
  "$pfp" eval --policy nominal --domain "$domain" --episodes 200 --seed 0 --json "$root/out/eval-nominal-$domain.json"
  # On ONNX Runtime, the engine the README's PFP figures come from, on any CPU (`auto` would
  # pick the native int8 engine where it is faster, whose episodes differ slightly).
  "$pfp" eval --policy "$root/assets/models/pfp_int8.onnx" --engine ort --domain "$domain" \
    --episodes 200 --seed 0 --json "$root/out/eval-pfp-int8-$domain.json"
  "$pfp" render --domain "$domain" --seed 0 --size 480 --out "$root/out/overview-$domain.png"
done
