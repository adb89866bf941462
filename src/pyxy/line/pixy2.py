"""Pixy2's own line tracking, exact to its firmware: vectors, intersections, barcodes, the primary vector.

``../shared/spec/pixy2-line.md`` gives the facts; :file:`PIXY2_CHOICES.md`
beside this module records what pyxy chose where the spec leaves a choice.

Data flow, one frame (the spec's §0)::

    process(frame)         RGB or grey, any size --resize to 316x208 (INTER_AREA shrinking,
                           INTER_LINEAR growing)--> G[r, c] = green(video[2r, min(c // 2, 315)])
    process_bayer(raw)     uint8[418, 648] sensor window: G[r, c] = raw[4r+1, c] (odd c), raw[4r+2, c] (even c)
    process_green(plane)   uint8[104, 636]
      --scan_frame (numba): hScan/vScan edges, barcode candidates, H/V cells of the 79x52 grid
      --barcodes: cluster, vote, blank the grid around them, track (no distance limit)
      --lines: chains from the bottom row up, 12-point segments, splits, angle breaks
      --nadirs, intersections, cleaning (C1 short, C2 redundant, C3 simplify), short free lines dropped
      --line trackers (index 0..255, wrapping; LEADING -> VALID after 16 clock units of 1.024 ms)
      --primary vector (acquire the lowest long line; follow it; turn at a validated intersection)
      --> LineFeatures: vectors, intersections, barcodes, primary; .payload(request, mask) = the 0x31 reply

Time: every ``process*`` call takes ``t`` in seconds; without it frames are
one camera period (1/61 s, "Min frames per second" 61) after the previous
one, so lines are VALID from their second frame, as on the camera.

Speed (this project's 2-core VM, ``python benchmarks/bench_line_pixy2.py``,
medians after warm-up, one thread): the numba scans and grid take 157 µs for
a 636x104 plane (target 1 ms, 237 µs on a photograph); the whole tracker
takes 0.7-1.0 ms a frame on a Y junction, a line with a barcode and a
curve, well inside the camera's 16.4 ms, so the later stages stay in plain
Python (they handle tens of points). A photograph as a green plane (36
lines, 17 intersections, 5,600 edges) takes 13 ms, mostly the nadirs' axis
scans and the tracker costs, which grow with the lines (24 ms before the
nadirs' node-pair pass was vectorised).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pyxy._validate import check_int, check_real, describe
from pyxy.errors import ParameterError, ParameterTypeError
from pyxy.line import _pixy2_frame as F
from pyxy.line._pixy2_draw import draw_features
from pyxy.line._pixy2_features import MAX_BRANCHES as _MAX_BRANCHES
from pyxy.line._pixy2_features import LineFeatures, PointMap, Primary
from pyxy.line._pixy2_green import BAYER_SHAPE, GREEN_SHAPE, check_plane, green_from_bayer, green_plane
from pyxy.line._pixy2_kernels import (
    GRID_H,
    GRID_W,
    GRID_WORDS,
    MAX_CANDIDATES,
    MAX_H_EDGES,
    MAX_V_EDGES,
    ROWS,
    scan_frame,
)
from pyxy.line._pixy2_params import LineParams
from pyxy.line._pixy2_track import INVALIDATED, REJECT, VALIDATED, Tracker, TrackerState, assign
from pyxy.protocol.pixy2 import Barcode, Branch, Intersection, Vector

__all__ = [
    "BAYER_SHAPE",
    "FRAME_PERIOD",
    "GREEN_SHAPE",
    "GRID_SIZE",
    "LineFeatures",
    "LineParams",
    "LineTracker",
    "PointMap",
    "Primary",
    "TrackerState",
    "draw_features",
    "green_from_bayer",
    "green_plane",
]

#: The line grid: 79 columns, 52 rows; wire coordinates are in these cells.
GRID_SIZE = (GRID_W, GRID_H)
#: The camera's frame period in seconds ("Min frames per second" 61).
FRAME_PERIOD = 1 / 61
_ACQUIRE_LENGTH2 = 225
_TRACK_ANGLE = 324
_F180 = np.float32(180)
_FPI = np.float32(math.pi)


# Flat grid indices in the start scan's order: y = 51 down to 0, x = 0..78 (§3.3).
_SCAN_ORDER = np.array([GRID_W * y + x for y in range(GRID_H - 1, -1, -1) for x in range(GRID_W)], np.int64)


class LineTracker:
    """Pixy2's line-tracking program, frame after frame, with the firmware's state.

    Parameters
    ----------
    params:
        A :class:`LineParams` (the firmware defaults when ``None``).

    Examples
    --------
    >>> import numpy as np
    >>> tracker = LineTracker()
    >>> plane = np.full(GREEN_SHAPE, 200, np.uint8)
    >>> plane[:, 300:320] = 30                      # a dark vertical band
    >>> tracker.process_green(plane).vectors[0].flags  # LEADING on its first frame
    2
    >>> tracker.process_green(plane).vectors[0]
    Vector(x0=38, y0=51, x1=38, y1=0, index=0, flags=0)
    """

    def __init__(self, params: LineParams | None = None) -> None:
        self._grid = np.zeros(GRID_WORDS, np.uint16)
        self.hedges = np.zeros((ROWS, MAX_H_EDGES), np.uint16)
        self.hcount = np.zeros(ROWS, np.int32)
        self.vedges = np.zeros((ROWS, MAX_V_EDGES), np.uint16)
        self.vcount = np.zeros(ROWS, np.int32)
        self._cand = np.zeros((MAX_CANDIDATES, 4), np.int32)
        # Static across program reopens (D13): the primary intersection tracker, LEADING with no branches.
        self._pit = Tracker(Intersection(0, 0, ()), 0, 16, 0, -1)
        self._index = 0
        self._map = PointMap(0)
        self._tail: tuple[int, int] = (0, 0)
        self._head: tuple[int, int] = (0, 0)
        self.frame = -1
        self._us = -1
        self._auto_frames = 0
        self._base_us = 0
        self.params = LineParams() if params is None else params
        self.reopen()

    # --- parameters and commands ---------------------------------------------------------------

    @property
    def params(self) -> LineParams:
        """The parameters; setting them is a reload: every value is re-read and setMode is undone."""
        return self._params

    @params.setter
    def params(self, params: LineParams) -> None:
        if not isinstance(params, LineParams):
            raise ParameterTypeError(f"params must be a pyxy.line.pixy2.LineParams, got {describe(params)}")
        self._params = params
        self._white = params.white_line
        self._delayed = params.delayed_turn
        self._manual = params.manual_vector_select
        self._default_turn = params.default_turn_angle
        self._pit.leading = params.intersection_filtering * 16
        self._pit.trailing = (self._pit.leading + 1) >> 1

    def reopen(self) -> None:
        """What opening the program resets (line_open): trackers, counters, the primary state and requests.

        The primary index, its point map, tail and head and the primary
        intersection tracker survive, as static variables do on the device.
        """
        self._line_trackers: list[Tracker] = []
        self._code_trackers: list[Tracker] = []
        self._line_counter = 0
        self._code_counter = 0
        self._tracking = False
        self._active = False
        self._new_intersection = False
        self._next_turn = 0
        self._new_turn = False
        self._reverse = False
        self._manual_request: int | None = None
        self._lines: list[F.Line] = []
        self._nodes: list[F.Node] = []

    @property
    def mode(self) -> int:
        """The setMode bits in force: 0x01 delayed turn, 0x02 manual vector select, 0x80 white line."""
        return (0x01 if self._delayed else 0) | (0x02 if self._manual else 0) | (0x80 if self._white else 0)

    def set_mode(self, mode: int) -> None:
        """setMode (0x36): set or clear delayed turn (0x01), manual vector select (0x02), white line (0x80).

        The stored parameters do not change; setting :attr:`params` restores them.
        """
        bits = _byte(mode, "mode", 0, 0xFF)
        self._delayed = bool(bits & 0x01)
        self._manual = bool(bits & 0x02)
        self._white = bool(bits & 0x80)

    def set_next_turn(self, angle: int) -> None:
        """setNextTurn (0x3a): the branch nearest ``angle`` degrees (0 straight on, +90 left) at the next turn."""
        self._next_turn = _byte(angle, "angle", -0x8000, 0x7FFF)
        self._new_turn = True

    def set_default_turn(self, angle: int) -> None:
        """setDefaultTurn (0x3c): the turn angle taken after the next turn, until changed."""
        self._default_turn = _byte(angle, "angle", -0x8000, 0x7FFF)

    def set_vector(self, index: int) -> None:
        """setVector (0x38): select this tracker index at the next ACQUIRING frame in manual mode."""
        self._manual_request = _byte(index, "index", 0, 0xFF)

    def reverse_vector(self) -> bool:
        """reverseVector (0x3e): swap the primary's head and tail at the next tracking frame.

        Returns False (the device's error -1) when the primary vector is not active.
        """
        if not self._active:
            return False
        self._reverse = True
        return True

    # --- frames --------------------------------------------------------------------------------

    def process(self, frame: np.ndarray, t: float | None = None) -> LineFeatures:
        """Track lines in an RGB, BGR or grey frame of any size (see :func:`green_plane`)."""
        return self._run(green_plane(frame), t)

    def process_bayer(self, raw: np.ndarray, t: float | None = None) -> LineFeatures:
        """Track lines in a ``uint8[418, 648]`` sensor window (see :func:`green_from_bayer`)."""
        return self._run(green_from_bayer(raw), t)

    def process_green(self, plane: np.ndarray, t: float | None = None) -> LineFeatures:
        """Track lines in a green plane, ``uint8[104, 636]``.

        Parameters
        ----------
        plane:
            The green plane (spec G2).
        t:
            When the frame is processed, in seconds, non-decreasing; default:
            one camera period (1/61 s) after the previous frame.
        """
        return self._run(check_plane(plane, "plane", GREEN_SHAPE), t)

    def _clock(self, t: float | None) -> int:
        # The tracker clock u = floor(us / 1024) mod 65536 (§5.1).
        if t is None:
            if self._us < 0:
                us = self._base_us = self._auto_frames = 0
            else:
                self._auto_frames += 1
                us = self._base_us + (self._auto_frames * 1_000_000) // 61
        else:
            t = check_real(t, "t (seconds)", minimum=0)
            us = math.floor(t * 1e6)
            if us < self._us:
                raise ParameterError(f"t must not go back in time: {t} s after a frame at {self._us / 1e6} s")
            self._base_us, self._auto_frames = us, 0
        self._us = us
        return (us // 1024) & 0xFFFF

    def _run(self, green: np.ndarray, t: float | None) -> LineFeatures:
        u = self._clock(t)
        self.frame += 1
        p = self._params
        ncand = scan_frame(
            green,
            p.edge_distance,
            p.edge_threshold,
            p.min_line_width,
            p.max_line_width,
            self._white,
            self._grid,
            self.hedges,
            self.hcount,
            self.vedges,
            self.vcount,
            self._cand,
        )
        g2 = self._grid[: GRID_W * GRID_H]
        starts = _SCAN_ORDER[(g2[_SCAN_ORDER] & F.LINE_BITS) != 0].tolist()
        grid = self._grid.tolist()
        codes = F.cluster_codes(self._cand, int(ncand), p.edge_distance)
        if codes:
            F.blank_codes(grid, codes)
        self._track_codes(codes, u)
        lines, nodes, counter = F.extract_lines(grid, starts)
        d, length = p.max_merge_distance, p.min_line_length
        nadirs = F.find_nadirs(grid, nodes, d)
        F.reduce_nadirs(grid, nadirs, d)
        inters, _ = F.form_intersections(grid, nadirs, lines, counter)
        F.clean(inters, lines, length)
        F.remove_min_lines(lines, length)
        self._lines, self._nodes = lines, inters
        self._track_lines(lines, u)
        self._primary_step(lines, inters, u)
        return self._features()

    # --- tracking ------------------------------------------------------------------------------

    def _track_codes(self, codes: list[F.Code], u: int) -> None:
        def cost(tr: Tracker, code: F.Code) -> int:
            if tr.obj.code != code.code:
                return REJECT
            (ax, ay), (bx, by) = tr.obj.center, code.center
            return int((ax - bx) ** 2 + (ay - by) ** 2)

        owner = assign(self._code_trackers, codes, cost)
        self._code_trackers = [tr for tr in self._code_trackers if not tr.update(u) & INVALIDATED]
        leading = self._params.barcode_filtering * 16
        for k, code in enumerate(codes):
            if k not in owner:
                self._code_trackers.append(Tracker(code, self._code_counter, leading, u, self.frame))
                self._code_counter = (self._code_counter + 1) & 0xFF

    def _priority(self, tr: Tracker) -> bool:
        if self._active and tr.index == self._index:
            return True
        return self._pit.state != TrackerState.INVALID and any(b.index == tr.index for b in self._pit.obj.branches)

    def _track_lines(self, lines: list[F.Line], u: int) -> None:
        limit = self._params.max_line_compare
        priority = {id(tr): self._priority(tr) for tr in self._line_trackers}

        def cost(tr: Tracker, line: F.Line) -> int:
            (t0, t1), s0, s1 = tr.obj, line.p0, line.p1
            da = min(F.dist2(t0, s0), F.dist2(t0, s1))
            db = min(F.dist2(t1, s0), F.dist2(t1, s1))
            c = da + db
            if c > limit:
                c = REJECT
            else:
                uu = (t1[0] - t0[0], t1[1] - t0[1])
                vv = (s1[0] - s0[0], s1[1] - s0[1])
                if F.tan_diff(uu, vv, undirected=True) > _TRACK_ANGLE:
                    c = REJECT
            if not priority[id(tr)]:
                c = (c << 12) & 0xFFFFFFFF  # D1: a rejection becomes a usable 0xFFFFF000
            return c

        objects = [(ln.p0, ln.p1) for ln in lines]
        owner = assign(self._line_trackers, lines, cost)
        for tr in self._line_trackers:
            if tr.slot is not None:
                tr.slot = (tr.slot[0], (tr.slot[1].p0, tr.slot[1].p1))
        self._line_trackers = [tr for tr in self._line_trackers if not tr.update(u) & INVALIDATED]
        leading = self._params.line_filtering * 16
        for k, line in enumerate(lines):
            matched = owner.get(k)
            if matched is None:
                matched = Tracker(objects[k], self._line_counter, leading, u, self.frame)
                self._line_counter = (self._line_counter + 1) & 0xFF
                self._line_trackers.append(matched)
            line.tracker = matched

    def _find(self, index: int) -> Tracker | None:
        for tr in self._line_trackers:
            if tr.index == index:
                return tr
        return None

    def _update_point(self, tr: Tracker) -> None:
        # §5.7; D7: a tracker created this frame has no back-pointer on the device: active is false.
        self._active = tr.present and tr.created != self.frame
        p0, p1 = tr.obj
        m = self._map
        if abs(p1[0] - p0[0]) > abs(p1[1] - p0[1]):
            if m & PointMap.RIGHT:
                m = PointMap.RIGHT
                tail, head = (p0, p1) if p0[0] > p1[0] else (p1, p0)
            else:
                m = PointMap.LEFT
                tail, head = (p0, p1) if p0[0] < p1[0] else (p1, p0)
            if tail[1] > head[1]:
                m |= PointMap.DOWN
        else:
            if m & PointMap.DOWN:
                m = PointMap.DOWN
                tail, head = (p0, p1) if p0[1] > p1[1] else (p1, p0)
            else:
                m = PointMap.UP
                tail, head = (p0, p1) if p0[1] < p1[1] else (p1, p0)
            if tail[0] > head[0]:
                m |= PointMap.RIGHT
        self._map, self._tail, self._head = m, tail, head

    def _select(self, index: int) -> None:
        tr = self._find(index)
        if tr is None:
            return
        self._map = PointMap.DOWN
        self._index = index
        self._pit.state = TrackerState.INVALID
        self._tracking = True
        self._update_point(tr)

    def _acquire(self) -> None:
        if self._manual:
            if self._manual_request is not None:
                request, self._manual_request = self._manual_request, None
                self._select(request)
            return
        marked: set[int] = set()
        while True:
            best = None
            ymax = 0
            for tr in self._line_trackers:
                if not tr.present or id(tr) in marked:
                    continue
                p0, p1 = tr.obj
                if p0[1] > ymax:
                    best, ymax = tr, p0[1]
                elif p1[1] > ymax:
                    best, ymax = tr, p1[1]
            if best is None:
                return
            if F.dist2(*best.obj) >= _ACQUIRE_LENGTH2:
                self._select(best.index)
                return
            marked.add(id(best))

    def _primary_step(self, lines: list[F.Line], nodes: list[F.Node], u: int) -> None:
        if not self._tracking:
            self._acquire()
            return
        tr = self._find(self._index)
        if tr is None:
            self._tracking = False
            return
        if self._reverse:
            self._reverse = False
            m = self._map
            if m & PointMap.UP:
                m = (m & ~PointMap.UP) | PointMap.DOWN
            elif m & PointMap.DOWN:
                m = (m & ~PointMap.DOWN) | PointMap.UP
            if m & PointMap.RIGHT:
                m = (m & ~PointMap.RIGHT) | PointMap.LEFT
            elif m & PointMap.LEFT:
                m = (m & ~PointMap.LEFT) | PointMap.RIGHT
            self._map = PointMap(m)
        self._update_point(tr)
        line = next((ln for ln in lines if ln.tracker is not None and ln.tracker.index == self._index), None)
        if line is None:
            return  # the tracker is TRAILING: the primary intersection is not updated
        candidate = line.end0 if line.p0 == self._head else line.end1
        pit = self._pit
        pit.slot = None
        band = self._params.min_line_length * 1.4
        if (
            candidate is not None
            and band < candidate.pos[1] < GRID_H - band
            and (pit.state == TrackerState.INVALID or len(candidate.lines) == len(pit.obj.branches))
        ):
            pit.slot = (0, _format(candidate))
        raised = pit.update(u)
        if raised & VALIDATED:
            self._new_intersection = True
            if not self._delayed:
                self._turn()
            else:
                self._new_turn = False
        elif self._new_turn and self._delayed and pit.state != TrackerState.INVALID:
            self._turn()
        if raised & INVALIDATED:
            self._new_intersection = False

    def _turn(self) -> None:
        branches = self._pit.obj.branches
        if not branches:
            return  # D9: the device's choice is undefined; pyxy does not turn
        target = self._next_turn
        best = min(branches, key=lambda b: abs(b.angle - target))  # min keeps the first of ties
        tr = self._find(best.index)
        if tr is None:
            return  # D9: the branch's tracker is gone; pyxy does not turn
        pos = (self._pit.obj.x, self._pit.obj.y)
        p0, p1 = tr.obj
        tail, head = (p0, p1) if p0 == pos else (p1, p0)
        if abs(p1[0] - p0[0]) > abs(p1[1] - p0[1]):
            m = PointMap.LEFT if tail[0] < head[0] else PointMap.RIGHT
        else:
            m = PointMap.UP if tail[1] < head[1] else PointMap.DOWN
        self._index = best.index
        self._map, self._tail, self._head = m, tail, head
        self._active = True
        self._pit.state = TrackerState.INVALID
        self._next_turn = self._default_turn
        self._new_turn = False

    # --- results -------------------------------------------------------------------------------

    def _features(self) -> LineFeatures:
        vectors = tuple(
            Vector(tr.obj[0][0], tr.obj[0][1], tr.obj[1][0], tr.obj[1][1], tr.index, int(tr.state))
            for tr in self._line_trackers
        )
        inters = tuple(_format(node) for node in self._nodes)
        codes = tuple(
            Barcode(tr.obj.center[0] // 8, tr.obj.center[1] // 2, int(tr.state), tr.obj.code)
            for tr in self._code_trackers
        )
        pending = None
        for tr in self._code_trackers:
            if tr.events & VALIDATED and not tr.reported & VALIDATED:
                pending = Barcode(tr.obj.center[0] // 8, tr.obj.center[1] // 2, 0, tr.obj.code)
                break
        vector = None
        if self._tracking and self._active:
            flags = 0x04 if self._nodes else 0
            vector = Vector(*self._tail, *self._head, self._index, flags)
        pit = self._pit
        primary = Primary(
            tracking=self._tracking,
            active=self._active,
            index=self._index,
            vector=vector,
            intersection=pit.obj if pit.obj.branches else None,
            new_intersection=self._new_intersection,
            point_map=PointMap(self._map),
        )
        return LineFeatures(self, self.frame, vectors, inters, codes, primary, pending)


def _format(node: F.Node) -> Intersection:
    # §5.10: up to 6 lines with a tracker, (index, angle) sorted by angle (a stable sort, D11).
    x, y = node.pos
    entries: list[tuple[int, int]] = []
    for line in node.lines:
        if line.tracker is None:
            continue
        if len(entries) == _MAX_BRANCHES:
            break
        q = line.p1 if line.p0 == node.pos else line.p0
        angle = np.arctan2(np.float32(-(q[0] - x)), np.float32(y - q[1]))
        degrees = int(np.float32(angle * _F180) / _FPI)
        entries.append((line.tracker.index, degrees))
    entries.sort(key=lambda e: e[1])
    return Intersection(x, y, tuple(Branch(i, a) for i, a in entries))


def _byte(value: Any, name: str, low: int, high: int) -> int:
    return check_int(value, name, minimum=low, maximum=high)
