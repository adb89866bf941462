"""Chirp, the RPC protocol Pixy (CMUcam5) and Pixy2 speak over USB: messages, values and a host session, sans-IO.

Nothing here reads or writes a port. Data flow::

    Call / Response / XData --encode_message(msg)--> bytes: a 64-byte first chunk, then the rest
    bytes in chunks of any size --Decoder.feed()--> Call / Response / XData / Malformed
    Session.init() / .enumerate(name) / .call(name, *args) --> bytes to send
    Session.receive_data(bytes) --> Answer(call, response) / XData / Stale / Malformed
    values <--encode_values / decode_values--> bytes (also parameter blobs, from offset 0)

The wire (the "error corrected" variant every USB link uses; all numbers
little-endian, offsets absolute from the start code)::

    0  55 55 aa aa   start code 0xaaaa5555
    4  type          MessageType (0x80 CALL, 0x40 RESPONSE, 0x18 XDATA, ...)
    5  (filler)
    6  proc, int16   the procedure id of a CALL; junk in a response (never used to match)
    8  length, u32   payload bytes after this 12-byte header
    12 payload       CALL/XDATA: values; RESPONSE: int32 responseInt, then values from 16

A message is sent as exactly 64 bytes (header, the first 52 payload bytes,
filler) and, when the payload is longer, one more transfer with the rest.
There is no checksum, no ACK and no message id: the next response is the
answer to the one outstanding call.

How the :class:`Decoder` reads a stream (the choices the spec leaves open):

- **Synchronisation.** Upstream checks for the start code only at the start
  of each 64-byte USB read and drops 64 bytes at a time until it finds one.
  A :class:`~pyxy.devices.Link` is a byte stream without transfer
  boundaries (a pseudo-terminal carrying the USB bytes, a capture), so the
  decoder searches for the start code at any offset instead. On a clean USB
  stream every message starts a read, and both rules find the same messages.
- **Filler.** The 64 - 12 - length bytes after a short message are
  skipped without being searched (upstream leaves old buffer contents there,
  which may hold an old start code). A message is reported as soon as its
  payload is complete; its filler is discarded as it arrives.
  :meth:`Decoder.flush` (the line went quiet) forgets filler still owed, so a
  peer that does not pad loses nothing.
- **Checks.** A header is taken only with a known type, a length of at most
  ``max_length`` (default :data:`MAX_LENGTH`, 128 KiB: more than the largest
  raw frame either camera sends) and, for a response, at least 4. A header
  failing them is searched past, one byte after its start code
  (``stats.resyncs``). A framed message whose values do not decode (unknown
  type code, a string without its NUL, an array past the end, more than
  :data:`MAX_SLOTS` slots) is reported as :class:`Malformed` with the
  reason, and the search also resumes after its start code, so a message its
  claimed length covered is still found. Nothing raises on what the peer
  sent; :func:`decode_message` is the strict one-message form, which raises
  :class:`~pyxy.errors.ProtocolError` with the same reason.
- **Bounded memory.** The decoder keeps at most one message (12 +
  ``max_length`` bytes) between calls; work is linear in the input.
- **Eight-byte values** (the spec is unsure how the receiver aligns them):
  ``align8="sender"`` by default, see :mod:`pyxy.protocol._chirp_values`.
- **Hints.** Pixy 1 leaves out every hint-flagged value (FOURCC, render
  flags, frame size) for a host that is not hint-interested; Pixy2 always
  sends them. The decoder reports what arrived, and :func:`parse_frame`
  accepts a frame with or without them.

The Pixy2 serial protocol rides inside the ``ser_packet`` procedure:
:func:`ser_packet_args` turns a serial request packet into its two
arguments and :func:`ser_packet_reply` turns the response back into a serial
reply packet (``ae c1 type length payload``) for :mod:`pyxy.protocol.pixy2`.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from pyxy._validate import check_int
from pyxy.errors import ProtocolError
from pyxy.protocol._chirp_values import (
    MAX_SLOTS,
    Align8,
    Array,
    Float,
    Int,
    String,
    TypeCode,
    Value,
    decode_values,
    encode_values,
    float32,
    floats32,
    floats64,
    hinted,
    int8,
    int16,
    int32,
    ints8,
    ints16,
    ints32,
    slots,
    string,
    type_hint,
)
from pyxy.protocol._common import BytesLike, as_bytes

__all__ = [
    "CHUNK_SIZE",
    "FIRST_PAYLOAD",
    "HEADER_SIZE",
    "MAX_LENGTH",
    "MAX_SLOTS",
    "PIXY2_FRAME",
    "START_CODE",
    "Align8",
    "Answer",
    "Array",
    "Call",
    "Decoder",
    "DecoderStats",
    "Float",
    "Int",
    "Malformed",
    "Message",
    "MessageType",
    "RawFrame",
    "Response",
    "ResultCode",
    "Session",
    "Stale",
    "String",
    "TypeCode",
    "Value",
    "XData",
    "decode_blob",
    "decode_message",
    "decode_values",
    "encode_blob",
    "encode_message",
    "encode_values",
    "enumerate_call",
    "enumerate_info_call",
    "float32",
    "floats32",
    "floats64",
    "frame_args",
    "hinted",
    "init_call",
    "int8",
    "int16",
    "int32",
    "ints8",
    "ints16",
    "ints32",
    "message_size",
    "parse_frame",
    "ser_packet_args",
    "ser_packet_reply",
    "slots",
    "string",
    "type_hint",
]

#: The u32 every message starts with (chirp.hpp ``CRP_START_CODE``); bytes ``55 55 aa aa``.
START_CODE = 0xAAAA5555
_START = struct.pack("<I", START_CODE)
#: Header bytes of the error-corrected variant (``Chirp::setLink``).
HEADER_SIZE = 12
#: The first transfer of every message, in both directions (``Chirp::sendFull`` / ``recvFull``).
CHUNK_SIZE = 64
#: Payload bytes the first transfer carries.
FIRST_PAYLOAD = CHUNK_SIZE - HEADER_SIZE
#: The largest payload a :class:`Decoder` accepts unless told otherwise: 128 KiB, above
#: the largest raw frame (73 688 pixels + 28 bytes) and parameter record either camera sends.
MAX_LENGTH = 0x20000
#: libpixyusb2's full raw frame: mode 0x21 (sensor mode 1, 316x208), window (0, 0, 316, 208).
PIXY2_FRAME = (0x21, 0, 0, 316, 208)


class MessageType(IntEnum):
    """The header's type byte (chirp.hpp ``CRP_*``)."""

    CALL = 0x80  # CRP_CALL
    ENUMERATE = 0xA0  # CRP_CALL | CRP_INTRINSIC | 0: name -> proc id
    INIT = 0xA1  # CRP_CALL | CRP_INTRINSIC | 1: block size, hint interest
    ENUMERATE_INFO = 0xA2  # CRP_CALL | CRP_INTRINSIC | 2: proc id -> name, types, help
    RESPONSE = 0x40  # CRP_RESPONSE: 0x40 | (call type & 0x7f)
    ENUMERATE_RESPONSE = 0x60
    INIT_RESPONSE = 0x61
    ENUMERATE_INFO_RESPONSE = 0x62
    XDATA = 0x18  # CRP_XDATA: unsolicited data from the device
    DATA = 0x10  # CRP_DATA: defined, sent by nobody


