"""Loading images of any format and cropping the object on a plain background."""
import cv2
import numpy as np
import pytest

from imaging.image_io import crop_to_foreground, foreground_mask, load_image


def _picture(h=60, w=90):
    """A dark rectangle on white, off centre."""
    image = np.full((h, w, 3), 255, np.uint8)
    image[10:30, 50:80] = (40, 80, 120)
    return image


def test_png_jpg_grey_and_rgba_files(tmp_path):
    image = _picture()
    cv2.imwrite(str(tmp_path / "a.png"), image[..., ::-1])
    cv2.imwrite(str(tmp_path / "a.jpg"), image[..., ::-1])
    cv2.imwrite(str(tmp_path / "grey.png"), image[..., 0])
    rgba = np.dstack([image, np.full(image.shape[:2], 255, np.uint8)])
    rgba[:5, :5, 3] = 0  # transparent corner -> background
    cv2.imwrite(str(tmp_path / "rgba.png"), cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGRA))
    assert np.array_equal(load_image(tmp_path / "a.png"), image)
    assert np.abs(load_image(str(tmp_path / "a.jpg")).astype(int) - image).mean() < 3
    grey = load_image(tmp_path / "grey.png")
    assert grey.shape == (60, 90, 3) and (grey[..., 0] == grey[..., 2]).all()
    loaded = load_image(tmp_path / "rgba.png", background=(0, 255, 0))
    assert tuple(loaded[0, 0]) == (0, 255, 0) and tuple(loaded[20, 60]) == (40, 80, 120)


def test_arrays_of_other_dtypes():
    assert load_image(np.ones((4, 5), np.float32)).max() == 255
    assert load_image(np.full((4, 5, 1), 65535, np.uint16)).min() == 255
    with pytest.raises(ValueError):
        load_image(np.zeros((4, 5, 2), np.uint8))
    with pytest.raises(ValueError):
        load_image(np.zeros((0, 5, 3), np.uint8))


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        load_image(tmp_path / "nope.png")
    (tmp_path / "bad.png").write_bytes(b"not an image at all")
    with pytest.raises(ValueError, match="cannot read"):
        load_image(tmp_path / "bad.png")


def test_crop_centres_the_object_in_a_square():
    crop = crop_to_foreground(_picture(), 32, margin=0.0)
    assert crop.shape == (32, 32, 3)
    mask = foreground_mask(crop)
    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    assert cols[0] <= 1 and cols[-1] >= 30  # the wider side fills the square
    assert abs((rows[0] + rows[-1]) / 2 - 15.5) <= 1.5  # centred vertically
    assert tuple(crop[0, 0]) == (255, 255, 255)  # padded with the border colour


def test_crop_of_odd_sized_image_with_object_at_the_edge():
    image = np.full((37, 53, 3), 200, np.uint8)
    image[20:37, 0:9] = 0  # touches two borders: the square is padded with the border colour
    crop = crop_to_foreground(image, 24)
    assert crop.shape == (24, 24, 3)
    assert (crop.max(-1) < 100).mean() > 0.2 and (crop == 200).all(-1).mean() > 0.2


def test_crop_of_blank_image_keeps_everything():
    crop = crop_to_foreground(np.full((20, 40, 3), 7, np.uint8), 16)
    assert crop.shape == (16, 16, 3) and (crop == 7).all()


def test_a_photo_is_turned_by_its_exif_orientation(tmp_path):
    from PIL import Image

    upright = np.zeros((40, 60, 3), np.uint8)
    upright[5:15, 10:50] = (250, 30, 30)  # a red bar across the top
    Image.fromarray(upright).save(tmp_path / "upright.jpg", quality=95)
    exif = Image.Exif()
    exif[0x0112] = 6  # "turn 90 degrees clockwise to show": the pixels are stored turned the other way
    Image.fromarray(upright).transpose(Image.Transpose.ROTATE_90).save(tmp_path / "phone.jpg", quality=95, exif=exif)
    a, b = load_image(tmp_path / "upright.jpg"), load_image(tmp_path / "phone.jpg")
    assert a.shape == b.shape == (40, 60, 3) and np.abs(a.astype(int) - b.astype(int)).mean() < 3


def test_libpngs_own_warnings_do_not_reach_the_terminal(tmp_path, capfd):
    """A PNG with a damaged iCCP chunk reads; libpng's "libpng warning: iCCP" line is not printed."""
    import struct
    import zlib

    import cv2

    from imaging.image_io import load_image

    picture = np.full((32, 32, 3), 255, np.uint8)
    picture[8:24, 8:24] = 30
    cv2.imwrite(str(tmp_path / "ok.png"), picture)
    data = (tmp_path / "ok.png").read_bytes()
    chunk = b"iCCP" + b"bad\x00\x00xx"
    damaged = struct.pack(">I", len(chunk) - 4) + chunk + struct.pack(">I", zlib.crc32(chunk) & 0xFFFFFFFF)
    (tmp_path / "iccp.png").write_bytes(data[:33] + damaged + data[33:])  # after the 8-byte signature and IHDR
    assert load_image(tmp_path / "iccp.png").shape == (32, 32, 3)
    assert "libpng" not in capfd.readouterr().err
