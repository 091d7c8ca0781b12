"""Image -> structure on the synthetic test shapes: encoder vs nearest training image vs ceiling.

python benchmarks/imaging_eval.py --data /work/data/synth --limit 50 [--weights ...]
Runs `structedit evaluate --task image` for three conditions (unseen elevations with the training
appearance randomisation; unseen elevations, clean grey renders; fresh training-range views, clean)
and appends one table to RESULTS.md.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402

from imaging.evaluate import main as evaluate_main  # noqa: E402

CONDITIONS = (("unseen", "random"), ("unseen", "clean"), ("training", "clean"))


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--data", required=True)
    p.add_argument("--limit", type=int, default=50, help="test shapes per kind")
    p.add_argument("--gallery", type=int, default=1000, help="training shapes per kind for nearest")
    p.add_argument("--weights", default=None)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default=None, help="folder for the JSON files (default: a temporary one)")
    args = p.parse_args()
    out = Path(args.out or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    rows = ["| views | style | method | geo | st |", "|---|---|---|---|---|"]
    commands = []
    for views, style in CONDITIONS:
        path = out / f"image_{views}_{style}.json"
        argv = ["--task", "image", "--data", args.data, "--json", str(path), "--limit", str(args.limit),
                "--gallery", str(args.gallery), "--views", views, "--style", style, "--threads", str(args.threads)]
        if args.weights:
            argv += ["--weights", args.weights]
        evaluate_main(argv)
        commands.append("structedit evaluate " + " ".join(argv).replace(str(path), "OUT.json"))
        for method, r in json.loads(path.read_text()).items():
            rows.append(f"| {views} | {style} | {method} | {r['geo']:.4f} | {r['st']:.4f} |")
    note = (f"{args.limit} distinct test shapes per kind (chair, sofa, stool), one seeded render each. views: unseen = "
            "elevation 40-50 deg (training: -5..35), training = fresh cameras from the training ranges; style: random = "
            "the training appearance randomisation with unseen seeds, clean = grey shaded boxes on white. nearest: "
            f"gallery of {args.gallery} distinct training shapes per kind x 2 training-range views in the same style. "
            "geo = geo_distance(true, predicted), st = struct_distance(true, predicted) (lower is better).")
    append_result("Imaging: image -> structure (structedit evaluate --task image)", " ; ".join(commands),
                  note + "\n\n" + "\n".join(rows))


if __name__ == "__main__":
    main()
