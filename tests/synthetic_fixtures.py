"""Shared helpers of the synthetic-dataset and dataset-reader tests."""
from __future__ import annotations

import atexit
import functools
import itertools
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

from structedit.quaternion import quat_to_matrix

TINY_SOURCES = 5  # 3 train + 2 test sources: the fewest that give transfer tuples
TINY_TUPLES = 40
TINY_KINDS = ("chair", "stool")  # a cross-kind column without the cost of a third kind


def corners(box: np.ndarray) -> np.ndarray:
    """(10,) box -> (8, 3) corners, computed independently of the generator's own helper."""
    axes = quat_to_matrix(box[6:10] / np.linalg.norm(box[6:10]))  # columns: box axes
    signs = np.array(list(itertools.product((-1, 1), repeat=3))) / 2
    return box[:3] + (signs * box[3:6]) @ axes.T


@functools.lru_cache(maxsize=None)
def tiny_dataset() -> Path:
    """A dataset of 5 sources x 96 variants x 2 kinds written once per test session (2 workers)."""
    from structedit.synthetic.writer import write_dataset

    root = Path(tempfile.mkdtemp(prefix="synth_tiny_"))
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    write_dataset(root / "set", TINY_SOURCES, seed=0, kinds=TINY_KINDS, workers=2, tuples_per_column=TINY_TUPLES, progress=False)
    return root / "set"


@pytest.fixture
def one_torch_thread():
    """Run a test with one torch thread (tiny matrices are far slower with several on a busy machine)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
