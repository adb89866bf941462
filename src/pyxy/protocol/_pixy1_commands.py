"""Pixy 1 host commands: what a host sends to a Pixy 1 (servos, brightness, LED).

Data flow::

    SetServos | SetBrightness | SetLED --encode_command(command, link)--> bytes
    bytes --CommandDecoder(link).feed(data) / close()--> list[Command]
          (SPI: host words 5b xx --unwrap--> command bytes; 5a 00 is idle)

The public names are re-exported by :mod:`pyxy.protocol.pixy1`.

The wire (TPixy.h, the Pixy 1 Arduino library): ``00 ff`` then pan and tilt
(u16 each, low byte first, 0..1000); ``00 fe`` then brightness (u8);
``00 fd`` then red, green, blue (u8 each). No checksum. On SPI each byte
rides in the low half of a 16-bit word whose high byte is ``0x5b``; a host
that only reads sends ``5a 00``.
"""

from __future__ import annotations

import bisect
import re
import struct
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import TypeAlias

from pyxy._validate import check_int
from pyxy.errors import ProtocolError
from pyxy.protocol._common import BytesLike, Wire, as_bytes, byte_order, constructor, count_skipped

__all__ = [
    "RCS_MAX_POS",
    "Command",
    "CommandDecoder",
    "CommandStats",
    "CommandSync",
    "SetBrightness",
    "SetLED",
    "SetServos",
    "SpiHostByte",
    "decode_commands",
    "encode_command",
]


class CommandSync(IntEnum):
    """Second byte of a host command; the first byte is 0x00 (TPixy.h)."""

    PIXY_SERVO_SYNC = 0xFF  # then u16 pan, u16 tilt, low byte first (0..1000)
    PIXY_CAM_BRIGHTNESS_SYNC = 0xFE  # then u8 brightness
    PIXY_LED_SYNC = 0xFD  # then u8 red, green, blue


class SpiHostByte(IntEnum):
    """High byte of each 16-bit word a host clocks out on SPI (TPixy.h's SPI link)."""

    PIXY_SYNC_BYTE = 0x5A  # the host only reads: idle word 0x5a00
    PIXY_SYNC_BYTE_DATA = 0x5B  # the low byte carries one command byte


#: Servo positions run 0..1000 (TPixy.h ``PIXY_RCS_MAX_POS``).
RCS_MAX_POS = 1000
_IDLE = b"\x00"  # idle UART and I2C lines carry zeros


@dataclass(frozen=True, slots=True)
class SetServos:
    """Move the pan/tilt servos (``00 ff``, then two u16).

    Attributes
    ----------
    pan, tilt:
        Servo 0 and servo 1 positions, 0..1000 (500 is the centre).
    """

    pan: int
    tilt: int

    def __post_init__(self) -> None:
        _command_bytes(self)


@dataclass(frozen=True, slots=True)
class SetBrightness:
    """Set the camera's brightness (exposure), 0..255 (``00 fe``, then u8)."""

    brightness: int

    def __post_init__(self) -> None:
        _command_bytes(self)


@dataclass(frozen=True, slots=True)
class SetLED:
    """Set the RGB LED's colour, each channel 0..255 (``00 fd``, then three u8)."""

    red: int
    green: int
    blue: int

    def __post_init__(self) -> None:
        _command_bytes(self)


#: A host-to-Pixy command.
Command: TypeAlias = SetServos | SetBrightness | SetLED

_COMMAND_START = re.compile(b"\\x00[\\xfd-\\xff]")  # 0x00, then one of CommandSync
_COMMAND_SIZE: dict[int, int] = {  # whole command in bytes, by its second byte
    CommandSync.PIXY_SERVO_SYNC: 6,
    CommandSync.PIXY_CAM_BRIGHTNESS_SYNC: 3,
    CommandSync.PIXY_LED_SYNC: 5,
}


def _command_bytes(command: Command) -> bytes:
    if isinstance(command, SetServos):
        pan = check_int(command.pan, "SetServos.pan", minimum=0, maximum=RCS_MAX_POS, error=ProtocolError)
        tilt = check_int(command.tilt, "SetServos.tilt", minimum=0, maximum=RCS_MAX_POS, error=ProtocolError)
        return struct.pack("<BBHH", 0, CommandSync.PIXY_SERVO_SYNC, pan, tilt)
    if isinstance(command, SetBrightness):
        brightness = check_int(
            command.brightness, "SetBrightness.brightness", minimum=0, maximum=255, error=ProtocolError
        )
        return bytes((0, CommandSync.PIXY_CAM_BRIGHTNESS_SYNC, brightness))
    if isinstance(command, SetLED):
        colour = [
            check_int(getattr(command, name), f"SetLED.{name}", minimum=0, maximum=255, error=ProtocolError)
            for name in ("red", "green", "blue")
        ]
        return bytes((0, CommandSync.PIXY_LED_SYNC, *colour))
    raise TypeError(f"command must be SetServos, SetBrightness or SetLED, got {type(command).__name__}")


