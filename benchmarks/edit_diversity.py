"""How varied the proposals of ``generate`` are: kinds of change among n = 8 edits of a source,
against the variety of the source's own neighbourhood.

A *kind of change* is what a delta does, read by label: the set of (added | deleted | moved,
label path) over its nodes (a deleted subtree counts at its top node; moved: a kept leaf whose centre
shifts by more than ``MOVE_TOLERANCE`` or whose size changes by more than ``SCALE_TOLERANCE``, as the
edit summaries count them). Two deltas that both add a leg and move the seat are one kind; the
identity is a kind of its own. Per source of a category's held-out test split (real PartNet structures,
the ShapeAssembly import; chairs in the chair editor's vocabulary): the distinct kinds among the 8
deltas the category's bundled StructEdit proposes (z ~ N(0, I), seeded), and among the 8 deltas from
the source to its 8 nearest test shapes (``geo_distance``, the paper's N^g at k = 8): the variety of
the changes the neighbourhood shows. ``covered``: the share of the neighbourhood's kinds that some
proposal shows. Means over sources with 95% bootstrap intervals.

``python benchmarks/edit_diversity.py [--sa /work/data/sa --chairs /work/data/chairs_syn --sources 40]``
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402

K = 8


def kinds_of_change(source, delta) -> frozenset:
    """The (op, label path) pairs of a delta of ``source`` (see the module docstring)."""
    from pipeline.backproject import MOVE_TOLERANCE, SCALE_TOLERANCE
    from structedit.delta import DELETE, apply_box_delta

    walk = list(source.walk())
    index = {id(part): i for i, (_, part) in enumerate(walk)}
    parent = {index[id(c)]: i for i, (_, p) in enumerate(walk) for c in p.children}
    kinds = set()
    for i, (path, part) in enumerate(walk):
        if delta.types[i] == DELETE:
            if i not in parent or delta.types[parent[i]] != DELETE:
                kinds.add(("deleted", path))
        elif part.is_leaf:
            moved = apply_box_delta(part.box, delta.box_deltas[i])
            if (np.linalg.norm(moved[:3] - part.box[:3]) > MOVE_TOLERANCE
                    or np.any(np.abs(moved[3:6] / np.maximum(part.box[3:6], 1e-9) - 1) > SCALE_TOLERANCE)):
                kinds.add(("moved", path))
    kinds |= {("added", f"{walk[i][0]}/{sub.label}") for i, sub in delta.added}
    return frozenset(kinds)


def interval(values: np.ndarray, seed: int = 0) -> str:
    rng = np.random.default_rng(seed)
    means = values[rng.integers(len(values), size=(1000, len(values)))].mean(axis=1)
    lo, hi = np.quantile(means, [0.025, 0.975])
    return f"{values.mean():.2f} [{lo:.2f}, {hi:.2f}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sa", default="/work/data/sa", help="ShapeAssembly import (tables and storage)")
    p.add_argument("--chairs", default="/work/data/chairs_syn", help="real chairs in the chair editor's vocabulary")
    p.add_argument("--sources", type=int, default=40, help="test sources per category")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from structedit.datasets import StructureNetDataset
    from structedit.delta import compute_delta
    from structedit.model_structedit import StructEdit
    from structedit.neighborhoods import knn_neighborhoods

    torch.set_num_threads(1)
    rows = ["| category | sources | kinds among 8 proposals | kinds among 8 neighbours | neighbours' kinds covered | "
            "proposals that change nothing |", "|---|---|---|---|---|---|"]
    for category, root, folder, editor in (("chair", args.chairs, "chair", "real_chair_structedit_vae"),
                                           ("table", args.sa, "table", "real_table_structedit_vae"),
                                           ("storage furniture", args.sa, "storagefurniture",
                                            "real_storage_structedit_vae")):
        shapes = StructureNetDataset(root, "test", categories=[folder]).shapes()
        model = StructEdit.from_pretrained(editor)
        sources = np.random.default_rng(args.seed).permutation(len(shapes))[:args.sources]
        near = knn_neighborhoods(shapes, K, "geo", progress=False, n_points=256, seed=args.seed, backend="torch").indices
        ours, theirs, covered, still = [], [], [], []
        for s in sources:
            proposals = [kinds_of_change(shapes[s], d) for d in model.generate_deltas(shapes[s], K, args.seed + int(s))]
            neighbours = [kinds_of_change(shapes[s], compute_delta(shapes[s], shapes[t])) for t in near[s]]
            ours.append(len(set(proposals)))
            theirs.append(len(set(neighbours)))
            covered.append(len(set(neighbours) & set(proposals)) / len(set(neighbours)))
            still.append(sum(not k for k in proposals) / K)
        cells = [interval(np.asarray(v, dtype=float), args.seed) for v in (ours, theirs, covered, still)]
        rows.append(f"| {category} | {len(sources)} | " + " | ".join(cells) + " |")
        print(rows[-1], flush=True)
    rows.append(f"\nMeans over the sources with 95% bootstrap intervals; {K} proposals per source (z ~ N(0, I)); the "
                f"neighbours are the {K} nearest held-out shapes of the category by geo_distance (256 points). A kind of "
                "change is the set of (added / deleted / moved, label path) of a delta.")
    append_result("Edit diversity: kinds of change among 8 proposals against the neighbourhood's", None, "\n".join(rows))


if __name__ == "__main__":
    main()
