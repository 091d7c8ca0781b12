"""Eight structure-aware edits of a point cloud: ``python examples/edit_variations.py [cloud] [out]``.

The same as ``edit_pointcloud examples/chair.ply -n 8 --out edits``, through the Python API.
"""
import sys
from pathlib import Path

from pipeline import EditPipeline, write_cloud
from pipeline.preview import save_preview

HERE = Path(__file__).resolve().parent


def main(cloud: str = str(HERE / "chair.ply"), out: str = "edits_variations") -> None:
    pipe = EditPipeline.from_pretrained()  # bundled weights, CPU, offline; loaded when first used
    result = pipe.generate(cloud, n=8, seed=0)
    Path(out).mkdir(exist_ok=True)
    for k, (edited, summary) in enumerate(zip(result.clouds, result.summaries)):
        write_cloud(edited, Path(out) / f"edit_{k:02d}.ply")
        print(f"edit {k}: {summary}")
    save_preview(result, Path(out) / "preview.png")


if __name__ == "__main__":
    main(*sys.argv[1:])
