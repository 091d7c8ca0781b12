"""``structedit train``: train StructEdit (on shape deltas) or StructureNet (on shapes).

Choices where the paper is silent or the original is wrong:

- One Adam over all parameters (lr 1e-3) with the weight decay actually applied (1e-5; the
  original defines it but never passes it). The default schedule is the original's: the lr is
  multiplied by 0.9 every 500 steps; ``--schedule cosine`` anneals it to 0 over the run instead.
- Training is counted in steps (``--epochs`` converts: one epoch = as many samples as training
  shapes). Samples are pure functions of (seed, sample number) (``structedit.pairs``), so a run is
  reproducible from ``--seed`` and ``--resume`` continues exactly where the last checkpoint was
  written, with the same parameters after N steps as an uninterrupted run. A resumed run keeps
  its settings; only its length (``--steps``/``--epochs``) and the machine options may change
  (the cosine schedule then re-targets its end: it anneals to 0 at the new last step).
- A step whose gradient is not finite is skipped (logged); ``--clip`` clips the gradient norm.
- ``--loss-weights TERM=W ...`` sets loss term weights over the model config's (``diff_box=100``
  sets ``diff_box_weight``); they are part of the run's settings and of the exported config.
- ``--accumulate A`` makes a step of ``A`` micro-batches of ``--batch-size`` items, their gradients
  summed with weight ``1/A``: the models' losses are means over the items, so the step is that of
  one batch of ``A * --batch-size`` (the same samples, ``structedit.pairs``), up to float rounding;
  only the VAE's noise is drawn per micro-batch (other draws, the same distribution).
- Checkpoints (``RUN_DIR/checkpoint.pt``, written atomically every ``--checkpoint-every`` steps
  and at the end) carry the model config, the run settings, the model, optimizer and scheduler
  states, the step and every process's torch RNG state; they load with ``weights_only=True``.
- Data-parallel: under ``torchrun --nproc_per_node N -m structedit.train ...`` every process
  trains on its own samples of each step (``--batch-size`` is per process), gradients are averaged
  by DDP (gloo on CPU, nccl on CUDA; with ``--accumulate`` once per step); only rank 0 writes.
  Several machines: the same command under ``torchrun --nnodes``; ``docs/training.md`` says what
  the nodes must share. ``--device cuda`` gives each process the GPU of its ``LOCAL_RANK``.
- ``--export NAME.pt`` writes the compact bundle ``from_pretrained`` loads (no optimizer state);
  without ``--data`` it exports the last checkpoint of ``--out`` and trains nothing.
- Checkpoints and bundles carry their provenance (``structedit.provenance``): the data folder's
  fingerprint, the split, seed, steps and schedule, and every command that worked on the run
  (with the git commit); ``structedit info FILE`` prints it. ``--stop-after S`` ends a command at
  step S as if it had been stopped there (the run's length and schedule stay those of ``--steps``):
  what ``benchmarks/reproduce_weights.sh`` uses to replay runs that were stopped and resumed.
"""
from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Sequence

from .errors import InputError

CHECKPOINT = "checkpoint.pt"
LOG = "log.txt"
FORMAT = "structedit-train-checkpoint/1"
MODELS = {
    "structedit": ("structedit.model_structedit", "StructEdit", "StructEditConfig"),
    "structurenet": ("structedit.model_structurenet", "StructureNet", "StructureNetConfig"),
}
KINDS = ("chair", "sofa", "stool")


@dataclass
class RunSettings:
    """What defines a run (saved in its checkpoints; a resumed run keeps them)."""

    data: str
    model: str = "structedit"
    variant: str = "vae"
    neighborhood: str = "synthetic"
    k: int = 100
    neighbor_points: int = 2048  # surface points per shape for the geo neighbourhoods (the paper's 2048)
    kinds: tuple[str, ...] | None = None  # None: every kind of the data
    batch_size: int = 32
    accumulate: int = 1  # micro-batches of batch_size per optimizer step
    lr: float | None = None  # None: the model config's learning_rate
    weight_decay: float | None = None  # None: the model config's weight_decay
    schedule: str = "step"
    lr_step: int = 500
    lr_gamma: float = 0.9
    clip: float = 0.0
    seed: int = 0
    hidden: int | None = None
    latent: int | None = None
    loss_weights: tuple[tuple[str, float], ...] | None = None  # (term, weight) over the model config's

    @classmethod
    def from_dict(cls, d: dict) -> "RunSettings":
        d = dict(d)
        d["kinds"] = None if d["kinds"] is None else tuple(d["kinds"])
        weights = d.get("loss_weights")
        d["loss_weights"] = None if weights is None else tuple((str(t), float(w)) for t, w in weights)
        return cls(**d)


