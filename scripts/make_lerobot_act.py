#!/usr/bin/env python3
"""Writes a small ACT checkpoint with LeRobot itself, and its outputs for fixed inputs.

Outside CI (LeRobot needs PyTorch); checked with lerobot 0.4.4 on Python 3.11:
    python3.11 -m venv venv && venv/bin/pip install 'lerobot==0.4.4'
    venv/bin/python scripts/make_lerobot_act.py OUT_DIR [--default-size]
    PFP_LEROBOT_ACT=OUT_DIR cargo test -p pfp-act -- --nocapture

The other direction, a folder `pfp train --arch act` wrote, loaded by LeRobot:
    venv/bin/python scripts/make_lerobot_act.py DIR --from-folder
writes only DIR/reference.json, LeRobot's chunk for the fixed input with the folder's own
weights and processors; the same `PFP_LEROBOT_ACT=DIR cargo test` then compares.

OUT_DIR gets what `save_pretrained` writes for the policy and its pre/post-processors
(random weights, seed 0; statistics made up, non-trivial): a small model (dim 64, chunk 10),
or with --default-size LeRobot's default sizes (dim 512, 8 heads, ff 3200, 4 encoder and
1 decoder layers, chunk 100). Also `reference.json`: a fixed
observation (state and a 96x96 image, values from a formula) and the action chunk LeRobot
predicts for it, unnormalised, for the Rust forward pass to match.
"""
import argparse
import json
from pathlib import Path

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("out")
    parser.add_argument("--default-size", action="store_true")
    parser.add_argument("--from-folder", action="store_true",
                        help="load OUT (a checkpoint folder) instead of making one")
    args = parser.parse_args()
    out = Path(args.out)
    torch.manual_seed(0)
    if args.from_folder:
        policy = ACTPolicy.from_pretrained(out).eval()
        pre, post = make_pre_post_processors(policy.config, pretrained_path=str(out))
        return write_reference(out, policy, pre, post)
    side = 96
    if args.default_size:
        sizes = dict(chunk_size=100, n_action_steps=100)
    else:
        sizes = dict(chunk_size=10, n_action_steps=10, dim_model=64, n_heads=4,
                     dim_feedforward=128, n_encoder_layers=2, n_decoder_layers=1)
    config = ACTConfig(
        input_features={
            "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(6,)),
            "observation.images.front": PolicyFeature(type=FeatureType.VISUAL, shape=(3, side, side)),
        },
        output_features={"action": PolicyFeature(type=FeatureType.ACTION, shape=(6,))},
        pretrained_backbone_weights=None, device="cpu", **sizes)
    policy = ACTPolicy(config).eval()
    ramp = torch.linspace(-1.0, 1.0, 6)
    stats = {
        "observation.state": {"mean": ramp * 10, "std": 2 + ramp.abs(), "min": ramp - 5, "max": ramp + 5},
        "action": {"mean": ramp * 20, "std": 3 + ramp.abs(), "min": ramp - 9, "max": ramp + 9},
        "observation.images.front": {
            "mean": torch.tensor([0.485, 0.456, 0.406]).view(3, 1, 1),
            "std": torch.tensor([0.229, 0.224, 0.225]).view(3, 1, 1),
            "min": torch.zeros(3, 1, 1), "max": torch.ones(3, 1, 1)},
    }
    pre, post = make_pre_post_processors(config, dataset_stats=stats)
    out.mkdir(parents=True, exist_ok=True)
    policy.save_pretrained(out)
    pre.save_pretrained(out)
    post.save_pretrained(out)
    write_reference(out, policy, pre, post)


def write_reference(out, policy, pre, post):
    """`reference.json`: LeRobot's chunk for the fixed state and formula image."""
    key = next(k for k, f in policy.config.input_features.items() if f.type == FeatureType.VISUAL)
    side = policy.config.input_features[key].shape[1]
    state = [float(3 * i - 7) for i in range(6)]
    y, x = torch.meshgrid(torch.arange(side), torch.arange(side), indexing="ij")
    image = torch.stack([(x * 2 + y) % 256, (y * 3) % 256, (x + 5 * y) % 256]).float() / 255.0
    batch = {"observation.state": torch.tensor(state).unsqueeze(0), key: image.unsqueeze(0)}
    with torch.no_grad():
        chunk = policy.predict_action_chunk(pre(batch))
        actions = post(chunk)
    reference = {
        "state": state,
        "image": "rgb[c][y][x] = ((2x + y) % 256, 3y % 256, (x + 5y) % 256) / 255",
        "actions": actions.squeeze(0).tolist(),
    }
    # The training loss on the same observation with a fixed action chunk, without dropout
    # and with the CVAE's draw at its mean (ε = 0), so that it is deterministic.
    k = policy.config.chunk_size
    target = [[float((3 * t + j) % 7 - 3) * 5.0 for j in range(6)] for t in range(k)]
    pad = [t >= k - 2 for t in range(k)]
    for m in policy.modules():
        if isinstance(m, torch.nn.Dropout):
            m.p = 0.0
        if isinstance(m, torch.nn.MultiheadAttention):
            m.dropout = 0.0
    policy.train()
    train_batch = dict(batch, action=torch.tensor(target).unsqueeze(0))
    train_batch = pre(train_batch)
    train_batch["action_is_pad"] = torch.tensor(pad).unsqueeze(0)
    randn_like = torch.randn_like
    torch.randn_like = torch.zeros_like
    try:
        loss, parts = policy.forward(train_batch)
    finally:
        torch.randn_like = randn_like
    reference["train"] = {"actions": target, "pad": pad, "loss": loss.item(),
                          "l1": parts["l1_loss"], "kld": parts["kld_loss"]}
    (out / "reference.json").write_text(json.dumps(reference, indent=1))
    print(json.dumps({"dir": str(out), "chunk": len(reference["actions"])}))


if __name__ == "__main__":
    main()
