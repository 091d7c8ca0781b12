"""How tall furniture stands against its footprint: the evidence for ``segmentation.recogniser.TALLEST_TABLE``.

``height_over_width`` (height over the footprint rectangle's longer side) of every shape of the given
StructureNet folders (points on their leaf boxes, the train and test splits alike: the rule is a
fact about tables, not a fitted model), of the meshes built by ``real_inputs`` and of the
non-furniture clouds. A cloud that the furniture segmenter takes for a table and that stands taller than
``TALLEST_TABLE`` goes to the chair path (``EditPipeline._segment_points``).

``python benchmarks/table_height.py [--folders /work/data/sa/table_hier /work/data/real/chair_hier ...]``
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from real_inputs import mesh_furniture, non_furniture  # noqa: E402
from results import append_result  # noqa: E402

FOLDERS = ["/work/data/sa/table_hier", "/work/data/furniture/table_hier", "/work/data/real/chair_hier",
           "/work/data/furniture/chair_hier", "/work/data/sa/storagefurniture_hier"]


def folder_ratios(folder: str) -> np.ndarray:
    """(S,) ``height_over_width`` of the points on each shape's leaf boxes (150 per box)."""
    from segmentation.recogniser import height_over_width
    from structedit.box import box_points
    from structedit.partnet_io import load_shape

    return np.array([height_over_width(box_points(load_shape(path).leaf_boxes())[0].reshape(-1, 3))
                     for path in sorted(Path(folder).glob("*.json"))])


def main() -> None:
    from segmentation.recogniser import TALLEST_TABLE, height_over_width

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--folders", nargs="+", default=FOLDERS)
    args = p.parse_args()
    rows = ["| source | shapes | median | 99% | 99.9% | largest | above TALLEST_TABLE |", "|---|---:|---:|---:|---:|---:|---:|"]
    for folder in args.folders:
        r = folder_ratios(folder)
        q = np.quantile(r, [0.5, 0.99, 0.999, 1.0])
        rows.append(f"| `{folder}` | {len(r)} | " + " | ".join(f"{v:.2f}" for v in q) + f" | {(r > TALLEST_TABLE).sum()} |")
    clouds = {name: [c] for name, c in non_furniture().items()} | mesh_furniture(12)
    others = ["| cloud | height over width |", "|---|---|"]
    for name, group in clouds.items():
        values = [height_over_width(c) for c in group if np.ptp(c, axis=0).min() > 0]
        if values:
            others.append(f"| {name} | {', '.join(f'{v:.2f}' for v in values)} |")
    table = "\n".join(rows) + "\n\n" + "\n".join(others) + f"\n\n`TALLEST_TABLE` = {TALLEST_TABLE}."
    print(table)
    append_result("Furniture routing: how tall a table stands against its footprint",
                  " ".join(["python benchmarks/table_height.py", *sys.argv[1:]]), table)


if __name__ == "__main__":
    main()
