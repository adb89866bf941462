"""Pixy2 packets other than line tracking's: the wire constants, the packet base classes, and every
general, colour-tracking (CCC) and video request and reply, each a frozen dataclass.

Data flow: a packet is checked when it is made (``GetBlocks(max_blocks=1000)``
raises ProtocolError naming the field, as h11's events do), so every packet
that exists fits the wire; ``packet._payload()`` then gives the payload bytes.
``cls._length_ok(length)`` says whether a header can belong to the type, and
``cls._parse(payload)`` makes the packet back or None, through a constructor
that skips the checks (:func:`~pyxy.protocol._common.constructor`): the bytes
fit the wire format already, and the parser's ranges are checked there.
:mod:`pyxy.protocol.pixy2` frames payloads with headers and re-exports every
public name; line tracking's packets are in ``_pixy2_line``.
"""

from __future__ import annotations

import dataclasses
import struct
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from enum import IntEnum, IntFlag
from typing import Any, ClassVar, TypeVar

import numpy as np

from pyxy._validate import check_bool, check_int
from pyxy.blocks import BLOCK_DTYPE, Block, Blocks
from pyxy.errors import ProtocolError
from pyxy.protocol._common import BlockRows, constructor, new_block_array

__all__ = [
    "BLOCKS_WIRE_DTYPE",
    "MAX_BLOCKS_PER_REPLY",
    "RCS_MAX_POS",
    "BlocksReply",
    "ChangeProg",
    "ErrorCode",
    "ErrorReply",
    "GetBlocks",
    "GetFPS",
    "GetRGB",
    "GetResolution",
    "GetVersion",
    "Packet",
    "PacketType",
    "Reply",
    "Request",
    "ResolutionReply",
    "ResultReply",
    "SetCameraBrightness",
    "SetLED",
    "SetLamp",
    "SetServos",
    "Sigmap",
    "Sync",
    "VersionReply",
]


class Sync(IntEnum):
    """The 16-bit packet syncs, sent low byte first (TPixy2.h; serial.h ``SER_SYNC_*``)."""

    PIXY_NO_CHECKSUM_SYNC = 0xC1AE  # "ae c1": no checksum follows the length
    PIXY_CHECKSUM_SYNC = 0xC1AF  # "af c1": a u16 payload checksum follows the length


class PacketType(IntEnum):
    """Packet types: a reply is its request + 1; setters answer RESULT, failures ERROR."""

    # TPixy2.h (the firmware's serial.h has most of them as SER_TYPE_*)
    PIXY_TYPE_RESPONSE_RESULT = 0x01
    PIXY_TYPE_REQUEST_CHANGE_PROG = 0x02
    PIXY_TYPE_RESPONSE_ERROR = 0x03
    PIXY_TYPE_REQUEST_RESOLUTION = 0x0C
    PIXY_TYPE_RESPONSE_RESOLUTION = 0x0D
    PIXY_TYPE_REQUEST_VERSION = 0x0E
    PIXY_TYPE_RESPONSE_VERSION = 0x0F
    PIXY_TYPE_REQUEST_BRIGHTNESS = 0x10
    PIXY_TYPE_REQUEST_SERVO = 0x12
    PIXY_TYPE_REQUEST_LED = 0x14
    PIXY_TYPE_REQUEST_LAMP = 0x16
    PIXY_TYPE_REQUEST_FPS = 0x18
    # Pixy2CCC.h (colour connected components)
    CCC_REQUEST_BLOCKS = 0x20
    CCC_RESPONSE_BLOCKS = 0x21
    # Pixy2Line.h
    LINE_REQUEST_GET_FEATURES = 0x30
    LINE_RESPONSE_GET_FEATURES = 0x31
    LINE_REQUEST_SET_MODE = 0x36
    LINE_REQUEST_SET_VECTOR = 0x38
    LINE_REQUEST_SET_NEXT_TURN_ANGLE = 0x3A
    LINE_REQUEST_SET_DEFAULT_TURN_ANGLE = 0x3C
    LINE_REQUEST_REVERSE_VECTOR = 0x3E
    # Pixy2Video.h
    VIDEO_REQUEST_GET_RGB = 0x70