# The decoder's constructors, for fields it has checked (a command is checked when it is made).
_make_servos: Callable[..., SetServos] = constructor(SetServos)
_make_brightness: Callable[..., SetBrightness] = constructor(SetBrightness)
_make_led: Callable[..., SetLED] = constructor(SetLED)


def encode_command(command: Command, link: Wire = "uart") -> bytes:
    """A host command as the host sends it to Pixy 1.

    On UART and I2C the command's bytes go as they are. On SPI each byte
    rides in the low half of a 16-bit word whose high byte is ``0x5b``
    (``SpiHostByte.PIXY_SYNC_BYTE_DATA``).

    Raises
    ------
    ProtocolError
        A value is out of range (servos 0..1000, the others 0..255).

    Examples
    --------
    >>> encode_command(SetLED(255, 0, 16)).hex(" ")
    '00 fd ff 00 10'
    >>> encode_command(SetBrightness(80), "spi").hex(" ")
    '5b 00 5b fe 5b 50'
    """
    raw = _command_bytes(command)
    if byte_order(link) == ">":
        words = bytearray(2 * len(raw))
        words[0::2] = bytes((SpiHostByte.PIXY_SYNC_BYTE_DATA,)) * len(raw)
        words[1::2] = raw
        return bytes(words)
    return raw


@dataclass(slots=True)
class CommandStats:
    """What a :class:`CommandDecoder` has seen so far.

    Attributes
    ----------
    commands:
        Commands reported.
    bytes_skipped:
        Bytes that were neither part of a command nor idle.
    idle_bytes:
        Idle bytes: zeros between commands; on SPI, the host's ``5a 00`` words.
    rejected:
        Command syncs found whose command was not well formed (see
        :class:`CommandDecoder`) and searched past: on UART and I2C one
        that does not start where a host starts one, on SPI one whose
        bytes are not in consecutive ``5b`` words, and a servo position
        above 1000 on any link.
    """

    commands: int = 0
    bytes_skipped: int = 0
    idle_bytes: int = 0
    rejected: int = 0

    @property
    def resyncs(self) -> int:
        """``rejected``, under the name the other decoders' stats use."""
        return self.rejected


