#!/usr/bin/env bash
# The desk workflow measured on the target domain as the stand-in desk (README, "A training
# domain from your desk"): one target snapshot calibrated from clicks 0.5 px off, three training
# domains made from it (calibrated camera and estimated colours; the camera only; the colours
# only), each with the base's cube and with the cube as measured, `pfp adapt` of the shipped
# PFP to each (the two calibrated measured-cube ones twice, with two seeds), and each adapted
# model and the shipped one evaluated on the true target domain (600 episodes, seeds 0..599,
# native int8 engine).
# Resumable: adapt skips its finished steps, and an evaluation with its JSON is not rerun.
# Usage: scripts/measure_desk.sh OUT_DIR [PFP_BINARY]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:?usage: scripts/measure_desk.sh OUT_DIR [PFP_BINARY]}
pfp=${2:-$root/target/debug/pfp}
mkdir -p "$out"
cd "$out"
export PFP_ROOT=$root
[ -f snap.png ] || "$pfp" render --domain target --seed 5 --size 480 --nominal --out snap.png \
  --pairs clicks.toml --click-noise-px 0.5
[ -f camera.toml ] || "$pfp" camera-calibrate --pairs clicks.toml --out camera.toml
from_camera() { "$pfp" domain from-camera --pose camera.toml --snapshot snap.png --base train "$@"; }
[ -f full.toml ] || from_camera --out full.toml --masks masks.png
[ -f nocolour.toml ] || from_camera --out nocolour.toml --keep-base-colours
[ -f nocamera.toml ] || from_camera --out nocamera.toml --keep-base-camera
# The same three with the cube as a ruler and a scale would give it: the target domain's cubes
# are 34–36 mm and 80–100 g, so 35 mm and 90 g.
cube=(--cube-edge-mm 35 --cube-mass-g 90)
[ -f full_cube.toml ] || from_camera --out full_cube.toml "${cube[@]}"
[ -f nocolour_cube.toml ] || from_camera --out nocolour_cube.toml --keep-base-colours "${cube[@]}"
[ -f nocamera_cube.toml ] || from_camera --out nocamera_cube.toml --keep-base-camera "${cube[@]}"
domains=(full nocolour nocamera full_cube nocolour_cube nocamera_cube)
for d in "${domains[@]}"; do
  "$pfp" adapt --domain "$d.toml" --out "adapt_$d"
done
evaluate() {
  [ -f "eval_$1.json" ] || "$pfp" eval --policy "native:$2" --domain target --episodes 600 \
    --seed 0 --json "eval_$1.json"
}
evaluate unadapted "$root/assets/models/pfp_int8.onnx"
for d in "${domains[@]}"; do
  evaluate "$d" "adapt_$d/model_int8.onnx"
done
# Second adaptations (other demonstrations and DAgger rollouts) of the two measured-cube domains
# with the calibrated camera, and the full workflow's model on train.
for d in full_cube nocolour_cube; do
  "$pfp" adapt --domain "$d.toml" --out "adapt_${d}_b" --seed 8100000
  evaluate "${d}_b" "adapt_${d}_b/model_int8.onnx"
done
[ -f eval_full_cube_train.json ] || "$pfp" eval --policy native:adapt_full_cube/model_int8.onnx \
  --domain train --episodes 600 --seed 0 --json eval_full_cube_train.json
