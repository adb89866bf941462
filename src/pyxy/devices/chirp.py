"""Chirp calls over any pyxy link, Pixy2's serial packets through ``ser_packet``, and the camera's own procedures.

Data flow::

    ChirpHost(link).call("cam_getFrame", ...) --chirp.Session--> link.write (one message: 64 bytes, then the rest)
        link.read(decoder.next_read_size) --chirp.Session.receive_data--> Answer | XData (queued) | Stale (skipped)
        nothing by the deadline -> DeviceTimeout; the link is drained and INIT sent again before the next call
        a malformed message while waiting -> DeviceError; the same recovery
    Pixy2(SerPacketLink(host)): pixy2.encode(request) --SerPacketLink.write--> ser_packet(type, payload)
        --> the reply rebuilt as "ae c1 type len payload" --SerPacketLink.read--> the Pixy2 client's parser
    ChirpCamera(host): version, stop / run, raw Bayer frames, parameters (prm_get / prm_set / prm_reload)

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

import os
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from pyxy._validate import check_int, check_seconds
from pyxy.blocks import Block, Blocks
from pyxy.devices.links import Link
from pyxy.devices.pixy2 import Pixy2
from pyxy.devices.usb import UsbLink
from pyxy.errors import DeviceError, DeviceTimeout, ParameterError, ProtocolError
from pyxy.protocol import chirp

if TYPE_CHECKING:
    from pyxy.firmware import FirmwareSignature, PrmFile

__all__ = [
    "SENSOR_SHAPE",
    "ChirpCamera",
    "ChirpHost",
    "ChirpHostStats",
    "Pixy1",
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
        The device has no ``ser_packet`` (a Pixy 1: use :class:`ChirpCamera`).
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


# --------------------------------------------------------------------------- the camera's own procedures

#: The colour program's sensor frame (rows, columns): mode 0x11, what pyxy.firmware.Pipeline.process_bayer takes.
SENSOR_SHAPE = (400, 640)
_SENSOR_STRIP = 100  # rows per cam_getFrame window: 640 x 100 is under both cameras' pixel limits


#: The colour parameters a .prm carries besides signatures: camera parameter id -> pyxy.firmware.Params field.
_PRM_SCALARS = {
    "Min brightness": "min_brightness",
    "Color code multiplier": "color_code_multiplier",
    "Color code mode": "color_code_mode",
    "Signature teach threshold": "teach_threshold",
    "Max blocks": "max_blocks",
    "Max blocks per signature": "max_blocks_per_signature",
    "Min block area": "min_block_area",
}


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


def _single(values: tuple[chirp.Value, ...]) -> Any:
    plain = [_plain(v) for v in values]
    return plain[0] if len(plain) == 1 else tuple(plain)


def _plain(value: chirp.Value) -> Any:
    if isinstance(value, chirp.Int):
        return value.signed if value.code != chirp.TypeCode.TYPE_HINT else value.fourcc
    if isinstance(value, (chirp.Float, chirp.String)):
        return value.value if isinstance(value, chirp.Float) else value.text
    return value.data


def _like(old: chirp.Value, new: object) -> chirp.Value:
    # A new value of the same Chirp type as the parameter's current one (spec §7.2: send the same type).
    if isinstance(new, (chirp.Int, chirp.Float, chirp.String, chirp.Array)):
        return new
    try:
        if isinstance(old, chirp.Int):
            return chirp.Int(old.code, new)  # type: ignore[arg-type]
        if isinstance(old, chirp.Float):
            return chirp.Float(old.code, new)  # type: ignore[arg-type]
        if isinstance(old, chirp.String):
            return chirp.String(new, old.hint)  # type: ignore[arg-type]
        return chirp.Array(old.code, bytes(new))  # type: ignore[call-overload]
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"value {new!r} does not fit the parameter's type: {exc}") from None


class ChirpCamera:
    """A Pixy 1 or Pixy2 through its Chirp procedures: version, program control, raw frames, parameters.

    Parameters
    ----------
    host:
        A :class:`ChirpHost` (use :meth:`open_usb` for the first camera on USB).

    Examples
    --------
    ::

        with ChirpCamera.open_usb() as camera:
            frame = camera.get_raw_frame()          # 208 x 316 Bayer (BGGR) uint8 on a Pixy2
            print(camera.get_param("Min block area"))
    """

    def __init__(self, host: ChirpHost) -> None:
        self.host = host

    @classmethod
    def open_usb(cls, *, timeout: float = 1.0, backend: Any = None, reset: bool | None = None) -> ChirpCamera:
        """The first Pixy on USB (see :meth:`UsbLink.find` for the errors)."""
        link = UsbLink.find(backend=backend, reset=reset)
        try:
            return cls(ChirpHost(link, timeout=timeout))
        except BaseException:
            link.close()
            raise

    @property
    def is_pixy2(self) -> bool:
        """Whether the camera is a Pixy2 (it has ``ser_packet``; a Pixy 1 does not)."""
        return self.host.has("ser_packet")

    def _ok(self, name: str, *args: chirp.Value, timeout: float | None = None) -> chirp.Response:
        response = self.host.call(name, *args, timeout=timeout)
        if response.result < 0:
            raise DeviceError(f"the camera's {name} failed with {response.result}", response.result)
        return response

    def version(self) -> tuple[int, ...]:
        """The ``version`` procedure's numbers: firmware major, minor, build (and on Pixy2 the hardware's)."""
        response = self._ok("version")
        arrays = [v for v in response.values if isinstance(v, chirp.Array)]
        if not arrays:
            raise DeviceError(f"the camera's version answer holds no INTS16: {response.values!r}")
        return tuple(int(x) for x in arrays[0].to_numpy(signed=True))

    def stop(self, timeout: float | None = None) -> None:
        """Stop the running program and wait until it has (``running`` answers 0), as libpixyusb2 does."""
        deadline = time.monotonic() + (self.host.timeout if timeout is None else timeout)
        self._ok("stop")
        while self.running() != 0:
            if time.monotonic() >= deadline:
                raise DeviceTimeout("the camera's program did not stop within the timeout")
            time.sleep(0.005)

    def run(self) -> None:
        """Resume the program (``run``)."""
        self._ok("run")

    def running(self) -> int:
        """0 stopped, 1 running, 2 running with the button overriding."""
        return self.host.call("running").result

    def get_raw_frame(
        self, window: tuple[int, int, int, int, int] | None = None, *, stop: bool = True
    ) -> chirp.RawFrame:
        """A raw Bayer frame (``cam_getFrame``), the program stopped before and resumed after (``stop=True``).

        ``window`` is ``(mode, x, y, width, height)``; the default is the
        full frame of the camera's 0x21 mode: 316x208 on Pixy2
        (:data:`pyxy.protocol.chirp.PIXY2_FRAME`), 320x200 on Pixy 1.

        Raises
        ------
        DeviceError
            The camera refused the window (-1 outside the frame, -2 too
            many pixels, -3 a bad mode) or its answer held no frame.
        """
        if window is None:
            window = chirp.PIXY2_FRAME if self.is_pixy2 else (0x21, 0, 0, 320, 200)
        args = chirp.frame_args(*window)
        if stop:
            self.stop()
        try:
            response = self._ok("cam_getFrame", *args)
        finally:
            if stop:
                self.run()
        try:
            frame = chirp.parse_frame(response)
        except ProtocolError as exc:
            raise DeviceError(f"the camera's frame answer is not a frame: {exc}") from None
        if (frame.width, frame.height) != (window[3], window[4]):
            raise DeviceError(f"asked for a {window[3]}x{window[4]} frame, got {frame.width}x{frame.height}")
        return frame

    def get_sensor_frame(self, *, stop: bool = True) -> np.ndarray:
        """The 640x400 Bayer frame the colour program runs on, as :class:`pyxy.firmware.Pipeline` takes it.

        ``cam_getFrame`` refuses more than 73 664 pixels at once, so the
        frame comes as four 640x100 windows of mode 0x11 (sensor mode 1,
        640x400), at even offsets so the BGGR phase holds (spec §5.3), with
        the program stopped once around all four. The windows are four
        successive grabs: the scene should hold still meanwhile.
        """
        rows = []
        if stop:
            self.stop()
        try:
            for top in range(0, SENSOR_SHAPE[0], _SENSOR_STRIP):
                window = (0x11, 0, top, SENSOR_SHAPE[1], _SENSOR_STRIP)
                rows.append(self.get_raw_frame(window, stop=False).pixels)
        finally:
            if stop:
                self.run()
        return np.ascontiguousarray(np.vstack(rows))

    # ------------------------------------------------------------------ parameters

    def get_param_values(self, name: str) -> tuple[chirp.Value, ...]:
        """A parameter's value blob, decoded (``prm_get``); DeviceError(code=-1) for an unknown name."""
        response = self._ok("prm_get", chirp.string(name))
        blob = response.values[0] if response.values else None
        if not isinstance(blob, chirp.Array):
            raise DeviceError(f"prm_get({name!r}) answered no value blob: {response.values!r}")
        try:
            return chirp.decode_blob(blob.data)
        except ProtocolError as exc:
            raise DeviceError(f"prm_get({name!r}): {exc}") from None

    def get_param(self, name: str) -> Any:
        """A parameter's value: an int, float or str for one value, a signature's raw bytes, a tuple for several."""
        return _single(self.get_param_values(name))

    def set_param(self, name: str, value: object, *, reload: bool = True) -> None:
        """Set a parameter (``prm_set``, written to flash at once) in the type it already has; then ``prm_reload``.

        ``value`` is a number, a str, bytes (a signature's 32 bytes), a
        Chirp value, or a tuple of those for a parameter of several values.
        """
        old = self.get_param_values(name)
        new = value if isinstance(value, tuple) else (value,)
        if len(new) != len(old):
            raise ParameterError(f"parameter {name!r} holds {len(old)} values, got {len(new)}")
        blob = chirp.encode_blob([_like(o, v) for o, v in zip(old, new, strict=True)])
        self._ok("prm_set", chirp.string(name), chirp.ints8(blob))
        if reload:
            self._ok("prm_reload")

    def _set_or_create(self, name: str, value: chirp.Value) -> None:
        # Pixy2 creates an unknown "Signature label N" on prm_set (spec §7.4); other names must exist.
        self._ok("prm_set", chirp.string(name), chirp.ints8(chirp.encode_blob([value])))

    def get_signatures(self) -> tuple[FirmwareSignature, ...]:
        """The camera's seven colour signatures (``signature1`` .. ``signature7``), as :mod:`pyxy.firmware` ones."""
        from pyxy.firmware import FirmwareSignature

        out = []
        for slot in range(1, 8):
            blob = self.get_param(f"signature{slot}")
            if not isinstance(blob, bytes) or len(blob) != 32:
                raise DeviceError(f"signature{slot} is not a 32-byte signature: {blob!r}")
            out.append(FirmwareSignature.from_bytes(blob))
        return tuple(out)

    def set_signatures(
        self,
        signatures: Any,
        *,
        ranges: Sequence[float] | None = None,
        labels: Sequence[str] | None = None,
    ) -> None:
        """Write signatures (a mapping ``{slot: FirmwareSignature}`` or a sequence for slots 1, 2, ...) to the camera.

        Every slot is written (unset ones cleared), with ``ranges`` ("Signature
        N range") and ``labels`` when given, then ``prm_reload`` once, after
        which the firmware rebuilds its lookup table. ``prm_set`` writes the
        camera's flash at once: the signatures survive a power cycle.
        """
        from pyxy.firmware.signature import as_signature_tuple

        sigs = as_signature_tuple(signatures)
        for slot, sig in enumerate(sigs, 1):
            self._set_or_create(f"signature{slot}", chirp.ints8(sig.to_bytes()))
        for slot, value in enumerate(ranges or (), 1):
            self.set_param(f"Signature {slot} range", float(value), reload=False)
        for slot, text in enumerate(labels or (), 1):
            self._set_or_create(f"Signature label {slot}", chirp.string(text))
        self._ok("prm_reload")

    def upload_prm(self, prm: str | os.PathLike[str] | PrmFile) -> None:
        """Upload what a PixyMon ``.prm`` file (one from ``pyxy teach --firmware``) holds: signatures, ranges, labels.

        Also the colour parameters the camera has ("Min brightness", "Min
        block area", "Max blocks", ...); ones it does not know are skipped.
        """
        from pyxy.firmware import read_prm

        prm_file = prm if not isinstance(prm, (str, os.PathLike)) else read_prm(prm)
        params = prm_file.params
        for key, attribute in _PRM_SCALARS.items():
            try:
                self.set_param(key, getattr(params, attribute), reload=False)
            except DeviceError as exc:
                if exc.code != -1:
                    raise
        self.set_signatures(prm_file.signatures, ranges=params.signature_ranges, labels=prm_file.labels)

    def get_pixy1_blocks(self, timeout: float | None = None) -> Blocks:
        """The latest blocks a Pixy 1 streamed as XDATA (open the host with ``hint_interest=True``).

        Waits up to ``timeout`` seconds (default the host's) for a block
        message; DeviceTimeout if none came (an empty frame sends one too).
        """
        wait = self.host.timeout if timeout is None else timeout
        deadline = time.monotonic() + wait
        latest: Blocks | None = None
        while latest is None:
            left = deadline - time.monotonic()
            for message in self.host.xdata(max(0.0, left)):
                blocks = blocks_from_xdata(message)
                if blocks is not None:
                    latest = blocks
            if latest is None and left <= 0:
                raise DeviceTimeout(f"no block message from the Pixy 1 within {wait:g} s")
        return latest

    def close(self) -> None:
        """Say goodbye to the camera and close the link."""
        self.host.close()

    def __enter__(self) -> ChirpCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --------------------------------------------------------------------------- Pixy 1 over USB