_CALLS = frozenset({0x80, 0xA0, 0xA1, 0xA2})
_RESPONSES = frozenset({0x40, 0x60, 0x61, 0x62})
_DATA = frozenset({0x18, 0x10})


class ResultCode(IntEnum):
    """Chirp's own result codes (chirp.hpp ``CRP_RES_*``, link.h ``LINK_RESULT_*``)."""

    OK = 0
    ERROR = -1
    ERROR_CRC = -2
    ERROR_PARSE = -3
    ERROR_MAX_NAK = -4
    ERROR_MEMORY = -5
    ERROR_NOT_CONNECTED = -6
    ERROR_INVALID_COMMAND = -7  # Pixy2 only
    LINK_ERROR = -100
    LINK_ERROR_RECV_TIMEOUT = -101
    LINK_ERROR_SEND_TIMEOUT = -102


# --------------------------------------------------------------------------- messages


@dataclass(frozen=True, slots=True)
class Call:
    """A call: ``type`` CALL with a procedure id from ENUMERATE, or one of the intrinsics (proc 0).

    Use :func:`init_call`, :func:`enumerate_call`, :func:`enumerate_info_call`
    for the intrinsics.
    """

    proc: int
    args: tuple[Value, ...] = ()
    type: MessageType = MessageType.CALL


