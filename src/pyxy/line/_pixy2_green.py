"""The green plane of Pixy2's line program from a sensor window or an ordinary frame (spec G1, G2, G4).

Data flow::

    raw uint8[418, 648] --green_from_bayer: row r = line 4r+1 at odd samples, 4r+2 at even ones-->
    frame (RGB/BGR/grey, any size) --green_plane: resize to 316x208, G[r, c] = video[2r, min(c // 2, 315)]-->
        uint8[104, 636]
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pyxy._validate import describe
from pyxy.errors import FrameError, FrameTypeError
from pyxy.line._pixy2_kernels import COLS, ROWS

__all__ = ["BAYER_SHAPE", "GREEN_SHAPE", "green_from_bayer", "green_plane"]

#: The green plane's shape: 104 rows of 636 samples (spec G2).
GREEN_SHAPE = (ROWS, COLS)
#: The sensor window process_bayer takes: 418 lines of 648 samples (spec G1).
BAYER_SHAPE = (418, 648)
_VIDEO = (208, 316)


def check_plane(plane: Any, name: str, shape: tuple[int, int]) -> np.ndarray:
    if not isinstance(plane, np.ndarray) or isinstance(plane, np.ma.MaskedArray):
        raise FrameTypeError(f"{name} must be a numpy array of shape {shape} and dtype uint8, got {describe(plane)}")
    if plane.dtype != np.uint8:
        raise FrameTypeError(f"{name} must have dtype uint8, got dtype {plane.dtype}")
    if plane.shape != shape:
        raise FrameError(f"{name} must have shape {shape}, got {plane.shape}")
    return np.ascontiguousarray(plane)


def green_from_bayer(raw: np.ndarray) -> np.ndarray:
    """The green plane of a sensor window (spec G2): ``uint8[418, 648]`` -> ``uint8[104, 636]``.

    Row r takes lines A = 4r+1 (B G B G ...) at odd samples and B = 4r+2
    (G R G R ...) at even samples, samples 0..635 of each line.
    """
    window = check_plane(raw, "raw", BAYER_SHAPE)
    out = np.empty(GREEN_SHAPE, np.uint8)
    out[:, 1::2] = window[1:416:4, 1:COLS:2]
    out[:, 0::2] = window[2:416:4, 0:COLS:2]
    return out


def green_plane(frame: np.ndarray) -> np.ndarray:
    """The green plane pyxy builds from an ordinary frame, RGB or BGR (green is the middle channel) or grey.

    The frame is resized to 316x208 (the line program's video geometry;
    ``INTER_AREA`` when shrinking both sides, else ``INTER_LINEAR``), then
    ``G[r, c] = video[2r, min(c // 2, 315)]``: the inverse of the spec's
    mapping G(c, r) ~ video(c/2, 2r) (G4). A 316x208 frame is used as it is.
    """
    import cv2

    if not isinstance(frame, np.ndarray) or isinstance(frame, np.ma.MaskedArray):
        raise FrameTypeError(f"frame must be a numpy array (H x W x 3 or H x W, uint8), got {describe(frame)}")
    if frame.dtype != np.uint8:
        raise FrameTypeError(f"frame must have dtype uint8, got dtype {frame.dtype}")
    if frame.ndim == 3 and frame.shape[2] in (1, 3, 4):
        grey = frame[:, :, 1] if frame.shape[2] >= 3 else frame[:, :, 0]
    elif frame.ndim == 2:
        grey = frame
    else:
        raise FrameError(f"frame must be H x W x 3 (RGB or BGR), H x W x 4 or H x W (grey), got shape {frame.shape}")
    if grey.shape[0] == 0 or grey.shape[1] == 0:
        raise FrameError(f"frame must have at least one pixel, got shape {frame.shape}")
    grey = np.ascontiguousarray(grey)
    if grey.shape != _VIDEO:
        shrink = grey.shape[0] >= _VIDEO[0] and grey.shape[1] >= _VIDEO[1]
        grey = cv2.resize(grey, (_VIDEO[1], _VIDEO[0]), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    cols = np.minimum(np.arange(COLS) // 2, _VIDEO[1] - 1)
    return np.ascontiguousarray(grey[0 : 2 * ROWS : 2][:, cols])