class Pixy1(ChirpCamera):
    """A Pixy (CMUcam5) on USB, the client of the same shape as :class:`~pyxy.devices.Pixy2`.

    Pixy 1 has no request for blocks: while its colour program runs it
    sends each frame's blocks (50 a second) as an XDATA message to a host
    that sent INIT, and :meth:`get_blocks` returns the latest (spec §6.1).
    The rest are the camera's procedures: ``version``, ``led_set``,
    ``rcs_setPos``, ``cam_setBrightness``, and from :class:`ChirpCamera`
    raw frames, parameters and signatures.

    Read blocks at least every few seconds while the program runs: a
    camera whose messages nobody reads stalls, then gives up on the host
    (after 3 x 3 s); the next call then times out once and pyxy sends INIT
    again, which reconnects it.

    Parameters
    ----------
    host:
        A :class:`ChirpHost`, opened with ``hint_interest=True`` (as
        libpixyusb does) so the block messages carry their FOURCC; without
        it the two arrays still arrive and are read the same way.

    Examples
    --------
    ::

        with Pixy1.open_usb() as pixy:
            for block in pixy.get_blocks():
                print(block.signature, block.x, block.y)
    """

    #: Frame size of the blocks' coordinates.
    resolution = (320, 200)

    @classmethod
    def open_usb(cls, *, timeout: float = 1.0, backend: Any = None, reset: bool | None = None) -> Pixy1:
        """The first Pixy 1 on USB (see :meth:`UsbLink.find` for the errors; DeviceError for a Pixy2)."""
        link = UsbLink.find(backend=backend, reset=reset)
        try:
            return cls.over_chirp(link, timeout=timeout)
        except BaseException:
            link.close()
            raise

    @classmethod
    def over_chirp(cls, link: Link, *, timeout: float = 1.0) -> Pixy1:
        """A Pixy 1 on any link carrying Chirp (a :class:`UsbLink`, a pty); INIT is sent, hint-interested.

        Raises
        ------
        DeviceTimeout
            No Chirp device answered INIT.
        DeviceError
            The camera is a Pixy2 (it has ``ser_packet``): use ``Pixy2.over_chirp``.
        """
        host = ChirpHost(link, timeout=timeout, hint_interest=True)
        try:
            if host.has("ser_packet"):
                raise DeviceError("the camera has a ser_packet procedure: it is a Pixy2, not a Pixy 1", -7)
        except BaseException:
            host.close()
            raise
        return cls(host)

    def get_version(self) -> tuple[int, int, int]:
        """Firmware major, minor, build (the firmware sends 6 numbers of which 3 are valid)."""
        numbers = self.version()
        if len(numbers) < 3:
            raise DeviceError(f"the camera's version holds {len(numbers)} numbers, not 3")
        return (numbers[0], numbers[1], numbers[2])

    def get_blocks(self, timeout: float | None = None) -> Blocks:
        """The blocks of the latest frame the camera sent (waiting up to ``timeout`` s if none is queued).

        Block messages already waiting are read first, so what comes back
        is the newest, not the oldest.

        Raises
        ------
        DeviceTimeout
            No block message within the timeout: the program is stopped,
            or the camera runs another program.
        """
        latest: Blocks | None = None
        for _ in range(1000):  # bounded: a camera sends 50 messages a second
            messages = self.host.xdata(0.0)
            if not messages:
                break
            for message in messages:
                blocks = blocks_from_xdata(message)
                if blocks is not None:
                    latest = blocks
        return latest if latest is not None else self.get_pixy1_blocks(timeout)

    def set_led(self, red: int, green: int, blue: int) -> None:
        """The RGB LED (``led_set`` with 0xRRGGBB)."""
        r, g, b = (_byte(v, n) for v, n in ((red, "red"), (green, "green"), (blue, "blue")))
        self._ok("led_set", chirp.int32(r << 16 | g << 8 | b))

    def set_servos(self, pan: int, tilt: int) -> None:
        """Both servo positions, 0..1000 (``rcs_setPos`` for channels 0 and 1)."""
        for channel, (value, name) in enumerate(((pan, "pan"), (tilt, "tilt"))):
            position = check_int(value, name, minimum=0, maximum=1000)
            self._ok("rcs_setPos", chirp.int8(channel), chirp.int16(position))

    def set_camera_brightness(self, brightness: int) -> None:
        """The camera's brightness, 0..255 (``cam_setBrightness``)."""
        self._ok("cam_setBrightness", chirp.int8(_byte(brightness, "brightness")))


def _byte(value: object, name: str) -> int:
    return check_int(value, name, minimum=0, maximum=255)