@dataclass(frozen=True, slots=True)
class Response:
    """A device's answer: ``result`` is the procedure's int32 return value (responseInt), then its values.

    ``proc`` is what the device put in the header (the host's local index
    for a normal call, junk for an intrinsic); it never says which call
    this answers.
    """

    result: int
    values: tuple[Value, ...] = ()
    type: MessageType = MessageType.RESPONSE
    proc: int = -1


@dataclass(frozen=True, slots=True)
class XData:
    """Data the device sends unasked (Pixy 1's block stream, Pixy2's to a hint-interested host)."""

    values: tuple[Value, ...]
    type: MessageType = MessageType.XDATA

    @property
    def fourcc(self) -> str | None:
        """The FOURCC of a leading TYPE_HINT (``"CCB2"``, ``"BA81"``), or None."""
        first = self.values[0] if self.values else None
        if isinstance(first, Int) and first.code == TypeCode.TYPE_HINT:
            return first.fourcc
        return None


@dataclass(frozen=True, slots=True)
class Malformed:
    """A message whose header was plausible but whose values did not decode; ``reason`` says why."""

    reason: str
    type: int
    length: int


Message = Call | Response | XData


def init_call(block_size: int = 64, hint_interest: bool = False) -> Call:
    """INIT: the first message a host sends (``block_size`` 0 says goodbye).

    ``hint_interest`` asks for hints and XDATA; pyxy sends 0 to a Pixy2
    (as libpixyusb2 does) and 1 to a Pixy 1, whose blocks come as XDATA.
    """
    return Call(0, (int16(block_size), int8(int(bool(hint_interest)))), MessageType.INIT)


def enumerate_call(name: str, local_index: int = -1) -> Call:
    """ENUMERATE: ask the procedure id of ``name`` (case-sensitive); the answer's result is it, or -1."""
    return Call(0, (string(name), int16(local_index)), MessageType.ENUMERATE)


def enumerate_info_call(proc: int) -> Call:
    """ENUMERATE_INFO: ask a procedure's name, argument types and help text."""
    return Call(0, (int16(proc),), MessageType.ENUMERATE_INFO)


def encode_message(message: Message, *, pad: bool = True, align8: Align8 = "sender") -> bytes:
    """A message's bytes: header, payload and, with ``pad``, filler up to 64 bytes.

    Send the first 64 bytes as one transfer and the rest (if any) as a
    second (the spec's §1.6); a byte-stream link simply writes it all.

    Raises
    ------
    ProtocolError
        A field that does not fit (proc outside int16, a result outside
        int32, more than :data:`MAX_SLOTS` argument slots), or a value
        :func:`encode_values` refuses.

    Examples
    --------
    >>> encode_message(init_call(), pad=False).hex(" ")
    '55 55 aa aa a1 00 00 00 06 00 00 00 02 02 40 00 01 00'
    >>> len(encode_message(init_call()))
    64
    """
    if isinstance(message, Call):
        kind = check_int(int(message.type), "Call.type", minimum=0, maximum=0xFF, error=ProtocolError)
        if kind not in _CALLS:
            raise ProtocolError(f"Call.type must be a call type, got 0x{kind:02x}")
        proc = check_int(message.proc, "Call.proc", minimum=-0x8000, maximum=0x7FFF, error=ProtocolError)
        if slots(message.args) > MAX_SLOTS:
            raise ProtocolError(f"a call takes at most {MAX_SLOTS} argument slots (an array takes two)")
        payload = encode_values(message.args, HEADER_SIZE, align8=align8)
    elif isinstance(message, Response):
        kind = check_int(int(message.type), "Response.type", minimum=0, maximum=0xFF, error=ProtocolError)
        if kind not in _RESPONSES:
            raise ProtocolError(f"Response.type must be a response type, got 0x{kind:02x}")
        proc = check_int(message.proc, "Response.proc", minimum=-0x8000, maximum=0x7FFF, error=ProtocolError)
        result = check_int(
            message.result, "Response.result", minimum=-(1 << 31), maximum=(1 << 31) - 1, error=ProtocolError
        )
        if 1 + slots(message.values) > MAX_SLOTS:
            raise ProtocolError(f"a response holds at most {MAX_SLOTS - 1} value slots besides its result")
        payload = struct.pack("<i", result) + encode_values(message.values, HEADER_SIZE + 4, align8=align8)
    elif isinstance(message, XData):
        kind = check_int(int(message.type), "XData.type", minimum=0, maximum=0xFF, error=ProtocolError)
        if kind not in _DATA:
            raise ProtocolError(f"XData.type must be XDATA or DATA, got 0x{kind:02x}")
        proc = 0
        if slots(message.values) > MAX_SLOTS:
            raise ProtocolError(f"XDATA holds at most {MAX_SLOTS} value slots")
        payload = encode_values(message.values, HEADER_SIZE, align8=align8)
    else:
        raise ProtocolError(f"message must be a Call, Response or XData, got {type(message).__name__}")
    wire = struct.pack("<IBBhI", START_CODE, kind, 0, proc, len(payload)) + payload
    if pad and len(wire) < CHUNK_SIZE:
        wire += bytes(CHUNK_SIZE - len(wire))
    return wire


