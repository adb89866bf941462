"""Pixy2 line tracking's packets: getFeatures and its reply (vectors, intersections, barcodes) and
the line program's setters, each a frozen dataclass.

Data flow: as in ``_pixy2_packets`` (fields checked when a packet or one of
its parts is made; ``_payload``, ``_length_ok``, ``_parse``, which builds
parts and replies without checking them again);
a getFeatures reply's payload is a list of ``u8 type, u8 length, items``
records (:class:`Feature` types). :mod:`pyxy.protocol.pixy2` re-exports every
public name. Line coordinates are on Pixy2's 79x52 line grid; angles are in
degrees, 0 straight up the image, +90 left, -90 right.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum, IntFlag
from typing import ClassVar

from pyxy._validate import check_int
from pyxy.errors import ProtocolError
from pyxy.protocol._common import constructor
from pyxy.protocol._pixy2_packets import MAX_PAYLOAD, Packet, PacketType, Reply, Request, _Fixed

__all__ = [
    "Barcode",
    "Branch",
    "Feature",
    "FeatureRequest",
    "FeaturesReply",
    "GetFeatures",
    "Intersection",
    "LineMode",
    "ReverseVector",
    "SetDefaultTurn",
    "SetMode",
    "SetNextTurn",
    "SetVector",
    "Vector",
    "VectorFlag",
]


class FeatureRequest(IntEnum):
    """Which line features getFeatures asks for (Pixy2Line.h)."""

    LINE_GET_MAIN_FEATURES = 0x00  # the primary vector and what it meets
    LINE_GET_ALL_FEATURES = 0x01  # everything detected


class Feature(IntFlag):
    """Line feature kinds: getFeatures' feature map bits and the reply's TLV types (Pixy2Line.h)."""

    LINE_VECTOR = 0x01
    LINE_INTERSECTION = 0x02
    LINE_BARCODE = 0x04
    LINE_ALL_FEATURES = 0x07


class LineMode(IntFlag):
    """setMode bits (Pixy2Line.h ``LINE_MODE_*``)."""

    LINE_MODE_TURN_DELAYED = 0x01
    LINE_MODE_MANUAL_SELECT_VECTOR = 0x02
    LINE_MODE_WHITE_LINE = 0x80


class VectorFlag(IntFlag):
    """Bits of a vector's flags (Pixy2Line.h ``LINE_FLAG_*``)."""

    LINE_FLAG_INVALID = 0x02
    LINE_FLAG_INTERSECTION_PRESENT = 0x04


_MAX_BRANCHES = 6  # Pixy2Line.h LINE_MAX_INTERSECTION_LINES
_INTERSECTION = struct.Struct("<4B" + "BBh" * _MAX_BRANCHES)  # 28 bytes


@dataclass(frozen=True, slots=True)
class GetFeatures(_Fixed, Request):
    """Ask for line features of the latest frame.

    Attributes
    ----------
    request:
        :class:`FeatureRequest`: 0 the main features, 1 all of them.
    features:
        Which kinds (:class:`Feature` bits: 1 vectors, 2 intersections, 4 barcodes).
    """

    TYPE: ClassVar[PacketType] = PacketType.LINE_REQUEST_GET_FEATURES
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<BB")
    _LIMITS: ClassVar[dict[str, tuple[int, int]]] = {"request": (0, 1)}
    request: int = 0  # FeatureRequest.LINE_GET_MAIN_FEATURES
    features: int = 0x07  # Feature.LINE_ALL_FEATURES


@dataclass(frozen=True, slots=True)
class Vector:
    """A line segment on the 79x52 grid: tail (x0, y0) to head (x1, y1), tracking index, :class:`VectorFlag` bits."""

    x0: int
    y0: int
    x1: int
    y1: int
    index: int
    flags: int = 0

    def __post_init__(self) -> None:
        _vector_bytes(None, self)


