"""The fused frame kernel: classify, run-length filter and blob assembly in one pass.

Data flow, one row at a time (no full-frame mask or label image exists)::

    row of pixels --colour table--> segments (maximal stretches of
        one signature, 0 included)
    segments --drop signature 0 and runs shorter than min_run--> runs
    runs x runs of the previous row --same signature, shared column--> union-find
    blobs that no run of this row continued --area >= min_area--> output rows

Each blob lives in a *slot* of a small pool while it is open. A run that
touches no run of the previous row opens a slot; a run that touches several
blobs merges them (union-find with path halving; the absorbed slots are
freed at the end of the row, once no run refers to them). A blob no run of
the current row continued is finished: it is written out (when big enough)
and its slot freed. At most two rows of runs are alive, so the pool needs
``2 * (width // min_run + 1)`` slots whatever the frame holds.

Frames can be cut into horizontal bands processed in parallel
(:func:`find_blobs_banded`); blobs crossing a band border are stitched
afterwards, exactly.

Output rows are ``int64[N_FIELDS]`` with the columns named by the ``F_*``
constants: signature, area, bounding box, the pixel sums from which the
centroid and second moments follow, the raster position of the blob's
first pixel (a unique, deterministic tie-break) and an angle (0 here; the
colour-code stage fills it for code blocks).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

F_SIGNATURE = 0
F_AREA = 1
F_LEFT = 2
F_TOP = 3
F_RIGHT = 4
F_BOTTOM = 5
F_SUM_X = 6
F_SUM_Y = 7
F_SUM_XX = 8
F_SUM_YY = 9
F_SUM_XY = 10
F_FIRST = 11
F_ANGLE = 12  # 0 from the kernel; colour codes set it
N_FIELDS = 13

_OPEN = -1
_DONE = -2


def output_capacity(rows: int, cols: int, min_run: int, min_area: int) -> int:
    """Most blobs a rows x cols region can produce: each kept blob has at least
    ``max(min_run, min_area, 1)`` pixels and blobs are disjoint."""
    return rows * cols // max(min_run, min_area, 1) + 1


BANDS_PER_THREAD = 3
MIN_BAND_ROWS = 32


def band_count(rows: int, threads: int) -> int:
    """How many bands :func:`find_blobs_banded` should cut ``rows`` rows into for ``threads`` threads.

    Three bands per thread, dealt out in turn, balance frames whose halves
    differ in work (on the astronaut photograph at 4K the bottom half costs
    about 1.3x the top; the 2-thread kernel went from 1.72x to 1.88x the
    one-thread speed with 6 bands instead of 2). The count is a multiple
    of ``threads``, so every thread gets as many bands (else the first
    would get one more), bands keep at least ``MIN_BAND_ROWS`` rows where
    the frame allows (short frames are not cut finer than is worth the
    stitching), and there are never fewer bands than threads, nor more
    than rows.
    """
    per_thread = max(1, min(BANDS_PER_THREAD, rows // (MIN_BAND_ROWS * threads)))
    return max(1, min(per_thread * threads, rows))


@njit(cache=True, nogil=True)
def band_capacity(rows, cols, min_run, min_area):
    """Most rows :func:`find_band` writes for a rows x cols band: the blobs
    :func:`output_capacity` allows, plus border blobs (one per run on the
    band's top and bottom rows) which may be smaller than ``min_area``."""
    return rows * cols // max(min_run, min_area, 1) + 2 * (cols // min_run + 1) + 2


@njit(cache=True, nogil=True, inline="always")
def _absorb(dst, i, src, j):
    """Fold blob row ``src[j]`` into ``dst[i]``: areas and sums add, boxes union."""
    dst[i, F_AREA] += src[j, F_AREA]
    dst[i, F_LEFT] = min(dst[i, F_LEFT], src[j, F_LEFT])
    dst[i, F_TOP] = min(dst[i, F_TOP], src[j, F_TOP])
    dst[i, F_RIGHT] = max(dst[i, F_RIGHT], src[j, F_RIGHT])
    dst[i, F_BOTTOM] = max(dst[i, F_BOTTOM], src[j, F_BOTTOM])
    for f in range(F_SUM_X, F_SUM_XY + 1):
        dst[i, f] += src[j, f]
    dst[i, F_FIRST] = min(dst[i, F_FIRST], src[j, F_FIRST])


@njit(cache=True, nogil=True, inline="always")
def _find(parent, slot):
    while parent[slot] != slot:
        parent[slot] = parent[parent[slot]]
        slot = parent[slot]
    return slot


@njit(cache=True, nogil=True)
def find_band(
    frame, table, min_run, min_area, x0, x1, y0, y1, pin_top, keep_bottom, out, is_border, top_runs, bottom_runs, n_edge
):
    """Find the blobs of rows ``y0..y1-1``, columns ``x0..x1-1`` of ``frame``; return how many were written.

    Coordinates stay frame coordinates. With ``pin_top`` / ``keep_bottom``
    the band is one of several that will be stitched (see
    :func:`find_blobs_banded`): blobs touching the band's top row (or still
    open at its bottom row) are written whatever their area, flagged in
    ``is_border``, and the runs of the top and bottom rows are written to
    ``top_runs`` / ``bottom_runs`` as ``(start, end, signature, out row)``
    with their counts in ``n_edge[0]``, ``n_edge[1]``.

    Slots opened on the top row are *pinned*: never freed or reused, and a
    merge keeps a pinned slot as the surviving root, so a top run's slot
    still leads to its blob's root when the band is done.

    Parameters
    ----------
    frame : uint8[H, W, 3], C-contiguous
    table : uint8[2**24], the colour table (see ``pyxy._kernels.color``)
    min_run : int >= 1, shorter runs are dropped
    min_area : int >= 0, smaller blobs are not written (unless border blobs)
    x0, x1, y0, y1 : the region, 0 <= x0 < x1 <= W, 0 <= y0 < y1 <= H
    pin_top, keep_bottom : bool, see above
    out : int64[>= band_capacity(y1 - y0, x1 - x0, ...), N_FIELDS]
    is_border : bool[len(out)]
    top_runs, bottom_runs : int64[(x1 - x0) // min_run + 1, 4]
    n_edge : int64[2]
    """
    cols = frame.shape[1]
    max_runs = (x1 - x0) // min_run + 1
    pool = 3 * max_runs + 2
    seg_start = np.empty(x1 - x0 + 2, np.int64)
    seg_sig = np.empty(x1 - x0 + 2, np.int64)
    # Runs of the previous and current row: row parity p uses entries
    # p * max_runs ... p * max_runs + n_runs[p] - 1.
    r_start = np.empty(2 * max_runs, np.int64)
    r_end = np.empty(2 * max_runs, np.int64)
    r_sig = np.empty(2 * max_runs, np.int64)
    r_slot = np.empty(2 * max_runs, np.int64)
    n_runs = np.zeros(2, np.int64)
    parent = np.empty(pool, np.int64)
    state = np.empty(pool, np.int64)  # row last continued, _OPEN or _DONE
    pinned = np.zeros(pool, np.bool_)
    emitted = np.full(pool, -1, np.int64)  # out row of a written root
    stats = np.empty((pool, N_FIELDS), np.int64)
    free = np.empty(pool, np.int64)
    for i in range(pool):
        free[i] = pool - 1 - i
    n_free = pool
    merged = np.empty(pool, np.int64)
    n_out = 0
    n_top = 0
    n_bottom = 0

    for y in range(y0, y1 + 1):
        cur = (y - y0) & 1
        prev = cur ^ 1
        curo = cur * max_runs
        prevo = prev * max_runs
        n_prev = n_runs[prev] if y > y0 else 0
        n_cur = 0
        n_merged = 0
        if y < y1:
            n_seg = 0
            last = np.int64(-1)
            # Index a row view from 0: numba then knows the index is never
            # negative and skips its wraparound check (measured ~20% faster
            # than indexing frame[y, x, c] with x from x0).
            row = frame[y, x0:x1]
            for i in range(x1 - x0):
                s = np.int64(table[np.int64(row[i, 0]) << 16 | np.int64(row[i, 1]) << 8 | np.int64(row[i, 2])])
                # Signature changes are rare along a row of a real image, so
                # this branch predicts well (measured faster than a
                # branch-free store per pixel).
                if s != last:
                    seg_start[n_seg] = x0 + i
                    seg_sig[n_seg] = s
                    n_seg += 1
                    last = s
            seg_start[n_seg] = x1
            j = 0
            for g in range(n_seg):
                sig = seg_sig[g]
                start = seg_start[g]
                end = seg_start[g + 1] - 1
                if sig == 0 or end - start + 1 < min_run:
                    continue
                # Join every blob of the previous row this run touches.
                while j < n_prev and r_end[prevo + j] < start:
                    j += 1
                label = -1
                k = j
                while k < n_prev and r_start[prevo + k] <= end:
                    if r_sig[prevo + k] == sig:
                        root = _find(parent, r_slot[prevo + k])
                        if label == -1:
                            label = root
                        elif root != label:
                            if pinned[root] and not pinned[label]:
                                label, root = root, label
                            parent[root] = label
                            _absorb(stats, label, stats, root)
                            merged[n_merged] = root
                            n_merged += 1
                    k += 1
                if label == -1:
                    n_free -= 1
                    label = free[n_free]
                    parent[label] = label
                    state[label] = _OPEN
                    pinned[label] = pin_top and y == y0
                    stats[label, F_SIGNATURE] = sig
                    stats[label, F_AREA] = 0
                    stats[label, F_LEFT] = start
                    stats[label, F_TOP] = y
                    stats[label, F_RIGHT] = end
                    stats[label, F_BOTTOM] = y
                    for f in range(F_SUM_X, F_SUM_XY + 1):
                        stats[label, f] = 0
                    stats[label, F_FIRST] = y * cols + start
                # Add the run: closed-form sums over x = start..end on row y.
                n = end - start + 1
                sum_x = (start + end) * n // 2
                sum_xx = (end * (end + 1) * (2 * end + 1) - (start - 1) * start * (2 * start - 1)) // 6
                stats[label, F_AREA] += n
                stats[label, F_LEFT] = min(stats[label, F_LEFT], start)
                stats[label, F_RIGHT] = max(stats[label, F_RIGHT], end)
                stats[label, F_BOTTOM] = y
                stats[label, F_SUM_X] += sum_x
                stats[label, F_SUM_Y] += y * n
                stats[label, F_SUM_XX] += sum_xx
                stats[label, F_SUM_YY] += y * y * n
                stats[label, F_SUM_XY] += y * sum_x
                r_start[curo + n_cur] = start
                r_end[curo + n_cur] = end
                r_sig[curo + n_cur] = sig
                r_slot[curo + n_cur] = label
                n_cur += 1
        # End of row: point this row's runs at their roots, mark those blobs continued.
        for i in range(n_cur):
            root = _find(parent, r_slot[curo + i])
            r_slot[curo + i] = root
            state[root] = y
        if pin_top and y == y0:
            for i in range(n_cur):
                top_runs[i, 0] = r_start[curo + i]
                top_runs[i, 1] = r_end[curo + i]
                top_runs[i, 2] = r_sig[curo + i]
                top_runs[i, 3] = r_slot[curo + i]  # a pinned slot; mapped to its out row below
            n_top = n_cur
        if keep_bottom and y == y1 - 1:
            for i in range(n_cur):
                bottom_runs[i, 0] = r_start[curo + i]
                bottom_runs[i, 1] = r_end[curo + i]
                bottom_runs[i, 2] = r_sig[curo + i]
                bottom_runs[i, 3] = r_slot[curo + i]  # a root, written at the closing row below
            n_bottom = n_cur
        # Blobs of the previous row that nothing continued are finished.
        for i in range(n_prev):
            root = _find(parent, r_slot[prevo + i])
            if state[root] != y and state[root] != _DONE:
                state[root] = _DONE
                border = pinned[root] or (keep_bottom and y == y1)
                if border or stats[root, F_AREA] >= min_area:
                    for f in range(F_ANGLE):
                        out[n_out, f] = stats[root, f]
                    out[n_out, F_ANGLE] = 0
                    is_border[n_out] = border
                    emitted[root] = n_out
                    n_out += 1
                if not pinned[root]:
                    free[n_free] = root
                    n_free += 1
        for i in range(n_merged):
            if not pinned[merged[i]]:
                free[n_free] = merged[i]
                n_free += 1
        n_runs[cur] = n_cur
    for i in range(n_top):
        top_runs[i, 3] = emitted[_find(parent, top_runs[i, 3])]
    for i in range(n_bottom):
        bottom_runs[i, 3] = emitted[bottom_runs[i, 3]]
    n_edge[0] = n_top
    n_edge[1] = n_bottom
    return n_out


@njit(cache=True, nogil=True)
def find_blobs(frame, table, min_run, min_area, x0, x1, y0, y1, out):
    """Find the blobs of the region ``x0..x1-1`` x ``y0..y1-1`` of ``frame``; return how many.

    ``out`` is ``int64[>= output_capacity(y1 - y0, x1 - x0, ...), N_FIELDS]``;
    blobs with area < ``min_area`` are not written. See :func:`find_band`.
    """
    no_edges = np.empty((0, 4), np.int64)
    is_border = np.empty(out.shape[0], np.bool_)
    n_edge = np.zeros(2, np.int64)
    return find_band(
        frame, table, min_run, min_area, x0, x1, y0, y1, False, False, out, is_border, no_edges, no_edges, n_edge
    )


@njit(cache=True, nogil=True, inline="always")
def _join(parent, a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra != rb:
        parent[max(ra, rb)] = min(ra, rb)


@njit(cache=True, parallel=True)
def find_blobs_banded(frame, table, min_run, min_area, x0, x1, y0, y1, n_bands, n_threads, out):
    """:func:`find_blobs` with the region cut into ``n_bands`` horizontal bands run on ``n_threads`` threads.

    Each band is processed by :func:`find_band`; blobs that touch a band
    border are then stitched: runs on the two rows either side of a border
    that share a column and a signature join their blobs, whose areas,
    boxes and pixel sums add up exactly as in one pass. Only then is
    ``min_area`` applied to them, so the result is the same set of blobs as
    :func:`find_blobs` gives (in another order; selection sorts).
    """
    rows = y1 - y0
    width = x1 - x0
    max_runs = width // min_run + 1
    band_rows = (rows + n_bands - 1) // n_bands
    cap = band_capacity(band_rows, width, min_run, min_area)
    outs = np.empty((n_bands, cap, N_FIELDS), np.int64)
    borders = np.zeros((n_bands, cap), np.bool_)
    tops = np.empty((n_bands, max_runs, 4), np.int64)
    bottoms = np.empty((n_bands, max_runs, 4), np.int64)
    edges = np.zeros((n_bands, 2), np.int64)
    counts = np.zeros(n_bands, np.int64)
    # Bands are dealt to the threads in turn (thread t takes bands t, t + T,
    # t + 2T, ...): neighbouring bands cost about the same, so with several
    # bands per thread the threads finish together even when one half of
    # the frame holds far more colour edges than the other.
    n_workers = max(1, min(n_threads, n_bands))
    for w in prange(n_workers):
        for b in range(w, n_bands, n_workers):
            top = y0 + b * band_rows
            bottom = min(y1, top + band_rows)
            if top < bottom:
                counts[b] = find_band(
                    frame, table, min_run, min_area, x0, x1, top, bottom, b > 0, b < n_bands - 1,
                    outs[b], borders[b], tops[b], bottoms[b], edges[b],
                )  # fmt: skip
    # Blob i of band b gets id offset[b] + i; join border blobs that meet across a border.
    offset = np.zeros(n_bands + 1, np.int64)
    for b in range(n_bands):
        offset[b + 1] = offset[b] + counts[b]
    parent = np.arange(offset[n_bands])
    for b in range(n_bands - 1):
        n_low = edges[b, 1]
        n_high = edges[b + 1, 0]
        j = 0
        for i in range(n_low):
            start = bottoms[b, i, 0]
            end = bottoms[b, i, 1]
            while j < n_high and tops[b + 1, j, 1] < start:
                j += 1
            k = j
            while k < n_high and tops[b + 1, k, 0] <= end:
                if tops[b + 1, k, 2] == bottoms[b, i, 2]:
                    _join(parent, offset[b] + bottoms[b, i, 3], offset[b + 1] + tops[b + 1, k, 3])
                k += 1
    # Fold every border blob into its root (the lowest id of its set), in id order.
    n_out = 0
    for b in range(n_bands):
        for i in range(counts[b]):
            if not borders[b, i]:
                for f in range(N_FIELDS):
                    out[n_out, f] = outs[b, i, f]
                n_out += 1
                continue
            root = _find(parent, offset[b] + i)
            if root == offset[b] + i:
                continue
            rb = 0
            while offset[rb + 1] <= root:
                rb += 1
            _absorb(outs[rb], root - offset[rb], outs[b], i)
    for b in range(n_bands):
        for i in range(counts[b]):
            if borders[b, i] and _find(parent, offset[b] + i) == offset[b] + i and outs[b, i, F_AREA] >= min_area:
                for f in range(N_FIELDS):
                    out[n_out, f] = outs[b, i, f]
                n_out += 1
    return n_out
