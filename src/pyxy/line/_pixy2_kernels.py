# mypy: disable-error-code="no-untyped-def"
# (numba kernels take and return arrays; their numpydoc docstrings give the dtypes)
"""numba kernels of Pixy2's line program: the M0's edge scans, the M4's grid, barcode candidates.

Data flow, one green plane ``uint8[104, 636]`` (``../shared/spec/pixy2-line.md`` §2, §3.1-3.2, §6.1)::

    row r = 0..103:
      H record  (queue room permitting)  hscan_row: D(i) = G[r, i+dist] - G[r, i], three states,
                                         skip 2 after an edge --> edges (col | 0x8000 if negative)
                --> barcode candidates of the row (dark start bar, quiet zones, 7-10 widths, decode)
                --> HLINE cells: each adjacent (start, end) pair with min < width < max
      V record  (r >= k)                  vscan_row: D = G[r, 4j] - G[r-k, 4j] --> edges
                --> VLINE cells through the per-column run table

``scan_frame`` does all of it in one pass over the rows; the queue's capacity
(a running count of words, §2.5) decides which records keep their edges.
The edge lists stay in ``hedges``/``vedges`` for inspection (tests, debug
views). ``hscan_row``/``vscan_row``/``decode_widths`` are the pieces, each
also callable alone.

Speed (this project's 2-core VM, ``python benchmarks/bench_line_pixy2.py``,
medians after warm-up, one thread): a 636x104 plane takes 157 µs for scans,
grid and barcode candidates on simple scenes (a Y junction, a line and a
barcode, a curve) and 237 µs on a photograph with 5,600 edges; the target is
1 ms. The hScan loop (66 k differences, three states) is most of it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

GRID_W = 79
GRID_H = 52
#: 79 x 52 cells and the eight spare words after them (§3, G3).
GRID_WORDS = GRID_W * GRID_H + 8
ROWS = 104
COLS = 636
#: Most edges a row's hScan can give: one every 3 columns.
MAX_H_EDGES = 212
#: vScan tests 159 columns.
MAX_V_EDGES = 159
MAX_CANDIDATES = 32
NEG = 0x8000
HLINE = 0x400
VLINE = 0x800
QUEUE_WORDS = 7676
QUEUE_ROOM = 422


@njit(cache=True, nogil=True)
def hscan_row(row, dist, thresh, hthresh, out):
    """hScan of one G row (§2.2).

    Parameters
    ----------
    row : uint8[636]
    dist, thresh, hthresh : int
    out : uint16[>= 212]
        Receives the edges in column order: the column, | 0x8000 when negative.

    Returns
    -------
    int
        The number of edges.
    """
    n = 0
    end = COLS - dist - 1  # i = 0 .. 635 - dist - 1 (§2.2): the last difference pair is not tested
    i = 0
    state = 0
    while i < end:
        d = np.int32(row[i + dist]) - np.int32(row[i])
        if state == 0:
            if d <= -thresh:
                out[n] = i | NEG
                n += 1
                state = 1
                i += 3
            elif d >= thresh:
                out[n] = i
                n += 1
                state = 2
                i += 3
            else:
                i += 1
        elif state == 1:
            if d > -hthresh:
                state = 0
            i += 1
        else:
            if d < hthresh:
                state = 0
            i += 1
    return n


@njit(cache=True, nogil=True)
def vscan_row(row, above, thresh, out):
    """vScan of one G row against the row k above (§2.3).

    Parameters
    ----------
    row, above : uint8[636]
    thresh : int
    out : uint16[>= 159]

    Returns
    -------
    int
        The number of edges (columns 0, 4, ..., 632; | 0x8000 when negative).
    """
    n = 0
    for j in range(MAX_V_EDGES):
        i = 4 * j
        d = np.int32(row[i]) - np.int32(above[i])
        if d <= -thresh:
            out[n] = i | NEG
            n += 1
        elif d >= thresh:
            out[n] = i
            n += 1
    return n


@njit(cache=True, nogil=True)
def decode_widths(widths, positive, m):
    """Decode a barcode candidate's widths (§6.1.7).

    Parameters
    ----------
    widths : int32[>= m]
        The recorded widths, the start bar first.
    positive : uint8[>= m]
        1 where the width's trailing edge is positive.
    m : int
        How many (7..10).

    Returns
    -------
    int
        The code 0..15, or -1 when the candidate is rejected.
    """
    s = np.empty(m, np.int32)
    for i in range(m):
        s[i] = widths[i] & 0xFF
    s.sort()
    best = 0
    bi = 0
    for i in range(m - 1):
        g = s[i + 1] - s[i]
        if g > best:
            best = g
            bi = i
    thr = (s[bi] + s[bi + 1]) // 2
    if best < s[0] // 4 + 1:
        thr = (s[m - 1] + 1) & 0xFF
    bits = 0
    nbits = 0
    pending = False
    lo = 1 << 30
    hi = 0
    for i in range(1, m):
        if nbits == 4:
            break
        pos = positive[i]
        if (i & 1) == 1:
            if pos:
                return -1
        elif not pos:
            return -1
        w = widths[i]
        lo = min(lo, w)
        hi = max(hi, w)
        if w < thr:
            if not pending:
                pending = True
            else:
                bits = (bits << 1) | pos
                nbits += 1
                pending = False
        else:
            if pending:
                return -1
            bits = (bits << 1) | pos
            nbits += 1
    if nbits != 4 or hi // lo > 10:
        return -1
    return bits


@njit(cache=True, nogil=True)
def _row_codes(edges, n, r, cand, ncand, widths, positive):
    # Barcode candidates of one H record (§6.1); returns the new candidate count.
    if n < 8:
        return ncand
    for j in range(n - 1):
        if (edges[j] & NEG) == 0 or (edges[j + 1] & NEG) != 0 or n < 7 + j:
            continue
        c0 = np.int32(edges[j] & 0x3FF)
        w0 = np.int32(edges[j + 1] & 0x3FF) - c0
        quiet = 4 * w0
        if j > 0 and c0 - np.int32(edges[j - 1] & 0x3FF) < quiet:
            continue
        m = 0
        ok = True
        for k in range(n - j - 1):
            if k >= 10:
                ok = False
                break
            w = np.int32(edges[j + k + 1] & 0x3FF) - np.int32(edges[j + k] & 0x3FF)
            if w > quiet:
                break
            widths[m] = w
            positive[m] = 1 if (edges[j + k + 1] & NEG) == 0 else 0
            m += 1
        if not ok or m < 7:
            continue
        if ncand >= MAX_CANDIDATES:
            return ncand
        value = decode_widths(widths, positive, m)
        if value < 0:
            continue
        cand[ncand, 0] = c0
        cand[ncand, 1] = r
        cand[ncand, 2] = np.int32(edges[j + m] & 0x3FF) - c0
        cand[ncand, 3] = value
        ncand += 1
    return ncand


@njit(cache=True, nogil=True)
def scan_frame(green, dist, thresh, min_width, max_width, white, grid, hedges, hcount, vedges, vcount, cand):
    """Edge scans, barcode candidates and the H/V grid of one frame (§2, §3.1, §3.2, §6.1).

    Parameters
    ----------
    green : uint8[104, 636]
        The green plane, C-contiguous.
    dist, thresh, min_width, max_width : int
        "Edge distance", "Edge threshold", "Minimum/Maximum line width".
    white : bool
        "White line": swaps the polarities of the grid stage (not of barcodes).
    grid : uint16[4116]
        Zeroed and filled: HLINE 0x400 and VLINE 0x800 bits, index 79*gy + gx.
    hedges : uint16[104, 212], hcount : int32[104]
        Each row's H edges (what the queue carried; 0 for a marker-only record).
    vedges : uint16[104, 159], vcount : int32[104]
        Each row's V edges (rows < k have none).
    cand : int32[32, 4]
        Barcode candidates in detection order: x (G column), y (G row), total width, code.

    Returns
    -------
    int
        The number of barcode candidates.
    """
    hthresh = (thresh * 3) // 5
    k = (dist + 5) >> 2
    grid[:] = 0
    run = np.zeros(MAX_V_EDGES, np.int32)
    widths = np.empty(10, np.int32)
    positive = np.empty(10, np.uint8)
    start_neg = not white
    written = 0
    cut = False
    ncand = 0
    for r in range(ROWS):
        # H record
        if cut or written > QUEUE_WORDS - QUEUE_ROOM:
            cut = True
            n = 0
        else:
            n = hscan_row(green[r], dist, thresh, hthresh, hedges[r])
        hcount[r] = n
        written += 1 + n
        ncand = _row_codes(hedges[r], n, r, cand, ncand, widths, positive)
        base = GRID_W * (r >> 1)
        for j in range(n - 1):
            e0 = hedges[r, j]
            e1 = hedges[r, j + 1]
            neg0 = (e0 & NEG) != 0
            neg1 = (e1 & NEG) != 0
            if neg0 == neg1 or neg0 != start_neg:
                continue
            c0 = np.int32(e0 & 0x3FF)
            c1 = np.int32(e1 & 0x3FF)
            w = c1 - c0
            if min_width < w < max_width:
                grid[base + ((((c0 + c1) >> 1) + dist) >> 3)] |= HLINE
        # V record
        if r < k:
            vcount[r] = 0
            continue
        if cut or written > QUEUE_WORDS - QUEUE_ROOM:
            cut = True
            n = 0
        else:
            n = vscan_row(green[r], green[r - k], thresh, vedges[r])
        vcount[r] = n
        written += 1 + n
        for j in range(n):
            e = vedges[r, j]
            col = (e & 0x3FF) >> 2
            if ((e & NEG) != 0) == start_neg:
                run[col] = r + 1
            elif run[col] != 0:
                w = (r - (run[col] - 1)) * 4
                if min_width < w < max_width:
                    gy = (r - (w >> 3)) >> 1
                    grid[GRID_W * gy + (col >> 1)] |= VLINE
                run[col] = 0
    return ncand
