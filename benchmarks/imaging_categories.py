"""Image -> structure per category on real structures: each encoder against the nearest training
image and its StructureNet's ceiling, with bootstrap 95% intervals.

python benchmarks/imaging_categories.py --case chair /work/data/chairs_syn/chair_hier image_encoder chair_image_encoder \
    --case storage_furniture /work/data/sa/storagefurniture_hier storage_image_encoder [--limit 60]

Each ``--case CATEGORY DATA ENCODER...`` runs ``structedit evaluate --task image`` on the test split
of DATA (unseen views above the training range, the training's random appearance) once per encoder
(a bundled name or a path); ``nearest`` and ``ceiling`` are printed with each encoder, because the
ceiling is that encoder's StructureNet. One table is appended to RESULTS.md.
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


def cell(result: dict, key: str) -> str:
    lo, hi = result[f"{key}_ci"]
    return f"{result[key]:.3f} ({lo:.3f}-{hi:.3f})"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", nargs="+", action="append", required=True, metavar="CATEGORY DATA ENCODER",
                   help="a category's name, its StructureNet folder and one or more encoders")
    p.add_argument("--limit", type=int, default=60, help="test shapes per category")
    p.add_argument("--gallery", type=int, default=1000, help="training shapes for nearest")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default=None, help="folder for the JSON files (default: a temporary one)")
    args = p.parse_args()
    out = Path(args.out or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    rows = ["| category | encoder | encoder: geo | st | nearest training image: geo | st | ceiling: geo | st |",
            "|---|---|---|---|---|---|---|---|"]
    commands = []
    for case in args.case:
        if len(case) < 3:
            p.error(f"--case needs a category, a data folder and an encoder, got {' '.join(case)}")
        category, data, *encoders = case
        for encoder in encoders:
            path = out / f"image_{category}_{Path(encoder).stem}.json"
            argv = ["--task", "image", "--data", data, "--json", str(path), "--limit", str(args.limit),
                    "--gallery", str(args.gallery), "--gallery-views", "2", "--image-encoder", encoder,
                    "--threads", str(args.threads)]
            commands.append("structedit evaluate " + " ".join(argv))
            evaluate_main(argv)
            r = json.loads(path.read_text())
            rows.append(f"| {category} | `{encoder}` | " + " | ".join(
                cell(r[m], k) for m in ("encoder", "nearest", "ceiling") for k in ("geo", "st")) + " |")
    table = "\n".join(rows) + (
        f"\n\n{args.limit} distinct test shapes per category (the data folder's test split, never seen in training), "
        "one render each from an unseen viewpoint (elevation 40-50 degrees, above every training view) with the "
        "training's random appearance; `nearest`: the shape of the nearest of "
        f"{args.gallery} training shapes x 2 views by image; `ceiling`: the encoder's StructureNet's own "
        "reconstruction of the true shape. geo = geo_distance(true, predicted), st = struct_distance(true, predicted), "
        "lower is better, bootstrap 95% intervals over the test shapes.")
    append_result("Image -> structure per category on real structures", "; ".join(commands), table)


if __name__ == "__main__":
    main()
