"""``structedit evaluate --task image --data DIR --json OUT [--limit N]``: images -> structure errors.

Each test shape of a synthetic or StructureNet folder's test split is rendered once (seeded) from a viewpoint never
used in training and three methods predict a ``Shape`` from the image:

- ``encoder``: ``ImageToStructure.predict`` (crop by the border colour, encode, decode);
- ``nearest``: the training shape whose image is nearest to the test image (L2 between 32 x 32 grey
  crops, each standardised to zero mean and unit norm), over a gallery of ``--gallery`` distinct
  training shapes per kind with ``--gallery-views`` training-range views each, drawn the same way;
- ``ceiling``: StructureNet's own reconstruction of the true shape (decode(encode(true))).

Viewpoints (``--views``): ``unseen`` (default) draws elevations of 40-50 degrees, above every
training view (``augment.TEST_VIEWS``; training: -5..35); ``training`` draws fresh cameras from the
training ranges. Appearance (``--style``): ``random`` (default) is the training randomisation
(``augment.render_augmented``: colours, textures, light, background, part geometry, blur, noise)
with seeds no training image used; ``clean`` is grey shaded boxes on white (a plain product photo).

Errors: ``geo_distance(true, predicted)`` and ``struct_distance(true, predicted)`` (unmatched nodes
over the true tree's), averaged over the shapes. Shapes are the distinct shapes of each kind's test
split (sofas and stools repeat variants) in a seeded order; ``--limit N`` takes the first N of each
kind. The JSON is ``{method: {"geo", "st": float, "geo_ci", "st_ci": [low, high], "n": shapes}}`` (bootstrap
95% intervals); a markdown table is printed.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from structedit.errors import InputError
from structedit.shape import Shape

from .augment import TEST_VIEWS, TRAIN_VIEWS, ViewRange, render_augmented
from .image_io import crop_to_foreground

VIEWS = {"unseen": TEST_VIEWS, "training": TRAIN_VIEWS}
STYLES = ("random", "clean")
EVAL_SIZE = 128  # side of the test renders
DESCRIPTOR_SIZE = 32
RESAMPLES = 1000  # bootstrap resamples of the test shapes


def distinct_entries(dataset, limit: int | None, seed: int) -> list[tuple[str, str]]:
    """(kind, id) of the distinct shapes of each kind, seeded order, the first ``limit`` per kind."""
    rng = np.random.default_rng(seed)
    chosen = []
    for kind in dataset.kinds:
        ids = dataset.ids(kind)
        if hasattr(dataset, "first_identical"):  # a synthetic folder's sofas and stools repeat variants
            ids = [i for i in ids if dataset.first_identical(kind, i) == i]
        ids = [ids[j] for j in rng.permutation(len(ids))]
        chosen += [(kind, i) for i in ids[:limit]]
    return chosen


def test_render(shape: Shape, rng: np.random.Generator, views: ViewRange, style: str = "random",
                size: int = EVAL_SIZE) -> np.ndarray:
    """(size, size, 3) uint8 image of ``shape`` from a view drawn from ``views``: the training
    randomisation (``style="random"``) or grey shaded boxes on white (``"clean"``)."""
    from .render import render_shape

    if style == "random":
        return render_augmented(shape, rng, size, render_size=size * 4 // 3, views=views)
    if style == "clean":
        return render_shape(shape, views.sample(rng), size, colors="shaded", edges=False, supersample=1)
    raise InputError(f"unknown style {style!r}: use one of {', '.join(STYLES)}")


def image_descriptor(images: np.ndarray) -> np.ndarray:
    """(N, H, W, 3) uint8 -> (N, 32*32) grey crops, zero mean and unit norm per image."""
    grey = np.stack([crop_to_foreground(im, DESCRIPTOR_SIZE).mean(-1).ravel() for im in images])
    grey -= grey.mean(1, keepdims=True)
    return grey / np.maximum(np.linalg.norm(grey, axis=1, keepdims=True), 1e-9)


def nearest_shapes(query: np.ndarray, gallery: np.ndarray, gallery_shape: np.ndarray) -> np.ndarray:
    """Index of the shape of the nearest gallery descriptor for each query. (Q, F), (G, F), (G,) -> (Q,)."""
    d = (query ** 2).sum(1)[:, None] - 2 * query @ gallery.T + (gallery ** 2).sum(1)[None]
    return gallery_shape[d.argmin(1)]


def shape_errors(truth: Sequence[Shape], predicted: Sequence[Shape]) -> dict[str, np.ndarray]:
    """{"geo", "st"}: (n,) geo_distance and struct_distance of each true shape to its prediction."""
    from structedit.distances import geo_distance, struct_distance

    return {"geo": np.array([geo_distance(t, p) for t, p in zip(truth, predicted)]),
            "st": np.array([struct_distance(t, p) for t, p in zip(truth, predicted)])}


def evaluate(model, test_shapes: Sequence[Shape], gallery_shapes: Sequence[Shape], seed: int = 0,
             views: str = "unseen", style: str = "random", gallery_views: int = 2, batch_size: int = 64,
             progress: Callable = lambda it, **kw: it, resamples: int = RESAMPLES) -> dict[str, dict]:
    """{method: {"geo", "st", "geo_ci", "st_ci", "n"}}: the three methods' mean errors with bootstrap
    95% intervals (the same resamples of the test shapes for each method); ``model`` is an
    ``ImageToStructure``. Seeds are offset by 10^6 so that no render shares a random stream with a
    training render (seeded by small integers)."""
    from structedit.evaluate import summarize

    if views not in VIEWS:
        raise InputError(f"unknown views {views!r}: use one of {', '.join(VIEWS)}")
    base = 10 ** 6 + seed
    images = np.stack([test_render(s, np.random.default_rng([base, 0, i]), VIEWS[views], style)
                       for i, s in enumerate(progress(test_shapes, desc="test renders"))])
    gallery = np.stack([test_render(s, np.random.default_rng([base, 1, i, v]), TRAIN_VIEWS, style)
                        for i, s in enumerate(progress(gallery_shapes, desc="gallery renders"))
                        for v in range(gallery_views)])
    owner = np.repeat(np.arange(len(gallery_shapes)), gallery_views)
    nearest = nearest_shapes(image_descriptor(images), image_descriptor(gallery), owner)
    encoded = []
    for i in progress(range(0, len(images), batch_size), desc="encoder"):
        encoded += model.predict_batch(list(images[i:i + batch_size]))
    ceiling = []
    for i in range(0, len(test_shapes), batch_size):
        ceiling += model.structurenet.reconstruct(list(test_shapes[i:i + batch_size]))
    units = {"encoder": shape_errors(test_shapes, encoded),
             "nearest": shape_errors(test_shapes, [gallery_shapes[j] for j in nearest]),
             "ceiling": shape_errors(test_shapes, ceiling)}
    summary = summarize({m: {"test": errors} for m, errors in units.items()}, resamples, seed)
    return {m: summary[m]["test"] for m in units}


def markdown_table(results: dict[str, dict]) -> str:
    rows = ["| method | geo (95% interval) | st (95% interval) |", "|---|---|---|"]
    rows += [f"| {m} | " + " | ".join(f"{r[k]:.4f} ({r[k + '_ci'][0]:.4f}-{r[k + '_ci'][1]:.4f})" for k in ("geo", "st"))
             + " |" for m, r in results.items()]
    return "\n".join(rows)


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_alias, add_device_option, make_parser, positive_int, seed_value

    p = make_parser("structedit evaluate --task image", __doc__.split("\n\n")[0])
    p.add_argument("--task", default="image", choices=["image"], help="accepted and ignored")
    p.add_argument("--data", required=True,
                   help="a `structedit synth` folder or a StructureNet folder (<cat>_hier/*.json, train/test lists)")
    p.add_argument("--json", required=True, help="results file to write")
    p.add_argument("--limit", type=int, default=None, help="test shapes per kind (default: all distinct)")
    p.add_argument("--image-encoder", default="image_encoder", help="image encoder weights: bundled name or path")
    add_alias(p, "--weights", "--image-encoder")
    p.add_argument("--structurenet", help="StructureNet weights (default: the encoder's target)")
    p.add_argument("--views", default="unseen", choices=list(VIEWS), help="test viewpoints: unseen, elevations of 40-50 degrees, above every training view; training, fresh cameras from the training ranges (-5..35)")
    p.add_argument("--style", default="random", choices=list(STYLES), help="test and gallery appearance")
    p.add_argument("--gallery", type=positive_int, default=1000, help="distinct training shapes per kind for `nearest`")
    p.add_argument("--gallery-views", type=positive_int, default=2, help="renders per gallery shape")
    p.add_argument("--seed", type=seed_value, default=0, help="seed of the shapes' pick and the views")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument("--bootstrap", type=positive_int, default=RESAMPLES,
                   help="bootstrap resamples of the test shapes for the 95%% intervals")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_device_option(p)
    return p


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    if args.limit is not None and args.limit < 1:
        raise InputError(f"--limit must be at least 1, got {args.limit}")
    import torch
    from tqdm import tqdm

    from structedit.atomic import atomic_write_text
    from structedit.cli_util import check_outside, check_spares_inputs, resolve_device
    from structedit.datasets import open_split

    check_outside(args.data, json=args.json)
    check_spares_inputs([w for w in (args.image_encoder, args.structurenet) if w and Path(w).is_file()], json=args.json)

    from .image_to_structure import ImageToStructure

    device = resolve_device(args.device)
    if args.threads:
        torch.set_num_threads(args.threads)
    test, train = open_split(args.data, "test"), open_split(args.data, "train")
    test_shapes = [test.load(k, i) for k, i in distinct_entries(test, args.limit, args.seed)]
    gallery_shapes = [train.load(k, i) for k, i in distinct_entries(train, args.gallery, args.seed + 1)]
    if not test_shapes:
        raise InputError(f"{args.data}: the test split is empty")
    model = ImageToStructure.from_pretrained(args.image_encoder, args.structurenet).to(device)
    speaks, have = model.structurenet.taxonomy.name, test.taxonomy.name
    if speaks != have:
        raise InputError(f"{args.data}: its shapes are in the {have} vocabulary and the encoder's StructureNet in "
                         f"{speaks}: pass an encoder trained on shapes of the data's labels")
    results = evaluate(model, test_shapes, gallery_shapes, args.seed, args.views, args.style, args.gallery_views,
                       progress=lambda it, **kw: tqdm(it, mininterval=10, disable=args.quiet, **kw),
                       resamples=args.bootstrap)
    atomic_write_text(args.json, json.dumps(results, indent=1))
    print(f"{len(test_shapes)} test shapes, {args.views} views, {args.style} style, "
          f"gallery of {len(gallery_shapes)} training shapes x {args.gallery_views} views")
    print(markdown_table(results))
    return 0


if __name__ == "__main__":
    import sys

    from structedit.cli_util import run_cli

    sys.exit(run_cli("structedit evaluate --task image", main))
