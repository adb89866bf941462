"""A Pixy camera's own Chirp procedures: version, program control, raw frames, parameters, signatures.

Data flow::

    ChirpCamera(ChirpHost(link)): version, stop / run, get_raw_frame (cam_getFrame: one Bayer window)
        get_sensor_frame: four 640x100 windows --> the 640x400 frame pyxy.firmware.Pipeline takes
        parameters: prm_get / prm_set (the value sent in the parameter's own Chirp type) / prm_reload
        signatures and .prm files: pyxy.firmware's FirmwareSignature <--> "signature N" parameters
    Pixy1(host): the same, plus the block stream a Pixy 1 sends as XDATA (chirp.blocks_from_xdata)
        and the host library's commands (LED, servos, brightness), in the shape of the Pixy2 client

The host side, the Chirp calls themselves, is :mod:`pyxy.devices.chirp`;
this module only names procedures and reads their answers.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from pyxy._validate import check_int
from pyxy.blocks import Blocks
from pyxy.devices.chirp import ChirpHost, blocks_from_xdata
from pyxy.devices.links import Link
from pyxy.devices.usb import UsbLink
from pyxy.errors import DeviceError, DeviceTimeout, ParameterError, ProtocolError
from pyxy.protocol import chirp

if TYPE_CHECKING:
    from pyxy.firmware import FirmwareSignature, PrmFile

__all__ = ["SENSOR_SHAPE", "ChirpCamera", "Pixy1"]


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
