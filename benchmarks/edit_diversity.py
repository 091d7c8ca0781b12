"""How varied and how plausible the proposals of ``generate`` are: kinds of change among n = 8
edits of a source, against the variety of the source's own neighbourhood.

A *kind of change* is what a delta does, read by label (``pipeline.proposals.kinds_of_change``: the
set of (added | deleted | moved, label path) over its nodes). Two deltas that both add a leg and
move the seat are one kind; the identity is a kind of its own. Per source of a category's held-out
test split (real PartNet structures, the ShapeAssembly import; chairs in the chair editor's
vocabulary), two ways of proposing 8 edits with the category's bundled StructEdit:
- ``raw``: the first 8 deltas decoded from z ~ N(0, I) (seeded), as the paper samples;
- ``chosen``: what ``EditPipeline.generate`` shows, 8 of ``POOL`` x 8 such deltas
  (``pipeline.proposals.choose``: plausible ones, one per kind of change first; another pool decoded
  while those are not all plausible: ``choose_from_pools``);
and the 8 deltas from the source to its 8 nearest test shapes (``geo_distance``, the paper's N^g at
k = 8): the variety of the changes the neighbourhood shows. Per way: distinct kinds, the share of
the neighbourhood's kinds that some proposal shows (``covered``), the share of proposals that change
nothing, the share that ``choose`` sets aside (``pipeline.proposals.set_aside_reason``: a fragment of
the shape, or no longer a shape of its category, or two subtypes under an OR node; or ``lopsided``: one of a mirror pair deleted, or a part added off the middle without a mirror
twin) and the lopsided share alone; both are given for the neighbourhood's deltas too (how often a
real neighbour would be set aside: the rules' false alarms), and the paper's quality and coverage of the 8
(``structedit.evaluate.quality_coverage`` against the source's ``NEIGHBOURS`` nearest test shapes:
E_q, the mean over proposals of the distance to the nearest neighbour, and E_c, the mean over
neighbours of the distance to the nearest proposal; geo and st, not divided by r_N). Means over
sources with 95% bootstrap intervals.

``python benchmarks/edit_diversity.py [--sa /work/data/sa --chairs /work/data/real --sources 40 --categories chair
table "storage furniture" --chair-editor real_chair_structedit_vae]``
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result, interval  # noqa: E402

K = 8
NEIGHBOURS = 20  # the paper's test neighbourhood for E_qc
CATEGORIES = ("chair", "table", "storage furniture")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sa", default="/work/data/sa", help="ShapeAssembly import (tables and storage)")
    p.add_argument("--chairs", default="/work/data/real", help="real chairs in the chair editor's vocabulary")
    p.add_argument("--sources", type=int, default=40, help="test sources per category")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    p.add_argument("--chair-editor", default="real_chair_structedit_vae", help="a bundled name or a checkpoint")
    args = p.parse_args()
    import torch

    from pipeline.proposals import EXTRA_POOLS, POOL, choose_from_pools, kinds_of_change, lopsided_edit, mirror_pairs, mirror_planes, set_aside_reason
    from structedit.datasets import StructureNetDataset
    from structedit.delta import compute_delta
    from structedit.evaluate import quality_coverage
    from structedit.model_structedit import StructEdit
    from structedit.neighborhoods import knn_neighborhoods

    torch.set_num_threads(1)
    rows = ["| category | sources | proposals | kinds among 8 proposals | kinds among 8 neighbours | "
            "neighbours' kinds covered | proposals that change nothing | proposals set aside | lopsided "
            "proposals | lopsided neighbours | neighbours set aside | E_q geo | E_c geo | E_q st | E_c st |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    data = {"chair": (args.chairs, "chair", args.chair_editor), "table": (args.sa, "table", "real_table_structedit_vae"),
            "storage furniture": (args.sa, "storagefurniture", "real_storage_structedit_vae")}
    for category in args.categories:
        root, folder, editor = data[category]
        shapes = StructureNetDataset(root, "test", categories=[folder]).shapes()
        model = StructEdit.from_pretrained(editor)
        sources = np.random.default_rng(args.seed).permutation(len(shapes))[:args.sources]
        near = knn_neighborhoods(shapes, NEIGHBOURS, "geo", progress=False, n_points=256, seed=args.seed,
                                 backend="torch").indices
        columns = ("kinds", "covered", "still", "implausible", "lopsided", "geo_q", "geo_c", "st_q", "st_c")
        stats = {way: {c: [] for c in columns} for way in ("raw", "chosen")}
        theirs, their_lopsided, their_set_aside = [], [], []
        for s in sources:
            pool, chosen, _ = choose_from_pools(shapes[s], lambda count, seed: model.generate_deltas(shapes[s], count, seed),
                                             K, POOL, args.seed + int(s))
            pairs, planes, judge = mirror_pairs(shapes[s]), mirror_planes(shapes[s]), set_aside_reason(shapes[s])
            true_deltas = [compute_delta(shapes[s], shapes[t]) for t in near[s][:K]]
            neighbours = {kinds_of_change(shapes[s], d) for d in true_deltas}
            theirs.append(len(neighbours))
            their_lopsided.append(np.mean([lopsided_edit(shapes[s], d, pairs, planes) is not None for d in true_deltas]))
            their_set_aside.append(np.mean([judge(d)[0] is not None for d in true_deltas]))
            for way, picked in (("raw", range(K)), ("chosen", chosen)):
                proposals = [kinds_of_change(shapes[s], pool[i]) for i in picked]
                v = stats[way]
                v["kinds"].append(len(set(proposals)))
                v["covered"].append(len(neighbours & set(proposals)) / len(neighbours))
                v["still"].append(sum(not k for k in proposals) / K)
                judged = [judge(pool[i]) for i in picked]
                edited = [e for _, e in judged]
                v["lopsided"].append(np.mean([lopsided_edit(shapes[s], pool[i], pairs, planes) is not None for i in picked]))
                v["implausible"].append(np.mean([reason is not None for reason, _ in judged]))
                for key, value in quality_coverage([shapes[t] for t in near[s]], edited).items():
                    v[key].append(value)
        for way, v in stats.items():
            values = (v["kinds"], theirs, *(v[c] for c in columns[1:5]), their_lopsided, their_set_aside,
                      *(v[c] for c in columns[5:]))
            cells = [interval(np.asarray(x, dtype=float), args.seed, 2 if i < 8 else 3) for i, x in enumerate(values)]
            rows.append(f"| {category} | {len(sources)} | {way} | " + " | ".join(cells) + " |")
            print(rows[-1], flush=True)
    rows.append(f"\nMeans over the sources with 95% bootstrap intervals; {K} proposals per source (z ~ N(0, I); raw: the "
                f"first {K} samples, chosen: {K} of {POOL * K} by pipeline.proposals.choose, up to {EXTRA_POOLS} more pools of "
                f"{POOL * K} decoded while the picks are not all plausible, as generate does); the "
                f"neighbours are the {K} nearest held-out shapes of the category by geo_distance (256 points; E_q / E_c: "
                f"the {NEIGHBOURS} nearest, distances not divided by r_N). A kind of change is the set of (added / deleted / "
                "moved, label path) of a delta; `chosen` picks one proposal per kind first, so its kinds count is what it "
                "is selected for: the coverage columns are the fairer comparison.")
    append_result("Edit diversity and plausibility: kinds of change among 8 proposals against the neighbourhood's", None, "\n".join(rows))


if __name__ == "__main__":
    main()
