"""The tracks: 25 mm tape laid on a white floor, as pieces the camera renders and a centre line to measure against.

Data flow::

    track(name) --> Track: pieces (straight strips and arcs of tape, float64[K, 8])
                           centre (dense polyline with arc length, for offsets)
                           length (start line at s = 0 to finish line at s = length)
    Track.pieces --pyxy.line.camera.render--> what the camera sees
    robot position --Track.locate--> (progress along the course, offset from the centre line)

The three tracks of the paper's section 4, "a straight line, smooth turn and
also ... a sharp turn":

- ``"straight"``: 1.5 m straight.
- ``"smooth"``: 0.4 m straight, a 90-degree left arc of 0.5 m radius, 0.6 m straight (1.79 m).
- ``"sharp"``: 0.6 m straight, a 90-degree right corner (two strips of tape
  overlapping in a square corner), 0.6 m straight (1.2 m).

A fourth track is not the paper's: ``"y-junction"``, 0.55 m straight, then
a fork into two straights 20 degrees either side (0.65 m each); the course
(its centre line and its finish) takes the left one. Beside the stem, 8 cm
to the right of the line, lies a Pixy2 barcode of code :data:`Y_BARCODE`
(0), its bars along the line: Pixy2's Zumo line-following example turns
left (setNextTurn 90) when it reads code 0 and right (-90) for code 5.

Each track starts 0.3 m before the start line, so the camera sees tape at
the start, and runs on 0.5 m past the finish line, so the robot has line to
follow until its centre crosses the finish. The robot starts on the start
line, centred on the tape and heading along it.

A piece row is ``[kind, a, b, c, d, e, f, half_width]``: a strip (kind 0)
from (a, b) to (c, d) with square ends; an arc (kind 1) about (a, b) of
radius c from angle d to e (radians, counter-clockwise), f unused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from pyxy._validate import describe
from pyxy.errors import ParameterError, ParameterTypeError

__all__ = ["ALL_TRACKS", "LINE_WIDTH", "TRACKS", "Y_BARCODE", "Track", "TrackName", "track"]

TrackName = Literal["straight", "smooth", "sharp", "y-junction"]

#: The paper's tape: 25 mm wide (section 3).
LINE_WIDTH = 0.025
#: The paper's three tracks, in the order the report lists them.
TRACKS: tuple[TrackName, ...] = ("straight", "smooth", "sharp")
#: The paper's tracks and the Y junction (for Pixy2's line program, :mod:`pyxy.line.pixy2`).
ALL_TRACKS: tuple[TrackName, ...] = (*TRACKS, "y-junction")

_LEAD_IN = 0.3
_RUN_OUT = 0.5
_STRIP = 0.0
_ARC = 1.0


@dataclass(frozen=True, eq=False)
class Track:
    """One course: the tape's pieces, its centre line and the start and finish.

    Attributes
    ----------
    name:
        ``"straight"``, ``"smooth"`` or ``"sharp"``.
    pieces:
        ``float64[K, 8]`` tape pieces in world metres (see the module docstring).
    centre:
        ``float64[N, 3]``: x, y and arc length s of the centre line, every
        millimetre, from the lead-in (s < 0) to the end of the run-out.
    length:
        Arc length from the start line (s = 0) to the finish line, metres.
    start:
        The robot's start pose (x, y, heading in radians).
    finish:
        The finish line's centre point and the course's heading there.
    """

    name: str
    pieces: np.ndarray
    centre: np.ndarray
    length: float
    start: tuple[float, float, float]
    finish: tuple[float, float, float]

    def locate(self, x: float, y: float, near_s: float, window: float = 0.25) -> tuple[float, float]:
        """(s, offset) of the centre-line point nearest (x, y) within ``window`` m of arc length of ``near_s``.

        Searching near the last known progress keeps a robot that cuts a
        corner from jumping to the far leg of the course.
        """
        s = self.centre[:, 2]
        lo, hi = np.searchsorted(s, [near_s - window, near_s + window])
        part = self.centre[lo : max(hi, lo + 1)]
        d2 = (part[:, 0] - x) ** 2 + (part[:, 1] - y) ** 2
        i = int(np.argmin(d2))
        return float(part[i, 2]), math.sqrt(float(d2[i]))

    def offset(self, x: float, y: float) -> float:
        """Distance in metres from (x, y) to the nearest point of the whole centre line."""
        d2 = (self.centre[:, 0] - x) ** 2 + (self.centre[:, 1] - y) ** 2
        return math.sqrt(float(d2.min()))


class _Builder:
    """Lays tape piece by piece from a pose, recording the centre line."""

    def __init__(self) -> None:
        self.x, self.y, self.heading, self.s = -_LEAD_IN, 0.0, 0.0, -_LEAD_IN
        self.pieces: list[list[float]] = []
        self.points: list[np.ndarray] = []

    def straight(self, length: float, *, overlap_start: bool = False, overlap_end: bool = False) -> None:
        c, s = math.cos(self.heading), math.sin(self.heading)
        half = LINE_WIDTH / 2
        back = half if overlap_start else 0.0
        ahead = half if overlap_end else 0.0
        x0, y0 = self.x - c * back, self.y - s * back
        x1, y1 = self.x + c * (length + ahead), self.y + s * (length + ahead)
        self.pieces.append([_STRIP, x0, y0, x1, y1, 0.0, 0.0, half])
        t = np.arange(0.0, length, 0.001)
        self.points.append(np.column_stack([self.x + c * t, self.y + s * t, self.s + t]))
        self.x, self.y, self.s = self.x + c * length, self.y + s * length, self.s + length

    def arc(self, radius: float, turn: float) -> None:
        side = 1.0 if turn > 0 else -1.0  # left turns have their centre on the left
        cx = self.x - side * radius * math.sin(self.heading)
        cy = self.y + side * radius * math.cos(self.heading)
        a0 = math.atan2(self.y - cy, self.x - cx)
        a1 = a0 + turn
        lo, hi = (a0, a1) if turn > 0 else (a1, a0)
        self.pieces.append([_ARC, cx, cy, radius, lo, hi, 0.0, LINE_WIDTH / 2])
        length = abs(turn) * radius
        t = np.arange(0.0, length, 0.001)
        angles = a0 + side * t / radius
        self.points.append(np.column_stack([cx + radius * np.cos(angles), cy + radius * np.sin(angles), self.s + t]))
        self.x, self.y = cx + radius * math.cos(a1), cy + radius * math.sin(a1)
        self.heading += turn
        self.s += length

    def corner(self, turn: float) -> None:
        self.heading += turn

    def decoy(self, turn: float, length: float) -> None:
        """Tape from here at ``turn`` radians off the heading, not part of the course."""
        h = self.heading + turn
        c, s = math.cos(h), math.sin(h)
        half = LINE_WIDTH / 2
        x0, y0 = self.x - c * half, self.y - s * half
        self.pieces.append([_STRIP, x0, y0, self.x + c * length, self.y + s * length, 0.0, 0.0, half])

    def barcode(self, code: int, ahead: float, aside: float, narrow: float, length: float) -> None:
        """A Pixy2 barcode ``ahead`` m along the heading and ``aside`` m to its right, bars along the heading.

        Elements across the line, left to right: a narrow dark start bar,
        four bits (a 1 is dark, a 0 light; wide = 2.5 narrow, or a narrow
        pair ending in the bit's colour), narrow pairs to at least seven
        elements ending dark (pyxy.line.pixy2's decoding rules, §6.1).
        """
        widths = [(narrow, True)]
        for k in range(3, -1, -1):
            bit = bool((code >> k) & 1)
            dark = not widths[-1][1]
            if dark == bit:
                widths.append((2.5 * narrow, dark))
            else:
                widths += [(narrow, dark), (narrow, not dark)]
        while len(widths) < 7 or not widths[-1][1]:
            widths.append((narrow, not widths[-1][1]))
        c, s = math.cos(self.heading), math.sin(self.heading)
        rx, ry = s, -c  # to the right of the heading
        across = aside
        for w, dark in widths:
            if dark:
                mid = across + w / 2
                bx, by = self.x + c * ahead + rx * mid, self.y + s * ahead + ry * mid
                self.pieces.append([_STRIP, bx, by, bx + c * length, by + s * length, 0.0, 0.0, w / 2])
            across += w

    def build(self, name: str, length: float) -> Track:
        self.points.append(np.array([[self.x, self.y, self.s]]))
        centre = np.ascontiguousarray(np.concatenate(self.points))
        pieces = np.ascontiguousarray(np.array(self.pieces, np.float64))
        pieces.setflags(write=False)
        centre.setflags(write=False)
        i = int(np.searchsorted(centre[:, 2], length))
        fx, fy = centre[i, 0], centre[i, 1]
        gx, gy = centre[i + 1, 0] - fx, centre[i + 1, 1] - fy
        finish = (float(fx), float(fy), math.atan2(gy, gx))
        return Track(name, pieces, centre, length, (0.0, 0.0, 0.0), finish)


def _straight() -> Track:
    b = _Builder()
    b.straight(_LEAD_IN + 1.5 + _RUN_OUT)
    return b.build("straight", 1.5)


def _smooth() -> Track:
    b = _Builder()
    b.straight(_LEAD_IN + 0.4)
    b.arc(0.5, math.pi / 2)
    b.straight(0.6 + _RUN_OUT)
    return b.build("smooth", 0.4 + 0.5 * math.pi / 2 + 0.6)


def _sharp() -> Track:
    b = _Builder()
    b.straight(_LEAD_IN + 0.6, overlap_end=True)
    b.corner(-math.pi / 2)
    b.straight(0.6 + _RUN_OUT, overlap_start=True)
    return b.build("sharp", 1.2)


#: The code of the barcode beside the Y junction's stem: turn left.
Y_BARCODE = 0
_FORK = math.radians(20)  # each branch's angle off the stem


def _y_junction() -> Track:
    b = _Builder()
    b.straight(_LEAD_IN + 0.3)
    b.barcode(Y_BARCODE, 0.0, 0.08, 0.006, 0.05)
    b.straight(0.25, overlap_end=True)
    b.decoy(-_FORK, 0.65 + _RUN_OUT)
    b.corner(_FORK)
    b.straight(0.65 + _RUN_OUT, overlap_start=True)
    return b.build("y-junction", 0.55 + 0.65)


_TRACKS: dict[str, Track] = {}


def track(name: TrackName) -> Track:
    """The :class:`Track` called ``name`` (``"straight"``, ``"smooth"``, ``"sharp"`` or ``"y-junction"``)."""
    if not isinstance(name, str):
        raise ParameterTypeError(f"track must be one of {', '.join(map(repr, ALL_TRACKS))}, got {describe(name)}")
    if name not in ALL_TRACKS:
        raise ParameterError(f"track must be one of {', '.join(map(repr, ALL_TRACKS))}, got {name!r}")
    if name not in _TRACKS:
        builders = {"straight": _straight, "smooth": _smooth, "sharp": _sharp, "y-junction": _y_junction}
        _TRACKS[name] = builders[name]()
    return _TRACKS[name]