class ErrorCode(IntEnum):
    """What an ERROR reply says (firmware serial.h ``SER_ERROR_*``).

    The Arduino library reuses -3 and -4 for its own checksum error and
    timeout (``PIXY_RESULT_CHECKSUM_ERROR``, ``PIXY_RESULT_TIMEOUT``); from
    the device they mean what is named here, and pyxy never mixes the two.
    """

    SER_ERROR_GENERAL = -1  # general failure (reverseVector without a primary vector)
    SER_ERROR_BUSY = -2  # getBlocks/getFeatures: no new frame yet, ask again
    SER_ERROR_INVALID_REQUEST = -3
    SER_ERROR_TYPE_UNSUPPORTED = -4  # the running program does not serve this request
    SER_ERROR_BUTTON_OVERRIDE = -5  # the user holds the button
    SER_ERROR_PROG_CHANGING = -6  # the program is changing; ask again


class Sigmap(IntFlag):
    """getBlocks signature map bits (Pixy2CCC.h ``CCC_SIG*``): bit n-1 selects signature n."""

    CCC_SIG1 = 0x01
    CCC_SIG2 = 0x02
    CCC_SIG3 = 0x04
    CCC_SIG4 = 0x08
    CCC_SIG5 = 0x10
    CCC_SIG6 = 0x20
    CCC_SIG7 = 0x40
    CCC_COLOR_CODES = 0x80
    CCC_SIG_ALL = 0xFF


#: Servo positions run 0..1000 (TPixy2.h ``PIXY_RCS_MAX_POS``).
RCS_MAX_POS = 1000
#: 14-byte blocks that fit one 255-byte payload.
MAX_BLOCKS_PER_REPLY = 18
#: One block of a getBlocks reply as it is on the wire.
BLOCKS_WIRE_DTYPE = np.dtype(
    [
        ("signature", "<u2"),
        ("x", "<u2"),
        ("y", "<u2"),
        ("width", "<u2"),
        ("height", "<u2"),
        ("angle", "<i2"),
        ("index", "u1"),
        ("age", "u1"),
    ]
)
_BLOCK_SIZE = BLOCKS_WIRE_DTYPE.itemsize  # 14
MAX_PAYLOAD = 255  # bytes: the header's length is one byte
_PROG_NAME_SIZE = 33  # TPixy2.h PIXY_MAX_PROGNAME
_FIRMWARE_TYPE_SIZE = 10
_RANGES = {
    "B": (0, 0xFF),
    "b": (-0x80, 0x7F),
    "H": (0, 0xFFFF),
    "h": (-0x8000, 0x7FFF),
    "i": (-(1 << 31), (1 << 31) - 1),
}


_P = TypeVar("_P")


class Packet:
    """Base of every Pixy2 packet: a frozen dataclass with a ``TYPE``.

    ``encode(packet)`` gives its bytes; :class:`Parser` gives packets back.
    """

    __slots__ = ()
    TYPE: ClassVar[PacketType]

    def _payload(self) -> bytes:
        """The payload bytes; raises ProtocolError for a field that does not fit."""
        raise NotImplementedError

    @classmethod
    def _length_ok(cls, length: int) -> bool:
        """Whether a header's payload length can belong to this type."""
        raise NotImplementedError

    @classmethod
    def _parse(cls, payload: bytes) -> Packet | None:
        """The packet in ``payload`` (of an accepted length), or None if it is malformed."""
        raise NotImplementedError


class Request(Packet):
    """A packet a host sends to Pixy2."""

    __slots__ = ()


class Reply(Packet):
    """A packet Pixy2 sends back."""

    __slots__ = ()