# Options that define a run: None on the command line means "the default (or the resumed run's)".
RUN_OPTIONS = [f.name for f in fields(RunSettings)]


def build_parser() -> argparse.ArgumentParser:
    from .cli_util import make_parser, nonnegative_float, positive_float, positive_int, seed_value

    p = make_parser("structedit train", __doc__.split("\n\n")[0])
    p.add_argument("--data", help="a folder written by `structedit synth`, or a StructureNet folder "
                   "(<cat>_hier/, e.g. from `structedit import-shapeassembly`); its train split is used")
    p.add_argument("--model", choices=sorted(MODELS), help="default structedit")
    p.add_argument("--variant", choices=("vae", "ae"), help="default vae")
    p.add_argument("--neighborhood", choices=("geo", "struct", "synthetic"),
                   help="StructEdit pairs: k-NN by geo/struct distance, or the synthetic 96-variant blocks (default)")
    p.add_argument("--k", type=int, help="neighbours per shape for geo/struct (default 100)")
    p.add_argument("--neighbor-points", type=int, metavar="N",
                   help="surface points per shape for the geo neighbourhoods (default 2048, the paper's; "
                        "256 makes them about 40x faster to compute, batched Chamfer)")
    p.add_argument("--kinds", nargs="+", choices=KINDS, help="default all three")
    p.add_argument("--out", required=True, help="run folder: checkpoint.pt and log.txt")
    length = p.add_mutually_exclusive_group()
    length.add_argument("--steps", type=int, help="total optimizer steps (default 1000)")
    length.add_argument("--epochs", type=positive_float, help="total epochs (one epoch = one sample per training shape)")
    p.add_argument("--batch-size", type=int, help="items per process and micro-batch (default 32)")
    p.add_argument("--accumulate", type=int, metavar="A",
                   help="micro-batches per optimizer step, gradients averaged: an effective batch of "
                        "A x --batch-size x processes (default 1)")
    p.add_argument("--lr", type=positive_float, help="default 1e-3")
    p.add_argument("--weight-decay", type=nonnegative_float, help="Adam weight decay (default 1e-5)")
    p.add_argument("--schedule", choices=("step", "cosine"), help="lr schedule (default step: x0.9 every 500 steps)")
    p.add_argument("--lr-step", type=positive_int, help="steps between lr decays of the step schedule (default 500)")
    p.add_argument("--lr-gamma", type=positive_float, help="lr factor of the step schedule (default 0.9)")
    p.add_argument("--clip", type=nonnegative_float, help="clip the gradient norm to this (default 0: off)")
    p.add_argument("--seed", type=seed_value, help="default 0")
    p.add_argument("--hidden", type=positive_int, help="feature/hidden size override for tiny runs (default: the model's)")
    p.add_argument("--latent", type=positive_int, help="latent size override for tiny runs (default: the model's)")
    p.add_argument("--loss-weights", nargs="+", type=loss_weight, metavar="TERM=W",
                   help="loss term weights over the model's defaults, e.g. diff_box=100 kl=0.01 (default: none)")
    p.add_argument("--resume", action="store_true", help="continue from RUN_DIR's last checkpoint")
    p.add_argument("--stop-after", type=int, metavar="S",
                   help="end this command after step S with a checkpoint, as if stopped there (the schedule "
                        "still runs to --steps; --resume continues)")
    p.add_argument("--overwrite", action="store_true", help="start afresh in a non-empty RUN_DIR")
    p.add_argument("--device", default="cpu", help="torch device: cpu, cuda (under torchrun: each process the GPU "
                   "of its LOCAL_RANK) or cuda:N (default cpu)")
    p.add_argument("--workers", type=int, help="DataLoader worker processes that build the batches while the model "
                   "trains (default: 1 where each process has 2 or more CPUs, else 0; the batches are the same)")
    p.add_argument("--threads", type=positive_int, help="torch threads per process (default: torch's)")
    p.add_argument("--checkpoint-every", type=int, default=500, help="steps between checkpoints (default 500)")
    p.add_argument("--log-every", type=int, default=50, help="steps between log.txt lines (default 50)")
    p.add_argument("--quiet", action="store_true", help="no progress bar (log.txt still gets its lines)")
    p.add_argument("--export", metavar="NAME.pt", help="write the bundle from_pretrained loads (after training, "
                   "or at once from RUN_DIR's last checkpoint when --data is not given; default: no export)")
    p.add_argument("--fp32", action="store_true", help="export float32 weights (default float16)")
    return p


