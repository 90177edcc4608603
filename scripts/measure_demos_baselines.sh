#!/usr/bin/env bash
# The two baselines of the demonstrations table (app/README.md, "Training on recorded sets"),
# on the demonstrations that scripts/measure_demos.sh recorded in OUT_DIR:
# - ACT trained from scratch on the 50 demonstrations, LeRobot's way: its chunking (the small
#   size's chunks of 20), a constant 1e-4, batch 8, KL weight 10, and temporal ensembling
#   (0.01) at evaluation;
# - Concat (image and proprioception features straight to the action, no state head), trained
#   in the simulator with the study's recipe for its Concat row (1000 oracle episodes of
#   `train`, three stages), then fine-tuned end to end on the 20 demonstrations.
# Each model is evaluated on `real` (600 episodes, seeds 0..599) as the table's other rows.
# Resumable: training resumes from its output folder, and a finished step is not run again.
# Usage: scripts/measure_demos_baselines.sh OUT_DIR [PFP_BINARY]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:?usage: scripts/measure_demos_baselines.sh OUT_DIR [PFP_BINARY]}
pfp=${2:-$root/target/debug/pfp}
cd "$out"
export PFP_ROOT=$root
[ -f demos50.done ] || { echo "run scripts/measure_demos.sh $out first" >&2; exit 2; }

# ACT from scratch on 50 demonstrations.
if [ ! -f eval_act50.json ]; then
  "$pfp" train --arch act --data demos50 --out act50 --steps 8000 --seed 0
  "$pfp" eval --policy act50 --domain real --episodes 600 --seed 0 --json eval_act50.json \
    --act-temporal-ensemble 0.01 --act-engine onnx
fi

# Concat: the study's recipe in the simulator (its row concat_s0: the same data, stages and
# seeds), then end to end on 20 demonstrations.
[ -f concat_sim/data.done ] || {
  "$pfp" collect --domain train --episodes 1000 --seed 1000000 --action-noise 0.5 \
    --out concat_sim/data
  touch concat_sim/data.done
}
stage() { # NAME EPOCHS LR SEED [flags]
  [ -f "concat_sim/$1/train_report.json" ] || "$pfp" train --data concat_sim/data \
    --out "concat_sim/$1" --epochs "$2" --lr "$3" --seed "$4" --arch concat --lambda-priv 1 "${@:5}"
}
stage stage1 3 3e-4 0
stage stage2 3 2e-4 1 --init concat_sim/stage1/model.safetensors --shift-px 3 --zoom 0.08 \
  --color-jitter 0.25 --hue-mix 0.2
stage stage3 2 1.5e-4 2 --init concat_sim/stage2/model.safetensors --shift-px 6 --zoom 0.15 \
  --color-jitter 0.4 --hue-mix 0.4
if [ ! -f eval_concat20.json ]; then
  [ -f concat20/train_report.json ] || "$pfp" train --data demos20 --out concat20 --epochs 10 \
    --lr 1e-4 --warmup-steps 50 --seed 0 --arch concat --init concat_sim/stage3/model.safetensors \
    --shift-px 6 --zoom 0.15 --color-jitter 0.4 --hue-mix 0.4
  "$pfp" export --model concat20/model.safetensors --out concat20/model_fp32.onnx
  "$pfp" quantize --model concat20/model_fp32.onnx --bits 8 --out concat20/model_int8.onnx
  "$pfp" eval --policy native:concat20/model_int8.onnx --domain real --episodes 600 --seed 0 \
    --json eval_concat20.json
fi
