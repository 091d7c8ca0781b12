"""Transfer an edit between clouds: the change like_a -> like_b, applied to chair.ply.

``python examples/transfer_edit.py`` (the same as
``edit_pointcloud examples/chair.ply --like examples/like_a.ply examples/like_b.ply``).
"""
from pathlib import Path

from pipeline import EditPipeline, write_cloud

HERE = Path(__file__).resolve().parent


def main(out: str = "edits_transfer") -> None:
    pipe = EditPipeline.from_pretrained()
    result = pipe.transfer(HERE / "like_a.ply", HERE / "like_b.ply", HERE / "chair.ply")
    Path(out).mkdir(exist_ok=True)
    write_cloud(result.clouds[0], Path(out) / "chair_like_b.ply")
    print(result.summaries[0])


if __name__ == "__main__":
    main()