def message_size(length: int) -> int:
    """Bytes a message with a payload of ``length`` takes on the wire: 64, or 12 + ``length`` when longer."""
    return max(CHUNK_SIZE, HEADER_SIZE + length)


def _parse(kind: int, proc: int, payload: bytes, align8: Align8) -> Message:
    # The message of a header's type from its payload; ProtocolError if malformed.
    if kind in _RESPONSES:
        if len(payload) < 4:
            raise ProtocolError(f"a response needs its 4-byte result, this one has {len(payload)} bytes")
        values = decode_values(payload[4:], HEADER_SIZE + 4, align8=align8, origin8=8)
        if 1 + slots(values) > MAX_SLOTS:
            raise ProtocolError(f"more than {MAX_SLOTS} slots in one message")
        return Response(struct.unpack_from("<i", payload)[0], values, MessageType(kind), proc)
    values = decode_values(payload, HEADER_SIZE, align8=align8)
    if slots(values) > MAX_SLOTS:
        raise ProtocolError(f"more than {MAX_SLOTS} slots in one message")
    if kind in _CALLS:
        return Call(proc, values, MessageType(kind))
    if kind in _DATA:
        return XData(values, MessageType(kind))
    raise ProtocolError(f"unknown message type 0x{kind:02x}")


def decode_message(data: BytesLike, *, align8: Align8 = "sender") -> Message:
    """The one message in ``data`` (from its start code; filler after it is ignored).

    Raises
    ------
    ProtocolError
        No start code at offset 0, a cut-off header or payload, an unknown
        type, or values that do not decode; the message says which.

    Examples
    --------
    >>> reply = bytes.fromhex("55 55 aa aa 60 00 00 00 04 00 00 00 46 00 00 00")
    >>> decode_message(reply)
    Response(result=70, values=(), type=<MessageType.ENUMERATE_RESPONSE: 96>, proc=0)
    """
    buf = bytes(as_bytes(data))
    if len(buf) < HEADER_SIZE:
        raise ProtocolError(f"a Chirp message has a 12-byte header, got {len(buf)} bytes")
    start, kind, _, proc, length = struct.unpack_from("<IBBhI", buf)
    if start != START_CODE:
        raise ProtocolError(f"a Chirp message starts with 55 55 aa aa, got {buf[:4].hex(' ')}")
    if HEADER_SIZE + length > len(buf):
        raise ProtocolError(f"the header claims {length} payload bytes, {len(buf) - HEADER_SIZE} came")
    return _parse(kind, proc, buf[HEADER_SIZE : HEADER_SIZE + length], align8)


# --------------------------------------------------------------------------- the stream decoder


@dataclass(slots=True)
class DecoderStats:
    """What a :class:`Decoder` has seen (counters only grow).

    Attributes
    ----------
    messages:
        Messages reported (calls, responses, XDATA), Malformed not included.
    malformed:
        Framed messages whose values did not decode (reported as :class:`Malformed`).
    bytes_skipped:
        Bytes outside any message (garbage, false start codes).
    filler_bytes:
        Filler after short messages, discarded unread.
    resyncs:
        Start codes searched past: a header with an unknown type or an
        impossible length, a malformed message, a header given up at
        ``flush()`` or ``close()``.
    """

    messages: int = 0
    malformed: int = 0
    bytes_skipped: int = 0
    filler_bytes: int = 0
    resyncs: int = 0