_FIELDS: dict[type, list[tuple[str, tuple[int, int]]]] = {}  # _Fixed._fields, by class
_TRUSTED: dict[type, Callable[..., Any]] = {}  # constructors that skip the checks, by class


def _trusted(cls: type[_P]) -> Callable[..., _P]:
    # cls(*fields) without __post_init__'s checks, for fields a parser has checked.
    make = _TRUSTED.get(cls)
    if make is None:
        make = _TRUSTED[cls] = constructor(cls) if dataclasses.fields(cls) else (lambda: object.__new__(cls))  # type: ignore[arg-type]
    return make


class _Fixed(Packet):
    # A packet whose payload is one struct: its dataclass fields in order,
    # each within the range of its format character or of _LIMITS, checked
    # when the packet is made.
    __slots__ = ()
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<")
    _LIMITS: ClassVar[dict[str, tuple[int, int]]] = {}

    @classmethod
    def _fields(cls) -> list[tuple[str, tuple[int, int]]]:
        fields = _FIELDS.get(cls)
        if fields is None:
            chars = cls._FORMAT.format.lstrip("<").replace("x", "")  # pad bytes have no field
            names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
            fields = [(name, cls._LIMITS.get(name, _RANGES[char])) for name, char in zip(names, chars, strict=True)]
            _FIELDS[cls] = fields
        return fields

    def __post_init__(self) -> None:
        kind = type(self).__name__
        for name, (low, high) in self._fields():
            check_int(getattr(self, name), f"{kind}.{name}", minimum=low, maximum=high, error=ProtocolError)

    def _payload(self) -> bytes:
        return self._FORMAT.pack(*[int(getattr(self, name)) for name, _ in self._fields()])

    @classmethod
    def _length_ok(cls, length: int) -> bool:
        return length == cls._FORMAT.size

    @classmethod
    def _parse(cls, payload: bytes) -> Packet | None:
        values = cls._FORMAT.unpack(payload)
        for value, (_, (low, high)) in zip(values, cls._fields(), strict=True):
            if not low <= value <= high:
                return None
        return _trusted(cls)(*values)


@dataclass(frozen=True, slots=True)
class ResultReply(_Fixed, Reply):
    """RESULT: the answer to a setter (0 = done), to getFPS (frames per second) or getRGB.

    For getRGB, ``value`` is ``r << 16 | g << 8 | b``; a negative value is an
    error code from the running program.
    """

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_RESPONSE_RESULT
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<i")
    value: int


@dataclass(frozen=True, slots=True)
class ErrorReply(_Fixed, Reply):
    """ERROR: the request failed on the device; ``code`` is an :class:`ErrorCode` when known."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_RESPONSE_ERROR
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<b")
    code: int

    @classmethod
    def _parse(cls, payload: bytes) -> Packet | None:
        (code,) = cls._FORMAT.unpack(payload)
        try:
            return _trusted(cls)(ErrorCode(code))
        except ValueError:
            return _trusted(cls)(code)


@dataclass(frozen=True, slots=True)
class ChangeProg(Request):
    """Switch the running program; Pixy2 picks the first whose name starts with ``name`` ("line", "color_connected")."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_REQUEST_CHANGE_PROG
    name: str

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isascii() or "\0" in self.name:
            raise ProtocolError(f"ChangeProg.name must be ASCII text without NUL, got {self.name!r}")
        if len(self.name) > _PROG_NAME_SIZE:
            raise ProtocolError(f"ChangeProg.name must be at most {_PROG_NAME_SIZE} bytes, got {len(self.name)}")

    def _payload(self) -> bytes:
        return self.name.encode("ascii").ljust(_PROG_NAME_SIZE, b"\0")  # the Arduino library always sends 33 bytes

    @classmethod
    def _length_ok(cls, length: int) -> bool:
        return length <= _PROG_NAME_SIZE

    @classmethod
    def _parse(cls, payload: bytes) -> Packet | None:
        raw = payload.split(b"\0", 1)[0]
        return _trusted(cls)(raw.decode("ascii")) if raw.isascii() else None


