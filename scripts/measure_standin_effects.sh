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
# The stand-in's own table of assets/domains.toml, so that the variants follow it.
real=$(awk '/^\[real\]/ { on = 1; next } /^\[/ { on = 0 } on' "$root/assets/domains.toml")
variant() { # NAME DISTORTION DISTRACTORS
  {
    echo "# The real stand-in (assets/domains.toml) with one effect off."
    sed -E "s/distortion_k1 = \[[^]]*\]/distortion_k1 = $2/; s/distractors = \[[^]]*\]/distractors = $3/" \
      <<<"$real"
  } >"$1.toml"
  [ -f "$1.json" ] || "$pfp" eval --policy "native:$model" --domain "$1.toml" --episodes 150 \
    --seed 0 --json "$1.json"
}
variant real_nodistract "[-0.14, -0.04]" "[0, 0]"
variant real_nodist "[0.0, 0.0]" "[2, 4]"
# The stand-in itself, written the same way (its seeds give the same episodes as `real`'s).
variant real_copy "[-0.14, -0.04]" "[2, 4]"
