"""Teaching a signature as Pixy 2.0 does: a box (PixyMon) or a grown point (the button).

Data flow::

    raw uint8[200, 320] teaching frame (even row/even col B, odd/odd R)
        --samples: one per quad, at odd (x, y): r = raw[y, x], g1 = raw[y, x-1],
                   g2 = raw[y-1, x], b = raw[y-1, x-1];
                   u = ((r-g1) << 15) / (r+g1+b), v = ((b-g2) << 15) / (r+g2+b),
                   skipped when either sum is below CL_MIN_Y = 38
    teach_region(raw, (x, y, w, h))   the samples of the box (every other column and row)
    teach_point(raw, (x, y))          grow_region: 4x4 blocks grown out from the point
                                      while they stay close to the running mean
        --percentile search (31 binary-search passes, float32 ratios vs 0.80)-->
          u_min (~20th percentile), u_max (~80th), v_min, v_max, means
        --average colour of the same pixels (no brightness filter)--> rgb
        --> FirmwareSignature

This is ``IterPixel``, ``ColorLUT::iterate``/``calcRatios`` and
``ColorLUT::growRegion``/``testRegion``/``getMean`` of ``colorlut.cpp``
(``../shared/spec/pixy1-firmware.md`` §2), rewritten: the per-sample u, v
and colour are computed once for the whole frame with numpy and looked up
by position. Positions are handled as the firmware addresses memory: a
sample past the end of a row reads the start of the next one, and memory
past the end of the frame reads as 0 (the firmware reads whatever follows
the frame buffer there; only a seed within 4 pixels of the right edge gets
that far).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pyxy._validate import MAX_INT, check_int, describe
from pyxy.errors import FrameError, FrameTypeError, ParameterError, TeachError
from pyxy.firmware._cmath import c_div, wrap_int32
from pyxy.firmware.signature import (
    CL_DEFAULT_TOL,
    CL_GROW_INC,
    CL_LUT_ENTRY_SCALE,
    CL_MIN_RATIO,
    CL_MIN_Y,
    FirmwareSignature,
)

__all__ = ["TEACH_SHAPE", "Samples", "grow_region", "percentile_search", "teach_point", "teach_region"]

#: The teaching frame: 200 rows of 320 samples (``cam_getFrame 0x21 0 0 320 200``).
TEACH_SHAPE = (200, 320)
_W = TEACH_SHAPE[1]
_H = TEACH_SHAPE[0]
_PAD = 2 * _W  # zeros after the frame, for reads past its end


@dataclass(frozen=True)
class Samples:
    """Per-position sample values of one teaching frame (flat index ``y * 320 + x``).

    Attributes
    ----------
    u, v:
        int64 normalised chroma of the quad whose red sample is at that index.
    valid:
        bool: both brightness sums reach CL_MIN_Y (else the firmware skips the sample).
    r, g, b:
        int64 colour of the quad (``g = (g1 + g2) / 2``), for the average colour.
    """

    u: np.ndarray
    v: np.ndarray
    valid: np.ndarray
    r: np.ndarray
    g: np.ndarray
    b: np.ndarray

    @classmethod
    def of(cls, raw: np.ndarray) -> Samples:
        """Compute the samples of a checked ``uint8[200, 320]`` frame."""
        flat = np.zeros(_W * _H + _PAD, np.int64)
        flat[: _W * _H] = raw.ravel()
        idx = np.arange(len(flat))
        r = flat
        g1 = flat[np.maximum(idx - 1, 0)]
        g2 = flat[np.maximum(idx - _W, 0)]
        b = flat[np.maximum(idx - _W - 1, 0)]
        c1 = r + g1 + b
        c2 = r + g2 + b
        valid = (c1 >= CL_MIN_Y) & (c2 >= CL_MIN_Y) & (idx > _W)
        u = np.zeros(len(flat), np.int64)
        v = np.zeros(len(flat), np.int64)
        u[valid] = c_div((r[valid] - g1[valid]) << CL_LUT_ENTRY_SCALE, c1[valid])
        v[valid] = c_div((b[valid] - g2[valid]) << CL_LUT_ENTRY_SCALE, c2[valid])
        return cls(u=u, v=v, valid=valid, r=r.copy(), g=(g1 + g2) // 2, b=b.copy())


def _check_raw(raw: Any) -> np.ndarray:
    if not isinstance(raw, np.ndarray):
        raise FrameTypeError(f"raw must be a numpy array of shape (200, 320) and dtype uint8, got {describe(raw)}")
    if raw.dtype != np.uint8:
        raise FrameTypeError(f"raw must have dtype uint8, got dtype {raw.dtype}")
    if raw.shape != TEACH_SHAPE:
        raise FrameError(
            f"raw must be Pixy's 320x200 Bayer teaching frame, shape (200, 320), got shape {raw.shape}; "
            "pyxy.firmware.teach_frame() makes one from a 640x400 frame"
        )
    return np.ascontiguousarray(raw)


def _check_type(type: Any) -> int:
    return check_int(type, "type (0 normal, 1 colour code)", minimum=0, maximum=1)


def _region_indices(x: int, y: int, width: int, height: int) -> np.ndarray:
    # IterPixel over a box: start at (x | 1, y | 1), step 2 while inside width x height.
    xs = (x | 1) + np.arange(0, width, 2)
    ys = (y | 1) + np.arange(0, height, 2)
    return (ys[:, None] * _W + xs[None, :]).ravel()


def _block_indices(points: list[tuple[int, int]]) -> np.ndarray:
    if not points:
        return np.empty(0, np.int64)
    return np.concatenate([_region_indices(px, py, CL_GROW_INC, CL_GROW_INC) for px, py in points])


def _mean(samples: Samples, idx: np.ndarray) -> tuple[int, int]:
    ok = idx[samples.valid[idx]]
    n = len(ok)
    if n == 0:
        # getMean divides by n unguarded; ARM's 64-bit division gives 0 for 0/0 (the sums are 0 here).
        return 0, 0
    return int(c_div(int(samples.u[ok].sum()), n)), int(c_div(int(samples.v[ok].sum()), n))


def percentile_search(u: np.ndarray, v: np.ndarray) -> tuple[int, int, int, int, int, int]:
    """``ColorLUT::iterate``: the four bounds and two means from the valid samples' u and v.

    Each of 31 passes (step 2**30 halving to 1) computes the shares of
    samples with u above u_min, u below u_max, v above v_min and v below
    v_max in float32, sets the means to the bounds' midpoints (truncated),
    then moves each bound by the step: u_min up if its share exceeds 0.80,
    else down; u_max down if its share exceeds 0.80, else up (v alike).

    Returns
    -------
    (u_min, u_max, u_mean, v_min, v_max, v_mean)
    """
    n = np.float32(len(u))
    u_min = u_max = v_min = v_max = 0
    u_mean = v_mean = 0
    scale = 1 << 30
    while scale:
        above_u = np.float32(np.count_nonzero(u > u_min)) / n
        below_u = np.float32(np.count_nonzero(u < u_max)) / n
        above_v = np.float32(np.count_nonzero(v > v_min)) / n
        below_v = np.float32(np.count_nonzero(v < v_max)) / n
        u_mean = int(c_div(wrap_int32(u_min + u_max), 2))
        v_mean = int(c_div(wrap_int32(v_min + v_max), 2))
        u_min += scale if above_u > CL_DEFAULT_TOL else -scale
        u_max += -scale if below_u > CL_DEFAULT_TOL else scale
        v_min += scale if above_v > CL_DEFAULT_TOL else -scale
        v_max += -scale if below_v > CL_DEFAULT_TOL else scale
        scale >>= 1
    return u_min, u_max, u_mean, v_min, v_max, v_mean


def _signature(samples: Samples, idx: np.ndarray, type: int, what: str) -> FirmwareSignature:
    ok = idx[samples.valid[idx]]
    if not len(ok):
        raise TeachError(
            f"{what} has no sample bright enough to teach from (every quad has r+g+b < {CL_MIN_Y}); "
            "the firmware would store a meaningless signature"
        )
    u_min, u_max, u_mean, v_min, v_max, v_mean = percentile_search(samples.u[ok], samples.v[ok])
    n = len(idx)  # averageRgb: every pixel, no brightness filter
    r = int(samples.r[idx].sum()) // n
    g = int(samples.g[idx].sum()) // n
    b = int(samples.b[idx].sum()) // n
    rgb = (r << 16) | (g << 8) | b
    return FirmwareSignature(u_min, u_max, u_mean, v_min, v_max, v_mean, rgb=rgb, type=type)


def teach_region(raw: np.ndarray, region: Any, *, type: int = 0) -> FirmwareSignature:
    """Teach a signature from a box, as PixyMon's "set signature from region" (``cc_setSigRegion``).

    Parameters
    ----------
    raw:
        The 320x200 Bayer teaching frame, ``uint8[200, 320]``.
    region:
        ``(x, y, width, height)`` in the frame's 0..319 / 0..199 pixels,
        inside the frame. Samples are the quads at odd ``x|1 + 2i``,
        ``y|1 + 2j`` within the box.
    type:
        0 for a normal signature, 1 for a colour-code signature.

    Raises
    ------
    TeachError
        No sample in the box is bright enough (r+g+b >= 38).
    """
    frame = _check_raw(raw)
    x, y, w, h = _check_box(region)
    samples = Samples.of(frame)
    return _signature(samples, _region_indices(x, y, w, h), _check_type(type), f"region {(x, y, w, h)}")


def _check_box(region: Any) -> tuple[int, int, int, int]:
    if isinstance(region, (str, bytes)) or not hasattr(region, "__len__") or len(region) != 4:
        raise ParameterError(f"region must be (x, y, width, height), got {describe(region)}")
    values = [
        check_int(value, f"region {name}", minimum=-MAX_INT, maximum=MAX_INT)
        for value, name in zip(region, ("x", "y", "width", "height"), strict=True)
    ]
    x, y, w, h = values
    if w < 1 or h < 1 or x < 0 or y < 0 or x + w > _W or y + h > _H:
        raise ParameterError(f"region must lie inside the 320x200 frame with width, height >= 1, got {tuple(values)}")
    return x, y, w, h


def _check_point(point: Any) -> tuple[int, int]:
    if isinstance(point, (str, bytes)) or not hasattr(point, "__len__") or len(point) != 2:
        raise ParameterError(f"point must be (x, y), got {describe(point)}")
    x, y = (
        check_int(value, f"point {name}", minimum=-MAX_INT, maximum=MAX_INT)
        for value, name in zip(point, ("x", "y"), strict=True)
    )
    if not (0 <= x < _W and 0 <= y < _H):
        raise ParameterError(f"point must lie inside the 320x200 frame (0..319, 0..199), got {(x, y)}")
    return x, y


def _grow_once(box: list[int], direction: int) -> bool:
    # ColorLUT::growRegion(RectA*, ...): grow the box 4 px one way; False if that leaves the frame.
    x, y, w, h = box
    if direction == 0:
        if x < CL_GROW_INC:
            return False
        box[0], box[2] = x - CL_GROW_INC, w + CL_GROW_INC
    elif direction == 1:
        if y < CL_GROW_INC:
            return False
        box[1], box[3] = y - CL_GROW_INC, h + CL_GROW_INC
    elif direction == 2:
        if x + w + CL_GROW_INC > _W:
            return False
        box[2] = w + CL_GROW_INC
    else:
        if y + h + CL_GROW_INC > _H:
            return False
        box[3] = h + CL_GROW_INC
    return True


def _distance_ok(du: int, dv: int, threshold: int) -> bool:
    # sqrt((float)(du*du + dv*dv)) with the int32 sum wrapping, then (uint32) of the float:
    # a negative (wrapped) sum gives NaN, which ARM converts to 0.
    total = wrap_int32(du * du + dv * dv)
    if total < 0:
        return threshold > 0
    distance = np.sqrt(np.float32(total), dtype=np.float32)
    return math.trunc(float(distance)) < threshold


def _test_strip(
    samples: Samples, strip: list[int], mean: list[int], points: list[tuple[int, int]], threshold: int
) -> np.float32:
    # testRegion: walk the strip's 4x4 blocks; a block close to the running mean joins.
    x, y, w, h = strip
    horizontal = w > h
    length = w if horizontal else h
    accepted = 0
    bx, by = x, y
    for _ in range(0, length, CL_GROW_INC):
        sub_u, sub_v = _mean(samples, _region_indices(bx, by, CL_GROW_INC, CL_GROW_INC))
        if _distance_ok(mean[0] - sub_u, mean[1] - sub_v, threshold):
            n = len(points)
            mean[0] = int(c_div(mean[0] * n + sub_u, n + 1))
            mean[1] = int(c_div(mean[1] * n + sub_v, n + 1))
            points.append((bx, by))
            accepted += 1
        if horizontal:
            bx += CL_GROW_INC
        else:
            by += CL_GROW_INC
    return np.float32(np.float32(accepted) * np.float32(CL_GROW_INC)) / np.float32(length)


def _grow(samples: Samples, seed: tuple[int, int], threshold: int) -> list[tuple[int, int]]:
    sx, sy = seed
    points: list[tuple[int, int]] = []
    box = [sx, sy, 0, 0]
    done = 0
    # The 8x8 start: left, top, right, bottom by 4 each, pushing the block each step adds.
    if _grow_once(box, 0):
        points.append((box[0], box[1]))
    else:
        done |= 1
    if _grow_once(box, 1):
        points.append((box[0], box[1]))
    else:
        done |= 2
    if _grow_once(box, 2):
        points.append((sx, box[1]))
    else:
        done |= 4
    if _grow_once(box, 3):
        points.append((sx, sy))
    else:
        done |= 8
    mean = list(_mean(samples, _region_indices(*box)))
    while done != 0x0F:
        for direction in range(4):
            if done & (1 << direction):
                continue
            x, y, w, h = box
            strip = [[x, y, 0, h], [x, y, w, 0], [x + w, y, 0, h], [x, y + h, w, 0]][direction]
            if not _grow_once(strip, direction):
                done |= 1 << direction
                continue
            if _test_strip(samples, strip, mean, points, threshold) < CL_MIN_RATIO:
                done |= 1 << direction
            else:
                _grow_once(box, direction)
    return points


def grow_region(raw: np.ndarray, point: Any, threshold: int = 2000) -> list[tuple[int, int]]:
    """The 4x4 blocks Pixy's button teach grows from ``point`` (``ColorLUT::growRegion``).

    Returns
    -------
    list of (x, y)
        Top-left corners of the accepted 4x4 blocks in the order the
        firmware adds them (a block can appear twice near the frame's edge,
        as in the firmware, and then counts twice).
    """
    frame = _check_raw(raw)
    seed = _check_point(point)
    limit = _check_threshold(threshold)
    return _grow(Samples.of(frame), seed, limit)


def _check_threshold(threshold: Any) -> int:
    return check_int(threshold, "threshold (a uint32)", minimum=0, maximum=2**32 - 1)


def teach_point(raw: np.ndarray, point: Any, threshold: int = 2000, *, type: int = 0) -> FirmwareSignature:
    """Teach a signature by region growing from a point, as Pixy's button does (``cc_setSigPoint``).

    Parameters
    ----------
    raw:
        The 320x200 Bayer teaching frame, ``uint8[200, 320]``.
    point:
        ``(x, y)`` in 0..319 / 0..199; the button uses the centre (160, 100).
    threshold:
        "Signature teach threshold": how far (in normalised u, v units) a
        4x4 block's mean may be from the region's running mean to join.
    type:
        0 for a normal signature, 1 for a colour-code signature.

    Raises
    ------
    TeachError
        No grown block has a sample bright enough to teach from.
    """
    frame = _check_raw(raw)
    seed = _check_point(point)
    limit = _check_threshold(threshold)
    kind = _check_type(type)
    samples = Samples.of(frame)
    points = _grow(samples, seed, limit)
    return _signature(samples, _block_indices(points), kind, f"the region grown from {seed}")
