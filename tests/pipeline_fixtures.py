"""Shared helpers of the pipeline tests: a hand-built chair, labelled clouds sampled from it, and
tiny stand-in components (segmenter, editor, image encoder) with the real components' interfaces."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from structedit.box import sample_box_surfaces
from structedit.delta import IDENTITY_BOX_DELTA, KEEP, ShapeDelta
from structedit.shape import Part, Shape

Q0 = [1.0, 0.0, 0.0, 0.0]


def box(center, size, quat=Q0) -> np.ndarray:
    return np.array([*center, *size, *quat], dtype=np.float64)


def leaf(label, center, size, quat=Q0) -> Part:
    return Part(label, box(center, size, quat))


def chair() -> Shape:
    """A small chair in the synthetic taxonomy: seat, four legs, a one-surface back.

    Pre-order: 0 chair, 1 chair_seat, 2 chair_base, 3-6 legs, 7 chair_back, 8 back_surface,
    9 back_single_surface.
    """
    legs = [leaf("leg", (x, -0.35, z), (0.06, 0.5, 0.06)) for x in (-0.25, 0.25) for z in (-0.25, 0.25)]
    root = Part("chair", box((0, 0, 0), (0.6, 1.2, 0.6)), [
        leaf("chair_seat", (0, -0.05, 0), (0.6, 0.1, 0.6)),
        Part("chair_base", box((0, -0.35, 0), (0.56, 0.5, 0.56)), legs),
        Part("chair_back", box((0, 0.3, -0.27), (0.6, 0.6, 0.06)), [
            Part("back_surface", box((0, 0.3, -0.27), (0.6, 0.6, 0.06)), [
                leaf("back_single_surface", (0, 0.3, -0.27), (0.6, 0.6, 0.06))])]),
    ])
    return Shape(root, name="hand_chair")


def armchair() -> Shape:
    """``chair()`` with two arms (armrest and support each) and two bar stretchers between its legs."""
    shape = chair()
    base = shape.root.children[1]
    base.children += [leaf("bar_stretcher", (0, -0.45, z), (0.5, 0.04, 0.04)) for z in (-0.25, 0.25)]
    shape.root.children += [Part("chair_arm", box((x, 0.1, 0), (0.06, 0.32, 0.5)), [
        leaf("armrest", (x, 0.24, 0), (0.06, 0.04, 0.5)), leaf("armsupport", (x, 0.07, 0.2), (0.05, 0.2, 0.05))])
        for x in (-0.3, 0.3)]
    return Shape(shape.root, name="hand_armchair")


def table() -> Shape:
    """A small table in PartNet's table taxonomy: a top board on four legs.

    Pre-order: 0 table, 1 regular_table, 2 tabletop, 3 tabletop_surface, 4 board, 5 table_base,
    6 regular_leg_base, 7-10 legs.
    """
    from structedit.taxonomy import load_taxonomy

    legs = [leaf("leg", (x, -0.25, z), (0.06, 0.6, 0.06)) for x in (-0.4, 0.4) for z in (-0.25, 0.25)]
    top = box((0, 0.1, 0), (1.0, 0.08, 0.6))
    base = box((0, -0.25, 0), (0.86, 0.6, 0.56))
    root = Part("table", box((0, -0.15, 0), (1.0, 0.6, 0.6)), [
        Part("regular_table", box((0, -0.15, 0), (1.0, 0.6, 0.6)), [
            Part("tabletop", top, [Part("tabletop_surface", top, [Part("board", top)])]),
            Part("table_base", base, [Part("regular_leg_base", base, legs)])])])
    return Shape(root, load_taxonomy("partnet_table"), name="hand_table")


def labelled_cloud(shape: Shape, n: int = 2000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Points on the leaf boxes of ``shape`` and the pre-order part index of each: (n, 3), (n,)."""
    parts = shape.parts()
    leaf_index = np.array([i for i, p in enumerate(parts) if p.is_leaf])
    points, which = sample_box_surfaces(shape.leaf_boxes(), n, seed)
    return points, leaf_index[which]


