"""The sampling noise floor of geo_distance and its independence of child order, on test shapes.

    python benchmarks/geo_noise_floor.py --data /work/data/synth --per-kind 50

For the first ``--per-kind`` distinct test shapes of each kind (round-robin over the test sources,
as ``structedit evaluate``): geo_distance of a shape to a copy (the floor: two independent 2048-point
samples), to a copy with every node's children in a random order, and to the nearest of its block's
other variants; and the shared-seed distance the toolkit used before (both shapes sampled with
seed 0 in pre-order), for the copy and the permuted copy. Appended to RESULTS.md.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from results import append_result  # noqa: E402


def shared_seed_distance(a, b, n_points: int = 2048) -> float:
    """The former geo_distance: both shapes' leaf boxes in pre-order, sampled with seed 0."""
    from scipy.spatial import cKDTree

    from structedit.box import sample_box_surfaces

    pa = sample_box_surfaces(a.leaf_boxes(), n_points, 0)[0]
    pb = sample_box_surfaces(b.leaf_boxes(), n_points, 0)[0]
    return 0.5 * float(cKDTree(pb).query(pa)[0].mean() + cKDTree(pa).query(pb)[0].mean())


def permuted(shape, rng):
    out = shape.copy()
    for part in out.parts():
        part.children = [part.children[i] for i in rng.permutation(len(part.children))]
    return out


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", required=True)
    p.add_argument("--per-kind", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    from structedit.datasets import SynthDataset
    from structedit.distances import geo_distance
    from structedit.evaluate import EvalSet

    data = SynthDataset(args.data, "test")
    test = EvalSet.from_data(data, data.kinds, 20, args.seed)
    rng = np.random.default_rng(args.seed)
    rows = ["| kind | shapes | copy | permuted copy | nearest other variant | shared seed: copy | shared seed: permuted copy |",
            "|---|---:|---:|---:|---:|---:|---:|"]
    for kind in data.kinds:
        cols = [[] for _ in range(5)]
        for s in test.sources[kind][:args.per_kind]:
            shape = data.load(kind, s)
            perm = permuted(shape, rng)
            cols[0].append(geo_distance(shape, shape.copy()))
            cols[1].append(geo_distance(shape, perm))
            cols[2].append(min(geo_distance(shape, n) for n in test.load(kind, test.neighbors(kind, s))))
            cols[3].append(shared_seed_distance(shape, shape.copy()))
            cols[4].append(shared_seed_distance(shape, perm))
        cells = " | ".join(f"{np.mean(c):.4f}" for c in cols)
        rows.append(f"| {kind} | {len(cols[0])} | {cells} |")
    note = ("\n\nMeans of geo_distance (2048 points per shape, not squared). The copy and the permuted copy "
            "are the same shape: the toolkit now gives both the noise floor of two independent samples (as "
            "the paper's unseeded sampling); the shared seed gave 0 for the copy and the floor for the "
            "permuted copy.")
    append_result("geo_distance: sampling noise floor and child order", None, "\n".join(rows) + note)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
