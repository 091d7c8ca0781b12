"""Rotation invariance of the segmentation: per-point label agreement under turns about the up axis.

For every test cloud (``real_inputs``: held-out synthetic shapes with scan-like noise, meshes built
with trimesh and sampled, the real PartNet chair), the semantic label of each point
(``PartSegmenter.segment``, the pipeline's 3 passes) is compared with the label of the same point
in copies of the cloud
- turned 90, 180 and 270 degrees about the up axis (goal: agreement >= 0.90), with the yaw search
  (the default) and, for comparison, without it (``yaw=0``: the cloud as given, the behaviour
  before the search);
- given with z up (``points @ up_matrix("z")``) and read with ``--up z``, as is and turned by a
  random yaw about z (goal >= 0.95).
Reported per source (mean over its clouds), with the share of turned copies whose label agreement
is below 0.9. Nothing here is fitted or tuned.

``python benchmarks/rotation_invariance.py [--data /work/data/synth --per-kind 8 --meshes 10]``
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from real_inputs import mesh_furniture, real_chair, synthetic_test_clouds  # noqa: E402
from results import append_result  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default="/work/data/synth")
    p.add_argument("--per-kind", type=int, default=8, help="synthetic test clouds per kind")
    p.add_argument("--meshes", type=int, default=10, help="mesh chairs (a third as many stools and sofas)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from pipeline.edit_pipeline import SEGMENT_PASSES
    from segmentation.orientation import up_matrix, yaw_matrix
    from segmentation.segmenter import PartSegmenter

    torch.set_num_threads(1)
    segmenter = PartSegmenter.from_pretrained()
    segmenter.passes = SEGMENT_PASSES
    sources = {**synthetic_test_clouds(args.data, args.per_kind, args.seed), **mesh_furniture(args.meshes, args.seed),
               **real_chair()}
    rng = np.random.default_rng(args.seed)
    turn_z = up_matrix("z")
    rows, search_time, searches = [], 0.0, 0
    for name, clouds in sources.items():
        turned_search, turned_plain, zup, zup_yawed, low = [], [], [], [], 0
        for i, points in enumerate(clouds):
            base = segmenter.segment(points, seed=i).semantic
            for k in (1, 2, 3):
                copy = points @ yaw_matrix(k * np.pi / 2).T
                if k == 1:
                    t0 = time.process_time()
                    segmenter.find_yaw(copy, seed=i)
                    search_time, searches = search_time + time.process_time() - t0, searches + 1
                agree = float((segmenter.segment(copy, seed=i).semantic == base).mean())
                turned_search.append(agree)
                low += agree < 0.9
                turned_plain.append(float((segmenter.segment(copy, seed=i, yaw=0.0).semantic == base).mean()))
            z_copy = points @ turn_z  # the same cloud stored with z up
            zup.append(float((segmenter.segment(z_copy @ turn_z.T, seed=i).semantic == base).mean()))
            yawed = points @ yaw_matrix(rng.uniform(0, 2 * np.pi)).T @ turn_z
            zup_yawed.append(float((segmenter.segment(yawed @ turn_z.T, seed=i).semantic == base).mean()))
        rows.append((name, len(clouds), np.mean(turned_search), low / (3 * len(clouds)), np.mean(turned_plain),
                     np.mean(zup), np.mean(zup_yawed)))
        print(rows[-1], flush=True)
    table = ["| source | clouds | 90/180/270 turns, yaw searched | share of turns < 0.9 | turns, no search (before) "
             "| z-up copy, --up z | z-up copy turned about z, --up z |", "|---|---|---|---|---|---|---|"]
    table += [f"| {n} | {c} | {a:.3f} | {s:.2f} | {b:.3f} | {z:.3f} | {zy:.3f} |" for n, c, a, s, b, z, zy in rows]
    all_turns = np.average([r[2] for r in rows], weights=[r[1] for r in rows])
    table.append(f"\nMean over all clouds, turns with the search: {all_turns:.3f} (goal >= 0.90); z-up copies: "
                 f"{np.average([r[5] for r in rows], weights=[r[1] for r in rows]):.3f} / "
                 f"{np.average([r[6] for r in rows], weights=[r[1] for r in rows]):.3f} (goal >= 0.95). "
                 f"The yaw search took {search_time / searches * 1000:.0f} ms of CPU per cloud (4 candidate "
                 "passes at 2,048 points, one thread).")
    append_result("Rotation invariance of the segmentation (yaw search, up axes)", None, "\n".join(table))


if __name__ == "__main__":
    main()
