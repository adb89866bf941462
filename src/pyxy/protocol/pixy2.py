"""Pixy2 serial packet protocol: every request and reply, as typed frozen dataclasses.

Sans-IO: nothing here reads or writes a port. Data flow::

    packet (GetBlocks(...), SetLED(...), BlocksReply(...), ...) --encode(packet)--> bytes
    bytes --Parser().feed(data)--> list[Packet]   (packets completed so far, requests and replies)
          --Parser.close()-------> list[Packet]   (what a last, cut-off header was hiding)
    bytes --decode(data)---------> list[Packet]   (the same in one shot)

The wire (facts from the Pixy2 firmware 3.x and its Arduino library): little
endian; ``ae c1`` (no checksum) or ``af c1`` (checksum), then ``type (u8)``,
``length (u8)``, with checksum a ``u16`` sum of the payload bytes, then the
payload. A reply's type is its request's + 1; setters answer with a RESULT
(int32), failures with an ERROR (int8, :class:`ErrorCode`). The device's
error codes are packets; what goes wrong locally (a checksum that fails,
garbage, a timeout in the link layer) never is: the parser counts it in
:attr:`Parser.stats`.

How the parser reads a noisy line:

- It finds ``c1`` with ``bytes.find`` and checks the byte before it, so
  filler (SPI shifts out 0x01 when idle), a duplicated first sync byte
  (``af af c1``) or any garbage before a sync costs nothing per byte.
- A header is accepted only if its type is known and its length fits the
  type (RESULT 4 bytes, getBlocks reply a multiple of 14, ...); then the
  payload must be complete, its checksum must match and it must parse.
  Otherwise the search resumes at the byte after the sync, never after
  the length the header claimed, so a packet a false header covered is
  still found.
- A header whose payload has not fully arrived waits for it (at most 255
  bytes); ``close()`` then treats it as false and searches past it, and so
  does ``flush()``, which a client calls when the line has gone quiet for
  longer than a packet's bytes are ever apart (the inter-byte timeout): a
  false header (noise such as ``af c1 31 ff``) claiming a long payload
  must not swallow the real reply that follows it.
- The checksum is a plain 16-bit sum, so a damaged payload can pass it
  (drop a byte, append an idle zero). Every block of a getBlocks reply is
  therefore checked against Pixy2's ranges (:func:`block_fields_ok`); a
  reply with an implausible block is dropped like one whose checksum
  failed (``stats.implausible``) and the search resumes after its sync.
- Each decision depends only on the bytes of one packet and the tail kept
  between calls is at most one packet long, so any chunking gives the same
  packets and stats, and the work is linear in the input (``flush()`` is
  the one exception: it is a statement about time, not bytes).

Speed: the blocks of every getBlocks reply completed by one ``feed`` are
checked and decoded by numpy in one go (``BLOCKS_WIRE_DTYPE``); each reply
holds a slice. Only when a check fails is that call's input scanned again,
reply by reply, to find which reply to drop and what its bytes hide.

The packets are defined in ``_pixy2_packets`` (general, colour tracking,
video) and ``_pixy2_line`` (line tracking); every public name is here.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from pyxy.errors import ProtocolError
from pyxy.protocol._common import (
    SIGNATURE_KINDS,
    BytesLike,
    SignatureKind,
    as_bytes,
    check_frame_size,
    count_skipped,
    paused_gc,
)
from pyxy.protocol._pixy2_line import (
    Barcode,
    Branch,
    Feature,
    FeatureRequest,
    FeaturesReply,
    GetFeatures,
    Intersection,
    LineMode,
    ReverseVector,
    SetDefaultTurn,
    SetMode,
    SetNextTurn,
    SetVector,
    Vector,
    VectorFlag,
)
from pyxy.protocol._pixy2_packets import (
    _BLOCK_SIZE,
    BLOCKS_WIRE_DTYPE,
    MAX_BLOCKS_PER_REPLY,
    MAX_PAYLOAD,
    RCS_MAX_POS,
    BlocksReply,
    ChangeProg,
    ErrorCode,
    ErrorReply,
    GetBlocks,
    GetFPS,
    GetResolution,
    GetRGB,
    GetVersion,
    Packet,
    PacketType,
    Reply,
    Request,
    ResolutionReply,
    ResultReply,
    SetCameraBrightness,
    SetLamp,
    SetLED,
    SetServos,
    Sigmap,
    Sync,
    VersionReply,
    _blocks_array,
    _make_blocks_reply,
)

__all__ = [
    "BLOCKS_WIRE_DTYPE",
    "FRAME_SIZE",
    "MAX_ANGLE",
    "MAX_BLOCKS_PER_REPLY",
    "MAX_PAYLOAD",
    "PACKETS",
    "RCS_MAX_POS",
    "Barcode",
    "BlocksReply",
    "Branch",
    "ChangeProg",
    "ErrorCode",
    "ErrorReply",
    "Feature",
    "FeatureRequest",
    "FeaturesReply",
    "GetBlocks",
    "GetFPS",
    "GetFeatures",
    "GetRGB",
    "GetResolution",
    "GetVersion",
    "Intersection",
    "LineMode",
    "Packet",
    "PacketType",
    "Parser",
    "ParserStats",
    "Reply",
    "Request",
    "ResolutionReply",
    "ResultReply",
    "ReverseVector",
    "SetCameraBrightness",
    "SetDefaultTurn",
    "SetLED",
    "SetLamp",
    "SetMode",
    "SetNextTurn",
    "SetServos",
    "SetVector",
    "Sigmap",
    "Sync",
    "Vector",
    "VectorFlag",
    "VersionReply",
    "block_fields_ok",
    "decode",
    "encode",
]

#: Pixy2's colour-tracking (and video) frame, ``(width, height)`` in pixels: the
#: range the block checks use unless a :class:`Parser` is given another.
FRAME_SIZE = (316, 208)
#: Colour-code angles run -180..180 degrees; plain blocks carry angle 0.
MAX_ANGLE = 180


#: Every packet class, by type number.
PACKETS: dict[int, type[Packet]] = {
    cls.TYPE: cls
    for cls in (
        ResultReply, ErrorReply, ChangeProg, GetResolution, ResolutionReply, GetVersion, VersionReply,
        SetCameraBrightness, SetServos, SetLED, SetLamp, GetFPS, GetBlocks, BlocksReply, GetFeatures,
        FeaturesReply, SetMode, SetVector, SetNextTurn, SetDefaultTurn, ReverseVector, GetRGB,
    )
}  # fmt: skip


def encode(packet: Packet, *, checksum: bool = True) -> bytes:
    """A packet's bytes: sync, type, length, checksum (unless ``checksum=False``), payload.

    Parameters
    ----------
    packet:
        Any request or reply of this module.
    checksum:
        Send the ``af c1`` header with a checksum (the default; Pixy2 checks
        it on requests and always sends it on replies over serial links),
        or ``ae c1`` without, as the Arduino library sends requests.

    Raises
    ------
    ProtocolError
        A field does not fit its wire format or its range (servos 0..1000,
        at most 18 blocks, a payload of at most 255 bytes).

    Examples
    --------
    >>> encode(GetBlocks(sigmap=1, max_blocks=2), checksum=False).hex(" ")
    'ae c1 20 02 01 02'
    >>> encode(ResultReply(0)).hex(" ")
    'af c1 01 04 00 00 00 00 00 00'
    """
    if not isinstance(packet, Packet) or type(packet) not in PACKETS.values():
        raise TypeError(f"packet must be a pyxy.protocol.pixy2 packet, got {type(packet).__name__}")
    payload = packet._payload()
    if len(payload) > MAX_PAYLOAD:
        raise ProtocolError(f"a payload holds at most {MAX_PAYLOAD} bytes, this one {len(payload)}")
    if checksum:
        header = struct.pack("<HBBH", Sync.PIXY_CHECKSUM_SYNC, packet.TYPE, len(payload), sum(payload) & 0xFFFF)
    else:
        header = struct.pack("<HBB", Sync.PIXY_NO_CHECKSUM_SYNC, packet.TYPE, len(payload))
    return header + payload


# --------------------------------------------------------------------------- parsing


@dataclass(slots=True)
class ParserStats:
    """What a :class:`Parser` has seen so far (counters only grow).

    Attributes
    ----------
    packets, blocks:
        Packets reported, and the blocks in their getBlocks replies.
    checksum_errors:
        Packets dropped because their payload checksum did not match.
    bytes_skipped:
        Bytes that were not part of a reported packet and not idle.
    idle_bytes:
        Filler between packets: 0x00, SPI's 0x01, a duplicated first sync byte.
    resyncs:
        Syncs rejected (unknown type, impossible length, bad checksum,
        an implausible block, malformed payload, cut off at ``close()`` or
        ``flush()``) and searched past.
    implausible:
        getBlocks replies dropped although their checksum matched, because
        a block's fields were outside Pixy2's ranges (see
        :func:`block_fields_ok`): a damaged payload the plain-sum checksum
        let through.
    """

    packets: int = 0
    blocks: int = 0
    checksum_errors: int = 0
    bytes_skipped: int = 0
    idle_bytes: int = 0
    resyncs: int = 0
    implausible: int = 0


_SYNC_SECOND = b"\xc1"  # the high byte both syncs share, sent second
_SYNC_FIRSTS = (0xAE, 0xAF)  # their low bytes, sent first
_WITH_CHECKSUM = 0xAF
_FILLER = b"\x00\x01"  # zero padding; SPI shifts out 0x01 when it has nothing to send
_BLOCKS_TYPE = int(PacketType.CCC_RESPONSE_BLOCKS)


_KIND_TABLE = np.frombuffer(SIGNATURE_KINDS, np.uint8)


def block_fields_ok(wire: np.ndarray, frame_size: tuple[int, int] = FRAME_SIZE) -> np.ndarray:
    """Which blocks (a ``BLOCKS_WIRE_DTYPE`` array) have every field in Pixy2's ranges.

    A block is plausible when its signature is 1..7 with angle 0 or a colour
    code (2 to 5 octal digits 1..7) with an angle in -180..180; x and y lie
    inside the frame (``0 <= x < width``, ``0 <= y < height``); and its
    width and height are 1..the frame's. Index and age are not checked:
    every u8 value is one Pixy2 sends (the index wraps, the age saturates
    at 255).

    ``frame_size`` is the frame the blocks were found in; the default is
    Pixy2's colour-tracking frame, 316x208 (:data:`FRAME_SIZE`), which is
    what a Pixy2 sends blocks in whatever its camera mode. An emulator
    serving larger frames needs a parser told so.
    """
    width, height = frame_size
    kind = _KIND_TABLE[wire["signature"]]
    angle = wire["angle"]
    ok = (kind == SignatureKind.NORMAL) & (angle == 0)
    ok |= (kind == SignatureKind.COLOR_CODE) & (angle >= -MAX_ANGLE) & (angle <= MAX_ANGLE)
    ok &= (wire["x"] < width) & (wire["y"] < height)
    ok &= (wire["width"] >= 1) & (wire["width"] <= width) & (wire["height"] >= 1) & (wire["height"] <= height)
    result: np.ndarray = ok
    return result


class Parser:
    """Pixy2 packets (requests and replies) from bytes fed in chunks of any size.

    Parameters
    ----------
    frame_size:
        ``(width, height)`` of the frame getBlocks replies' blocks must lie
        in (default Pixy2's 316x208, :data:`FRAME_SIZE`).

    Attributes
    ----------
    stats:
        :class:`ParserStats`: packets, blocks, checksum errors, bytes
        skipped, idle bytes, resyncs, implausible replies.
    damaged_types:
        The packet types of the headers whose checksum failed so far (each
        had a known type and a length that type allows). A client can tell
        from it whether what failed could have been the reply it waits for,
        or was noise that happened to look like a header.

    Examples
    --------
    >>> parser = Parser()
    >>> reply = bytes.fromhex("01 01 af af c1 03 01 fe 00 fe")  # SPI filler, doubled sync byte
    >>> parser.feed(reply)
    [ErrorReply(code=<ErrorCode.SER_ERROR_BUSY: -2>)]
    >>> parser.feed(bytes.fromhex("af c1 31 ff 00 00") + encode(ResultReply(0)))  # a false header first
    []
    >>> parser.flush()  # the line went quiet: the header was false
    [ResultReply(value=0)]
    """

    __slots__ = ("_buf", "_closed", "_frame_size", "_pos", "damaged_types", "stats")

    def __init__(self, *, frame_size: tuple[int, int] = FRAME_SIZE) -> None:
        self._frame_size = check_frame_size(frame_size)
        self._buf = bytearray()  # bytes not decided yet (at most one packet)
        self._pos = 0
        self._closed = False
        self.stats = ParserStats()
        self.damaged_types: set[int] = set()

    @property
    def buffered(self) -> int:
        """Bytes held back because they may begin a packet (a header waiting for its payload)."""
        return len(self._buf)

    def feed(self, data: BytesLike) -> list[Packet]:
        """Add bytes; return the packets completed so far, in order.

        Never raises on what the bytes contain: garbage is skipped and
        counted in :attr:`stats`.

        Raises
        ------
        ParameterTypeError
            ``data`` is not bytes-like (a TypeError).
        ProtocolError
            The parser was closed.
        """
        data = as_bytes(data)
        if self._closed:
            raise ProtocolError("feed() after close(): make a new Parser for a new stream")
        return self._run(data, final=False)

    def flush(self) -> list[Packet]:
        """The line has gone quiet: give up on a header still waiting for its payload.

        The header is taken for noise (``stats.resyncs``) and the search
        resumes at the byte after its sync, so a packet its claimed payload
        covered is found; returns what that finds. Call it when no byte has
        come for longer than the bytes of one packet are ever apart (a
        client's inter-byte timeout); feeding may go on afterwards.

        Raises
        ------
        ProtocolError
            The parser was closed.
        """
        if self._closed:
            raise ProtocolError("flush() after close(): make a new Parser for a new stream")
        return self._run(b"", final=True)

    def close(self) -> list[Packet]:
        """End of the stream: search past a last header whose payload never came; return what that finds."""
        if self._closed:
            return []
        packets = self._run(b"", final=True)
        self._closed = True
        return packets

    def _run(self, data: bytes | bytearray, final: bool) -> list[Packet]:
        if self._buf:
            self._buf += data
            buf: bytes | bytearray = self._buf
        else:  # nothing pending: scan the caller's bytes without copying them
            buf = data
        packets: list[Packet | None] = []
        blocks: list[int] = []  # getBlocks replies, three ints each: index in packets, payload start, end
        counts = self._scan(buf, final, packets, blocks, checked=False)
        wire = None
        if blocks:
            wire = np.frombuffer(
                b"".join([buf[blocks[i + 1] : blocks[i + 2]] for i in range(0, len(blocks), 3)]), BLOCKS_WIRE_DTYPE
            )
            if not block_fields_ok(wire, self._frame_size).all():
                # Rare (a damaged reply): scan again, checking reply by reply, so
                # that the bad one is dropped and what its bytes hide is found.
                packets, blocks = [], []
                counts = self._scan(buf, final, packets, blocks, checked=True)
                wire = None
        pos, checksum_errors, resyncs, skipped, idle, implausible, damaged = counts
        if blocks:
            self._fill_blocks(buf, packets, blocks, wire)
        if buf is self._buf:
            del self._buf[:pos]
        else:
            self._buf = bytearray(buf[pos:])
        self._pos = 0
        stats = self.stats
        stats.checksum_errors += checksum_errors
        stats.resyncs += resyncs
        stats.bytes_skipped += skipped
        stats.idle_bytes += idle
        stats.implausible += implausible
        stats.packets += len(packets)
        self.damaged_types.update(damaged)
        return packets  # type: ignore[return-value]  # _fill_blocks replaced every None

    def _scan(
        self, buf: bytes | bytearray, final: bool, packets: list[Packet | None], blocks: list[int], checked: bool
    ) -> tuple[int, int, int, int, int, int, list[int]]:
        # Each turn finds the next sync at s and either takes a packet, rejects
        # the sync (resuming at s + 1) or stops for more data: linear in len(buf).
        # Returns where the undecided tail starts and the counts to add to the
        # stats; with checked=True every getBlocks reply's blocks are checked
        # here (else _run checks them all at once afterwards).
        n = len(buf)
        pos = self._pos
        find = buf.find
        kinds = PACKETS
        frame_size = self._frame_size
        checksum_errors = resyncs = skipped = idle = implausible = 0
        damaged: list[int] = []
        while True:
            # Find the next sync: "c1" preceded by "ae" or "af".
            if pos + 1 < n and buf[pos + 1] == 0xC1 and buf[pos] in _SYNC_FIRSTS:
                s = pos  # the common case: right where the last packet ended
            else:
                c = find(_SYNC_SECOND, pos + 1)
                while c > 0 and buf[c - 1] not in _SYNC_FIRSTS:
                    c = find(_SYNC_SECOND, c + 1)
                if c < 0:
                    # Keep two bytes: a sync's first byte and the doubled one before it.
                    end = n if final else max(pos, n - 2)
                    q, f = count_skipped(buf, pos, end, _FILLER)
                    skipped, idle, pos = skipped + q, idle + f, end
                    break
                s = c - 1
                if s > pos:
                    q, f = count_skipped(buf, pos, s, _FILLER)
                    if buf[s - 1] == buf[s]:
                        q, f = q - 1, f + 1  # SPI doubles a reply's first byte
                    skipped, idle, pos = skipped + q, idle + f, s

            has_checksum = buf[s] == _WITH_CHECKSUM
            start = s + (6 if has_checksum else 4)  # the payload's first byte
            if s + 4 > n:
                if not final:
                    break
                ok = False
            else:
                kind = buf[s + 2]
                length = buf[s + 3]
                cls = kinds.get(kind)
                end = start + length
                if cls is None or not cls._length_ok(length):
                    ok = False
                elif end > n:
                    if not final:
                        break  # wait for the payload (at most 255 bytes)
                    ok = False
                elif has_checksum and sum(buf[start:end]) & 0xFFFF != buf[s + 4] | buf[s + 5] << 8:
                    checksum_errors += 1
                    damaged.append(kind)
                    ok = False
                elif kind == _BLOCKS_TYPE:
                    ok = not checked or bool(
                        block_fields_ok(np.frombuffer(bytes(buf[start:end]), BLOCKS_WIRE_DTYPE), frame_size).all()
                    )
                    if ok:
                        blocks += (len(packets), start, end)
                        packets.append(None)  # filled in by _fill_blocks, for all replies at once
                    else:
                        implausible += 1
                else:
                    packet = cls._parse(bytes(buf[start:end]))
                    ok = packet is not None
                    if ok:
                        packets.append(packet)
            if ok:
                pos = end
            else:
                resyncs += 1
                q, f = count_skipped(buf, s, s + 1, _FILLER)
                skipped, idle, pos = skipped + q, idle + f, s + 1
        return pos, checksum_errors, resyncs, skipped, idle, implausible, damaged

    def _fill_blocks(
        self, buf: bytes | bytearray, packets: list[Packet | None], blocks: list[int], wire: np.ndarray | None
    ) -> None:
        if wire is None:
            wire = np.frombuffer(
                b"".join([buf[blocks[i + 1] : blocks[i + 2]] for i in range(0, len(blocks), 3)]), BLOCKS_WIRE_DTYPE
            )
        array = _blocks_array(wire)
        first = 0
        for i in range(0, len(blocks), 3):
            count = (blocks[i + 2] - blocks[i + 1]) // _BLOCK_SIZE
            packets[blocks[i]] = _make_blocks_reply(array[first : first + count])
            first += count
        self.stats.blocks += first


def decode(data: BytesLike) -> list[Packet]:
    """All packets in ``data``, as a :class:`Parser` fed ``data`` and closed.

    Examples
    --------
    >>> capture = bytes.fromhex("af c1 21 0e 8b 02 01 00 80 00 4e 00 30 00 28 00 00 00 65 ff")
    >>> block = decode(capture)[0].blocks[0]
    >>> (block.signature, block.x, block.y, block.width, block.height, block.angle, block.index, block.age)
    (1, 128, 78, 48, 40, 0, 101, 255)
    """
    parser = Parser()
    with paused_gc():
        return parser.feed(data) + parser.close()
