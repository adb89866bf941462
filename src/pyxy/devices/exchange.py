"""The host side of Pixy2's request/reply exchange as a state machine: no I/O, no clock.

:class:`Pixy2Exchange` is to the host what :class:`pyxy.devices.emulator.Pixy2Device`
is to the camera: the rules, without reads, writes or sleeps. A driver
(:class:`pyxy.devices.Pixy2` over any :class:`~pyxy.devices.Link`) asks it what
to do next and reports what happened, passing the time in::

    exchange.start(request, now=t, timeout=s)          one call at a time
    loop:
        exchange.next_event(now) -> Send(data, request, deadline)
                                        write the request; then exchange.sent(),
                                        or exchange.send_failed(reason) if it was not taken
                                 -> Receive(until)  read until ``until``; hand what came to
                                        exchange.receive_data(data) (or, on a transport that
                                        carries whole packets, exchange.receive_packet(packet))
                                 -> Pause(until)    wait until ``until`` without reading
                                 -> Done(reply)     the call's answer
                                 -> Failed(error)   a DeviceError or DeviceTimeout to raise

The rules (what a call does with what comes back)::

    the expected reply (by request type)  -> Done (getResolution: ResolutionReply, getBlocks:
                                             BlocksReply, ...; setters, getFPS, getRGB: RESULT)
    RESULT < 0                            -> Failed(DeviceError(code)): the firmware's error
    ERROR "program changing"              -> Pause (0.5 ms), then Send again (any request)
    changeProg RESULT 0                   -> Pause, then Send again until the result is positive
                                             (the program runs), as the host libraries poll
    ERROR "busy" (getBlocks, getFeatures) -> Pause, then Send again: no new frame yet
    other ERROR codes                     -> Failed(DeviceError(code=ErrorCode...))
    a header of the reply's type (or      -> once the line has been quiet for inter_byte_timeout
      ERROR) whose checksum failed           with no good reply: Send again, once; a second time
                                             Failed(DeviceError(code=None))
    other checksum failures               -> noise that looked like a header: nothing
    the parser holds a header waiting     -> Receive(until = last byte + inter_byte_timeout);
      for its payload                        a quiet line then means the header was false:
                                             Parser.flush() searches past it
    replies of other types                -> stale (a late answer to an earlier call): skipped
    nothing by the deadline               -> Failed(DeviceTimeout) (changeProg that answered 0:
                                             "the program did not start")
    a write not taken in time             -> Failed(DeviceTimeout) ("not sent")

Each call has ``timeout`` seconds in all, writes and retries included; every
Send starts a fresh parser, so bytes of an attempt never mix with the next
one's. Emptying the link of what came after an earlier call timed out is
the driver's (only it can tell "nothing there"); see ``Pixy2(drain=...)``.
The long reasoning behind the checksum rule is in :mod:`pyxy.devices.pixy2`.

Transports. A byte stream (UART, SPI, I2C, a pty) feeds
:meth:`~Pixy2Exchange.receive_data`. A transport that carries whole packets,
such as USB, where Chirp's ``ser_packet`` procedure takes a request's type
and payload (``Send.request``) and answers with one reply, hands the reply
to :meth:`~Pixy2Exchange.receive_packet`: the same rules, without the
parser, the flush or checksums. Nothing else follows a synchronous call's
answer, so such a driver may treat ``Receive`` as "nothing will come" and
wait for its ``until`` (the call then ends in a timeout, as on a silent line).

Examples
--------
>>> exchange = Pixy2Exchange()
>>> exchange.start(p2.GetFPS(), now=0.0, timeout=1.0)
>>> exchange.next_event(0.0)
Send(data=b'\\xaf\\xc1\\x18\\x00\\x00\\x00', request=GetFPS(), deadline=1.0)
>>> exchange.sent()
>>> exchange.next_event(0.001)
Receive(until=1.0)
>>> exchange.receive_data(p2.encode(p2.ErrorReply(p2.ErrorCode.SER_ERROR_PROG_CHANGING)))
>>> exchange.next_event(0.002)
Pause(until=0.0025)
>>> exchange.next_event(0.0025).data.hex(" ")
'af c1 18 00 00 00'
>>> exchange.sent()
>>> exchange.receive_data(p2.encode(p2.ResultReply(60)))
>>> exchange.next_event(0.003)
Done(reply=ResultReply(value=60))
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import TypeAlias

from pyxy._validate import check_seconds
from pyxy.errors import DeviceError, DeviceTimeout, ProtocolError
from pyxy.protocol import pixy2 as p2

__all__ = [
    "INTER_BYTE_TIMEOUT",
    "RETRY_PAUSE",
    "Done",
    "Event",
    "Failed",
    "Pause",
    "Pixy2Exchange",
    "Pixy2Stats",
    "Receive",
    "Send",
    "expected_reply",
]

#: Seconds before asking again after "busy" or "program changing" (the Arduino library waits 500 us to 1 ms).
RETRY_PAUSE = 0.0005
#: Seconds without a byte after which a header still waiting for its payload is taken for noise.
#: A Pixy2 sends a reply in one go (its UART, SPI and I2C transmit from a buffer); a USB-serial
#: adapter may hold bytes for its latency timer (16 ms on FTDI chips), so this leaves room for that.
INTER_BYTE_TIMEOUT = 0.05


@dataclass(slots=True)
class Pixy2Stats:
    """What a :class:`Pixy2Exchange` (and so a :class:`~pyxy.devices.Pixy2` client) has done (counters only grow).

    Attributes
    ----------
    requests:
        Requests sent, retries included.
    busy:
        "Busy" answers polled past (getBlocks, getFeatures with no new frame).
    prog_changing:
        "Program changing" answers retried, and changeProg's RESULT 0 polled past.
    checksum_retries:
        Requests sent again because their reply arrived with a failed
        checksum (and no good reply followed before the line went quiet).
    flushes:
        Times the line went quiet while the parser held bytes back (a
        header waiting for its payload, or what may begin one) and it
        searched past them: noise that looked like the start of a packet.
    stale_replies:
        Replies of another type skipped (late answers to earlier calls).
    timeouts:
        Calls that ended in DeviceTimeout.
    """

    requests: int = 0
    busy: int = 0
    prog_changing: int = 0
    checksum_retries: int = 0
    flushes: int = 0
    stale_replies: int = 0
    timeouts: int = 0


# --------------------------------------------------------------------------- events


@dataclass(frozen=True, slots=True)
class Send:
    """Write ``data`` (the encoded ``request``) within ``deadline``; then call ``sent()`` or ``send_failed()``."""

    data: bytes
    request: p2.Request
    deadline: float


@dataclass(frozen=True, slots=True)
class Receive:
    """Read, giving what comes to ``receive_data``; ask again by ``until`` even if nothing came."""

    until: float


@dataclass(frozen=True, slots=True)
class Pause:
    """Wait until ``until`` without reading, then ask again."""

    until: float


@dataclass(frozen=True, slots=True)
class Done:
    """The call's answer."""

    reply: p2.Reply


