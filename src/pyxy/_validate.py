"""Argument checks shared by the public API: the one place a value is checked against its bounds.

Data flow: a public entry point (``Pipeline(...)``, ``Pixy2(...)``, a packet's
constructor, a decoder's ``feed``) passes each argument through one check
here, which returns it in the form the code below wants (an ``int``, a
``float``, a contiguous array, ``bytes``) or raises; nothing is checked twice
further down. All checks take ``(value, name, *, bounds...)``.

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

import math
from collections.abc import Sequence
from typing import Any, Literal, TypeVar, cast, overload

import numpy as np

from pyxy.errors import FrameError, FrameTypeError, ParameterError, ParameterTypeError, PyxyError

#: Largest side, length or distance in pixels: blob coordinates are 16-bit.
MAX_SIDE = 0xFFFF
#: Largest count or area: what an int32 holds, so every kernel (numba int64, C uint32 and size_t) holds it too.
MAX_INT = 2**31 - 1

_Choice = TypeVar("_Choice", bound=str)


def describe(value: Any) -> str:
    """A short description of ``value`` for error messages."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


_UINT8 = np.dtype(np.uint8)


def check_frame(frame: Any, name: str = "frame") -> np.ndarray:
    """Return ``frame`` as a C-contiguous H x W x 3 ``uint8`` array.

    Strided, Fortran-ordered and read-only arrays are accepted (a copy is
    made only when the memory is not C-contiguous); frames with zero rows or
    columns are valid and simply contain nothing.
    """
    # The common case (a plain uint8 ndarray) is decided by identity tests:
    # after the caches are evicted, numpy's dtype comparison and the masked
    # array lookup each cost microseconds, more than the frame's checks.
    if type(frame) is not np.ndarray:
        if not isinstance(frame, np.ndarray):
            raise FrameTypeError(
                f"{name} must be a numpy array of shape (H, W, 3) and dtype uint8, got {describe(frame)}"
            )
        if isinstance(frame, np.ma.MaskedArray):
            raise FrameTypeError(
                f"{name} must be a plain numpy array, got a masked array: pyxy would ignore its mask; "
                f"pass {name}.filled(0) to blank the masked pixels, or {name}.data to use them"
            )
    if frame.dtype is not _UINT8 and frame.dtype != np.uint8:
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
def check_int(
    value: Any,
    name: str,
    *,
    minimum: int,
    maximum: int = ...,
    allow_none: Literal[False] = ...,
    error: type[PyxyError] | None = ...,
) -> int: ...


@overload
def check_int(
    value: Any, name: str, *, minimum: int, maximum: int = ..., allow_none: bool, error: type[PyxyError] | None = ...
) -> int | None: ...


def check_int(
    value: Any,
    name: str,
    *,
    minimum: int,
    maximum: int = MAX_INT,
    allow_none: bool = False,
    error: type[PyxyError] | None = None,
) -> int | None:
    """Return ``value`` as an ``int`` in ``minimum..maximum`` (bools are refused).

    ``maximum`` defaults to :data:`MAX_INT`: no integer of the public API
    is unbounded. ``allow_none`` passes ``None`` through. The error is a
    :class:`~pyxy.errors.ParameterTypeError` for a value that is no integer
    and a :class:`~pyxy.errors.ParameterError` for one out of range, unless
    ``error`` names the class for both (the codecs pass
    :class:`~pyxy.errors.ProtocolError` for a packet field).

    Examples
    --------
    >>> check_int(np.uint8(7), "max_blocks", minimum=0, maximum=255)
    7
    >>> check_int(1000, "GetBlocks.max_blocks", minimum=0, maximum=255)
    Traceback (most recent call last):
    ...
    pyxy.errors.ParameterError: GetBlocks.max_blocks must be in 0..255, got 1000
    """
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        kind = "an integer or None" if allow_none else "an integer"
        raise (error or ParameterTypeError)(f"{name} must be {kind} in {minimum}..{maximum}, got {describe(value)}")
    number = int(value)
    if not minimum <= number <= maximum:
        raise (error or ParameterError)(f"{name} must be in {minimum}..{maximum}, got {number}")
    return number