def model_classes(name: str):
    """(model class, config class) of ``--model name``."""
    module_name, model_name, config_name = MODELS[name]
    module = importlib.import_module(module_name)
    return getattr(module, model_name), getattr(module, config_name)


def loss_weight(text: str) -> tuple[str, float]:
    """``TERM=W`` (``--loss-weights``) -> (term, weight)."""
    term, sep, value = text.partition("=")
    try:
        if not sep or not term:
            raise ValueError
        weight = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected TERM=WEIGHT (e.g. diff_box=100), got {text!r}") from None
    if not math.isfinite(weight) or weight < 0:
        raise argparse.ArgumentTypeError(f"a loss weight must be finite and >= 0, got {text!r}")
    return term, weight


def make_config(config_cls, settings: RunSettings, taxonomy: str):
    """The model config of a run: the class defaults plus the variant, taxonomy and size overrides
    (``--latent`` sets the latent size, which is the feature size where the model ties them)."""
    names = {f.name for f in fields(config_cls)}
    overrides = {"variational": settings.variant == "vae", "taxonomy": taxonomy}
    if settings.hidden is not None:
        overrides["hidden_size"] = settings.hidden
    if settings.latent is not None:
        overrides["latent_size" if "latent_size" in names else "feature_size"] = settings.latent
    missing = [n for n in overrides if n not in names]
    if missing:
        raise InputError(f"{config_cls.__name__} has no setting {missing[0]}")
    for term, weight in settings.loss_weights or ():
        if f"{term}_weight" not in names:
            terms = sorted(n.removesuffix("_weight") for n in names if n.endswith("_weight") and n != "weight_decay")
            raise InputError(f"--loss-weights: {config_cls.__name__} has no loss term {term!r} "
                             f"(its terms: {', '.join(terms)})")
        overrides[f"{term}_weight"] = weight
    return config_cls(**overrides)


def build_model(settings: RunSettings, config_dict: dict | None = None, taxonomy: str = "synthetic"):
    """(model, config) of a run; ``config_dict`` (a checkpoint's) takes precedence over settings."""
    model_cls, config_cls = model_classes(settings.model)
    if config_dict is not None:
        config = config_cls.from_dict(config_dict)
    else:
        config = make_config(config_cls, settings, taxonomy)
    return model_cls(config), config


def training_samples(settings: RunSettings, run_dir: Path, dist_info: "DistInfo", progress: bool = True):
    """The Dataset of the run: shapes (StructureNet) or (source, delta) pairs (StructEdit)."""
    from .pairs import NeighborhoodPairs, ShapeCatalog, ShapeSamples, SyntheticBlockPairs

    data = open_train_split(settings)
    settings.kinds = data.kinds
    taxonomy = data.taxonomy.name
    if settings.model == "structurenet":
        return ShapeSamples(ShapeCatalog(data, data.kinds), settings.seed), taxonomy
    if settings.neighborhood == "synthetic":
        return SyntheticBlockPairs(data, data.kinds, settings.seed), taxonomy
    shapes = ShapeCatalog(data, data.kinds)
    neighbors = knn_table(data, settings, run_dir, dist_info, progress)
    return NeighborhoodPairs(shapes, neighbors, settings.seed), taxonomy


