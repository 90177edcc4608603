#!/usr/bin/env bash
# Soak benchmark (not a test): `pfp run` with recording, or `pfp teleop`, on emulated arms
# whose bus has the fault preset given, for N minutes, optionally beside a process that keeps
# one core busy. Prints ticks, missed and skipped cycles, retries, resyncs, watchdog halts, the
# largest frame-timestamp offset, and the episodes and frames on disk; with LeRobot installed
# (LEROBOT_PYTHON=path/to/python, see scripts/check_lerobot_load.py) it also opens every
# episode with LeRobot's own loader.
#
#   scripts/soak.sh [--faults typical|harsh|LIST] [--minutes 10] [--episode-time 60]
#                   [--hog] [--teleop] [--seed N] [--out DIR]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
pfp="$root/target/debug/pfp"
faults=typical minutes=10 episode_time=60 hog=0 teleop=0 seed=1 out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --faults) faults=$2; shift 2 ;;
    --minutes) minutes=$2; shift 2 ;;
    --episode-time) episode_time=$2; shift 2 ;;
    --hog) hog=1; shift ;;
    --teleop) teleop=1; shift ;;
    --seed) seed=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "unknown argument $1 (see the header of $0)" >&2; exit 2 ;;
  esac
done
[ -x "$pfp" ] || { echo "build pfp first: ./scripts/setup.sh" >&2; exit 1; }
[ -n "$out" ] || out=$(mktemp -d -t pfp-soak-XXXXXX)
mkdir -p "$out"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT

start_emulator() { # name arm
  "$pfp" bus emulate --link "$out/$1" --arm "$2" --faults "$faults,seed=$seed" \
    >"$out/$1.log" 2>&1 &
  pids+=($!)
  for _ in $(seq 100); do [ -e "$out/$1" ] && return; sleep 0.1; done
  echo "the $1 emulator did not start (see $out/$1.log)" >&2; exit 1
}
# Calibrated by hand as a user would: the present pose as the middle, then the ranges swept
# by the emulator's scripted hand, on a bus without faults.
calibrate() { # name arm
  "$pfp" bus emulate --link "$out/$1-cal" --arm "$2" --hand-motion >"$out/$1-cal.log" 2>&1 &
  local p=$!
  for _ in $(seq 100); do [ -e "$out/$1-cal" ] && break; sleep 0.1; done
  "$pfp" calibrate --port "$out/$1-cal" --arm "$2" --out "$out/$1.json" --seconds 3 \
    >"$out/$1-calibrate.log" 2>&1
  kill "$p"; wait "$p" 2>/dev/null || true
}

calibrate follower follower
start_emulator follower follower
if [ "$teleop" = 1 ]; then
  calibrate leader leader
  start_emulator leader leader
fi
if [ "$hog" = 1 ]; then
  yes >/dev/null &
  pids+=($!)
fi
seconds=$(python3 -c "print(float('$minutes') * 60)")
echo "soak: faults $faults, $minutes min, $( [ "$teleop" = 1 ] && echo teleop || echo "pfp run with recording, ${episode_time} s episodes")$( [ "$hog" = 1 ] && echo ', one core kept busy'); in $out"

if [ "$teleop" = 1 ]; then
  set +e
  "$pfp" teleop --leader "$out/leader" --follower "$out/follower" \
    --leader-calibration "$out/leader.json" --follower-calibration "$out/follower.json" \
    --fps 30 --seconds "$seconds" --yes 2>&1 | tee "$out/run.log"
  rc=${PIPESTATUS[0]}
  set -e
  echo "pfp teleop exit status: $rc"
  exit "$rc"
fi

episodes=$(python3 -c "import math; print(max(1, math.floor(float('$minutes') * 60 / float('$episode_time'))))")
set +e
"$pfp" run --follower "$out/follower" --calibration "$out/follower.json" --camera pattern \
  --policy "$root/assets/models/pfp_int8.onnx" --record "$out/ds" --episodes "$episodes" \
  --episode-time "$episode_time" --reset-time 2 --yes --json "$out/report.json" \
  2>&1 | tee "$out/run.log"
rc=${PIPESTATUS[0]}
set -e
echo "pfp run exit status: $rc"
"$root/third_party/pycheck/bin/python" - "$out" <<'EOF'
import glob, json, os, sys
import pyarrow.parquet as pq
out = sys.argv[1]
r = json.load(open(os.path.join(out, "report.json")))
ticks = r["ticks"]
late = r["missed_deadlines"]
bus = r.get("bus", {})
print(f"ticks {ticks}: {100 * (1 - late / max(ticks, 1)):.2f} % on time ({late} late, "
      f"{r['skipped_ticks']} skipped), {r['missed_cycles']} cycles held on a failed read, "
      f"{r['watchdog_trips']} watchdog halts")
print(f"bus: {bus.get('transactions')} transactions, {bus.get('retries')} retries "
      f"({bus.get('timeouts')} timeouts, {bus.get('corrupt')} corrupt), {bus.get('resyncs')} "
      f"resyncs, {bus.get('stale_replies')} late replies dropped, {bus.get('failures')} failed")
worst = max((e["timing"]["max_offset_ms"] for e in r["recorded"]), default=0.0)
off = sum(e["timing"]["off_time_frames"] for e in r["recorded"])
reported = sum(e["frames"] for e in r["recorded"])
rows = sum(pq.read_metadata(f).num_rows for f in glob.glob(os.path.join(out, "ds/data/*/*.parquet")))
info = json.load(open(os.path.join(out, "ds/meta/info.json")))
print(f"frames: largest offset from the timestamp {worst:.1f} ms, {off} more than half a period "
      f"off; {len(r['recorded'])} episodes and {reported} frames reported, "
      f"{info['total_episodes']} episodes and {rows} frames on disk")
EOF
if [ -n "${LEROBOT_PYTHON:-}" ]; then
  "$LEROBOT_PYTHON" "$root/scripts/check_lerobot_load.py" "$out/ds" | tail -1
fi
exit "$rc"
