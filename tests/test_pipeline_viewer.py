"""The HTML viewer: one self-contained file holding every cloud; a real browser draws the clouds."""
import base64
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from pipeline import EditPipeline
from pipeline.outputs import write_result
from pipeline.preview import result_panels
from pipeline.viewer import MAX_POINTS, viewer_html

from pipeline_fixtures import DeltaEditor, OracleSegmenter, chair, identity_delta, labelled_cloud, leaf


def transfer_result(n=3000):
    points, _ = labelled_cloud(chair(), n)
    delta = identity_delta(chair())
    delta.box_deltas[1, 4] = 0.05
    delta.added.append((2, leaf("leg", (0, -0.35, 0), (0.06, 0.5, 0.06))))
    shown = chair()  # example B: a leg more (an example pair that changes nothing transfers nothing)
    shown.root.children[1].children.append(leaf("leg", (0, -0.35, 0), (0.06, 0.5, 0.06)))
    example_b, _ = labelled_cloud(shown, n + 100, seed=5)
    pipe = EditPipeline(OracleSegmenter((chair(), points), (shown, example_b)), DeltaEditor(delta))
    return pipe.transfer(points, example_b, points)


def page_data(page: str) -> dict:
    return json.loads(re.search(r"var DATA = (\{.*?\});</script>", page).group(1).replace("<\\/", "</"))


def test_the_page_is_titled_with_the_inputs_own_name(tmp_path):
    """A mesh's edits are PLY clouds; the page named the mesh chair.glb "chair.ply"."""
    write_result(transfer_result(), tmp_path, "chair", ".ply", preview=False,
                 info={"mode": "generate", "input": "/some/where/chair.glb"})
    assert page_data((tmp_path / "chair_viewer.html").read_text())["title"] == "chair.glb: generate"


def test_the_page_is_self_contained_and_embeds_every_cloud(tmp_path):
    result = transfer_result()
    write_result(result, tmp_path, "chair", ".ply", preview=False, info={"mode": "transfer"})
    page = (tmp_path / "chair_viewer.html").read_text()
    assert not re.search(r"<(script|link|img|iframe)[^>]*\b(src|href)\s*=", page, re.IGNORECASE)
    assert not re.search(r"https?://", page)
    data = page_data(page)
    panels = result_panels(result)
    assert [c["kind"] for c in data["clouds"]] == ["example", "example", "source", "edit"]
    for cloud, panel in zip(data["clouds"], panels):
        xyz = np.frombuffer(base64.b64decode(cloud["points"]), dtype="<i2").reshape(-1, 3) * cloud["scale"]
        part = np.frombuffer(base64.b64decode(cloud["parts"]), dtype="<u2")
        assert len(xyz) == len(part) == min(len(panel.points), MAX_POINTS)
        assert part.max() < len(cloud["palette"])
        np.testing.assert_allclose(np.sort(xyz[:, 1]), np.sort(panel.points[:, 1]), atol=1e-3)
    assert {e["label"] for e in data["legend"]} >= {"chair_seat", "leg", "back_single_surface"}
    assert "contact step" in data["clouds"][-1]["info"]


def test_large_clouds_are_thinned_and_text_cannot_close_the_script():
    result = transfer_result(n=MAX_POINTS + 500)
    panels = result_panels(result)
    panels[-1].title = "</script><b>edit</b>"
    page = viewer_html(panels, "t</script>")
    data = page_data(page)
    assert all(len(base64.b64decode(c["parts"])) // 2 <= MAX_POINTS for c in data["clouds"])
    assert data["clouds"][-1]["title"] == "</script><b>edit</b>"
    assert page.count("</script>") == 2


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None, reason="needs chromium (apt-get install chromium)")
def test_chromium_draws_the_clouds(tmp_path):
    import cv2

    result = transfer_result()
    write_result(result, tmp_path, "chair", ".ply", preview=False, info={"mode": "transfer"})
    page = (tmp_path / "chair_viewer.html").as_uri()
    flags = ["chromium", "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run(flags + ["--dump-dom", page], capture_output=True, text=True, timeout=180).stdout
    assert 'data-drawn="4"' in dom  # the script ran to the end and drew all four clouds
    shot = tmp_path / "shot.png"
    subprocess.run(flags + [f"--screenshot={shot}", "--window-size=1400,900", page], capture_output=True, timeout=180)
    image = cv2.imread(str(shot))[..., ::-1].astype(int)
    saturated = (image.max(axis=2) - image.min(axis=2)) > 60  # part colours, not the page's greys
    assert saturated.sum() > 5000
    columns = np.flatnonzero(saturated.sum(axis=0) > 5)
    assert np.ptp(columns) > 900  # points across the row of panels, not in one spot


def test_an_added_part_the_contact_step_dropped_is_named_in_the_edit_summary():
    result = transfer_result()
    assert "dropped" not in result_panels(result)[-1].info
    result.contacts[-1].dropped = ["chair/chair_base/leg"]
    assert "dropped as touching nothing: chair/chair_base/leg" in result_panels(result)[-1].info
