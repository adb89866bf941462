"""Chirp values: the typed arguments and results of a Chirp call, and their wire layout.

Data flow::

    Int / Float / String / Array objects --encode_values(values, start)--> bytes
    bytes --decode_values(data, start)--> tuple of those objects (ProtocolError when malformed)

``start`` is the absolute offset of the first value in the sender's buffer:
12 for calls and XDATA (after the 12-byte header), 16 for a response's
values (after the header and the 4-byte responseInt), 0 for a parameter
blob. Alignment is computed on absolute offsets (the spec's §3.2):

- a scalar of size 1, 2 or 4: its type byte at the next free offset ``p``,
  the value at the first multiple of its size after ``p``; the bytes in
  between are padding, which pyxy fills with the type code (so the byte
  just before the value holds it, as the upstream readers need) and
  ignores when reading;
- a string: type byte, the bytes, a NUL, no alignment;
- an array: type byte, the u32 element count at the next multiple of 4,
  the elements at the next multiple of their size.

Eight-byte values (FLT64, FLTS64; neither camera sends any) are the one
place where the spec is unsure: the sender aligns them on absolute
offsets, the upstream receiver on offsets counted from where it starts
parsing (12 for calls, 8 for responses). ``align8="sender"`` (the default)
uses absolute offsets, which is how the bytes lie on the wire;
``align8="receiver"`` counts from the parse start. For 1-, 2- and 4-byte
values both readings agree, because 8 and 12 are multiples of 4.

Integers are stored unsigned (Chirp has one code for INT8 and UINT8):
``Int(INT8, -1)`` and ``Int(INT8, 255)`` are the same value, and
:attr:`Int.signed` reads it back as two's complement.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Literal, TypeAlias

import numpy as np

from pyxy._validate import check_int, check_real
from pyxy.errors import ProtocolError

__all__ = [
    "MAX_SLOTS",
    "Align8",
    "Array",
    "Float",
    "Int",
    "String",
    "TypeCode",
    "Value",
    "decode_values",
    "encode_values",
    "float32",
    "floats32",
    "floats64",
    "hinted",
    "int8",
    "int16",
    "int32",
    "ints8",
    "ints16",
    "ints32",
    "slots",
    "string",
    "type_hint",
]

#: At most this many argument slots in one message (``CRP_MAX_ARGS``); an array takes
#: two (count and data), a response's responseInt one.
MAX_SLOTS = 10

#: Which offsets 8-byte values are aligned on (see the module docstring).
Align8: TypeAlias = Literal["sender", "receiver"]


class TypeCode(IntEnum):
    """Chirp's value type codes (chirp.hpp ``CRP_*``).

    Bits: 0x80 array, 0x40 hint, 0x20 NUL-terminated, 0x10 float; the low
    nibble is the element size in bytes. Signed and unsigned integers share
    a code. ``NO_COPY`` variants (0xB1, ...) never reach the wire.
    """

    INT8 = 0x01  # CRP_INT8 = CRP_UINT8
    INT16 = 0x02  # CRP_INT16 = CRP_UINT16
    INT32 = 0x04  # CRP_INT32 = CRP_UINT32
    FLT32 = 0x14  # CRP_FLT32, IEEE single
    FLT64 = 0x18  # CRP_FLT64: decoded, never encoded as a scalar (upstream vserialize fails with -3)
    INTS8 = 0x81  # CRP_INTS8 = CRP_UINTS8
    INTS16 = 0x82
    INTS32 = 0x84
    FLTS32 = 0x94
    FLTS64 = 0x98
    STRING = 0xA1  # CRP_STRING: CRP_ARRAY | CRP_NULLTERM | 1
    TYPE_HINT = 0x64  # CRP_TYPE_HINT: a u32, normally a FOURCC
    HINT8 = 0x41  # CRP_HINT | CRP_INT8 ...
    HINT16 = 0x42
    HINT32 = 0x44
    HFLT32 = 0x54
    HFLT64 = 0x58
    HINTS8 = 0xC1
    HINTS16 = 0xC2
    HINTS32 = 0xC4
    HFLTS32 = 0xD4
    HFLTS64 = 0xD8
    HSTRING = 0xE1


HINT = 0x40
_INT_CODES = frozenset({0x01, 0x02, 0x04, 0x41, 0x42, 0x44, 0x64})
_FLOAT_CODES = frozenset({0x14, 0x18, 0x54, 0x58})
_ARRAY_CODES = frozenset({0x81, 0x82, 0x84, 0x94, 0x98, 0xC1, 0xC2, 0xC4, 0xD4, 0xD8})
_STRING_CODES = frozenset({0xA1, 0xE1})
_INT_FORMATS = {1: "B", 2: "H", 4: "I"}
_FLOAT_FORMATS = {4: "f", 8: "d"}
_DTYPES = {0x81: "u1", 0x82: "<u2", 0x84: "<u4", 0x94: "<f4", 0x98: "<f8"}


def _code_name(code: int) -> str:
    try:
        return TypeCode(code).name
    except ValueError:
        return f"0x{code:02x}"


@dataclass(frozen=True, slots=True)
class Int:
    """An integer scalar: INT8/16/32 (signed or unsigned), their HINT variants, or a TYPE_HINT.

    ``value`` is stored unsigned; any value in the signed or the unsigned
    range of the size is accepted (``Int(TypeCode.INT8, -1).value == 255``).
    """

    code: int
    value: int

    def __post_init__(self) -> None:
        if self.code not in _INT_CODES:
            raise ProtocolError(f"Int.code must be an integer type code, got {_code_name(self.code)}")
        size = self.code & 0x0F
        bits = 8 * size
        value = check_int(
            self.value,
            f"Int.value (to fit {_code_name(self.code)})",
            minimum=-(1 << (bits - 1)),
            maximum=(1 << bits) - 1,
            error=ProtocolError,
        )
        object.__setattr__(self, "code", TypeCode(self.code))
        object.__setattr__(self, "value", value & ((1 << bits) - 1))

    def __repr__(self) -> str:
        return f"Int(TypeCode.{_code_name(self.code)}, {self.value})"

    @property
    def size(self) -> int:
        """Bytes on the wire: 1, 2 or 4."""
        return self.code & 0x0F

    @property
    def signed(self) -> int:
        """The value read as a signed (two's complement) integer."""
        bits = 8 * self.size
        return self.value - (1 << bits) if self.value >> (bits - 1) else self.value

    @property
    def fourcc(self) -> str:
        """The value as four ASCII characters, first byte first (a TYPE_HINT's ``"BA81"``)."""
        return struct.pack("<I", self.value).decode("latin-1")


@dataclass(frozen=True, slots=True)
class Float:
    """A floating-point scalar: FLT32 (or HFLT32); FLT64 only as decoded (it cannot be sent)."""

    code: int
    value: float

    def __post_init__(self) -> None:
        if self.code not in _FLOAT_CODES:
            raise ProtocolError(f"Float.code must be a float type code, got {_code_name(self.code)}")
        value = check_real(self.value, "Float.value", finite=False, allow_nan=True, error=ProtocolError)
        if self.code & 0x0F == 4 and math.isfinite(value) and abs(value) > 3.4028234663852886e38:
            raise ProtocolError(f"Float.value must fit a float32, got {value!r}")
        object.__setattr__(self, "code", TypeCode(self.code))
        object.__setattr__(self, "value", value)

    def __repr__(self) -> str:
        return f"Float(TypeCode.{_code_name(self.code)}, {self.value!r})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Float):
            return NotImplemented
        # NaN payloads round-trip bit for bit; compare what goes on the wire.
        return self.code == other.code and _float_bits(self) == _float_bits(other)

    def __hash__(self) -> int:
        return hash((self.code, _float_bits(self)))


def _float_bits(value: Float) -> bytes:
    return struct.pack("<" + _FLOAT_FORMATS[value.code & 0x0F], value.value)


@dataclass(frozen=True, slots=True)
class String:
    """A NUL-terminated string (STRING, or HSTRING with ``hint=True``).

    Text is carried as Latin-1, one character per byte, so any byte string
    without a NUL round-trips; Pixy's own strings are ASCII.
    """

    text: str
    hint: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.text, str):
            raise ProtocolError(f"String.text must be a str, got {type(self.text).__name__}")
        if "\0" in self.text:
            raise ProtocolError(f"String.text must not contain NUL (it ends the string on the wire): {self.text!r}")
        if max(self.text, default="\0") > "\xff":
            raise ProtocolError(f"String.text must be Latin-1 (one byte per character), got {self.text!r}")

    @property
    def code(self) -> int:
        """STRING (0xA1) or HSTRING (0xE1)."""
        return TypeCode.HSTRING if self.hint else TypeCode.STRING