def identity_delta(shape: Shape) -> ShapeDelta:
    n = shape.num_nodes()
    return ShapeDelta(np.full(n, KEEP), np.tile(IDENTITY_BOX_DELTA, (n, 1)), [])


@dataclass
class SegmentationResult:
    shape: Shape
    point_part: np.ndarray
    semantic: np.ndarray
    instance: np.ndarray
    yaw_scores: np.ndarray = field(default_factory=lambda: np.zeros(0))


class OracleSegmenter:
    """Assigns each point to the nearest leaf box surface of a known shape.

    ``pairs``: (shape, points) for every cloud the pipeline will segment, the shape in the frame of
    its points; a call is matched to its pair by the number of points (and the pipeline's
    unit-sphere normalisation is undone by ``Frame.fit``). ``unlabelled`` points get -1.
    """

    def __init__(self, *pairs, unlabelled: int = 0):
        from pipeline.frame import Frame

        self.shapes = {len(points): Frame.fit(points).shape_to_unit(shape) for shape, points in pairs}
        self.unlabelled = unlabelled
        self.calls: list[int] = []
        self.yaws: list[float | None] = []  # the yaw each ``segment`` call was given
        self.found_yaw: float | None = None  # what ``classify`` says it found

    def classify(self, points: np.ndarray, seed: int = 0) -> tuple[str, float | None]:
        """(the root label of the shape matched to ``points``, ``found_yaw``)."""
        return self._shape(points).root.label, self.found_yaw

    def _shape(self, points: np.ndarray) -> Shape:
        return self.shapes.get(len(points)) or next(iter(self.shapes.values()))

    def segment(self, points: np.ndarray, seed: int = 0, yaw: float | None = None,
                category: str | None = None) -> SegmentationResult:
        from pipeline.backproject import nearest_leaf

        self.calls.append(len(points))
        self.yaws.append(yaw)
        self.asked = category
        shape = self._shape(points)
        part = nearest_leaf(shape, points)
        part[:self.unlabelled] = -1
        return SegmentationResult(shape.copy(), part, part.copy(), part.copy(),
                                  yaw_scores=np.array([0.5, np.nan, 0.25, np.nan]))  # two turns not scored


def tiny_editor(seed: int = 0):
    """A randomly initialised StructEdit cVAE (hidden size 16) of the synthetic taxonomy."""
    import torch

    from structedit.model_structedit import StructEdit, StructEditConfig

    torch.manual_seed(seed)
    return StructEdit(StructEditConfig(feature_size=16, hidden_size=16)).eval()


class LookupImageEncoder:
    """An image encoder stand-in: the shape registered for an image's top-left pixel value."""

    def __init__(self, shapes: dict[int, Shape]):
        self.shapes = shapes

    def predict(self, image) -> Shape:
        from imaging.image_io import load_image

        return self.shapes[int(load_image(image)[0, 0, 0])].copy()


class DeltaEditor:
    """An editor stand-in that 'decodes' every code into a fixed delta (deterministic edits)."""

    def __init__(self, delta: ShapeDelta, feature_size: int = 4):
        from types import SimpleNamespace

        self.delta = delta
        self.config = SimpleNamespace(feature_size=feature_size)
        self.encoded: list = []

    def encode_delta(self, sources, deltas):
        import torch

        self.encoded.extend(deltas)
        return torch.zeros(len(sources), self.config.feature_size)

    def decode_delta(self, sources, z):
        return [ShapeDelta(self.delta.types.copy(), self.delta.box_deltas.copy(),
                           [(i, p.copy()) for i, p in self.delta.added]) for _ in sources]

    def generate_deltas(self, source, n, seed=0):
        if n < 1:
            raise ValueError(f"the number of edits must be at least 1, got {n}")
        return self.decode_delta([source] * n, None)


def tiny_segmenter(seed: int = 0):
    """A randomly initialised tiny ``PartSegmenter`` (segmentation's tiny network, 256 points)."""
    import torch

    from segmentation.network import PartSegNet
    from segmentation.segmenter import PartSegmenter
    from segmentation.train import tiny_config

    torch.manual_seed(seed)
    return PartSegmenter(PartSegNet(tiny_config(n_points=256)).eval())
