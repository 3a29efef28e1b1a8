"""KITTI images: ``image_K/ID.png``, 8-bit RGB PNG, written fast.

Why our own encoder: a PNG is three small chunks around one zlib stream of filtered rows, and
what costs time is the encoder's choice of filter and its deflate. Pillow (level 1) tries every
filter on every row and deflates with zlib: 14 ms for one 640 x 480 frame of our cameras, four
times per recorded frame, and the largest stage of ``benchmarks/bench_sim.py`` after the renders.
Here every row gets the same filter (``Up``, the difference from the row above, one numpy
subtraction), and the stream is deflated by Intel's ISA-L (``isal``, a zlib-compatible library),
1.2-2 ms an image on the same CPU, and the files are no larger (52 KB against Pillow's 56 KB on a
frame of the ``cpu`` dataset). Any PNG decoder reads the file; the pixels are exactly those given
(tested against Pillow's decoder).

>>> import io
>>> from PIL import Image
>>> rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
>>> bool((np.asarray(Image.open(io.BytesIO(encode_png(rgb)))) == rgb).all())
True
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
from isal import isal_zlib

from roadside.atomic import write_bytes_atomic

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_FILTER_UP = 2
#: ISA-L's compression level: 1 was the smallest file at the same speed as 0 and 2 (level 3 is 3x slower).
ISAL_LEVEL = 1


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(tag)))


def encode_png(rgb: np.ndarray) -> bytes:
    """The PNG file (bytes) of an ``(H, W, 3)`` uint8 RGB image: every row ``Up``-filtered, ISA-L deflate.

    Raises ValueError for any other shape or dtype.
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8 or rgb.shape[0] < 1 or rgb.shape[1] < 1:
        raise ValueError(f"encode_png wants an (H, W, 3) uint8 image, got {rgb.shape} {rgb.dtype}")
    height, width, _ = rgb.shape
    rows = rgb.reshape(height, 3 * width)
    filtered = np.empty((height, 3 * width + 1), dtype=np.uint8)
    filtered[:, 0] = _FILTER_UP
    filtered[0, 1:] = rows[0]  # Up on the first row: the row above counts as zeros
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])  # modulo 256, as the filter is defined
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8 bits, truecolour, deflate, no interlace
    return (_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", isal_zlib.compress(filtered, ISAL_LEVEL))
            + _chunk(b"IEND", b""))


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write ``rgb`` (H, W, 3) uint8 to ``path`` as a PNG, atomically (:func:`encode_png`)."""
    write_bytes_atomic(path, encode_png(rgb))
