"""The chair segmenter per data source: held-out real PartNet chairs, furniture-world chair meshes, synthetic chairs.

``edit_pointcloud`` segments a chair with the chair segmenter (the synthetic vocabulary,
``taxonomies/synthetic.txt``). This scores one or more such segmenters (``--models``) on labelled
clouds none of them was trained on, per source:

- real PartNet chairs: the test split of the ShapeAssembly import in that vocabulary (``--real``:
  ``structedit import-shapeassembly ... --category chair --taxonomy synthetic``), clouds on the part
  boxes with the evaluation's randomisation (``segmentation.evaluate.randomised_clouds``);
- furniture-world chairs (``--furniture``, ``structedit synth --family furniture``): test shapes from
  their part meshes' point sets, and rebuilt as meshes (``real_inputs.furniture_world_labelled``);
  their PartNet labels and trees coarsened to the vocabulary (``structedit.vocabulary.coarsen_chair``;
  points of the parts it drops, head and foot rests, are not scored);
- synthetic chairs, sofas and stools: the test split of a ``structedit synth`` folder (``--synth``).

Metrics as ``structedit evaluate --task segment`` computes them (``evaluate_clouds``, the yaw
searched): mIoU over the 10 classes, point accuracy, parts' accuracy, mAP@0.5, and st with a
bootstrap 95% interval.

``python benchmarks/chair_segmentation_sources.py [--models segmenter PATH ...] [--limit 60]``
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result, interval  # noqa: E402


def coarsened(truth, leaf: np.ndarray):
    """A PartNet chair (its points' ``leaf`` (N,) into ``truth.leaves()``, -1 none) -> (the chair in
    the synthetic vocabulary, the points' leaf (N,) into its leaves): each leaf goes to the nearest
    coarsened leaf of the label it becomes; -1 for the leaves that have none."""
    from structedit.vocabulary import PARTNET_CHAIR_TO_SYNTHETIC, coarsen_chair

    out = coarsen_chair(truth)
    targets = [(path, part.center) for path, part in out.walk() if part.is_leaf]
    index = []
    for path, part in truth.walk():
        if not part.is_leaf:
            continue
        label = PARTNET_CHAIR_TO_SYNTHETIC[path]
        near = [(np.linalg.norm(c - part.center), k) for k, (p, c) in enumerate(targets) if p == label]
        index.append(min(near)[1] if near else -1)
    index = np.array(index + [-1])  # leaf -1 stays -1
    return out, index[leaf]


def coarsened_clouds(clouds):
    """(kind, cloud, PartNet chair) triples -> the same in the synthetic vocabulary (``coarsened``);
    chairs that ``coarsen_chair`` cannot write (a node of more than 10 children) are left out."""
    from types import SimpleNamespace

    from structedit.shape import ShapeError

    for kind, cloud, truth in clouds:
        try:
            shape, leaf = coarsened(truth, cloud.leaf)
        except ShapeError:
            continue
        yield kind, SimpleNamespace(points=cloud.points, leaf=leaf), shape


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["segmenter"], help="chair segmenters: bundled names or paths")
    p.add_argument("--real", default="/work/data/real", help="StructureNet folder of real chairs in the synthetic vocabulary")
    p.add_argument("--furniture", default="/work/data/furniture", help="`structedit synth --family furniture` folder")
    p.add_argument("--synth", default="/work/data/synth", help="`structedit synth` folder")
    p.add_argument("--limit", type=int, default=60, help="test clouds per source")
    p.add_argument("--meshes", type=int, default=30, help="rebuilt furniture-world chair meshes (0: none)")
    p.add_argument("--points", type=int, default=4096)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from real_inputs import furniture_world_labelled
    from segmentation.evaluate import evaluate_clouds, pick_entries, randomised_clouds
    from segmentation.label_space import load_split
    from segmentation.segmenter import PartSegmenter
    from structedit.shapeassembly.importer import FOLDERS

    torch.set_num_threads(1)

    def folder(root: str, source: str, kinds=None):
        dataset = load_split(root, "test")
        entries = [e for e in pick_entries(dataset, 10 * args.limit, args.seed) if kinds is None or e[0] in kinds]
        return list(randomised_clouds(dataset, entries[:args.limit], args.points, args.seed, source=source))

    furniture = {"furniture-world chairs (part meshes' point sets)": folder(args.furniture, "geo", ("chair",))}
    if args.meshes:
        furniture["furniture-world chairs, rebuilt meshes"] = [
            c for c in furniture_world_labelled(args.meshes, args.points) if c[0] == FOLDERS["chair"]]
    sources = {"real PartNet chairs (box parts)": folder(args.real, "boxes"),
               **{name: list(coarsened_clouds(clouds)) for name, clouds in furniture.items()}}
    left_out = ", ".join(f"{len(furniture[n]) - len(sources[n])} of {len(furniture[n])} ({n})" for n in furniture)
    if Path(args.synth).is_dir():
        sources["synthetic chairs, sofas, stools"] = folder(args.synth, "boxes")
    rows = ["| source | model | clouds | mIoU | point accuracy | parts' accuracy | mAP@0.5 | geo | st |",
            "|---|---|---|---|---|---|---|---|---|"]
    segmenters = {model: PartSegmenter.from_pretrained(model) for model in args.models}
    for name, clouds in sources.items():
        for model, segmenter in segmenters.items():
            r = evaluate_clouds(segmenter, clouds, len(clouds), progress=False)
            rows.append(f"| {name} | {model} | {r['n']} | {r['miou']:.3f} | {r['accuracy']:.3f} | "
                        f"{r['part_accuracy']:.3f} | {r['map']:.3f} | {r['geo']:.3f} | "
                        f"{interval(np.concatenate([v['st_per_cloud'] for v in r['per_kind'].values()]), args.seed, 3)} |")
            print(rows[-1], flush=True)
    note = (f"\n{args.points}-point clouds of test shapes (the evaluation's randomisation; rebuilt meshes: uniform "
            f"on the leaves' meshes, no noise), the yaw searched as `segment` does. Furniture-world chairs: PartNet "
            f"labels coarsened to the chair segmenter's 10 (`coarsen_chair`; head and foot rests unscored; left "
            f"out, a node of more than 10 children: {left_out}). mIoU over the classes with a union; st: mean [bootstrap 95% interval].")
    append_result("Chair segmenter per data source", None, "\n".join(rows) + note)


if __name__ == "__main__":
    main()
