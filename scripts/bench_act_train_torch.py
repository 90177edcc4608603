#!/usr/bin/env python3
"""ACT training throughput with LeRobot's own ACTPolicy on this machine's CPU (outside CI).

The reference figure for a Rust ACT trainer: forward (with the CVAE encoder), backward and an
AdamW step, batch of random inputs with one 96x96 camera and a 6-D state and action, median
step time after two warm-up steps. Checked with lerobot 0.4.4 on Python 3.11:
    python3.11 -m venv venv && venv/bin/pip install 'lerobot==0.4.4'
    venv/bin/python scripts/bench_act_train_torch.py [--threads 2] [--size small|default] [--batch 8]

`default` is LeRobot's ACTConfig (dim 512, 8 heads, ff 3200, 4 + 1 layers, chunk 100);
`small` is dim 256, 8 heads, ff 1024, 4 + 1 layers, chunk 20. Both use ResNet-18.
`--resnet-only` times torchvision's ResNet-18 alone (FrozenBatchNorm2d, a 6-output head, L1
loss): the backbone that dominates ACT's cost, to compare frameworks on.
"""
import argparse
import time

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy


def median_step(steps, opt, loss_fn):
    """Median seconds of `steps` training steps (loss, backward, optimizer), the first two
    left out as warm-up."""
    times = []
    for _ in range(steps):
        t0 = time.perf_counter()
        loss = loss_fn()
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    timed = sorted(times[2:])
    return timed[len(timed) // 2]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--size", choices=["small", "default"], default="small")
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--resnet-only", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    side = 96
    if args.resnet_only:
        return resnet_only(args, side)
    if args.size == "default":
        sizes = dict(chunk_size=100, n_action_steps=100)
    else:
        sizes = dict(chunk_size=20, n_action_steps=20, dim_model=256, n_heads=8,
                     dim_feedforward=1024, n_encoder_layers=4, n_decoder_layers=1)
    config = ACTConfig(
        input_features={
            "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(6,)),
            "observation.images.front": PolicyFeature(type=FeatureType.VISUAL, shape=(3, side, side)),
        },
        output_features={"action": PolicyFeature(type=FeatureType.ACTION, shape=(6,))},
        pretrained_backbone_weights=None, device="cpu", **sizes)
    policy = ACTPolicy(config).train()
    params = sum(p.numel() for p in policy.parameters())
    opt = torch.optim.AdamW(policy.parameters(), lr=1e-5, weight_decay=1e-4)
    n, chunk = args.batch, config.chunk_size
    image = torch.rand(n, 3, side, side)
    batch = {
        "observation.state": torch.randn(n, 6),
        "observation.images.front": image,
        "observation.images": [image],
        "action": torch.randn(n, chunk, 6),
        "action_is_pad": torch.zeros(n, chunk, dtype=torch.bool),
    }
    t = median_step(args.steps, opt, lambda: policy.forward(batch)[0])
    print(f"torch {torch.__version__}, {args.threads} threads, ACT {args.size} "
          f"({params / 1e6:.1f} M parameters), batch {n}: {t * 1e3:.0f} ms per step, "
          f"{n / t:.1f} samples/s")


def resnet_only(args, side):
    import torchvision

    net = torchvision.models.resnet18(num_classes=6, norm_layer=torchvision.ops.misc.FrozenBatchNorm2d)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-5)
    x, y = torch.rand(args.batch, 3, side, side), torch.rand(args.batch, 6)
    t = median_step(args.steps, opt, lambda: (net(x) - y).abs().mean())
    print(f"torch {torch.__version__}, {args.threads} threads, ResNet-18 alone, batch {args.batch}: "
          f"{t * 1e3:.0f} ms per step, {args.batch / t:.1f} samples/s")


if __name__ == "__main__":
    main()
