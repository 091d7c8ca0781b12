"""Regenerate the example files (deterministic): ``python examples/make_examples.py``.

Shapes come from the synthetic generator (dataset seed 0, test sources 190-193, which no bundled
model was trained on); clouds are sampled from their leaves with the segmentation package's
labelled-cloud sampler (rounded / cylindrical part surfaces, mild noise, no random pose) and
written as binary PLY with the ground-truth ``semantic`` and ``part`` labels per point. Images
are renders of the shapes by ``imaging.render_shape``.

- chair.ply, sofa.ply, stool.ply: clouds to edit;
- like_a.ply -> like_b.ply: an edit shown on another chair (arms and a stretcher added) for
  ``edit_pointcloud chair.ply --like like_a.ply like_b.ply``;
- edit_a.png -> edit_b.png: the same edit as images, for ``pointcloud_analogy``;
- table.ply, cabinet.ply: a table and a cabinet of the furniture world (``structedit synth --family
  furniture``, seed 1, test shapes 69 and 5), sampled area-weighted on their part meshes;
- table_a.png -> table_b.png, cabinet_a.png -> cabinet_b.png: edits shown on other furniture-world
  test shapes (79: its stretchers removed; 68: its doors removed), for
  ``pointcloud_analogy table_a.png table_b.png table.ply`` (and the cabinet's likewise).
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
FURNITURE_SEED = 1
FURNITURE = {"table.ply": ("table", 69), "cabinet.ply": ("storage", 5)}  # file -> (category, test shape index)
FURNITURE_IMAGES = {  # file -> (category, test shape index, the labels of the parts the edit removes)
    "table_a.png": ("table", 79, ()), "table_b.png": ("table", 79, ("bar_stretcher",)),
    "cabinet_a.png": ("storage", 68, ()), "cabinet_b.png": ("storage", 68, ("cabinet_door_surface", "handle", "hinge")),
}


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


def without(shape, labels: tuple[str, ...]):
    """A copy of ``shape`` without its leaves labelled one of ``labels`` (and the parts they leave empty)."""
    shape = shape.copy()

    def prune(part) -> bool:  # whether the part stays
        if part.is_leaf:
            return part.label not in labels
        part.children = [c for c in part.children if prune(c)]
        return bool(part.children)

    prune(shape.root)
    return shape


def furniture_cloud(category: str, index: int, seed: int):
    """A labelled ``PointCloud`` of ``N_POINTS`` points on the part meshes of a furniture-world shape."""
    from segmentation.point_io import PointCloud
    from structedit.synthetic.furniture.assembly import sample_points
    from structedit.synthetic.furniture.writer import build_solids

    shape, solids = build_solids(category, FURNITURE_SEED, index)
    walk = list(shape.walk())
    leaves = [k for k, (_, p) in enumerate(walk) if p.is_leaf]
    area = np.array([sum(0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()
                         for t in (s.triangles() for s in solids[walk[k][1].id])) for k in leaves])
    rng = np.random.default_rng(seed)
    counts = rng.multinomial(N_POINTS, area / area.sum())
    points = np.concatenate([sample_points(solids[walk[k][1].id], c, rng) for k, c in zip(leaves, counts)])
    part = np.repeat(leaves, counts)
    semantic = np.array([shape.taxonomy.id(walk[k][0]) for k in part])
    points = points + rng.normal(scale=0.003, size=points.shape)
    return PointCloud(points, properties={"semantic": semantic.astype(np.int32), "part": part.astype(np.int32)})


def main() -> None:
    import cv2

    from imaging.render import render_shape
    from segmentation.point_io import write_cloud
    from structedit.atomic import atomic_path
    from structedit.synthetic.furniture.writer import build_solids

    for seed, (name, spec) in enumerate(CLOUDS.items()):
        write_cloud(example_cloud(example_shape(*spec), seed), HERE / name)
        print("wrote", HERE / name)
    for seed, (name, spec) in enumerate(FURNITURE.items(), len(CLOUDS)):
        write_cloud(furniture_cloud(*spec, seed), HERE / name)
        print("wrote", HERE / name)
    shapes = {name: example_shape(*spec) for name, spec in IMAGES.items()}
    for name, (category, index, removed) in FURNITURE_IMAGES.items():
        shapes[name] = without(build_solids(category, FURNITURE_SEED, index)[0], removed)
    for name, shape in shapes.items():
        with atomic_path(HERE / name) as tmp:
            cv2.imwrite(str(tmp), render_shape(shape, size=IMAGE_SIZE)[..., ::-1])
        print("wrote", HERE / name)


if __name__ == "__main__":
    main()
