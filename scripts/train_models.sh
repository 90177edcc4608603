#!/usr/bin/env bash
# Reproduces the shipped models in assets/models/ on the hardened benchmark from this
# repository alone: oracle demonstrations, three training stages, export, 8-bit quantization,
# the 600-episode evaluations quoted in assets/models/model_card.json, the learned-blind
# control, two rounds of filtered DAgger on stage 3 and a third round on top (the shipped pair).
# Every step resumes or is skipped when its output exists: rerun the script after an
# interruption. Evaluation seeds (0-599) are disjoint from collection (1 000 000+) and DAgger
# (5 000 000+, 7 000 000+) seeds. About 2 h on a 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
[ "${SKIP_SETUP:-0}" = 1 ] || ./scripts/setup.sh
PFP=${PFP:-target/debug/pfp}
W=${W:-out/models}
mkdir -p "$W"

step() { printf '[train_models %s] %s\n' "$(date +%H:%M:%S)" "$*"; }

# ONNX export and 8-bit quantization of a run's final model.
ship() {
  local m=$1
  [ -f "$W/${m}_fp32.onnx" ] || "$PFP" export --model "$W/$m/model.safetensors" --out "$W/${m}_fp32.onnx"
  [ -f "$W/${m}_int8.onnx" ] || "$PFP" quantize --model "$W/${m}_fp32.onnx" --bits 8 --out "$W/${m}_int8.onnx"
}

# pfp eval of one file on one domain, once.
evaluate() {
  local file=$1 name=$2 domain=$3 episodes=$4
  local json="$W/eval_${name}_${domain}.json"
  [ -f "$json" ] || "$PFP" eval --policy "$file" --domain "$domain" --episodes "$episodes" --seed 0 --json "$json"
}

step "collect"
"$PFP" collect --domain train --episodes 1000 --seed 1000000 --action-noise 0.5 --out "$W/data/demo"

step "stage 1: from scratch, light augmentation"
"$PFP" train --data "$W/data/demo" --out "$W/stage1" --epochs 3 --seed 0
step "stage 2: camera-like and colour augmentation"
AUG=(--shift-px 3 --zoom 0.08 --color-jitter 0.25 --hue-mix 0.2)
"$PFP" train --data "$W/data/demo" --out "$W/stage2" --init "$W/stage1/model.safetensors" \
  --epochs 3 --lr 2e-4 --seed 1 "${AUG[@]}"
step "stage 3: strong augmentation"
STRONG=(--shift-px 6 --zoom 0.15 --color-jitter 0.4 --hue-mix 0.4)
"$PFP" train --data "$W/data/demo" --out "$W/stage3" --init "$W/stage2/model.safetensors" \
  --epochs 2 --lr 1.5e-4 --seed 2 "${STRONG[@]}"
ship stage3
for domain in train target; do
  evaluate "$W/stage3_int8.onnx" stage3_int8 "$domain" 600
done

step "learned blind control: RGB zeroed in training and at inference"
"$PFP" train --data "$W/data/demo" --out "$W/blind" --epochs 1 --seed 3 --blind
ship blind
for domain in train target; do
  evaluate "$W/blind_int8.onnx" blind_int8 "$domain" 100
done

for domain in train target; do
  evaluate "$W/stage3_fp32.onnx" stage3_fp32 "$domain" 600
done

step "filtered DAgger, 2 rounds, on stage 3"
"$PFP" dagger --data "$W/data/demo" --model "$W/stage3/model.safetensors" --out "$W/dagger" \
  --rounds 2 --episodes 200 --epochs 1 --seed 5000000 "${STRONG[@]}"
ship dagger
for prec in int8 fp32; do
  for domain in train target; do
    evaluate "$W/dagger_${prec}.onnx" "dagger_${prec}" "$domain" 600
  done
done
step "a third filtered DAgger round on the 2-round model (the shipped pair)"
"$PFP" dagger --data "$W/data/demo" --data "$W/dagger/round_1/data" --data "$W/dagger/round_2/data" \
  --model "$W/dagger/round_2/train/model.safetensors" --out "$W/dagger_r3" \
  --rounds 1 --episodes 200 --epochs 1 --seed 7000000 "${STRONG[@]}"
[ -f "$W/r3_fp32.onnx" ] || "$PFP" export --model "$W/dagger_r3/model.safetensors" --out "$W/r3_fp32.onnx"
[ -f "$W/r3_int8.onnx" ] || "$PFP" quantize --model "$W/r3_fp32.onnx" --bits 8 --out "$W/r3_int8.onnx"
for prec in int8 fp32; do
  for domain in train target; do
    evaluate "$W/r3_${prec}.onnx" "r3_${prec}" "$domain" 600
  done
done
cp "$W/r3_fp32.onnx" assets/models/pfp_fp32.onnx
cp "$W/r3_int8.onnx" assets/models/pfp_int8.onnx
step "done: models in assets/models; evaluation summaries in $W"