@dataclass(frozen=True, slots=True)
class Branch:
    """A line leaving an intersection: the vector's tracking index and its angle in degrees (0 up, +90 left)."""

    index: int
    angle: int

    def __post_init__(self) -> None:
        check_int(self.index, "Branch.index", minimum=0, maximum=0xFF, error=ProtocolError)
        check_int(self.angle, "Branch.angle", minimum=-0x8000, maximum=0x7FFF, error=ProtocolError)


@dataclass(frozen=True, slots=True)
class Intersection:
    """Where lines meet, on the 79x52 grid; ``branches`` (at most 6) sorted by angle."""

    x: int
    y: int
    branches: tuple[Branch, ...] = ()

    def __post_init__(self) -> None:
        _intersection_bytes(None, self)


@dataclass(frozen=True, slots=True)
class Barcode:
    """A barcode on the 79x52 grid: its ``code`` (0..15) and flags."""

    x: int
    y: int
    flags: int
    code: int

    def __post_init__(self) -> None:
        _barcode_bytes(None, self)


@dataclass(frozen=True, slots=True)
class FeaturesReply(Reply):
    """The getFeatures answer: vectors, intersections and barcodes; all empty when nothing is tracked."""

    TYPE: ClassVar[PacketType] = PacketType.LINE_RESPONSE_GET_FEATURES
    vectors: tuple[Vector, ...] = ()
    intersections: tuple[Intersection, ...] = ()
    barcodes: tuple[Barcode, ...] = ()

    def __post_init__(self) -> None:
        self._payload()

    def _payload(self) -> bytes:
        parts = []
        for kind, body in (
            (Feature.LINE_VECTOR, b"".join(_vector_bytes(i, v) for i, v in enumerate(self.vectors))),
            (Feature.LINE_INTERSECTION, b"".join(_intersection_bytes(i, x) for i, x in enumerate(self.intersections))),
            (Feature.LINE_BARCODE, b"".join(_barcode_bytes(i, b) for i, b in enumerate(self.barcodes))),
        ):
            if len(body) > MAX_PAYLOAD - 2:
                raise ProtocolError(f"the {kind.name} features take {len(body)} bytes; at most 253 fit a payload")
            if body:
                parts.append(bytes((kind, len(body))) + body)
        payload = b"".join(parts)
        if len(payload) > MAX_PAYLOAD:
            raise ProtocolError(f"the features take {len(payload)} bytes; a payload holds at most {MAX_PAYLOAD}")
        return payload

    @classmethod
    def _length_ok(cls, length: int) -> bool:
        return True

    @classmethod
    def _parse(cls, payload: bytes) -> Packet | None:
        vectors: list[Vector] = []
        intersections: list[Intersection] = []
        barcodes: list[Barcode] = []
        offset = 0
        while offset < len(payload):
            if offset + 2 > len(payload):
                return None
            kind, size = payload[offset], payload[offset + 1]
            body = payload[offset + 2 : offset + 2 + size]
            if len(body) != size:
                return None
            if kind == Feature.LINE_VECTOR and size % 6 == 0:
                vectors += (_make_vector(*body[i : i + 6]) for i in range(0, size, 6))
            elif kind == Feature.LINE_INTERSECTION and size % _INTERSECTION.size == 0:
                for i in range(0, size, _INTERSECTION.size):
                    fields = _INTERSECTION.unpack_from(body, i)
                    x, y, count = fields[:3]
                    if count > _MAX_BRANCHES:
                        return None
                    branches = tuple(_make_branch(fields[4 + 3 * k], fields[6 + 3 * k]) for k in range(count))
                    intersections.append(_make_intersection(x, y, branches))
            elif kind == Feature.LINE_BARCODE and size % 4 == 0:
                barcodes += (_make_barcode(*body[i : i + 4]) for i in range(0, size, 4))
            else:
                return None  # an unknown kind or a ragged length: not a reply Pixy2 sends
            offset += 2 + size
        return _make_features(tuple(vectors), tuple(intersections), tuple(barcodes))


