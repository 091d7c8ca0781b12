"""``structedit image2shape``: outputs and one-line errors."""
import cv2
import numpy as np

from imaging.cli import main
from imaging.encoder import file_digest, save_encoder
from imaging.render import render_shape
from structedit.cli_util import run_cli
from structedit.partnet_io import load_shape
from imaging_fixtures import tiny_chair, tiny_encoder, tiny_structurenet


def _weights(tmp_path):
    tiny_structurenet(16).save_pretrained(tmp_path / "sn.pt")
    target = {"structurenet": str(tmp_path / "sn.pt"), "sha256": file_digest(tmp_path / "sn.pt")}
    save_encoder(tiny_encoder(latent_dim=16), tmp_path / "enc.pt", target)
    return str(tmp_path / "enc.pt")


def test_image2shape_writes_shape_and_preview(tmp_path):
    photo = tmp_path / "photo.jpg"
    cv2.imwrite(str(photo), render_shape(tiny_chair(), size=80)[..., ::-1])
    out, preview = tmp_path / "shape.json", tmp_path / "preview.png"
    code = run_cli("structedit image2shape", main,
                   [str(photo), "--out", str(out), "--preview", str(preview), "--image-encoder", _weights(tmp_path),
                    "--preview-size", "64"])
    assert code == 0
    load_shape(out).validate()
    assert cv2.imread(str(preview)).shape == (64, 64, 3)


def test_image2shape_never_writes_over_its_image_and_writes_both_files_or_neither(tmp_path, capsys):
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), render_shape(tiny_chair(), size=80)[..., ::-1])
    before, weights = photo.read_bytes(), _weights(tmp_path)
    for argv in (["--out", str(photo)], ["--out", str(tmp_path / "s.json"), "--preview", str(photo)]):
        assert run_cli("structedit image2shape", main, [str(photo), *argv, "--image-encoder", weights]) == 2
        assert "would overwrite the input" in capsys.readouterr().err
    assert photo.read_bytes() == before
    assert run_cli("structedit image2shape", main, [str(photo), "--out", str(tmp_path / "s.json"), "--preview",
                                                    str(tmp_path / "no_folder" / "p.png"), "--image-encoder", weights]) == 2
    assert not (tmp_path / "s.json").exists()


def test_missing_and_corrupt_images_are_one_line_errors(tmp_path, capsys):
    assert run_cli("structedit image2shape", main, [str(tmp_path / "none.png"), "--out", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("structedit image2shape: error: image not found") and "\n" not in err
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"\xff\xd8 truncated")
    assert run_cli("structedit image2shape", main, [str(bad), "--out", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert "cannot read image" in err and "\n" not in err
    assert not (tmp_path / "s.json").exists()


def test_missing_weights_is_a_one_line_error(tmp_path, capsys):
    photo = tmp_path / "p.png"
    cv2.imwrite(str(photo), render_shape(tiny_chair(), size=40)[..., ::-1])
    code = run_cli("structedit image2shape", main,
                   [str(photo), "--out", str(tmp_path / "s.json"), "--weights", str(tmp_path / "no.pt")])
    assert code == 2 and "no image encoder weights" in capsys.readouterr().err


def test_a_blank_image_or_a_folder_is_a_one_line_error(tmp_path, capsys):
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.zeros((10, 10, 3), np.uint8))
    for image, words in ((blank, "one colour"), (tmp_path, "is a directory")):
        assert run_cli("structedit image2shape", main, [str(image), "--out", str(tmp_path / "s.json")]) == 2
        err = capsys.readouterr().err
        assert words in err and err.count("\n") == 1
