"""Colour codes, as on Pixy: adjacent blobs of colour-code signatures read as one tag.

A colour code is a tag of two to five coloured patches side by side. Each
patch is a blob of a signature marked ``color_code=True``; the tag is
reported as one block whose signature is the patches' signature digits read
as an octal number (patches 1, 2, 3 make code ``0o123`` = 83) and whose
``angle`` says how the tag is turned.

Data flow (on the kernel's raw blob records, before ordering and caps)::

    blobs of colour-code signatures
      --close(a, b): boxes overlap along one axis, gap along the other <= distance-->
    groups (connected components: closeness is transitive)
      --drop members whose box area is not within a factor 5 of the group's median-->
      --order: left to right if the group is wider than tall relative to its
        members' average size, else top to bottom-->
      --consecutive members of one signature count once; at most 5; at least 2-->
      --code = octal digits in that order or reversed, whichever is smaller-->
    code blocks: union box, summed area and pixel sums, angle from the first
    member's centre to the last one's (degrees, counter-clockwise, y up)

The *gap* between two boxes along an axis is the first coordinate of the
later box minus the last coordinate of the earlier one: touching boxes have
gap 1, overlapping boxes a gap <= 0. Member centres are box centres
``((left + right) / 2, (top + bottom) / 2)``; the angle is truncated toward
zero to whole degrees, as Pixy does.

Close pairs are found on a grid of cells about a box's size
(:mod:`pyxy._kernels.colorcodes`), so the stage is linear in the blobs and
the pairs: on a 1920 x 1080 frame of 5 px red and blue squares (82,944
patches, ``rules="exact"``) it takes 78 ms, where comparing every box with
every other took 157 s on the same machine (2-core VM, one thread;
``python benchmarks/bench_colorcodes.py --quadratic``).

Modes (:data:`COLOR_CODE_MODES`), as Pixy's "Color code mode":

- ``"disabled"``: ``color_code`` is ignored; every signature gives plain blocks.
- ``"enabled"`` (default): code blocks are reported; blobs of colour-code
  signatures are not reported on their own.
- ``"only"``: every signature takes part in codes and only code blocks are
  reported (Pixy's "color codes only").
- ``"mixed"``: code blocks, and blobs of colour-code signatures also as
  plain blocks.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from pyxy._kernels import colorcodes as _kc
from pyxy._kernels.blobs import RAW_BLOB_DTYPE
from pyxy._validate import MAX_SIDE, check_choice, check_int

__all__ = ["COLOR_CODE_MODES", "MAX_MEMBERS", "ColorCodeMode", "combine_color_codes", "octal_code"]

ColorCodeMode = Literal["disabled", "enabled", "only", "mixed"]
COLOR_CODE_MODES: tuple[ColorCodeMode, ...] = ("disabled", "enabled", "only", "mixed")
#: At most this many members make a code (Pixy's MAX_COLOR_CODE_MODELS).
MAX_MEMBERS = 5
#: Members whose box area differs from the group's median by more than this factor are dropped.
AREA_FACTOR = 5


def octal_code(signatures: list[int]) -> int:
    """The colour-code number of member signatures in order: their octal digits."""
    code = 0
    for sig in signatures:
        code = code * 8 + int(sig)
    return code


def _close_pairs(boxes: np.ndarray, distance: int) -> np.ndarray:
    """Index pairs ``(i, j)``, ``i < j``, of boxes (int64[n, 4]) that count as close, as int64[k, 2] sorted rows.

    A grid over the boxes (:func:`pyxy._kernels.colorcodes.close_pairs`):
    linear in the boxes and the pairs, where comparing every box with every
    other took 35 s on a 1920 x 1080 frame of 5 px red and blue squares.
    """
    n = len(boxes)
    if n < 2:
        return np.empty((0, 2), np.int64)
    boxes = np.ascontiguousarray(boxes, np.int64)
    # Cells the size of a typical stretched box: each box then shares cells with few others.
    size = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]) + 1 + distance
    cell = max(1, int(np.median(size)))
    out = np.empty((4 * n + 16, 2), np.int64)
    count = _kc.close_pairs(boxes, distance, cell, out)
    if count > len(out):  # more pairs than the first guess: once more, with room for all
        out = np.empty((count, 2), np.int64)
        count = _kc.close_pairs(boxes, distance, cell, out)
    pairs = out[:count]
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def _groups(n: int, pairs: np.ndarray) -> list[np.ndarray]:
    """Connected components of the closeness graph with at least two members.

    Each group's indices ascend; groups are in the order of their smallest index.
    """
    labels = _kc.components(n, np.ascontiguousarray(pairs, np.int64).reshape(-1, 2))
    order = np.argsort(labels, kind="stable")
    sorted_labels = labels[order]
    cuts = np.flatnonzero(np.diff(sorted_labels)) + 1
    return [group for group in np.split(order, cuts) if len(group) >= 2]


def _code_row(raw: np.ndarray, group: np.ndarray) -> np.ndarray | None:
    """The raw blob record of the code block a group makes, or None when it makes none."""
    rows = raw[group]
    left, top = rows["left"].astype(np.int64), rows["top"].astype(np.int64)
    right, bottom = rows["right"].astype(np.int64), rows["bottom"].astype(np.int64)
    width, height = right - left + 1, bottom - top + 1
    box_area = width * height
    median = float(np.median(box_area))
    comparable = (box_area * AREA_FACTOR >= median) & (box_area <= median * AREA_FACTOR)
    rows, width, height = rows[comparable], width[comparable], height[comparable]
    left, top, right, bottom = left[comparable], top[comparable], right[comparable], bottom[comparable]
    if len(rows) < 2:
        return None
    union_left, union_top = left.min(), top.min()
    union_right, union_bottom = right.max(), bottom.max()
    centre_x = (left + right) / 2
    centre_y = (top + bottom) / 2
    extent_x = (union_right - union_left + 1) / width.mean()
    extent_y = (union_bottom - union_top + 1) / height.mean()
    # Stable order along the tag's long axis; the raster position breaks ties.
    primary, secondary = (centre_x, centre_y) if extent_x > extent_y else (centre_y, centre_x)
    order = np.lexsort((rows["first"], secondary, primary))
    # Consecutive members of one signature count once: keep those whose signature differs from the one before.
    in_order = rows["signature"][order]
    changes = np.flatnonzero(in_order[1:] != in_order[:-1]) + 1
    collapsed = [int(order[0]), *(int(i) for i in order[changes[: MAX_MEMBERS - 1]])]
    if len(collapsed) < 2:
        return None
    sigs = [int(rows["signature"][i]) for i in collapsed]
    forward, backward = octal_code(sigs), octal_code(sigs[::-1])
    if backward < forward:
        collapsed.reverse()
    first, last = collapsed[0], collapsed[-1]
    angle = math.degrees(math.atan2(centre_y[first] - centre_y[last], centre_x[last] - centre_x[first]))
    out = np.zeros((), RAW_BLOB_DTYPE)
    out["signature"] = min(forward, backward)
    for field in ("area", "sum_x", "sum_y", "sum_xx", "sum_yy", "sum_xy"):
        out[field] = rows[field].sum()
    out["left"], out["top"], out["right"], out["bottom"] = union_left, union_top, union_right, union_bottom
    out["first"] = rows["first"].min()
    out["angle"] = int(angle)  # truncated toward zero, as Pixy does
    return out


def combine_color_codes(
    raw: np.ndarray, cc_signatures: frozenset[int], mode: ColorCodeMode = "enabled", distance: int = 8
) -> np.ndarray:
    """Replace colour-code blobs in raw kernel rows by code blocks, per ``mode``.

    Parameters
    ----------
    raw:
        :data:`~pyxy.RAW_BLOB_DTYPE` blob records from the kernel (any order).
    cc_signatures:
        Signature numbers marked ``color_code=True``.
    mode:
        One of :data:`COLOR_CODE_MODES` (see the module docstring).
    distance:
        Largest gap, in pixels, between the boxes of two members of one tag
        (0..65535).

    Returns
    -------
    numpy.ndarray
        Blob records: the plain blocks the mode keeps, then the code blocks.
    """
    mode = check_choice(mode, "mode", COLOR_CODE_MODES)
    distance = check_int(distance, "distance", minimum=0, maximum=MAX_SIDE)
    if mode == "disabled" or len(raw) == 0:
        return raw
    sig = raw["signature"]
    if mode == "only":
        is_cc = np.ones(len(raw), np.bool_)
    else:
        if not cc_signatures:
            return raw
        is_cc = np.isin(sig, np.fromiter(cc_signatures, np.int64))
    candidates = raw[is_cc]
    codes = []
    if len(candidates) >= 2:
        boxes = np.stack([candidates[f].astype(np.int64) for f in ("left", "top", "right", "bottom")], axis=1)
        for group in _groups(len(candidates), _close_pairs(boxes, distance)):
            row = _code_row(candidates, group)
            if row is not None:
                codes.append(row)
    if mode == "mixed":
        plain = raw
    elif mode == "only":
        plain = raw[:0]
    else:
        plain = raw[~is_cc]
    if not codes:
        return plain
    return np.concatenate([plain, np.array(codes, RAW_BLOB_DTYPE)])