def open_train_split(settings: RunSettings):
    """The train split of a ``structedit synth`` folder (it holds index.json) or, otherwise, of a
    StructureNet/PartNet folder (``<cat>_hier/*.json`` with split lists), read the same way; every
    shape of a StructureNet folder is read once here (about 0.6 ms each), so that a damaged or
    mislabelled file stops the command before its first step, not at the step that draws it, and a
    shape with a node of more than 10 children is left out with a note (no model can hold it)."""
    from .datasets import is_synth_folder, open_split

    root = Path(settings.data)
    if not is_synth_folder(root) and settings.model == "structedit" and settings.neighborhood == "synthetic":
        raise InputError(f"{root}: --neighborhood synthetic needs a `structedit synth` folder; "
                         "use --neighborhood geo or struct for a StructureNet folder")
    data = open_split(root, "train", kinds=settings.kinds)
    missing = sorted(set(settings.kinds or ()) - set(data.kinds))
    if missing:
        raise InputError(f"{root} holds no {', '.join(missing)} (its kinds: {', '.join(data.kinds)})")
    if not is_synth_folder(root):
        for note in data.leave_out_over_limit(settings.kinds):
            print(f"note: {note}", file=sys.stderr)
    return data


def knn_table(data, settings: RunSettings, run_dir: Path, dist_info: "DistInfo", progress: bool = True):
    """(S, k) neighbour indices into the kinds' concatenated train shapes, each kind within itself.

    Computed by ``knn_neighborhoods`` once per run (rank 0) and cached in RUN_DIR.
    """
    import numpy as np

    from .atomic import atomic_path

    sizes = [len(data.ids(kind)) for kind in settings.kinds]
    k = min(settings.k, min(sizes) - 1)
    if k < 1:
        raise InputError("geo/struct neighbourhoods need at least 2 training shapes of each kind")
    points = "" if settings.neighborhood != "geo" or settings.neighbor_points == 2048 else f"_p{settings.neighbor_points}"
    cache = run_dir / f"neighbors_{settings.neighborhood}_k{k}{points}_{'-'.join(settings.kinds)}.npy"
    if dist_info.rank == 0 and not cache.exists():
        from .neighborhoods import fastest_backend, knn_neighborhoods

        rows, offset = [], 0
        for kind, size in zip(settings.kinds, sizes):
            shapes = [data.load(kind, i) for i in data.ids(kind)]
            nb = knn_neighborhoods(shapes, k, metric=settings.neighborhood, n_points=settings.neighbor_points,
                                   backend=fastest_backend(settings.neighbor_points), progress=progress)
            rows.append(np.asarray(nb.indices) + offset)
            offset += size
        with atomic_path(cache) as tmp:
            with open(tmp, "wb") as f:
                np.save(f, np.concatenate(rows).astype(np.int64))
    dist_info.barrier()
    return np.load(cache)


@dataclass
class DistInfo:
    """This process's place in a data-parallel run (rank 0 of 1 without torchrun)."""

    rank: int = 0
    world: int = 1

    def barrier(self) -> None:
        if self.world > 1:
            import torch.distributed as dist

            dist.barrier()


def init_distributed(device) -> DistInfo:
    """Join the torchrun process group (nccl for a CUDA ``device``, else gloo), if there is one."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world == 1:
        return DistInfo()
    import torch.distributed as dist

    dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return DistInfo(dist.get_rank(), dist.get_world_size())


def process_device(name: str):
    """``--device`` of this process (``cli_util.resolve_device``); under torchrun ``cuda`` means
    the GPU of the process's ``LOCAL_RANK`` (``cuda:N`` is kept), made the current CUDA device."""
    import torch

    from .cli_util import resolve_device

    device = resolve_device(name)
    if device.type == "cuda":
        if device.index is None:
            device = resolve_device(f"cuda:{os.environ.get('LOCAL_RANK', '0')}")
        torch.cuda.set_device(device)
    return device


def to_device(batch, device):
    """Move a collated batch (anything with ``.to``, or dicts/lists/tuples of those) to ``device``."""
    if device.type == "cpu":
        return batch
    if hasattr(batch, "to"):
        return batch.to(device)
    if isinstance(batch, dict):
        return {k: to_device(v, device) for k, v in batch.items()}
    if isinstance(batch, (list, tuple)):
        return type(batch)(to_device(v, device) for v in batch)
    return batch


