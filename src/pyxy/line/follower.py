"""One camera frame to one decision, by each of the paper's three methods.

Data flow::

    frame --method "otsu"--> gray --Otsu T--> mask (gray <= T) --line_center(row H/6)--> x
    frame --method "rgb" --> rgb_rule mask -------------------------line_center(row H/6)--> x
    frame --method "hs"  --> Pipeline(RED_LINE) --> largest block --------------- block.x --> x
    x --steer(limits scaled to the frame's width)--> "left" | "forward" | "right" | "stop"

    frame, t --method "pixy2" (Pixy2Follower)--> LineTracker.process --> getMainFeatures' reply
        barcodes --BARCODE_TURNS--> setNextTurn (the tracker turns at the next intersection)
        primary vector's head x1 (grid 0..78) --steer(limits scaled to 79)--> decision; no vector: "stop"

:class:`LineFollower` is what the simulator runs on every rendered frame and
what a program with a real camera would run on every captured one.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from pyxy._validate import check_channels, check_frame, describe
from pyxy.color import Channels
from pyxy.errors import ParameterError, ParameterTypeError
from pyxy.line.decision import Decision, line_center, steer, steer_limits
from pyxy.line.pixy2 import GRID_SIZE, LineParams, LineTracker
from pyxy.line.vision import RED_LINE, otsu_mask, red_line_pipeline, rgb_rule
from pyxy.signatures import Signature

__all__ = ["ALL_METHODS", "BARCODE_TURNS", "METHODS", "LineFollower", "Method", "Pixy2Follower"]

Method = Literal["otsu", "rgb", "hs", "pixy2"]

#: The paper's three methods: Otsu on grey (3), the RGB rule (3), Pixy's HS tracking (4).
METHODS: tuple[Method, ...] = ("otsu", "rgb", "hs")
#: The paper's methods and Pixy2's own line program (:class:`Pixy2Follower`), which the simulator also runs.
ALL_METHODS: tuple[Method, ...] = (*METHODS, "pixy2")
#: Pixy2's Zumo line-following example: barcode code -> setNextTurn angle (0 turns left, 5 right).
BARCODE_TURNS: dict[int, int] = {0: 90, 5: -90}


def check_method(method: object, methods: tuple[Method, ...] = METHODS) -> Method:
    """Return ``method`` if it is one of ``methods`` (default :data:`METHODS`)."""
    if not isinstance(method, str):
        raise ParameterTypeError(f"method must be one of {', '.join(map(repr, methods))}, got {describe(method)}")
    if method not in methods:
        raise ParameterError(f"method must be one of {', '.join(map(repr, methods))}, got {method!r}")
    return method


class LineFollower:
    """The paper's perception and decision for one method.

    Parameters
    ----------
    method:
        ``"otsu"`` (black line, Otsu's threshold on grey), ``"rgb"`` (black
        line, the RGB rule) or ``"hs"`` (red line, Pixy's hue/saturation
        tracking; the largest block is the nearest part of the line).
    channels:
        Channel order of the frames, ``"rgb"`` (default) or ``"bgr"``.
    signature:
        The red line's colour for ``"hs"`` (default :data:`~pyxy.line.RED_LINE`).
    row:
        The row ``"otsu"`` and ``"rgb"`` scan, default 1/6 of the height.

    Examples
    --------
    >>> import numpy as np
    >>> frame = np.full((200, 320, 3), 230, np.uint8); frame[:, 100:120] = 20
    >>> LineFollower("rgb").decide(frame)
    'left'
    """

    def __init__(
        self, method: Method, *, channels: Channels = "rgb", signature: Signature = RED_LINE, row: int | None = None
    ) -> None:
        self.method = check_method(method)
        self.channels = check_channels(channels)
        self.row = row
        self._pipeline = red_line_pipeline(signature, channels=self.channels) if self.method == "hs" else None

    def mask(self, frame: np.ndarray) -> np.ndarray:
        """The line mask of ``frame`` (``"otsu"`` and ``"rgb"``; for ``"hs"`` the pixels of the signature)."""
        if self.method == "otsu":
            return otsu_mask(frame, self.channels)
        if self.method == "rgb":
            return rgb_rule(frame, self.channels)
        from pyxy.color import classify

        assert self._pipeline is not None
        seen: np.ndarray = classify(frame, self._pipeline.signatures, channels=self.channels) != 0
        return seen

    def line_x(self, frame: np.ndarray) -> float | None:
        """Where the line is in ``frame``: its centre on the scan row, or the largest block's x; ``None`` if unseen."""
        if self._pipeline is not None:
            blocks = self._pipeline.process(frame)
            return float(blocks[0].x) if len(blocks) else None
        return line_center(self.mask(frame), self.row)

    def decide(self, frame: np.ndarray) -> Decision:
        """The paper's Eq. (4) on :meth:`line_x`, with the limits scaled to the frame's width."""
        frame = check_frame(frame)
        left, right = steer_limits(max(frame.shape[1], 1))
        return steer(self.line_x(frame), left, right)


class Pixy2Follower:
    """Pixy2's own line program steering a robot, as Pixy2's Zumo line-following example does.

    Each frame goes through a :class:`~pyxy.line.pixy2.LineTracker` (state
    carried from frame to frame); the main features are read as the
    example reads them: a barcode with a code in :data:`BARCODE_TURNS`
    sets the next turn (code 0: left, 5: right), the tracker takes that
    branch at the next intersection, and the robot steers towards the
    primary vector's head. The example's proportional heading loop becomes
    the paper's three-way decision on the head's x (Eq. (4), limits scaled
    to the grid's 79 columns), so the robot's gait is the same for every method.

    Parameters
    ----------
    params:
        The line program's parameters (:class:`~pyxy.line.pixy2.LineParams`; the firmware defaults).
    """

    def __init__(self, params: LineParams | None = None) -> None:
        self.tracker = LineTracker(params)
        self.turns: list[int] = []

    def decide(self, frame: np.ndarray, t: float | None = None) -> Decision:
        """The decision for ``frame`` at time ``t`` (seconds; default one camera period after the last)."""
        reply = self.tracker.process(frame, t).reply("main")
        for code in reply.barcodes:
            angle = BARCODE_TURNS.get(code.code)
            if angle is not None:
                self.tracker.set_next_turn(angle)
                self.turns.append(angle)
        if not reply.vectors:
            return "stop"
        left, right = steer_limits(GRID_SIZE[0])
        return steer(reply.vectors[0].x1, left, right)
