"""A cross-modal analogy: the edit shown by two images (edit_a.png -> edit_b.png), applied to a cloud.

``python examples/image_analogy.py`` (the same as
``pointcloud_analogy examples/edit_a.png examples/edit_b.png examples/chair.ply``).
"""
from pathlib import Path

from pipeline import EditPipeline, write_cloud

HERE = Path(__file__).resolve().parent


def main(out: str = "edits_analogy") -> None:
    pipe = EditPipeline.from_pretrained()
    result = pipe.analogy(HERE / "edit_a.png", HERE / "edit_b.png", HERE / "chair.ply")
    Path(out).mkdir(exist_ok=True)
    write_cloud(result.clouds[0], Path(out) / "chair_analogy.ply")
    print(result.summaries[0])


if __name__ == "__main__":
    main()