def check_run_dir(run_dir: Path, resume: bool, overwrite: bool) -> Path | None:
    """The checkpoint to resume from (None: start afresh); refuse to clobber a run by accident."""
    checkpoint = run_dir / CHECKPOINT
    if resume and overwrite:
        raise InputError("--resume continues a run and --overwrite starts one afresh: choose one")
    if resume:
        return checkpoint if checkpoint.exists() else None
    if run_dir.is_dir() and any(f.name != LOG for f in run_dir.iterdir()) and not overwrite:  # a failed start's log
        raise InputError(f"{run_dir} exists and is not empty (--resume continues it, --overwrite starts afresh)")
    if run_dir.exists() and not run_dir.is_dir():
        raise InputError(f"{run_dir} is not a folder")
    return None


def read_run_checkpoint(path: Path) -> dict:
    """A checkpoint written by this trainer (``weights_only``)."""
    import torch

    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated, not a zip, objects weights_only refuses: never a traceback
        reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InputError(f"{path}: cannot read the checkpoint ({reason[:120]})") from None
    if not isinstance(ckpt, dict) or ckpt.get("train_format") != FORMAT:
        raise InputError(f"{path} is not a `structedit train` checkpoint")
    return ckpt


def settings_for_run(args: argparse.Namespace, checkpoint: dict | None) -> RunSettings:
    """The run's settings: the checkpoint's when resuming (a differing option is an error)."""
    given = {name: getattr(args, name) for name in RUN_OPTIONS if getattr(args, name) is not None}
    if "kinds" in given:
        given["kinds"] = tuple(given["kinds"])
    if "loss_weights" in given:
        given["loss_weights"] = tuple(given["loss_weights"])
    pair_options = [n for n in ("neighborhood", "k", "neighbor_points") if n in given]
    if given.get("model") == "structurenet" and pair_options:
        raise InputError(f"--{pair_options[0].replace('_', '-')} chooses StructEdit's training pairs; "
                         "a StructureNet trains on shapes alone")
    if checkpoint is None:
        if "data" not in given:
            raise InputError("--data is required to start a run")
        return RunSettings(**given)
    settings = RunSettings.from_dict(checkpoint["settings"])
    for name, value in given.items():
        if value != getattr(settings, name):
            raise InputError(f"--{name.replace('_', '-')} {value} differs from the resumed run's "
                             f"{getattr(settings, name)} (a resumed run keeps its settings)")
    return settings


def cosine_factor(total_steps: int):
    """step -> lr factor 0.5 (1 + cos(pi step / total)): 1 at step 0, 0 at ``total_steps``.

    A closed form of the step, so that a resumed run with a new ``--steps`` continues on the new
    curve (torch's ``CosineAnnealingLR`` is recursive: resumed at lr 0, it stays at 0).
    """
    total = max(1, total_steps)
    return lambda step: 0.5 * (1.0 + math.cos(math.pi * min(step, total) / total))


def make_optimizer(model, settings: RunSettings, total_steps: int):
    import torch

    optimizer = torch.optim.Adam(model.parameters(), lr=settings.lr, weight_decay=settings.weight_decay)
    if settings.schedule == "cosine":
        scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, cosine_factor(total_steps))
    else:
        scheduler = torch.optim.lr_scheduler.StepLR(optimizer, step_size=settings.lr_step, gamma=settings.lr_gamma)
    return optimizer, scheduler


def rng_state(device) -> dict:
    import torch

    state = {"cpu": torch.get_rng_state()}
    if device.type == "cuda":
        state["cuda"] = torch.cuda.get_rng_state(device)
    return state


def set_rng_state(state: dict, device) -> None:
    import torch

    torch.set_rng_state(state["cpu"])
    if device.type == "cuda" and "cuda" in state:
        torch.cuda.set_rng_state(state["cuda"], device)


def gather_rng_states(device, dist_info: DistInfo) -> list[dict]:
    """Every process's RNG state (rank order); a collective under torchrun."""
    state = rng_state(device)
    if dist_info.world == 1:
        return [state]
    import torch.distributed as dist

    states: list = [None] * dist_info.world
    dist.all_gather_object(states, {k: v.cpu() for k, v in state.items()})
    return states