@dataclass(frozen=True, slots=True)
class GetResolution(_Fixed, Request):
    """Ask for the frame size of the running program (the payload is one 0 byte)."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_REQUEST_RESOLUTION
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<x")


@dataclass(frozen=True, slots=True)
class ResolutionReply(_Fixed, Reply):
    """The frame size in pixels: 316x208 for colour tracking and video, 79x52 for line tracking."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_RESPONSE_RESOLUTION
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<HH")
    width: int
    height: int


@dataclass(frozen=True, slots=True)
class GetVersion(_Fixed, Request):
    """Ask for the hardware and firmware versions."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_REQUEST_VERSION


@dataclass(frozen=True, slots=True)
class VersionReply(Reply):
    """Hardware and firmware versions; ``firmware_type`` is up to 10 ASCII characters ("general")."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_RESPONSE_VERSION
    _FORMAT: ClassVar[struct.Struct] = struct.Struct(f"<HBBH{_FIRMWARE_TYPE_SIZE}s")
    hardware: int
    firmware_major: int
    firmware_minor: int
    firmware_build: int
    firmware_type: str

    def __post_init__(self) -> None:
        self._values()

    def _values(self) -> tuple[int, int, int, int, bytes]:
        hardware = check_int(self.hardware, "VersionReply.hardware", minimum=0, maximum=0xFFFF, error=ProtocolError)
        major = check_int(
            self.firmware_major, "VersionReply.firmware_major", minimum=0, maximum=0xFF, error=ProtocolError
        )
        minor = check_int(
            self.firmware_minor, "VersionReply.firmware_minor", minimum=0, maximum=0xFF, error=ProtocolError
        )
        build = check_int(
            self.firmware_build, "VersionReply.firmware_build", minimum=0, maximum=0xFFFF, error=ProtocolError
        )
        kind = self.firmware_type
        if not isinstance(kind, str) or not kind.isascii() or "\0" in kind or len(kind) > _FIRMWARE_TYPE_SIZE:
            raise ProtocolError(f"VersionReply.firmware_type must be up to 10 ASCII characters, got {kind!r}")
        return hardware, major, minor, build, kind.encode("ascii")

    def _payload(self) -> bytes:
        return self._FORMAT.pack(*self._values())

    @classmethod
    def _length_ok(cls, length: int) -> bool:
        return length == cls._FORMAT.size

    @classmethod
    def _parse(cls, payload: bytes) -> Packet | None:
        hardware, major, minor, build, raw = cls._FORMAT.unpack(payload)
        kind = raw.split(b"\0", 1)[0]
        return _trusted(cls)(hardware, major, minor, build, kind.decode("ascii")) if kind.isascii() else None


@dataclass(frozen=True, slots=True)
class SetCameraBrightness(_Fixed, Request):
    """Set the camera's brightness (exposure), 0..255."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_REQUEST_BRIGHTNESS
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<B")
    brightness: int


@dataclass(frozen=True, slots=True)
class SetServos(_Fixed, Request):
    """Move the pan (servo 0) and tilt (servo 1) servos, 0..1000 each (500 is the centre)."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_REQUEST_SERVO
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<HH")
    _LIMITS: ClassVar[dict[str, tuple[int, int]]] = {"pan": (0, RCS_MAX_POS), "tilt": (0, RCS_MAX_POS)}
    pan: int
    tilt: int


@dataclass(frozen=True, slots=True)
class SetLED(_Fixed, Request):
    """Set the RGB LED's colour, 0..255 per channel."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_REQUEST_LED
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<BBB")
    red: int
    green: int
    blue: int


@dataclass(frozen=True, slots=True)
class SetLamp(_Fixed, Request):
    """Switch the lamps: ``upper`` the two white LEDs, ``lower`` the RGB LED at full white (0 off, 1 on)."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_REQUEST_LAMP
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<BB")
    upper: int
    lower: int


