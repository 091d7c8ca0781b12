"""Does the chair path need its own yaw search? The furniture segmenter's yaw against the chair segmenter's.

``EditPipeline`` segments a chair twice: the furniture segmenter tells its category (``classify``,
one yaw search), then the chair segmenter segments it (``segment``, a second yaw search of its own).
Both searches take the same candidates (the footprint's axes, the mirror-symmetry pair), so they can
differ only in which of two opposite turns they pick. On chair clouds turned by a random yaw about
the up axis, this reports per source: how often the two searches pick the same turn, how often
each puts the front where it is (within 45 degrees of the true turn, where the source knows it),
the label agreement of the chair segmentations made with either yaw, and the CPU time of the chair
segmenter's search. Sources, none seen in training: the synthetic test split (``--data``), real
PartNet chairs of the held-out ShapeAssembly split as box clouds (``--real``), furniture-world
chair meshes (``--furniture``), chair/stool/sofa meshes built here, the real PartNet chair.

``python benchmarks/chair_yaw.py [--data /work/data/synth --real /work/data/real --furniture /work/data/furniture]``
"""
from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from real_inputs import mesh_furniture, real_chair, synthetic_test_clouds  # noqa: E402
from results import append_result  # noqa: E402


def labelled_chairs(root: str, count: int, seed: int, source: str) -> list[tuple[np.ndarray, float]]:
    """[(cloud (N, 3), the yaw it was turned by)] of the first ``count`` test chairs of a StructureNet folder."""
    from segmentation.clouds import CloudConfig
    from segmentation.evaluate import pick_entries
    from segmentation.geo_clouds import dataset_cloud
    from segmentation.label_space import load_split

    dataset = load_split(root, "test")
    entries = [e for e in pick_entries(dataset, 10 * count, seed) if e[0] == "chair"][:count]
    cfg = CloudConfig(n_points=4096, yaw_max=math.pi)
    out = []
    for i, (kind, shape_id) in enumerate(entries):
        _, cloud = dataset_cloud(dataset, kind, shape_id, np.random.default_rng([seed, i]), cfg, source)
        out.append((cloud.points.astype(np.float64), float(cloud.transform.yaw)))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default="/work/data/synth", help="`structedit synth` folder (its test split)")
    p.add_argument("--real", default="/work/data/real", help="ShapeAssembly chair import (StructureNet folder)")
    p.add_argument("--furniture", default="/work/data/furniture", help="`structedit synth --family furniture` folder")
    p.add_argument("--per-source", type=int, default=30)
    p.add_argument("--meshes", type=int, default=12)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from pipeline import EditPipeline
    from pipeline.frame import Frame
    from segmentation.orientation import yaw_matrix

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    pipe = EditPipeline.from_pretrained()
    furniture, chair = pipe.component("furniture_segmenter"), pipe.segmenter
    rng = np.random.default_rng(args.seed)

    # (cloud, the yaw it stands at relative to its shape's frame, or None where unknown)
    sources: dict[str, list[tuple[np.ndarray, float | None]]] = {}
    if Path(args.data).is_dir():
        for name, clouds in synthetic_test_clouds(args.data, args.per_source // 3, args.seed, labelled=True).items():
            sources[name] = [(c.points.astype(np.float64), float(c.transform.yaw)) for c in clouds]
    for name, root, source in (("real PartNet chair structure (box parts)", args.real, "boxes"),
                               ("furniture-world chair mesh", args.furniture, "geo")):
        if Path(root).is_dir():
            sources[name] = labelled_chairs(root, args.per_source, args.seed, source)
    for name, clouds in {**mesh_furniture(args.meshes, args.seed), **real_chair()}.items():
        sources[name] = [(c, 0.0) for c in clouds]  # built / stored in the shapes' frame

    rows, search_cpu, searches = [], 0.0, 0
    for name, clouds in sources.items():
        same, own_front, fur_front, agree, chairs = [], [], [], [], 0
        for i, (points, stands) in enumerate(clouds):
            extra = rng.uniform(-np.pi, np.pi)
            turned = points @ yaw_matrix(extra).T
            unit = Frame.fit(turned, "y").to_unit(turned).astype(np.float32)
            true = -(stands + extra)  # the turn that takes the cloud back into its shape's frame
            category, fur_yaw = furniture.classify(unit)
            if category != "chair":  # the pipeline takes it elsewhere: neither search matters
                continue
            chairs += 1
            t0 = time.process_time()
            own_yaw, _ = chair.find_yaw(unit)
            search_cpu, searches = search_cpu + time.process_time() - t0, searches + 1
            same.append(abs(np.angle(np.exp(1j * (own_yaw - fur_yaw)))) < 1e-3)
            own_front.append(abs(np.angle(np.exp(1j * (own_yaw - true)))) < np.pi / 4)
            fur_front.append(abs(np.angle(np.exp(1j * (fur_yaw - true)))) < np.pi / 4)
            agree.append(1.0 if same[-1] else float((chair.segment(unit, yaw=own_yaw).semantic
                                                     == chair.segment(unit, yaw=fur_yaw).semantic).mean()))
        rows.append((name, len(clouds), chairs, *(np.mean(v) if v else np.nan for v in (same, own_front, fur_front, agree))))
        print(rows[-1], flush=True)
    table = ["| source | clouds | taken for a chair | same turn | front found: chair search | front found: furniture "
             "search | label agreement of the two segmentations |", "|---|---|---|---|---|---|---|"]
    table += [f"| {n} | {c} | {k} | {s:.2f} | {o:.2f} | {f:.2f} | {a:.3f} |" for n, c, k, s, o, f, a in rows]
    taken = [r for r in rows if r[2]]
    total = sum(r[2] for r in taken)

    def mean(column: int) -> float:
        return sum(r[2] * r[column] for r in taken) / total

    table.append(f"\nThe {total} of {sum(r[1] for r in rows)} clouds the furniture segmenter takes for a chair (the "
                 f"columns after the third count only these): same turn {mean(3):.3f}, front found by the chair search "
                 f"{mean(4):.3f}, by the furniture search {mean(5):.3f}. Each cloud turned by a random yaw (seeded), "
                 f"normalised as the pipeline does; 'front found': within 45 degrees of the true turn (the meshes "
                 f"and the real chair are built / stored facing as the training shapes). The chair segmenter's "
                 f"own search took {search_cpu / searches * 1000:.0f} ms of CPU per cloud (one thread).")
    append_result("Chair path: the furniture segmenter's yaw against the chair segmenter's own search",
                  None, "\n".join(table))


if __name__ == "__main__":
    main()
