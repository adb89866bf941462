"""One frame of Pixy2's line program after the scans: barcodes, lines, nadirs, intersections, cleaning.

Data flow (``../shared/spec/pixy2-line.md`` §3.3-§4.5, §6.2-§6.3)::

    barcode candidates --cluster_codes, vote_codes--> accepted codes (G-unit outlines)
                       --blank_codes--> the grid around each code zeroed
    grid (flat list of 79*52+8 words) --extract_lines--> lines (label 1..127) and the node list,
                                         cells labelled and VISITED in place
    nodes --find_nadirs--> nadirs --reduce_nadirs--> merged nadirs
          --form_intersections--> intersections, lines broken and extended to them
          --clean--> C1 short, C2 redundant, C3 simplify, until nothing changes; short free lines dropped

Everything here works on tens of points and stays in Python: with the
scans, a frame of the worked examples takes 0.7-1.0 ms in all
(benchmarks/bench_line_pixy2.py).
Integer steps are C integer steps; the segment error is float32, one rounding
per operation, as the spec says.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pyxy.line._pixy2_kernels import GRID_H, GRID_W

__all__ = [
    "Code",
    "Line",
    "Nadir",
    "Node",
    "blank_codes",
    "clean",
    "cluster_codes",
    "extract_lines",
    "find_nadirs",
    "form_intersections",
    "remove_min_lines",
    "tan_diff",
]

Point = tuple[int, int]
VISITED = 0x8000
LINE_BITS = 0x0C00
LABEL = 0x03FF
MAX_LABEL = 128
MAX_SEGMENTS = 255
SEGMENT_POINTS = 12
MAX_ERROR = np.float32(0.9)
SEGMENT_ANGLE = 999  # (uint32)(tan(pi/4) * 1000), D12
EQUIVALENT_ANGLE = 324  # tan 18 degrees * 1000
MAX_NADIR_POINTS = 8
MAX_LINES = 8
_UP, _LEFT, _RIGHT = 0, 1, 2


def tan_diff(u: Point, v: Point, *, undirected: bool = False) -> int:
    """``|trunc(cross * 1000 / dot)|`` of two vectors (§3.5); 1000000 when dot <= 0 (dot == 0 if undirected)."""
    dot = u[0] * v[0] + u[1] * v[1]
    if dot == 0 or (dot < 0 and not undirected):
        return 1000000
    cross = u[1] * v[0] - v[1] * u[0]
    return abs(cross * 1000) // abs(dot)


def dist2(a: Point, b: Point) -> int:
    return (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2


class Line:
    """A line of this frame: its ends, its label, the intersections at each end, its tracker."""

    __slots__ = ("alive", "end0", "end1", "label", "p0", "p1", "tracker")

    def __init__(self, p0: Point, p1: Point, label: int) -> None:
        self.p0 = p0
        self.p1 = p1
        self.label = label
        self.end0: Node | None = None
        self.end1: Node | None = None
        self.alive = True
        self.tracker: Any = None  # the line's _Tracker once line tracking has run

    @property
    def free(self) -> bool:
        return self.end0 is None or self.end1 is None

    @property
    def length2(self) -> int:
        return dist2(self.p0, self.p1)

    def __repr__(self) -> str:
        return f"Line({self.p0}, {self.p1}, label={self.label})"


class Node:
    """An intersection of this frame: a position and up to 8 lines."""

    __slots__ = ("alive", "lines", "pos")

    def __init__(self, pos: Point) -> None:
        self.pos = pos
        self.lines: list[Line] = []
        self.alive = True

    def attach(self, line: Line, end: int) -> None:
        if len(self.lines) >= MAX_LINES or line in self.lines:
            return
        self.lines.append(line)
        if end == 0:
            line.end0 = self
        else:
            line.end1 = self

    def __repr__(self) -> str:
        return f"Node({self.pos}, {[ln.label for ln in self.lines]})"


class Nadir:
    """Where line ends meet (§4.1-4.2): up to 8 points, the squared distance of the first pair, the average."""

    __slots__ = ("avg", "d", "points")

    def __init__(self, points: list[Point], d: int, avg: Point) -> None:
        self.points, self.d, self.avg = points, d, avg

    def __repr__(self) -> str:
        return f"Nadir({self.points}, d={self.d}, avg={self.avg})"


# --- barcodes (§6.2, §6.3) --------------------------------------------------------------------


class Code:
    """An accepted barcode: its code and its outline in G units (x, y, w, h)."""

    __slots__ = ("code", "h", "w", "x", "y")

    def __init__(self, code: int, x: int, y: int, w: int, h: int) -> None:
        self.code, self.x, self.y, self.w, self.h = code, x, y, w, h

    @property
    def center(self) -> Point:
        return (self.x + self.w // 2, self.y + self.h // 2)

    def __repr__(self) -> str:
        return f"Code({self.code}, x={self.x}, y={self.y}, w={self.w}, h={self.h})"


def cluster_codes(cand: np.ndarray, count: int, dist: int) -> list[Code]:
    """Cluster and vote barcode candidates (rows of x, y, width, code), in detection order (§6.2)."""
    clusters: list[list[Any]] = []  # [first, last, values, w_avg, m]
    for i in range(count):
        x, y, w, value = (int(v) for v in cand[i])
        chosen = None
        for cl in clusters:
            lx, ly = cl[1]
            if (x - lx) ** 2 + (4 * (y - ly)) ** 2 < 225:
                chosen = cl
                break
        if chosen is None:
            if len(clusters) == 8:
                continue
            chosen = [(x, y), (x, y), [], 0, 0]
            clusters.append(chosen)
        if chosen[4] < 32:
            chosen[2].append(value)
            chosen[4] += 1
        m = chosen[4]
        chosen[3] = (chosen[3] * (m - 1) + w) // m
        chosen[1] = (x, y)
    codes: list[Code] = []
    for first, last, values, w_avg, m in clusters:
        if len(codes) == 8:
            break
        if m <= 1:
            continue
        tally: dict[int, int] = {}
        for value in values:
            if value in tally:
                tally[value] += 1
            elif len(tally) < 8:
                tally[value] = 1
        winner, votes = max(tally.items(), key=lambda kv: kv[1])  # max keeps the first of equal votes
        if votes <= 1 or votes * 256 // m < 128:
            continue
        codes.append(Code(winner, first[0] + dist, first[1], w_avg + 1, last[1] - first[1] + 1))
    return codes


def blank_codes(grid: list[int], codes: list[Code]) -> None:
    """Zero the grid around each accepted code, four code heights upward (§6.3)."""
    for c in codes:
        hm = max(8, int(np.float32(0.1) * np.float32(c.w)))
        vm = max(2, int(0.25 * c.h))
        left = max(0, int((c.x - hm) / 8))
        right = min(GRID_W - 1, int((c.x + c.w + hm) / 8))
        top = max(0, int((c.y - vm) / 2))
        bottom = min(GRID_H - 1, int((c.y + c.h + vm) / 2))
        for gy in range(max(0, top - 4 * (bottom - top)), bottom + 1):
            base = GRID_W * gy
            for gx in range(left, right + 1):
                grid[base + gx] = 0


# --- line extraction (§3.3-3.7) ----------------------------------------------------------------


class _Extractor:
    def __init__(self, grid: list[int]) -> None:
        self.grid = grid
        self.c = 1
        self.segments = 0
        self.lines: list[Line] = []
        self.nodes: list[Point] = []
        self.anchor: Point = (0, 0)

    def eligible(self, x: int, y: int) -> bool:
        if not (0 <= x < GRID_W and 0 <= y < GRID_H):
            return False
        cell = self.grid[GRID_W * y + x]
        return bool(cell & LINE_BITS) and not cell & VISITED

    def probe(self, x: int, y: int, mode: int) -> Point | None:
        if mode == _UP:
            if y == 0:
                return None
            options: tuple[Point, ...] = ((x, y - 1), (x - 1, y - 1), (x + 1, y - 1))
        elif mode == _LEFT:
            options = ((x - 1, y), (x - 1, y - 1), (x - 1, y + 1))
        else:
            options = ((x + 1, y), (x + 1, y - 1), (x + 1, y + 1))
        for p in options:
            if self.eligible(*p):
                return p
        return None

    def emit(self, a: Point, b: Point) -> None:
        if self.c >= MAX_LABEL:
            return
        self.lines.append(Line(a, b, self.c))
        self.nodes += (a, b)
        self.c += 1

    def label(self, points: list[Point]) -> None:
        if self.c >= MAX_LABEL:
            return
        g = self.grid
        c = self.c
        (x0, y0), (x1, y1) = points[0], points[-1]
        vertical = abs(y1 - y0) > abs(x1 - x0)
        for x, y in points[:-1]:
            i = GRID_W * y + x
            g[i] = (g[i] & ~LABEL) | c
            for off in (-2, -1, 1, 2):
                sx, sy = (x + off, y) if vertical else (x, y + off)
                if 0 <= sx < GRID_W and 0 <= sy < GRID_H:
                    g[GRID_W * sy + sx] |= VISITED
        x, y = points[-1]
        i = GRID_W * y + x
        g[i] = (g[i] & ~LABEL) | c

    def close(self, buf: list[Point]) -> list[tuple[Point, Point]]:
        n = len(buf)
        if n == 0 or self.segments >= MAX_SEGMENTS or self.c >= MAX_LABEL - 1:
            return []
        p0, pl = buf[0], buf[-1]
        split = -1
        if n > 5:
            dx, dy = pl[0] - p0[0], pl[1] - p0[1]
            if abs(dy) > abs(dx):
                a, b, da, db = 0, 1, dx, dy  # x as a function of y
            else:
                a, b, da, db = 1, 0, dy, dx
            slope = np.float32(da) / np.float32(db) if db != 0 else np.float32(0)
            total = np.float32(0)
            worst = np.float32(-1)
            for i in range(1, n):
                e = np.float32(buf[i][a]) - (np.float32(p0[a]) + np.float32(buf[i][b] - p0[b]) * slope)
                total = np.float32(total + e)
                if abs(e) > worst:
                    worst, split = abs(e), i
            error = np.float32(abs(total) / np.float32(n - 1))
            if error < MAX_ERROR or split + 1 >= n:
                split = -1
        if split < 0:
            self.label(buf)
            self.segments += 1
            return [(p0, pl)]
        self.label(buf[: split + 1])
        self.emit(self.anchor, buf[split + 1])
        self.anchor = buf[split + 1]
        self.label(buf[split + 1 :])
        self.segments += 2
        return [(p0, buf[split]), (buf[split], pl)]

    def angle_test(self, prev: tuple[Point, Point], seg: tuple[Point, Point], buf: list[Point]) -> None:
        u = (prev[1][0] - prev[0][0], prev[1][1] - prev[0][1])
        v = (seg[1][0] - seg[0][0], seg[1][1] - seg[0][1])
        if tan_diff(u, v) > SEGMENT_ANGLE:
            self.emit(self.anchor, prev[1])
            if self.c < MAX_LABEL:
                self.label(buf)
            self.anchor = buf[0]

    def chain(self, x: int, y: int) -> None:
        g = self.grid
        g[GRID_W * y + x] |= VISITED
        buf = [(x, y)]
        self.anchor = (x, y)
        mode = _UP
        prev: tuple[Point, Point] | None = None
        while True:
            nxt = self.probe(x, y, mode)
            if nxt is None:
                if mode == _UP:
                    nxt = self.probe(x, y, _LEFT)
                    if nxt is not None:
                        mode = _LEFT
                    else:
                        nxt = self.probe(x, y, _RIGHT)
                        if nxt is not None:
                            mode = _RIGHT
                else:
                    nxt = self.probe(x, y, _UP)
                    if nxt is not None:
                        mode = _UP
            if nxt is None:
                break
            x, y = nxt
            g[GRID_W * y + x] |= VISITED
            buf.append(nxt)
            if len(buf) == SEGMENT_POINTS:
                segs = self.close(buf)
                if segs:
                    if prev is not None:
                        self.angle_test(prev, segs[0], buf)
                    prev = segs[-1]
                buf = []
        if prev is not None or len(buf) > 2:
            segs = self.close(buf)
            if segs:
                prev = segs[-1]
        if prev is not None and self.c < MAX_LABEL:
            self.emit(self.anchor, prev[1])


def extract_lines(grid: list[int], starts: list[int]) -> tuple[list[Line], list[Point], int]:
    """Follow chains from the start cells (flat indices in scan order), labelling the grid (§3.3).

    ``starts`` holds the cells that may start a chain, bottom row first and
    left to right; a cell is taken when it still has a line bit and is not
    VISITED. Returns the lines in emission order, the node list and the
    label counter.
    """
    ex = _Extractor(grid)
    for i in starts:
        cell = grid[i]
        if cell & LINE_BITS and not cell & VISITED:
            ex.chain(i % GRID_W, i // GRID_W)
    return ex.lines, ex.nodes, ex.c


# --- nadirs and intersections (§4.1-4.3) ------------------------------------------------------


def _label(grid: list[int], p: Point) -> int:
    return grid[GRID_W * p[1] + p[0]] & LABEL


def find_nadirs(grid: list[int], nodes: list[Point], d: int) -> list[Nadir]:
    """Nadir candidates (§4.1), in creation order."""
    nadirs: list[Nadir] = []
    by_pair: dict[tuple[int, int], Nadir] = {}

    def add(p: Point, q: Point) -> None:
        lp, lq = _label(grid, p), _label(grid, q)
        if lp == lq:
            return
        if lp > lq:
            p, q, lp, lq = q, p, lq, lp
        dd = dist2(p, q)
        old = by_pair.get((lp, lq))
        if old is not None:
            if dd < old.d:
                old.points = [p, q]
                old.d = dd
                old.avg = ((p[0] + q[0]) >> 1, (p[1] + q[1]) >> 1)
            return
        nadir = Nadir([p, q], dd, ((p[0] + q[0]) >> 1, (p[1] + q[1]) >> 1))
        by_pair[(lp, lq)] = nadir
        nadirs.append(nadir)

    if nodes:
        # The pair pass, vectorised: pairs i < j in row-major order, as the nested loops take them.
        xy = np.array(nodes, np.int64)
        labels = np.array([_label(grid, p) for p in nodes], np.int64)
        near = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2) <= d * d
        near &= labels[:, None] != labels[None, :]
        for i, j in zip(*np.nonzero(np.triu(near, 1)), strict=True):
            add(nodes[i], nodes[j])
    for p in nodes:
        x, y = p
        l0 = _label(grid, p)
        cells = [(x, yy) for yy in range(y - 1, max(0, y - d) - 1, -1)]
        cells += [(x, yy) for yy in range(y + 1, min(GRID_H - 1, y + d - 1) + 1)]
        cells += [(xx, y) for xx in range(x - 1, max(0, x - d) - 1, -1)]
        cells += [(xx, y) for xx in range(x + 1, min(GRID_W - 1, x + d - 1) + 1)]
        for q in cells:
            lq = _label(grid, q)
            if lq and lq != l0:
                add(p, q)
    return nadirs


def reduce_nadirs(grid: list[int], nadirs: list[Nadir], d: int) -> None:
    """Merge nadirs closer than ``(d*d*12) >> 3`` (squared), pass after pass (§4.2), in place."""
    limit = (d * d * 12) >> 3
    merged = True
    while merged:
        merged = False
        i = 0
        while i < len(nadirs):
            ni = nadirs[i]
            j = i + 1
            while j < len(nadirs):
                nj = nadirs[j]
                if dist2(ni.avg, nj.avg) < limit:
                    _merge(grid, ni, nj)
                    del nadirs[j]
                    merged = True
                else:
                    j += 1
            i += 1


def _merge(grid: list[int], into: Nadir, other: Nadir) -> None:
    pts = into.points
    for p in other.points:
        if len(pts) >= MAX_NADIR_POINTS:
            return
        lp = _label(grid, p)
        if all(_label(grid, q) != lp for q in pts):
            pts.append(p)
    n = len(pts)
    sx = sum(p[0] for p in pts)
    sy = sum(p[1] for p in pts)
    into.avg = ((sx + n // 2) // n, (sy + n // 2) // n)


def _sign(v: int) -> int:
    return -1 if v < 0 else 1


def form_intersections(grid: list[int], nadirs: list[Nadir], lines: list[Line], counter: int) -> tuple[list[Node], int]:
    """Turn nadirs into intersections, breaking or extending lines (§4.3); returns them and the label counter."""
    by_label = {ln.label: ln for ln in lines}
    nodes: list[Node] = []
    for k, nadir in enumerate(nadirs):
        node = Node(nadir.avg)
        for p in nadir.points:
            if len(node.lines) >= MAX_LINES:
                break
            lab = _label(grid, p)
            if lab == 0 or lab not in by_label:
                continue
            line = by_label[lab]
            if p == line.p0:
                line.p0 = node.pos
                if line.end0 is not None:
                    _discard(line.end0.lines, line)
                node.attach(line, 0)
            elif p == line.p1:
                line.p1 = node.pos
                if line.end1 is not None:
                    _discard(line.end1.lines, line)
                node.attach(line, 1)
            else:
                if counter >= MAX_LABEL or len(node.lines) > 6 or line.p0 == line.p1:
                    continue
                new = Line(node.pos, line.p1, counter)
                lines.append(new)
                by_label[counter] = new
                line.p1 = node.pos
                node.attach(line, 1)
                counter += 1
                node.attach(new, 0)
                for other in nodes:
                    if other.pos == new.p1:
                        for n, entry in enumerate(other.lines):
                            if entry.label == lab:
                                other.lines[n] = new
                                new.end1 = other
                vx, vy = line.p0[0] - new.p1[0], line.p0[1] - new.p1[1]
                axis = 0 if abs(vx) > abs(vy) else 1
                far = _sign(new.p1[axis] - node.pos[axis])
                for later in nadirs[k + 1 :]:
                    for q in later.points:
                        i = GRID_W * q[1] + q[0]
                        if grid[i] & LABEL == lab and _sign(q[axis] - node.pos[axis]) == far:
                            grid[i] = (grid[i] & ~LABEL) | new.label
        nodes.append(node)
    return nodes, counter


def _discard(items: list[Line], line: Line) -> None:
    if line in items:
        items.remove(line)


# --- cleaning (§4.4, §4.5) ---------------------------------------------------------------------


def _delete(lines: list[Line], line: Line) -> None:
    if not line.alive:
        return
    for node in (line.end0, line.end1):
        if node is not None:
            _discard(node.lines, line)
    line.alive = False
    lines.remove(line)


def _remove_short(node: Node, lines: list[Line], min2: int) -> bool:
    changed = False
    while node.lines:
        shortest = min(node.lines, key=lambda ln: ln.length2)  # min keeps the first of ties
        if shortest.length2 < min2 and shortest.free:
            _delete(lines, shortest)
            _discard(node.lines, shortest)
            changed = True
        else:
            break
    return changed


def _far(line: Line, pos: Point) -> Point:
    return line.p1 if line.p0 == pos else line.p0


def _remove_redundant(node: Node, lines: list[Line]) -> bool:
    changed = False
    ls = node.lines
    pos = node.pos

    def drop(line: Line) -> None:
        _delete(lines, line)
        _discard(ls, line)

    i = 0
    while i < len(ls):
        j = i + 1
        while j < len(ls):
            a, b = ls[i], ls[j]
            if (a.p0 == b.p0 and a.p1 == b.p1) or (a.p0 == b.p1 and a.p1 == b.p0):
                drop(b)
                changed = True
                continue
            fa, fb = _far(a, pos), _far(b, pos)
            u = (fa[0] - pos[0], fa[1] - pos[1])
            v = (fb[0] - pos[0], fb[1] - pos[1])
            if tan_diff(u, v) <= EQUIVALENT_ANGLE:
                if a.length2 > b.length2:
                    if b.free:
                        drop(b)
                        changed = True
                        continue
                    if a.free:
                        drop(a)
                        changed = True
                        j = i + 1
                        continue
                else:
                    if a.free:
                        drop(a)
                        changed = True
                        j = i + 1
                        continue
                    if b.free:
                        drop(b)
                        changed = True
                        continue
            j += 1
        i += 1
    return changed


def _simplify(nodes: list[Node], lines: list[Line], min_len: int) -> bool:
    changed = False
    for node in list(nodes):
        count = len(node.lines)
        x, y = node.pos
        if count == 0:
            nodes.remove(node)
            changed = True
        elif count == 1:
            line = node.lines[0]
            if line.end0 is node:
                line.end0 = None
            if line.end1 is node:
                line.end1 = None
            nodes.remove(node)
            changed = True
        elif count == 2 and min_len < x < GRID_W - min_len and min_len < y < GRID_H - min_len:
            nodes.remove(node)
            changed = True
            a, b = node.lines
            e = 0 if a.end0 is node else 1
            near_b = 0 if b.end0 is node else 1
            a_other = a.end1 if e == 0 else a.end0
            b_far_node = b.end1 if near_b == 0 else b.end0
            b_far_point = b.p1 if near_b == 0 else b.p0
            if a_other is not None and a_other is b_far_node:
                if e == 0:
                    a.end0 = None
                else:
                    a.end1 = None
                # D5: B leaves its far intersection and the line list only.
                _discard(b_far_node.lines, b)
                b.alive = False
                lines.remove(b)
            else:
                if e == 0:
                    a.p0, a.end0 = b_far_point, b_far_node
                else:
                    a.p1, a.end1 = b_far_point, b_far_node
                for other in nodes:
                    other.lines = [a if ln is b else ln for ln in other.lines]
                b.alive = False
                lines.remove(b)
    return changed


def clean(nodes: list[Node], lines: list[Line], min_len: int) -> None:
    """Rounds of C1 short lines, C2 redundant lines, C3 simplify until a round changes nothing (§4.4)."""
    min2 = min_len * min_len
    while True:
        changed = False
        for node in nodes:
            changed |= _remove_short(node, lines, min2)
        for node in nodes:
            changed |= _remove_redundant(node, lines)
        changed |= _simplify(nodes, lines, min_len)
        if not changed:
            return


def remove_min_lines(lines: list[Line], min_len: int) -> None:
    """Drop every line shorter than ``min_len`` with no intersection at either end (§4.5)."""
    min2 = min_len * min_len
    for line in list(lines):
        if line.length2 < min2 and line.end0 is None and line.end1 is None:
            line.alive = False
            lines.remove(line)
