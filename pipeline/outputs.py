"""Writing an ``EditResult`` to a folder, all or nothing.

``check_output_dir`` fails early (before any model is loaded) for a folder that cannot be used;
the command then writes into ``structedit.atomic.staged_dir``, so a failure leaves no partial output behind.

Files, for an input ``<stem><suffix>``: ``<stem>_edit_<k><suffix>`` (the edited clouds, in the
input's format and frame), ``<stem>_edit_<k>_shape.json`` and ``<stem>_source_shape.json`` (the
part hierarchies in the input frame, StructureNet JSON; an edit's node ids are the ``part`` values of its cloud), ``<stem>_preview.png``,
``<stem>_viewer.html`` (``pipeline.viewer``) and ``<stem>_summary.json``.

Every edited cloud written as PLY carries ``red green blue`` (uchar) for every point: the input's
colours (new points: those of the part they copy) when it had colours, else the colour of each
point's part (as in the preview); and the properties ``part`` and ``is_new``.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Sequence

from structedit.partnet_io import save_shape

from .edit_pipeline import EditResult
from segmentation.point_io import PointCloud, cloud_format_kind, write_cloud


def check_output_dir(out: str | os.PathLike, overwrite: bool, inputs: Sequence[str | os.PathLike] = ()) -> Path:
    """Raise OSError with a one-line message if ``out`` cannot take the outputs.

    A folder that exists must be empty unless ``overwrite``; it may never hold an input; the
    nearest existing ancestor must be a writable folder.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"output {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise FileExistsError(f"output folder {out} exists and is not empty (use --overwrite to replace it)")
        resolved = out.resolve()
        for path in inputs:
            if resolved in Path(path).resolve().parents:
                raise FileExistsError(f"output folder {out} holds the input {path}; choose another --out")
    ancestor = out.absolute() if out.is_dir() else out.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise NotADirectoryError(f"cannot create output folder {out}: {ancestor} is not a folder")
    try:  # a real write, not os.access: root passes that check even where nobody can write (/proc)
        os.rmdir(tempfile.mkdtemp(dir=ancestor, prefix=".structedit-probe-"))
    except OSError:
        raise PermissionError(f"cannot write to {ancestor} (creating output folder {out})") from None
    return out


def _numbered(shape):
    """``shape`` (a copy the caller owns) with every node's id its pre-order index: the ``part``
    value of its points in the edited cloud (an edit keeps the source's ids, with gaps where parts
    went and 0 for the parts it added)."""
    for index, part in enumerate(shape.parts()):
        part.id = index
    return shape


def write_result(result: EditResult, folder: Path, stem: str, suffix: str, preview: bool = True,
                 info: dict | None = None, viewer: bool = True) -> list[Path]:
    """Write the clouds, shapes, preview, viewer and summary of ``result`` into ``folder``; the
    paths of the clouds."""
    from .preview import part_colors

    frame = result.frame
    written = []
    save_shape(frame.shape_from_unit(result.source_shape), folder / f"{stem}_source_shape.json")
    edits = []
    contacts = result.contacts or [None] * len(result.clouds)
    set_aside = result.set_aside or [None] * len(result.clouds)
    for k, (cloud, shape, summary, contact) in enumerate(zip(result.clouds, result.shapes, result.summaries, contacts)):
        cloud_path = folder / f"{stem}_edit_{k:02d}{suffix}"
        shape_path = folder / f"{stem}_edit_{k:02d}_shape.json"
        if cloud.colors is None and cloud_format_kind(cloud_path) == "ply":
            cloud = PointCloud(cloud.points, cloud.normals, part_colors(shape)[cloud.properties["part"]],
                               cloud.properties, cloud.format)
        write_cloud(cloud, cloud_path)
        save_shape(_numbered(frame.shape_from_unit(shape)), shape_path)
        written.append(cloud_path)
        edits.append({"cloud": cloud_path.name, "shape": shape_path.name, **summary.to_dict(),
                      "contact": None if contact is None else contact.to_dict(), "set_aside": set_aside[k]})
    if preview:
        from .preview import save_preview

        save_preview(result, folder / f"{stem}_preview.png")
    if viewer:
        from .viewer import save_viewer

        mode = (info or {}).get("mode", "edits")
        name = Path((info or {}).get("input") or f"{stem}{suffix}").name  # the input's own name (a mesh's too)
        save_viewer(result, folder / f"{stem}_viewer.html", f"{name}: {mode}",
                    f"{len(result.source.cloud)} points, {len(result.source_shape.leaves())} parts, "
                    f"{len(result.clouds)} edit(s)" + ("" if result.contacts else ", contact step off"))
    summary = {**(info or {}), "points": len(result.source.cloud), "frame": frame.to_dict(),
               "segmented_from_subsample": result.source.subsampled, "floor_points_left_out": result.source.floor_points,
               "stray_points_left_out": result.source.stray_points,
               "source_shape": f"{stem}_source_shape.json", "source_parts": len(result.source_shape.leaves()),
               "preview": f"{stem}_preview.png" if preview else None,
               "viewer": f"{stem}_viewer.html" if viewer else None, "edits": edits}
    (folder / f"{stem}_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return written
