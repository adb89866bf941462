"""Colour kernel: exact OpenCV HSV_FULL, one pixel at a time.

Data flow::

    frame --hsv_full_image--> H x W x 3 uint8 (planes H, S, V), for pyxy.hsv_full

This is the plain, branchy reference form of the arithmetic, with OpenCV's
own 12-bit division tables passed in. The fused frame kernel
(``_kernels.blobs``) computes the same levels vectorised, a row at a time,
and classifies them there; the tests hold both to ``cv2.cvtColor`` over
all 2**24 colours.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def hsv_full_pixel(c0, c1, c2, bgr, sdiv, hdiv):
    """Exact OpenCV 8-bit ``HSV_FULL`` of one pixel given in memory order."""
    if bgr:
        r = np.int32(c2)
        b = np.int32(c0)
    else:
        r = np.int32(c0)
        b = np.int32(c2)
    g = np.int32(c1)
    v = max(r, g, b)
    d = v - min(r, g, b)
    s = (d * sdiv[v] + 2048) >> 12
    if v == r:
        num = g - b
    elif v == g:
        num = b - r + 2 * d
    else:
        num = r - g + 4 * d
    h = (num * hdiv[d] + 2048) >> 12
    if h < 0:
        h += 256
    if h == 256:
        h = 0
    return h, s, v


@njit(cache=True, nogil=True)
def hsv_full_image(frame, bgr, sdiv, hdiv, out):
    """Fill ``out`` (H x W x 3 uint8) with the exact HSV_FULL of ``frame``."""
    rows, cols = frame.shape[0], frame.shape[1]
    for y in range(rows):
        for x in range(cols):
            h, s, v = hsv_full_pixel(frame[y, x, 0], frame[y, x, 1], frame[y, x, 2], bgr, sdiv, hdiv)
            out[y, x, 0] = h
            out[y, x, 1] = s
            out[y, x, 2] = v
