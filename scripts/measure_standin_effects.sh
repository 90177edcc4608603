#!/usr/bin/env bash
# Which of the `real` stand-in's effects an adapted model still loses to: the stand-in with its
# lens distortion off, and with its distractors off (every other knob as in assets/domains.toml),
# each 150 episodes (seeds 0..149, the first of the demonstrations table's evaluation seeds).
# Resumable: a finished evaluation is not run again.
# Usage: scripts/measure_standin_effects.sh OUT_DIR MODEL [PFP_BINARY]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:?usage: scripts/measure_standin_effects.sh OUT_DIR MODEL [PFP_BINARY]}
model=$(realpath "${2:?usage: scripts/measure_standin_effects.sh OUT_DIR MODEL [PFP_BINARY]}")
pfp=${3:-$root/target/debug/pfp}
mkdir -p "$out"
cd "$out"
export PFP_ROOT=$root
variant() { # NAME DISTORTION DISTRACTORS
  cat > "$1.toml" <<TOML
# The real stand-in (assets/domains.toml) with one effect off.
camera = { pos_m = [0.55, -0.04, 0.48], lookat_m = [0.19, 0.0, 0.0], pos_jitter_m = 0.01, fovy_deg = [50.0, 54.0] }
light_diffuse = [0.45, 0.75]
light_ambient = [0.20, 0.40]
cube_rgb = [0.85, 0.15, 0.15]
table_rgb = [0.56, 0.50, 0.44]
target_rgb = [0.10, 0.65, 0.20]
color_jitter = 0.06
cube_half_size_m = [0.014, 0.016]
cube_mass_kg = [0.04, 0.06]
cube_friction = [0.8, 1.2]
realism = { noise_std = [2.0, 5.0], blur_px = [0.3, 0.7], exposure = [0.85, 1.15], gamma = [0.85, 1.2], white_balance = [0.88, 1.12], distortion_k1 = $2, table_texture = true, distractors = $3, arm_tint_rgb = [0.95, 0.6, 0.95] }
TOML
  [ -f "$1.json" ] || "$pfp" eval --policy "native:$model" --domain "$1.toml" --episodes 150 \
    --seed 0 --json "$1.json"
}
variant real_nodistract "[-0.14, -0.04]" "[0, 0]"
variant real_nodist "[0.0, 0.0]" "[2, 4]"
# The stand-in itself, written the same way (its seeds give the same episodes as `real`'s).
variant real_copy "[-0.14, -0.04]" "[2, 4]"
