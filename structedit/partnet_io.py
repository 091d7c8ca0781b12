"""Reading and writing the StructureNet / PartNet hierarchy JSON.

Each node is ``{"id", "label", "box": [cx, cy, cz, sx, sy, sz, xdir(3), ydir(3)], "children"}``;
``label`` is the local name, a leaf has no ``children``; ``edges`` are kept verbatim or dropped.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .atomic import atomic_write_text
from .box import BoxError, box10_to_box12, box12_to_box10
from .errors import InputError
from .shape import MAX_CHILDREN, MAX_DEPTH, Part, Shape, ShapeError, TooManyChildren
from .taxonomy import BUILTIN, Taxonomy, load_taxonomy


class ShapeFileError(InputError):
    """A shape file that cannot be read; the message names the file and the node."""


class CrowdedShapeFile(ShapeFileError):
    """A shape file with a node of more than ``MAX_CHILDREN`` children (``TooManyChildren``);
    ``node``: which node, and how many children it has."""

    def __init__(self, path: Path, node: str):
        super().__init__(f"{path}: {node}")
        self.node = node


def shape_from_dict(data: dict, taxonomy: Taxonomy | str | None = None, name: str = "",
                    keep_edges: bool = True) -> Shape:
    """Build a ``Shape`` from the parsed JSON root node; errors name the node's label path."""
    if not isinstance(data, dict):
        raise ShapeError("the root is not a JSON object")
    root = part_from_dict(data, keep_edges)
    if taxonomy is None:
        taxonomy = guess_taxonomy(root)
    elif isinstance(taxonomy, str):
        taxonomy = load_taxonomy(taxonomy)
    shape = Shape(root, taxonomy, name)
    shape.validate()
    return shape


def part_from_dict(data: dict, keep_edges: bool = True) -> Part:
    """Iterative JSON -> Part conversion (no recursion limit), checking every node.

    Errors are ``ShapeError`` naming the node by its label path and id.
    """
    nodes: list[tuple[str, int, int | None, list | None, str]] = []  # label, id, parent, edges, where
    boxes: list = []
    stack: list[tuple[object, int | None, str, int]] = [(data, None, "", 0)]
    while stack:
        node, parent, parent_path, depth = stack.pop()
        if not isinstance(node, dict):
            raise ShapeError(f"node {parent_path + '/?' if parent_path else 'root'}: not a JSON object")
        label = node.get("label")
        if not isinstance(label, str) or not label or "/" in label:
            raise ShapeError(f"node {parent_path + '/?' if parent_path else 'root'}: missing or invalid 'label'")
        path = f"{parent_path}/{label}" if parent_path else label
        node_id = node.get("id", 0)
        where = f"{path} (id {node_id})" if "id" in node else path
        if not isinstance(node_id, int) or isinstance(node_id, bool):
            raise ShapeError(f"node {path}: 'id' must be an integer")
        if depth > MAX_DEPTH:
            raise ShapeError(f"node {where}: deeper than {MAX_DEPTH} levels")
        if "box" not in node:
            raise ShapeError(f"node {where}: missing 'box'")
        box = node["box"]
        if (not isinstance(box, list) or len(box) != 12
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in box)):
            raise ShapeError(f"node {where}: 'box' must be a list of 12 numbers")
        children = node.get("children", [])
        if not isinstance(children, list):
            raise ShapeError(f"node {where}: 'children' must be a list")
        if len(children) > MAX_CHILDREN:
            raise TooManyChildren(f"node {where}: {len(children)} children, at most {MAX_CHILDREN}")
        edges = node.get("edges") if keep_edges else None
        nodes.append((label, node_id, parent, edges if isinstance(edges, list) else None, where))
        boxes.append(box)
        me = len(nodes) - 1
        stack.extend((c, me, path, depth + 1) for c in reversed(children))
    box10 = _convert_boxes(boxes, [n[4] for n in nodes])
    parts: list[Part] = []
    for (label, node_id, parent, edges, _), box in zip(nodes, box10):
        part = Part(label, box, [], node_id, edges)
        parts.append(part)
        if parent is not None:
            parts[parent].children.append(part)
    return parts[0]


def _convert_boxes(boxes: list, where: list[str]) -> np.ndarray:
    """(K, 12) file boxes -> (K, 10), one vectorised call; an error names the first bad node."""
    try:
        return box12_to_box10(np.asarray(boxes, dtype=np.float64))
    except (BoxError, OverflowError):
        for box, name in zip(boxes, where):
            try:
                box12_to_box10(box)
            except BoxError as e:
                raise ShapeError(f"node {name}: {e}") from None
        raise ShapeError("a box cannot be read") from None


def guess_taxonomy(root: Part) -> Taxonomy:
    """The first bundled taxonomy that holds every label path of the tree."""
    paths = [p for p, _ in root.walk()]
    best, best_missing = None, None
    for name in BUILTIN:
        tax = load_taxonomy(name)
        missing = [p for p in paths if p not in tax]
        if not missing:
            return tax
        if best_missing is None or len(missing) < len(best_missing):
            best, best_missing = tax, missing
    raise ShapeError(f"node {best_missing[0]}: label is not in any bundled taxonomy "
                     f"(closest: {best.name}); pass a taxonomy file")


def part_to_dict(part: Part, keep_edges: bool = True) -> dict:
    """The JSON node of a subtree (ids kept, boxes as 12 floats); the depth must be bounded."""
    d = {"id": int(part.id), "label": part.label, "box": [float(v) for v in box10_to_box12(part.box)]}
    if part.children:
        d["children"] = [part_to_dict(c, keep_edges) for c in part.children]
        if keep_edges and part.edges is not None:
            d["edges"] = part.edges
    return d


def shape_to_dict(shape: Shape, keep_edges: bool = True) -> dict:
    """The JSON root node of a shape."""
    shape.validate()  # also bounds the depth of the recursion
    return part_to_dict(shape.root, keep_edges)


def load_shape(path: str | Path, taxonomy: Taxonomy | str | None = None, keep_edges: bool = True) -> Shape:
    """Read a hierarchy JSON file. Raises ``ShapeFileError`` naming the file and the node."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ShapeFileError(f"{path}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise ShapeFileError(f"{path}: not a text (UTF-8 JSON) file") from None
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as e:
        raise ShapeFileError(f"{path}: malformed JSON at line {e.lineno} column {e.colno}") from None
    except RecursionError:
        raise ShapeFileError(f"{path}: nesting is absurdly deep") from None
    except ValueError as e:
        raise ShapeFileError(f"{path}: {e}") from None
    try:
        return shape_from_dict(data, taxonomy, path.stem, keep_edges)
    except TooManyChildren as e:
        raise CrowdedShapeFile(path, str(e)) from None
    except ShapeError as e:
        raise ShapeFileError(f"{path}: {e}") from None


def _reject_constant(name: str):
    raise InputError(f"the file holds {name}, which is not a number")


def save_shape(shape: Shape, path: str | Path, keep_edges: bool = True) -> None:
    """Write a hierarchy JSON file atomically."""
    atomic_write_text(path, json.dumps(shape_to_dict(shape, keep_edges), indent=1))
