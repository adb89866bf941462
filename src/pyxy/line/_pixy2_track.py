"""Pixy2's tracker record and its assignment passes (``../shared/spec/pixy2-line.md`` §5.1, §5.3).

Data flow, once a frame::

    trackers (list order), objects of the frame (list order), cost(tracker, object)
      --assign: passes until one assigns nothing; a line is taken from its owner when cheaper
                and the taker is VALID/TRAILING or the owner LEADING--> owner of each object
      --Tracker.update(clock): the state machine INVALID / LEADING / VALID / TRAILING, timed
                in 1.024 ms units mod 65536--> events VALIDATED / INVALIDATED

The same record tracks lines, barcodes and the primary intersection.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any

__all__ = ["INVALIDATED", "REJECT", "VALIDATED", "Tracker", "TrackerState", "assign"]

REJECT = 0xFFFFFFFF
VALIDATED = 2
INVALIDATED = 1


class TrackerState(IntEnum):
    """A tracker's state (tracker.h); ``VALID``/``TRAILING``/``LEADING`` are also the getAll flags."""

    VALID = 0
    TRAILING = 1
    LEADING = 2
    INVALID = 3


class Tracker:
    # One tracked object (§5.1): a line (p0, p1), a barcode (Code) or an intersection.
    __slots__ = ("created", "events", "index", "leading", "obj", "reported", "slot", "state", "timer", "trailing")

    def __init__(self, obj: Any, index: int, leading: int, u: int, frame: int) -> None:
        self.obj = obj
        self.index = index
        self.leading = leading
        self.trailing = (leading + 1) >> 1
        self.state = TrackerState.LEADING
        self.timer = u
        self.slot: tuple[int, Any] | None = None
        self.events = 0
        self.reported = 0
        self.created = frame

    def update(self, u: int) -> int:
        hit = self.slot is not None
        if self.slot is not None:
            self.obj = self.slot[1]
        elapsed = (u - self.timer) & 0xFFFF
        raised = 0
        state = self.state
        if state == TrackerState.INVALID:
            if hit:
                if self.leading == 0:
                    self.state, raised = TrackerState.VALID, VALIDATED
                else:
                    self.state, self.timer = TrackerState.LEADING, u
        elif state == TrackerState.LEADING:
            if hit:
                if elapsed >= self.leading:
                    self.state, raised = TrackerState.VALID, VALIDATED
            else:
                self.state, raised = TrackerState.INVALID, INVALIDATED
        elif state == TrackerState.VALID:
            if not hit:
                if self.trailing == 0:
                    self.state, raised = TrackerState.INVALID, INVALIDATED
                else:
                    self.state, self.timer = TrackerState.TRAILING, u
        elif hit:
            self.state, raised = TrackerState.VALID, VALIDATED
        elif elapsed >= self.trailing:
            self.state, raised = TrackerState.INVALID, INVALIDATED
        self.events |= raised
        return raised

    @property
    def present(self) -> bool:
        return self.state in (TrackerState.VALID, TrackerState.TRAILING)


def assign(trackers: list[Tracker], objects: list[Any], cost: Any) -> dict[int, Tracker]:
    # §5.3 step 1: passes until nothing is assigned; returns object position -> owner.
    for tr in trackers:
        tr.slot = None
    owner: dict[int, Tracker] = {}
    assigned = True
    while assigned:
        assigned = False
        for tr in trackers:
            if tr.slot is not None:
                continue
            best = REJECT
            choice = -1
            mine = tr.present
            for k, obj in enumerate(objects):
                c = cost(tr, obj)
                if c >= best:
                    continue
                other = owner.get(k)
                if other is not None:
                    assert other.slot is not None
                    if not (c < other.slot[0] and (mine or other.state == TrackerState.LEADING)):
                        continue
                best, choice = c, k
            if choice >= 0:
                other = owner.get(choice)
                if other is not None:
                    other.slot = None
                owner[choice] = tr
                tr.slot = (best, objects[choice])
                assigned = True
    return owner