@dataclass(frozen=True, slots=True)
class Array:
    """An array (INTS8/16/32, FLTS32/64 and their HINT variants): ``data`` holds the elements' bytes, little-endian.

    Use :func:`ints8` and friends to build one from numbers, and
    :meth:`to_numpy` to read the elements.
    """

    code: int
    data: bytes

    def __post_init__(self) -> None:
        if self.code not in _ARRAY_CODES:
            raise ProtocolError(f"Array.code must be an array type code, got {_code_name(self.code)}")
        if not isinstance(self.data, bytes):
            if not isinstance(self.data, (bytearray, memoryview)):
                raise ProtocolError(f"Array.data must be bytes, got {type(self.data).__name__}")
            object.__setattr__(self, "data", bytes(self.data))
        if len(self.data) % self.size:
            raise ProtocolError(f"Array.data must be whole {self.size}-byte elements, got {len(self.data)} bytes")
        object.__setattr__(self, "code", TypeCode(self.code))

    def __repr__(self) -> str:
        data = repr(self.data) if len(self.data) <= 32 else f"{self.data[:16]!r}... ({len(self.data)} bytes)"
        return f"Array(TypeCode.{_code_name(self.code)}, {data})"

    @property
    def size(self) -> int:
        """Bytes per element."""
        return self.code & 0x0F

    @property
    def count(self) -> int:
        """Number of elements."""
        return len(self.data) // self.size

    def to_numpy(self, *, signed: bool = False) -> np.ndarray:
        """The elements as a read-only numpy array (unsigned integers unless ``signed``; floats as floats)."""
        dtype = _DTYPES[self.code & ~HINT]
        if signed and dtype[-2] == "u":
            dtype = dtype.replace("u", "i")
        result: np.ndarray = np.frombuffer(self.data, dtype)
        return result


