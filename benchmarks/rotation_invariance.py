"""Rotation invariance of the segmentation: per-point label agreement under turns about the up axis.

Table 1: for every test cloud (``real_inputs``: held-out synthetic shapes with scan-like noise,
meshes built with trimesh and sampled, the real PartNet chair), the semantic label of each point
(``PartSegmenter.segment``, the pipeline's 3 passes) is compared with the label of the same point in
- copies turned 90, 180 and 270 degrees about the up axis (goal: agreement >= 0.90), with the yaw
  search (the default);
- a copy turned by a random yaw, segmented as given (``yaw=0``): the behaviour before the search;
- a copy stored with z up (``points @ up_matrix("z")``) and turned by a random yaw about z, read
  with ``--up z`` (goal >= 0.95).
The footprint rectangle turns with the cloud, so the search sees the same four candidates for
every copy: agreement is close to 1 by construction. Whether the front it picks is the right one is
table 2: on the synthetic test clouds (true labels known), turned by a random yaw, the share of
clouds whose found yaw is within 45 degrees of the true one, and the semantic accuracy (share of
points with the true label) as given (within the training yaws) and turned, with and without the
search. Nothing here is fitted or tuned.

``python benchmarks/rotation_invariance.py [--data /work/data/synth --per-kind 5 --meshes 8]``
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
    p.add_argument("--per-kind", type=int, default=5, help="synthetic test clouds per kind")
    p.add_argument("--meshes", type=int, default=8, help="mesh chairs (a third as many stools and sofas)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from pipeline.edit_pipeline import SEGMENT_PASSES
    from segmentation.orientation import up_matrix, yaw_matrix
    from segmentation.segmenter import PartSegmenter

    torch.set_num_threads(1)
    segmenter = PartSegmenter.from_pretrained()
    segmenter.passes = SEGMENT_PASSES
    class_id = np.array([0] + [segmenter.label_space.taxonomies[0].id(c) for c in segmenter.classes])  # class index -> taxonomy id
    synthetic = synthetic_test_clouds(args.data, args.per_kind, args.seed, labelled=True)
    sources = {**{k: [c.points.astype(np.float64) for c in v] for k, v in synthetic.items()},
               **mesh_furniture(args.meshes, args.seed), **real_chair()}
    rng = np.random.default_rng(args.seed)
    turn_z = up_matrix("z")
    rows, accuracy, search_time, searches = [], [], 0.0, 0
    for name, clouds in sources.items():
        turned, before, zup, low, front, acc = [], [], [], 0, [], []
        for i, points in enumerate(clouds):
            base = segmenter.segment(points, seed=i)
            for k in (1, 2, 3):
                copy = points @ yaw_matrix(k * np.pi / 2).T
                if k == 1:
                    t0 = time.process_time()
                    segmenter.find_yaw(copy, seed=i)
                    search_time, searches = search_time + time.process_time() - t0, searches + 1
                agree = float((segmenter.segment(copy, seed=i).semantic == base.semantic).mean())
                turned.append(agree)
                low += agree < 0.9
            yaw = rng.uniform(0, 2 * np.pi)
            plain = segmenter.segment(points @ yaw_matrix(yaw).T, seed=i, yaw=0.0).semantic
            before.append(float((plain == base.semantic).mean()))
            stored = points @ yaw_matrix(rng.uniform(0, 2 * np.pi)).T @ turn_z  # z up, any yaw about z
            zup.append(float((segmenter.segment(stored @ turn_z.T, seed=i).semantic == base.semantic).mean()))
            if name in synthetic:
                cloud = synthetic[name][i]
                truth = class_id[cloud.semantic]
                true_yaw = -(cloud.transform.yaw + yaw)  # the turn that takes the turned copy to the shape's frame
                found = segmenter.segment(points @ yaw_matrix(yaw).T, seed=i)
                front.append(abs(np.angle(np.exp(1j * (found.yaw - true_yaw)))) < np.pi / 4)
                given = segmenter.segment(points, seed=i, yaw=0.0).semantic
                acc.append([(given == truth).mean(), (found.semantic == truth).mean(), (plain == truth).mean()])
        rows.append((name, len(clouds), np.mean(turned), low / (3 * len(clouds)), np.mean(before), np.mean(zup)))
        if acc:
            accuracy.append((name, len(clouds), np.mean(front), *np.mean(acc, axis=0)))
        print(rows[-1], accuracy[-1] if acc else "", flush=True)
    weights = [r[1] for r in rows]
    table = ["| source | clouds | turns 90/180/270, yaw searched | share of turns < 0.9 | a random turn, no search "
             "(before) | z-up copy at a random yaw, --up z |", "|---|---|---|---|---|---|"]
    table += [f"| {n} | {c} | {a:.3f} | {s:.2f} | {b:.3f} | {z:.3f} |" for n, c, a, s, b, z in rows]
    table.append(f"\nMean over all clouds: turns {np.average([r[2] for r in rows], weights=weights):.3f} (goal >= 0.90), "
                 f"z-up copies {np.average([r[5] for r in rows], weights=weights):.3f} (goal >= 0.95), a random turn "
                 f"without the search {np.average([r[4] for r in rows], weights=weights):.3f}. The yaw search took "
                 f"{search_time / searches * 1000:.0f} ms of CPU per cloud (4 candidate passes at 2,048 points, one "
                 "thread, on a loaded machine).\n")
    table += ["| synthetic test source | clouds | front found (yaw within 45 degrees) | accuracy as given, no search "
              "| turned by a random yaw, searched | turned, no search |", "|---|---|---|---|---|---|"]
    table += [f"| {n} | {c} | {f:.2f} | {g:.3f} | {s:.3f} | {t:.3f} |" for n, c, f, g, s, t in accuracy]
    append_result("Rotation invariance of the segmentation (yaw search, up axes)", None, "\n".join(table))


if __name__ == "__main__":
    main()
