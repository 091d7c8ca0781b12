"""structedit show: the PNG is not blank and bad input gives a one-line error."""
import numpy as np
import pytest
from core_fixtures import PARTNET_CHAIR, small_chair

from structedit.cli import main as structedit_main
from structedit.show import draw_shape, label_color


def _read_png(path):
    import matplotlib.image

    return (matplotlib.image.imread(path)[..., :3] * 255).round().astype(np.uint8)


def test_draw_shape_not_blank(tmp_path):
    out = tmp_path / "chair.png"
    draw_shape(small_chair(), out, size=128)
    img = _read_png(out)
    assert img.shape == (128, 128, 3)
    background = np.all(img >= 250, axis=-1)
    assert 0.03 < 1 - background.mean() < 0.9
    colours = {tuple(c) for c in img[~background][::7]}
    # each label gets its own colour: the leg, seat and back colours all appear (shaded variants too)
    for path in ("chair/chair_base/leg", "chair/chair_seat", "chair/chair_back/back_surface/back_single_surface"):
        target = np.array(label_color(path)) * 255
        assert min(np.abs(np.array(c) - target).max() for c in colours) < 40, path
    assert len(colours) >= 3


def test_label_colors_fixed_and_distinct():
    assert label_color("chair/chair_seat") == label_color("chair/chair_seat")
    assert label_color("chair/chair_seat") != label_color("chair/chair_base/leg")


def test_cli_show(tmp_path, capsys):
    out = tmp_path / "example.png"
    assert structedit_main(["show", str(PARTNET_CHAIR), "--out", str(out), "--size", "96", "--all",
                            "--azimuth", "30", "--elevation", "10"]) == 0
    assert _read_png(out).shape == (96, 96, 3)
    bad = tmp_path / "bad.json"
    bad.write_text('{"label": "chair"}')
    assert structedit_main(["show", str(bad), "--out", str(tmp_path / "b.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "structedit show: error:" in err and "missing 'box'" in err
    assert not (tmp_path / "b.png").exists()
    with pytest.raises(SystemExit):
        structedit_main(["show"])  # argparse usage error
    bad.write_text(PARTNET_CHAIR.read_text())
    assert structedit_main(["show", str(bad), "--out", str(bad)]) == 2
    assert "would overwrite the input" in capsys.readouterr().err and bad.read_text() == PARTNET_CHAIR.read_text()