Value: TypeAlias = Int | Float | String | Array


# --------------------------------------------------------------------------- constructors


def int8(value: int) -> Int:
    """An INT8 (or UINT8): -128..255."""
    return Int(TypeCode.INT8, value)


def int16(value: int) -> Int:
    """An INT16 (or UINT16): -32768..65535."""
    return Int(TypeCode.INT16, value)


def int32(value: int) -> Int:
    """An INT32 (or UINT32)."""
    return Int(TypeCode.INT32, value)


def float32(value: float) -> Float:
    """A FLT32."""
    return Float(TypeCode.FLT32, value)


def string(text: str) -> String:
    """A STRING."""
    return String(text)


def type_hint(fourcc: str | int) -> Int:
    """A TYPE_HINT: four ASCII characters (``"BA81"``) or the u32 itself."""
    if isinstance(fourcc, str):
        raw = fourcc.encode("latin-1", "replace")
        if len(fourcc) != 4 or len(raw) != 4:
            raise ProtocolError(f"fourcc must be 4 characters, got {fourcc!r}")
        fourcc = struct.unpack("<I", raw)[0]
    return Int(TypeCode.TYPE_HINT, fourcc)


def _int_array(code: int, values: bytes | bytearray | memoryview | Iterable[int]) -> Array:
    if isinstance(values, (bytes, bytearray, memoryview)) and code == TypeCode.INTS8:
        return Array(code, bytes(values))
    size = code & 0x0F
    try:
        items = np.asarray(list(values) if not isinstance(values, np.ndarray) else values)
    except (TypeError, ValueError) as exc:
        raise ProtocolError(f"values must be integers, got {values!r}") from exc
    if items.size and (items.dtype.kind not in "iub" or items.ndim != 1):
        raise ProtocolError(f"values must be a flat sequence of integers, got {items.dtype} of shape {items.shape}")
    bits = 8 * size
    if items.size and (items.min() < -(1 << (bits - 1)) or items.max() >= 1 << bits):
        raise ProtocolError(f"values must fit {_code_name(code)} elements ({-(1 << (bits - 1))}..{(1 << bits) - 1})")
    wire = items.astype(np.int64).astype({1: "u1", 2: "<u2", 4: "<u4"}[size], casting="unsafe")
    return Array(code, wire.tobytes())


