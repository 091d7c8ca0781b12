"""Whether StructEdit's edits keep their parts' proportions: kept parts' sizes, decoded raw or less the
bias of the code of "no edit" (``StructEdit.debias``), against real edits.

Per test source of a real-structure folder, its ``--neighbours`` geo-nearest test shapes (N^g, as
``structedit evaluate``). For every leaf that an edit keeps, the ratio of its size after the edit to
its size before, along its box's thinnest axis (where a thin stretcher or shelf turns into a panel)
and along all three:

- reconstruction: each pair's true delta encoded and decoded on the source; the error
  ``|log(decoded size / true size)|`` of the leaves both keep (0 is exact, log 2 = 0.69 is twice or half);
- generation: ``--samples`` deltas from z ~ N(0, I) per source; ``|log(size after / size before)|``
  against the same of the real edits to the neighbours (how much real edits change a part), and of
  the code of "no edit" decoded raw (the bias ``debias`` takes out);
- per leaf label, the median thinnest-size ratio of real edits, "no edit", raw and debiased samples.

Means with 95% bootstrap intervals over sources; ``> 2x``: the share of leaves whose thinnest size at
least doubles or halves.

``python benchmarks/part_proportions.py --data /work/data/sa/table_hier --model real_table_structedit_vae``
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result, interval  # noqa: E402
from real_neighbours import held_out_neighbours  # noqa: E402

TINY = 1e-3  # sizes below this count as this (a degenerate box)


def kept_log_ratios(source, delta, reference=None) -> list[tuple[np.ndarray, int, str]]:
    """(log size ratio (3,), index of the box's thinnest axis, label) of each leaf ``delta`` keeps:
    after / before, or (``reference`` a second delta) after ``delta`` / after ``reference`` over the
    leaves both keep."""
    from structedit.delta import KEEP

    out = []
    for i, part in enumerate(source.parts()):
        if part.children or delta.types[i] != KEEP or (reference is not None and reference.types[i] != KEEP):
            continue
        size = np.maximum(part.box[3:6], TINY)
        after = np.maximum(part.box[3:6] + delta.box_deltas[i, 3:6], TINY)
        base = size if reference is None else np.maximum(part.box[3:6] + reference.box_deltas[i, 3:6], TINY)
        out.append((np.log(after / base), int(np.argmin(size)), part.label))
    return out


def per_source(records: list[list[tuple]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per source: mean |log| along the thinnest axis, over all axes, share of thinnest above log 2."""
    rows = [(np.mean([abs(v[t]) for v, t, _ in rs]), np.mean([np.abs(v) for v, _, _ in rs]),
             np.mean([abs(v[t]) > np.log(2) for v, t, _ in rs])) for rs in records if rs]
    return tuple(np.array(c) for c in zip(*rows))


def label_medians(columns: dict[str, list], names: tuple[str, ...], least: int = 40) -> list[str]:
    """Markdown rows: per leaf label kept at least ``least`` times by the raw samples, the median
    thinnest-size ratio (after / before) of each column in ``names``."""
    by_label = {name: {} for name in names}
    for name in names:
        for rs in columns[name]:
            for v, t, label in rs:
                by_label[name].setdefault(label, []).append(np.exp(v[t]))
    common = sorted(k for k, v in by_label["generated raw"].items() if len(v) >= least)
    rows = ["| leaf | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for label in common:
        cells = [f"{np.median(by_label[n][label]):.2f} ({len(by_label[n][label])})" if by_label[n].get(label) else "-"
                 for n in names]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="a <cat>_hier folder with test.txt")
    p.add_argument("--model", required=True, help="a StructEdit checkpoint of that category (bundled name or path)")
    p.add_argument("--sources", type=int, default=60)
    p.add_argument("--neighbours", type=int, default=10)
    p.add_argument("--samples", type=int, default=16)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from structedit.delta import compute_delta
    from structedit.model_structedit import StructEdit

    torch.set_num_threads(1)
    folder = Path(args.data)
    shapes, near = held_out_neighbours(folder, args.neighbours, args.seed)
    editor = StructEdit.from_pretrained(args.model)
    sources = np.random.default_rng(args.seed).permutation(len(shapes))[:args.sources]
    columns = {name: [] for name in ("real edits", "recon raw", "recon debiased", "generated raw",
                                     "generated debiased", "no edit, raw")}

    def add(name, per_delta):
        columns[name].append([r for rs in per_delta for r in rs])

    for s in sources:
        source = shapes[s]
        true = [compute_delta(source, shapes[t]) for t in near[s]]
        add("real edits", [kept_log_ratios(source, d) for d in true])
        z = editor.encode_delta([source] * len(true), true)
        for debias, mode in ((False, "raw"), (True, "debiased")):
            editor.debias = debias
            decoded = editor.decode_delta([source] * len(true), z)
            add(f"recon {mode}", [kept_log_ratios(source, d, t) for d, t in zip(decoded, true)])
            add(f"generated {mode}", [kept_log_ratios(source, d) for d in
                                      editor.generate_deltas(source, args.samples, seed=args.seed + int(s))])
        editor.debias = False
        nothing = compute_delta(source, source)
        add("no edit, raw", [kept_log_ratios(source, editor.decode_delta([source], editor.encode_delta([source], [nothing]))[0])])
    rows = ["| deltas | measure | thinnest axis | all axes | thinnest > 2x |", "|---|---|---|---|---|"]
    for name, records in columns.items():
        thinnest, every, doubled = per_source(records)
        measure = "error to the true size" if name.startswith("recon") else "change of size"
        rows.append(f"| {name} | {measure} | " + " | ".join(interval(c, args.seed, 3) for c in (thinnest, every, doubled)) + " |")
        print(rows[-1], flush=True)
    rows.append(f"\nMean |log size ratio| of the leaves each delta keeps (0: unchanged or exact; log 2 = 0.69: twice or "
                f"half), per source then over {len(sources)} test sources of {folder} (mean [95% bootstrap interval]), their "
                f"{args.neighbours} geo-nearest test shapes, {args.samples} generated deltas per source; "
                f"StructEdit = {args.model}. Raw: as decoded; debiased: less what the code of \"no edit\" decodes to; "
                f"no edit: the code of the identity delta decoded.\n")
    rows += label_medians(columns, ("real edits", "no edit, raw", "generated raw", "generated debiased"))
    rows.append("\nMedian ratio of a kept leaf's thinnest size after the edit to before (leaves counted), per label.")
    append_result(f"Part proportions in StructEdit's edits: {folder.name}", None, "\n".join(rows))


if __name__ == "__main__":
    main()
