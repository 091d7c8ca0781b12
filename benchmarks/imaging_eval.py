"""Image -> structure on unseen views of the synthetic test shapes: encoder vs nearest vs ceiling.

python benchmarks/imaging_eval.py --data /work/data/synth --limit 100 [--weights ...]
(runs `structedit evaluate --task image` and appends its table to RESULTS.md)
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402

from imaging.evaluate import main as evaluate_main, markdown_table  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--data", required=True)
    p.add_argument("--limit", type=int, default=100, help="test shapes per kind")
    p.add_argument("--gallery", type=int, default=1000)
    p.add_argument("--weights", default=None)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", default=None, help="also keep the JSON here")
    args = p.parse_args()
    out = args.json or str(Path(tempfile.mkdtemp()) / "image.json")
    argv = ["--task", "image", "--data", args.data, "--json", out, "--limit", str(args.limit),
            "--gallery", str(args.gallery), "--threads", str(args.threads)]
    if args.weights:
        argv += ["--weights", args.weights]
    evaluate_main(argv)
    results = json.loads(Path(out).read_text())
    note = (f"{args.limit} distinct test shapes per kind (chair, sofa, stool), one unseen view each (elevation "
            f"40-50 deg, training views -5..35); nearest: gallery of {args.gallery} training shapes per kind x 2 "
            "views; geo = geo_distance(true, predicted), st = struct_distance(true, predicted).")
    append_result("Imaging: image -> structure (structedit evaluate --task image)",
                  "structedit evaluate " + " ".join(argv).replace(out, "OUT.json"),
                  note + "\n\n" + markdown_table(results))


if __name__ == "__main__":
    main()
