#!/usr/bin/env bash
# Control-loop jitter with the GUI open under Xvfb and recording on: runs `pfp gui --sim` with
# the shipped int8 PFP for SECONDS (default 600), recording a LeRobot data set, then prints the
# period and jitter percentiles, missed deadlines, dropped and off-time frames.
# Usage: scripts/bench_gui_record.sh [SECONDS] [OUT_DIR]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
seconds=${1:-600}
out=${2:-$root/out/bench-gui-record}
rm -rf "$out" && mkdir -p "$out"
export XDG_RUNTIME_DIR="$out/xdg" && mkdir -p -m 700 "$XDG_RUNTIME_DIR"
xvfb-run -a -s "-screen 0 1280x800x24" "$root/target/debug/pfp" gui --sim \
  --policy "$root/assets/models/pfp_int8.onnx" --seconds "$seconds" --json "$out/report.json" \
  --record "$out/dataset" 2>"$out/stderr.log"
python3 - "$out/report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
rec = r["recorded"]
frames = sum(e["frames"] for e in rec)
off = sum(e["timing"]["off_time_frames"] for e in rec)
worst = max((e["timing"]["max_offset_ms"] for e in rec), default=0.0)
p, j = r["period_ms"], r["jitter_ms"]
print(f"{r['wall_s']:.0f} s, {r['ticks']} ticks at {r['achieved_hz']:.2f} Hz (nominal {r['nominal_hz']})")
print(f"period p50 {p['median']:.2f} ms, p99 {p['p99']:.2f} ms, max {p['max']:.2f} ms")
print(f"|period - nominal| p50 {j['median']:.3f} ms, p99 {j['p99']:.2f} ms, max {j['max']:.2f} ms")
print(f"inference p50 {r['inference_ms']['median']:.2f} ms, p99 {r['inference_ms']['p99']:.2f} ms")
print(f"missed deadlines {r['missed_deadlines']}, stale frames {r['stale_frames']}")
print(f"recorded {len(rec)} episodes, {frames} frames; dropped {r['dropped_frames']}; "
      f"{off} frames more than half a period off their timestamp (worst {worst:.1f} ms)")
PY
