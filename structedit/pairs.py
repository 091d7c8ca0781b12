"""Training samples: shapes and (source, delta) pairs, each a pure function of (seed, sample number).

Sample number ``n`` of a run always draws the same item, whatever the number of DataLoader
workers, the process count of a data-parallel run, or where a resumed run restarts: step ``s``
of a run with ``W`` processes, ``B`` items per micro-batch and ``A`` micro-batches per step
(gradient accumulation) gives process ``rank`` the micro-batches ``m < A`` of samples
``((s * W + rank) * A + m) * B + j`` for ``j < B`` (``StepBatches``). So resuming needs no sampler
state, and a process's ``A`` micro-batches of ``B`` are the samples of its one batch of ``A * B``:
every step sees the same samples whatever ``A`` (and, per step, whatever ``W`` at equal ``W * A * B``).

- ``ShapeSamples``: single shapes (StructureNet), every epoch a fresh permutation of all shapes.
- ``NeighborhoodPairs``: pairs ``(S_i, S_j - S_i)`` with ``S_j`` drawn uniformly from the k-NN
  neighbourhood of ``S_i``; every epoch visits each source once, in a fresh order (as the
  original's PartNet loader).
- ``SyntheticBlockPairs``: the paper's synthetic neighbourhoods: a kind uniformly, then a source
  (a block of 96 variants) uniformly, then two variants of the block uniformly (the same variant
  twice is allowed, as in the original, so some deltas are the identity).

The deltas are computed in ``__getitem__``, i.e. in the DataLoader workers.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from torch.utils.data import Dataset, Sampler

from .delta import ShapeDelta, compute_delta
from .errors import InputError
from .shape import Shape


def epoch_order(seed: int, epoch: int, count: int) -> np.ndarray:
    """(count,) permutation of ``range(count)`` used for ``epoch`` of a run seeded by ``seed``."""
    return np.random.default_rng([seed, epoch, 0]).permutation(count)


class _EpochPermutation:
    """Sample number -> item index, visiting every item once per epoch (cached per process)."""

    def __init__(self, seed: int, count: int):
        if count == 0:
            raise InputError("no training shapes")
        self.seed, self.count = seed, count
        self._epoch, self._order = -1, np.empty(0, dtype=np.int64)

    def __call__(self, n: int) -> int:
        epoch = n // self.count
        if epoch != self._epoch:
            self._epoch, self._order = epoch, epoch_order(self.seed, epoch, self.count)
        return int(self._order[n % self.count])


class ShapeCatalog:
    """The shapes of some kinds of a ``SynthDataset`` as one flat sequence, loaded on demand."""

    def __init__(self, data, kinds: Sequence[str]):
        self.data = data
        self.keys = [(kind, shape_id) for kind in kinds for shape_id in data.ids(kind)]

    def __len__(self) -> int:
        return len(self.keys)

    def __getitem__(self, i: int) -> Shape:
        return self.data.load(*self.keys[i])


class ShapeSamples(Dataset):
    """Sample number -> ``Shape``, a fresh permutation of ``shapes`` every epoch."""

    def __init__(self, shapes: Sequence[Shape], seed: int = 0):
        self.shapes = shapes
        self._index = _EpochPermutation(seed, len(shapes))

    def epoch_size(self) -> int:
        return len(self.shapes)

    def __getitem__(self, n: int) -> Shape:
        return self.shapes[self._index(n)]


class NeighborhoodPairs(Dataset):
    """Sample number -> ``(S_i, compute_delta(S_i, S_j))`` with ``S_j`` a random k-NN neighbour.

    shapes : the training shapes (a sequence; a ``ShapeCatalog`` loads them lazily);
    neighbors : (S, k) int, indices into ``shapes`` of each shape's neighbours (itself excluded).
    """

    def __init__(self, shapes: Sequence[Shape], neighbors: np.ndarray, seed: int = 0):
        neighbors = np.asarray(neighbors, dtype=np.int64)
        if neighbors.ndim != 2 or len(neighbors) != len(shapes) or neighbors.shape[1] == 0:
            raise ValueError(f"neighbors must be ({len(shapes)}, k>0) indices, got {neighbors.shape}")
        self.shapes, self.neighbors, self.seed = shapes, neighbors, seed
        self._index = _EpochPermutation(seed, len(shapes))

    def epoch_size(self) -> int:
        return len(self.shapes)

    def __getitem__(self, n: int) -> tuple[Shape, ShapeDelta]:
        i = self._index(n)
        row = self.neighbors[i]
        j = int(row[np.random.default_rng([self.seed, n, 1]).integers(len(row))])
        source = self.shapes[i]
        return source, compute_delta(source, self.shapes[j])


class SyntheticBlockPairs(Dataset):
    """Sample number -> ``(S_a, compute_delta(S_a, S_b))`` for two variants of one synthetic block.

    ``data`` is a ``SynthDataset`` (its split's shapes); blocks are grouped by ``data.source(id)``.
    """

    def __init__(self, data, kinds: Sequence[str], seed: int = 0):
        self.data, self.seed = data, seed
        self.kinds = list(kinds)
        self.blocks: dict[str, list[list[str]]] = {}
        for kind in self.kinds:
            groups: dict[int, list[str]] = {}
            for shape_id in data.ids(kind):
                groups.setdefault(data.source(shape_id), []).append(shape_id)
            if not groups:
                raise InputError(f"no {kind} shapes in the training split")
            self.blocks[kind] = [groups[s] for s in sorted(groups)]

    def epoch_size(self) -> int:
        return sum(len(b) for blocks in self.blocks.values() for b in blocks)

    def draw(self, n: int) -> tuple[str, str, str]:
        """(kind, source id, partner id) of sample ``n``."""
        rng = np.random.default_rng([self.seed, n, 2])
        kind = self.kinds[rng.integers(len(self.kinds))]
        blocks = self.blocks[kind]
        block = blocks[rng.integers(len(blocks))]
        a, b = rng.integers(len(block), size=2)
        return kind, block[a], block[b]

    def __getitem__(self, n: int) -> tuple[Shape, ShapeDelta]:
        kind, a, b = self.draw(n)
        source = self.data.load(kind, a)
        return source, compute_delta(source, self.data.load(kind, b))


class StepBatches(Sampler):
    """Micro-batches of sample numbers for steps ``start .. stop - 1`` of process ``rank`` of ``world``:
    ``accumulate`` consecutive micro-batches of ``batch_size`` per step (see the module docstring)."""

    def __init__(self, start: int, stop: int, batch_size: int, rank: int = 0, world: int = 1, accumulate: int = 1):
        self.start, self.stop, self.batch_size, self.rank, self.world = start, stop, batch_size, rank, world
        self.accumulate = accumulate

    def __len__(self) -> int:
        return max(0, self.stop - self.start) * self.accumulate

    def __iter__(self):
        for step in range(self.start, self.stop):
            for micro in range(self.accumulate):
                first = ((step * self.world + self.rank) * self.accumulate + micro) * self.batch_size
                yield list(range(first, first + self.batch_size))
