"""k-nearest neighbourhoods of a dataset under the geometric or the structural distance.

The paper's N^g and N^s (k = 100 for training, 20 for testing): for each source shape, the k other
shapes of the same set nearest to it, nearest first, ties broken by index, the source itself
excluded. The normalising radius r_N is the mean distance of a source to its k neighbours (over
all sources); evaluation divides raw distances by it.

- ``metric="geo"``: ``geo_distance`` (symmetric). Points and k-d trees are made once per shape;
  the pairs i < j are visited in blocks of ``batch_size`` x ``batch_size`` and every distance
  serves both rows. Two shapes with the same leaf boxes get ``geo_distance``'s second draw for
  the later one (their distance is the sampling noise floor, not 0). ``backend="torch"`` computes each block as batched Chamfer distances on
  ``device`` (float32; the way to go with a GPU), ``backend="kdtree"`` with exact float64 k-d
  tree queries (the faster one on a CPU).
- ``metric="struct"``: the distance from a source s to a candidate t is ``struct_distance(t, s)``,
  the unmatched nodes divided by the node count of the neighbour t, as the original's
  ``compute_neighborhood_sd`` and the evaluation (which divides by the target's nodes). It is not
  symmetric. The bound ``|n_s - n_t| / n_t`` (matched nodes come in pairs) prunes candidates that
  cannot enter the top k; ``workers > 1`` spreads the sources over a process pool.
"""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .atomic import atomic_path
from .distances import GEO_POINTS, chamfer_of, sampled, struct_distance
from .errors import InputError
from .shape import Shape

METRICS = ("geo", "struct")


@dataclass(eq=False)
class Neighborhoods:
    """indices : (S, k) int64, the neighbours of each source, nearest first;
    distances : (S, k) float64, their distances; radius : r_N, the mean of ``distances``;
    metric : "geo" or "struct"; k : neighbours per source.
    """

    indices: np.ndarray
    distances: np.ndarray
    radius: float
    metric: str
    k: int

    def save(self, path: str | os.PathLike) -> None:
        """Write an .npz file atomically."""
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, indices=self.indices, distances=self.distances, radius=np.float64(self.radius),
                     metric=np.array(self.metric), k=np.int64(self.k))

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Neighborhoods":
        try:
            with np.load(path, allow_pickle=False) as z:
                nb = cls(z["indices"].astype(np.int64), z["distances"].astype(np.float64),
                         float(z["radius"]), str(z["metric"]), int(z["k"]))
        except (KeyError, ValueError) as e:
            raise InputError(f"{path}: not a neighbourhood file ({e})") from None
        if nb.indices.shape != nb.distances.shape or nb.indices.shape[1:] != (nb.k,) or nb.metric not in METRICS:
            raise InputError(f"{path}: inconsistent neighbourhood file")
        return nb


def knn_neighborhoods(shapes: Sequence[Shape], k: int, metric: str = "geo", batch_size: int = 64,
                      progress: bool = True, n_points: int = GEO_POINTS, seed: int = 0,
                      backend: str = "kdtree", device: str = "cpu", workers: int = 1) -> Neighborhoods:
    """The k nearest other shapes of every shape in ``shapes`` (see the module docstring)."""
    n = len(shapes)
    if metric not in METRICS:
        raise InputError(f"unknown metric {metric!r}: use 'geo' or 'struct'")
    if not 1 <= k < n:
        raise InputError(f"k must be in 1..{n - 1} for {n} shapes, got {k}")
    if metric == "geo":
        if backend not in ("kdtree", "torch"):
            raise InputError(f"unknown backend {backend!r}: use 'kdtree' or 'torch'")
        indices, distances = _geo_knn(shapes, k, batch_size, progress, n_points, seed, backend, device)
    else:
        indices, distances = _struct_knn(shapes, k, progress, workers)
    return Neighborhoods(indices, distances, float(distances.mean()), metric, k)


def fastest_backend(n_points: int) -> str:
    """The geo backend that is faster on a CPU for ``n_points`` per shape: batched torch Chamfer up to
    512 points (at 256, about 6,000 pairs/s against 1,000 on one core), exact k-d trees above."""
    return "torch" if n_points <= 512 else "kdtree"


