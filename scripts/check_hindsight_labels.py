#!/usr/bin/env python3
"""Measures hindsight labels against the simulator's truth, for a set recorded in the simulator.

`pfp train --hindsight-labels` imports a recorded set into OUT/imported/<set>-<fingerprint>/
with scene-state labels made from the recorded joints alone. A set recorded with `pfp run --sim`
also holds the simulator's truth (`observation.environment_state`), which the import never
reads; this script compares the two, frame by frame, over the labelled frames.

Usage: scripts/check_hindsight_labels.py IMPORTED_DIR SET_DIR   (needs numpy and pyarrow)
"""
import glob
import os
import struct
import sys

import numpy as np
import pyarrow.dataset as pads

HEADER_BYTES = 40  # magic (8), steps (u32), flags (u32), seed (u64), domain (16)
IMAGE_BYTES = 96 * 96 * 3
PROPRIO, ACTION, STATE = 11, 6, 15


def labels(path):
    data = open(path, "rb").read()
    steps = struct.unpack_from("<I", data, 8)[0]
    offset = HEADER_BYTES + steps * IMAGE_BYTES + steps * 4 * (PROPRIO + ACTION)
    return np.frombuffer(data, dtype="<f4", count=steps * STATE, offset=offset).reshape(steps, STATE)


def main():
    imported, set_dir = sys.argv[1], sys.argv[2]
    table = pads.dataset(os.path.join(set_dir, "data"), format="parquet").to_table(
        columns=["episode_index", "frame_index", "observation.environment_state"]).to_pandas()
    episodes = sorted(table.episode_index.unique())
    cube, target, grasp, labelled, frames = [], [], [], 0, 0
    files = sorted(glob.glob(os.path.join(imported, "episode_*.pfpep")))
    if len(files) != len(episodes):
        sys.exit(f"{len(files)} imported episodes but {len(episodes)} in the set (takeover sets "
                 "are imported by segments and cannot be compared)")
    for path, episode in zip(files, episodes):
        state = labels(path)
        rows = table[table.episode_index == episode].sort_values("frame_index")
        truth = np.stack(rows["observation.environment_state"].values)
        known = ~np.isnan(state[:, 0])
        labelled += int(known.sum())
        frames += len(state)
        cube += list(np.linalg.norm(state[known, 0:3] - truth[known, 0:3], axis=1) * 1e3)
        target += list(np.linalg.norm(state[known, 3:6] - truth[known, 3:6], axis=1) * 1e3)
        grasp += list(state[known, 14] == truth[known, 14])
    print(f"{labelled} of {frames} frames labelled; cube {np.mean(cube):.1f} mm "
          f"(90th percentile {np.percentile(cube, 90):.1f}), target {np.mean(target):.1f} mm, "
          f"grasp flag agrees on {np.mean(grasp):.3f}")


if __name__ == "__main__":
    main()
