"""Training speed of the segmenter and the image encoder: samples/s and where a step's time goes.

python benchmarks/model_training_speed.py --data data/synth [--steps 6] [--threads 1]

Each model trains a few steps at its bundled configuration (segmenter: batch 6 of 4,096-point clouds;
image encoder: batch 48 of 96 px renders, with and without the decoded-structure loss of its second
stage), timed in three parts: the batch (clouds sampled from the shapes / images jittered), the
forward pass with the loss, and the backward pass with the optimizer step. The largest operators of
one step (torch.profiler, self CPU time) follow. The first step is a warm-up and is not counted.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402


def timed_steps(make_batch, forward, steps: int) -> dict[str, float]:
    """Mean seconds per step of make_batch(step), forward(batch) -> loss, and backward + step."""
    totals = {"batch": 0.0, "forward": 0.0, "backward": 0.0}
    for step in range(steps + 1):
        t0 = time.perf_counter()
        batch = make_batch(step)
        t1 = time.perf_counter()
        loss, optimizer = forward(batch)
        t2 = time.perf_counter()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        t3 = time.perf_counter()
        if step:  # the first step warms up
            for key, dt in zip(totals, (t1 - t0, t2 - t1, t3 - t2)):
                totals[key] += dt / steps
    return totals


def top_operators(make_batch, forward, n: int = 5) -> str:
    """The n operators with the largest self CPU time in one forward + backward."""
    from torch.profiler import ProfilerActivity, profile

    batch = make_batch(10_000)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        loss, _ = forward(batch)
        loss.backward()
    events = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in events) or 1
    return ", ".join(f"{e.key} {100 * e.self_cpu_time_total / total:.0f}%" for e in events[:n])


def segmenter_case(data: str):
    import torch

    from segmentation.clouds import CloudConfig
    from segmentation.losses import segmentation_losses
    from segmentation.network import PartSegNet, SegmenterConfig
    from segmentation.train import training_batch
    from structedit.datasets import SynthDataset
    from structedit.pretrained import load_checkpoint

    dataset = SynthDataset(data, "train")
    entries = dataset.entries()
    config = SegmenterConfig.from_dict(load_checkpoint("segmentation/weights/segmenter.pt")["config"])
    model = PartSegNet(config).train()
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-4)
    clouds = dataclasses.replace(CloudConfig(n_points=config.n_points), anisotropic=0.1, part_balance=0.4)
    batch_size = 6

    def make_batch(step):
        arrays = training_batch(dataset, entries, np.random.default_rng([0, step]), batch_size, clouds)
        return tuple(torch.from_numpy(a) for a in arrays)

    def forward(batch):
        pts, sem, ins = batch
        return segmentation_losses(model(pts), sem, ins)["total"], optimizer

    return f"segmenter ({config.n_points} points)", batch_size, make_batch, forward


def encoder_cases(data: str, n_shapes: int = 16):
    import torch

    from imaging.augment import TRAIN_VIEWS
    from imaging.encoder import EncoderConfig, ImageEncoder, images_to_tensor
    from imaging.evaluate import test_render
    from imaging.train import encoder_loss, jitter
    from structedit import StructureNet
    from structedit.datasets import SynthDataset

    dataset = SynthDataset(data, "train")
    entries = dataset.entries()[:: max(1, len(dataset.entries()) // n_shapes)][:n_shapes]
    shapes = [dataset.load(kind, i) for kind, i in entries]
    images = np.stack([test_render(s, np.random.default_rng([0, i]), TRAIN_VIEWS, size=96) for i, s in enumerate(shapes)])
    structurenet = StructureNet.from_pretrained("structurenet_ae").eval().requires_grad_(False)
    codes = structurenet.encode(shapes).detach()
    batch_size = 48
    cases = []
    for weight in (0.0, 0.05):
        encoder = ImageEncoder(EncoderConfig(latent_dim=codes.shape[1])).train()
        encoder.set_code_statistics(codes)
        optimizer = torch.optim.AdamW(encoder.parameters(), lr=1e-4)
        generator = torch.Generator().manual_seed(0)

        def make_batch(step, generator=generator):
            pick = torch.randint(len(images), (batch_size,), generator=generator).numpy()
            return jitter(images_to_tensor(images[pick]), generator), pick

        def forward(batch, encoder=encoder, optimizer=optimizer, weight=weight):
            x, pick = batch
            loss = encoder_loss(encoder, x, codes[pick], weight, structurenet, [shapes[i] for i in pick])
            return loss["total"], optimizer

        cases.append((f"image encoder (96 px{', structure loss' if weight else ''})", batch_size, make_batch, forward))
    return cases


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="a `structedit synth` folder (its train split)")
    p.add_argument("--steps", type=int, default=6, help="timed steps per model (after one warm-up)")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    import os

    import torch

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rows = ["| model | batch | samples/s | batch making | forward + loss | backward + step | largest operators (self CPU) |",
            "|---|---:|---:|---:|---:|---:|---|"]
    for name, batch_size, make_batch, forward in [segmenter_case(args.data), *encoder_cases(args.data)]:
        t = timed_steps(make_batch, forward, args.steps)
        step = sum(t.values())
        share = {k: f"{v * 1000:.0f} ms ({100 * v / step:.0f}%)" for k, v in t.items()}
        rows.append(f"| {name} | {batch_size} | {batch_size / step:.1f} | {share['batch']} | {share['forward']} | "
                    f"{share['backward']} | {top_operators(make_batch, forward)} |")
        print(rows[-1], flush=True)
    load = os.getloadavg()[0]
    table = "\n".join(rows) + (f"\n\n{args.steps} timed steps per model, {args.threads} torch thread(s), "
                               f"load average {load:.1f} at the end.")
    append_result("Training speed: the segmenter and the image encoder, per step", None, table)


if __name__ == "__main__":
    main()
