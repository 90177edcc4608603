#!/usr/bin/env python3
"""Verify a local LeRobotDataset (v3.0) directory with LeRobot's own loader.

Outside CI (LeRobot needs PyTorch). Checked with lerobot 0.6.1 on Python 3.12 and with
lerobot 0.4.4 (the newest that runs on Python 3.11):
    python3.11 -m venv venv && venv/bin/pip install 'lerobot==0.4.4'
    venv/bin/python scripts/check_lerobot_load.py DATASET_DIR
(torchcodec uses the system FFmpeg, Debian `ffmpeg`; LeRobot falls back to pyav.)

Usage:
    python check_lerobot_load.py DATASET_DIR [--video-backend torchcodec|pyav]
                                                [--tolerance-s 1e-4] [--repo-id local/check]

What it does (no network: HF offline mode is forced before lerobot is imported):
  1. Opens DATASET_DIR with ``lerobot.datasets.lerobot_dataset.LeRobotDataset(repo_id, root=DIR)``
     (which reads meta/info.json, meta/stats.json, meta/tasks.parquet, meta/episodes/*/*.parquet,
     and every data/*/*.parquet) and prints the metadata counts.
  2. Checks the episode table: episode_index 0..N-1, contiguous [dataset_from_index, dataset_to_index)
     ranges whose lengths match ``length`` and sum to total_frames; video [from_timestamp,
     to_timestamp) spans of about length/fps; the video files exist.
  3. Reads EVERY frame ``dataset[i]`` (this decodes every camera frame through LeRobot's decoder,
     which itself enforces |decoded pts - (from_timestamp + timestamp)| < tolerance_s) and checks:
     each numeric feature has its declared shape (action / observation.state: [6] when present),
     each video key is a float tensor of shape (C, H, W) with values in [0, 1],
     index == i, episode_index/frame_index agree with the episode table,
     |timestamp - frame_index / fps| <= tolerance_s, and task is a known string.
Exits 1 with a "FAIL:" message at the first failure (or 2 for usage errors); on success prints
a one-line JSON summary as the last line of stdout.
"""

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

# Never touch the network: must be set before huggingface_hub / datasets / lerobot are imported.
os.environ["HF_HUB_OFFLINE"] = "1"
os.environ["HF_DATASETS_OFFLINE"] = "1"
os.environ.setdefault("HF_HUB_DISABLE_TELEMETRY", "1")


