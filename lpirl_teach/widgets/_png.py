"""PNG frames for the live figures: a minimal, fast encoder of an RGBA canvas.

A lab's figure at 2x pixel ratio is 1.5-3 million pixels; Pillow's PNG encoder took 45-65 ms
for one such frame (even at compression level 0: it filters every row adaptively), a third to
a half of the latency budget of a control. A frame lives for a second, so it needs neither
filters nor strong compression: rows unfiltered (filter type 0) and deflated at level 1. With
python-isal's deflate (Intel ISA-L, the ``widgets`` extra) a 1920 x 1459 frame takes ~7 ms, with
the standard library's zlib ~25 ms; both write the same valid PNG format (any deflate stream is).
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
from numpy.typing import NDArray

__all__ = ["rgba_png"]

try:  # ISA-L's deflate is 5-8x faster than zlib's at level 1, with the same output format
    from isal.isal_zlib import compress as _deflate
except ImportError:  # the package works without the widgets extra: zlib is always there
    from zlib import compress as _deflate

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_RGBA_8BIT = (8, 6, 0, 0, 0)  # bit depth, colour type 6 (RGBA), deflate, filter set 0, no interlace


def _chunk(tag: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body))


def rgba_png(pixels: NDArray[np.uint8]) -> bytes:
    """PNG bytes of an RGBA image, e.g. ``np.asarray(canvas.buffer_rgba())``.

    Parameters
    ----------
    pixels : ndarray of uint8, shape (height, width, 4)

    Examples
    --------
    >>> import io
    >>> from PIL import Image
    >>> pixels = np.zeros((2, 3, 4), np.uint8); pixels[..., 0] = [[0, 128, 255]] * 2
    >>> decoded = np.asarray(Image.open(io.BytesIO(rgba_png(pixels))))
    >>> bool(np.array_equal(decoded, pixels))
    True
    """
    pixels = np.asarray(pixels)
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] != 4 or 0 in pixels.shape:
        raise ValueError(
            "pixels must be a non-empty uint8 array of shape (height, width, 4), "
            f"got {pixels.dtype} {pixels.shape}"
        )
    height, width, _ = pixels.shape
    rows = np.empty((height, 1 + 4 * width), np.uint8)
    rows[:, 0] = 0  # each row's filter byte: none
    rows[:, 1:] = pixels.reshape(height, 4 * width)
    header = struct.pack(">II", width, height) + bytes(_RGBA_8BIT)
    return (_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", _deflate(rows, 1))
            + _chunk(b"IEND", b""))