def _top_k(cand_idx: np.ndarray, cand_dist: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the k smallest distances, ties by index. (R, C) -> (R, k), (R, k)."""
    order = np.lexsort((cand_idx, cand_dist), axis=-1)[:, :k]
    return np.take_along_axis(cand_idx, order, 1), np.take_along_axis(cand_dist, order, 1)


def _geo_knn(shapes, k, batch_size, progress, n_points, seed, backend, device):
    from tqdm import tqdm

    n = len(shapes)
    draws = [sampled(s, n_points, seed) for s in shapes]
    best_idx = np.full((n, k), -1, dtype=np.int64)
    best_dist = np.full((n, k), np.inf)
    starts = list(range(0, n, batch_size))
    blocks = [(a, b) for ai, a in enumerate(starts) for b in starts[ai:]]
    block_distances = _torch_block(draws, device) if backend == "torch" else _kdtree_block(draws)
    for a, b in tqdm(blocks, desc="geo neighbourhoods", disable=not progress):
        rows, cols = np.arange(a, min(a + batch_size, n)), np.arange(b, min(b + batch_size, n))
        d = block_distances(rows, cols)  # (R, C)
        for ii, jj in zip(*np.nonzero(_same_boxes(draws, rows, cols))):
            i, j = rows[ii], cols[jj]
            if i != j:  # identical leaf boxes: the later shape's second draw, as geo_distance
                d[ii, jj] = chamfer_of(draws[min(i, j)], sampled(shapes[max(i, j)], n_points, seed, draw=1))
        if a == b:
            d = np.where(rows[:, None] == cols[None], np.inf, d)
        for r, c, dd in ((rows, cols, d), (cols, rows, d.T)) if a != b else ((rows, cols, d),):
            idx = np.concatenate([best_idx[r], np.broadcast_to(c, (len(r), len(c)))], 1)
            best_idx[r], best_dist[r] = _top_k(idx, np.concatenate([best_dist[r], dd], 1), k)
    return best_idx, best_dist


def _same_boxes(draws, rows, cols) -> np.ndarray:
    """(R, C) bool: the two shapes have the same leaf boxes."""
    return np.array([[draws[i].key == draws[j].key for j in cols] for i in rows], dtype=bool).reshape(len(rows), len(cols))


def _kdtree_block(draws):
    """Block of exact geo distances from the per-shape points and k-d trees."""
    def block(rows, cols):
        d = np.empty((len(rows), len(cols)))
        done: dict[tuple[int, int], float] = {}  # a diagonal block holds (i, j) and (j, i)
        for ii, i in enumerate(rows):
            for jj, j in enumerate(cols):
                key = (min(i, j), max(i, j))
                if key not in done:
                    done[key] = 0.0 if i == j else chamfer_of(draws[i], draws[j])
                d[ii, jj] = done[key]
        return d
    return block


def _torch_block(draws, device, pairs_per_call: int = 16):
    """Block of geo distances as batched float32 Chamfer distances on ``device``."""
    import torch

    from .chamfer import chamfer

    points = torch.as_tensor(np.stack([s.points for s in draws]), dtype=torch.float32, device=device)  # (S, N, 3)

    def block(rows, cols):
        ii, jj = np.meshgrid(rows, cols, indexing="ij")
        ii, jj = torch.as_tensor(ii.ravel(), device=device), torch.as_tensor(jj.ravel(), device=device)
        out = []
        with torch.no_grad():
            for s in range(0, len(ii), pairs_per_call):
                out.append(chamfer(points[ii[s:s + pairs_per_call]], points[jj[s:s + pairs_per_call]]))
        return torch.cat(out).double().cpu().numpy().reshape(len(rows), len(cols))
    return block


_pool_shapes: Sequence[Shape] = ()  # the shapes and their node counts, set once per process
_pool_counts = np.zeros(0)


def _init_pool(shapes):
    global _pool_shapes, _pool_counts
    _pool_shapes = shapes
    _pool_counts = np.array([s.num_nodes() for s in shapes], dtype=np.float64)


def _struct_row(args) -> tuple[np.ndarray, np.ndarray]:
    """The k nearest neighbours of source ``i`` under the pruned structural distance."""
    i, k = args
    shapes, counts = _pool_shapes, _pool_counts
    bound = np.abs(counts[i] - counts) / counts
    bound[i] = np.inf
    order = np.lexsort((np.arange(len(shapes)), bound))
    found_idx, found_dist = [], []
    kth = np.inf
    for j in order:
        if bound[j] > kth or j == i:
            break
        found_idx.append(j)
        found_dist.append(struct_distance(shapes[j], shapes[i]))
        if len(found_dist) >= k:
            kth = np.partition(found_dist, k - 1)[k - 1]
    idx, dist = _top_k(np.array([found_idx]), np.array([found_dist]), k)
    return idx[0], dist[0]


def _struct_knn(shapes, k, progress, workers):
    from tqdm import tqdm

    jobs = [(i, k) for i in range(len(shapes))]
    if workers > 1:
        spawn = multiprocessing.get_context("spawn")  # fork can deadlock on torch's / OpenMP's locks
        with ProcessPoolExecutor(workers, spawn, initializer=_init_pool, initargs=(list(shapes),)) as pool:
            rows = list(tqdm(pool.map(_struct_row, jobs, chunksize=8), total=len(jobs),
                             desc="struct neighbourhoods", disable=not progress))
    else:
        _init_pool(shapes)
        try:
            rows = [_struct_row(job) for job in tqdm(jobs, desc="struct neighbourhoods", disable=not progress)]
        finally:
            _init_pool(())
    return np.stack([r[0] for r in rows]).astype(np.int64), np.stack([r[1] for r in rows])
