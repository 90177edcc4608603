#!/usr/bin/env bash
# Learning from the operator's demonstrations, measured on the `real` stand-in (app/README.md,
# "Training on recorded sets"): 50 demonstrations recorded the way a user records them
# (`pfp run --sim --domain real --policy oracle --record`, the oracle standing in for the
# operator; seeds from 9 000 000, disjoint from the evaluation's 0..599), their first 10 and 20
# split off with `pfp dataset split`, `pfp adapt --demos` of the shipped PFP with each recipe and
# size, and every model evaluated on `real` (600 episodes, seeds 0..599, native int8 engine),
# the shipped one too; the 20-demonstration co-trained model also on `train`. Recipe (c) and
# today's simulator-only workflow use a domain made by `pfp domain from-camera` from one
# snapshot of the stand-in desk (cube and target at their nominal places), its camera
# calibrated from clicks 0.5 px off.
# Then recipe (d): (c) with the recordings' hindsight labels, and variants of it. Last, (e): (d)
# with clutter on the co-training domain's table (`pfp domain from-camera --distractors 2-4`):
# with all four shapes the stand-in's own generator, an upper bound; with two shapes held back,
# clutter that training never showed.
# Resumable: a finished recording, split, adaptation step or evaluation is not run again.
# Usage: scripts/measure_demos.sh OUT_DIR [PFP_BINARY]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:?usage: scripts/measure_demos.sh OUT_DIR [PFP_BINARY]}
pfp=${2:-$root/target/debug/pfp}
mkdir -p "$out"
cd "$out"
export PFP_ROOT=$root
if [ ! -f demos50.done ]; then
  rm -rf demos50
  "$pfp" run --sim --domain real --policy oracle --episodes 50 --seed 9000000 --record demos50
  touch demos50.done
fi
for n in 10 20; do
  [ -d "demos$n" ] || "$pfp" dataset split demos50 --episodes "0-$((n - 1))" --out "demos$n" \
    --rest "rest$n"
done
evaluate() {
  [ -f "eval_$1.json" ] || "$pfp" eval --policy "native:$2" --domain "${3:-real}" --episodes 600 \
    --seed 0 --json "eval_$1.json"
}
evaluate shipped "$root/assets/models/pfp_int8.onnx"
run() { # NAME RECIPE DEMOS [pfp adapt flags]
  "$pfp" adapt --demos "demos$3" --recipe "$2" --out "adapt_$1" "${@:4}"
  evaluate "$1" "adapt_$1/model_int8.onnx"
}
# Recipes (a) to (c) learn from the recorded actions alone; (d) adds the hindsight labels,
# `pfp adapt --demos`'s default.
plain=--no-hindsight-labels
[ -f snap.png ] || "$pfp" render --domain real --seed 9100000 --size 480 --nominal --out snap.png \
  --pairs clicks.toml --click-noise-px 0.5
[ -f camera.toml ] || "$pfp" camera-calibrate --pairs clicks.toml --out camera.toml
[ -f desk.toml ] || "$pfp" domain from-camera --pose camera.toml --snapshot snap.png --base train \
  --out desk.toml
run cotrain20 cotrain 20 $plain
run bc20 bc 20 $plain
run desk_cotrain20 cotrain 20 --domain desk.toml $plain
evaluate cotrain20_train adapt_cotrain20/model_int8.onnx train
run cotrain50 cotrain 50 $plain
run cotrain10 cotrain 10 $plain
run bc10 bc 10 $plain
# Controls: recipes (b) and (c) without any demonstration (their 50 simulator episodes alone,
# the perception trained as there), to tell what the demonstrations add.
sim_only() { # NAME SIM_DATA
  if [ ! -f "adapt_$1/model_int8.onnx" ]; then
    "$pfp" train --data "$2" --out "adapt_$1/finetune" --epochs 10 --lr 0.0001 --warmup-steps 50 \
      --seed 0 --init "$root/assets/models/pfp_int8.onnx" --train-only perception --shift-px 6 \
      --zoom 0.15 --color-jitter 0.4 --hue-mix 0.4
    "$pfp" export --model "adapt_$1/finetune/model.safetensors" --out "adapt_$1/model_fp32.onnx"
    "$pfp" quantize --model "adapt_$1/model_fp32.onnx" --bits 8 --out "adapt_$1/model_int8.onnx"
  fi
  evaluate "$1" "adapt_$1/model_int8.onnx"
}
sim_only sim_only adapt_cotrain20/sim
sim_only desk_sim_only adapt_desk_cotrain20/sim
run desk_cotrain10 cotrain 10 --domain desk.toml $plain
run desk_cotrain50 cotrain 50 --domain desk.toml $plain
run bc50 bc 50 $plain
evaluate shipped_train "$root/assets/models/pfp_int8.onnx" train
"$pfp" adapt --domain desk.toml --out adapt_desk
evaluate desk adapt_desk/model_int8.onnx
# (d): recipe (c) with the recordings' hindsight labels, then tried beyond it: the 20
# demonstrations given three times their weight (the set passed three times).
run desk_hs20 cotrain 20 --domain desk.toml
run desk_hs50 cotrain 50 --domain desk.toml
run desk_hs10 cotrain 10 --domain desk.toml
"$pfp" adapt --demos demos20 --demos demos20 --demos demos20 --domain desk.toml \
  --out adapt_desk_hs20_x3
evaluate desk_hs20_x3 adapt_desk_hs20_x3/model_int8.onnx
evaluate desk_hs20_train adapt_desk_hs20/model_int8.onnx train
# (d) with 50 demonstrations and the state terms weighted ten times (its steps by hand: `pfp
# adapt` has no flag for the weight).
o=adapt_desk_hs50_l10
[ -f $o/sim/collect.done ] || { rm -rf $o/sim; "$pfp" collect --domain desk.toml --episodes 50 \
  --seed 8000000 --action-noise 0.5 --out $o/sim && touch $o/sim/collect.done; }