@dataclass(frozen=True, slots=True)
class Failed:
    """The call failed: raise ``error`` (a DeviceError, or a DeviceTimeout, which is also a TimeoutError)."""

    error: DeviceError | DeviceTimeout


#: What :meth:`Pixy2Exchange.next_event` returns.
Event: TypeAlias = Send | Receive | Pause | Done | Failed


_REPLIES: dict[type[p2.Request], type[p2.Reply]] = {
    p2.GetVersion: p2.VersionReply,
    p2.GetResolution: p2.ResolutionReply,
    p2.GetBlocks: p2.BlocksReply,
    p2.GetFeatures: p2.FeaturesReply,
}
_POLL_BUSY = (p2.GetBlocks, p2.GetFeatures)  # "busy": no new frame yet; ask again
# Firmware names of the requests answered with a RESULT, for its error messages.
_RESULT_NAMES: dict[type[p2.Request], str] = {
    p2.ChangeProg: "changeProg",
    p2.GetFPS: "getFPS",
    p2.SetCameraBrightness: "setCameraBrightness",
    p2.SetServos: "setServos",
    p2.SetLED: "setLED",
    p2.SetLamp: "setLamp",
    p2.SetMode: "setMode",
    p2.SetVector: "setVector",
    p2.SetNextTurn: "setNextTurn",
    p2.SetDefaultTurn: "setDefaultTurn",
    p2.ReverseVector: "reverseVector",
    p2.GetRGB: "getRGB",
}
_ERROR_TYPE = int(p2.PacketType.PIXY_TYPE_RESPONSE_ERROR)