# The parser's constructors: the fields come from bytes of the wire, so they fit it.
_make_vector = constructor(Vector)
_make_branch = constructor(Branch)
_make_intersection = constructor(Intersection)
_make_barcode = constructor(Barcode)
_make_features: Callable[..., FeaturesReply] = constructor(FeaturesReply)


def _vector_bytes(i: int | None, vector: Vector) -> bytes:
    names = ("x0", "y0", "x1", "y1", "index", "flags")
    where = "Vector" if i is None else f"vectors[{i}]"
    return bytes(
        check_int(getattr(vector, name), f"{where}.{name}", minimum=0, maximum=0xFF, error=ProtocolError)
        for name in names
    )


def _intersection_bytes(i: int | None, intersection: Intersection) -> bytes:
    where = "Intersection" if i is None else f"intersections[{i}]"
    x = check_int(intersection.x, f"{where}.x", minimum=0, maximum=0xFF, error=ProtocolError)
    y = check_int(intersection.y, f"{where}.y", minimum=0, maximum=0xFF, error=ProtocolError)
    branches = tuple(intersection.branches)
    if len(branches) > _MAX_BRANCHES:
        raise ProtocolError(f"{where} has {len(branches)} branches; at most {_MAX_BRANCHES} fit")
    words: list[int] = []
    for k, branch in enumerate(branches):
        at = f"{where}.branches[{k}]"
        words += (check_int(branch.index, f"{at}.index", minimum=0, maximum=0xFF, error=ProtocolError), 0)
        words.append(check_int(branch.angle, f"{at}.angle", minimum=-0x8000, maximum=0x7FFF, error=ProtocolError))
    words += (0, 0, 0) * (_MAX_BRANCHES - len(branches))  # unused branches are zero
    return _INTERSECTION.pack(x, y, len(branches), 0, *words)


def _barcode_bytes(i: int | None, barcode: Barcode) -> bytes:
    names = ("x", "y", "flags", "code")
    where = "Barcode" if i is None else f"barcodes[{i}]"
    return bytes(
        check_int(getattr(barcode, name), f"{where}.{name}", minimum=0, maximum=0xFF, error=ProtocolError)
        for name in names
    )


@dataclass(frozen=True, slots=True)
class SetMode(_Fixed, Request):
    """Set line-tracking options (:class:`LineMode` bits: turn delayed, manual vector select, white line)."""

    TYPE: ClassVar[PacketType] = PacketType.LINE_REQUEST_SET_MODE
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<B")
    mode: int


@dataclass(frozen=True, slots=True)
class SetVector(_Fixed, Request):
    """Make the vector with this tracking index the primary one (manual vector select mode)."""

    TYPE: ClassVar[PacketType] = PacketType.LINE_REQUEST_SET_VECTOR
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<B")
    index: int


@dataclass(frozen=True, slots=True)
class SetNextTurn(_Fixed, Request):
    """Take the branch nearest ``angle`` degrees at the next intersection (0 straight on, +90 left, -90 right)."""

    TYPE: ClassVar[PacketType] = PacketType.LINE_REQUEST_SET_NEXT_TURN_ANGLE
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<h")
    angle: int


@dataclass(frozen=True, slots=True)
class SetDefaultTurn(_Fixed, Request):
    """The branch angle to take at intersections when no next turn is set."""

    TYPE: ClassVar[PacketType] = PacketType.LINE_REQUEST_SET_DEFAULT_TURN_ANGLE
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<h")
    angle: int


@dataclass(frozen=True, slots=True)
class ReverseVector(_Fixed, Request):
    """Swap the primary vector's head and tail (ERROR -1 when there is no primary vector)."""

    TYPE: ClassVar[PacketType] = PacketType.LINE_REQUEST_REVERSE_VECTOR