class Decoder:
    """Chirp messages from bytes fed in chunks of any size (see the module docstring for the rules).

    Parameters
    ----------
    max_length:
        The largest payload taken (default :data:`MAX_LENGTH`); a header
        claiming more is searched past. Bounds what the decoder buffers.
    align8:
        How 8-byte values are aligned (``"sender"`` or ``"receiver"``).

    Examples
    --------
    >>> decoder = Decoder()
    >>> wire = encode_message(Response(0, (int8(0),), MessageType.INIT_RESPONSE))
    >>> decoder.feed(b"noise" + wire[:15])
    []
    >>> decoder.feed(wire[15:])
    [Response(result=0, values=(Int(TypeCode.INT8, 0),), type=<MessageType.INIT_RESPONSE: 97>, proc=-1)]
    >>> (decoder.stats.bytes_skipped, decoder.stats.filler_bytes)
    (5, 46)
    """

    __slots__ = ("_align8", "_buf", "_closed", "_max_length", "_skip", "stats")

    def __init__(self, *, max_length: int = MAX_LENGTH, align8: Align8 = "sender") -> None:
        self._max_length = check_int(max_length, "max_length", minimum=4, maximum=0xFFFFFFFF, error=ProtocolError)
        if align8 not in ("sender", "receiver"):
            raise ProtocolError(f"align8 must be 'sender' or 'receiver', got {align8!r}")
        self._align8: Align8 = align8
        self._buf = bytearray()
        self._skip = 0  # filler still owed by the last short message
        self._closed = False
        self.stats = DecoderStats()

    @property
    def buffered(self) -> int:
        """Bytes held back: a message not complete yet, or up to 3 bytes that may begin a start code."""
        return len(self._buf)

    @property
    def next_read_size(self) -> int:
        """How many bytes to ask a USB link for next, so that a read never runs into the next message.

        64 (one first transfer) between messages; the rest of a long
        message once its header is in (the spec's §1.6: ``length - 52``
        after the first 64 bytes); the filler or header bytes still owed
        on a byte stream.
        """
        if self._skip:
            return self._skip
        buf = self._buf
        if len(buf) >= HEADER_SIZE and buf[:4] == _START:
            length = struct.unpack_from("<I", buf, 8)[0]
            if length <= self._max_length:
                return max(1, message_size(length) - len(buf))
        return max(1, CHUNK_SIZE - len(buf))

    def feed(self, data: BytesLike) -> list[Message | Malformed]:
        """Add bytes; return the messages (and :class:`Malformed` reports) completed so far, in order.

        Raises
        ------
        ParameterTypeError
            ``data`` is not bytes-like.
        ProtocolError
            The decoder was closed.
        """
        data = as_bytes(data)
        if self._closed:
            raise ProtocolError("feed() after close(): make a new Decoder for a new stream")
        if self._skip and data:
            n = min(self._skip, len(data))
            self._skip -= n
            self.stats.filler_bytes += n
            data = data[n:]
        self._buf += data
        return self._run(final=False)

    def flush(self) -> list[Message | Malformed]:
        """The line went quiet: give up on a header still waiting for its payload, and on filler still owed.

        The header is taken for noise and the search resumes after its
        start code. Feeding may go on.
        """
        if self._closed:
            raise ProtocolError("flush() after close(): make a new Decoder for a new stream")
        self._skip = 0
        return self._run(final=True)

    def close(self) -> list[Message | Malformed]:
        """End of the stream: what a last, cut-off header was hiding. Idempotent."""
        if self._closed:
            return []
        out = self._run(final=True)
        self._closed = True
        return out

    def _run(self, final: bool) -> list[Message | Malformed]:
        buf = self._buf
        n = len(buf)
        pos = 0
        out: list[Message | Malformed] = []
        stats = self.stats
        while True:
            if buf[pos : pos + 4] != _START:
                s = buf.find(_START, pos)
                if s < 0:
                    # Keep what may be the first bytes of a start code.
                    end = n if final else max(pos, n - 3)
                    stats.bytes_skipped += end - pos
                    pos = end
                    break
                stats.bytes_skipped += s - pos
                pos = s
            if pos + HEADER_SIZE > n:
                if not final:
                    break
                self._resync(pos)
                pos += 1
                continue
            _, kind, _, proc, length = struct.unpack_from("<IBBhI", buf, pos)
            known = kind in _CALLS or kind in _RESPONSES or kind in _DATA
            if not known or length > self._max_length or (kind in _RESPONSES and length < 4):
                self._resync(pos)
                pos += 1
                continue
            end = pos + HEADER_SIZE + length
            if end > n:
                if not final:
                    break
                self._resync(pos)
                pos += 1
                continue
            try:
                message = _parse(kind, proc, bytes(buf[pos + HEADER_SIZE : end]), self._align8)
            except ProtocolError as exc:
                out.append(Malformed(str(exc), kind, length))
                stats.malformed += 1
                self._resync(pos)
                pos += 1
                continue
            out.append(message)
            stats.messages += 1
            pos = end
            filler = max(0, CHUNK_SIZE - HEADER_SIZE - length)
            if filler:
                n_here = min(filler, n - pos)
                stats.filler_bytes += n_here
                pos += n_here
                if n_here < filler:
                    if final:
                        break
                    self._skip = filler - n_here
                    break
        del buf[:pos]
        return out

    def _resync(self, pos: int) -> None:
        self.stats.resyncs += 1
        self.stats.bytes_skipped += 1


