"""A host client for a real Pixy2 (or ``pyxy emulate``), over any :class:`~pyxy.devices.Link`.

The rules of the exchange (retries, stale replies, timeouts) are a state
machine without I/O, :class:`pyxy.devices.exchange.Pixy2Exchange`; this
module drives it over a link, as ``Pixy2Server.step`` drives the emulator's
device. Data flow (one call)::

    Pixy2.get_blocks(...) -> GetBlocks packet --exchange.start(request, now, timeout)-->
    exchange.next_event(time.monotonic()):
        Send(data, deadline)  -> the link drained (drain=True) --> link.write(data, deadline - now)
                                 --> exchange.sent() | exchange.send_failed(reason) on DeviceTimeout
        Receive(until)        -> link.read(read_size, until - now) --> exchange.receive_data(bytes)
        Pause(until)          -> time.sleep(until - now)
        Done(reply)           -> returned (blocks, a version, a result, ...)
        Failed(error)         -> raised (DeviceError, DeviceTimeout)

What the exchange does with what comes back::

        no byte for inter_byte_timeout -> Parser.flush(): a header still waiting for its
           while the parser holds some     payload was noise; the search resumes after its sync
        the expected reply          -> returned
        ERROR "program changing"    -> the request is sent again (every call, line calls too)
        changeProg RESULT 0         -> asked again until the result is positive: the
                                       program runs (as the host libraries poll)
        ERROR "busy" (getBlocks,    -> asked again after a short pause, until new data
              getFeatures)             or the deadline
        other ERROR codes           -> DeviceError(code=ErrorCode...)
        a header of the reply's     -> once the line is quiet (inter_byte_timeout) with no
          type (or ERROR) whose        good reply, the request is sent once more; a second
          checksum failed              such failure raises DeviceError(code=None)
        other checksum failures     -> noise that looked like a header: skipped
        replies of other types      -> stale (a late answer to an earlier call): skipped
        nothing by the deadline     -> DeviceTimeout (a PyxyError and a TimeoutError)
        a write not taken in time   -> DeviceTimeout (the other side stopped reading)

Each call has ``timeout`` seconds in all, writes and retries included. Each
call starts with a fresh parser, and on links that can say "nothing there"
(serial, in memory) with what is already waiting drained, so a reply that
came after an earlier timeout is never taken for this call's.

Why a failed checksum is not a reason to send the request again at once:
noise before the reply can look like a header (``af c1 0f 10``: a version
reply, 16 bytes), take the first 16 bytes of the real reply as its payload
and fail its checksum. The parser then searches on from the byte after that
false sync and finds the real reply; resending at once would have drained
it. So the client waits until the line goes quiet, and resends only if what
failed could have been its reply (its type or ERROR, a length that type
allows) and no good reply followed.

DeviceError or DeviceTimeout on a link that carries only garbage: the call
ends in DeviceTimeout. No reply came, and a TimeoutError is what a caller
retrying on a flaky link catches. DeviceError(code=None, "checksum failed
twice") is kept for the case it names: twice, a packet that could only be
this call's reply (the expected type or ERROR, a length that type allows, a
complete payload) arrived damaged and the line then went quiet. Random
bytes make such a packet about once in 10**9 bytes, so a garbage link does
not produce it (issue 15 saw it on one call in 10: every failed checksum,
noise included, counted).
"""

from __future__ import annotations

import time
from types import TracebackType
from typing import Any, TypeVar

from pyxy._validate import check_int, check_seconds
from pyxy.blocks import Blocks
from pyxy.devices.exchange import (
    INTER_BYTE_TIMEOUT,
    Done,
    Failed,
    Pause,
    Pixy2Exchange,
    Pixy2Stats,
    Receive,
    Send,
)
from pyxy.devices.links import PIXY_I2C_ADDRESS, I2cLink, Link, SerialLink, SpiLink
from pyxy.errors import DeviceTimeout
from pyxy.protocol import pixy2 as p2

