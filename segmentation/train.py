"""Train the part segmenter on randomised clouds of a ``structedit synth`` or StructureNet folder's TRAIN split.

The furniture segmenter (``segmentation/weights/furniture_segmenter.pt``: chairs, tables and storage
furniture in PartNet's vocabulary, ``label_space``) was trained on the ShapeAssembly import of real
PartNet structures (``structedit import-shapeassembly`` of the three categories into one folder),
from the chair segmenter's weights with a fresh last semantic layer:
``python -m segmentation.train --data /work/data/sa --out /work/runs/furniture_seg --steps 8000
--minutes 95 --batch 6 --lr 1e-3 --points 2048 --centres 512 128 --k 16 16 --local-k 16 --init segmenter
--part-balance 0.3 --seed 0 --threads 1`` (resumed twice with ``--resume``; the record is in the file),
calibrated, then trained 95 minutes more on those structures mixed with furniture-world meshes
(``--data MIXED --points-from auto --init <the calibrated file> --lr 5e-4 --seed 1``, the other
options the same; ``benchmarks/reproduce_weights.sh``) and calibrated again.

The chair segmenter (``segmenter.pt``, the synthetic family's vocabulary):

``python -m segmentation.train --data /work/data/synth --out /work/runs/seg_mid --steps 15000 --minutes 115
--batch 6 --lr 2e-3 --seed 0 --threads 2`` (103 min on 2 threads; the step share set the schedule),
then the same with ``--resume --steps 30000 --minutes 190`` (a warm restart: the schedule went on
from the larger elapsed share, lr 8.7e-4, and the time budget ended it at step 27,090), then a
fine-tune at twice every size, ``--init <those weights> --points 4096 --centres 1024 256 --k 32 32
--part-balance 0.4 --batch 6 --steps 9000 --minutes 72 --lr 5e-4 --seed 3 --threads 2`` (the time
budget ended it at step 6,135), calibrated by ``segmentation.calibrate``, then grown by the local
geometry, ``--init <those weights> --local-k 16`` and the same sizes, ``--steps 9000 --minutes 95
--lr 5e-4 --seed 4`` (step 5,579), and calibrated again: the bundled weights.
``--init WEIGHTS`` fine-tunes other weights of the same widths, also at other ``--points`` /
``--centres`` / ``--k`` (a fine-tune at 4,096 points with 32 / 16 neighbours did better on synthetic
clouds and much worse on the real chair: benchmarks/RESULTS.md), or the same widths without the
local geometry into a network with ``--local-k`` (``initial_weights``).

Every step draws ``--batch`` training shapes and samples a fresh randomised cloud of each
(``clouds.make_cloud`` with a small anisotropic stretch on top of the evaluation randomisation,
and with ``--part-balance P`` a chance P of the same expected point count per part, as in
StructureNet's part-sampled clouds),
normalised as ``PartSegmenter`` normalises its input. The random stream of step ``s`` is seeded by
``(seed, s)``, so ``--resume`` continues exactly. Adam, linear warm-up then cosine decay over the
run's progress: ``step / steps``, or with ``--minutes`` the larger of that and the elapsed share
of the time budget (the run then ends on time on a busy machine; the schedule, and so the result,
depends on the machine's speed; without ``--minutes`` a run is exactly reproducible).
``OUT/last.pt`` (model, optimizer, step, config) is written every ``--checkpoint-every`` steps and
at the end, with ``OUT/segmenter.pt``: the float16 weights + config that are bundled as
``segmentation/weights/segmenter.pt``. Both carry the run's provenance (``structedit.provenance``:
data fingerprint, split, seed, steps, schedule, every command with its git commit, and the
``--init`` weights' own record); ``structedit info OUT/segmenter.pt`` prints it.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from structedit.errors import InputError

from .clouds import CloudConfig, normalize_points
from .geo_clouds import SOURCES, dataset_cloud
from .label_space import LabelSpace, label_space_of, load_split

WARMUP = 100


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import (add_alias, add_device_option, int_in, make_parser, nonnegative_float,
                                     positive_float, positive_int, seed_value)

    p = make_parser("python -m segmentation.train", __doc__.splitlines()[0])
    p.add_argument("--data", required=True,
                   help="a `structedit synth` folder or a StructureNet folder of <cat>_hier folders (train split)")
    p.add_argument("--points-from", choices=SOURCES, default="boxes",
                   help="sample training clouds on the part boxes, on a StructureNet folder's <cat>_geo "
                        "point sets, or (auto) on the point sets where a shape has them, its boxes elsewhere")
    p.add_argument("--out", default="runs/seg", help="run folder for checkpoints and the exported weights")
    p.add_argument("--steps", type=int, default=2500, help="the most optimisation steps")
    p.add_argument("--max-minutes", type=positive_float, default=None,
                   help="time budget: training wall time, resumes included (default: none)")
    add_alias(p, "--minutes", "--max-minutes")
    p.add_argument("--batch-size", type=int_in(2, 1 << 20), default=8,
                   help="clouds per step (2 or more: the network's batch norm needs two)")
    add_alias(p, "--batch", "--batch-size")
    p.add_argument("--lr", type=nonnegative_float, default=2e-3, help="peak learning rate (0: frozen)")
    p.add_argument("--points", type=int_in(16, 1 << 17), default=2048, help="points per training cloud")
    p.add_argument("--centres", type=positive_int, nargs=2, default=None, metavar=("SA1", "SA2"),
                   help="centres of the two set abstractions (default 512 128)")
    p.add_argument("--k", type=positive_int, nargs=2, default=None, metavar=("SA1", "SA2"),
                   help="neighbours per centre of the two set abstractions (default 16 16)")
    p.add_argument("--local-k", type=int, default=0,
                   help="neighbours of each point's local geometry, an FP1 input (default 0: none)")
    p.add_argument("--init", default=None,
                   help="start from these weights (a checkpoint of the same widths, or the same without "
                        "the local geometry; fresh optimizer)")
    p.add_argument("--part-balance", type=float, default=0.0,
                   help="chance that a training cloud has the same expected point count per part")
    p.add_argument("--seed", type=seed_value, default=0, help="seed of the weights and the training clouds")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--checkpoint-every", type=positive_int, default=100, help="steps between checkpoints")
    p.add_argument("--resume", action="store_true", help="continue from OUT/last.pt")
    p.add_argument("--tiny", action="store_true", help="a tiny network (tests)")
    add_device_option(p)
    return p


def tiny_config(**overrides):
    """A network with hidden sizes 8-16 for tests."""
    from .network import SegmenterConfig

    return SegmenterConfig(**{"centres": (32, 8), "k": (8, 4), "sa_widths": ([8, 16], [16, 16]),
                              "global_widths": [16], "fp_widths": ([16], [16], [16]), "head_width": 16,
                              "local_widths": [8], **overrides})


def initial_weights(model, checkpoint: str) -> None:
    """Load ``checkpoint`` into ``model``. A checkpoint without the local geometry also starts a
    network with one: the branch keeps its fresh weights and FP1's first layer gets zero weights on
    its inputs, so the network starts out computing what the checkpoint's does. A checkpoint of
    another vocabulary (class count) gives everything but the semantic head's last layer, which
    stays fresh. ValueError for other widths."""
    from structedit.pretrained import load_checkpoint

    from .segmenter import load_weights, resolve_weights

    data = load_checkpoint(resolve_weights(checkpoint), "PartSegNet")
    state = data["model"]
    own, key = model.state_dict(), "fp1.mlp.layers.0.weight"  # (out, interpolated + xyz [+ local]) columns
    classes = "sem_head.1.weight"
    if classes in state and state[classes].shape[0] != own[classes].shape[0]:  # another vocabulary: a fresh last layer
        state = {**state, **{k: v for k, v in own.items() if k.startswith("sem_head.1.")}}
    fits = key in state and state[key].shape[0] == own[key].shape[0] and state[key].shape[1] < own[key].shape[1]
    if model.local is not None and fits and not any(k.startswith("local.") for k in state):
        grown = own[key].new_zeros(own[key].shape)
        grown[:, :state[key].shape[1]] = state[key].float()
        state = {**{k: v for k, v in own.items() if k.startswith("local.")}, **state, key: grown}
    load_weights(model, {**data, "model": state})


def learning_rate(step: int, progress: float, base: float) -> float:
    """Linear warm-up over ``WARMUP`` steps, then cosine decay to 1% of ``base`` as ``progress``
    (the run's completed share, 0..1) goes to 1."""
    if step < WARMUP:
        return base * (step + 1) / WARMUP
    return base * (0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * min(max(progress, 0.0), 1.0))))


