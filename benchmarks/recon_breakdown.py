"""Where StructEdit loses edit reconstruction to StructureNet: E_r by how much structure the edit changes.

Per test source of a real-structure folder, its ``--neighbours`` geo-nearest test shapes (N^g, as
``structedit evaluate --task recon``); each pair's true delta (``compute_delta``) is put in a group by
the leaves it adds: none (the edit moves, resizes or deletes parts only), 1-3, 4 or more. Per group and
method, the mean geo_distance of the reconstruction to the neighbour (StructEdit: the delta encoded and
decoded on the source; StructureNet: the neighbour encoded and decoded; Identity: the source itself),
divided by the same r_N as the evaluation's (the mean geo distance of a test source to its
neighbours), with 95% bootstrap intervals over pairs. ``--models`` names one StructEdit and one
StructureNet checkpoint (bundled names or paths).

``python benchmarks/recon_breakdown.py --data /work/data/real/chair_hier --models /work/runs/real/real_chair_structedit_ae.pt real_chair_structurenet_ae``
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402
from real_neighbours import held_out_neighbours  # noqa: E402

GROUPS = (("adds no leaf", 0, 0), ("adds 1-3 leaves", 1, 3), ("adds 4 or more", 4, 10 ** 9))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="a <cat>_hier folder with test.txt")
    p.add_argument("--models", nargs=2, required=True, metavar=("STRUCTEDIT", "STRUCTURENET"))
    p.add_argument("--sources", type=int, default=150)
    p.add_argument("--neighbours", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from structedit.delta import compute_delta
    from structedit.distances import geo_distance
    from structedit.model_structedit import StructEdit
    from structedit.model_structurenet import StructureNet

    torch.set_num_threads(1)
    folder = Path(args.data)
    shapes, near = held_out_neighbours(folder, args.neighbours, args.seed)
    radius = float(np.mean([geo_distance(shapes[s], shapes[t]) for s in range(len(shapes)) for t in near[s]]))
    editor, autoencoder = StructEdit.from_pretrained(args.models[0]), StructureNet.from_pretrained(args.models[1])
    sources = np.random.default_rng(args.seed).permutation(len(shapes))[:args.sources]
    pairs = [(shapes[s], shapes[t]) for s in sources for t in near[s]]
    added = np.array([sum(part.is_leaf for _, sub in compute_delta(a, b).added for _, part in sub.walk())
                      for a, b in pairs])
    outputs = {"Identity": [a for a, _ in pairs], "StructEdit": [], "StructureNet": []}
    for i in range(0, len(pairs), 64):
        chunk = pairs[i:i + 64]
        outputs["StructEdit"] += editor.reconstruct([a for a, _ in chunk], [b for _, b in chunk])
        outputs["StructureNet"] += autoencoder.reconstruct([b for _, b in chunk])
    geo = {name: np.array([geo_distance(out, b) for out, (_, b) in zip(outs, pairs)]) / radius
           for name, outs in outputs.items()}
    rng = np.random.default_rng(args.seed)
    rows = ["| pairs | count | Identity | StructEdit | StructureNet |", "|---|---:|---|---|---|"]
    for name, lo, hi in (*GROUPS, ("all", 0, 10 ** 9)):
        chosen = np.nonzero((added >= lo) & (added <= hi))[0]
        cells = []
        for method in ("Identity", "StructEdit", "StructureNet"):
            values = geo[method][chosen]
            means = values[rng.integers(len(values), size=(1000, len(values)))].mean(1) if len(values) else np.zeros(1)
            cells.append(f"{values.mean():.3f} ({np.quantile(means, 0.025):.3f}-{np.quantile(means, 0.975):.3f})"
                         if len(values) else "-")
        rows.append(f"| {name} | {len(chosen)} | " + " | ".join(cells) + " |")
        print(rows[-1], flush=True)
    rows.append(f"\nE_r^geo (divided by r_N = {radius:.5f}) of {len(pairs)} pairs: {len(sources)} test sources of {folder} x "
                f"their {args.neighbours} geo-nearest test shapes, grouped by the leaves the true delta adds; "
                f"StructEdit = {args.models[0]}, StructureNet = {args.models[1]}.")
    append_result(f"Edit reconstruction by how much the edit adds: {folder.name}", None, "\n".join(rows))


if __name__ == "__main__":
    main()