def ints8(values: bytes | bytearray | memoryview | Iterable[int]) -> Array:
    """An INTS8 (or UINTS8) array from bytes or integers -128..255."""
    return _int_array(TypeCode.INTS8, values)


def ints16(values: Iterable[int]) -> Array:
    """An INTS16 (or UINTS16) array."""
    return _int_array(TypeCode.INTS16, values)


def ints32(values: Iterable[int]) -> Array:
    """An INTS32 (or UINTS32) array."""
    return _int_array(TypeCode.INTS32, values)


def _float_array(code: int, values: Iterable[float]) -> Array:
    try:
        items = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, np.float64)
    except (TypeError, ValueError) as exc:
        raise ProtocolError(f"values must be numbers, got {values!r}") from exc
    if items.ndim != 1:
        raise ProtocolError(f"values must be a flat sequence of numbers, got shape {items.shape}")
    dtype = "<f4" if code & 0x0F == 4 else "<f8"
    with np.errstate(over="raise", invalid="ignore"):
        try:
            wire = items.astype(dtype)
        except FloatingPointError:
            raise ProtocolError("values must fit float32 elements") from None
    return Array(code, wire.tobytes())


def floats32(values: Iterable[float]) -> Array:
    """A FLTS32 array."""
    return _float_array(TypeCode.FLTS32, values)


def floats64(values: Iterable[float]) -> Array:
    """A FLTS64 array (no camera sends or takes one; see the module docstring on alignment)."""
    return _float_array(TypeCode.FLTS64, values)


def hinted(value: Value) -> Value:
    """The same value with the hint flag (0x40) set: HINT8, HSTRING, HINTS8, ...

    A TYPE_HINT already carries it.
    """
    if isinstance(value, String):
        return String(value.text, hint=True)
    if isinstance(value, Int):
        return value if value.code == TypeCode.TYPE_HINT else Int(value.code | HINT, value.value)
    if isinstance(value, Float):
        return Float(value.code | HINT, value.value)
    if isinstance(value, Array):
        return Array(value.code | HINT, value.data)
    raise ProtocolError(f"value must be a Chirp value, got {type(value).__name__}")


def slots(values: Sequence[Value]) -> int:
    """Argument slots ``values`` take (an array takes two)."""
    return sum(2 if isinstance(v, Array) else 1 for v in values)


# --------------------------------------------------------------------------- the wire


def _aligned(pos: int, size: int, origin: int) -> int:
    # The first offset after pos that is a multiple of size, counted from origin.
    after = pos + 1
    return after + (origin - after) % size