def save_run_checkpoint(path: Path, *, settings, config, model, optimizer, scheduler, step, total_steps,
                        rng_states, provenance: dict) -> None:
    """Write the run's state atomically; also a ``from_pretrained`` checkpoint (``structedit.pretrained``).
    ``provenance`` (``run_provenance``) is stored with its step count brought up to ``step``."""
    from .pretrained import checkpoint_dict, save_checkpoint

    provenance["steps"] = provenance["invocations"][-1]["end_step"] = step
    save_checkpoint(path, checkpoint_dict(
        model, config.to_dict(), train_format=FORMAT, settings=_jsonable(asdict(settings)),
        optimizer=optimizer.state_dict(), scheduler=scheduler.state_dict(), step=step,
        total_steps=total_steps, world_size=len(rng_states), rng=rng_states, provenance=provenance))


def run_provenance(settings: RunSettings, total_steps: int, command: str, step: int,
                   checkpoint: dict | None) -> dict:
    """The provenance record of a run (``structedit.provenance``): the resumed checkpoint's
    commands, then this one."""
    from .provenance import invocation, previous_invocations, run_record

    if settings.schedule == "cosine":
        schedule = (f"cosine from lr {settings.lr:g} to 0 at step {total_steps} "
                    "(closed form: a resume with new --steps re-targets it)")
    else:
        schedule = f"step: lr {settings.lr:g} x{settings.lr_gamma:g} every {settings.lr_step} steps"
    return run_record(data=settings.data, split="train", seed=settings.seed, steps=step, schedule=schedule,
                      invocations=previous_invocations(checkpoint) + [invocation(command, step)],
                      model=settings.model, variant=settings.variant, neighborhood=settings.neighborhood,
                      batch_size=settings.batch_size, accumulate=settings.accumulate, total_steps=total_steps)


def _jsonable(d: dict) -> dict:
    return json.loads(json.dumps(d))


def export_bundle(checkpoint: dict, path: str | os.PathLike, half: bool = True, command: str | None = None) -> Path:
    """Write the model of a run checkpoint as the compact bundle ``from_pretrained`` loads
    (config, weights and the run's provenance, if it has one; ``half``: float16 weights;
    ``command``: the exporting command, recorded beside the provenance)."""
    from .pretrained import checkpoint_dict, save_checkpoint

    settings = RunSettings.from_dict(checkpoint["settings"])
    model, config = build_model(settings, checkpoint["config"])
    model.load_state_dict(checkpoint["model"])
    provenance = checkpoint.get("provenance")
    extra = {} if provenance is None else {"provenance": {**provenance, "export_command": command}}
    save_checkpoint(path, checkpoint_dict(model, config.to_dict(), half=half, **extra))
    return Path(path)


class LossMeter:
    """Running means of the loss terms since the last reset."""

    def __init__(self):
        self.sums: dict[str, float] = {}
        self.count = 0

    def add(self, losses: dict) -> None:
        for k, v in losses.items():
            self.sums[k] = self.sums.get(k, 0.0) + float(v)
        self.count += 1

    def means(self) -> dict[str, float]:
        return {k: v / max(1, self.count) for k, v in self.sums.items()}

    def text(self) -> str:
        return " ".join(f"{k} {v:.4g}" for k, v in self.means().items())


def total_steps_for(args: argparse.Namespace, checkpoint: dict | None, epoch_size: int, per_step: int) -> int:
    if args.steps is not None:
        return args.steps
    if args.epochs is not None:
        return max(1, math.ceil(args.epochs * epoch_size / per_step))
    return checkpoint["total_steps"] if checkpoint is not None else 1000


