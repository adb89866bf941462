"""One frame's line features as Pixy2 reports them: vectors, intersections, barcodes, the primary vector.

Data flow::

    LineTracker.process* --> LineFeatures(vectors, intersections, barcodes, Primary)
        .payload(request, mask) --main: the primary vector, the primary intersection
            once when new, each validated barcode once (consumed on the tracker's
            latest frame); all: every tracker within the device's 255-byte buffer-->
            sections "type, length, records" (the 0x31 reply's payload)
        .reply(request, mask) --> the same as a pyxy.protocol.pixy2.FeaturesReply

The tracker (:mod:`pyxy.line.pixy2`) owns the state a main request
consumes; a LineFeatures reads and updates it through its owner.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntFlag
from typing import TYPE_CHECKING, Any, Literal, TypeVar

from pyxy._validate import check_choice, check_int
from pyxy.line._pixy2_track import VALIDATED
from pyxy.protocol.pixy2 import Barcode, FeaturesReply, Intersection, Vector, encode

if TYPE_CHECKING:
    from pyxy.line.pixy2 import LineTracker

__all__ = ["MAX_BRANCHES", "LineFeatures", "PointMap", "Primary"]

R = TypeVar("R")

#: Most branches an intersection record carries (the 0x31 reply's fixed record size).
MAX_BRANCHES = 6
_HEADER = 4  # sync, type, length: the bytes encode() puts before a payload without a checksum


class PointMap(IntFlag):
    """Which way the primary vector points: the tail is below (DOWN) / right of (RIGHT) the head, ..."""

    UP = 0x01
    DOWN = 0x02
    LEFT = 0x04
    RIGHT = 0x08


@dataclass(frozen=True, slots=True)
class Primary:
    """The primary vector's view after a frame.

    Attributes
    ----------
    tracking:
        True once a primary line has been acquired (TRACKING), False while ACQUIRING.
    active:
        Whether the primary vector is reported (its tracker VALID or TRAILING, or just turned onto).
    index:
        The primary tracker's index.
    vector:
        Tail (x0, y0) to head (x1, y1) with the index; flags 0x04 when the
        frame has an intersection. ``None`` unless tracking and active.
    intersection:
        The stored primary intersection (what a main request reports once it is new), or ``None``.
    new_intersection:
        A main request with bit 0x02 would report :attr:`intersection`.
    point_map:
        The :class:`PointMap` bits.
    """

    tracking: bool
    active: bool
    index: int
    vector: Vector | None
    intersection: Intersection | None
    new_intersection: bool
    point_map: PointMap


def _records_below(records: Sequence[R], size: int, used: int, limit: int) -> tuple[R, ...]:
    """The records of ``size`` bytes that go in: each while ``used`` plus the records before it is below ``limit``."""
    taken: list[R] = []
    for record in records:
        if used + size * len(taken) < limit:
            taken.append(record)
    return tuple(taken)


def _check_request(request: Any) -> int:
    if isinstance(request, str):  # the name, else the wire's number
        return ("main", "all").index(check_choice(request, "request", ("main", "all")))
    return check_int(request, "request ('main' or 'all', or 0 or 1)", minimum=0, maximum=1)


def _check_mask(mask: Any) -> int:
    return check_int(mask, "mask (bits 1 vectors, 2 intersections, 4 barcodes)", minimum=0, maximum=0xFF)


class LineFeatures:
    """What one frame gave: ``vectors``, ``intersections``, ``barcodes``, ``primary``; :meth:`payload`.

    ``vectors`` are every line tracker in list order (p0 -> p1 as extracted,
    index, flags = :class:`TrackerState`: 0 VALID, 1 TRAILING, 2 LEADING);
    ``intersections`` this frame's cleaned intersections with their branches
    (tracker index, angle in degrees: 0 up, +90 left, -90 right, 180 down);
    ``barcodes`` every barcode tracker (x, y, flags = state, code 0..15).
    Coordinates are grid cells (79 x 52).
    """

    __slots__ = ("_memo", "_owner", "_pending_code", "barcodes", "frame", "intersections", "primary", "vectors")

    def __init__(
        self,
        owner: LineTracker,
        frame: int,
        vectors: tuple[Vector, ...],
        intersections: tuple[Intersection, ...],
        barcodes: tuple[Barcode, ...],
        primary: Primary,
        pending_code: Barcode | None,
    ) -> None:
        self._owner = owner
        self.frame = frame
        self.vectors = vectors
        self.intersections = intersections
        self.barcodes = barcodes
        self.primary = primary
        self._pending_code = pending_code
        self._memo: dict[tuple[int, int], tuple[FeaturesReply, bytes]] = {}

    def __repr__(self) -> str:
        return (
            f"LineFeatures(frame={self.frame}, vectors={list(self.vectors)}, intersections={list(self.intersections)}, "
            f"barcodes={list(self.barcodes)}, primary={self.primary.vector})"
        )

    def payload(self, request: Literal["main", "all"] | int = "main", mask: int = 0x07) -> bytes:
        """The payload of Pixy2's 0x31 reply to getFeatures(request, mask) after this frame.

        Parameters
        ----------
        request:
            ``"main"`` (0): the primary vector, the primary intersection once
            when it is new, and each validated barcode once; ``"all"`` (1):
            every tracked vector, this frame's intersections, every barcode
            tracker, within the device's 255-byte buffer.
        mask:
            Feature bits: 0x01 vectors, 0x02 intersections, 0x04 barcodes.

        Returns
        -------
        bytes
            Sections ``type, length, records`` in the order vectors,
            intersections, barcodes; empty sections are left out.

        A main request reports as the device does, once: on the tracker's
        latest frame it consumes the new intersection (bit 0x02) and the
        barcode it reports (bit 0x04), so the next frame's main reply does
        not repeat them; asking again for the same frame, request and mask
        returns the same answer (:meth:`reply` included). On an earlier
        frame's features nothing is consumed (the reply is what that frame
        would have given).
        """
        return self._answer(request, mask)[1]

    def reply(self, request: Literal["main", "all"] | int = "main", mask: int = 0x07) -> FeaturesReply:
        """What a Pixy2 client reads from :meth:`payload`, as a :class:`~pyxy.protocol.pixy2.FeaturesReply`."""
        return self._answer(request, mask)[0]

    def _answer(self, request: Any, mask: Any) -> tuple[FeaturesReply, bytes]:
        kind = _check_request(request)
        bits = _check_mask(mask)
        key = (kind, bits)
        if key not in self._memo:
            reply = self._all(bits) if kind else self._main(bits)
            self._memo[key] = (reply, encode(reply, checksum=False)[_HEADER:])
        return self._memo[key]

    def _main(self, bits: int) -> FeaturesReply:
        owner = self._owner
        latest = owner.frame == self.frame
        p = self.primary
        vectors: tuple[Vector, ...] = ()
        inters: tuple[Intersection, ...] = ()
        codes: tuple[Barcode, ...] = ()
        if p.vector is not None:
            if bits & 0x01:
                vectors = (p.vector,)
            new = owner._new_intersection if latest else p.new_intersection
            if bits & 0x02 and new and p.intersection is not None:
                inters = (p.intersection,)
                if latest:
                    owner._new_intersection = False
        if bits & 0x04:
            if latest:
                for tr in owner._code_trackers:
                    if tr.events & VALIDATED and not tr.reported & VALIDATED:
                        tr.reported |= VALIDATED
                        x, y = tr.obj.center
                        codes = (Barcode(x // 8, y // 2, 0, tr.obj.code),)
                        break
            elif self._pending_code is not None:
                codes = (self._pending_code,)
        return FeaturesReply(vectors, inters, codes)

    def _all(self, bits: int) -> FeaturesReply:
        # A record goes in while the bytes so far (records, and earlier sections' headers) are below a limit.
        used = 0
        vectors: tuple[Vector, ...] = ()
        if bits & 0x01:
            vectors = _records_below(self.vectors, 6, used, 247)
            used += 6 * len(vectors) + (2 if vectors else 0)
        inters: tuple[Intersection, ...] = ()
        if bits & 0x02:
            inters = _records_below(self.intersections, 28, used, 225)
            used += 28 * len(inters) + (2 if inters else 0)
        codes: tuple[Barcode, ...] = ()
        if bits & 0x04:
            codes = _records_below(self.barcodes, 4, used, 249)
        return FeaturesReply(vectors, inters, codes)