[ -f $o/finetune/model.safetensors ] || "$pfp" train --data demos50 --data $o/sim \
  --out $o/finetune --epochs 10 --lr 0.0001 --warmup-steps 50 --seed 0 \
  --init "$root/assets/models/pfp_int8.onnx" --train-only perception --hindsight-labels \
  --lambda-priv 10 --shift-px 6 --zoom 0.15 --color-jitter 0.4 --hue-mix 0.4
[ -f $o/model_int8.onnx ] || { "$pfp" export --model $o/finetune/model.safetensors \
  --out $o/model_fp32.onnx && "$pfp" quantize --model $o/model_fp32.onnx --bits 8 \
  --out $o/model_int8.onnx; }
evaluate desk_hs50_l10 $o/model_int8.onnx
# (d) with 50 demonstrations and 125 co-training episodes: the simulator's share as with 20.
run desk_hs50_e125 cotrain 50 --domain desk.toml --episodes 125
# (e): the from-camera domain with the stand-in's distractors on its table.
[ -f desk_clutter.toml ] || "$pfp" domain from-camera --pose camera.toml --snapshot snap.png \
  --base train --distractors 2-4 --out desk_clutter.toml
run desk_clutter_hs20 cotrain 20 --domain desk_clutter.toml
# (e) with two of the four shapes, so that the stand-in's table shows shapes that training never
# showed: the box and the ball (the mug and the pen unseen), then the ball and the pen (the box
# and the mug, which stand in every stand-in episode, unseen).
held() { # NAME KINDS
  [ -f "$1.toml" ] || {
    echo "realism = { distractors = [2, 4], distractor_kinds = $2 }"
    cat desk.toml
  } >"$1.toml"
}
held desk_clutter_held "[0, 2]"
held desk_clutter_strict "[2, 3]"
run desk_clutter_held_hs20 cotrain 20 --domain desk_clutter_held.toml
run desk_clutter_strict_hs20 cotrain 20 --domain desk_clutter_strict.toml
run desk_clutter_hs50 cotrain 50 --domain desk_clutter.toml
evaluate desk_clutter_strict_hs20_train adapt_desk_clutter_strict_hs20/model_int8.onnx train
run desk_clutter_strict_hs10 cotrain 10 --domain desk_clutter_strict.toml
run desk_clutter_strict_hs50 cotrain 50 --domain desk_clutter_strict.toml
evaluate desk_clutter_hs20_train adapt_desk_clutter_hs20/model_int8.onnx train
run desk_clutter_hs10 cotrain 10 --domain desk_clutter.toml
# (e') with 50 demonstrations in 5 epochs: fewer steps, as with 20 (tried, not kept).
run desk_clutter_strict_hs50_ep5 cotrain 50 --domain desk_clutter_strict.toml --epochs 5
# (f): (e') with the recordings' action terms weighted 0 (they teach through their hindsight
# labels alone), and with 50 demonstrations weighted 0.3.
run desk_clutter_strict_hs50_w0 cotrain 50 --domain desk_clutter_strict.toml \
  --recorded-action-weight 0
run desk_clutter_strict_hs20_w0 cotrain 20 --domain desk_clutter_strict.toml \
  --recorded-action-weight 0
run desk_clutter_strict_hs50_w0.3 cotrain 50 --domain desk_clutter_strict.toml \
  --recorded-action-weight 0.3
evaluate desk_clutter_strict_hs50_w0_train adapt_desk_clutter_strict_hs50_w0/model_int8.onnx train
# (g): (e') with 20 demonstrations and 25 `train` episodes beside the desk's 50, against the
# forgetting.
run desk_clutter_strict_hs20_keep cotrain 20 --domain desk_clutter_strict.toml \
  --keep-train-episodes 25
evaluate desk_clutter_strict_hs20_keep_train adapt_desk_clutter_strict_hs20_keep/model_int8.onnx \
  train
# (f) and (g) together with 50 demonstrations: the recordings' actions weighted 0 and 25
# `train` episodes kept.
run desk_clutter_strict_hs50_w0_keep cotrain 50 --domain desk_clutter_strict.toml \
  --recorded-action-weight 0 --keep-train-episodes 25
evaluate desk_clutter_strict_hs50_w0_keep_train adapt_desk_clutter_strict_hs50_w0_keep/model_int8.onnx \
  train
# (e') with more epochs (20 instead of 10) with 10 and with 50 demonstrations, (f) with 50 in
# 20 epochs, and (e') with 50 beside 150 co-training episodes instead of 50 (tried, not kept).
run desk_clutter_strict_hs50_ep20 cotrain 50 --domain desk_clutter_strict.toml --epochs 20
run desk_clutter_strict_hs10_ep20 cotrain 10 --domain desk_clutter_strict.toml --epochs 20
run desk_clutter_strict_hs50_e150 cotrain 50 --domain desk_clutter_strict.toml --episodes 150
run desk_clutter_strict_hs50_w0_ep20 cotrain 50 --domain desk_clutter_strict.toml \
  --recorded-action-weight 0 --epochs 20
# (e') with 10 demonstrations in 20 epochs, the same command a second time, and on `train`;
# (e') with 20 in 20 epochs.
run desk_clutter_strict_hs10_ep20_again cotrain 10 --domain desk_clutter_strict.toml --epochs 20
evaluate desk_clutter_strict_hs10_ep20_train adapt_desk_clutter_strict_hs10_ep20/model_int8.onnx \
  train
run desk_clutter_strict_hs20_ep20 cotrain 20 --domain desk_clutter_strict.toml --epochs 20