def training_pools(dataset, space: LabelSpace, max_leaves: int) -> list[list[tuple[str, str]]]:
    """The entries training draws from: one pool for a ``structedit synth`` folder (shapes drawn
    uniformly), one per category of a StructureNet folder (a category drawn uniformly first, so every
    category gets the same share of the steps). Shapes with more leaves than the network has masks
    (``max_leaves``; 0.3% of the real PartNet chairs have more than 24) are left out."""
    pools = [dataset.entries()] if len(space.taxonomies) == 1 else [[(k, i) for i in dataset.ids(k)]
                                                                    for k in dataset.kinds]
    pools = [[e for e in pool if len(dataset.load(*e).leaves()) <= max_leaves] for pool in pools]
    if not all(pools):
        raise InputError(f"{dataset.root}: a category has no training shape of at most {max_leaves} leaves")
    return pools


def training_batch(dataset, pools: list, space: LabelSpace, rng: np.random.Generator, batch: int,
                   cfg: CloudConfig, source: str = "boxes"):
    """(points (B, N, 3) float32, semantic (B, N), instance (B, N)) numpy arrays of ``batch`` shapes of
    ``pools`` (``training_pools``), each drawn from a pool drawn uniformly; ``source``: clouds sampled
    on the part boxes or from the ``<cat>_geo`` point sets (``geo_clouds.dataset_cloud``)."""
    pts, sem, ins = [], [], []
    for _ in range(batch):
        pool = pools[int(rng.integers(len(pools)))] if len(pools) > 1 else pools[0]
        shape, cloud = dataset_cloud(dataset, *pool[int(rng.integers(len(pool)))], rng, cfg, source)
        pts.append(normalize_points(cloud.points)[0])
        sem.append(np.where(cloud.leaf >= 0, space.shape_classes(shape)[cloud.leaf.clip(0)], 0))
        ins.append(cloud.leaf)
    return np.stack(pts), np.stack(sem), np.stack(ins)