def fail(msg: str) -> None:
    print("FAIL: " + " | ".join(line.strip() for line in str(msg).splitlines() if line.strip()), file=sys.stderr)
    sys.exit(1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", type=Path, help="dataset directory (contains meta/info.json)")
    ap.add_argument("--repo-id", default="local/check", help="any string; only used as a label")
    ap.add_argument("--video-backend", default=None, help="torchcodec (LeRobot default) or pyav")
    ap.add_argument("--tolerance-s", type=float, default=1e-4, help="LeRobot's tolerance_s (default 1e-4)")
    ap.add_argument("--allow-missing-stats", action="store_true",
                    help="do not require meta/stats.json entries (LeRobot loads without them; training needs them)")
    args = ap.parse_args()

    root = args.root.resolve()
    if not (root / "meta" / "info.json").is_file():
        # Checked here because LeRobotDataset would otherwise try to download meta/ from the Hub.
        print(f"FAIL: {root}/meta/info.json not found", file=sys.stderr)
        sys.exit(2)
    # Fresh `datasets` cache per run so stale Arrow conversions of older parquet files are never reused.
    cache_dir = tempfile.TemporaryDirectory(prefix="lerobot_check_cache_")
    os.environ.setdefault("HF_DATASETS_CACHE", cache_dir.name)

    import lerobot
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    try:
        ds = LeRobotDataset(args.repo_id, root=root, video_backend=args.video_backend,
                            tolerance_s=args.tolerance_s)
    except Exception as e:  # noqa: BLE001 - report any loader failure clearly
        hint = ""
        if "offline" in f"{type(e).__name__} {e}".lower():
            hint = (" [LeRobot wanted the Hub: local files are incomplete, e.g. no data/*/*.parquet, an episode"
                    " missing from data/, or a video file named by meta/episodes is absent]")
        fail(f"LeRobotDataset could not open {root}: {type(e).__name__}: {e}{hint}")

    meta, tol = ds.meta, args.tolerance_s
    fps = meta.fps
    video_keys = list(meta.video_keys)
    # The attribute is public in 0.4 and private in 0.6.
    backend = getattr(ds, "video_backend", None) or getattr(ds, "_video_backend", "?")
    print(f"lerobot {lerobot.__version__} | backend {backend} | {root}")
    info = meta.info
    version = info["codebase_version"] if isinstance(info, dict) else info.codebase_version
    print(f"codebase_version={version} fps={fps} robot_type={meta.robot_type} "
          f"total_episodes={meta.total_episodes} total_frames={meta.total_frames} "
          f"total_tasks={meta.total_tasks} len(dataset)={len(ds)} hf_rows={len(ds.hf_dataset)} "
          f"video_keys={video_keys}")

    # ---- episode table -------------------------------------------------------------------
    if meta.total_episodes <= 0 or meta.total_frames <= 0:
        fail("dataset has no episodes/frames")
    if len(ds.hf_dataset) != meta.total_frames:
        fail(f"data/ parquet rows ({len(ds.hf_dataset)}) != info.total_frames ({meta.total_frames}); "
             "stray/partial parquet file under data/?")
    eps = meta.episodes
    if len(eps) != meta.total_episodes:
        fail(f"meta/episodes has {len(eps)} rows but info.total_episodes={meta.total_episodes}")
    tasks = set(meta.tasks.index) if meta.tasks is not None else set()
    if len(tasks) != meta.total_tasks:
        fail(f"meta/tasks.parquet has {len(tasks)} tasks but info.total_tasks={meta.total_tasks}")
    ep_of_frame, start_of_ep = [], []
    expected_from = 0
    for k in range(len(eps)):
        ep = eps[k]
        e_idx, length = int(ep["episode_index"]), int(ep["length"])
        f0, f1 = int(ep["dataset_from_index"]), int(ep["dataset_to_index"])
        if e_idx != k:
            fail(f"meta/episodes row {k} has episode_index {e_idx} (must be 0..N-1 in order)")
        if f0 != expected_from or f1 - f0 != length or length <= 0:
            fail(f"episode {k}: dataset_from/to_index [{f0},{f1}) length {length}, expected from {expected_from}")
        expected_from = f1
        ep_of_frame += [k] * length
        start_of_ep.append(f0)
        for vk in video_keys:
            path = root / meta.get_video_file_path(k, vk)
            if not path.is_file():
                fail(f"episode {k}: video file missing: {path}")
            t0, t1 = float(ep[f"videos/{vk}/from_timestamp"]), float(ep[f"videos/{vk}/to_timestamp"])
            if t0 < 0 or abs((t1 - t0) - length / fps) > 0.5 / fps:
                fail(f"episode {k} {vk}: video span [{t0},{t1}) = {t1 - t0:.6f}s, expected {length}/{fps} s")
    if expected_from != meta.total_frames:
        fail(f"sum of episode lengths {expected_from} != total_frames {meta.total_frames}")

    # ---- stats.json (not needed to load, but policies normalise with it) --------------------
    if not args.allow_missing_stats:
        stats = meta.stats or {}
        for k, ft in meta.features.items():
            if ft["dtype"] in ("string", "language"):
                continue
            want = (3, 1, 1) if ft["dtype"] in ("video", "image") else tuple(ft["shape"])
            st = stats.get(k)
            if st is None or not {"min", "max", "mean", "std", "count"} <= set(st):
                fail(f"meta/stats.json lacks min/max/mean/std/count for {k}")
            for s_name in ("min", "max", "mean", "std"):
                if tuple(st[s_name].shape) != want:
                    fail(f"meta/stats.json {k}.{s_name} has shape {list(st[s_name].shape)}, expected {list(want)}")

    # ---- every frame ------------------------------------------------------------------------
    numeric = {k: tuple(ft["shape"]) for k, ft in meta.features.items()
               if ft["dtype"] not in ("video", "image", "string", "language")}
    for k in ("action", "observation.state"):
        if k in numeric and numeric[k] != (6,):
            fail(f"info.json declares {k} shape {list(numeric[k])}, expected [6]")
    vid_chw = {}
    for vk in video_keys:
        ft = meta.features[vk]
        shape, names = list(ft["shape"]), ft.get("names") or ["height", "width", "channels"]
        dims = dict(zip(names, shape))
        if not {"height", "width", "channels"} <= set(dims):
            fail(f"{vk}: cannot read (H, W, C) from names {names}")
        vid_chw[vk] = (dims["channels"], dims["height"], dims["width"])

    for i in range(len(ds)):
        try:
            item = ds[i]
        except Exception as e:  # noqa: BLE001
            fail(f"dataset[{i}] raised {type(e).__name__}: {e}")
        for k, shape in numeric.items():
            v = item.get(k)
            want = () if shape == (1,) else shape  # shape-[1] features come back as 0-d tensors
            if not isinstance(v, torch.Tensor) or tuple(v.shape) not in (want, shape):
                fail(f"frame {i}: {k} is {type(v).__name__} {getattr(v, 'shape', None)}, expected {list(shape)}")
        for vk, chw in vid_chw.items():
            v = item.get(vk)
            if not isinstance(v, torch.Tensor) or tuple(v.shape) != chw:
                fail(f"frame {i}: {vk} is {type(v).__name__} {getattr(v, 'shape', None)}, expected (C,H,W)={chw}")
            if not v.is_floating_point() or v.min() < 0 or v.max() > 1:
                fail(f"frame {i}: {vk} dtype {v.dtype} range [{v.min()}, {v.max()}], expected float in [0,1]")
        e, fi = int(item["episode_index"]), int(item["frame_index"])
        ts, idx = float(item["timestamp"]), int(item["index"])
        if idx != i:
            fail(f"frame {i}: index column is {idx}")
        if e != ep_of_frame[i]:
            fail(f"frame {i}: episode_index {e}, but meta/episodes puts it in episode {ep_of_frame[i]}")
        if fi != i - start_of_ep[e]:
            fail(f"frame {i}: frame_index {fi}, expected {i - start_of_ep[e]}")
        if abs(ts - fi / fps) > tol:
            fail(f"frame {i}: timestamp {ts!r} != frame_index/fps = {fi / fps!r} (tolerance {tol})")
        if not isinstance(item.get("task"), str) or item["task"] not in tasks:
            fail(f"frame {i}: task {item.get('task')!r} is not a task string of meta/tasks.parquet "
                 "(tasks.parquet must be indexed by the task string, see pandas index 'task')")

    summary = {"ok": True, "lerobot": lerobot.__version__, "root": str(root), "episodes": meta.total_episodes,
               "frames": len(ds), "fps": fps, "cameras": video_keys, "video_backend": backend,
               "codecs": {vk: (meta.features[vk].get("info") or {}).get("video.codec") for vk in video_keys}}
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