def encode_values(values: Sequence[Value], start: int, *, align8: Align8 = "sender") -> bytes:
    """The bytes of ``values`` laid out from absolute offset ``start`` (see the module docstring).

    Raises
    ------
    ProtocolError
        A value that is no Chirp value, or a FLT64 scalar (upstream cannot
        send one either).

    Examples
    --------
    >>> encode_values([int16(64), int8(0)], 12).hex(" ")  # INIT's arguments
    '02 02 40 00 01 00'
    >>> encode_values([int32(3700)], 0).hex(" ")  # a parameter blob
    '04 04 04 04 74 0e 00 00'
    """
    out = bytearray()
    origin = 0 if align8 == "sender" else start
    for value in values:
        p = start + len(out)
        if isinstance(value, String):
            out.append(value.code)
            out += value.text.encode("latin-1")
            out.append(0)
        elif isinstance(value, (Int, Float)):
            size = value.code & 0x0F
            if isinstance(value, Float) and size == 8:
                raise ProtocolError("a FLT64 scalar cannot be sent (upstream vserialize refuses it); use floats64")
            v = _aligned(p, size, origin if size == 8 else 0)
            out += bytes([value.code]) * (v - p)
            if isinstance(value, Int):
                out += struct.pack("<" + _INT_FORMATS[size], value.value)
            else:
                out += struct.pack("<f", value.value)
        elif isinstance(value, Array):
            c = _aligned(p, 4, 0)
            d = c + 4
            d += (origin - d) % value.size if value.size == 8 else 0
            out += bytes([value.code]) * (c - p)
            out += struct.pack("<I", value.count)
            out += bytes(d - c - 4)  # 8-byte elements only: padding between count and data
            out += value.data
        else:
            raise ProtocolError(f"values must be Chirp values (Int, Float, String, Array), got {type(value).__name__}")
    return bytes(out)


def decode_values(
    data: bytes | bytearray | memoryview, start: int, *, align8: Align8 = "sender", origin8: int | None = None
) -> tuple[Value, ...]:
    """The values in ``data``, which begins at absolute offset ``start``; every byte must belong to a value.

    ``origin8`` overrides where 8-byte alignment counts from with
    ``align8="receiver"`` (default ``start``; a response's receiver counts
    from 8, not 16).

    Raises
    ------
    ProtocolError
        An unknown type code, a string without its NUL, an array or a
        scalar running past the end.

    Examples
    --------
    >>> decode_values(bytes.fromhex("01 0f 81 81 02 00 00 00 aa bb"), 16)
    (Int(TypeCode.INT8, 15), Array(TypeCode.INTS8, b'\\xaa\\xbb'))
    """
    view = data if isinstance(data, (bytes, bytearray)) else bytes(data)
    n = len(view)
    origin = 0 if align8 == "sender" else (start if origin8 is None else origin8)
    values: list[Value] = []
    i = 0
    while i < n:
        p = start + i
        code = view[i]
        if code in _STRING_CODES:
            end = view.find(0, i + 1)
            if end < 0:
                raise ProtocolError(f"a string at offset {p} has no terminating NUL")
            values.append(String(bytes(view[i + 1 : end]).decode("latin-1"), hint=code == TypeCode.HSTRING))
            i = end + 1
        elif code in _INT_CODES or code in _FLOAT_CODES:
            size = code & 0x0F
            v = _aligned(p, size, origin if size == 8 else 0) - start
            if v + size > n:
                raise ProtocolError(f"a {_code_name(code)} at offset {p} runs past the end of the message")
            raw = bytes(view[v : v + size])
            if code in _INT_CODES:
                values.append(Int(code, struct.unpack("<" + _INT_FORMATS[size], raw)[0]))
            else:
                values.append(Float(code, struct.unpack("<" + _FLOAT_FORMATS[size], raw)[0]))
            i = v + size
        elif code in _ARRAY_CODES:
            size = code & 0x0F
            c = _aligned(p, 4, 0) - start
            if c + 4 > n:
                raise ProtocolError(f"a {_code_name(code)} at offset {p} has no room for its count")
            count = struct.unpack_from("<I", view, c)[0]
            d = c + 4
            if size == 8:
                d += (origin - (start + d)) % 8
            end = d + count * size
            if end > n:
                raise ProtocolError(
                    f"a {_code_name(code)} at offset {p} claims {count} elements, more than the message holds"
                )
            values.append(Array(code, bytes(view[d:end])))
            i = end
        else:
            raise ProtocolError(f"unknown value type code {_code_name(code)} at offset {p}")
    return tuple(values)
