"""A preview picture of an ``EditResult``: the source cloud and each edit side by side, every point
coloured by the semantic label of its part (``imaging.render.label_color``), all drawn in the
source's unit-sphere frame from one camera so that sizes compare across tiles."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from structedit.shape import Shape

from .edit_pipeline import EditResult

TILE = 256
TITLE_HEIGHT = 20
COLUMNS = 5
MAX_POINTS = 5000  # points drawn per tile (a seeded subset of larger clouds: plenty at this size, and fast)


def part_colors(shape: Shape) -> np.ndarray:
    """(P, 3) uint8 colour of every node of ``shape`` (pre-order) by its full label path."""
    from imaging.render import label_color

    return np.stack([label_color(path, shape.taxonomy) for path, _ in shape.walk()])


def preview_image(result: EditResult, tile: int = TILE, columns: int = COLUMNS) -> np.ndarray:
    """(H, W, 3) uint8: titled tiles of ``tile`` pixels, ``columns`` per row, the source first."""
    import cv2

    from imaging.camera import Camera
    from imaging.render import render_points

    frame, camera = result.frame, Camera()
    source = result.source
    panels = [(source.cloud.points, part_colors(source.shape)[source.point_part], "source")]
    for k, (cloud, shape, s) in enumerate(zip(result.clouds, result.shapes, result.summaries)):
        title = f"edit {k:02d}: +{s.parts_added} -{s.parts_deleted} parts, {s.parts_moved} moved"
        panels.append((cloud.points, part_colors(shape)[cloud.properties["part"]], title))
    columns = min(columns, len(panels))
    rows = -(-len(panels) // columns)
    cell = tile + TITLE_HEIGHT
    image = np.full((rows * cell, columns * tile, 3), 255, dtype=np.uint8)
    for i, (points, colors, title) in enumerate(panels):
        if len(points) > MAX_POINTS:
            keep = np.random.default_rng(i).choice(len(points), MAX_POINTS, replace=False)
            points, colors = points[keep], colors[keep]
        r, c = divmod(i, columns)
        image[r * cell + TITLE_HEIGHT:(r + 1) * cell, c * tile:(c + 1) * tile] = \
            render_points(frame.to_unit(points), colors, camera, tile, supersample=1)
        cv2.putText(image, title, (c * tile + 6, r * cell + 15), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (40, 40, 40), 1,
                    cv2.LINE_AA)
    return image


def save_preview(result: EditResult, path: str | Path) -> None:
    """Write ``preview_image(result)`` as a PNG (atomically)."""
    import cv2

    from structedit.atomic import atomic_path

    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), preview_image(result)[..., ::-1]):
            raise OSError(f"could not write the preview {path}")
