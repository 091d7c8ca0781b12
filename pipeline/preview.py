"""A preview picture of an ``EditResult``: the example pair A -> B (of a transfer or an analogy),
the source cloud and each edit side by side, each from two cameras (front-left above, back-right
below), every point coloured by the semantic label of its part (``imaging.render.label_color``),
with a colour legend of the labels at the bottom. Clouds are drawn in their unit-sphere frame (the
edits in the source's), so that sizes compare across tiles.

``result_panels`` is the list of clouds both the preview and the HTML viewer show.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from structedit.shape import Shape

from .edit_pipeline import EditResult

TILE = 256
TITLE_HEIGHT = 20
COLUMNS = 5
MAX_POINTS = 5000  # points drawn per tile (a seeded subset of larger clouds: plenty at this size, and fast)
VIEWS = ((35.0, 20.0), (215.0, 25.0))  # (azimuth, elevation) of the two cameras, degrees
EXAMPLE_POINTS = 4000  # points sampled on the boxes of an example shape (analogy: no cloud)
LEGEND_ROW = 18
MAX_EDITS_SHOWN = 24  # edits the preview and the viewer show, at most (``-n 1000`` writes every cloud, shows these)


@dataclass
class Panel:
    """One cloud to show. points : (N, 3) in a unit-sphere frame; part : (N,) pre-order node of
    ``shape``; kind : "example", "source" or "edit"; title : one line; info : a longer summary."""

    points: np.ndarray
    part: np.ndarray
    shape: Shape
    kind: str
    title: str
    info: str = ""

    @property
    def palette(self) -> np.ndarray:
        return part_colors(self.shape)


def part_colors(shape: Shape) -> np.ndarray:
    """(P, 3) uint8 colour of every node of ``shape`` (pre-order) by its full label path."""
    from imaging.render import label_color

    return np.stack([label_color(path, shape.taxonomy) for path, _ in shape.walk()])


def result_panels(result: EditResult) -> list[Panel]:
    """The example pair (if any), the source and the edits of ``result`` (the first ``MAX_EDITS_SHOWN``)."""
    panels = []
    for name, example in zip("AB", result.examples or ()):
        if isinstance(example, Shape):  # an analogy's shape read from an image: points on its boxes
            from structedit.box import sample_box_surfaces

            leaves = np.array([i for i, p in enumerate(example.parts()) if p.is_leaf])
            points, which = sample_box_surfaces(example.leaf_boxes(), EXAMPLE_POINTS, seed=0)
            panels.append(Panel(points, leaves[which], example, "example", f"example {name} (from image)"))
        else:
            panels.append(Panel(example.frame.to_unit(example.cloud.points), example.point_part, example.shape,
                                "example", f"example {name}", f"{len(example.cloud)} points"))
    frame, source = result.frame, result.source
    shown = min(len(result.clouds), MAX_EDITS_SHOWN)
    panels.append(Panel(frame.to_unit(source.cloud.points), source.point_part, source.shape, "source", "source",
                        f"{len(source.cloud)} points, {len(source.shape.leaves())} parts"
                        + (f"; the first {shown} of {len(result.clouds)} edits shown" if shown < len(result.clouds)
                           else "")))
    contacts = (result.contacts or [None] * len(result.clouds))[:shown]
    for k, (cloud, shape, s, c) in enumerate(zip(result.clouds[:shown], result.shapes, result.summaries, contacts)):
        title = f"edit {k:02d}: +{s.parts_added} -{s.parts_deleted} parts, {s.parts_moved} moved"
        info = (f"parts kept {s.parts_kept} (moved {s.parts_moved}, scaled {s.parts_scaled}), deleted "
                f"{s.parts_deleted}, added {s.parts_added} ({s.parts_copied} copied from a real part); "
                f"points {s.points_in} -> {s.points_out} ({s.points_added} new)")
        if c is not None:
            info += f"; contact step: {c.contacts} contacts, {c.open_before} -> {c.open_after} open, " \
                    f"largest shift {c.max_shift:.3f}"
            if c.dropped:
                info += f"; dropped as touching nothing: {', '.join(c.dropped)}"
        panels.append(Panel(frame.to_unit(cloud.points), cloud.properties["part"], shape, "edit", title, info))
    return panels


def legend(panels: list[Panel]) -> list[tuple[str, np.ndarray]]:
    """(label, colour) of every label path that owns points in some panel, in order of appearance;
    the label is the path's last name (with its parent's where two paths share it)."""
    seen: dict[str, np.ndarray] = {}
    for panel in panels:
        paths = [path for path, _ in panel.shape.walk()]
        palette = panel.palette
        for node in np.unique(panel.part):
            seen.setdefault(paths[node], palette[node])
    tails = [path.rsplit("/", 1)[-1] for path in seen]
    names = [path.rsplit("/", 2)[-2:] for path in seen]
    return [("/".join(n) if tails.count(t) > 1 else t, c) for t, n, c in zip(tails, names, seen.values())]


def legend_spots(labels: list[str], width: int) -> list[tuple[int, int]]:
    """(x, y) of each legend entry (its swatch's top-left corner; y from the legend's top) in rows of
    ``width`` pixels, in columns as wide as the longest label's text plus the swatch and a gap: no
    label runs into the next."""
    import cv2

    column = 30 + max([cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.4, 1)[0][0] for label in labels], default=0)
    per_row = max(1, (width - 16) // column)
    return [(8 + (k % per_row) * column, (k // per_row) * LEGEND_ROW) for k in range(len(labels))]


def preview_image(result: EditResult, tile: int = TILE, columns: int = COLUMNS) -> np.ndarray:
    """(H, W, 3) uint8: titled tiles of two ``tile``-pixel views, ``columns`` per row, then a legend."""
    import cv2

    from imaging.camera import Camera
    from imaging.render import render_points

    panels = result_panels(result)
    cameras = [Camera(azimuth=a, elevation=e) for a, e in VIEWS]
    columns = min(columns, len(panels))
    rows = -(-len(panels) // columns)
    cell = TITLE_HEIGHT + len(cameras) * tile
    entries = legend(panels)
    spots = legend_spots([label for label, _ in entries], columns * tile)
    legend_height = 8 + LEGEND_ROW + max([y for _, y in spots], default=0)
    image = np.full((rows * cell + legend_height, columns * tile, 3), 255, dtype=np.uint8)
    for i, panel in enumerate(panels):
        points, colors = panel.points, panel.palette[panel.part]
        if len(points) > MAX_POINTS:
            keep = np.random.default_rng(i).choice(len(points), MAX_POINTS, replace=False)
            points, colors = points[keep], colors[keep]
        r, c = divmod(i, columns)
        for v, camera in enumerate(cameras):
            top = r * cell + TITLE_HEIGHT + v * tile
            image[top:top + tile, c * tile:(c + 1) * tile] = render_points(points, colors, camera, tile, supersample=1)
        if panel.kind == "example":
            image[r * cell:(r + 1) * cell, c * tile:(c + 1) * tile][:TITLE_HEIGHT] = (235, 240, 250)
        cv2.rectangle(image, (c * tile, r * cell), ((c + 1) * tile - 1, (r + 1) * cell - 1), (215, 215, 215), 1)
        cv2.putText(image, panel.title, (c * tile + 6, r * cell + 15), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (40, 40, 40), 1,
                    cv2.LINE_AA)
    for (label, color), (x, dy) in zip(entries, spots):
        y = rows * cell + 6 + dy
        cv2.rectangle(image, (x, y), (x + 12, y + 12), tuple(int(v) for v in color), -1)
        cv2.putText(image, label, (x + 18, y + 11), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (40, 40, 40), 1, cv2.LINE_AA)
    return image


def save_preview(result: EditResult, path: str | Path) -> None:
    """Write ``preview_image(result)`` as a PNG (atomically)."""
    import cv2

    from structedit.atomic import atomic_path

    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), preview_image(result)[..., ::-1]):
            raise OSError(f"could not write the preview {path}")
