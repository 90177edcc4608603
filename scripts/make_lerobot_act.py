#!/usr/bin/env python3
"""Writes a small ACT checkpoint with LeRobot itself, and its outputs for fixed inputs.

Outside CI (LeRobot needs PyTorch); checked with lerobot 0.4.4 on Python 3.11:
    python3.11 -m venv venv && venv/bin/pip install 'lerobot==0.4.4'
    venv/bin/python scripts/make_lerobot_act.py OUT_DIR
    PFP_LEROBOT_ACT=OUT_DIR cargo test -p pfp-act

OUT_DIR gets what `save_pretrained` writes for the policy and its pre/post-processors
(random weights, seed 0; statistics made up, non-trivial), plus `reference.json`: a fixed
observation (state and a 96x96 image, values from a formula) and the action chunk LeRobot
predicts for it, unnormalised, for the Rust forward pass to match.
"""
import json
import sys
from pathlib import Path

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: make_lerobot_act.py OUT_DIR")
    out = Path(sys.argv[1])
    torch.manual_seed(0)
    side = 96
    config = ACTConfig(
        input_features={
            "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(6,)),
            "observation.images.front": PolicyFeature(type=FeatureType.VISUAL, shape=(3, side, side)),
        },
        output_features={"action": PolicyFeature(type=FeatureType.ACTION, shape=(6,))},
        chunk_size=10, n_action_steps=10, dim_model=64, n_heads=4, dim_feedforward=128,
        n_encoder_layers=2, n_decoder_layers=1, pretrained_backbone_weights=None, device="cpu")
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

    state = [float(3 * i - 7) for i in range(6)]
    y, x = torch.meshgrid(torch.arange(side), torch.arange(side), indexing="ij")
    image = torch.stack([(x * 2 + y) % 256, (y * 3) % 256, (x + 5 * y) % 256]).float() / 255.0
    batch = {"observation.state": torch.tensor(state).unsqueeze(0),
             "observation.images.front": image.unsqueeze(0)}
    with torch.no_grad():
        chunk = policy.predict_action_chunk(pre(batch))
        actions = post(chunk)
    reference = {
        "state": state,
        "image": "rgb[c][y][x] = ((2x + y) % 256, 3y % 256, (x + 5y) % 256) / 255",
        "actions": actions.squeeze(0).tolist(),
    }
    (out / "reference.json").write_text(json.dumps(reference, indent=1))
    print(json.dumps({"dir": str(out), "chunk": len(reference["actions"])}))


if __name__ == "__main__":
    main()
