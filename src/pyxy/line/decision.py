"""Decision for the paper's line follower: where the line centre is, and which way to go.

Data flow::

    line mask (H x W bool) --line_center(row = H // 6)--> x or None
    Pixy block -------------------------------------------> x (block.x)
    x --steer(left, right)--> "left" | "forward" | "right" | "stop"

Section 3 of the paper scans one row of the binary image, "experimentally
chosen as 1/6 of the image height", and takes the mean x of its black
pixels. Section 4 takes the x of the largest Pixy block. Both steer with
Eq. (4): left if x <= 130, forward if 130 < x <= 170, right if x > 170, and
stop when no line is seen.

Scaling the limits. The limits are for Pixy's 320-pixel-wide frame (the
paper writes that Pixy's x axis "ranges from 0 to 399", but Pixy reports x
in 0..319 for its 320x200 frame, and 130..170 only makes sense there). For a
frame ``width`` pixels wide they scale in proportion,
``left = 130 * width / 320`` and ``right = 170 * width / 320``
(:func:`steer_limits`), so the band keeps the same angles of view. Note that
the band is centred on x = 150, ten pixels (2.3 degrees of Pixy's 75-degree
view) left of the image centre 160: a robot steered by it keeps the line a
little left of straight ahead. pyxy keeps the paper's numbers and reports
what follows from them.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from pyxy._validate import check_int, check_real, describe
from pyxy.errors import FrameError, FrameTypeError, ParameterError

__all__ = ["DECISIONS", "PAPER_LIMITS", "PAPER_WIDTH", "Decision", "line_center", "steer", "steer_limits"]

Decision = Literal["left", "forward", "right", "stop"]

#: The four decisions, in the order of Eq. (4) and then "stop".
DECISIONS: tuple[Decision, ...] = ("left", "forward", "right", "stop")
#: Width in pixels of the frame the paper's limits are for (Pixy's 320x200).
PAPER_WIDTH = 320
#: Eq. (4): (left, right) limits on the line's x for a 320-wide frame.
PAPER_LIMITS = (130, 170)


def _check_mask(mask: Any) -> np.ndarray:
    if not isinstance(mask, np.ndarray):
        raise FrameTypeError(f"mask must be a 2-D numpy array (bool, or non-zero = line), got {describe(mask)}")
    if mask.dtype != np.bool_ and not np.issubdtype(mask.dtype, np.integer):
        raise FrameTypeError(f"mask must have dtype bool or an integer dtype, got dtype {mask.dtype}")
    if mask.ndim != 2:
        raise FrameError(f"mask must have shape (H, W), got shape {mask.shape}")
    return mask


def line_center(mask: np.ndarray, row: int | None = None) -> float | None:
    """The mean x of the line pixels on one row of a line mask, or ``None`` if the row has none.

    Parameters
    ----------
    mask:
        H x W line mask: ``bool``, or integers where non-zero is line
        (:func:`~pyxy.line.rgb_rule`, :func:`~pyxy.line.otsu_mask`).
    row:
        The row to scan, 0..H-1; default ``H // 6``, the paper's "1/6 of the
        image height" from the top.

    Returns
    -------
    float or None
        The sum of the x coordinates of the line pixels on the row divided
        by their number (pixel x is its column index), or ``None``.

    Raises
    ------
    FrameError, FrameTypeError
        ``mask`` is not a 2-D bool or integer array, or has no rows.
    ParameterError, ParameterTypeError
        ``row`` is not an integer in 0..H-1.

    Examples
    --------
    >>> import numpy as np
    >>> mask = np.zeros((6, 8), bool); mask[1, 2:5] = True
    >>> line_center(mask)
    3.0
    >>> line_center(mask, row=0) is None
    True
    """
    mask = _check_mask(mask)
    rows = mask.shape[0]
    if rows == 0:
        raise FrameError(f"mask must have at least one row, got shape {mask.shape}")
    row = rows // 6 if row is None else check_int(row, "row", minimum=0, maximum=rows - 1)
    xs = np.flatnonzero(mask[row])
    if xs.size == 0:
        return None
    return float(xs.sum()) / xs.size


def steer_limits(width: int) -> tuple[float, float]:
    """The paper's limits (130, 170) scaled to a frame ``width`` pixels wide.

    Parameters
    ----------
    width:
        Frame width in pixels (>= 1).

    Returns
    -------
    (float, float)
        ``(130 * width / 320, 170 * width / 320)``; ``(130.0, 170.0)`` for 320.

    Examples
    --------
    >>> steer_limits(160)
    (65.0, 85.0)
    """
    width = check_int(width, "width", minimum=1)
    left, right = PAPER_LIMITS
    return left * width / PAPER_WIDTH, right * width / PAPER_WIDTH


def steer(x: float | None, left: float = PAPER_LIMITS[0], right: float = PAPER_LIMITS[1]) -> Decision:
    """The paper's Eq. (4): which way to go for a line centre ``x``.

    ========================  ===========
    x                         decision
    ========================  ===========
    ``x <= left``             ``"left"``
    ``left < x <= right``     ``"forward"``
    ``x > right``             ``"right"``
    ``None`` (no line seen)   ``"stop"``
    ========================  ===========

    Parameters
    ----------
    x:
        The line centre in pixels, or ``None``.
    left, right:
        The limits, default the paper's 130 and 170 for a 320-wide frame;
        :func:`steer_limits` scales them for other widths.

    Raises
    ------
    ParameterError, ParameterTypeError
        ``x``, ``left`` or ``right`` is not a finite number, or ``left > right``.

    Examples
    --------
    >>> [steer(x) for x in (130, 130.5, 170, 171, None)]
    ['left', 'forward', 'forward', 'right', 'stop']
    """
    lo = check_real(left, "left")
    hi = check_real(right, "right")
    if lo > hi:
        raise ParameterError(f"left must be <= right, got left={left!r}, right={right!r}")
    if x is None:
        return "stop"
    value = check_real(x, "x")
    if value <= lo:
        return "left"
    if value <= hi:
        return "forward"
    return "right"
