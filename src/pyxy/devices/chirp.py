"""Chirp calls over any pyxy link, and Pixy2's serial packets through ``ser_packet``.

Data flow::

    ChirpHost(link).call("cam_getFrame", ...) --chirp.Session--> link.write (one message: 64 bytes, then the rest)
        link.read(decoder.next_read_size) --chirp.Session.receive_data--> Answer | XData (queued) | Stale (skipped)
        nothing by the deadline -> DeviceTimeout; the link is drained and INIT sent again before the next call
        a malformed message while waiting -> DeviceError; the same recovery
    Pixy2(SerPacketLink(host)): pixy2.encode(request) --SerPacketLink.write--> ser_packet(type, payload)
        --> the reply rebuilt as "ae c1 type len payload" --SerPacketLink.read--> the Pixy2 client's parser
    ChirpCamera(host) (pyxy.devices.camera): version, stop / run, raw Bayer frames, parameters

The link is usually a :class:`pyxy.devices.usb.UsbLink`; anything with the
Link interface that carries the USB link's bytes works (a pseudo-terminal,
an in-memory pair), which is how the tests run the whole stack without a
camera. Recovery follows the spec's §8.3: after a timeout or a malformed
answer the host empties the link (reads of 512 bytes with the shortest
timeout until nothing comes) so a late answer is not taken for the next
call's, and sends INIT again (it also reconnects a camera that gave up
after its own send failures).

Pixy2 is reached through :class:`SerPacketLink`, a Link adapter: the
:class:`pyxy.devices.Pixy2` client writes its serial request packets to it
and reads the replies, unchanged, so whatever that client does (retries on
"busy" and "program changing", timeouts) works on USB too.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from types import TracebackType
from typing import Any

from pyxy._validate import check_int, check_seconds
from pyxy.blocks import Block, Blocks
from pyxy.devices.links import Link
from pyxy.devices.pixy2 import Pixy2
from pyxy.devices.usb import UsbLink
from pyxy.errors import DeviceError, DeviceTimeout, ProtocolError
from pyxy.protocol import chirp

__all__ = [
    "ChirpHost",
    "ChirpHostStats",
    "SerPacketLink",
    "blocks_from_xdata",
    "open_pixy2_usb",
    "pixy2_over_chirp",
]


# --------------------------------------------------------------------------- the Chirp host


@dataclass(slots=True)
class ChirpHostStats:
    """What a :class:`ChirpHost` has done (counters only grow).

    Attributes
    ----------
    calls:
        Calls answered. ``timeouts``: calls that got no answer in time.
    stale:
        Responses skipped because no call of their type waited (late answers).
    malformed:
        Messages whose values did not decode.
    xdata_dropped:
        XDATA messages dropped because nobody read them (beyond ``max_xdata``).
    reinits:
        INITs sent again to recover after a timeout or a malformed answer.
    """

    calls: int = 0
    timeouts: int = 0
    stale: int = 0
    malformed: int = 0
    xdata_dropped: int = 0
    reinits: int = 0


class ChirpHost:
    """Chirp calls over any link: INIT at open, procedure ids enumerated once, one call at a time.

    Parameters
    ----------
    link:
        A :class:`UsbLink`, or any pyxy link carrying the same bytes.
    timeout:
        Seconds each call may take (> 0); upstream waits 1 s for an answer.
    hint_interest:
        Ask for hints and XDATA (Pixy 1's block stream needs it; pyxy sends
        0 to a Pixy2, as libpixyusb2 does).
    max_xdata:
        XDATA messages kept for :meth:`xdata` (oldest dropped beyond).
    init:
        Send INIT now (and raise if it is not answered).

    Raises
    ------
    DeviceTimeout
        INIT was not answered: no Chirp device on the link (a camera still
        booting, one in firmware-update mode).
    """

    def __init__(
        self,
        link: Link,
        *,
        timeout: float = 1.0,
        hint_interest: bool = False,
        max_xdata: int = 100,
        init: bool = True,
    ) -> None:
        self.link = link
        self.timeout = check_seconds(timeout, "timeout")
        self.session = chirp.Session(hint_interest=hint_interest)
        self.stats = ChirpHostStats()
        self._xdata: deque[chirp.XData] = deque()
        self._max_xdata = max_xdata
        self._needs_init = True
        self._closed = False
        if init:
            self.init()

    def init(self) -> int:
        """Send INIT (the link's block size 64) and return the device's result; drains first."""
        self._drain()
        self._needs_init = False
        answer = self._exchange(self.session.init(), "INIT", self._deadline(None))
        if answer.result < 0:
            raise DeviceError(f"Chirp INIT failed with {answer.result}", answer.result)
        return answer.result

    def _deadline(self, timeout: float | None) -> float:
        return time.monotonic() + (self.timeout if timeout is None else timeout)

    def _drain(self) -> None:
        # Empty the link before a new exchange, so a late answer is not taken for the next one.
        self.session.abandon()
        self.session.decoder.flush()
        for _ in range(64):
            if not self.link.read(chirp.CHUNK_SIZE * 8, 0.0):
                break
        self.session.decoder.flush()

    def _recover(self) -> None:
        self._needs_init = True

    def proc_id(self, name: str, timeout: float | None = None) -> int | None:
        """The device's id for procedure ``name`` (enumerated once, then cached), or None if it has none."""
        if name not in self.session.procs:
            self._before_call()
            self._exchange(self.session.enumerate(name), f"ENUMERATE {name!r}", self._deadline(timeout))
        proc = self.session.procs[name]
        return None if proc < 0 else proc

    def has(self, name: str) -> bool:
        """Whether the device has procedure ``name`` (Pixy2 has ``ser_packet``, Pixy 1 does not)."""
        return self.proc_id(name) is not None

    def _before_call(self) -> None:
        if self._closed:
            raise DeviceError("the Chirp host is closed")
        if self._needs_init:
            self.stats.reinits += 1
            self.init()

    def call(self, name: str, *args: chirp.Value, timeout: float | None = None) -> chirp.Response:
        """Call procedure ``name`` with ``args`` (Chirp values, in the procedure's registered types).

        Returns the response (its ``result`` and values): checking them is
        the caller's, as their meaning is the procedure's.

        Raises
        ------
        DeviceError
            The device has no such procedure (code -7, as libpixyusb2), or
            its answer was malformed (the link is drained and INIT sent
            again before the next call).
        DeviceTimeout
            No answer within ``timeout`` (default :attr:`timeout`); the same
            recovery follows.
        """
        deadline = self._deadline(timeout)
        proc = self.proc_id(name, timeout)
        if proc is None:
            raise DeviceError(f"the camera has no procedure {name!r}", chirp.ResultCode.ERROR_INVALID_COMMAND)
        self._before_call()
        answer = self._exchange(self.session.call(proc, *args), name, deadline)
        self.stats.calls += 1
        return answer

    def _exchange(self, wire: bytes, what: str, deadline: float) -> chirp.Response:
        try:
            self.link.write(wire, max(0.0, deadline - time.monotonic()))
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    self.stats.timeouts += 1
                    raise DeviceTimeout(f"Chirp {what}: no answer within {self.timeout:g} s")
                data = self.link.read(self.session.decoder.next_read_size, left)
                if not data:
                    continue
                for event in self.session.receive_data(data):
                    if isinstance(event, chirp.Answer):
                        return event.response
                    if isinstance(event, chirp.XData):
                        self._keep(event)
                    elif isinstance(event, chirp.Stale):
                        self.stats.stale += 1
                    elif isinstance(event, chirp.Malformed):
                        self.stats.malformed += 1
                        if self.session.pending is not None:
                            raise DeviceError(
                                f"Chirp {what}: a malformed message came instead of the answer: {event.reason}"
                            )
        except BaseException:
            self.session.abandon()
            self._recover()
            raise

    def _keep(self, xdata: chirp.XData) -> None:
        self._xdata.append(xdata)
        while len(self._xdata) > self._max_xdata:
            self._xdata.popleft()
            self.stats.xdata_dropped += 1

    def xdata(self, timeout: float = 0.0) -> list[chirp.XData]:
        """The XDATA messages received so far (Pixy 1's blocks), reading the link for up to ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while not self._xdata:
            left = deadline - time.monotonic()
            data = self.link.read(self.session.decoder.next_read_size, max(0.0, left))
            if data:
                for event in self.session.receive_data(data):
                    if isinstance(event, chirp.XData):
                        self._keep(event)
                    elif isinstance(event, chirp.Stale):
                        self.stats.stale += 1
            if left <= 0:
                break
        out = list(self._xdata)
        self._xdata.clear()
        return out

    def close(self, *, say_goodbye: bool = True) -> None:
        """Send INIT with block size 0 (the camera returns to its default program), then close the link."""
        if self._closed:
            return
        try:
            if say_goodbye and not self._needs_init:
                self._drain()
                self._exchange(self.session.init(0), "INIT 0", self._deadline(min(self.timeout, 0.5)))
        except (DeviceError, DeviceTimeout):
            pass
        finally:
            self._closed = True
            self.link.close()

    def __enter__(self) -> ChirpHost:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


# --------------------------------------------------------------------------- Pixy2's serial packets inside ser_packet


class SerPacketLink:
    """A pyxy link that carries Pixy2 serial packets through a :class:`ChirpHost`'s ``ser_packet`` calls.

    What the :class:`~pyxy.devices.Pixy2` client writes (whole request
    packets, ``ae c1`` or ``af c1``) becomes ``ser_packet(type, payload)``
    calls; each answer is rebuilt as the reply packet ``ae c1 type length
    payload`` (as libpixyusb2 does) and handed to the client's reads. So
    ``Pixy2(SerPacketLink(host))`` is the serial client over USB, with no
    change to it. Calls are synchronous: a reply is there as soon as
    ``write`` returns.

    Bytes that do not make a whole packet yet wait for the rest; garbage
    before a sync is dropped (counted in :attr:`bytes_dropped`).
    """

    def __init__(self, host: ChirpHost) -> None:
        self.host = host
        self._pending = bytearray()
        self._replies = bytearray()
        self.bytes_dropped = 0

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """Send every whole request packet in ``data`` as a ``ser_packet`` call (within ``timeout`` each).

        Raises
        ------
        DeviceTimeout, DeviceError
            From :meth:`ChirpHost.call`, and a DeviceError for an answer
            that is not a ``ser_packet`` reply.
        """
        self._pending += data
        buf = self._pending
        while True:
            start = next((i for i in range(len(buf) - 1) if buf[i] in (0xAE, 0xAF) and buf[i + 1] == 0xC1), -1)
            if start < 0:
                keep = 1 if buf and buf[-1] in (0xAE, 0xAF) else 0
                self.bytes_dropped += len(buf) - keep
                del buf[: len(buf) - keep]
                return
            self.bytes_dropped += start
            del buf[:start]
            header = 6 if buf[0] == 0xAF else 4
            if len(buf) < header or len(buf) < header + buf[3]:
                return
            packet = bytes(buf[: header + buf[3]])
            del buf[: len(packet)]
            response = self.host.call("ser_packet", *chirp.ser_packet_args(packet), timeout=timeout)
            try:
                self._replies += chirp.ser_packet_reply(response)
            except ProtocolError as exc:
                raise DeviceError(f"Pixy2 ser_packet: {exc} (result {response.result})") from None

    def read(self, n: int, timeout: float | None) -> bytes:
        """Up to ``n`` bytes of the replies; with none waiting, ``b""`` after ``timeout`` seconds (none will come)."""
        n = check_int(n, "n", minimum=1)
        if not self._replies:
            wait = self.host.timeout if timeout is None else timeout
            if wait > 0:
                time.sleep(min(wait, self.host.timeout))
            return b""
        data = bytes(self._replies[:n])
        del self._replies[:n]
        return data

    def close(self) -> None:
        """Close the Chirp host (and its link)."""
        self.host.close()


def pixy2_over_chirp(link: Link, *, timeout: float = 1.0) -> Pixy2:
    """The :class:`~pyxy.devices.Pixy2` client over a link carrying Chirp (a :class:`UsbLink`, a pty, ...).

    INIT is sent now; every request then goes through ``ser_packet``
    (without checksums, as libpixyusb2 sends them). ``pixy.link`` is the
    :class:`SerPacketLink`, ``pixy.link.host`` the :class:`ChirpHost`.

    Raises
    ------
    DeviceTimeout
        No Chirp device answered INIT.
    DeviceError
        The device has no ``ser_packet`` (a Pixy 1: use :class:`pyxy.devices.camera.ChirpCamera`).
    """
    host = ChirpHost(link, timeout=timeout)
    try:
        if not host.has("ser_packet"):
            raise DeviceError("the camera has no ser_packet procedure: it is a Pixy 1, not a Pixy2", -7)
    except BaseException:
        host.close()
        raise
    return Pixy2(SerPacketLink(host), timeout=timeout, checksum=False)


def open_pixy2_usb(*, timeout: float = 1.0, backend: Any = None, reset: bool | None = None) -> Pixy2:
    """The first Pixy2 on USB as a :class:`~pyxy.devices.Pixy2` client: ``pixy2_over_chirp(UsbLink.find())``."""
    link = UsbLink.find(backend=backend, reset=reset)
    try:
        return pixy2_over_chirp(link, timeout=timeout)
    except BaseException:
        link.close()
        raise


def blocks_from_xdata(message: chirp.XData) -> Blocks | None:
    """The blocks of a Pixy 1 block message (``CCB1``/``CCB2``, or the same two arrays without the hints), else None.

    As libpixyusb reads them (spec §6.1): INTS16 arrays of 5-word normal
    blocks (signature, left, right, top, bottom) and 6-word colour-code
    blocks (the same and the angle); width = right - left, height = bottom -
    top, x = left + width // 2, y = top + height // 2; colour codes first.
    """
    if message.fourcc not in (None, "CCB1", "CCB2"):
        return None
    arrays = [v for v in message.values if isinstance(v, chirp.Array)]
    plain = [v for v in message.values if not isinstance(v, chirp.Array) and not v.code & 0x40]
    if plain or not 1 <= len(arrays) <= 2 or any(a.code & ~0x40 != chirp.TypeCode.INTS16 for a in arrays):
        return None
    groups = [(arrays[0], 5)] + ([(arrays[1], 6)] if len(arrays) == 2 else [])
    if any(a.count % words for a, words in groups):
        return None
    blocks: list[Block] = []
    for array, words in reversed(groups):
        rows = array.to_numpy(signed=True).reshape(-1, words)
        for row in rows:
            signature, left, right, top, bottom = (int(v) for v in row[:5])
            width, height = right - left, bottom - top
            angle = int(row[5]) if words == 6 else 0
            blocks.append(
                Block(
                    signature=signature & 0xFFFF,
                    x=left + width // 2,
                    y=top + height // 2,
                    width=width,
                    height=height,
                    angle=angle,
                )
            )
    return Blocks.from_blocks(blocks)
