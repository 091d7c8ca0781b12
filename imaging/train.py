"""Train the image encoder to regress the frozen StructureNet autoencoder's codes.

``python -m imaging.train --data DATA --out RUN [--export imaging/weights/image_encoder.pt]``:

1. pick ``--max-shapes`` training shapes of the synthetic dataset (seeded) and render ``--views``
   randomised images of each (cached in ``RUN/renders.npz``, see ``imaging.dataset``);
2. encode the shapes with the frozen StructureNet (``--structurenet``, default the bundled
   ``structurenet_ae``): the targets are the latent means mu;
3. train: AdamW, linear warm-up then cosine decay, MSE on the per-dimension standardised code, with
   cheap per-batch colour jitter on top of the rendered randomisation; a seeded 5% of the shapes
   (all their renders) is held out for the validation loss. ``--structure-weight w`` adds w times
   the decoded-structure loss: the frozen StructureNet decoder's own teacher-forced reconstruction
   loss (box, leaf, exists, semantic terms, its weights) of the true tree from the predicted code,
   so the codes are pulled towards ones that decode to the right parts, not only towards mu;
4. checkpoints ``RUN/checkpoint.pt`` (atomic, ``--resume`` continues bit for bit) and a log of the
   losses in ``RUN/log.txt``; ``--export`` writes the compact float16 bundle with the name and the
   SHA-256 of the StructureNet weights it targets, and the run's provenance (``structedit.provenance``:
   data fingerprint, split, seed, steps, schedule, every command with its git commit, the
   StructureNet's own record as the parent).
"""
from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch
import torch.nn.functional as F

from structedit.errors import InputError
from structedit.pretrained import checkpoint_dict, load_checkpoint, save_checkpoint
from structedit.shape import Shape

from .encoder import ImageEncoder, images_to_tensor

CHECKPOINT = "checkpoint.pt"
LOG = "log.txt"
VAL_IMAGES = 1024  # at most this many held-out images per validation


@dataclass
class TrainOptions:
    steps: int = 3000  # optimizer steps
    batch_size: int = 48
    lr: float = 2e-3  # peak learning rate
    weight_decay: float = 1e-4
    warmup: int = 100  # linear warm-up steps before the cosine decay
    seed: int = 0  # batch sampling, validation split, jitter
    val_fraction: float = 0.05  # shapes held out for the validation loss
    eval_every: int = 250  # steps between validations (and log lines)
    checkpoint_every: int = 250  # steps between checkpoints
    max_minutes: float | None = None  # stop (with a checkpoint) after this much training time
    stop_after: int | None = None  # stop (with a checkpoint) after this step; the schedule still runs to steps
    structure_weight: float = 0.0  # weight of the decoded-structure loss (needs the StructureNet)
    device: str = "cpu"  # torch device of the encoder (and the StructureNet); images and codes stay on the CPU


def structure_loss(structurenet, codes: torch.Tensor, shapes: Sequence[Shape]) -> torch.Tensor:
    """The frozen StructureNet's weighted teacher-forced reconstruction loss of ``shapes`` decoded
    from ``codes`` (B, D), averaged over the trees; differentiable in ``codes``."""
    from structedit.batch import TreeBatch

    terms = structurenet.decoder.tree_loss(structurenet.root_decoder(codes), TreeBatch.from_shapes(list(shapes)),
                                           structurenet.config.unmatched_size_weight)
    return structurenet.weighted_total({k: v / len(shapes) for k, v in terms.items()})


def encoder_loss(encoder: ImageEncoder, images: torch.Tensor, codes: torch.Tensor, structure_weight: float = 0.0,
                 structurenet=None, shapes: Sequence[Shape] | None = None) -> dict[str, torch.Tensor]:
    """images (B, 3, S, S), target codes (B, D) -> {"code": standardised MSE, ["structure"], "total"};
    the structure term (``structure_loss``) needs the frozen ``structurenet`` and the true ``shapes``."""
    normalized = encoder.forward_normalized(images)
    terms = {"code": F.mse_loss(normalized, encoder.normalize_codes(codes))}
    total = terms["code"]
    if structure_weight > 0:
        predicted = normalized * encoder.code_std + encoder.code_mean  # (B, D)
        terms["structure"] = structure_loss(structurenet, predicted, shapes)
        total = total + structure_weight * terms["structure"]
    terms["total"] = total
    return terms


