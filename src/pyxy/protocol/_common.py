"""Pieces both Pixy codecs share: wires (byte orders), signature kinds, block arrays, frame objects.

Argument checks (``as_bytes``, ``check_frame_size``, ``check_int``) live in
:mod:`pyxy._validate`, with every other check of the public API; the first
two are re-exported here for the codecs.

Data flow: a decoder scans what it is fed (appended to the unconsumed tail
of earlier calls, if any) with an offset and keeps only the tail it could
not decide yet, at most one frame or packet long; skipped stretches are
counted with :func:`count_skipped`. The blocks it accepts in one ``feed``
call are written by numpy into ``BLOCK_DTYPE`` arrays made by
:func:`new_block_array`; each frame or reply (a :class:`BlockRows`, made by a
:func:`constructor`) holds a slice, and ``.blocks`` wraps it as a
:class:`pyxy.Blocks` on access. One Python object per frame and none per
block is what makes the decoders fast: a ``pyxy.Block`` is only built when
someone reads it.
"""

from __future__ import annotations

import dataclasses
import gc
import itertools
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from enum import IntEnum
from typing import Any, Literal, TypeAlias

import numpy as np

from pyxy._validate import as_bytes, check_frame_size
from pyxy.blocks import BLOCK_DTYPE, Block, Blocks
from pyxy.errors import ParameterError

__all__ = [
    "MAX_CODE_MEMBERS",
    "SIGNATURE_KINDS",
    "WIRES",
    "WIRE_FIELDS",
    "BlockRows",
    "BytesLike",
    "SignatureKind",
    "Wire",
    "as_bytes",
    "byte_order",
    "check_frame_size",
    "constructor",
    "count_skipped",
    "new_block_array",
    "paused_gc",
]

#: The wire a Pixy 1 stream travels on, which sets its byte order (SPI: high byte first; UART and
#: I2C low byte first). Not to be confused with :class:`pyxy.devices.Link`, the byte pipe itself.
Wire: TypeAlias = Literal["uart", "i2c", "spi"]
WIRES: tuple[Wire, ...] = ("uart", "i2c", "spi")

#: What the decoders accept from ``feed`` (any other object with one-byte items
#: through the buffer protocol, such as a uint8 numpy array, works too; see :func:`as_bytes`).
BytesLike: TypeAlias = bytes | bytearray | memoryview


#: The block fields both wire formats carry, in their wire order.
WIRE_FIELDS = ("signature", "x", "y", "width", "height", "angle")


class SignatureKind(IntEnum):
    """What a 16-bit signature field can be on both wires."""

    NONE = 0  # no signature Pixy sends: 0, 8 and above that is no colour code
    NORMAL = 1  # a single colour, 1..7
    COLOR_CODE = 2  # octal digits 1..7, one per member: 2 to MAX_CODE_MEMBERS of them


#: A colour code has 2..5 members (the firmware caps a code at 5 blobs).
MAX_CODE_MEMBERS = 5


def _signature_kinds() -> bytes:
    kinds = bytearray(1 << 16)
    for signature in range(1, 8):
        kinds[signature] = SignatureKind.NORMAL
    for members in range(2, MAX_CODE_MEMBERS + 1):
        for digits in itertools.product(range(1, 8), repeat=members):
            kinds[int("".join(map(str, digits)), 8)] = SignatureKind.COLOR_CODE
    return bytes(kinds)


#: ``SIGNATURE_KINDS[signature]`` is the :class:`SignatureKind` of every 16-bit
#: value (a bytes table: one index per block on the decoders' hot path).
SIGNATURE_KINDS = _signature_kinds()


def _unknown_record() -> np.void:
    # How pyxy.Blocks stores a block whose optional fields (area, centroid,
    # index, age, ...) are unknown: asked of Blocks itself, so new fields
    # get their own "unknown" value without a change here.
    record: np.void = Blocks.from_blocks([Block(signature=0, x=0, y=0, width=0, height=0)]).array[0]
    return record


_UNKNOWN = _unknown_record()


def new_block_array(count: int) -> np.ndarray:
    """A writable ``BLOCK_DTYPE`` array of ``count`` blocks whose fields are all "unknown".

    The caller fills the fields its wire carries by name (``WIRE_FIELDS``,
    and for Pixy2 ``index`` and ``age``); the rest read back as ``None``.
    """
    array = np.empty(count, BLOCK_DTYPE)
    array[...] = _UNKNOWN
    return array


