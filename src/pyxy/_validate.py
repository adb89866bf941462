"""Argument checks shared by the public API.

Everything a kernel receives passes through here first, so nothing that
could make a kernel read out of bounds gets that far. Each check raises a
:class:`~pyxy.errors.PyxyError` subclass whose message names the argument,
what was expected and what came.

Every integer the public API takes has an upper bound that its kernels can
hold (:func:`check_int`'s ``maximum``, :data:`MAX_INT` unless a tighter
one is given): :data:`MAX_SIDE` for frame sides, coordinates, run lengths
and distances, which blob records and the C kernel's ``pyxy_config`` keep
in 16 bits; :data:`MAX_INT` for counts and areas. A larger value would
otherwise be accepted and then overflow a kernel's argument on some frames
only (``min_run=2**63``: a bare ``OverflowError`` from numba, 0 blocks from
the C kernel, whose field is 16 bits).
"""

from __future__ import annotations

from typing import Any, Literal, cast, overload

import numpy as np

from pyxy.errors import FrameError, FrameTypeError, ParameterError, ParameterTypeError

#: Largest side, length or distance in pixels: blob coordinates are 16-bit.
MAX_SIDE = 0xFFFF
#: Largest count or area: what an int32 holds, so every kernel (numba int64, C uint32 and size_t) holds it too.
MAX_INT = 2**31 - 1


def describe(value: Any) -> str:
    """A short description of ``value`` for error messages."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def check_frame(frame: Any, name: str = "frame") -> np.ndarray:
    """Return ``frame`` as a C-contiguous H x W x 3 ``uint8`` array.

    Strided, Fortran-ordered and read-only arrays are accepted (a copy is
    made only when the memory is not C-contiguous); frames with zero rows or
    columns are valid and simply contain nothing.
    """
    if not isinstance(frame, np.ndarray):
        raise FrameTypeError(f"{name} must be a numpy array of shape (H, W, 3) and dtype uint8, got {describe(frame)}")
    if isinstance(frame, np.ma.MaskedArray):
        raise FrameTypeError(
            f"{name} must be a plain numpy array, got a masked array: pyxy would ignore its mask; "
            f"pass {name}.filled(0) to blank the masked pixels, or {name}.data to use them"
        )
    if frame.dtype != np.uint8:
        raise FrameTypeError(
            f"{name} must have dtype uint8 (8-bit colour levels), got dtype {frame.dtype}; "
            "convert with frame.astype(np.uint8) after scaling to 0..255"
        )
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise FrameError(f"{name} must have shape (H, W, 3), got shape {frame.shape}")
    if not frame.flags.c_contiguous:
        return np.ascontiguousarray(frame)
    return frame


def check_channels(channels: Any) -> Literal["rgb", "bgr"]:
    """Return ``channels`` if it is ``"rgb"`` or ``"bgr"``."""
    if not isinstance(channels, str):
        raise ParameterTypeError(f"channels must be 'rgb' or 'bgr', got {describe(channels)}")
    if channels not in ("rgb", "bgr"):
        raise ParameterError(f"channels must be 'rgb' or 'bgr', got {describe(channels)}")
    return cast(Literal["rgb", "bgr"], channels)


@overload
def check_int(value: Any, name: str, *, minimum: int, maximum: int = ..., allow_none: Literal[False] = ...) -> int: ...


@overload
def check_int(value: Any, name: str, *, minimum: int, maximum: int = ..., allow_none: bool) -> int | None: ...


def check_int(value: Any, name: str, *, minimum: int, maximum: int = MAX_INT, allow_none: bool = False) -> int | None:
    """Return ``value`` as an ``int`` in ``minimum..maximum`` (bools are refused).

    ``maximum`` defaults to :data:`MAX_INT`: no integer of the public API
    is unbounded. ``allow_none`` passes ``None`` through.
    """
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        kind = "an integer or None" if allow_none else "an integer"
        raise ParameterTypeError(f"{name} must be {kind}, got {describe(value)}")
    number = int(value)
    if not minimum <= number <= maximum:
        raise ParameterError(f"{name} must be in {minimum}..{maximum}, got {number}")
    return number


def check_seconds(value: Any, name: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a ``float`` number of seconds, > 0 (>= 0 with ``allow_zero``); bools are refused.

    NaN is refused; infinity (wait forever) passes.
    """
    bound = ">= 0" if allow_zero else "> 0"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterTypeError(f"{name} must be a number of seconds {bound}, got {describe(value)}")
    seconds = float(value)
    if not (seconds >= 0 if allow_zero else seconds > 0):
        raise ParameterError(f"{name} must be a number of seconds {bound}, got {value!r}")
    return seconds
