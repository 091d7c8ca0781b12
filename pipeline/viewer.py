"""``<name>_viewer.html``: one self-contained page that shows the clouds of an ``EditResult`` as
rotatable 3D point clouds, coloured by part, with the edit summaries and a colour legend.

Choice: no JavaScript library. The page's own script (``viewer.js``, about 150 lines: one canvas
per cloud, a shared camera, points splatted into a z-buffered ``ImageData``) replaces three.js,
whose build would add about 0.6 MB to every file and needs WebGL, which some browsers and remote
desktops lack. Nothing is fetched: the script, the styles and every cloud are inlined. Each cloud
(at most ``MAX_POINTS``, a seeded subset of larger ones) is stored as base64 int16 coordinates in
its unit-sphere frame (the edits in the source's) and a base64 uint16 part index per point, with
a palette of part colours (``preview.part_colors``).
"""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from .edit_pipeline import EditResult
from .preview import Panel, legend, result_panels

MAX_POINTS = 20_000  # per cloud
CANVAS = 300  # pixels per panel
QUANTUM = 32767

STYLE = """
body { font-family: sans-serif; margin: 16px; color: #222; background: #fafafa; }
h1 { font-size: 20px; margin: 0 0 4px 0; }
#summary { font-size: 13px; color: #555; margin-bottom: 8px; }
#legend { margin: 8px 0 12px 0; font-size: 13px; }
#legend .item { display: inline-block; margin: 0 14px 4px 0; }
#legend .swatch { display: inline-block; width: 12px; height: 12px; margin-right: 5px; vertical-align: -1px; }
#grid { display: flex; flex-wrap: wrap; gap: 12px; }
.panel { background: #fff; border: 1px solid #ddd; padding: 6px; width: %dpx; }
.panel.example { background: #eef2fa; }
.panel canvas { display: block; cursor: grab; touch-action: none; }
.title { font-weight: bold; font-size: 13px; margin-bottom: 4px; }
.info { font-size: 11px; color: #555; margin-top: 4px; }
.hint { font-size: 12px; color: #777; }
"""


def viewer_data(panels: list[Panel], title: str, summary: str, max_points: int = MAX_POINTS) -> dict:
    """The JSON the page's script reads: title, summary, legend and the encoded clouds."""
    clouds = []
    for i, panel in enumerate(panels):
        points, part = np.asarray(panel.points, dtype=np.float64), np.asarray(panel.part)
        if len(points) > max_points:
            keep = np.sort(np.random.default_rng(i).choice(len(points), max_points, replace=False))
            points, part = points[keep], part[keep]
        scale = float(np.abs(points).max()) if len(points) else 1.0
        scale = scale if scale > 0 else 1.0
        coords = np.rint(points / scale * QUANTUM).astype("<i2")
        clouds.append({
            "title": panel.title, "info": panel.info, "kind": panel.kind, "scale": scale / QUANTUM,
            "points": base64.b64encode(coords.tobytes()).decode("ascii"),
            "parts": base64.b64encode(part.astype("<u2").tobytes()).decode("ascii"),
            "palette": panel.palette.astype(int).tolist(),
        })
    entries = [{"label": label, "color": color.astype(int).tolist()} for label, color in legend(panels)]
    return {"title": title, "summary": summary, "canvas": CANVAS, "legend": entries, "clouds": clouds}


def viewer_html(panels: list[Panel], title: str, summary: str = "") -> str:
    """The page (a string) for ``panels``."""
    data = json.dumps(viewer_data(panels, title, summary), separators=(",", ":"))
    data = data.replace("</", "<\\/")  # never closes the script element
    script = (Path(__file__).with_name("viewer.js")).read_text()
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE % CANVAS}</style></head><body>"
            "<h1 id=\"heading\"></h1><div id=\"summary\"></div>"
            "<div class=\"hint\">drag to turn every cloud, wheel to zoom, double-click to reset</div>"
            "<div id=\"legend\"></div><div id=\"grid\"></div>"
            f"<script>var DATA = {data};</script><script>{script}</script></body></html>\n")


def save_viewer(result: EditResult, path: str | Path, title: str, summary: str = "") -> None:
    """Write the viewer of ``result`` (atomically)."""
    from structedit.atomic import atomic_path

    with atomic_path(path) as tmp:
        Path(tmp).write_text(viewer_html(result_panels(result), title, summary), encoding="utf-8")
