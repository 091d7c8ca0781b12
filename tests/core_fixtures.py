"""Test trees for the core tests: random shapes that follow the synthetic taxonomy, and edits."""
from __future__ import annotations

import atexit
import json
import math
import shutil
import tempfile
from pathlib import Path

import numpy as np

from structedit.quaternion import quat_canonical, quat_mul
from structedit.shape import MAX_CHILDREN, Part, Shape
from structedit.taxonomy import load_taxonomy

SYNTHETIC = load_taxonomy("synthetic")


def _node(label: str, center, size, yaw: float = 0.0, children=None, edges=None) -> dict:
    """A StructureNet JSON node: box = centre, full sizes, xdir, ydir (a rotation of ``yaw`` rad about y)."""
    c, s = math.cos(yaw), math.sin(yaw)
    node = {"id": 0, "label": label, "box": [*center, *size, c, 0.0, -s, 0.0, 1.0, 0.0]}
    if children:
        node["children"] = children
    if edges:
        node["edges"] = edges
    return node


def partnet_chair_dict() -> dict:
    """A PartNet chair in the StructureNet hierarchy JSON, written by the tests (13 nodes, y up):
    chair / {chair_back / back_surface / back_single_surface, chair_seat / seat_surface /
    seat_single_surface, chair_base / regular_leg_base / 4 legs}, with ``edges`` on the root and the
    leg base as the released files have them. Parts are slightly rotated, as real annotations are."""
    legs = [_node("leg", (0.23 * sx, -0.52, 0.1 + 0.21 * sz), (0.14, 0.58, 0.14), yaw=0.02 * sx * sz)
            for sx, sz in ((-1, -1), (-1, 1), (1, -1), (1, 1))]
    sym = [{"part_a": 0, "part_b": 1, "type": "ROT_SYM", "params": []},
           {"part_a": 0, "part_b": 1, "type": "TRANS_SYM", "params": []}]
    adj = [{"part_a": 0, "part_b": 1, "type": "ADJ", "params": []},
           {"part_a": 1, "part_b": 0, "type": "ADJ", "params": []}]
    return _node("chair", (0.0061, 0.1139, 0.1048), (0.63, 1.78, 0.58), 0.001, [
        _node("chair_back", (0.004, 0.5, -0.145), (0.66, 1.15, 0.15), 0.01, [
            _node("back_surface", (0.002, 0.5, -0.136), (0.645, 1.12, 0.13), -0.02, [
                _node("back_single_surface", (-0.017, 0.48, -0.158), (0.7, 1.1, 0.147), 0.008)])]),
        _node("chair_seat", (-0.008, -0.147, 0.108), (0.645, 0.183, 0.543), 0.004, [
            _node("seat_surface", (-0.01, -0.15, 0.09), (0.63, 0.24, 0.52), -0.003, [
                _node("seat_single_surface", (-0.003, -0.14, 0.09), (0.64, 0.21, 0.61), 0.012)])]),
        _node("chair_base", (0.01, -0.53, 0.1), (0.61, 0.6, 0.58), 0.0, [
            _node("regular_leg_base", (0.003, -0.5, 0.09), (0.62, 0.56, 0.51), 0.0, legs, edges=sym)]),
    ], edges=adj)


def _write_partnet_chair() -> Path:
    folder = Path(tempfile.mkdtemp(prefix="partnet_chair_"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    path = folder / "chair_boxshape.json"
    path.write_text(json.dumps(partnet_chair_dict()))
    return path


PARTNET_CHAIR = _write_partnet_chair()  # the chair above, written once per test session


def random_quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def random_box(rng: np.random.Generator) -> np.ndarray:
    """(10,) box: centre in [-1, 1]^3, sizes in [0.05, 1], a uniformly random rotation."""
    return np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(0.05, 1, 3), random_quat(rng)])


def random_part(rng: np.random.Generator, path: str = "chair", max_children: int = 5) -> Part:
    """A random subtree whose labels follow the synthetic taxonomy's allowed children."""
    allowed = [SYNTHETIC.paths[i] for i in SYNTHETIC.child_ids(path)]
    children = []
    if allowed and rng.random() > 0.1:  # internal labels are sometimes leaves of the tree
        for _ in range(int(rng.integers(0, max_children + 1))):
            children.append(random_part(rng, allowed[int(rng.integers(len(allowed)))], max_children))
    return Part(path.rsplit("/", 1)[-1], random_box(rng), children[:MAX_CHILDREN], int(rng.integers(100)))


def random_shape(rng: np.random.Generator, max_children: int = 5) -> Shape:
    return Shape(random_part(rng, "chair", max_children), SYNTHETIC, "random")


def random_edit(shape: Shape, rng: np.random.Generator, n_edits: int = 4) -> Shape:
    """A copy of ``shape`` after random edits: move/resize/rotate parts, delete or add subtrees,
    swap siblings. The root label never changes."""
    out = shape.copy()
    for _ in range(n_edits):
        nodes = list(out.walk())
        path, part = nodes[int(rng.integers(len(nodes)))]
        kind = rng.integers(6)
        if kind == 0:
            part.box = part.box + np.concatenate([rng.normal(0, 0.1, 3), np.zeros(7)])
        elif kind == 1:
            part.box[3:6] = np.maximum(part.box[3:6] + rng.normal(0, 0.1, 3), 0.01)
        elif kind == 2:
            part.box[6:] = quat_canonical(quat_mul(random_quat(rng), part.box[6:]))
        elif kind == 3 and part.children:
            del part.children[int(rng.integers(len(part.children)))]
        elif kind == 4 and SYNTHETIC.child_ids(path) and len(part.children) < MAX_CHILDREN:
            allowed = [SYNTHETIC.paths[i] for i in SYNTHETIC.child_ids(path)]
            part.children.append(random_part(rng, allowed[int(rng.integers(len(allowed)))], 3))
        elif kind == 5 and len(part.children) > 1:
            i, j = rng.choice(len(part.children), 2, replace=False)
            part.children[i], part.children[j] = part.children[j], part.children[i]
    return out


def box(center=(0, 0, 0), size=(1, 1, 1), quat=(1, 0, 0, 0)) -> np.ndarray:
    return np.concatenate([center, size, quat]).astype(np.float64)


def small_chair(n_legs: int = 4) -> Shape:
    """A hand-made chair: seat, back (one surface), base with ``n_legs`` legs; 6 + n_legs nodes."""
    legs = [Part("leg", box((0.3 * (i % 2) - 0.15, -0.4, 0.3 * (i // 2) - 0.15), (0.05, 0.4, 0.05)))
            for i in range(n_legs)]
    root = Part("chair", box((0, 0, 0), (0.6, 1.2, 0.6)), [
        Part("chair_back", box((0, 0.4, -0.25), (0.6, 0.6, 0.1)),
             [Part("back_surface", box((0, 0.4, -0.25), (0.6, 0.6, 0.1)),
                   [Part("back_single_surface", box((0, 0.4, -0.25), (0.6, 0.6, 0.1)))])]),
        Part("chair_seat", box((0, -0.1, 0), (0.6, 0.1, 0.6))),
        Part("chair_base", box((0, -0.4, 0), (0.4, 0.4, 0.4)), legs),
    ])
    return Shape(root, SYNTHETIC, "small_chair")