class CommandDecoder:
    """Host-to-Pixy 1 commands from the bytes a host sent, fed in chunks of any size.

    Commands carry no checksum, so a command is accepted only in the fixed
    layout Pixy's host code sends it in (TPixy.h: each command is one
    write of ``00 ff``/``00 fe``/``00 fd`` and its 4, 1 or 3 bytes, and the
    host sends nothing else):

    - UART and I2C: the command starts where a host starts one: at the
      start of the stream, right after the previous command, or after an
      idle zero byte. A ``00 fd`` in the middle of other bytes is noise.
    - SPI: every byte of the command rides in its own ``5b`` word, one
      word after another, with no idle word or out-of-step byte between.
    - Servo positions are at most 1000.

    Anything else is skipped and counted (``stats.rejected``). Random bytes
    then make a command about once in 8 MB on UART (a zero, then ``00 fd``
    or ``00 fe``: 2**-23 per byte) and practically never on SPI; the
    rule's cost is that a command right after garbage, with no idle byte
    between, is lost too.

    Parameters
    ----------
    link:
        ``"uart"``, ``"i2c"`` or ``"spi"`` (host words ``5b xx``, idle ``5a 00``).
    """

    __slots__ = ("_boundary", "_closed", "_gaps", "_payload", "_spi", "_words", "stats")

    def __init__(self, link: Wire = "uart") -> None:
        self._spi = byte_order(link) == ">"
        self._words = bytearray()  # SPI only: raw host words not unwrapped yet
        self._payload = bytearray()  # command bytes not decided yet
        self._gaps: list[int] = []  # SPI only: payload indices with an idle word or a stray byte just before
        self._boundary = True  # the first payload byte is where a command may start (UART, I2C)
        self._closed = False
        self.stats = CommandStats()

    def feed(self, data: BytesLike) -> list[Command]:
        """Add bytes; return the commands completed so far.

        Raises
        ------
        ParameterTypeError
            ``data`` is not bytes-like (a TypeError).
        ProtocolError
            The decoder was closed.
        """
        data = as_bytes(data)
        if self._closed:
            raise ProtocolError("feed() after close(): make a new CommandDecoder for a new stream")
        if self._spi:
            self._unwrap(data)
        else:
            self._payload += data
        return self._scan(final=False)

    def close(self) -> list[Command]:
        """End of the stream: a trailing partial command is counted as skipped."""
        if self._closed:
            return []
        self._closed = True
        if self._spi:
            self.stats.bytes_skipped += len(self._words)  # half a word
            self._words.clear()
        return self._scan(final=True)

    def _unwrap(self, data: bytes | bytearray) -> None:
        # Host words on SPI: 5b xx carries xx, 5a 00 is idle, anything else
        # is out of step and costs one byte; both of these are a gap no
        # command may span. Host traffic is a few bytes per frame, so a word
        # loop is fine here.
        words = self._words
        words += data
        out = self._payload
        gaps = self._gaps
        i, n = 0, len(words)
        while i + 2 <= n:
            if words[i] == SpiHostByte.PIXY_SYNC_BYTE_DATA:
                out.append(words[i + 1])
                i += 2
                continue
            if words[i] == SpiHostByte.PIXY_SYNC_BYTE and words[i + 1] == 0:
                self.stats.idle_bytes += 2
                i += 2
            else:
                self.stats.bytes_skipped += 1
                i += 1
            if not gaps or gaps[-1] != len(out):
                gaps.append(len(out))
        del words[:i]

    def _scan(self, final: bool) -> list[Command]:
        buf, n, pos = self._payload, len(self._payload), 0
        stats = self.stats
        spi, gaps = self._spi, self._gaps
        scale = 2 if spi else 1  # wire bytes per command byte
        last_end = 0 if self._boundary else -1  # where the last accepted command ended

        def skip(end: int) -> None:
            skipped, quiet = count_skipped(buf, pos, end, _IDLE)
            stats.bytes_skipped += skipped * scale
            stats.idle_bytes += quiet * scale

        def well_formed(c: int, size: int) -> bool:
            if spi:  # no gap strictly inside the command's words
                k = bisect.bisect_right(gaps, c)
                return k == len(gaps) or gaps[k] >= c + size
            return c == last_end or (c > 0 and buf[c - 1] == 0)

        commands: list[Command] = []
        while True:
            match = _COMMAND_START.search(buf, pos)
            if match is None:
                end = n if final or not buf.endswith(b"\x00") else max(pos, n - 1)  # 0x00 may begin a command
                skip(end)
                pos = end
                break
            c = match.start()
            size = _COMMAND_SIZE[buf[c + 1]]
            if c + size > n:
                if not final:
                    skip(c)
                    pos = c
                    break
                skip(c + 1)  # cut short by the end of the stream; a shorter command may start inside
                pos = c + 1
                continue
            command = _parse_command(buf, c) if well_formed(c, size) else None
            if command is None:
                stats.rejected += 1
                skip(c + 1)
                pos = c + 1
                continue
            skip(c)
            commands.append(command)
            pos = last_end = c + size
        self._boundary = pos == last_end or (pos > 0 and buf[pos - 1] == 0)
        del buf[:pos]
        if gaps:
            self._gaps = [g - pos for g in gaps if g > pos]
        stats.commands += len(commands)
        return commands


def _parse_command(buf: bytearray, c: int) -> Command | None:
    kind = buf[c + 1]
    if kind == CommandSync.PIXY_SERVO_SYNC:
        pan, tilt = struct.unpack_from("<HH", buf, c + 2)
        if pan > RCS_MAX_POS or tilt > RCS_MAX_POS:
            return None
        return _make_servos(pan, tilt)
    if kind == CommandSync.PIXY_CAM_BRIGHTNESS_SYNC:
        return _make_brightness(buf[c + 2])
    return _make_led(buf[c + 2], buf[c + 3], buf[c + 4])


def decode_commands(data: BytesLike, link: Wire = "uart") -> list[Command]:
    """All host commands in ``data``, as ``CommandDecoder(link)`` fed ``data`` and closed."""
    decoder = CommandDecoder(link)
    return decoder.feed(data) + decoder.close()
