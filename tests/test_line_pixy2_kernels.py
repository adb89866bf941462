"""The numba kernels of pyxy.line.pixy2 against plain-loop oracles written from the spec (§2, §3.1-3.2, §6.1)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pyxy.line._pixy2_kernels import (
    GRID_WORDS,
    MAX_CANDIDATES,
    MAX_H_EDGES,
    MAX_V_EDGES,
    decode_widths,
    hscan_row,
    scan_frame,
    vscan_row,
)

NEG = 0x8000


def oracle_hscan(row: list[int], dist: int, thresh: int) -> list[int]:
    hthresh = thresh * 3 // 5
    out = []
    state = "S0"
    i = 0
    while i <= 635 - dist - 1:
        d = row[i + dist] - row[i]
        if state == "S0":
            if d <= -thresh:
                out.append(i | NEG)
                state = "S1"
                i += 3
                continue
            if d >= thresh:
                out.append(i)
                state = "S2"
                i += 3
                continue
        elif state == "S1" and not d <= -hthresh:
            state = "S0"
        elif state == "S2" and not d >= hthresh:
            state = "S0"
        i += 1
    return out


def oracle_vscan(row: list[int], above: list[int], thresh: int) -> list[int]:
    out = []
    for i in range(0, 633, 4):
        d = row[i] - above[i]
        if d <= -thresh:
            out.append(i | NEG)
        elif d >= thresh:
            out.append(i)
    return out


def oracle_decode(widths: list[int], positive: list[bool]) -> int:
    s = sorted(w % 256 for w in widths)
    gaps = [s[i + 1] - s[i] for i in range(len(s) - 1)]
    big = max(gaps)
    k = gaps.index(big)
    thr = (s[k] + s[k + 1]) // 2
    if big < s[0] // 4 + 1:
        thr = (s[-1] + 1) % 256
    bits: list[int] = []
    pending = False
    walked: list[int] = []
    for i in range(1, len(widths)):
        if len(bits) == 4:
            break
        if positive[i] != (i % 2 == 0):
            return -1
        walked.append(widths[i])
        if widths[i] < thr:
            if pending:
                bits.append(int(positive[i]))
            pending = not pending
        elif pending:
            return -1
        else:
            bits.append(int(positive[i]))
    if len(bits) != 4 or max(walked) // min(walked) > 10:
        return -1
    return bits[0] * 8 + bits[1] * 4 + bits[2] * 2 + bits[3]


def oracle_frame(plane: np.ndarray, dist: int, thresh: int, minw: int, maxw: int, white: bool):
    g = plane.astype(int).tolist()
    k = (dist + 5) >> 2
    grid = [0] * GRID_WORDS
    run = [0] * 159
    written = 0
    cut = False
    hrows, vrows, cands = [], [], []
    for r in range(104):
        if cut or 7676 - written < 422:
            cut = True
            edges = []
        else:
            edges = oracle_hscan(g[r], dist, thresh)
        written += 1 + len(edges)
        hrows.append(edges)
        cands += oracle_codes(edges, r)
        for a, b in itertools.pairwise(edges):
            start = (a & NEG) == 0 if white else (a & NEG) != 0
            if start and ((a ^ b) & NEG):
                c0, c1 = a & 0x3FF, b & 0x3FF
                if minw < c1 - c0 < maxw:
                    grid[79 * (r >> 1) + ((((c0 + c1) >> 1) + dist) >> 3)] |= 0x400
        if r < k:
            vrows.append([])
            continue
        if cut or 7676 - written < 422:
            cut = True
            edges = []
        else:
            edges = oracle_vscan(g[r], g[r - k], thresh)
        written += 1 + len(edges)
        vrows.append(edges)
        for e in edges:
            c = (e & 0x3FF) >> 2
            is_start = ((e & NEG) != 0) != white
            if is_start:
                run[c] = r + 1
            elif run[c]:
                w = (r - (run[c] - 1)) * 4
                if minw < w < maxw:
                    grid[79 * ((r - (w >> 3)) >> 1) + (c >> 1)] |= 0x800
                run[c] = 0
    return grid, hrows, vrows, cands[:MAX_CANDIDATES]


def oracle_codes(edges: list[int], r: int) -> list[tuple[int, int, int, int]]:
    n = len(edges)
    out: list[tuple[int, int, int, int]] = []
    if n < 8:
        return out
    col = [e & 0x3FF for e in edges]
    neg = [bool(e & NEG) for e in edges]
    for j in range(n - 1):
        if not (neg[j] and not neg[j + 1] and n >= 7 + j):
            continue
        q = 4 * (col[j + 1] - col[j])
        if j > 0 and col[j] - col[j - 1] < q:
            continue
        widths, pos = [], []
        ok = True
        for kk in range(n - j - 1):
            if kk >= 10:
                ok = False
                break
            w = col[j + kk + 1] - col[j + kk]
            if w > q:
                break
            widths.append(w)
            pos.append(not neg[j + kk + 1])
        if not ok or len(widths) < 7:
            continue
        value = oracle_decode(widths, pos)
        if value >= 0:
            out.append((col[j], r, col[j + len(widths)] - col[j], value))
    return out


def run_kernel(plane: np.ndarray, dist: int, thresh: int, minw: int, maxw: int, white: bool):
    grid = np.zeros(GRID_WORDS, np.uint16)
    hedges = np.zeros((104, MAX_H_EDGES), np.uint16)
    hcount = np.zeros(104, np.int32)
    vedges = np.zeros((104, MAX_V_EDGES), np.uint16)
    vcount = np.zeros(104, np.int32)
    cand = np.zeros((MAX_CANDIDATES, 4), np.int32)
    n = scan_frame(plane, dist, thresh, minw, maxw, white, grid, hedges, hcount, vedges, vcount, cand)
    hrows = [hedges[r, : hcount[r]].tolist() for r in range(104)]
    vrows = [vedges[r, : vcount[r]].tolist() for r in range(104)]
    return grid.tolist(), hrows, vrows, [tuple(c) for c in cand[:n].tolist()]


def blocky(seed: int, levels: int = 4) -> np.ndarray:
    # Random rectangles of random grey: edges of both polarities, every width.
    rng = np.random.default_rng(seed)
    plane = np.full((104, 636), 128, np.uint8)
    for _ in range(60):
        r0, c0 = rng.integers(0, 104), rng.integers(0, 636)
        plane[r0 : r0 + rng.integers(1, 30), c0 : c0 + rng.integers(1, 120)] = (
            rng.integers(0, levels) * 255 // (levels - 1)
        )
    return plane


def barcode_rows(seed: int) -> np.ndarray:
    # Rows of random bars: many barcode candidates, decodable or not.
    rng = np.random.default_rng(seed)
    plane = np.full((104, 636), 200, np.uint8)
    for r0 in range(0, 104, 6):
        col = int(rng.integers(0, 40))
        dark = True
        while col < 636:
            w = int(rng.choice([3, 4, 8, 8, 12, 20, 20, 40]))
            if dark:
                plane[r0 : r0 + 5, col : col + w] = 30
            col += w
            dark = not dark
    return plane


@pytest.mark.parametrize(
    ("seed", "dist", "thresh", "minw", "maxw", "white"),
    [
        (0, 4, 35, 0, 100, False),
        (1, 4, 35, 0, 100, True),
        (2, 1, 1, 0, 250, False),
        (3, 15, 150, 5, 20, False),
        (4, 7, 60, 2, 60, True),
        (5, 2, 10, 0, 100, False),
    ],
)
def test_scan_frame_matches_oracle(seed: int, dist: int, thresh: int, minw: int, maxw: int, white: bool) -> None:
    for plane in (blocky(seed), barcode_rows(seed)):
        assert run_kernel(plane, dist, thresh, minw, maxw, white) == oracle_frame(
            plane, dist, thresh, minw, maxw, white
        )


def test_noise_fills_the_queue() -> None:
    # Pure noise with thresh 1: the queue's 7676 words run out; later records are marker-only (§2.5).
    rng = np.random.default_rng(7)
    plane = rng.integers(0, 256, (104, 636), dtype=np.uint8)
    got = run_kernel(plane, 1, 1, 0, 250, False)
    assert got == oracle_frame(plane, 1, 1, 0, 250, False)
    hrows = got[1]
    assert hrows[-1] == []
    assert hrows[0] != []


@pytest.mark.parametrize("thresh", [1, 35, 150])
def test_row_scans_alone(thresh: int) -> None:
    rng = np.random.default_rng(thresh)
    for _ in range(20):
        row = rng.integers(0, 256, 636, dtype=np.uint8)
        row = np.repeat(row[::8], 8)[:636].copy()  # steps, not noise
        above = rng.integers(0, 256, 636, dtype=np.uint8)
        for dist in (1, 4, 15):
            out = np.zeros(MAX_H_EDGES, np.uint16)
            n = hscan_row(row, dist, thresh, thresh * 3 // 5, out)
            assert out[:n].tolist() == oracle_hscan(row.astype(int).tolist(), dist, thresh)
        out = np.zeros(MAX_V_EDGES, np.uint16)
        n = vscan_row(row, above, thresh, out)
        assert out[:n].tolist() == oracle_vscan(row.astype(int).tolist(), above.astype(int).tolist(), thresh)


def test_decode_matches_oracle() -> None:
    rng = np.random.default_rng(11)
    for _ in range(3000):
        m = int(rng.integers(7, 11))
        widths = rng.choice([3, 5, 8, 9, 14, 20, 31, 60, 250, 260, 300], m).astype(np.int32)
        positive = np.array([(k % 2 == 0) for k in range(m)], np.uint8)
        if rng.random() < 0.2:
            positive[int(rng.integers(0, m))] ^= 1
        got = decode_widths(widths, positive, m)
        assert got == oracle_decode(widths.tolist(), [bool(p) for p in positive])