def main(argv: Sequence[str]) -> int:
    from .cli_util import check_outside, check_spares_inputs, check_weights_output
    from .provenance import command_line

    args = build_parser().parse_args(argv)
    command = command_line("structedit train", argv)
    run_dir = Path(args.out)
    check_spares_inputs([run_dir / CHECKPOINT], export=args.export)
    check_outside(args.data, out=args.out, export=args.export)
    check_weights_output(export=args.export)
    if args.export and args.data is None and not args.resume:
        checkpoint = run_dir / CHECKPOINT
        if not checkpoint.exists():
            raise InputError(f"{run_dir} has no {CHECKPOINT} to export")
        print(f"exported {export_bundle(read_run_checkpoint(checkpoint), args.export, not args.fp32, command)}")
        return 0
    for name in ("steps", "batch_size", "accumulate", "checkpoint_every", "log_every", "k", "neighbor_points",
                 "stop_after"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise InputError(f"--{name.replace('_', '-')} must be at least 1")
    if args.workers is not None and args.workers < 0:
        raise InputError("--workers must be 0 or more")

    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    device = process_device(args.device)
    if args.data is not None and not Path(args.data).is_dir():
        raise InputError(f"--data {args.data}: no such folder")
    dist_info = init_distributed(device)
    try:
        code = train(args, run_dir, dist_info, device, command)
        dist_info.barrier()  # no rank tears its connections down while another still writes (gloo aborts)
        return code
    finally:
        if dist_info.world > 1:
            import torch.distributed as dist

            dist.destroy_process_group()


def loader_workers(asked: int | None, world: int) -> int:
    """DataLoader workers of one process: ``asked``, or by default one where each of the ``world``
    processes has two or more CPUs (the batch building then overlaps the model: 1.3-1.5x the samples/s
    of none on 2 cores, ``benchmarks/train_throughput.py``), else none. A sample is a function of the
    seed and its number, so the workers change no batch."""
    if asked is not None:
        return asked
    return 1 if (os.cpu_count() or 1) // max(world, 1) >= 2 else 0


def train(args: argparse.Namespace, run_dir: Path, dist_info: DistInfo, device, command: str) -> int:
    import torch
    from torch.utils.data import DataLoader
    from tqdm import tqdm

    from .pairs import StepBatches

    checkpoint_path = check_run_dir(run_dir, args.resume, args.overwrite)
    checkpoint = read_run_checkpoint(checkpoint_path) if checkpoint_path else None
    settings = settings_for_run(args, checkpoint)
    if checkpoint is not None and checkpoint["world_size"] != dist_info.world:
        raise InputError(f"the checkpoint was written by {checkpoint['world_size']} processes, "
                         f"this run has {dist_info.world}")
    dist_info.barrier()  # every process has checked RUN_DIR before rank 0 writes to it
    rank0 = dist_info.rank == 0
    created = rank0 and not run_dir.exists()
    if rank0:
        run_dir.mkdir(parents=True, exist_ok=True)

    torch.manual_seed(settings.seed)
    try:
        samples, taxonomy = training_samples(settings, run_dir, dist_info, progress=rank0 and not args.quiet)
        model, config = build_model(settings, checkpoint["config"] if checkpoint else None, taxonomy)
    except BaseException:
        if created and not any(run_dir.iterdir()):  # bad data: no empty run folder left behind
            run_dir.rmdir()
        raise
    if settings.lr is None:
        settings.lr = getattr(config, "learning_rate", 1e-3)
    if settings.weight_decay is None:
        settings.weight_decay = getattr(config, "weight_decay", 1e-5)
    if device.type != "cpu":
        model.to(device)
    per_step = settings.batch_size * settings.accumulate * dist_info.world
    total = total_steps_for(args, checkpoint, samples.epoch_size(), per_step)
    optimizer, scheduler = make_optimizer(model, settings, total)
    step = 0
    if checkpoint is not None:
        model.load_state_dict(checkpoint["model"])
        optimizer.load_state_dict(checkpoint["optimizer"])
        scheduler.load_state_dict(checkpoint["scheduler"])
        if settings.schedule == "cosine":  # --steps may re-target the end: the lr of the new curve
            for group, base, factor in zip(optimizer.param_groups, scheduler.base_lrs, scheduler.lr_lambdas):
                group["lr"] = base * factor(scheduler.last_epoch)
        step = checkpoint["step"]
        set_rng_state(checkpoint["rng"][dist_info.rank], device)
    elif dist_info.rank > 0:
        torch.manual_seed(settings.seed * 1_000_003 + dist_info.rank)  # each process its own noise
    stop = total if args.stop_after is None else min(total, max(step, args.stop_after))
    provenance = run_provenance(settings, total, command, step, checkpoint) if rank0 else None

    loss_module = _loss_module(model)
    if dist_info.world > 1:
        from torch.nn.parallel import DistributedDataParallel

        loss_module = DistributedDataParallel(loss_module, find_unused_parameters=True)
    model_cls, _ = model_classes(settings.model)
    loader = DataLoader(samples, batch_sampler=StepBatches(step, stop, settings.batch_size, dist_info.rank,
                                                           dist_info.world, settings.accumulate),
                        collate_fn=model_cls.collate, num_workers=loader_workers(args.workers, dist_info.world),
                        generator=torch.Generator().manual_seed(settings.seed))

    log = (run_dir / LOG).open("a" if checkpoint else "w") if rank0 else None
    _log(log, f"{'resume at' if checkpoint else 'start'} step {step}/{total} world {dist_info.world} "
              f"settings {json.dumps(_jsonable(asdict(settings)))} config {json.dumps(_jsonable(config.to_dict()))}")
    params = [p for p in model.parameters() if p.requires_grad]
    bar = tqdm(total=total, initial=step, disable=not rank0 or args.quiet, desc=f"train {settings.model}-{settings.variant}",
               mininterval=1.0 if sys.stderr.isatty() else 30.0, dynamic_ncols=True)
    meter, shown, skipped = LossMeter(), LossMeter(), 0
    tick = time.perf_counter()
    model.train()
    micro_batches = iter(loader)
    for _ in range(step, stop):
        optimizer.zero_grad(set_to_none=True)
        losses = accumulate_gradients(loss_module, micro_batches, settings.accumulate, device)
        grad_norm = torch.nn.utils.clip_grad_norm_(params, settings.clip if settings.clip > 0 else float("inf"))
        if torch.isfinite(grad_norm):
            optimizer.step()
            skipped = 0
        else:  # grads are already averaged over processes, so every process skips alike
            skipped += 1
            _log(log, f"step {step + 1}: non-finite gradient, update skipped")
            if skipped >= 10:
                raise RuntimeError("10 non-finite gradients in a row; stopping (lower --lr or set --clip)")
        scheduler.step()
        step += 1
        meter.add(losses)
        shown.add(losses)
        bar.update(1)
        if rank0 and (step % 10 == 0 or step == total):
            bar.set_postfix_str(shown.text(), refresh=False)
            shown = LossMeter()
        if step % args.log_every == 0 or step == stop:
            now = time.perf_counter()
            rate = meter.count * per_step / max(now - tick, 1e-9)
            _log(log, f"step {step} lr {scheduler.get_last_lr()[0]:.4g} {meter.text()} "
                      f"grad_norm {float(grad_norm):.4g} samples/s {rate:.1f}")
            meter, tick = LossMeter(), now
        if step % args.checkpoint_every == 0 or step == stop:
            rng_states = gather_rng_states(device, dist_info)
            if rank0:
                save_run_checkpoint(run_dir / CHECKPOINT, settings=settings, config=config, model=model,
                                optimizer=optimizer, scheduler=scheduler, step=step, total_steps=total,
                                rng_states=rng_states, provenance=provenance)
    bar.close()
    if rank0:
        _log(log, f"{'done' if step == total else 'stopped'} at step {step}; checkpoint {run_dir / CHECKPOINT}")
        log.close()
        if args.export:
            bundle = export_bundle(read_run_checkpoint(run_dir / CHECKPOINT), args.export, not args.fp32, command)
            print(f"exported {bundle}")
    return 0


def accumulate_gradients(loss_module, micro_batches, count: int, device) -> dict[str, float]:
    """Backpropagate the next ``count`` micro-batches of ``micro_batches``, each loss weighted
    ``1 / count``; returns the loss terms averaged over them. Under DDP the gradients are
    all-reduced once, in the last backward (``no_sync`` before it)."""
    import contextlib

    sums: dict[str, float] = {}
    for micro in range(count):
        last = micro == count - 1
        sync = contextlib.nullcontext() if last or not hasattr(loss_module, "no_sync") else loss_module.no_sync()
        with sync:
            losses = loss_module(to_device(next(micro_batches), device))
            (losses["total"] / count).backward()
        for k, v in losses.items():
            sums[k] = sums.get(k, 0.0) + float(v.detach()) / count
    return sums


def _loss_module(model):
    """``model.loss`` as a module call (what DDP wraps)."""
    import torch

    class LossModule(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.model = model

        def forward(self, batch) -> dict:
            return self.model.loss(batch)

    return LossModule()


def _log(log, line: str) -> None:
    if log is not None:
        log.write(f"{time.strftime('%H:%M:%S')} {line}\n")
        log.flush()


if __name__ == "__main__":
    from .cli_util import run_cli

    sys.exit(run_cli("structedit train", main))
