"""Test trees for the core tests: random shapes that follow the synthetic taxonomy, and edits."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from structedit.quaternion import quat_canonical, quat_mul
from structedit.shape import MAX_CHILDREN, Part, Shape
from structedit.taxonomy import load_taxonomy

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"  # ../shared beside the checkout
EXAMPLE = REAL / "structurenet_example" / "example_boxshape.json"
PARTNET_LISTS = REAL / "partnet_label_hierarchies"
needs_real_data = pytest.mark.skipif(not EXAMPLE.exists(), reason="../shared/data/real is not beside this checkout")
SYNTHETIC = load_taxonomy("synthetic")


def random_quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def random_box(rng: np.random.Generator) -> np.ndarray:
    """(10,) box: centre in [-1, 1]^3, sizes in [0.05, 1], a uniformly random rotation."""
    return np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(0.05, 1, 3), random_quat(rng)])


def random_part(rng: np.random.Generator, path: str = "chair", max_children: int = 5) -> Part:
    """A random subtree whose labels follow the synthetic taxonomy's allowed children."""
    allowed = [SYNTHETIC.paths[i] for i in SYNTHETIC.child_ids(path)]
    children = []
    if allowed and rng.random() > 0.1:  # internal labels are sometimes leaves of the tree
        for _ in range(int(rng.integers(0, max_children + 1))):
            children.append(random_part(rng, allowed[int(rng.integers(len(allowed)))], max_children))
    return Part(path.rsplit("/", 1)[-1], random_box(rng), children[:MAX_CHILDREN], int(rng.integers(100)))


def random_shape(rng: np.random.Generator, max_children: int = 5) -> Shape:
    return Shape(random_part(rng, "chair", max_children), SYNTHETIC, "random")


def random_edit(shape: Shape, rng: np.random.Generator, n_edits: int = 4) -> Shape:
    """A copy of ``shape`` after random edits: move/resize/rotate parts, delete or add subtrees,
    swap siblings. The root label never changes."""
    out = shape.copy()
    for _ in range(n_edits):
        nodes = list(out.walk())
        path, part = nodes[int(rng.integers(len(nodes)))]
        kind = rng.integers(6)
        if kind == 0:
            part.box = part.box + np.concatenate([rng.normal(0, 0.1, 3), np.zeros(7)])
        elif kind == 1:
            part.box[3:6] = np.maximum(part.box[3:6] + rng.normal(0, 0.1, 3), 0.01)
        elif kind == 2:
            part.box[6:] = quat_canonical(quat_mul(random_quat(rng), part.box[6:]))
        elif kind == 3 and part.children:
            del part.children[int(rng.integers(len(part.children)))]
        elif kind == 4 and SYNTHETIC.child_ids(path) and len(part.children) < MAX_CHILDREN:
            allowed = [SYNTHETIC.paths[i] for i in SYNTHETIC.child_ids(path)]
            part.children.append(random_part(rng, allowed[int(rng.integers(len(allowed)))], 3))
        elif kind == 5 and len(part.children) > 1:
            i, j = rng.choice(len(part.children), 2, replace=False)
            part.children[i], part.children[j] = part.children[j], part.children[i]
    return out


def box(center=(0, 0, 0), size=(1, 1, 1), quat=(1, 0, 0, 0)) -> np.ndarray:
    return np.concatenate([center, size, quat]).astype(np.float64)


def small_chair(n_legs: int = 4) -> Shape:
    """A hand-made chair: seat, back (one surface), base with ``n_legs`` legs; 6 + n_legs nodes."""
    legs = [Part("leg", box((0.3 * (i % 2) - 0.15, -0.4, 0.3 * (i // 2) - 0.15), (0.05, 0.4, 0.05)))
            for i in range(n_legs)]
    root = Part("chair", box((0, 0, 0), (0.6, 1.2, 0.6)), [
        Part("chair_back", box((0, 0.4, -0.25), (0.6, 0.6, 0.1)),
             [Part("back_surface", box((0, 0.4, -0.25), (0.6, 0.6, 0.1)),
                   [Part("back_single_surface", box((0, 0.4, -0.25), (0.6, 0.6, 0.1)))])]),
        Part("chair_seat", box((0, -0.1, 0), (0.6, 0.1, 0.6))),
        Part("chair_base", box((0, -0.4, 0), (0.4, 0.4, 0.4)), legs),
    ])
    return Shape(root, SYNTHETIC, "small_chair")