def byte_order(link: str) -> str:
    """The ``struct`` byte order of a Pixy 1 :data:`Wire`: ``"<"`` for UART and I2C, ``">"`` for SPI."""
    if link in ("uart", "i2c"):
        return "<"
    if link == "spi":
        return ">"
    raise ParameterError(f"link must be one of {', '.join(WIRES)}, got {link!r}")


def count_skipped(buf: bytes | bytearray, start: int, end: int, idle: bytes) -> tuple[int, int]:
    """``(skipped, idle)`` byte counts of ``buf[start:end]``; bytes whose value is in ``idle`` are idle."""
    if end <= start:
        return 0, 0
    quiet = 0
    for value in idle:
        quiet += buf.count(value, start, end)
    return end - start - quiet, quiet


class BlockRows:
    """Base of the frozen dataclasses that carry blocks (a Pixy 1 frame, a Pixy2 getBlocks reply).

    The dataclass's first field, ``array``, holds the blocks as a read-only
    ``BLOCK_DTYPE`` array and :attr:`blocks` wraps it on access. Keeping the
    array instead of a :class:`pyxy.Blocks` makes one Python object per frame
    instead of two, which halves the garbage collector's work while a long
    capture is decoded. Two instances are equal when their blocks and other
    fields are.
    """

    __slots__ = ()
    array: np.ndarray

    @property
    def blocks(self) -> Blocks:
        """The blocks, as :class:`pyxy.Block` objects."""
        return Blocks(self.array)

    @classmethod
    def from_blocks(cls, blocks: Iterable[Block], *args: Any, **kwargs: Any) -> Any:
        """An instance holding ``blocks`` (any iterable of :class:`pyxy.Block`); other fields follow."""
        return cls(Blocks.from_blocks(blocks).array, *args, **kwargs)  # type: ignore[call-arg]

    def __len__(self) -> int:
        return len(self.array)

    def _others(self) -> list[tuple[str, Any]]:
        return [(f.name, getattr(self, f.name)) for f in dataclasses.fields(self) if f.name != "array"]  # type: ignore[arg-type]

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, BlockRows)
        return self._others() == other._others() and self.blocks == other.blocks

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        others = "".join(f", {name}={value!r}" for name, value in self._others())
        return f"{type(self).__name__}(blocks={self.blocks!r}{others})"


def constructor(cls: type[Any]) -> Callable[..., Any]:
    """A function that makes a ``cls`` (a frozen, slotted dataclass) from its fields, positionally.

    It is what ``cls(*fields)`` does, about three times faster (``timeit``,
    CPython 3.11: 190 against 560 ns for two fields): the generated
    ``__init__`` of a frozen dataclass sets each field through
    ``object.__setattr__``, and the decoders make one object per frame. This
    sets the slots through their descriptors instead, and so skips the
    checks a packet's ``__post_init__`` makes: only for fields the caller has
    checked already (a decoder's, from bytes that fit the wire format).
    """
    names = [f.name for f in dataclasses.fields(cls)]
    setters = [cls.__dict__[name].__set__ for name in names]
    new = object.__new__
    if len(setters) == 1:
        (set_first,) = setters

        def make_one(value: Any) -> Any:
            obj = new(cls)
            set_first(obj, value)
            return obj

        return make_one
    if len(setters) == 2:
        set_first, set_second = setters

        def make_two(first: Any, second: Any) -> Any:
            obj = new(cls)
            set_first(obj, first)
            set_second(obj, second)
            return obj

        return make_two

    def make(*values: Any) -> Any:
        obj = new(cls)
        for setter, value in zip(setters, values, strict=True):
            setter(obj, value)
        return obj

    return make


@contextmanager
def paused_gc() -> Iterator[None]:
    """Pause Python's cyclic garbage collector while a one-shot decode builds its list.

    A capture of a few MB becomes hundreds of thousands of frame objects, all
    alive until the list is returned, and the collector would walk them again
    and again (measured: one-block Pixy 1 frames decode at about 6-9 MB/s with
    it, 12-13 MB/s without). Frames hold no reference cycles, so nothing is
    lost: reference counting still frees them. The collector's previous state
    is restored.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