def expected_reply(request: p2.Request) -> type[p2.Reply]:
    """The reply type that answers ``request`` (an ERROR may come instead).

    >>> expected_reply(p2.GetBlocks()).__name__
    'BlocksReply'
    >>> expected_reply(p2.SetLED(1, 2, 3)).__name__
    'ResultReply'
    """
    return _REPLIES.get(type(request), p2.ResultReply)


def _describe(request: p2.Request) -> str:
    # The firmware's name of a RESULT request, with what tells calls apart.
    if isinstance(request, p2.ChangeProg):
        return f"changeProg({request.name!r})"
    if isinstance(request, p2.GetRGB):
        return f"getRGB({request.x}, {request.y})"
    return _RESULT_NAMES.get(type(request), type(request).__name__)


class _State(Enum):
    IDLE = "idle"  # no call, or the last one ended
    SEND = "send"  # the request is to go out
    SENDING = "sending"  # a Send was given; waiting for sent() or send_failed()
    RECEIVE = "receive"  # waiting for the reply
    PAUSE = "pause"  # asking again after a pause
    DONE = "done"  # an outcome is ready for next_event


class Pixy2Exchange:
    """The rules of one Pixy2 call at a time, for any transport (see the module docstring).

    Parameters
    ----------
    checksum:
        Send requests with a checksum (``af c1``; the default) or without
        (``ae c1``, as the Arduino library and libpixyusb2 do).
    inter_byte_timeout:
        Seconds without a byte after which a header still waiting for its
        payload is taken for noise and searched past; also how long the
        line must be quiet before a request whose reply failed its checksum
        is sent again (> 0, default :data:`INTER_BYTE_TIMEOUT`).
    retry_pause:
        Seconds to pause before asking again after "busy" or "program
        changing" (>= 0, default :data:`RETRY_PAUSE`).
    frame_size:
        ``(width, height)`` getBlocks' blocks must lie in (default Pixy2's
        316x208); see :func:`pyxy.protocol.pixy2.block_fields_ok`.

    Attributes
    ----------
    stats:
        :class:`Pixy2Stats`, over every call.
    """

    def __init__(
        self,
        *,
        checksum: bool = True,
        inter_byte_timeout: float = INTER_BYTE_TIMEOUT,
        retry_pause: float = RETRY_PAUSE,
        frame_size: tuple[int, int] = p2.FRAME_SIZE,
    ) -> None:
        self.inter_byte_timeout = check_seconds(inter_byte_timeout, "inter_byte_timeout")
        self.retry_pause = check_seconds(retry_pause, "retry_pause", allow_zero=True)
        self._frame_size = p2.Parser(frame_size=frame_size)._frame_size  # ParameterError for no (width, height)
        self.checksum = bool(checksum)
        self.stats = Pixy2Stats()
        self._state = _State.IDLE
        self._outcome: Done | Failed | None = None
        self._request: p2.Request = p2.GetVersion()
        self._expected: type[p2.Reply] = p2.VersionReply
        self._could_be_reply: frozenset[int] = frozenset()
        self._wire = b""
        self._what = ""
        self._timeout = 0.0
        self._deadline = 0.0
        self._parser = p2.Parser(frame_size=self._frame_size)
        self._damaged = False  # a packet that could have been the reply failed its checksum
        self._checksum_retries_left = 1
        self._polls = 0  # changeProg answers of 0 (the program is changing)
        self._fresh = False  # bytes came since the last next_event
        self._last_byte = 0.0  # when bytes last came (or the parser was last flushed)
        self._pause_until: float | None = None

    @property
    def in_call(self) -> bool:
        """Whether a call is under way (started, no Done or Failed given yet)."""
        return self._state is not _State.IDLE

    # ------------------------------------------------------------------ inputs

    def start(self, request: p2.Request, *, now: float, timeout: float) -> None:
        """Begin a call of ``request``, which has ``timeout`` seconds from ``now``; any earlier call is abandoned.

        Raises
        ------
        ProtocolError
            ``request`` is no Pixy2 request (a TypeError for another object).
        ParameterError
            ``timeout`` is not a number > 0.
        """
        if not isinstance(request, p2.Request):
            raise TypeError(f"request must be a pyxy.protocol.pixy2 request, got {type(request).__name__}")
        self._timeout = check_seconds(timeout, "timeout")
        self._wire = p2.encode(request, checksum=self.checksum)
        self._request = request
        self._expected = expected_reply(request)
        self._could_be_reply = frozenset((int(self._expected.TYPE), _ERROR_TYPE))
        self._what = type(request).__name__
        self._deadline = now + self._timeout
        self._checksum_retries_left = 1
        self._polls = 0
        self._outcome = None
        self._pause_until = None
        self._state = _State.SEND

    def sent(self) -> None:
        """The request of the last :class:`Send` went out whole."""
        self._expect(_State.SENDING, "sent()")
        self.stats.requests += 1
        self._parser = p2.Parser(frame_size=self._frame_size)
        self._damaged = False
        self._fresh = False
        self._state = _State.RECEIVE

    def send_failed(self, reason: str) -> None:
        """The request of the last :class:`Send` was not taken by its deadline (``reason`` says why): the call fails."""
        self._expect(_State.SENDING, "send_failed()")
        self._timed_out(f"Pixy2 {self._what}: the request was not sent within {self._timeout:g} s ({reason})")

    def receive_data(self, data: bytes | bytearray) -> None:
        """Bytes from the camera (any chunk of a byte stream); ignored unless a reply is awaited."""
        if self._state is not _State.RECEIVE or not data:
            return
        self._fresh = True
        self._packets(self._parser.feed(data))
        if self._state is _State.RECEIVE:
            self._damaged = self._damaged or bool(self._parser.damaged_types & self._could_be_reply)

    def receive_packet(self, packet: p2.Packet) -> None:
        """A whole reply from a transport that carries packets (USB's ``ser_packet``); ignored unless one is awaited."""
        if self._state is _State.RECEIVE:
            self._packets([packet])

    # ------------------------------------------------------------------ output

    def next_event(self, now: float) -> Event:
        """What to do next, at time ``now`` (the driver's clock, the one ``start`` was given).

        Raises
        ------
        ProtocolError
            No call was started, or a :class:`Send` was not answered with
            ``sent()`` or ``send_failed()``: the driver's mistake.
        """
        if self._state is _State.RECEIVE:
            self._check_quiet(now)
        if self._state is _State.RECEIVE:
            if now >= self._deadline:
                self._timed_out(f"Pixy2 {self._what}: no reply within {self._timeout:g} s")
            elif self._parser.buffered or self._damaged:
                return Receive(min(self._deadline, self._last_byte + self.inter_byte_timeout))
            else:
                return Receive(self._deadline)
        if self._state is _State.PAUSE:
            if self._pause_until is None:
                self._pause_until = min(now + self.retry_pause, self._deadline)
            if now < self._pause_until:
                return Pause(self._pause_until)
            self._pause_until = None
            self._state = _State.SEND
        if self._state is _State.SEND:
            if now < self._deadline:
                self._state = _State.SENDING
                return Send(self._wire, self._request, self._deadline)
            self._timed_out(
                f"Pixy2 {self._what}: the request was not sent within {self._timeout:g} s (no time left to send)"
            )
        if self._state is _State.DONE:
            outcome = self._outcome
            assert outcome is not None
            self._outcome = None
            self._state = _State.IDLE
            return outcome
        if self._state is _State.SENDING:
            raise ProtocolError("next_event() after a Send: report it with sent() or send_failed() first")
        raise ProtocolError("next_event() with no call under way: start() one first")

    # ------------------------------------------------------------------ the rules

    def _expect(self, state: _State, what: str) -> None:
        if self._state is not state:
            raise ProtocolError(f"{what} without a Send waiting for its outcome")

    def _finish(self, outcome: Done | Failed) -> None:
        self._outcome = outcome
        self._state = _State.DONE

    def _timed_out(self, message: str) -> None:
        self.stats.timeouts += 1
        if self._polls:  # changeProg answered "changing" until the time was up
            assert isinstance(self._request, p2.ChangeProg)
            message = f"Pixy2 changeProg({self._request.name!r}): the program did not start within {self._timeout:g} s"
        self._finish(Failed(DeviceTimeout(message)))

    def _check_quiet(self, now: float) -> None:
        # The line has been quiet for inter_byte_timeout while the parser held a
        # header back (it was noise: search past it) or after a damaged reply
        # (send again, once, unless a good reply turned up).
        if self._fresh:
            self._fresh = False
            self._last_byte = now
            return
        if not (self._parser.buffered or self._damaged) or now < self._last_byte + self.inter_byte_timeout:
            return
        if self._parser.buffered:
            self.stats.flushes += 1
        packets = self._parser.flush()
        self._last_byte = now
        if self._damaged and not any(isinstance(p, (self._expected, p2.ErrorReply)) for p in packets):
            if self._checksum_retries_left:
                self._checksum_retries_left -= 1
                self.stats.checksum_retries += 1
                self._state = _State.SEND
            else:
                self._finish(Failed(DeviceError(f"Pixy2 {self._what}: the reply's checksum failed twice", None)))
            return
        self._packets(packets)
        if self._state is _State.RECEIVE:
            self._damaged = self._damaged or bool(self._parser.damaged_types & self._could_be_reply)

    def _packets(self, packets: list[p2.Packet]) -> None:
        for packet in packets:
            if isinstance(packet, p2.ErrorReply):
                self._error(packet.code)
                return
            if isinstance(packet, self._expected):
                self._reply(packet)
                return
            self.stats.stale_replies += 1

    def _error(self, code: int) -> None:
        if code == p2.ErrorCode.SER_ERROR_PROG_CHANGING:
            self.stats.prog_changing += 1
            self._state = _State.PAUSE
        elif code == p2.ErrorCode.SER_ERROR_BUSY and isinstance(self._request, _POLL_BUSY):
            self.stats.busy += 1
            self._state = _State.PAUSE
        else:
            name = code.name if isinstance(code, p2.ErrorCode) else str(code)
            self._finish(Failed(DeviceError(f"Pixy2 {self._what} failed: {name}", code)))

    def _reply(self, reply: p2.Reply) -> None:
        if isinstance(reply, p2.ResultReply):
            value = reply.value
            if value < 0:
                try:
                    code: int = p2.ErrorCode(value)
                    name = code.name  # type: ignore[attr-defined]
                except ValueError:
                    code, name = value, str(value)
                self._finish(Failed(DeviceError(f"Pixy2 {_describe(self._request)} failed: result {name}", code)))
                return
            if value == 0 and isinstance(self._request, p2.ChangeProg):
                # The program is changing: ask again until it runs (a fresh
                # checksum retry for each poll, as each is a call of its own).
                self._polls += 1
                self.stats.prog_changing += 1
                self._checksum_retries_left = 1
                self._state = _State.PAUSE
                return
        self._finish(Done(reply))