# --------------------------------------------------------------------------- the host session


@dataclass(frozen=True, slots=True)
class Answer:
    """The response to the outstanding call."""

    call: Call
    response: Response


@dataclass(frozen=True, slots=True)
class Stale:
    """A response nobody waits for (no call outstanding, or of another call's type): a late answer."""

    response: Response


_Event = Answer | Stale | XData | Malformed | Call


@dataclass
class _Pending:
    call: Call
    name: str | None = None


class Session:
    """The host side of one Chirp connection, sans-IO: the bytes to send and whose answer came.

    One call is outstanding at a time (Chirp has no message ids). The
    driver sends what :meth:`init`, :meth:`enumerate` and :meth:`call`
    return, feeds what it reads to :meth:`receive_data`, and gets
    :class:`Answer` for the outstanding call (ENUMERATE answers also fill
    :attr:`procs`), :class:`XData`, :class:`Stale` (a response of another
    type than expected, or with none outstanding: a late answer to an
    abandoned call) and :class:`Malformed`. When the driver gives up
    waiting it calls :meth:`abandon`; the spec's recovery (drain the link,
    INIT again) is the driver's.

    Parameters
    ----------
    hint_interest:
        Sent with INIT: 1 asks for hints and XDATA (Pixy 1's block stream),
        0 (the default) is what libpixyusb2 sends a Pixy2.
    max_length, align8:
        Passed to the :class:`Decoder`.

    Examples
    --------
    >>> session = Session()
    >>> session.enumerate("ser_packet")[:16].hex(" ")
    '55 55 aa aa a0 00 00 00 10 00 00 00 a1 73 65 72'
    >>> session.receive_data(bytes.fromhex("55 55 aa aa 60 00 00 00 04 00 00 00 46 00 00 00") + bytes(48))
    [Answer(call=Call(proc=0, args=(String(text='ser_packet', hint=False), Int(TypeCode.INT16, 65535)), \
type=<MessageType.ENUMERATE: 160>), response=Response(result=70, values=(), \
type=<MessageType.ENUMERATE_RESPONSE: 96>, proc=0))]
    >>> session.procs
    {'ser_packet': 70}
    """

    def __init__(self, *, hint_interest: bool = False, max_length: int = MAX_LENGTH, align8: Align8 = "sender") -> None:
        self.decoder = Decoder(max_length=max_length, align8=align8)
        self.hint_interest = bool(hint_interest)
        self._align8: Align8 = align8
        #: Procedure ids by name, from ENUMERATE answers; a name the device does not know maps to -1.
        self.procs: dict[str, int] = {}
        self._pending: _Pending | None = None

    @property
    def pending(self) -> Call | None:
        """The outstanding call, or None."""
        return self._pending.call if self._pending else None

    def _start(self, call: Call, name: str | None = None) -> bytes:
        if self._pending is not None:
            raise ProtocolError("a call is outstanding: wait for its answer or abandon() it first")
        wire = encode_message(call, align8=self._align8)
        self._pending = _Pending(call, name)
        return wire

    def init(self, block_size: int = 64) -> bytes:
        """INIT's bytes (``block_size`` 0 closes the connection)."""
        return self._start(init_call(block_size, self.hint_interest))

    def enumerate(self, name: str) -> bytes:
        """ENUMERATE's bytes for ``name``; its answer puts the id in :attr:`procs`."""
        if not isinstance(name, str) or not name:
            raise ProtocolError(f"name must be a non-empty str, got {name!r}")
        return self._start(enumerate_call(name), name)

    def enumerate_info(self, proc: int) -> bytes:
        """ENUMERATE_INFO's bytes for procedure id ``proc``."""
        return self._start(enumerate_info_call(proc))

    def call(self, proc: str | int, *args: Value) -> bytes:
        """A call's bytes: ``proc`` is an id, or a name already in :attr:`procs`.

        Raises
        ------
        ProtocolError
            A name not enumerated yet, or one the device does not know
            (id -1); a call already outstanding; arguments that do not fit.
        """
        if isinstance(proc, str):
            proc_id = self.procs.get(proc)
            if proc_id is None:
                raise ProtocolError(f"procedure {proc!r} is not enumerated yet: send enumerate({proc!r}) first")
            if proc_id < 0:
                raise ProtocolError(f"the device has no procedure {proc!r}")
            return self._start(Call(proc_id, tuple(args)), proc)
        return self._start(Call(proc, tuple(args)))

    def abandon(self) -> None:
        """Forget the outstanding call (it timed out); its late answer will come as :class:`Stale`."""
        self._pending = None

    def receive_data(self, data: BytesLike) -> list[_Event]:
        """Feed bytes read from the link; return what they completed."""
        return self._events(self.decoder.feed(data))

    def flush(self) -> list[_Event]:
        """The line went quiet (see :meth:`Decoder.flush`)."""
        return self._events(self.decoder.flush())

    def _events(self, messages: Sequence[Message | Malformed]) -> list[_Event]:
        out: list[_Event] = []
        for message in messages:
            if not isinstance(message, Response):
                out.append(message)
                continue
            pending = self._pending
            if pending is None or message.type != 0x40 | (pending.call.type & 0x7F):
                out.append(Stale(message))
                continue
            self._pending = None
            if pending.call.type == MessageType.ENUMERATE and pending.name is not None:
                self.procs[pending.name] = message.result if message.result >= 0 else -1
            out.append(Answer(pending.call, message))
        return out


