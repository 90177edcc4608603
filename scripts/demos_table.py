#!/usr/bin/env python3
"""The table of scripts/measure_demos.sh's (and measure_demos_baselines.sh's) results, as Markdown: one row per finished
evaluation in OUT_DIR (eval_NAME.json), with the adaptation's wall time where it ran.

Usage: scripts/demos_table.py OUT_DIR
"""
import json
import sys
from pathlib import Path

ROWS = [
    ("shipped", "shipped int8 PFP, not adapted", "0", "real"),
    ("desk", "`from-camera` + `pfp adapt` (simulator only)", "0", "real"),
    ("bc10", "(a) bc, through the frozen controller", "10", "real"),
    ("bc20", "(a) bc", "20", "real"),
    ("bc50", "(a) bc", "50", "real"),
    ("cotrain10", "(b) cotrain with 50 `train` episodes", "10", "real"),
    ("cotrain20", "(b) cotrain", "20", "real"),
    ("cotrain50", "(b) cotrain", "50", "real"),
    ("desk_cotrain10", "(c) cotrain with 50 episodes of the `from-camera` domain", "10", "real"),
    ("desk_cotrain20", "(c)", "20", "real"),
    ("desk_cotrain50", "(c)", "50", "real"),
    ("sim_only", "control: (b)'s 50 `train` episodes alone, perception only", "0", "real"),
    ("desk_sim_only", "control: (c)'s 50 `from-camera` episodes alone", "0", "real"),
    ("desk_hs10", "(d) (c) with the recordings' hindsight labels (`--hindsight-labels`)", "10", "real"),
    ("desk_hs20", "(d)", "20", "real"),
    ("desk_hs50", "(d)", "50", "real"),
    ("desk_hs20_x3", "(d), the demonstrations weighted ×3", "20", "real"),
    ("desk_hs50_l10", "(d), the state terms weighted ×10 (`pfp train --lambda-priv 10`)", "50", "real"),
    ("desk_hs20v2", "(d), velocities by the second-order difference (tried, not kept)", "20", "real"),
    ("desk_hs50_e125", "(d), 125 co-training episodes (the simulator's share as with 20)", "50", "real"),
    ("desk_clutter_hs10",
     "(e) (d), the co-training domain with the stand-in's distractors (an upper bound)", "10", "real"),
    ("desk_clutter_hs20", "(e)", "20", "real"),
    ("desk_clutter_held_hs20", "(e), the box and the ball only: the mug and the pen unseen", "20", "real"),
    ("desk_clutter_strict_hs10", "(e') (e) with the ball and the pen only: the box and the mug unseen", "10", "real"),
    ("desk_clutter_strict_hs20", "(e')", "20", "real"),
    ("desk_clutter_strict_hs50", "(e')", "50", "real"),
    ("desk_clutter_hs50", "(e)", "50", "real"),
    ("desk_clutter_strict_hs50_ep5", "(e'), 5 epochs instead of 10 (tried, not kept)", "50", "real"),
    ("desk_clutter_strict_hs20_w0",
     "(f) (e') with the recordings' actions weighted 0 (`--recorded-action-weight 0`): they teach through their hindsight labels alone",
     "20", "real"),
    ("desk_clutter_strict_hs50_w0", "(f)", "50", "real"),
    ("desk_clutter_strict_hs50_w0.3", "(e'), the recordings' actions weighted 0.3", "50", "real"),
    ("desk_clutter_strict_hs20_keep",
     "(g) (e') with 25 `train` episodes beside the desk's 50 (`--keep-train-episodes 25`)", "20", "real"),
    ("desk_clutter_strict_hs50_w0_keep", "(f) and (g) together: actions weighted 0, 25 `train` episodes kept (tried, not kept)", "50", "real"),
    ("desk_clutter_strict_hs10_ep20", "(e'), 20 epochs instead of 10", "10", "real"),
    ("desk_clutter_strict_hs10_ep20_again", "(e'), 20 epochs, the same command run again", "10", "real"),
    ("desk_clutter_strict_hs20_ep20", "(e'), 20 epochs instead of 10 (tried, not kept)", "20", "real"),
    ("desk_clutter_strict_hs50_ep20", "(e'), 20 epochs instead of 10 (tried, not kept)", "50", "real"),
    ("desk_clutter_strict_hs50_w0_ep20", "(f), 20 epochs instead of 10 (tried, not kept)", "50", "real"),
    ("desk_clutter_strict_hs50_e150", "(e'), 150 co-training episodes instead of 50 (tried, not kept)", "50", "real"),
    ("act50", "ACT from scratch on the same 50 (chunks of 20, temporal ensembling 0.01, 8 000 steps)", "50", "real"),
    ("concat20", "Concat (simulator-trained) fine-tuned end to end", "20", "real"),
    ("shipped_train", "shipped int8 PFP", "0", "train"),
    ("cotrain20_train", "(b) cotrain", "20", "train"),
    ("desk_hs20_train", "(d)", "20", "train"),
    ("desk_clutter_hs20_train", "(e)", "20", "train"),
    ("desk_clutter_strict_hs20_train", "(e')", "20", "train"),
    ("desk_clutter_strict_hs20_keep_train", "(g)", "20", "train"),
    ("desk_clutter_strict_hs10_ep20_train", "(e'), 20 epochs", "10", "train"),
    ("desk_clutter_strict_hs50_w0_train", "(f)", "50", "train"),
    ("desk_clutter_strict_hs50_w0_keep_train", "(f) and (g) together", "50", "train"),
]


def labels():
    """Each row's label, the first of a recipe's rows carrying its description: a row whose
    label is the bare recipe, e.g. "(c)", takes the description of the row above it."""
    described = {}
    for name, label, demos, domain in ROWS:
        key = label.split(" ", 1)[0]
        if label != key:
            described.setdefault((key, domain), label)
        yield name, label, described.get((key, domain), label), demos, domain


def main() -> None:
    out = Path(sys.argv[1])
    shown = set()
    print("| model | demos | domain | success [Wilson 95 %] | cube / target error (mm) | adaptation |")
    print("|---|---|---|---|---|---|")
    for name, label, description, demos, domain in labels():
        path = out / f"eval_{name}.json"
        if not path.exists():
            continue
        key = (label.split(" ", 1)[0], domain)
        if key not in shown and " " not in label:
            label = description
        shown.add(key)
        e = json.loads(path.read_text())
        lo, hi = e["wilson95"]
        p = e.get("perception")  # none for policies without a state head (ACT, Concat)
        errors = (
            f"{p['cube_error_mm']['all']:.1f} / {p['target_error_mm']['all']:.1f}" if p else "–"
        )
        adapt = out / f"adapt_{name.removesuffix('_train')}" / "adapt.json"
        wall = "–"
        if adapt.exists():
            record = json.loads(adapt.read_text())
            commands = [step["command"] for step in record["steps"]]
            # A run that resumed records only the steps it ran: its time is not the whole.
            resumed = not commands[0].startswith("pfp collect") and name.startswith(
                ("cotrain", "desk_cotrain", "desk_hs", "desk_clutter"))
            wall = "resumed, not timed" if resumed else f"{record['wall_s']:.0f} s"
        print(
            f"| {label} | {demos} | {domain} | {e['successes']}/{e['episodes']} = "
            f"{e['success_rate']:.3f} [{lo:.3f}, {hi:.3f}] | "
            f"{errors} | {wall} |"
        )


if __name__ == "__main__":
    main()
