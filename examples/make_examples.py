"""Regenerate the example files (deterministic): ``python examples/make_examples.py``.

Shapes come from the synthetic generator (dataset seed 0, test sources 190-193, which no bundled
model was trained on); clouds are sampled from their leaves with the segmentation package's
labelled-cloud sampler (rounded / cylindrical part surfaces, mild noise, no random pose) and
written as binary PLY with the ground-truth ``semantic`` and ``part`` labels per point. Images
are renders of the shapes by ``imaging.render_shape``.

- chair.ply, sofa.ply, stool.ply: clouds to edit;
- like_a.ply -> like_b.ply: an edit shown on another chair (arms and a stretcher added) for
  ``edit_pointcloud chair.ply --like like_a.ply like_b.ply``;
- edit_a.png -> edit_b.png: the same edit as images, for ``pointcloud_analogy``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATASET_SEED = 0
N_POINTS = 4000
IMAGE_SIZE = 256
PLAIN = {"back": 0, "leg": 0, "stretcher": 0, "arm": 0}  # slab back, short legs, nothing else
EDITED = {"back": 0, "leg": 0, "stretcher": 1, "arm": 1}  # plus an O stretcher and T arms
CLOUDS = {  # file -> (kind, source, variant sub-indices)
    "chair.ply": ("chair", 190, PLAIN),
    "sofa.ply": ("sofa", 191, {**PLAIN, "arm": 1}),
    "stool.ply": ("stool", 192, {**PLAIN, "leg": 1}),
    "like_a.ply": ("chair", 193, PLAIN),
    "like_b.ply": ("chair", 193, EDITED),
}
IMAGES = {"edit_a.png": ("chair", 193, PLAIN), "edit_b.png": ("chair", 193, EDITED)}


def example_shape(kind: str, source: int, sub: dict):
    from structedit.synthetic import build_shape, encode_variant, source_params

    return build_shape(kind, source_params(DATASET_SEED, kind, source), encode_variant(sub))


def example_cloud(shape, seed: int):
    """A labelled ``PointCloud`` of ``N_POINTS`` points on the shape's part surfaces."""
    from segmentation.point_io import PointCloud
    from segmentation.clouds import CloudConfig, make_cloud

    config = CloudConfig(n_points=N_POINTS, missing_prob=0.0, outlier_max_fraction=0.0, noise_max=0.003,
                         density=1.0, yaw_max=0.0, scale_range=(1.0, 1.0), shift_max=0.0)
    c = make_cloud(shape, np.random.default_rng(seed), config)
    return PointCloud(c.points, properties={"semantic": c.semantic.astype(np.int32), "part": c.part.astype(np.int32)})


def main() -> None:
    import cv2

    from imaging.render import render_shape
    from segmentation.point_io import write_cloud
    from structedit.atomic import atomic_path

    for seed, (name, spec) in enumerate(CLOUDS.items()):
        write_cloud(example_cloud(example_shape(*spec), seed), HERE / name)
        print("wrote", HERE / name)
    for name, spec in IMAGES.items():
        with atomic_path(HERE / name) as tmp:
            cv2.imwrite(str(tmp), render_shape(example_shape(*spec), size=IMAGE_SIZE)[..., ::-1])
        print("wrote", HERE / name)


if __name__ == "__main__":
    main()