def jitter(images: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Per-image contrast, brightness and channel order (a fifth of the images permuted).
    images: (B, 3, S, S) in [0, 1]."""
    b = len(images)
    contrast = 0.8 + 0.4 * torch.rand(b, 1, 1, 1, generator=generator)
    brightness = 0.2 * torch.rand(b, 1, 1, 1, generator=generator) - 0.1
    images = ((images - 0.5) * contrast + 0.5 + brightness).clamp(0, 1)
    permute = torch.rand(b, generator=generator) < 0.2
    if permute.any():
        order = torch.randperm(3, generator=generator)
        images[permute] = images[permute][:, order]
    return images


def learning_rate(step: int, options: TrainOptions) -> float:
    """Linear warm-up, then cosine decay to 5% of the peak at ``options.steps``."""
    if step < options.warmup:
        return options.lr * (step + 1) / options.warmup
    t = (step - options.warmup) / max(options.steps - options.warmup, 1)
    return options.lr * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(t, 1.0))))


def split_shapes(num_shapes: int, val_fraction: float, seed: int) -> np.ndarray:
    """(num_shapes,) bool: the held-out shapes (at least one if ``val_fraction`` > 0 and there are two)."""
    n_val = int(round(num_shapes * val_fraction))
    n_val = min(max(n_val, int(val_fraction > 0)), max(num_shapes - 1, 0))
    held = np.zeros(num_shapes, dtype=bool)
    held[np.random.default_rng([seed, 1]).permutation(num_shapes)[:n_val]] = True
    return held


@torch.no_grad()
def validation_loss(encoder: ImageEncoder, images: np.ndarray, codes: torch.Tensor, batch_size: int = 128) -> float:
    """Mean standardised code MSE of (N, S, S, 3) uint8 images against (N, D) codes (eval mode)."""
    was_training = encoder.training
    encoder.eval()
    device = encoder.code_mean.device
    total = 0.0
    for i in range(0, len(images), batch_size):
        x = images_to_tensor(images[i:i + batch_size]).to(device)
        total += float(encoder_loss(encoder, x, codes[i:i + batch_size].to(device))["code"]) * len(x)
    encoder.train(was_training)
    return total / max(len(images), 1)


def train_encoder(encoder: ImageEncoder, images: np.ndarray, shape_index: np.ndarray, codes: torch.Tensor,
                  options: TrainOptions, run_dir: str | Path | None = None, resume: bool = False,
                  log: Callable[[str], None] = print, progress: bool = True, structurenet=None,
                  shapes: Sequence[Shape] | None = None, provenance: dict | None = None) -> list[dict]:
    """Train ``encoder`` in place on (N, S, S, 3) uint8 renders of shapes ``shape_index`` (N,) whose
    codes are (num_shapes, D). Returns the history of validation rows (step, train, val, lr, seconds;
    val is the code MSE). ``options.structure_weight`` > 0 needs the frozen ``structurenet`` and the
    ``shapes`` (num_shapes of them). ``provenance`` (``structedit.provenance``) is stored in the
    checkpoints, its step count kept up to date.
    """
    if options.structure_weight > 0:
        if structurenet is None or shapes is None:
            raise ValueError("the decoded-structure loss needs the StructureNet and the shapes")
        structurenet.eval().requires_grad_(False).to(options.device)
    encoder.to(options.device)  # before the optimizer, so that a resumed optimizer state lands there too
    held = split_shapes(len(codes), options.val_fraction, options.seed)
    train_idx = torch.from_numpy(np.flatnonzero(~held[shape_index]))
    val_idx = np.flatnonzero(held[shape_index])
    val_idx = val_idx[np.random.default_rng([options.seed, 2]).permutation(len(val_idx))[:VAL_IMAGES]]
    val_images, val_codes = images[val_idx], codes[shape_index[val_idx]]
    optimizer = torch.optim.AdamW(encoder.parameters(), lr=options.lr, weight_decay=options.weight_decay)
    generator = torch.Generator().manual_seed(options.seed)
    step, history, seconds = 0, [], 0.0
    path = Path(run_dir) / CHECKPOINT if run_dir is not None else None
    if resume and path is not None and path.is_file():
        state = load_checkpoint(path, "ImageEncoder")
        encoder.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        generator.set_state(state["generator"])
        step, history, seconds = int(state["step"]), list(state["history"]), float(state["seconds"])
        log(f"resumed from {path} at step {step}")
    else:
        encoder.set_code_statistics(codes[np.flatnonzero(~held)])

    def save() -> None:
        extra = {}
        if provenance is not None:
            provenance["steps"] = provenance["invocations"][-1]["end_step"] = step
            extra["provenance"] = provenance
        if path is not None:
            save_checkpoint(path, checkpoint_dict(encoder, encoder.config.to_dict(), optimizer=optimizer.state_dict(),
                                                  generator=generator.get_state(), step=step, history=history,
                                                  seconds=seconds, options=asdict(options), **extra))

    encoder.train()
    start, running, count = time.time() - seconds, {}, 0
    bar = _progress(range(step, options.steps), progress)
    for step in bar:
        for group in optimizer.param_groups:
            group["lr"] = learning_rate(step, options)
        pick = train_idx[torch.randint(len(train_idx), (options.batch_size,), generator=generator)].numpy()
        x = jitter(images_to_tensor(images[pick]), generator).to(options.device)
        batch_shapes = [shapes[i] for i in shape_index[pick]] if options.structure_weight > 0 else None
        loss = encoder_loss(encoder, x, codes[shape_index[pick]].to(options.device), options.structure_weight,
                            structurenet, batch_shapes)
        optimizer.zero_grad(set_to_none=True)
        loss["total"].backward()
        optimizer.step()
        running = {k: running.get(k, 0.0) + v.item() for k, v in loss.items() if k != "total"}
        count += 1
        done = step + 1
        seconds = time.time() - start
        out_of_time = ((options.max_minutes is not None and seconds > 60 * options.max_minutes)
                       or (options.stop_after is not None and done >= options.stop_after))
        if done % options.eval_every == 0 or done == options.steps or out_of_time:
            row = {"step": done, "train": running["code"] / count,
                   **{k: v / count for k, v in running.items() if k != "code"},
                   "val": validation_loss(encoder, val_images, val_codes),
                   "lr": learning_rate(step, options), "seconds": round(seconds, 1)}
            history.append(row)
            running, count = {}, 0
            log(json.dumps(row))
        if done % options.checkpoint_every == 0 or done == options.steps or out_of_time:
            step = done
            save()
        if out_of_time:
            log(f"stopped after {seconds / 60:.1f} minutes at step {done}")
            break
    encoder.eval()
    return history


def _progress(steps: range, enabled: bool):
    if not enabled:
        return steps
    from tqdm import tqdm

    return tqdm(steps, initial=steps.start, total=steps.stop, desc="train", unit="step", mininterval=10)


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import (add_alias, add_device_option, make_parser, nonnegative_float, positive_float, positive_int,
                                     seed_value)

    p = make_parser("python -m imaging.train", __doc__.split("\n\n")[0])
    p.add_argument("--data", required=True,
                   help="a `structedit synth` folder or a StructureNet folder (<cat>_hier/*.json; its train split "
                        "is used, in the vocabulary of --structurenet)")
    p.add_argument("--out", required=True, help="run folder: renders, checkpoint, log")
    p.add_argument("--structurenet", default="structurenet_ae", help="frozen StructureNet: bundled name or file")
    p.add_argument("--renders", help="render cache (default RUN/renders.npz)")
    p.add_argument("--max-shapes", type=positive_int, default=8000, help="training shapes drawn from the split")
    p.add_argument("--views", type=positive_int, default=3, help="randomised renders per shape")
    p.add_argument("--image-size", type=positive_int, default=96, help="encoder input width and height in pixels")
    p.add_argument("--channels", default="24,32,48,64,96,128", help="conv block widths")
    p.add_argument("--steps", type=positive_int, default=TrainOptions.steps, help="optimizer steps")
    p.add_argument("--batch-size", type=positive_int, default=TrainOptions.batch_size, help="images per step")
    p.add_argument("--lr", type=positive_float, default=TrainOptions.lr, help="peak learning rate")
    p.add_argument("--eval-every", type=positive_int, default=TrainOptions.eval_every,
                   help="steps between validations and checkpoints")
    p.add_argument("--structure-weight", type=nonnegative_float, default=0.0, help="weight of the decoded-structure loss")
    p.add_argument("--max-minutes", type=positive_float, default=None, help="stop training after this long (default: no limit)")
    p.add_argument("--stop-after", type=int, default=None, metavar="S",
                   help="stop after step S, as if stopped there (the schedule still runs to --steps)")
    p.add_argument("--seed", type=seed_value, default=0, help="seed of the shapes' pick, renders and batches")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--resume", action="store_true", help="continue RUN/checkpoint.pt")
    p.add_argument("--export", help="write the float16 bundle here at the end, e.g. imaging/weights/image_encoder.pt "
                                    "(default: no export)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_alias(p, "--no-progress", "--quiet")
    add_device_option(p)
    return p


def channel_widths(text: str) -> tuple[int, ...]:
    """``--channels`` "24,32,..." -> the widths; each a positive multiple of the GroupNorm groups."""
    from .encoder import EncoderConfig

    groups = EncoderConfig.groups
    try:
        widths = tuple(int(c) for c in text.split(","))
    except ValueError:
        raise InputError(f"--channels takes comma-separated widths, e.g. 24,32,48; got {text!r}") from None
    if not widths or any(w < 1 or w % groups for w in widths):
        raise InputError(f"--channels {text}: every width must be a positive multiple of {groups} (GroupNorm groups)")
    return widths


def resumed_settings(state: dict) -> dict:
    """What ``--resume`` keeps of the run of checkpoint ``state`` ({dest: value}; ``--steps`` unless
    given; the time budget, the validation interval, the structure-loss weight, threads and device
    may change). Its data and StructureNet are kept too (``check_resumed_inputs``)."""
    options, config, record = state.get("options") or {}, state.get("config") or {}, state.get("provenance") or {}
    kept = {"batch_size": options.get("batch_size"), "lr": options.get("lr"), "seed": options.get("seed"),
            "steps": options.get("steps"), "structurenet": (record.get("parent") or {}).get("file"),
            "image_size": config.get("image_size"), "max_shapes": record.get("max_shapes"), "views": record.get("views")}
    if config.get("channels"):
        kept["channels"] = ",".join(str(c) for c in config["channels"])
    return {name: value for name, value in kept.items() if value is not None}


def check_resumed_inputs(state: dict, data: str, weights: Path) -> None:
    """InputError when the resumed run of checkpoint ``state`` trained on another data folder or
    towards the codes of another StructureNet file (its SHA-256) than ``data`` and ``weights``."""
    from structedit.provenance import check_resumed_data

    from .encoder import file_digest

    record = state.get("provenance") or {}
    check_resumed_data(data, record)
    digest = (record.get("parent") or {}).get("sha256")
    if digest and file_digest(weights) != digest:
        raise InputError(f"--structurenet {weights} is not the StructureNet the resumed run learned the codes of "
                         f"(another SHA-256); a resumed run keeps it: name another --out to train towards this one")


def main(argv: Sequence[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(list(argv))
    from structedit.datasets import open_split
    from structedit.model_structurenet import StructureNet
    from structedit.pretrained import resolve_checkpoint
    from structedit.provenance import command_line, invocation, parent_record, previous_invocations, run_record
    from tqdm import tqdm

    from .dataset import load_or_render, pick_shapes, shape_codes
    from structedit.cli_util import (adopt_resumed_settings, check_outside, check_spares_inputs, check_weights_output,
                                     given_options, resolve_device)

    from .encoder import EncoderConfig, file_digest, save_encoder

    run = Path(args.out)
    check_outside(args.data, out=args.out, export=args.export, renders=args.renders)
    if not args.resume and (run / CHECKPOINT).exists():
        raise InputError(f"{run} holds a run ({CHECKPOINT}): --resume continues it; name another --out to start afresh")
    resumed = load_checkpoint(run / CHECKPOINT) if args.resume and (run / CHECKPOINT).is_file() else None
    if resumed is not None:
        if "step" not in resumed:
            raise InputError(f"{run / CHECKPOINT}: not an imaging.train checkpoint (an exported encoder?)")
        adopt_resumed_settings(args, resumed_settings(resumed), given_options(parser, argv),
                               free=("steps", "structurenet"))  # the StructureNet: by SHA-256, check_resumed_inputs
    weights = resolve_checkpoint(args.structurenet)
    if resumed is not None:
        check_resumed_inputs(resumed, args.data, weights)
    renders = Path(args.renders) if args.renders else run / "renders.npz"
    check_spares_inputs([weights, run / CHECKPOINT, renders, run / LOG], export=args.export)
    check_weights_output(export=args.export)
    widths = channel_widths(args.channels)
    device = resolve_device(args.device)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    run.mkdir(parents=True, exist_ok=True)
    log_file = (run / LOG).open("a")

    def log(line: str) -> None:
        print(line, flush=True)
        log_file.write(line + "\n")
        log_file.flush()

    log(f"imaging.train {' '.join(argv)}")
    keys, shapes = pick_shapes(open_split(args.data, "train"), args.max_shapes, args.seed)
    target = {"structurenet": args.structurenet, "sha256": file_digest(weights)}  # before training: the file may change
    structurenet = StructureNet.from_pretrained(weights)
    vocabularies = {s.taxonomy.name for s in shapes} - {structurenet.taxonomy.name}
    if vocabularies:
        raise InputError(f"{args.data}: its shapes are in the {', '.join(sorted(vocabularies))} vocabulary and "
                         f"--structurenet {args.structurenet} in {structurenet.taxonomy.name}: pass a StructureNet "
                         "of the data's (e.g. real_table_structurenet_ae for PartNet's tables)")
    bar = None if args.quiet else (lambda it: tqdm(it, desc="render", unit="shape", mininterval=10))
    images, shape_index = load_or_render(renders, keys, shapes, args.views,
                                         args.image_size, args.seed, bar)
    log(f"{len(shapes)} shapes, {len(images)} renders of {args.image_size}px")
    codes = shape_codes(structurenet, shapes)
    log(f"target codes {tuple(codes.shape)} from {weights} (sha256 {target['sha256'][:12]})")
    config = EncoderConfig(image_size=args.image_size, channels=widths, latent_dim=codes.shape[1])
    encoder = ImageEncoder(config)
    options = TrainOptions(steps=args.steps, batch_size=args.batch_size, lr=args.lr, seed=args.seed,
                           eval_every=args.eval_every, checkpoint_every=args.eval_every,
                           max_minutes=args.max_minutes, stop_after=args.stop_after,
                           structure_weight=args.structure_weight,
                           device=str(device))
    start = int(resumed["step"]) if resumed else 0
    command = command_line("python -m imaging.train", argv)
    provenance = run_record(
        data=args.data, split="train", seed=args.seed, steps=start,
        schedule=f"warm-up {options.warmup} steps, then cosine from lr {args.lr:g} to 5% at step {args.steps}"
                 + (f" (a command stops after {args.max_minutes:g} min)" if args.max_minutes else ""),
        invocations=previous_invocations(resumed) + [invocation(command, start)],
        parent=parent_record(weights), max_shapes=args.max_shapes, views=args.views,
        val_fraction=options.val_fraction, structure_weight=args.structure_weight)
    history = train_encoder(encoder, images, shape_index, codes, options, run, args.resume, log,
                            progress=not args.quiet, structurenet=structurenet, shapes=shapes,
                            provenance=provenance)
    if args.export:
        save_encoder(encoder, args.export, target, half=True, provenance=provenance,
                     training={"command": command, "history": history[-1:] if history else []})
        log(f"exported {args.export}")
    log_file.close()
    return 0


if __name__ == "__main__":
    import sys

    from structedit.cli_util import run_cli

    sys.exit(run_cli("python -m imaging.train", main))
