"""Cross-kind edit transfer scored against two ground truths, to see where chair->sofa errors come from.

For the dataset's chair->sofa and chair->stool tuples (A, B chairs; C, D of the target kind):

- **dataset D** (``structedit synth``, the paper's text): a component the target kind lacks as a
  part (a sofa's legs and stretchers, a stool's back and arms) keeps C's variant: that part of the
  edit is the identity;
- **same variant switch** (the original code's eval list): D' is the variant ``B % 96`` of C's
  source, whatever the kind builds of it (a sofa's leg index still changes its seat thickness and
  arm size).

Also split by whether the dataset D equals C (an edit with no counterpart at all). E_t as
``structedit evaluate --task transfer`` computes it (geo and st over r_N of 30 sources per kind).

    python benchmarks/transfer_ground_truths.py --data /work/data/synth [--limit 300] [--workers 2]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import append_result  # noqa: E402

COLUMNS = ("chair->sofa", "chair->stool")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default="/work/data/synth")
    p.add_argument("--limit", type=int, default=300)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    import torch

    from structedit.datasets import SynthDataset
    from structedit.evaluate import (DistancePool, EvalSet, load_models, neighborhood_radius, structedit_apply,
                                     structurenet_decode, structurenet_encode)
    from structedit.synthetic import NUM_VARIANTS

    torch.set_num_threads(1)
    data = SynthDataset(args.data, "test")
    test = EvalSet.from_data(data, data.kinds, 20, 0)
    methods = load_models(["structedit_vae", "structurenet_vae"])
    pool = DistancePool(args.workers)
    rows = []
    try:
        with torch.no_grad():
            radius = neighborhood_radius(test, 30, False, pool)
            for column in COLUMNS:
                ab_kind, cd_kind = data.column_kinds(column)
                tuples = data.transfer_tuples(column)[: args.limit]
                a, b = ([data.load(ab_kind, t[i]) for t in tuples] for i in (0, 1))
                c, d = ([data.load(cd_kind, t[i]) for t in tuples] for i in (2, 3))
                switch_ids = [str(int(t[2]) // NUM_VARIANTS * NUM_VARIANTS + int(t[1]) % NUM_VARIANTS) for t in tuples]
                switch = [data.load(cd_kind, data.first_identical(cd_kind, i)) for i in switch_ids]
                no_counterpart = np.array([data.first_identical(cd_kind, t[2]) == data.first_identical(cd_kind, t[3])
                                           for t in tuples])
                (sn_name, sn), = methods.structurenet.items()
                za, zb, zc = (structurenet_encode(sn, x, 64) for x in (a, b, c))
                outputs = {"Identity": c, "StructureNet": structurenet_decode(sn, zb - za + zc, 64),
                           "StructEdit": structedit_apply(methods.structedit["StructEdit"], c, a, b, 64)}
                for name, shapes in outputs.items():
                    geo_d, st_d, _ = pool.distances(d, shapes)
                    geo_s, st_s, _ = pool.distances(switch, shapes)
                    cells = [f"{geo_d.mean() / radius.geo:.3f} / {st_d.mean() / radius.st:.3f}"]
                    for subset in (no_counterpart, ~no_counterpart):
                        cells.append(f"{geo_d[subset].mean() / radius.geo:.3f}" if subset.any() else "-")
                    cells.append(f"{geo_s.mean() / radius.geo:.3f} / {st_s.mean() / radius.st:.3f}")
                    rows.append(f"| {column} | {name} | " + " | ".join(cells) + " |")
                rows.append(f"| {column} | tuples | {len(tuples)} | {int(no_counterpart.sum())} | "
                            f"{int((~no_counterpart).sum())} | {len(tuples)} |")
    finally:
        pool.close()
    table = "\n".join([
        "| column | method | dataset D: E_t geo / st | geo where D = C | geo where D != C | same variant switch D': E_t geo / st |",
        "|---|---|---|---|---|---|", *rows,
        "", f"{radius.text()}; bundled structedit_vae and structurenet_vae; lower is better."])
    append_result("Cross-kind transfer against two ground truths", None, table)


if __name__ == "__main__":
    main()
