"""Colour-code grouping: which blob boxes are close, and the groups closeness makes.

Data flow (``pyxy.colorcodes`` calls these on the boxes of colour-code blobs)::

    boxes int64[n, 4] (left, top, right, bottom)
      --close_pairs: two passes over a uniform grid of square cells-->
    pairs (i, j), i < j, of close boxes
      --components: union-find, the smaller index is the root-->
    labels: the smallest box index of each box's group

Two boxes are *close* (``pyxy.colorcodes``) when their columns overlap and
their rows are at most ``distance`` apart, or the other way round. The first
is exactly "the rectangles ``[left, right] x [top, bottom + distance]``
intersect", the second the same with the distance added to ``right``
instead. Each pass puts every box's stretched rectangle into the grid cells
it covers and tests only boxes that share a cell; a pair is tested in the
one cell that holds the top-left corner of the intersection of its two
rectangles, so it is found once per pass, and the second pass skips pairs
the first one found. With cells about as large as a typical rectangle, a
box shares cells with a bounded number of others, so the work is linear in
the number of boxes plus the number of pairs, where comparing every box
with every other (the previous code) took 19.7 s on the 83,000 cells of a
1920 x 1080 frame of 5 px red and blue squares.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def _rectangle(boxes, i, stretch_x, stretch_y):
    """Box ``i`` with ``stretch_x`` added to its right and ``stretch_y`` to its bottom."""
    return boxes[i, 0], boxes[i, 1], boxes[i, 2] + stretch_x, boxes[i, 3] + stretch_y


@njit(cache=True, nogil=True)
def _grid_pass(boxes, distance, cell, stretch_x, stretch_y, skip_first, out, n_out):
    """One pass of :func:`close_pairs`: pairs whose stretched rectangles intersect, from ``n_out`` on."""
    n = boxes.shape[0]
    origin_x = boxes[0, 0]
    origin_y = boxes[0, 1]
    far_x = boxes[0, 2] + stretch_x
    far_y = boxes[0, 3] + stretch_y
    for i in range(1, n):
        x0, y0, x1, y1 = _rectangle(boxes, i, stretch_x, stretch_y)
        origin_x = min(origin_x, x0)
        origin_y = min(origin_y, y0)
        far_x = max(far_x, x1)
        far_y = max(far_y, y1)
    # Cells no smaller than asked, and no more of them than 4 per box.
    while ((far_x - origin_x) // cell + 1) * ((far_y - origin_y) // cell + 1) > 4 * n + 64:
        cell *= 2
    cols = (far_x - origin_x) // cell + 1
    rows = (far_y - origin_y) // cell + 1
    starts = np.zeros(cols * rows + 1, np.int64)
    for i in range(n):
        x0, y0, x1, y1 = _rectangle(boxes, i, stretch_x, stretch_y)
        for cy in range((y0 - origin_y) // cell, (y1 - origin_y) // cell + 1):
            for cx in range((x0 - origin_x) // cell, (x1 - origin_x) // cell + 1):
                starts[cy * cols + cx + 1] += 1
    for c in range(cols * rows):
        starts[c + 1] += starts[c]
    fill = starts[:-1].copy()
    members = np.empty(starts[cols * rows], np.int64)
    for i in range(n):
        x0, y0, x1, y1 = _rectangle(boxes, i, stretch_x, stretch_y)
        for cy in range((y0 - origin_y) // cell, (y1 - origin_y) // cell + 1):
            for cx in range((x0 - origin_x) // cell, (x1 - origin_x) // cell + 1):
                c = cy * cols + cx
                members[fill[c]] = i
                fill[c] += 1
    capacity = out.shape[0]
    for c in range(cols * rows):
        cx = c % cols
        cy = c // cols
        for a in range(starts[c], starts[c + 1]):
            i = members[a]
            ix0, iy0, ix1, iy1 = _rectangle(boxes, i, stretch_x, stretch_y)
            for b in range(a + 1, starts[c + 1]):
                j = members[b]
                jx0, jy0, jx1, jy1 = _rectangle(boxes, j, stretch_x, stretch_y)
                if ix0 > jx1 or jx0 > ix1 or iy0 > jy1 or jy0 > iy1:
                    continue
                # The pair belongs to the cell of its intersection's top-left corner.
                if (max(ix0, jx0) - origin_x) // cell != cx or (max(iy0, jy0) - origin_y) // cell != cy:
                    continue
                if skip_first and (
                    boxes[i, 0] <= boxes[j, 2]
                    and boxes[j, 0] <= boxes[i, 2]
                    and boxes[i, 1] <= boxes[j, 3] + distance
                    and boxes[j, 1] <= boxes[i, 3] + distance
                ):
                    continue  # found by the first pass
                if n_out < capacity:
                    out[n_out, 0] = min(i, j)
                    out[n_out, 1] = max(i, j)
                n_out += 1
    return n_out


@njit(cache=True, nogil=True)
def close_pairs(boxes, distance, cell, out):
    """Write the close pairs of ``boxes`` to ``out`` (in no particular order); return how many there are.

    Parameters
    ----------
    boxes : int64[n, 4], n >= 1, rows (left, top, right, bottom) with left <= right, top <= bottom
    distance : int >= 0, the largest gap between close boxes
    cell : int >= 1, the grid's cell side in pixels (a typical stretched box's size)
    out : int64[m, 2], rows (i, j) with i < j; only the first m pairs are written

    When the returned count exceeds ``m``, ``out`` holds the first ``m``
    pairs found; call again with an ``out`` that large.
    """
    n_out = _grid_pass(boxes, distance, cell, 0, distance, False, out, 0)
    return _grid_pass(boxes, distance, cell, distance, 0, True, out, n_out)


@njit(cache=True, nogil=True)
def components(n, pairs):
    """The group of each of ``n`` items joined by ``pairs`` (int64[k, 2]): its smallest member's index."""
    parent = np.arange(n)
    for p in range(pairs.shape[0]):
        a = pairs[p, 0]
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        b = pairs[p, 1]
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        if a < b:
            parent[b] = a
        elif b < a:
            parent[a] = b
    for i in range(n):
        parent[i] = parent[parent[i]]  # a root's index is below its members', so one step each suffices
    return parent