# --------------------------------------------------------------------------- ser_packet, frames, blobs


def ser_packet_args(packet: BytesLike) -> tuple[Int, Array]:
    """The two ``ser_packet`` arguments for a Pixy2 serial request packet (``ae c1`` or ``af c1``).

    The sync, the length and any checksum are dropped: UINT8 type, INTS8
    payload (the spec's §5.1).

    Raises
    ------
    ProtocolError
        ``packet`` is not one whole serial packet.

    Examples
    --------
    >>> ser_packet_args(bytes.fromhex("ae c1 0e 00"))
    (Int(TypeCode.INT8, 14), Array(TypeCode.INTS8, b''))
    """
    raw = bytes(as_bytes(packet, "packet"))
    if len(raw) < 4 or raw[1] != 0xC1 or raw[0] not in (0xAE, 0xAF):
        raise ProtocolError(f"packet must start with a Pixy2 sync (ae c1 or af c1), got {raw[:4].hex(' ')!r}")
    start = 6 if raw[0] == 0xAF else 4
    length = raw[3]
    if len(raw) != start + length:
        raise ProtocolError(f"packet claims {length} payload bytes and has {len(raw) - start}")
    return int8(raw[2]), ints8(raw[start:])


def ser_packet_reply(response: Response) -> bytes:
    """A ``ser_packet`` response as the Pixy2 serial reply packet ``ae c1 type length payload``.

    Raises
    ------
    ProtocolError
        The response is not UINT8 type + INTS8 payload of at most 255 bytes.

    Examples
    --------
    >>> ser_packet_reply(Response(0, (int8(0x01), ints8(bytes(4))))).hex(" ")
    'ae c1 01 04 00 00 00 00'
    """
    values = response.values
    if (
        len(values) != 2
        or not isinstance(values[0], Int)
        or values[0].code not in (TypeCode.INT8, TypeCode.HINT8)
        or not isinstance(values[1], Array)
        or values[1].code not in (TypeCode.INTS8, TypeCode.HINTS8)
    ):
        raise ProtocolError(f"a ser_packet response holds UINT8 type and INTS8 payload, got {values!r}")
    payload = values[1].data
    if len(payload) > 255:
        raise ProtocolError(f"a ser_packet reply payload holds at most 255 bytes, got {len(payload)}")
    return bytes((0xAE, 0xC1, values[0].value, len(payload))) + payload


