#!/usr/bin/env python3
"""Format check of a LeRobot v3.0 data set with an independent reader (pyarrow only).

Usage: check_dataset.py DATASET_DIR

Reads meta/info.json, the episodes and tasks tables and every data file with pyarrow, and
checks that they agree: totals, episode lengths, contiguous global and frame indices (also in
the order the data files sort in, which is how LeRobot's loader indexes frames), nominal
timestamps, the files each episode names, the vector shapes. For videos packed many episodes
to a file it checks that each file's episodes follow one another from 0 s, and, with ffprobe,
that the file holds exactly their frames, frame j at j / fps (to 0.1 ms, LeRobot's
tolerance). Prints one JSON line; exits 1 with the reason on the first disagreement.
"""
import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pyarrow.parquet as pq


def fail(msg):
    print(f"check_dataset: {msg}", file=sys.stderr)
    sys.exit(1)


def frame_times(path):
    """Presentation times of the video's packets, in order (ffprobe, no decoding)."""
    out = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries",
         "packet=pts_time", "-of", "csv=p=0", str(path)],
        capture_output=True, text=True, check=True).stdout
    return sorted(float(line.split(",")[0]) for line in out.split() if line.strip())


def check_video_file(path, spans, fps):
    """spans: (from_s, to_s, length, episode) of every episode in the file."""
    spans.sort()
    end = 0.0
    for start, stop, length, episode in spans:
        if abs(start - end) > 1e-4:
            fail(f"{path}: episode {episode} starts at {start} s, the previous one ends at {end}")
        if abs(stop - start - length / fps) > 1e-4:
            fail(f"{path}: episode {episode} spans {stop - start} s for {length} frames")
        end = stop
    times = frame_times(path)
    frames = sum(s[2] for s in spans)
    if len(times) != frames:
        fail(f"{path}: {len(times)} frames, its episodes have {frames}")
    for j, t in enumerate(times):
        if abs(t - j / fps) > 1e-4:
            fail(f"{path}: frame {j} at {t} s, not {j / fps}")


def main():
    if len(sys.argv) != 2:
        fail("usage: check_dataset.py DATASET_DIR")
    root = Path(sys.argv[1])
    info = json.loads((root / "meta/info.json").read_text())
    if info.get("codebase_version") != "v3.0":
        fail(f"codebase_version is {info.get('codebase_version')}")
    fps = info["fps"]
    features = info["features"]
    episodes = []
    for f in sorted((root / "meta/episodes").glob("*/*.parquet")):
        episodes.extend(pq.read_table(f).to_pylist())
    episodes.sort(key=lambda e: e["episode_index"])
    if len(episodes) != info["total_episodes"]:
        fail(f"{len(episodes)} episode rows, info.json says {info['total_episodes']}")
    tasks = pq.read_table(root / "meta/tasks.parquet").to_pylist()
    if len(tasks) != info["total_tasks"]:
        fail(f"{len(tasks)} tasks, info.json says {info['total_tasks']}")
    task_of = {t["task_index"]: t["task"] for t in tasks}
    data_files = sorted((root / "data").glob("*/*.parquet"))
    rows = []
    for f in data_files:
        rows.extend(pq.read_table(f).to_pylist())
    if len(rows) != info["total_frames"]:
        fail(f"{len(rows)} data rows, info.json says {info['total_frames']}")
    for position, r in enumerate(rows):
        if r["index"] != position:
            fail(f"the data files in order hold index {r['index']} at position {position}")
    vectors = {k: v["shape"][0] for k, v in features.items()
               if v["dtype"] == "float32" and v["shape"] != [1]}
    videos = [k for k, v in features.items() if v["dtype"] == "video"]
    expected_index = 0
    video_spans = defaultdict(list)
    for i, ep in enumerate(episodes):
        if ep["episode_index"] != i:
            fail(f"episode rows are not 0..N: found {ep['episode_index']} at {i}")
        data_path = root / info["data_path"].format(
            chunk_index=ep["data/chunk_index"], file_index=ep["data/file_index"])
        ep_rows = [r for r in pq.read_table(data_path).to_pylist() if r["episode_index"] == i]
        if len(ep_rows) != ep["length"]:
            fail(f"episode {i}: {len(ep_rows)} rows in {data_path.name}, length {ep['length']}")
        if ep["dataset_from_index"] != expected_index:
            fail(f"episode {i}: dataset_from_index {ep['dataset_from_index']}")
        for j, r in enumerate(ep_rows):
            if r["frame_index"] != j or r["index"] != expected_index + j:
                fail(f"episode {i} row {j}: frame_index {r['frame_index']}, index {r['index']}")
            if abs(r["timestamp"] - j / fps) > 1e-4:
                fail(f"episode {i} row {j}: timestamp {r['timestamp']} is not {j}/{fps}")
            if r["task_index"] not in task_of or task_of[r["task_index"]] not in ep["tasks"]:
                fail(f"episode {i} row {j}: task_index {r['task_index']}")
            for k, dim in vectors.items():
                if len(r[k]) != dim:
                    fail(f"episode {i} row {j}: {k} has {len(r[k])} values, not {dim}")
        expected_index += ep["length"]
        if ep["dataset_to_index"] != expected_index:
            fail(f"episode {i}: dataset_to_index {ep['dataset_to_index']}")
        for key in videos:
            path = root / info["video_path"].format(
                video_key=key, chunk_index=ep[f"videos/{key}/chunk_index"],
                file_index=ep[f"videos/{key}/file_index"])
            if not path.is_file():
                fail(f"episode {i}: {path} is missing")
            video_spans[path].append((ep[f"videos/{key}/from_timestamp"],
                                      ep[f"videos/{key}/to_timestamp"], ep["length"], i))
    for path, spans in video_spans.items():
        check_video_file(path, spans, fps)
    print(json.dumps({"episodes": len(episodes), "frames": len(rows),
                      "data_files": len(data_files), "video_files": len(video_spans),
                      "tasks": len(tasks), "videos": videos}))


if __name__ == "__main__":
    main()
