"""The image encoder's training set: randomised renders of training shapes and their target codes.

``pick_shapes`` draws a seeded subset of a dataset split (uniform over its (kind, id) entries, so
the kinds keep the split's proportions). ``render_set`` makes ``views`` randomised renders per shape
(``augment.render_augmented``); render ``j`` of shape ``i`` is a pure function of (seed, i, j), so a
cache rebuilt with the same settings is identical. ``load_or_render`` keeps the renders in one
uncompressed uint8 ``.npz`` beside a JSON description of the shapes and settings that made it.
``shape_codes`` encodes the shapes with the frozen StructureNet (the regression targets).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Protocol, Sequence

import numpy as np
import torch

from structedit.atomic import atomic_path
from structedit.errors import InputError
from structedit.shape import Shape

from .augment import TRAIN_VIEWS, render_augmented


class ShapeCodec(Protocol):
    """What the encoder needs of a StructureNet: shapes -> (B, D) codes and back."""

    def encode(self, shapes: list[Shape]) -> torch.Tensor: ...
    def decode(self, z: torch.Tensor) -> list[Shape]: ...


def pick_shapes(dataset, max_shapes: int | None, seed: int) -> tuple[list[str], list[Shape]]:
    """Seeded subset of a ``ShapeDataset`` split: keys ``"kind/id"`` and shapes, in entry order."""
    entries = dataset.entries()
    if max_shapes is not None and max_shapes < len(entries):
        chosen = np.sort(np.random.default_rng(seed).choice(len(entries), max_shapes, replace=False))
        entries = [entries[i] for i in chosen]
    return [f"{k}/{i}" for k, i in entries], [dataset.load(k, i) for k, i in entries]


def render_set(shapes: Sequence[Shape], views: int, size: int, seed: int,
               progress: Callable | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``views`` randomised renders per shape -> images (S*views, size, size, 3) uint8 and the
    shape index (S*views,) of each image; ``progress`` wraps the shape iterator (e.g. tqdm)."""
    images = np.empty((len(shapes) * views, size, size, 3), dtype=np.uint8)
    order = range(len(shapes)) if progress is None else progress(range(len(shapes)))
    for i in order:
        for j in range(views):
            rng = np.random.default_rng([seed, i, j])
            images[i * views + j] = render_augmented(shapes[i], rng, size, render_size=size * 4 // 3,
                                                     views=TRAIN_VIEWS)
    return images, np.repeat(np.arange(len(shapes)), views)


def load_or_render(path: str | Path, keys: list[str], shapes: Sequence[Shape], views: int, size: int, seed: int,
                   progress: Callable | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Renders from the cache ``path`` when it was made of the same shapes (``shapes_digest``: the
    same keys of another folder are other shapes) with the same settings, else rendered and written
    there (atomically)."""
    path = Path(path)
    settings = {"keys": keys, "shapes": shapes_digest(shapes), "views": views, "size": size, "seed": seed,
                "format": "imaging-renders/1"}
    if path.is_file():
        try:
            with np.load(path) as data:
                cached = json.loads(str(data["settings"]))
                if cached == settings:
                    return data["images"], data["shape_index"]
        except (ValueError, KeyError, OSError, EOFError):  # not a cache of these renders: never written over
            raise InputError(f"{path}: not a render cache of imaging.train; name a new file or a cache") from None
        if not isinstance(cached, dict) or cached.get("format") != settings["format"]:
            raise InputError(f"{path}: not a render cache of imaging.train; name a new file or a cache")
    images, shape_index = render_set(shapes, views, size, seed, progress)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, images=images, shape_index=shape_index, settings=np.array(json.dumps(settings)))
    return images, shape_index


def shapes_digest(shapes: Sequence[Shape]) -> str:
    """SHA-256 of the shapes' label paths and boxes (to 1e-6), in order: what their renders show."""
    import hashlib

    digest = hashlib.sha256()
    for shape in shapes:
        for path, part in shape.walk():
            digest.update(path.encode())
            digest.update(np.round(part.box, 6).astype(np.float64).tobytes())
    return digest.hexdigest()


@torch.no_grad()
def shape_codes(model: ShapeCodec, shapes: Sequence[Shape], batch_size: int = 256) -> torch.Tensor:
    """(S, D) float32 codes of the shapes under the frozen model."""
    chunks = [model.encode(list(shapes[i:i + batch_size])) for i in range(0, len(shapes), batch_size)]
    return torch.cat(chunks).float()
