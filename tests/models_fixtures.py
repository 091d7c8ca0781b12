"""Small random shapes of the synthetic taxonomy for the model tests (no dataset needed).

Import ``one_thread`` into a test module to run its tests on one torch thread.
"""
from __future__ import annotations

import numpy as np
import pytest
import torch

from structedit.delta import compute_delta
from structedit.shape import Part, Shape
from structedit.taxonomy import load_taxonomy

# label -> (child label, min count, max count); labels not listed are leaves
GRAMMAR = {
    "chair": [("chair_back", 0, 1), ("chair_arm", 0, 2), ("chair_base", 0, 1), ("chair_seat", 1, 1)],
    "chair_back": [("back_surface", 1, 1), ("back_frame", 0, 1)],
    "back_surface": [("back_surface_vertical_bar", 0, 3), ("back_single_surface", 0, 1)],
    "back_frame": [("back_frame_vertical_bar", 1, 2), ("back_frame_horizontal_bar", 0, 1)],
    "chair_arm": [("armrest", 1, 1), ("armsupport", 0, 2)],
    "chair_base": [("leg", 1, 4), ("bar_stretcher", 0, 2)],
}


def random_box(rng: np.random.Generator) -> np.ndarray:
    quat = np.array([1.0, *rng.normal(0, 0.2, 3)])
    return np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(0.05, 0.5, 3), quat / np.linalg.norm(quat)])


def random_part(label: str, rng: np.random.Generator) -> Part:
    children = []
    for child, lo, hi in GRAMMAR.get(label, []):
        children += [random_part(child, rng) for _ in range(rng.integers(lo, hi + 1))]
    if label in GRAMMAR and not children and label != "chair":
        children = [random_part(GRAMMAR[label][0][0], rng)]
    return Part(label, random_box(rng), children)


def random_shape(seed: int) -> Shape:
    rng = np.random.default_rng(seed)
    return Shape(random_part("chair", rng), load_taxonomy("synthetic"), f"random{seed}")


def random_pairs(n: int, seed: int = 0):
    """n (source, delta) pairs between random shapes."""
    pairs = []
    for i in range(n):
        a, b = random_shape(seed + 2 * i), random_shape(seed + 2 * i + 1)
        pairs.append((a, compute_delta(a, b)))
    return pairs


@pytest.fixture(autouse=True)
def one_thread():
    """Tiny models run fastest (and steadiest on a shared machine) on one thread."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
