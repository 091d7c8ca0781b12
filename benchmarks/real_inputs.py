"""Inputs unlike the training clouds, shared by ``rotation_invariance.py`` and ``refusal.py``.

- ``synthetic_test_clouds``: held-out shapes (the test split of a ``structedit synth`` folder) as
  scan-like clouds (the evaluation's randomisation: noise, density gradients, holes, outliers);
- ``mesh_furniture``: chairs, stools and sofas built here from trimesh primitives (legs as
  cylinders or boxes, pedestal bases, slatted or solid backs, arms, stretchers), written as OBJ and
  read back through ``segmentation.point_io`` (area-weighted samples, as a user's mesh);
- ``furniture_world_meshes``: held-out chairs, tables and cabinets of the furniture world rebuilt
  from their part meshes, written as OBJ and read the same way (the ``<cat>_geo`` sets hold 1,000
  points per part whatever its size, so a cloud drawn from them repeats points, and its median
  spacing, the floating test's unit, is that of the repeats); ``furniture_world_labelled``: the same
  shapes as labelled clouds sampled on their leaves' meshes, for the segmentation benchmark;
- ``scan_variants``: furniture clouds made harder: a quarter cut off one side (a scan that missed
  it), heavier noise, fewer points;
- ``real_chair``: the PartNet chair cloud of ``../shared/data/real/structurenet_example`` (y up);
- ``non_furniture``: spheres, boxes, cylinders, cones, tori, a car, a lamp, a mug, the real PartNet
  bottle, noise, degenerate clouds.
Every builder is seeded; all clouds are y up.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

SHARED = Path("/work/shared")  # the shared folder beside the repository (the benchmarks' --shared default)
REAL_CHAIR = SHARED / "data/real/structurenet_example/example_pc.pts"
REAL_BOTTLE = SHARED / "data/real/partnet_record_bottle_3763/point_sample/pts-10000.pts"
MESH_POINTS = 10_000


def synthetic_test_clouds(data: str, per_kind: int, seed: int = 0, points: int = 4096, labelled: bool = False):
    """{"synthetic <kind>": [(N, 3) clouds]} of the test split's shapes (``evaluate --task segment``'s
    clouds; their yaw within the training range); ``labelled``: the ``LabelledCloud``s instead."""
    from segmentation.evaluate import pick_entries, randomised_clouds
    from structedit.datasets import SynthDataset

    dataset = SynthDataset(data, "test")
    entries = pick_entries(dataset, per_kind * len(dataset.kinds), seed)
    out: dict[str, list] = {}
    for kind, cloud, _ in randomised_clouds(dataset, entries, points, seed):
        out.setdefault(f"synthetic {kind}", []).append(cloud if labelled else cloud.points.astype(np.float64))
    return out


def _box(size, centre):
    import trimesh

    return trimesh.creation.box(extents=size, transform=trimesh.transformations.translation_matrix(centre))


def _bar(a, b, radius, round_bar=True):
    """A cylinder (or a square bar) from point a to point b."""
    import trimesh

    a, b = np.asarray(a, float), np.asarray(b, float)
    if round_bar:
        return trimesh.creation.cylinder(radius=radius, segment=np.stack([a, b]), sections=16)
    length = np.linalg.norm(b - a)
    bar = trimesh.creation.box(extents=(2 * radius, length, 2 * radius))
    axis = (b - a) / length
    rot = trimesh.geometry.align_vectors([0, 1, 0], axis)
    rot[:3, 3] = (a + b) / 2
    bar.apply_transform(rot)
    return bar


def build_chair(rng: np.random.Generator, arms: bool | None = None, back: bool = True, sofa: bool = False):
    """A trimesh chair (or stool without a back, or a sofa): seat, legs or pedestal, back, arms."""
    import trimesh

    parts = []
    w = rng.uniform(1.6, 2.6) if sofa else rng.uniform(0.8, 1.1)
    d = rng.uniform(0.8, 1.0) if sofa else rng.uniform(0.75, 1.0)
    h = rng.uniform(0.35, 0.5) if sofa else rng.uniform(0.8, 1.0)
    t = rng.uniform(0.2, 0.35) if sofa else rng.uniform(0.05, 0.12)
    parts.append(_box((w, t, d), (0, h - t / 2, 0)))
    round_legs = rng.random() < 0.5
    r = rng.uniform(0.03, 0.05)
    if sofa:
        for sx in (-1, 1):
            for sz in (-1, 1):
                parts.append(_box((0.08, h - t, 0.08), (sx * (w / 2 - 0.06), (h - t) / 2, sz * (d / 2 - 0.06))))
    elif rng.random() < 0.25:  # a swivel chair: column, five feet
        parts.append(_bar((0, 0.1, 0), (0, h - t, 0), 0.05))
        for k in range(5):
            a = 2 * np.pi * k / 5
            parts.append(_bar((0, 0.08, 0), (0.45 * np.cos(a), 0.03, 0.45 * np.sin(a)), 0.03, round_bar=False))
    else:
        inset = rng.uniform(0.03, 0.1)
        corners = [(sx * (w / 2 - inset), sz * (d / 2 - inset)) for sx in (-1, 1) for sz in (-1, 1)]
        for x, z in corners:
            parts.append(_bar((x, 0, z), (x, h - t, z), r, round_legs))
        if rng.random() < 0.5:  # stretchers
            y = rng.uniform(0.15, 0.35) * h
            for (x0, z0), (x1, z1) in ((corners[0], corners[1]), (corners[2], corners[3]),
                                       (corners[0], corners[2]), (corners[1], corners[3])):
                parts.append(_bar((x0, y, z0), (x1, y, z1), r * 0.6, round_legs))
    if back:
        bh = rng.uniform(0.5, 0.7) if sofa else rng.uniform(0.7, 1.1)
        bt = rng.uniform(0.15, 0.3) if sofa else rng.uniform(0.04, 0.08)
        z = -d / 2 + bt / 2
        if not sofa and rng.random() < 0.5:  # slats between two posts and a top rail
            for x in (-w / 2 + 0.04, w / 2 - 0.04):
                parts.append(_box((0.06, bh, bt), (x, h + bh / 2, z)))
            parts.append(_box((w, 0.08, bt), (0, h + bh - 0.04, z)))
            for x in np.linspace(-w / 2 + 0.2, w / 2 - 0.2, rng.integers(2, 5)):
                parts.append(_box((0.05, bh - 0.08, bt * 0.6), (x, h + (bh - 0.08) / 2, z)))
        else:
            parts.append(_box((w, bh, bt), (0, h + bh / 2, z)))
    if arms if arms is not None else rng.random() < 0.4 or sofa:
        ah = rng.uniform(0.2, 0.3)
        aw = rng.uniform(0.15, 0.3) if sofa else 0.06
        for sx in (-1, 1):
            x = sx * (w / 2 - aw / 2)
            parts.append(_box((aw, 0.05 if not sofa else ah, d * 0.85), (x, h + ah - (0.025 if not sofa else ah / 2), 0.05 * d)))
            if not sofa:
                parts.append(_bar((x, h, d * 0.35), (x, h + ah, d * 0.35), 0.025))
    return trimesh.util.concatenate(parts)


def source_options(description: str, per_category: int = 10, meshes: int = 6):
    """An argparse parser of the sources the real-input benchmarks draw from: --sa, --furniture,
    --per-category, --meshes and --seed."""
    import argparse

    p = argparse.ArgumentParser(description=description)
    p.add_argument("--sa", default="/work/data/sa", help="ShapeAssembly import (StructureNet folder)")
    p.add_argument("--furniture", default="/work/data/furniture", help="`structedit synth --family furniture` folder")
    p.add_argument("--per-category", type=int, default=per_category)
    p.add_argument("--meshes", type=int, default=meshes, help="built chair meshes (stools and sofas: a third)")
    p.add_argument("--seed", type=int, default=0)
    return p


def mesh_furniture(count: int = 10, seed: int = 0):
    """{"mesh chair" | "mesh stool" | "mesh sofa": [(N, 3) clouds]}: built meshes, exported as OBJ and
    sampled by ``segmentation.point_io.read_cloud``."""
    from segmentation.point_io import read_cloud

    rng = np.random.default_rng(seed)
    kinds = {"mesh chair": dict(), "mesh stool": dict(back=False, arms=False), "mesh sofa": dict(sofa=True)}
    sizes = {"mesh chair": count, "mesh stool": max(2, count // 3), "mesh sofa": max(2, count // 3)}
    out: dict[str, list[np.ndarray]] = {}
    with tempfile.TemporaryDirectory() as folder:
        for name, options in kinds.items():
            for i in range(sizes[name]):
                path = Path(folder) / f"{name.replace(' ', '_')}_{i}.obj"
                build_chair(rng, **options).export(path)
                out.setdefault(name, []).append(read_cloud(path, points=MESH_POINTS, seed=i).points)
    return out


def furniture_world_meshes(per_category: int, seed: int = 1, sources: int = 300,
                           yaw: bool = True) -> dict[str, list[np.ndarray]]:
    """{"table" | "storage" | "chair": [(N, 3) clouds]}: the first ``per_category`` test shapes of
    ``structedit synth --family furniture --sources {sources} --seed {seed}`` (the benchmark set),
    rebuilt from the generator, their meshes turned by a random yaw about y (seeded), exported as OBJ
    and read by ``segmentation.point_io.read_cloud`` (``MESH_POINTS`` area-weighted samples)."""
    import trimesh

    from segmentation.point_io import read_cloud

    out: dict[str, list[np.ndarray]] = {}
    with tempfile.TemporaryDirectory() as folder:
        for category, k, index in furniture_world_test_shapes(per_category, seed, sources):
            mesh = furniture_mesh(category, seed, index)
            turn = np.random.default_rng([seed, k]).uniform(-np.pi, np.pi) if yaw else 0.0
            mesh.apply_transform(trimesh.transformations.rotation_matrix(turn, (0, 1, 0)))
            path = Path(folder) / f"{category}_{index:05d}.obj"
            mesh.export(path)
            out.setdefault(category, []).append(read_cloud(path, points=MESH_POINTS, seed=k).points)
    return out


def furniture_world_test_shapes(per_category: int, seed: int, sources: int) -> list[tuple[str, int, int]]:
    """(category, k, shape index) of the first ``per_category`` test shapes of each category of
    ``structedit synth --family furniture --sources {sources} --seed {seed}``, k counting within a category."""
    from structedit.shapeassembly.importer import held_out_ids
    from structedit.synthetic.furniture.writer import CATEGORIES, TEST_FRACTION, shape_id

    test = sorted(held_out_ids([shape_id(i) for i in range(sources)], TEST_FRACTION, seed))
    return [(category, k, int(name)) for category in CATEGORIES for k, name in enumerate(test[:per_category])]


def furniture_world_labelled(per_category: int, points: int = 4096, seed: int = 1, sources: int = 300,
                             yaw_max: float = np.pi / 4):
    """Labelled clouds of the first ``per_category`` test shapes per category of the furniture
    world set (as ``furniture_world_meshes``): ``points`` samples uniform by area on the union of the
    leaves' meshes, no noise (a mesh file), turned about y by U(-yaw_max, yaw_max) (seeded) ->
    [(category folder, cloud with ``points`` (N, 3) and ``leaf`` (N,) into ``shape.leaves()``, the
    true shape turned the same way)], as ``segmentation.evaluate.evaluate_clouds`` takes them."""
    from types import SimpleNamespace

    from segmentation.clouds import CloudTransform
    from segmentation.evaluate import transform_shape
    from structedit.shapeassembly.importer import FOLDERS
    from structedit.synthetic.furniture.writer import CATEGORIES, build_solids

    out = []
    for category, k, index in furniture_world_test_shapes(per_category, seed, sources):
        shape, solids = build_solids(category, seed, index)
        triangles = [np.concatenate([s.triangles() for s in solids[leaf.id]]) for leaf in shape.leaves()]
        owner = np.concatenate([np.full(len(t), i) for i, t in enumerate(triangles)])
        tri = np.concatenate(triangles)  # (F, 3, 3)
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        rng = np.random.default_rng([seed, list(CATEGORIES).index(category), k])
        face = rng.choice(len(tri), size=points, p=area / area.sum())
        u, v = rng.random((2, points, 1))
        flip = (u + v > 1)[:, 0]
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        a, b, c = tri[face, 0], tri[face, 1], tri[face, 2]
        transform = CloudTransform(yaw=float(rng.uniform(-yaw_max, yaw_max)))
        cloud = SimpleNamespace(points=transform.apply(a + u * (b - a) + v * (c - a)), leaf=owner[face])
        out.append((FOLDERS[category], cloud, transform_shape(shape, transform)))
    return out


def furniture_mesh(category: str, seed: int, index: int):
    """One furniture-world shape's leaves' meshes as one trimesh (the shape's unit frame)."""
    import trimesh

    from structedit.synthetic.furniture.writer import build_solids

    _, solids = build_solids(category, seed, index)
    return trimesh.util.concatenate([trimesh.Trimesh(s.vertices(), s.mesh.faces, process=False) for s in solids[0]])


def scan_variants(clouds: list[np.ndarray], seed: int = 0) -> dict[str, list[np.ndarray]]:
    """{variant: [(M, 3) clouds]} of y-up furniture clouds: "partial" (the quarter of the points
    farthest along a random horizontal direction removed, as a scan that missed that side), "noisy"
    (Gaussian noise of 1.5% of the cloud's radius about its centre added: about twice the training
    clouds' largest, 0.8% of the unit sphere) and "2,000 points" (a random subset)."""
    from segmentation.clouds import side_cut

    rng = np.random.default_rng(seed)
    out: dict[str, list[np.ndarray]] = {"partial": [], "noisy": [], "2,000 points": []}
    for points in clouds:
        out["partial"].append(points[side_cut(points, 0.25, rng)])
        radius = float(np.linalg.norm(points - points.mean(axis=0), axis=1).max())
        out["noisy"].append(points + rng.normal(scale=0.015 * radius, size=points.shape))
        out["2,000 points"].append(points[rng.choice(len(points), min(2000, len(points)), replace=False)])
    return out


def real_chair() -> dict[str, list[np.ndarray]]:
    """{"real PartNet chair": [(18000, 3)]} (empty when the shared data is not here)."""
    from segmentation.point_io import read_cloud

    return {"real PartNet chair": [read_cloud(REAL_CHAIR).points]} if REAL_CHAIR.is_file() else {}


def non_furniture(seed: int = 0) -> dict[str, np.ndarray]:
    """name -> (N, 3) cloud of something that is not a chair, sofa or stool."""
    import trimesh

    rng = np.random.default_rng(seed)
    t = trimesh.transformations

    def sample(mesh, n=MESH_POINTS):
        return trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(1 << 30)))[0]

    car = trimesh.util.concatenate([_box((4.0, 0.8, 1.8), (0, 0.7, 0)), _box((2.0, 0.6, 1.6), (-0.3, 1.4, 0))]
                                   + [_bar((x, 0.35, z - 0.15), (x, 0.35, z + 0.15), 0.35)
                                      for x in (-1.3, 1.3) for z in (-0.85, 0.85)])
    lamp = trimesh.util.concatenate([_bar((0, 0, 0), (0, 0.05, 0), 0.4), _bar((0, 0.05, 0), (0, 1.6, 0), 0.03),
                                     trimesh.creation.cone(0.4, 0.5, transform=t.concatenate_matrices(
                                         t.translation_matrix([0, 1.9, 0]), t.rotation_matrix(np.pi / 2, [1, 0, 0])))])
    mug = trimesh.util.concatenate([trimesh.creation.annulus(0.35, 0.4, 0.9, transform=t.rotation_matrix(np.pi / 2, [1, 0, 0])),
                                    trimesh.creation.torus(0.22, 0.04, transform=t.concatenate_matrices(
                                        t.translation_matrix([0.55, 0, 0]), t.rotation_matrix(np.pi / 2, [1, 0, 0])))])
    clouds = {
        "sphere": sample(trimesh.creation.icosphere(3)),
        "cube": sample(trimesh.creation.box()),
        "long box": sample(trimesh.creation.box((3.0, 0.5, 0.7))),
        "cylinder": sample(trimesh.creation.cylinder(0.5, 2.0)),
        "cone": sample(trimesh.creation.cone(0.6, 1.5)),
        "torus": sample(trimesh.creation.torus(1.0, 0.3)),
        "car": sample(car),
        "floor lamp": sample(lamp),
        "mug": sample(mug),
        "uniform noise": rng.uniform(-1, 1, (MESH_POINTS, 3)),
        "gaussian blob": rng.normal(size=(MESH_POINTS, 3)),
        "plane": np.c_[rng.uniform(-1, 1, (MESH_POINTS, 2)), np.zeros(MESH_POINTS)][:, [0, 2, 1]],
        "line": np.outer(rng.uniform(-1, 1, MESH_POINTS), [0.3, 1.0, 0.2]),
        "one point 400 times": np.ones((400, 3)),
        "20 distinct points": np.repeat(rng.normal(size=(20, 3)), 20, axis=0),
    }
    if REAL_BOTTLE.is_file():
        from segmentation.point_io import read_cloud

        clouds["real PartNet bottle"] = read_cloud(REAL_BOTTLE).points
    return clouds