@dataclass(frozen=True, slots=True)
class RawFrame:
    """A raw Bayer frame from ``cam_getFrame``: ``pixels`` is height x width uint8 (BGGR, see the spec §5.3).

    ``fourcc`` and ``flags`` are the leading hints (``"BA81"``, 1), or None
    when the camera left them out (Pixy 1 to a host that is not
    hint-interested).
    """

    pixels: np.ndarray
    fourcc: str | None = None
    flags: int | None = None

    @property
    def width(self) -> int:
        """Pixels per row."""
        return int(self.pixels.shape[1])

    @property
    def height(self) -> int:
        """Rows."""
        return int(self.pixels.shape[0])


def frame_args(mode: int, x: int, y: int, width: int, height: int) -> tuple[Int, Int, Int, Int, Int]:
    """``cam_getFrame``'s arguments: UINT8 mode, UINT16 x offset, y offset, width, height.

    Examples
    --------
    >>> encode_values(frame_args(*PIXY2_FRAME), 12).hex(" ")
    '01 21 02 02 00 00 02 02 00 00 02 02 3c 01 02 02 d0 00'
    """
    mode = check_int(mode, "mode", minimum=0, maximum=0xFF, error=ProtocolError)
    x, y = (
        check_int(x, "x", minimum=0, maximum=0xFFFF, error=ProtocolError),
        check_int(y, "y", minimum=0, maximum=0xFFFF, error=ProtocolError),
    )
    width, height = (
        check_int(width, "width", minimum=0, maximum=0xFFFF, error=ProtocolError),
        check_int(height, "height", minimum=0, maximum=0xFFFF, error=ProtocolError),
    )
    return (int8(mode), int16(x), int16(y), int16(width), int16(height))


def parse_frame(response: Response) -> RawFrame:
    """The raw frame in a successful ``cam_getFrame`` response (with or without the BA81 and flags hints).

    Raises
    ------
    ProtocolError
        The values are not [TYPE_HINT, HINT8,] UINT16 width, UINT16
        height, INTS8 of width x height bytes.
    """
    values = list(response.values)
    fourcc: str | None = None
    flags: int | None = None
    first = values[0] if values else None
    if isinstance(first, Int) and first.code == TypeCode.TYPE_HINT:
        fourcc = first.fourcc
        del values[0]
    first = values[0] if values else None
    if isinstance(first, Int) and first.code == TypeCode.HINT8:
        flags = first.value
        del values[0]
    if len(values) != 3:
        raise ProtocolError(f"a frame response holds UINT16 width, UINT16 height and INTS8 pixels, got {values!r}")
    w, h, pixels = values
    if not (isinstance(w, Int) and w.size == 2 and isinstance(h, Int) and h.size == 2):
        raise ProtocolError(f"a frame response holds UINT16 width, UINT16 height and INTS8 pixels, got {values!r}")
    if not isinstance(pixels, Array) or pixels.size != 1:
        raise ProtocolError(f"a frame response holds UINT16 width, UINT16 height and INTS8 pixels, got {values!r}")
    width, height = w.value, h.value
    if pixels.count != width * height or not width or not height:
        raise ProtocolError(f"a {width}x{height} frame needs {width * height} pixels, the response has {pixels.count}")
    return RawFrame(pixels.to_numpy().reshape(height, width), fourcc, flags)


def encode_blob(values: Sequence[Value]) -> bytes:
    """A parameter value blob: ``values`` laid out from offset 0 (the spec's §7.2).

    Examples
    --------
    >>> encode_blob([int16(100)]).hex(" ")
    '02 02 64 00'
    """
    return encode_values(values, 0)


def decode_blob(blob: BytesLike) -> tuple[Value, ...]:
    """The values of a parameter blob (ProtocolError if it is malformed)."""
    return decode_values(as_bytes(blob, "blob"), 0)