@dataclass(frozen=True, slots=True)
class GetFPS(_Fixed, Request):
    """Ask for the frame rate; the answer is a :class:`ResultReply`."""

    TYPE: ClassVar[PacketType] = PacketType.PIXY_TYPE_REQUEST_FPS


@dataclass(frozen=True, slots=True)
class GetBlocks(_Fixed, Request):
    """Ask for the blocks of the latest frame.

    Attributes
    ----------
    sigmap:
        Which signatures (:class:`Sigmap`: bit n-1 for signature n, 0x80
        colour codes, 0xff all).
    max_blocks:
        At most this many blocks, largest first (255: all that fit).
    """

    TYPE: ClassVar[PacketType] = PacketType.CCC_REQUEST_BLOCKS
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<BB")
    sigmap: int = 0xFF  # Sigmap.CCC_SIG_ALL
    max_blocks: int = 0xFF


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class BlocksReply(BlockRows, Reply):
    """The getBlocks answer: the blocks of one frame, largest first.

    Attributes
    ----------
    array:
        The blocks as a read-only ``BLOCK_DTYPE`` array; :attr:`blocks` gives
        them as :class:`pyxy.Block` objects with signature, x, y, width,
        height, angle (non-zero only for colour codes), index (tracking id)
        and age (frames tracked, at most 255). ``BlocksReply.from_blocks(blocks)``
        makes a reply from Block objects, for example a pipeline's result;
        a block's unknown index or age is sent as 0.
    """

    TYPE: ClassVar[PacketType] = PacketType.CCC_RESPONSE_BLOCKS
    array: np.ndarray

    def __init__(self, blocks: Blocks | Iterable[Block] | np.ndarray = (), *, array: np.ndarray | None = None) -> None:
        if array is not None:
            blocks = array
        if isinstance(blocks, Blocks):
            rows = blocks.array
        elif isinstance(blocks, np.ndarray):
            rows = Blocks(blocks).array  # a BLOCK_DTYPE array (ParameterError for another), read-only
        else:
            rows = Blocks.from_blocks(blocks).array
        _wire_rows(rows)
        object.__setattr__(self, "array", rows)

    def _payload(self) -> bytes:
        pack = _WIRE_BLOCK.pack
        return b"".join([pack(*row) for row in _wire_rows(self.array)])

    @classmethod
    def _length_ok(cls, length: int) -> bool:
        return length % _BLOCK_SIZE == 0

    @classmethod
    def _parse(cls, payload: bytes) -> Packet | None:
        return cls(_blocks_array(payload))


_make_blocks_reply = constructor(BlocksReply)  # BlocksReply(array), faster, unchecked
_WIRE_BLOCK = struct.Struct("<5HhBB")
_NAMES = BLOCK_DTYPE.names or ()
_SIG, _X, _Y, _W, _H, _ANGLE, _INDEX, _AGE = (
    _NAMES.index(name) for name in ("signature", "x", "y", "width", "height", "angle", "index", "age")
)


def _wire_rows(rows: np.ndarray) -> list[tuple[int, ...]]:
    # The blocks as wire tuples (signature, x, y, width, height, angle, index, age), checked: what one
    # getBlocks reply can carry; the first block at fault is named. A Python loop: a reply holds at
    # most 18 blocks, for which it is faster than numpy's per-call overhead.
    if len(rows) > MAX_BLOCKS_PER_REPLY:
        raise ProtocolError(f"a getBlocks reply holds at most {MAX_BLOCKS_PER_REPLY} blocks, got {len(rows)}")
    out: list[tuple[int, ...]] = []
    for i, row in enumerate(rows.tolist()):
        signature, x, y, width, height, angle = row[_SIG], row[_X], row[_Y], row[_W], row[_H], row[_ANGLE]
        index, age = max(row[_INDEX], 0), max(row[_AGE], 0)  # -1: unknown, sent as 0
        if not (
            0 <= signature <= 0xFFFF
            and 0 <= x <= 0xFFFF
            and 0 <= y <= 0xFFFF
            and 0 <= width <= 0xFFFF
            and 0 <= height <= 0xFFFF
            and -0x8000 <= angle <= 0x7FFF
            and not (angle and 1 <= signature <= 7)
            and index <= 0xFF
            and age <= 0xFF
        ):
            _block_bytes(i, Blocks(rows)[i])  # raises, naming the field
        out.append((signature, x, y, width, height, angle, index, age))
    return out


