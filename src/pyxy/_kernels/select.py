"""Block selection: order the blobs, apply the caps, fill the Blocks array.

Data flow::

    raw blob records (RAW_BLOB_DTYPE[n] from blobs.find_blobs)
        --sort by (-area, signature, top, left, first pixel)-->
        --keep the max_per_signature largest of each signature, then max_blocks-->
        --Pixy field formulas, shape from the second moments--> BLOCK_DTYPE[k] records

The first pixel's raster position is unique, so the order is total and the
result a deterministic function of the frame. Sorting is a merge sort of
indices (stable, O(n log n) even for a checkerboard's many blobs) with an
insertion sort for short stretches.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Signatures above this are colour codes (octal numbers of two or more digits).
MAX_PLAIN_SIGNATURE = 7
# Indices read from the order arrays are cast to unsigned: numba makes a signed index wrap around (a
# compare and a select on each access). The selection of 32,000 blobs took 0.77x the time with the
# casts, that of the astronaut's 31 blobs 0.92x (interleaved in one process, the same blocks).
_u = np.uint64


@njit(cache=True, nogil=True, inline="always")
def _before(raw, a, b):
    """Whether blob ``a`` is reported before blob ``b``."""
    p = raw[_u(a)]
    q = raw[_u(b)]
    if p["area"] != q["area"]:
        return p["area"] > q["area"]
    if p["signature"] != q["signature"]:
        return p["signature"] < q["signature"]
    if p["top"] != q["top"]:
        return p["top"] < q["top"]
    if p["left"] != q["left"]:
        return p["left"] < q["left"]
    return p["first"] < q["first"]


@njit(cache=True, nogil=True)
def _sort(raw, n):
    """Indices 0..n-1 ordered by :func:`_before`."""
    order = np.arange(n)
    width = 16
    # Insertion sort runs of ``width``, then merge them bottom-up.
    for lo in range(0, n, width):
        hi = min(lo + width, n)
        for i in range(lo + 1, hi):
            item = order[_u(i)]
            j = i - 1
            while j >= lo and _before(raw, item, order[_u(j)]):
                order[_u(j + 1)] = order[_u(j)]
                j -= 1
            order[_u(j + 1)] = item
    if n <= width:
        return order
    spare = np.empty(n, np.int64)
    while width < n:
        for lo in range(0, n, 2 * width):
            mid = min(lo + width, n)
            hi = min(lo + 2 * width, n)
            i, j, k = lo, mid, lo
            while i < mid and j < hi:
                if _before(raw, order[_u(j)], order[_u(i)]):
                    spare[_u(k)] = order[_u(j)]
                    j += 1
                else:
                    spare[_u(k)] = order[_u(i)]
                    i += 1
                k += 1
            while i < mid:
                spare[_u(k)] = order[_u(i)]
                i += 1
                k += 1
            while j < hi:
                spare[_u(k)] = order[_u(j)]
                j += 1
                k += 1
        order, spare = spare, order
        width *= 2
    return order


@njit(cache=True, nogil=True)
def select_blocks(raw, n, max_blocks, max_per_signature, orientation, out):
    """Order ``raw[:n]``, apply the caps and write block rows; return how many.

    Shape figures come from the blob's central second moments ``mu20, mu02,
    mu11`` (pixel centres, divided by the area) and their eigenvalues
    ``l1 >= l2``: ``major = 4 sqrt(l1)`` and ``minor = 4 sqrt(l2)`` (the axes
    of the ellipse with the same moments, as scikit-image's regionprops),
    ``density = area / (width * height)``, ``elongation = 1 - minor / major``
    (0 for a disc or a single pixel, towards 1 for a line). With
    ``orientation`` true, plain blocks get ``angle`` = the major axis's
    direction in whole degrees, counter-clockwise from +x with y up, in
    -90..90; colour-code blocks keep their code angle.

    Parameters
    ----------
    raw : RAW_BLOB_DTYPE[>= n], blob records from ``find_blobs``
    n : number of valid rows
    max_blocks, max_per_signature : caps, -1 for none
    orientation : bool
    out : BLOCK_DTYPE[>= min(n, max_blocks)] (``pyxy.blocks``)
    """
    order = _sort(raw, n)
    limit = n if max_blocks < 0 else min(n, max_blocks)
    top_code = 0
    if max_per_signature >= 0:
        for i in range(n):
            top_code = max(top_code, int(raw[i]["signature"]))
    counts = np.zeros(top_code + 1, np.int64)
    k = 0
    for i in range(n):
        if k >= limit:
            break
        blob = raw[_u(order[_u(i)])]
        sig = np.int64(blob["signature"])
        if max_per_signature >= 0:
            if counts[sig] >= max_per_signature:
                continue
            counts[sig] += 1
        left = np.int64(blob["left"])
        top = np.int64(blob["top"])
        width = np.int64(blob["right"]) - left + 1
        height = np.int64(blob["bottom"]) - top + 1
        area = np.int64(blob["area"])
        block = out[k]
        block["signature"] = sig
        block["x"] = left + width // 2
        block["y"] = top + height // 2
        block["width"] = width
        block["height"] = height
        cx = blob["sum_x"] / area
        cy = blob["sum_y"] / area
        mu20 = max(blob["sum_xx"] / area - cx * cx, 0.0)
        mu02 = max(blob["sum_yy"] / area - cy * cy, 0.0)
        mu11 = blob["sum_xy"] / area - cx * cy
        half_diff = (mu20 - mu02) / 2
        spread = np.sqrt(half_diff * half_diff + mu11 * mu11)
        mean = (mu20 + mu02) / 2
        major = 4.0 * np.sqrt(mean + spread)
        minor = 4.0 * np.sqrt(max(mean - spread, 0.0))
        block["angle"] = blob["angle"]
        if orientation and sig <= MAX_PLAIN_SIGNATURE:
            # Image y points down, so the counter-clockwise angle is the negated one.
            degrees = -np.degrees(0.5 * np.arctan2(2.0 * mu11, mu20 - mu02))
            angle = np.int64(np.floor(degrees + 0.5))
            block["angle"] = 90 if angle == -90 else angle
        block["area"] = area
        block["cx"] = cx
        block["cy"] = cy
        block["index"] = -1
        block["age"] = -1
        block["major"] = major
        block["minor"] = minor
        block["density"] = area / (width * height)
        block["elongation"] = 1.0 - minor / major if major > 0 else 0.0
        k += 1
    return k


@njit(cache=True, nogil=True)
def selected_blocks(raw, n, max_blocks, max_per_signature, orientation, like):
    """:func:`select_blocks` into a new array of ``like``'s dtype (``BLOCK_DTYPE``), returned.

    The array is allocated here: numba's allocation and its hand-over to
    Python cost less than ``np.empty`` of a structured dtype in the caller,
    above all after the caches are evicted (about 1.6 µs a frame less back
    to back, and about 10 µs less after a 32 MB write, with the wrapping in
    ``Blocks._trusted``; the astronaut photograph at 320x200, in one
    process). The dtype comes from ``like`` (an empty ``BLOCK_DTYPE``
    array) rather than a module global, so numba's on-disk cache follows a
    change of it.
    """
    out = np.empty(n if max_blocks < 0 else min(n, max_blocks), like.dtype)
    k = select_blocks(raw, n, max_blocks, max_per_signature, orientation, out)
    return out[:k]