def check_bool(value: Any, name: str, *, numeric: bool = False, error: type[PyxyError] | None = None) -> bool:
    """Return ``value`` as a ``bool`` if it is ``True`` or ``False`` (a numpy bool too); 0 and 1 are refused.

    ``numeric`` accepts the integers 0 and 1 as well, for a flag that the
    camera stores as a number (Pixy2's "Delayed turn" parameter). The error
    is a :class:`~pyxy.errors.ParameterTypeError` unless ``error`` names
    another class.

    Examples
    --------
    >>> check_bool(np.True_, "orientation")
    True
    >>> check_bool(1, "delayed_turn", numeric=True)
    True
    >>> check_bool(1, "orientation")
    Traceback (most recent call last):
    ...
    pyxy.errors.ParameterTypeError: orientation must be True or False, got int 1
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if numeric and isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    kind = "True or False (or 0 or 1)" if numeric else "True or False"
    raise (error or ParameterTypeError)(f"{name} must be {kind}, got {describe(value)}")


def _real_bounds(minimum: float | None, maximum: float | None, positive: bool) -> str:
    """The bounds of :func:`check_real` in words: ``" > 0"``, ``" in [0, 1]"``, ``" in (0, 11]"``."""
    if positive and maximum is not None:
        return f" in (0, {maximum:g}]"
    if minimum is not None and maximum is not None:
        return f" in [{minimum:g}, {maximum:g}]"
    if positive:
        return " > 0"
    if minimum is not None:
        return f" >= {minimum:g}"
    if maximum is not None:
        return f" <= {maximum:g}"
    return ""


@overload
def check_real(
    value: Any,
    name: str,
    *,
    minimum: float | None = ...,
    maximum: float | None = ...,
    positive: bool = ...,
    finite: bool = ...,
    allow_nan: bool = ...,
    allow_none: Literal[False] = ...,
    error: type[PyxyError] | None = ...,
) -> float: ...


@overload
def check_real(
    value: Any,
    name: str,
    *,
    minimum: float | None = ...,
    maximum: float | None = ...,
    positive: bool = ...,
    finite: bool = ...,
    allow_nan: bool = ...,
    allow_none: bool,
    error: type[PyxyError] | None = ...,
) -> float | None: ...


def check_real(
    value: Any,
    name: str,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    positive: bool = False,
    finite: bool = True,
    allow_nan: bool = False,
    allow_none: bool = False,
    error: type[PyxyError] | None = None,
) -> float | None:
    """Return ``value`` as a ``float`` in ``minimum..maximum`` (both inclusive, either optional); bools are refused.

    ``positive`` refuses 0 and below (``(0, maximum]``). NaN is refused
    unless ``allow_nan`` (a wire field that carries any float); infinity
    only while ``finite`` (pass ``finite=False`` for "wait forever").
    ``allow_none`` passes ``None`` through. An integer too large for a
    float is out of range, not an ``OverflowError``. The error is a
    :class:`~pyxy.errors.ParameterTypeError` for a value that is no number
    and a :class:`~pyxy.errors.ParameterError` for one out of range, unless
    ``error`` names the class for both.

    Examples
    --------
    >>> check_real(np.float32(0.5), "gain", minimum=0, maximum=1)
    0.5
    >>> check_real(0, "range", positive=True, maximum=11)
    Traceback (most recent call last):
    ...
    pyxy.errors.ParameterError: range must be a finite number in (0, 11], got 0
    """
    if value is None and allow_none:
        return None
    bounds = _real_bounds(minimum, maximum, positive)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        kind = "a number or None" if allow_none else "a number"
        raise (error or ParameterTypeError)(f"{name} must be {kind}{bounds}, got {describe(value)}")
    try:
        number = float(value)
    except OverflowError:  # an int past float64: out of every finite range
        number = math.inf if value > 0 else -math.inf
    if math.isnan(number) and allow_nan:
        return number
    wrong = (
        math.isnan(number)
        or (finite and math.isinf(number))
        or (positive and not number > 0)
        or (minimum is not None and not number >= minimum)
        or (maximum is not None and not number <= maximum)
    )
    if wrong:
        shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
        kind = "a finite number" if finite else "a number"
        raise (error or ParameterError)(f"{name} must be {kind}{bounds}, got {shown}")
    return number


def check_choice(value: Any, name: str, choices: Sequence[_Choice], *, error: type[PyxyError] | None = None) -> _Choice:
    """Return ``value`` if it is one of the strings ``choices`` (a ``Literal`` parameter's values).

    The error is a :class:`~pyxy.errors.ParameterTypeError` for a value that
    is no string and a :class:`~pyxy.errors.ParameterError` for another
    string, unless ``error`` names the class for both.

    Examples
    --------
    >>> check_choice("bgr", "channels", ("rgb", "bgr"))
    'bgr'
    >>> check_choice("hsv", "channels", ("rgb", "bgr"))
    Traceback (most recent call last):
    ...
    pyxy.errors.ParameterError: channels must be one of 'rgb', 'bgr', got 'hsv'
    """
    shown = ", ".join(map(repr, choices))
    if not isinstance(value, str):
        raise (error or ParameterTypeError)(f"{name} must be one of {shown}, got {describe(value)}")
    if value not in choices:
        raise (error or ParameterError)(f"{name} must be one of {shown}, got {value!r}")
    return cast(_Choice, value)


def check_ints(
    value: Any,
    name: str,
    *,
    length: int,
    minimum: int,
    maximum: int = MAX_INT,
    parts: Sequence[str] | None = None,
    error: type[PyxyError] | None = None,
) -> tuple[int, ...]:
    """Return ``value``, a sequence of ``length`` integers, as a tuple of ints in ``minimum..maximum``.

    A string, a set or a mapping is refused (no order, or not numbers);
    ``parts`` names the items in errors (``("x", "y")``: "point y must
    be ..."), otherwise ``name[i]``. Each item goes through :func:`check_int`.

    Examples
    --------
    >>> check_ints([3, np.int16(4)], "point", length=2, minimum=0, parts=("x", "y"))
    (3, 4)
    """
    ordered = isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes, bytearray))
    if not ordered or len(value) != length:
        raise (error or ParameterError)(f"{name} must be a sequence of {length} integers, got {describe(value)}")
    labels = [f"{name} {part}" for part in parts] if parts else [f"{name}[{i}]" for i in range(length)]
    return tuple(
        check_int(item, label, minimum=minimum, maximum=maximum, error=error)
        for item, label in zip(value, labels, strict=True)
    )


def check_frame_size(frame_size: object, name: str = "frame_size") -> tuple[int, int]:
    """``frame_size`` as ``(width, height)`` if it is two ints in 1..65535, else :class:`ParameterError`."""
    if (
        not isinstance(frame_size, tuple)
        or len(frame_size) != 2
        or not all(
            isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 1 <= v <= 0xFFFF for v in frame_size
        )
    ):
        raise ParameterError(f"{name} must be (width, height), two ints in 1..65535, got {frame_size!r}")
    return int(frame_size[0]), int(frame_size[1])


def as_bytes(data: object, what: str = "data") -> bytes | bytearray:
    """``data`` as ``bytes`` or ``bytearray``, for a decoder's ``feed``.

    bytes and bytearray pass as they are (no copy); anything else that
    exposes one-byte items through the buffer protocol (a memoryview, an
    ``array.array("B")``, a uint8 or int8 numpy array of any shape, taken in
    C order) is copied into bytes. Anything else raises
    :class:`~pyxy.errors.ParameterTypeError` (a ``TypeError``) naming
    ``what``: an int in particular, which ``bytes(5)`` would quietly turn
    into five zero bytes, and arrays of wider items, whose byte order would
    be a guess.

    Examples
    --------
    >>> as_bytes(np.array([0x55, 0xAA], np.uint8))
    b'U\\xaa'
    >>> as_bytes(5)
    Traceback (most recent call last):
    ...
    pyxy.errors.ParameterTypeError: data must be bytes-like (bytes, bytearray, memoryview, a uint8 array), got int
    """
    if isinstance(data, (bytes, bytearray)):
        return data
    try:
        view = memoryview(data)  # type: ignore[arg-type]
    except TypeError:
        raise ParameterTypeError(
            f"{what} must be bytes-like (bytes, bytearray, memoryview, a uint8 array), got {type(data).__name__}"
        ) from None
    if view.itemsize != 1 or view.format not in ("B", "b", "c", "<B", ">B", "=B", "<b", ">b", "=b"):
        raise ParameterTypeError(
            f"{what} must hold one-byte items (uint8), got {type(data).__name__} "
            f"of format {view.format!r} and {view.itemsize}-byte items"
        )
    return view.tobytes()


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