def _block_bytes(i: int, block: Block) -> bytes:
    signature = check_int(block.signature, f"blocks[{i}].signature", minimum=0, maximum=0xFFFF, error=ProtocolError)
    if 1 <= signature <= 7 and block.angle:
        raise ProtocolError(
            f"blocks[{i}] has signature {signature} (a normal block, 1..7), which Pixy2 sends with angle 0, "
            f"but angle={block.angle!r}; only colour codes (signature > 7) carry an angle"
        )
    return _WIRE_BLOCK.pack(
        signature,
        check_int(block.x, f"blocks[{i}].x", minimum=0, maximum=0xFFFF, error=ProtocolError),
        check_int(block.y, f"blocks[{i}].y", minimum=0, maximum=0xFFFF, error=ProtocolError),
        check_int(block.width, f"blocks[{i}].width", minimum=0, maximum=0xFFFF, error=ProtocolError),
        check_int(block.height, f"blocks[{i}].height", minimum=0, maximum=0xFFFF, error=ProtocolError),
        check_int(block.angle, f"blocks[{i}].angle", minimum=-0x8000, maximum=0x7FFF, error=ProtocolError),
        0
        if block.index is None
        else check_int(block.index, f"blocks[{i}].index", minimum=0, maximum=0xFF, error=ProtocolError),
        0
        if block.age is None
        else check_int(block.age, f"blocks[{i}].age", minimum=0, maximum=0xFF, error=ProtocolError),
    )


def _blocks_array(data: bytes | np.ndarray) -> np.ndarray:
    # Concatenated 14-byte wire blocks (or their BLOCKS_WIRE_DTYPE view) -> a read-only BLOCK_DTYPE array.
    wire = data if isinstance(data, np.ndarray) else np.frombuffer(data, BLOCKS_WIRE_DTYPE)
    array = new_block_array(len(wire))
    for name in BLOCKS_WIRE_DTYPE.names or ():
        array[name] = wire[name]
    array.setflags(write=False)
    return array


@dataclass(frozen=True, slots=True)
class GetRGB(Request):
    """Ask for the colour at (x, y), averaged over a 5x5 patch; ``saturate`` scales it to full brightness."""

    TYPE: ClassVar[PacketType] = PacketType.VIDEO_REQUEST_GET_RGB
    _FORMAT: ClassVar[struct.Struct] = struct.Struct("<HHB")
    x: int
    y: int
    saturate: bool = True

    def __post_init__(self) -> None:
        check_int(self.x, "GetRGB.x", minimum=0, maximum=0xFFFF, error=ProtocolError)
        check_int(self.y, "GetRGB.y", minimum=0, maximum=0xFFFF, error=ProtocolError)
        check_bool(self.saturate, "GetRGB.saturate", error=ProtocolError)

    def _payload(self) -> bytes:
        return self._FORMAT.pack(int(self.x), int(self.y), bool(self.saturate))

    @classmethod
    def _length_ok(cls, length: int) -> bool:
        return length == cls._FORMAT.size

    @classmethod
    def _parse(cls, payload: bytes) -> Packet | None:
        x, y, saturate = cls._FORMAT.unpack(payload)
        return _trusted(cls)(x, y, saturate != 0)
