"""roadside.kitti.png: the fast PNG writer decodes, with Pillow, to exactly the pixels it was given."""

import io

import numpy as np
import pytest
from PIL import Image

from roadside.kitti.png import encode_png, write_png


def _decode(data: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(data)) as img:
        assert img.mode == "RGB" and img.format == "PNG"
        img.load()  # Pillow checks the chunks' CRCs and the zlib stream here
        return np.asarray(img)


@pytest.mark.parametrize("shape", [(1, 1, 3), (2, 5, 3), (480, 640, 3), (7, 1, 3)])
def test_random_images_round_trip(shape):
    rgb = np.random.default_rng(shape[0] * 1000 + shape[1]).integers(0, 256, shape, dtype=np.uint8)
    assert np.array_equal(_decode(encode_png(rgb)), rgb)


def test_a_rendered_like_image_round_trips_and_compresses():
    """Smooth gradients with flat regions (what the renders look like) compress well below raw size."""
    v, u = np.mgrid[0:480, 0:640]
    rgb = np.stack([(u // 3) % 256, (v // 2) % 256, np.where((u - 320) ** 2 + (v - 240) ** 2 < 90**2, 200, 40)],
                   -1).astype(np.uint8)
    data = encode_png(rgb)
    assert np.array_equal(_decode(data), rgb)
    assert len(data) < rgb.nbytes / 20


def test_non_contiguous_input():
    rgb = np.random.default_rng(3).integers(0, 256, (40, 60, 4), dtype=np.uint8)[:, ::2, :3]
    assert np.array_equal(_decode(encode_png(rgb)), rgb)


@pytest.mark.parametrize("bad", [np.zeros((4, 4), np.uint8), np.zeros((4, 4, 4), np.uint8),
                                 np.zeros((4, 4, 3), np.float32), np.zeros((0, 4, 3), np.uint8)])
def test_rejects_what_is_not_an_rgb8_image(bad):
    with pytest.raises(ValueError, match="uint8 image"):
        encode_png(bad)


def test_write_png_is_atomic_and_readable(tmp_path):
    rgb = np.full((3, 4, 3), 7, dtype=np.uint8)
    path = tmp_path / "000000.png"
    write_png(path, rgb)
    assert np.array_equal(_decode(path.read_bytes()), rgb)
    assert [p.name for p in tmp_path.iterdir()] == ["000000.png"]  # no temporary left behind