RESUMED_SETTINGS = ("points_from", "batch_size", "lr", "points", "centres", "k", "local_k", "part_balance", "seed",
                    "tiny", "steps")  # what --resume keeps of the run (--steps unless given; the time budget,
# threads and device may change) and its --data (``check_resumed_data``)


def read_state(path: Path) -> tuple[dict, object]:
    """The training checkpoint ``path`` (last.pt) and its network's configuration, or a one-line InputError."""
    import torch

    from .network import SegmenterConfig

    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
        if not isinstance(state, dict) or "model" not in state:
            raise ValueError("no training state in it")
        return state, SegmenterConfig.from_dict(state["config"])
    except Exception as e:  # truncated, another kind of checkpoint, objects weights_only refuses
        raise InputError(f"{path}: not a segmenter training checkpoint "
                         f"({str(e).strip().splitlines()[0][:100] if str(e).strip() else type(e).__name__})") from None


def main(argv: Sequence[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(list(argv))
    import torch
    from tqdm import tqdm

    from structedit.pretrained import checkpoint_dict, save_checkpoint
    from structedit.provenance import (check_resumed_data, command_line, invocation, parent_record,
                                       previous_invocations, run_record)

    from .losses import segmentation_losses
    from .network import PartSegNet, SegmenterConfig
    from .segmenter import resolve_weights

    from structedit.cli_util import adopt_resumed_settings, check_outside, given_options, resolve_device

    check_outside(args.data, out=args.out)
    if not args.resume and (Path(args.out) / "last.pt").exists():
        raise InputError(f"{args.out} holds a run (last.pt): --resume continues it; name another --out to start afresh")
    state, state_config = (read_state(Path(args.out) / "last.pt") if args.resume and (Path(args.out) / "last.pt").is_file()
                           else (None, None))
    if state is not None:
        recorded = state.get("args") or {}
        adopt_resumed_settings(args, {k: recorded[k] for k in RESUMED_SETTINGS if k in recorded},
                               given_options(parser, argv), free=("steps",))
        check_resumed_data(args.data, state.get("provenance"))
    if args.steps < 1 or args.local_k < 0:
        raise InputError("--steps must be positive and --local-k not negative")
    device = resolve_device(args.device)
    if not 0 <= args.part_balance <= 1:
        raise InputError(f"--part-balance is a chance between 0 and 1, got {args.part_balance}")
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    dataset = load_split(args.data, "train")
    space = label_space_of(dataset)
    n_classes = len(space.classes)
    config = (tiny_config if args.tiny else SegmenterConfig)(num_classes=n_classes, local_k=args.local_k)
    config = config.resized(args.points, args.centres, args.k)
    model = PartSegNet(config)
    pools = training_pools(dataset, space, config.num_masks)
    if args.init and state is None:
        initial_weights(model, args.init)
    model.to(device)  # before the optimizer, so that a resumed optimizer state lands there too
    optimizer = torch.optim.Adam(model.parameters(), lr=args.lr)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    start, spent = 0, 0.0
    if state is not None:
        if state_config != config:
            raise InputError(f"{out / 'last.pt'}: made with another network configuration")
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        start, spent = int(state["step"]), float(state.get("seconds", 0.0))
        print(f"resumed from step {start} ({spent:.0f} s spent)", flush=True)
    if state is not None:  # a resumed run keeps the record of the weights it started from
        parent = (state.get("provenance") or {}).get("parent")
    else:
        parent = parent_record(resolve_weights(args.init)) if args.init else None
    budget = f", or the elapsed share of {args.max_minutes:g} min if larger" if args.max_minutes else ""
    provenance = run_record(
        data=args.data, split="train", seed=args.seed, steps=start,
        schedule=f"warm-up {WARMUP} steps, then cosine from lr {args.lr:g} to 1% over step/{args.steps}{budget}",
        invocations=[*previous_invocations(state),
                     invocation(command_line("python -m segmentation.train", argv), start)],
        parent=parent, batch=args.batch_size, points=args.points, part_balance=args.part_balance)
    cloud_cfg = dataclasses.replace(CloudConfig(n_points=args.points), anisotropic=0.1, part_balance=args.part_balance)

    def elapsed() -> float:
        return spent + time.time() - t0

    def progress(step: int) -> float:
        share = step / args.steps
        return max(share, elapsed() / (60 * args.max_minutes)) if args.max_minutes else share

    def save(step: int) -> None:
        provenance["steps"] = provenance["invocations"][-1]["end_step"] = step
        save_checkpoint(out / "last.pt", checkpoint_dict(model, config.to_dict(), optimizer=optimizer.state_dict(),
                                                         step=step, seconds=elapsed(), args=vars(args),
                                                         label_space=space.to_dict(), provenance=provenance))
        save_checkpoint(out / "segmenter.pt", checkpoint_dict(model, config.to_dict(), half=True, step=step,
                                                              label_space=space.to_dict(), provenance=provenance))

    model.train()
    running: dict[str, float] = {}
    t0 = time.time()
    bar = tqdm(range(start, args.steps), initial=start, total=args.steps, desc="train", mininterval=30,
               file=sys.stderr)
    for step in bar:
        if progress(step) >= 1:
            print(f"time budget of {args.max_minutes} min spent at step {step}", flush=True)
            save(step)
            break
        rng = np.random.default_rng([args.seed, step])
        pts, sem, ins = training_batch(dataset, pools, space, rng, args.batch_size, cloud_cfg, args.points_from)
        for group in optimizer.param_groups:
            group["lr"] = lr = learning_rate(step, progress(step), args.lr)
        pts, sem, ins = (torch.from_numpy(a).to(device) for a in (pts, sem, ins))
        terms = segmentation_losses(model(pts), sem, ins)
        optimizer.zero_grad()
        terms["total"].backward()
        optimizer.step()
        for name, value in terms.items():
            v = float(value.detach())
            running[name] = 0.95 * running.get(name, v) + 0.05 * v
        if (step + 1) % 25 == 0 or step + 1 == args.steps:
            text = " ".join(f"{k}={v:.4f}" for k, v in running.items())
            print(f"step {step + 1} lr={lr:.2e} {text} ({elapsed():.0f}s)", flush=True)
        if (step + 1) % args.checkpoint_every == 0 or step + 1 == args.steps:
            save(step + 1)
    if start >= args.steps:
        print(f"nothing to do: {out / 'last.pt'} is at step {start} of {args.steps}")
    return 0


if __name__ == "__main__":
    from structedit.cli_util import run_cli

    sys.exit(run_cli("segmentation.train", main))
