#!/usr/bin/env bash
# Reproduces the shipped models in assets/models/ from this repository alone: oracle
# demonstrations, three training stages, one round of filtered DAgger (measured), export,
# 8-bit quantization and the 600-episode evaluations quoted in assets/models/model_card.json.
# About two and a half hours on a 2-core machine; every step resumes if interrupted (rerun the script).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
PFP=target/debug/pfp
W=out/models
mkdir -p "$W"

"$PFP" collect --domain train --episodes 1000 --seed 1000000 --action-noise 0.5 --out "$W/data/demo"
# Stage 1: about 4 epochs with the default (light) augmentation. The shipped stage 1 ran
# 4592 steps (3.98 epochs) of a 10-epoch schedule with an earlier augmentation sampler, so
# this reproduces the recipe, not bit-identical weights (see the model card).
"$PFP" train --data "$W/data/demo" --out "$W/stage1" --epochs 4 --seed 0
# Stage 2: 5 epochs from those weights with camera-like and colour augmentation.
AUG=(--shift-px 3 --zoom 0.08 --color-jitter 0.25 --hue-mix 0.2)
"$PFP" train --data "$W/data/demo" --out "$W/pfp" --init "$W/stage1/model.safetensors" \
  --epochs 5 --lr 2e-4 --seed 1 "${AUG[@]}"
# One round of filtered DAgger on the train domain (measured, not shipped: see the card).
"$PFP" dagger --data "$W/data/demo" --model "$W/pfp/model.safetensors" --out "$W/dagger" \
  --rounds 1 --episodes 200 --epochs 2 --seed 5000000 "${AUG[@]}"
# Stage 3, the shipped model: 2 epochs from stage 2 with strong augmentation.
"$PFP" train --data "$W/data/demo" --out "$W/strongaug" --init "$W/pfp/model.safetensors" \
  --epochs 2 --lr 1.5e-4 --seed 2 --shift-px 6 --zoom 0.15 --color-jitter 0.4 --hue-mix 0.4

for m in pfp dagger strongaug; do
  "$PFP" export --model "$W/$m/model.safetensors" --out "$W/${m}_fp32.onnx"
  "$PFP" quantize --model "$W/${m}_fp32.onnx" --bits 8 --out "$W/${m}_int8.onnx"
  for prec in fp32 int8; do
    for domain in train target; do
      "$PFP" eval --policy "$W/${m}_${prec}.onnx" --domain "$domain" --episodes 600 --seed 0 \
        --json "$W/eval_${m}_${prec}_${domain}.json"
    done
  done
done
cp "$W/strongaug_fp32.onnx" assets/models/pfp_fp32.onnx
cp "$W/strongaug_int8.onnx" assets/models/pfp_int8.onnx
echo "models in assets/models; evaluation summaries in $W/eval_*.json"