__all__ = ["INTER_BYTE_TIMEOUT", "Pixy2", "Pixy2Stats"]

_R = TypeVar("_R", bound=p2.Reply)

_DRAIN_READS = 8  # at most this many non-blocking reads to empty a link before a request


class Pixy2:
    """A Pixy2 on a link: the camera, colour tracking, line tracking and video calls.

    Parameters
    ----------
    link:
        Any :class:`~pyxy.devices.Link`; or use :meth:`open_serial`,
        :meth:`open_spi`, :meth:`open_i2c`.
    timeout:
        Seconds each call may take, retries included (> 0).
    checksum:
        Send requests with a checksum (``af c1``; the default) or without
        (``ae c1``, as the Arduino library does).
    drain:
        Empty what is waiting on the link before each request. Right for
        links that can say "nothing" (serial, in memory); SPI and I2C always
        return bytes, so their openers turn it off.
    read_size:
        Bytes asked of ``link.read`` at a time.
    inter_byte_timeout:
        Seconds without a byte after which a header still waiting for its
        payload is taken for noise and searched past (default 0.05,
        :data:`INTER_BYTE_TIMEOUT`); also how long the line must be quiet
        before a request whose reply failed its checksum is sent again.
    frame_size:
        ``(width, height)`` getBlocks' blocks must lie in (default Pixy2's
        316x208); see :func:`pyxy.protocol.pixy2.block_fields_ok`.

    Attributes
    ----------
    exchange:
        The :class:`~pyxy.devices.exchange.Pixy2Exchange` holding the rules and the counters.
    stats:
        :class:`Pixy2Stats`: requests, busy and "program changing" answers
        retried, checksum retries, flushes, stale replies, timeouts.
    resolution:
        ``(width, height)`` from the last getResolution (None before one).

    Examples
    --------
    ::

        with Pixy2.open_serial("/dev/ttyUSB0") as pixy:
            print(pixy.get_version())
            for block in pixy.get_blocks():
                print(block.signature, block.x, block.y, block.index, block.age)
    """

    def __init__(
        self,
        link: Link,
        *,
        timeout: float = 1.0,
        checksum: bool = True,
        drain: bool = True,
        read_size: int = 4096,
        inter_byte_timeout: float = INTER_BYTE_TIMEOUT,
        frame_size: tuple[int, int] = p2.FRAME_SIZE,
    ) -> None:
        self.timeout = check_seconds(timeout, "timeout")
        self._read_size = check_int(read_size, "read_size", minimum=1)
        self.exchange = Pixy2Exchange(checksum=checksum, inter_byte_timeout=inter_byte_timeout, frame_size=frame_size)
        self.link = link
        self._drain = bool(drain)
        self.resolution: tuple[int, int] | None = None

    @property
    def stats(self) -> Pixy2Stats:
        """What this client has done so far: requests, retries, stale replies, timeouts (:class:`Pixy2Stats`)."""
        return self.exchange.stats

    @property
    def inter_byte_timeout(self) -> float:
        """Seconds of quiet after which a header waiting for its payload is taken for noise (see the parameter)."""
        return self.exchange.inter_byte_timeout

    @inter_byte_timeout.setter
    def inter_byte_timeout(self, seconds: float) -> None:
        self.exchange.inter_byte_timeout = check_seconds(seconds, "inter_byte_timeout")

    # ------------------------------------------------------------------ opening

    @classmethod
    def open_serial(cls, port: str, baudrate: int = 19200, timeout: float = 1.0) -> Pixy2:
        """A Pixy2 on a UART or USB-serial port (pyserial, extra ``serial``)."""
        return cls(SerialLink(port, baudrate), timeout=timeout)

    @classmethod
    def open_spi(cls, bus: int = 0, device: int = 0, *, speed_hz: int = 2_000_000, timeout: float = 1.0) -> Pixy2:
        """A Pixy2 on ``/dev/spidev{bus}.{device}`` (spidev, extra ``spi``; SPI mode 3)."""
        return cls(SpiLink(bus, device, speed_hz=speed_hz, mode=3), timeout=timeout, drain=False, read_size=64)

    @classmethod
    def open_i2c(cls, bus: int = 1, address: int = PIXY_I2C_ADDRESS, *, timeout: float = 1.0) -> Pixy2:
        """A Pixy2 on ``/dev/i2c-{bus}`` at ``address`` (smbus2, extra ``i2c``)."""
        return cls(I2cLink(bus, address), timeout=timeout, drain=False, read_size=32)

    @classmethod
    def over_chirp(cls, link: Link, timeout: float = 1.0) -> Pixy2:
        """A Pixy2 on a link carrying Chirp, the USB protocol (a UsbLink, or a pty serving the same bytes).

        Every request goes through the ``ser_packet`` procedure (see
        :func:`pyxy.devices.chirp.pixy2_over_chirp`).
        """
        from pyxy.devices.chirp import pixy2_over_chirp  # chirp imports this module

        return pixy2_over_chirp(link, timeout=timeout)

    @classmethod
    def open_usb(cls, timeout: float = 1.0, *, backend: Any = None) -> Pixy2:
        """The first Pixy2 on USB (pyusb, extra ``usb``): ``Pixy2.over_chirp(UsbLink.find())``."""
        from pyxy.devices.chirp import open_pixy2_usb

        return open_pixy2_usb(timeout=timeout, backend=backend)

    def close(self) -> None:
        """Close the link."""
        self.link.close()

    def __enter__(self) -> Pixy2:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # ------------------------------------------------------------------ camera

    def get_version(self) -> p2.VersionReply:
        """Hardware and firmware versions and the firmware type ("general")."""
        return self._call(p2.GetVersion(), p2.VersionReply)

    def get_resolution(self) -> tuple[int, int]:
        """``(width, height)`` of the running program's frames (316x208; 79x52 for line tracking)."""
        reply = self._call(p2.GetResolution(), p2.ResolutionReply)
        self.resolution = (reply.width, reply.height)
        return self.resolution

    def get_fps(self) -> int:
        """Frames per second the camera runs at."""
        return self._result(p2.GetFPS())

    # ------------------------------------------------------------------ colour tracking

    def get_blocks(self, sigmap: int = 0xFF, max_blocks: int = 255) -> Blocks:
        """The blocks of a new frame, largest first, with tracking index and age.

        Polls while Pixy2 says "busy" (no new frame since the last call)
        until a new frame's blocks or the timeout.

        Parameters
        ----------
        sigmap:
            Which signatures (``pyxy.protocol.pixy2.Sigmap``: bit n-1 for
            signature n, 0x80 colour codes; 0xff all).
        max_blocks:
            At most this many (255: all that fit one reply, 18).
        """
        return self._call(p2.GetBlocks(sigmap, max_blocks), p2.BlocksReply).blocks

    # ------------------------------------------------------------------ controls

    def set_lamp(self, upper: bool | int, lower: bool | int) -> None:
        """Switch the two white LEDs (``upper``) and the RGB LED at full white (``lower``)."""
        self._result(p2.SetLamp(int(upper), int(lower)))

    def set_led(self, red: int, green: int, blue: int) -> None:
        """Set the RGB LED's colour, 0..255 per channel."""
        self._result(p2.SetLED(red, green, blue))

    def set_servos(self, pan: int, tilt: int) -> None:
        """Move the pan and tilt servos, 0..1000 each (500 is the centre)."""
        self._result(p2.SetServos(pan, tilt))

    def set_camera_brightness(self, brightness: int) -> None:
        """Set the camera's brightness (exposure), 0..255."""
        self._result(p2.SetCameraBrightness(brightness))

    def change_prog(self, name: str) -> int:
        """Run the first program whose name starts with ``name`` ("color_connected", "line", "video").

        Pixy2 answers changeProg with 0 while the program is changing and a
        positive result once it runs; this asks again (counted in
        ``stats.prog_changing``) until then, within :attr:`timeout`.
        Returns that result and refreshes :attr:`resolution`, which changes
        with the program.

        Raises
        ------
        DeviceError
            No program has such a name (``SER_ERROR_INVALID_REQUEST``).
        DeviceTimeout
            The program did not start within the timeout.
        """
        result = self._call(p2.ChangeProg(name), p2.ResultReply).value
        self.get_resolution()
        return result

    # ------------------------------------------------------------------ line tracking

    def get_main_features(self, features: int = 0x07) -> p2.FeaturesReply:
        """The primary vector and what it meets, of a new frame (polls on busy)."""
        request = p2.GetFeatures(p2.FeatureRequest.LINE_GET_MAIN_FEATURES, features)
        return self._call(request, p2.FeaturesReply)

    def get_all_features(self, features: int = 0x07) -> p2.FeaturesReply:
        """Every vector, intersection and barcode of a new frame (polls on busy)."""
        request = p2.GetFeatures(p2.FeatureRequest.LINE_GET_ALL_FEATURES, features)
        return self._call(request, p2.FeaturesReply)

    def set_mode(self, mode: int) -> None:
        """Line-tracking options (``pyxy.protocol.pixy2.LineMode`` bits)."""
        self._result(p2.SetMode(mode))

    def set_next_turn(self, angle: int) -> None:
        """Take the branch nearest ``angle`` degrees at the next intersection (0 straight, +90 left)."""
        self._result(p2.SetNextTurn(angle))

    def set_default_turn(self, angle: int) -> None:
        """The branch angle taken at intersections when no next turn is set."""
        self._result(p2.SetDefaultTurn(angle))

    def set_vector(self, index: int) -> None:
        """Make the vector with this tracking index the primary one (manual vector select mode)."""
        self._result(p2.SetVector(index))

    def reverse_vector(self) -> None:
        """Swap the primary vector's head and tail."""
        self._result(p2.ReverseVector())

    # ------------------------------------------------------------------ video

    def get_rgb(self, x: int, y: int, saturate: bool = True) -> tuple[int, int, int]:
        """The colour ``(r, g, b)`` around (x, y), averaged over 5x5; ``saturate`` scales it to full brightness."""
        value = self._result(p2.GetRGB(x, y, saturate))
        return (value >> 16) & 0xFF, (value >> 8) & 0xFF, value & 0xFF

    # ------------------------------------------------------------------ the exchange

    def call(self, request: p2.Request) -> p2.Reply:
        """Send any request and return its reply, with every rule of the exchange (retries, timeouts).

        The reply is the request's type (:func:`pyxy.devices.exchange.expected_reply`);
        a negative RESULT, an ERROR the rules do not retry, a reply damaged
        twice raise :class:`~pyxy.errors.DeviceError`, no reply in time
        :class:`~pyxy.errors.DeviceTimeout`.
        """
        exchange = self.exchange
        link = self.link
        now = time.monotonic()
        exchange.start(request, now=now, timeout=self.timeout)
        while True:
            event = exchange.next_event(now)
            if isinstance(event, Receive):
                data = link.read(self._read_size, max(0.0, event.until - now))
                if data:
                    exchange.receive_data(data)
            elif isinstance(event, Send):
                if self._drain:  # a reply that came after an earlier call timed out is not this call's
                    for _ in range(_DRAIN_READS):
                        if not link.read(self._read_size, 0.0):
                            break
                try:
                    link.write(event.data, max(0.0, event.deadline - time.monotonic()))
                except DeviceTimeout as exc:
                    exchange.send_failed(str(exc))
                else:
                    exchange.sent()
            elif isinstance(event, Pause):
                time.sleep(max(0.0, event.until - now))
            elif isinstance(event, Done):
                return event.reply
            else:
                assert isinstance(event, Failed)
                raise event.error
            now = time.monotonic()

    def _call(self, request: p2.Request, expected: type[_R]) -> _R:
        reply = self.call(request)
        assert isinstance(reply, expected)
        return reply

    def _result(self, request: p2.Request) -> int:
        return self._call(request, p2.ResultReply).value
