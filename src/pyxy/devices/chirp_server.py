"""The camera's side of Chirp, sans-IO: a Pixy (CMUcam5) or Pixy2 as a USB host sees it, and a thin driver.

Data flow::

    host bytes --ChirpDevice.receive_data--> chirp.Decoder --> Call --ChirpDevice.handle--> Response
        --chirp.encode_message--> the bytes to send back (a 64-byte first chunk, then the rest)
    INIT, ENUMERATE, ENUMERATE_INFO: answered at any time; a CALL before INIT, to an unknown id,
        or after the host said goodbye: no answer (the firmware stays silent)
    ser_packet(type, payload)    --pyxy.protocol.pixy2--> request --Pixy2Device.handle--> reply (Pixy2 only)
    cam_getFrame(mode, x, y, w, h) --> a window of the camera's frame at that resolution (see below)
    prm_get / prm_set / prm_getInfo / prm_getAll / prm_setShadow / prm_resetShadows / prm_reload:
        a table of parameter value blobs; prm_reload rebuilds the colour pipeline from
        "signature1".."signature7", "Signature N range", "Min block area", ...
    ChirpDevice.new_frame(image) --> the sensor frame (pyxy.firmware.mosaic: 640x400 BGGR)
        --pyxy.firmware.Pipeline(the camera's signatures and parameters)--> blocks in 320x200
        Pixy2:  --firmware_to_pixy2 (316x208)--> Tracker.update --> Pixy2Device.new_frame (getBlocks)
        Pixy 1: --> a CCB2 XDATA message, returned for the driver to send to a connected host
    ChirpServer(link, device): one thread; link.read --> receive_data --> link.write

What ``cam_getFrame`` sees, by the mode's resolution nibble (spec §5.3):

- 1, 640x400: the sensor frame, as pyxy.firmware's pipeline takes it (the
  frame the colour program runs on);
- 2, the camera's own raw frame: on Pixy 1 the 320x200 teaching frame made
  from the sensor frame as the M0 core makes it
  (:func:`pyxy.firmware.teach_frame`); on Pixy2 316x208, the BGGR mosaic of
  the image given to :meth:`ChirpDevice.new_frame` scaled to 316x208 (so a
  Pixy2 grab returns exactly the emulator's source frame, one colour per
  pixel);
- 0, 1280x800: the sensor frame with each 2x2 quad repeated (pyxy has no
  finer picture).

Windows are checked as the firmware checks them: more than 73 664 pixels
(73 688 on Pixy 1) answer -2, a window outside the frame -1, a resolution
nibble above 2 -3.

The blocks come from pyxy.firmware, which follows Pixy 1's firmware 2.0.19;
the emulated Pixy2 runs the same pipeline and scales its 320x200 blocks to
its 316x208 frame (:func:`firmware_to_pixy2`). So a signature uploaded with
``prm_set("signatureN")`` and ``prm_reload`` is what the emulated camera
tracks from the next frame on.

Choices where the firmware does what no host relies on: a call whose
arguments do not have the procedure's registered kinds (integer, string,
array) answers -3 (the firmware would read garbage); a failed Pixy 1
``cam_getFrame`` answers only its code (the firmware sends junk pixels too);
Pixy 1 leaves hint values out for a host that is not hint-interested,
Pixy2 never does (spec §3.6).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pyxy.blocks import Block, Blocks
from pyxy.devices.emulator import PIXY2_FRAME_SIZE, Pixy2Device, line_features
from pyxy.devices.links import Link
from pyxy.errors import DeviceError, ParameterError, ProtocolError
from pyxy.protocol import chirp
from pyxy.protocol import pixy2 as p2

__all__ = [
    "PIXY1_MAX_PIXELS",
    "PIXY2_MAX_PIXELS",
    "ChirpDevice",
    "ChirpDeviceStats",
    "ChirpServer",
    "bggr",
    "firmware_to_pixy2",
    "raw_frame_size",
]

#: cam_getFrame's pixel limit on Pixy2: SRAM1 (0x12000) less the 64-byte pre-buffer (spec §5.3).
PIXY2_MAX_PIXELS = 73664
#: The same limit on Pixy 1.
PIXY1_MAX_PIXELS = 73688
_SENSOR = (400, 640)  # rows, columns of the colour program's sensor frame (mode 1)
_PIXY1_RAW = (200, 320)
_PIXY2_RAW = (PIXY2_FRAME_SIZE[1], PIXY2_FRAME_SIZE[0])
#: What a real Pixy2 answers getVersion with (spec §5.1: hardware 0x2300, firmware 3.0.18).
_PIXY2_VERSION = p2.VersionReply(0x2300, 3, 0, 18, "general")
_IDLE_TIMEOUT = 0.5  # CRP_IDLE_TIMEOUT: the rest of a message must come within it
_SEND_TIMEOUT = 3.0  # the device's send timeout (pixyInit)

# Argument kinds as registered (spec §4.3, §5.3, §7.1): "i" integer, "s" string, "a" array.
_ARGS: dict[str, str] = {
    "version": "",
    "versionType": "",
    "stop": "",
    "run": "",
    "running": "",
    "cam_getFrame": "iiiii",
    "cam_setBrightness": "i",
    "cam_getBrightness": "",
    "led_set": "i",
    "rcs_setPos": "ii",
    "rcs_getPos": "i",
    "prm_get": "s",
    "prm_set": "sa",
    "prm_getInfo": "s",
    "prm_getAll": "ii",  # Pixy2: UINT8 contextual, UINT16 index; Pixy 1: UINT16 index
    "prm_setShadow": "sa",
    "prm_resetShadows": "",
    "prm_reload": "",
    "ser_packet": "ia",
}
# Type codes for ENUMERATE_INFO's argument list, one byte per argument.
_TYPE_LIST: dict[str, bytes] = {
    "cam_getFrame": bytes((0x01, 0x02, 0x02, 0x02, 0x02)),
    "cam_setBrightness": b"\x01",
    "led_set": b"\x04",
    "rcs_setPos": b"\x01\x02",
    "rcs_getPos": b"\x01",
    "prm_get": b"\xa1",
    "prm_set": b"\xa1\x81",
    "prm_getInfo": b"\xa1",
    "prm_getAll": b"\x01\x02",
    "prm_setShadow": b"\xa1\x81",
    "ser_packet": b"\x01\x81",
}
# Pixy2 requests its firmware answers while no program runs (serial.cpp); the rest answer "program changing".
_CAMERA_REQUESTS = (p2.GetVersion, p2.GetFPS, p2.SetCameraBrightness, p2.SetServos, p2.SetLED, p2.SetLamp)


def bggr(rgb: np.ndarray) -> np.ndarray:
    """An RGB image as a raw Bayer frame of the same size, one sample per pixel (spec §5.3's layout).

    Blue at (even row, even column), green at the mixed positions, red at (odd, odd).
    """
    out = np.empty(rgb.shape[:2], np.uint8)
    out[0::2, 0::2] = rgb[0::2, 0::2, 2]
    out[0::2, 1::2] = rgb[0::2, 1::2, 1]
    out[1::2, 0::2] = rgb[1::2, 0::2, 1]
    out[1::2, 1::2] = rgb[1::2, 1::2, 0]
    return out


def raw_frame_size(resolution: int, *, pixy2: bool) -> tuple[int, int]:
    """The full frame ``(width, height)`` of a ``cam_getFrame`` resolution nibble (0, 1, 2) on either camera."""
    if resolution == 0:
        return (1280, 800)
    if resolution == 1:
        return (640, 400)
    if resolution == 2:
        return PIXY2_FRAME_SIZE if pixy2 else (320, 200)
    raise ParameterError(f"resolution must be 0, 1 or 2 (a cam_getFrame mode's high nibble), got {resolution!r}")


def firmware_to_pixy2(blocks: Any) -> Blocks:
    """pyxy.firmware's blocks (Pixy 1's 320x200 frame) moved into Pixy2's 316x208 frame.

    Each box edge (the firmware's inclusive left, right, top, bottom) is
    scaled on its own and truncated; then width = right - left, x = left +
    width // 2, as the firmware computes them. Colour-code blocks keep their
    angle.
    """
    sx, sy = PIXY2_FRAME_SIZE[0], PIXY2_FRAME_SIZE[1]
    out: list[Block] = []
    for rows, code in ((blocks.normal, False), (blocks.color_codes, True)):
        for row in rows:
            left, right = int(row["left"]) * sx // 320, int(row["right"]) * sx // 320
            top, bottom = int(row["top"]) * sy // 200, int(row["bottom"]) * sy // 200
            width, height = right - left, bottom - top
            angle = int(row["angle"]) if code else 0
            out.append(Block(int(row["signature"]), left + width // 2, top + height // 2, width, height, angle))
    return Blocks.from_blocks(out)


def _blob(*values: chirp.Value) -> bytes:
    return chirp.encode_blob(list(values))


def _default_params(pixy2: bool) -> list[tuple[str, bytes, str]]:
    # (id, value blob, description); names and defaults from spec §7.4 (Pixy 1's spellings and defaults differ).
    u8, u16, u32, f32 = chirp.int8, chirp.int16, chirp.int32, chirp.float32
    out: list[tuple[str, bytes, str]] = []
    for slot in range(1, 8):
        out.append((f"signature{slot}", _blob(chirp.ints8(bytes(32))), f"Color signature {slot}"))
    for slot in range(1, 8):
        range_ = 3.5 if pixy2 else 3.0
        out.append(
            (f"Signature {slot} range", _blob(f32(range_)), f"Sets the range (sensitivity) of signature {slot}.")
        )
    for slot in range(1, 8):
        out.append((f"Signature label {slot}", _blob(chirp.string("")), f"Sets the label for signature {slot}."))
    out += [
        ("Camera brightness" if pixy2 else "Camera Brightness", _blob(u8(50)), "Sets the average brightness."),
        ("Min brightness", _blob(f32(0.2 if pixy2 else 0.1)), "Sets the minimum brightness of a colour."),
        ("Color code multiplier", _blob(f32(1.8)), "Extra range for colour-code signatures."),
        ("Signature teach threshold", _blob(u32(2000)), "How close a region grown when teaching must stay."),
        ("Max blocks", _blob(u16(100 if pixy2 else 1000)), "Sets the maximum total blocks sent per frame."),
        ("Max blocks per signature", _blob(u16(100 if pixy2 else 1000)), "Sets the maximum blocks per signature."),
        ("Min block area", _blob(u32(20)), "Sets the minimum required area in pixels for a block."),
        ("Color code mode", _blob(u8(1)), "Sets the colour-code mode."),
        ("Data out port", _blob(u8(0)), "Selects the port that is used to transmit data."),
        ("I2C address", _blob(u8(0x54)), "Sets the I2C address."),
        ("UART baudrate", _blob(u32(19200)), "Sets the UART baudrate."),
        ("Default program", _blob(u8(0)), "Selects the program run at power-up."),
    ]
    if pixy2:
        out.append(("Pixy 1.0 compatibility mode", _blob(u8(0)), "Serial protocol of Pixy 1."))
    fw = (3, 0, 18) if pixy2 else (2, 0, 19)
    out.append(("fwver", _blob(*(u16(v) for v in fw)), "Firmware version"))
    return out


def _pattern_frame() -> np.ndarray:
    # A frame with something in every sample, for a device nobody gave a frame to.
    rows, cols = np.mgrid[0:400, 0:640]
    rgb = np.stack([(cols * 255 // 639), (rows * 255 // 399), ((rows + cols) * 7 % 251)], axis=-1)
    return rgb.astype(np.uint8)


@dataclass(slots=True)
class ChirpDeviceStats:
    """What a :class:`ChirpDevice` has done (counters only grow).

    Attributes
    ----------
    messages:
        Calls and intrinsics decoded. ``answered``: responses produced.
    silent:
        Calls left unanswered (before INIT, an unknown procedure id).
    bad_arguments:
        Calls whose arguments did not have the procedure's kinds (answered -3).
    frames, xdata:
        Frames given to :meth:`ChirpDevice.new_frame`; block messages produced (Pixy 1).
    reloads, bad_params:
        ``prm_reload`` calls; reloads that kept the old pipeline because a parameter was out of range.
    """

    messages: int = 0
    answered: int = 0
    silent: int = 0
    bad_arguments: int = 0
    frames: int = 0
    xdata: int = 0
    reloads: int = 0
    bad_params: int = 0


@dataclass
class _Param:
    blob: bytes
    description: str
    flags: int = 0
    shadow: bytes | None = None


@dataclass
class _Frame:
    sensor: np.ndarray  # 400 x 640 BGGR
    raw: np.ndarray  # the resolution-2 frame
    rgb: np.ndarray  # for getRGB and line features (Pixy2: 316x208)


class ChirpDevice:
    """A Pixy2 (``pixy2=True``) or Pixy 1 answering Chirp: bytes in, bytes out, no I/O.

    Parameters
    ----------
    pixy2:
        Which camera: Pixy2 has ``ser_packet`` and 316x208 raw frames,
        Pixy 1 streams its blocks as XDATA and grabs 320x200.
    device:
        The Pixy2 request handler behind ``ser_packet`` (a new
        :class:`~pyxy.devices.emulator.Pixy2Device` by default).
    signatures, params, labels:
        What the camera's flash holds at power-up: pyxy.firmware
        signatures (``{slot: FirmwareSignature}`` or a sequence), a
        :class:`pyxy.firmware.Params` (its ranges and limits go into the
        parameter table) and labels. Default: no signatures, the camera's
        defaults.
    frame:
        The first frame the camera sees (H x W x 3 RGB ``uint8``); a
        synthetic pattern by default.

    Attributes
    ----------
    connected, hint_interest:
        What the host's last INIT said.
    running:
        0 stopped, 1 the program runs.
    calls:
        Names of the procedures called, in order (for tests and logs).
    stats:
        A :class:`ChirpDeviceStats`.

    Examples
    --------
    >>> device = ChirpDevice()
    >>> session = chirp.Session()
    >>> replies = device.receive_data(session.init())
    >>> [type(e).__name__ for e in session.receive_data(b"".join(replies))]
    ['Answer']
    """

    def __init__(
        self,
        *,
        pixy2: bool = True,
        device: Pixy2Device | None = None,
        signatures: Any = None,
        params: Any = None,
        labels: Sequence[str] | None = None,
        frame: np.ndarray | None = None,
    ) -> None:
        from pyxy.tracker import Tracker

        self.pixy2 = bool(pixy2)
        self.device = device if device is not None else Pixy2Device(version=_PIXY2_VERSION)
        self.decoder = chirp.Decoder()
        self.connected = False
        self.hint_interest = False
        self.running = 1
        self.calls: list[str] = []
        self.stats = ChirpDeviceStats()
        self._lock = threading.RLock()
        self._params: dict[str, _Param] = {name: _Param(blob, text) for name, blob, text in _default_params(self.pixy2)}
        self._tracker = Tracker(None, frame_size=PIXY2_FRAME_SIZE)
        procs: dict[str, Callable[..., chirp.Response]] = {
            "version": self._version,
            "versionType": self._version_type,
            "stop": self._stop,
            "run": self._run,
            "running": self._running,
            "cam_getFrame": self._get_frame,
            "cam_setBrightness": self._set_brightness,
            "cam_getBrightness": self._get_brightness,
            "led_set": self._led_set,
            "rcs_setPos": self._rcs_set,
            "rcs_getPos": self._rcs_get,
            "prm_get": self._prm_get,
            "prm_set": self._prm_set,
            "prm_getInfo": self._prm_get_info,
            "prm_getAll": self._prm_get_all,
            "prm_setShadow": self._prm_set_shadow,
            "prm_resetShadows": self._prm_reset_shadows,
            "prm_reload": self._prm_reload,
        }
        if self.pixy2:
            procs["ser_packet"] = self._ser_packet
        self.procs = procs
        #: Procedure names by id (ENUMERATE's answer is the position here).
        self.names = list(procs)
        self._pipeline: Any = None
        self._signatures: tuple[Any, ...] = ()
        self._firmware_params: Any = None
        self._blocks: Any = None
        self.store(signatures, params, labels)
        self._frame: _Frame | None = None
        self.new_frame(frame if frame is not None else _pattern_frame())

    # ------------------------------------------------------------------ bytes in, bytes out

    def receive_data(self, data: bytes) -> list[bytes]:
        """Feed bytes from the host; return the encoded responses to send, in order (none for silence)."""
        return self._answers(self.decoder.feed(data))

    def flush(self) -> list[bytes]:
        """The host went quiet past the idle timeout: give up on a half-received message."""
        return self._answers(self.decoder.flush())

    def _answers(self, messages: Sequence[chirp.Message | chirp.Malformed]) -> list[bytes]:
        out = []
        for message in messages:
            if isinstance(message, chirp.Call):
                response = self.handle(message)
                if response is not None:
                    out.append(chirp.encode_message(response))
        return out

    def handle(self, message: chirp.Message) -> chirp.Response | None:
        """The answer to one message, or None when the firmware stays silent (anything but a call included)."""
        if not isinstance(message, chirp.Call):
            return None
        with self._lock:
            self.stats.messages += 1
            response = self._handle(message)
            if response is None:
                self.stats.silent += 1
                return None
            self.stats.answered += 1
            if not self.pixy2 and not self.hint_interest:  # Pixy 1 strips hint values (spec §3.2)
                response = chirp.Response(response.result, _unhinted(response.values), response.type)
            return response

    def _handle(self, message: chirp.Call) -> chirp.Response | None:
        kind, args = message.type, message.args
        if kind == chirp.MessageType.INIT:
            if len(args) != 2 or not all(isinstance(a, chirp.Int) for a in args):
                return None
            block_size, interest = args
            self.connected = block_size.value != 0  # type: ignore[union-attr]
            self.hint_interest = bool(interest.value)  # type: ignore[union-attr]
            if not self.connected:
                self.running = 1  # the host is gone: back to the default program
            return chirp.Response(0, (chirp.int8(0),), chirp.MessageType.INIT_RESPONSE, 0)
        if kind == chirp.MessageType.ENUMERATE:
            name = args[0].text if args and isinstance(args[0], chirp.String) else None
            proc = self.names.index(name) if name in self.names else -1
            return chirp.Response(proc, (), chirp.MessageType.ENUMERATE_RESPONSE, 0)
        if kind == chirp.MessageType.ENUMERATE_INFO:
            proc = args[0].signed if args and isinstance(args[0], chirp.Int) else -1
            if not 0 <= proc < len(self.names):
                return chirp.Response(-1, (), chirp.MessageType.ENUMERATE_INFO_RESPONSE, 0)
            name = self.names[proc]
            types = _TYPE_LIST.get(name, b"").decode("latin-1")
            values = (chirp.string(name), chirp.string(types), chirp.string(f"pyxy's emulated {name}"))
            return chirp.Response(0, values, chirp.MessageType.ENUMERATE_INFO_RESPONSE, 0)
        if not self.connected or not 0 <= message.proc < len(self.names):
            return None  # not connected, or an unknown id: the firmware says nothing
        name = self.names[message.proc]
        self.calls.append(name)
        if not _kinds_match(_ARGS[name], args, name):
            self.stats.bad_arguments += 1
            return chirp.Response(chirp.ResultCode.ERROR_PARSE)
        return self.procs[name](*args)

    # ------------------------------------------------------------------ frames

    def new_frame(self, image: np.ndarray, channels: str = "rgb") -> bytes | None:
        """The camera sees a new frame (H x W x 3 ``uint8``, any size); returns XDATA bytes to send, if any.

        The colour program (when running) finds its blocks: a Pixy2 hands
        them to its :class:`Pixy2Device` for getBlocks (or, in line
        tracking, the line features); a Pixy 1 returns them as one CCB2
        message for a connected host (None otherwise).
        """
        import cv2

        from pyxy._validate import check_channels, check_frame
        from pyxy.firmware import mosaic, teach_frame

        frame = check_frame(image, "image")
        if check_channels(channels) == "bgr":
            frame = np.ascontiguousarray(frame[..., ::-1])
        sensor = mosaic(frame, "rgb")
        if self.pixy2:
            size = PIXY2_FRAME_SIZE
            small = (
                frame
                if (frame.shape[1], frame.shape[0]) == size
                else cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
            )
            small = np.ascontiguousarray(small)
            current = _Frame(sensor, bggr(small), small)
        else:
            current = _Frame(sensor, teach_frame(sensor), frame)
        with self._lock:
            self._frame = current
            self.stats.frames += 1
            if not self.running:
                return None
            blocks = self._process(sensor)
            self._blocks = blocks
            if self.pixy2:
                device = self.device
                if device.program == "line_tracking":
                    white = bool(device.line_mode & p2.LineMode.LINE_MODE_WHITE_LINE)
                    device.new_frame([], image=current.rgb, features=line_features(current.rgb, white_line=white))
                else:
                    device.new_frame(self._tracker.update(firmware_to_pixy2(blocks)), image=current.rgb)
                return None
            if not self.connected:
                return None
            self.stats.xdata += 1
            values: tuple[chirp.Value, ...] = (
                chirp.type_hint("CCB2"),
                chirp.hinted(chirp.int8(1)),
                chirp.hinted(chirp.int16(320)),
                chirp.hinted(chirp.int16(200)),
                chirp.ints16(_words(blocks.normal, ("signature", "left", "right", "top", "bottom"))),
                chirp.ints16(_words(blocks.color_codes, ("signature", "left", "right", "top", "bottom", "angle"))),
            )
            if not self.hint_interest:
                values = _unhinted(values)
            return chirp.encode_message(chirp.XData(values))

    def raw_frame(self, resolution: int = 2) -> np.ndarray:
        """The whole frame ``cam_getFrame`` grabs at a resolution nibble (2: the camera's raw frame)."""
        with self._lock:
            assert self._frame is not None
            if resolution == 2:
                return self._frame.raw
            if resolution == 1:
                return self._frame.sensor
            if resolution == 0:
                quads = self._frame.sensor.reshape(200, 2, 320, 2)
                return np.repeat(np.repeat(quads, 2, axis=0), 2, axis=2).reshape(800, 1280)
        raise ParameterError(f"resolution must be 0, 1 or 2, got {resolution!r}")

    @property
    def blocks(self) -> Any:
        """The colour program's blocks for the latest frame (pyxy.firmware's, in 320x200), or None."""
        return self._blocks

    # ------------------------------------------------------------------ parameters

    @property
    def params(self) -> dict[str, bytes]:
        """Every parameter's stored value blob, by id (a copy)."""
        with self._lock:
            return {name: p.blob for name, p in self._params.items()}

    def _value(self, name: str) -> Any:
        param = self._params[name]
        values = chirp.decode_blob(param.shadow if param.shadow is not None else param.blob)
        value = values[0]
        if isinstance(value, chirp.Int):
            return value.signed
        if isinstance(value, chirp.Float):
            return value.value
        if isinstance(value, chirp.String):
            return value.text
        return value.data

    def store(self, signatures: Any = None, params: Any = None, labels: Sequence[str] | None = None) -> None:
        """Write signatures, parameters and labels into the camera's flash (its parameter table), then reload.

        ``signatures`` is ``{slot: FirmwareSignature}`` or a sequence for
        slots 1, 2, ... (every slot is written, unset ones cleared);
        ``params`` a :class:`pyxy.firmware.Params`; None leaves that part as it is.
        """
        from pyxy.firmware import Params
        from pyxy.firmware.signature import as_signature_tuple

        if signatures is not None:
            for slot, sig in enumerate(as_signature_tuple(signatures), 1):
                self._params[f"signature{slot}"].blob = _blob(chirp.ints8(sig.to_bytes()))
        if params is not None:
            if not isinstance(params, Params):
                raise ParameterError(f"params must be a pyxy.firmware.Params, got {type(params).__name__}")
            for slot, value in enumerate(params.signature_ranges, 1):
                self._params[f"Signature {slot} range"].blob = _blob(chirp.float32(value))
            for name, attribute in _PARAM_FIELDS.items():
                old = chirp.decode_blob(self._params[name].blob)[0]
                self._params[name].blob = _blob(_same_type(old, int(getattr(params, attribute))))
            self._params["Min brightness"].blob = _blob(chirp.float32(params.min_brightness))
            self._params["Color code multiplier"].blob = _blob(chirp.float32(params.color_code_multiplier))
        for slot, text in enumerate(labels or (), 1):
            if slot <= 7:
                self._params[f"Signature label {slot}"].blob = _blob(chirp.string(str(text)))
        with self._lock:
            self._reload()

    def _reload(self) -> bool:
        from pyxy.firmware import ColorCodeMode, FirmwareSignature, Params

        try:
            sigs = []
            for slot in range(1, 8):
                data = self._value(f"signature{slot}")
                sigs.append(FirmwareSignature.from_bytes(data) if len(data) == 32 else FirmwareSignature.unset())
            params = Params(
                signature_ranges=tuple(float(self._value(f"Signature {s} range")) for s in range(1, 8)),
                min_brightness=float(self._value("Min brightness")),
                color_code_multiplier=float(self._value("Color code multiplier")),
                max_blocks=int(self._value("Max blocks")),
                max_blocks_per_signature=int(self._value("Max blocks per signature")),
                min_block_area=int(self._value("Min block area")),
                color_code_mode=ColorCodeMode(int(self._value("Color code mode"))),
                teach_threshold=int(self._value("Signature teach threshold")),
            )
        except (ParameterError, ProtocolError, TypeError, ValueError):
            self.stats.bad_params += 1
            return False
        self._signatures, self._firmware_params = tuple(sigs), params
        self._pipeline = None  # built at the next frame that needs it (no signature set: no blocks, no pipeline)
        return True

    def _process(self, sensor: np.ndarray) -> Any:
        from pyxy.firmware import FirmwareBlocks, Pipeline

        if not any(sig.is_set for sig in self._signatures):
            return FirmwareBlocks.empty()
        if self._pipeline is None:
            self._pipeline = Pipeline(self._signatures, self._firmware_params)
        return self._pipeline.process_bayer(sensor)

    @property
    def signatures(self) -> tuple[Any, ...]:
        """The signatures the colour program runs with (pyxy.firmware ones, slots 1..7), as of the last reload."""
        return self._signatures

    @property
    def firmware_params(self) -> Any:
        """The :class:`pyxy.firmware.Params` the colour program runs with, as of the last reload."""
        return self._firmware_params

    # ------------------------------------------------------------------ procedures

    def _version(self) -> chirp.Response:
        if not self.pixy2:
            return chirp.Response(0, (chirp.ints16([2, 0, 19, 0, 0, 0]),))  # count 6, 3 valid (spec §6.2)
        v = self.device.version
        hw = v.hardware
        numbers = [v.firmware_major, v.firmware_minor, v.firmware_build, hw >> 12, (hw >> 8) & 0xF, hw & 0xFF]
        return chirp.Response(0, (chirp.ints16(numbers),))

    def _version_type(self) -> chirp.Response:
        return chirp.Response(0, (chirp.string("general"),))

    def _stop(self) -> chirp.Response:
        self.running = 0
        return chirp.Response(0)

    def _run(self) -> chirp.Response:
        self.running = 1
        return chirp.Response(0)

    def _running(self) -> chirp.Response:
        program = self.device.program if self.pixy2 else "color_connected_components"
        status = f"{program} running" if self.running else "stopped"
        return chirp.Response(self.running, (chirp.string(status),))

    def _get_frame(self, mode: chirp.Int, x: chirp.Int, y: chirp.Int, w: chirp.Int, h: chirp.Int) -> chirp.Response:
        resolution = mode.value >> 4
        if resolution > 2:
            return chirp.Response(-3)
        limit = PIXY2_MAX_PIXELS if self.pixy2 else PIXY1_MAX_PIXELS
        if w.value * h.value > limit:
            return chirp.Response(-2)
        cols, rows = raw_frame_size(resolution, pixy2=self.pixy2)
        if x.value + w.value > cols or y.value + h.value > rows:
            return chirp.Response(-1)
        frame = self.raw_frame(resolution)
        window = frame[y.value : y.value + h.value, x.value : x.value + w.value]
        width, height = chirp.int16(w.value), chirp.int16(h.value)
        pixels = chirp.ints8(np.ascontiguousarray(window).tobytes())
        return chirp.Response(0, (chirp.type_hint("BA81"), chirp.hinted(chirp.int8(1)), width, height, pixels))

    def _set_brightness(self, value: chirp.Int) -> chirp.Response:
        name = "Camera brightness" if self.pixy2 else "Camera Brightness"
        self._params[name].blob = _blob(chirp.int8(value.value & 0xFF))
        self.device.brightness = value.value & 0xFF
        return chirp.Response(0)

    def _get_brightness(self) -> chirp.Response:
        return chirp.Response(int(self._value("Camera brightness" if self.pixy2 else "Camera Brightness")))

    def _led_set(self, rgb: chirp.Int) -> chirp.Response:
        value = rgb.value
        self.device.led = (value >> 16 & 0xFF, value >> 8 & 0xFF, value & 0xFF)
        return chirp.Response(0)

    def _rcs_set(self, channel: chirp.Int, position: chirp.Int) -> chirp.Response:
        if channel.value >= 2 or position.value > 1000:
            return chirp.Response(-1)
        servos = list(self.device.servos)
        servos[channel.value] = position.value
        self.device.servos = (servos[0], servos[1])
        return chirp.Response(0)

    def _rcs_get(self, channel: chirp.Int) -> chirp.Response:
        if channel.value >= 2:
            return chirp.Response(-1)
        return chirp.Response(self.device.servos[channel.value])

    def _prm_get(self, name: chirp.String) -> chirp.Response:
        param = self._params.get(name.text)
        if param is None:
            return chirp.Response(-1)
        return chirp.Response(0, (chirp.ints8(param.shadow if param.shadow is not None else param.blob),))

    def _prm_set(self, name: chirp.String, blob: chirp.Array) -> chirp.Response:
        param = self._params.get(name.text)
        if param is None:
            if not (self.pixy2 and name.text.startswith("Signature label")):
                return chirp.Response(-1)
            param = self._params[name.text] = _Param(blob.data, "")
        param.blob = blob.data  # the firmware stores what it gets, without checking the type (spec §7.2)
        return chirp.Response(0)

    def _prm_get_info(self, name: chirp.String) -> chirp.Response:
        param = self._params.get(name.text)
        if param is None:
            return chirp.Response(-1)
        return chirp.Response(0, (chirp.string(param.description),))

    def _prm_get_all(self, first: chirp.Int, second: chirp.Int | None = None) -> chirp.Response:
        index = (second if self.pixy2 and second is not None else first).value
        items = list(self._params.items())
        if not 0 <= index < len(items):
            return chirp.Response(-1)
        name, param = items[index]
        try:
            types = bytes(v.code for v in chirp.decode_blob(param.blob)).decode("latin-1")
        except ProtocolError:
            types = ""
        values: list[chirp.Value] = [chirp.int32(param.flags)]
        if self.pixy2:
            values.append(chirp.int32(0))  # priority
        values += [chirp.string(types), chirp.string(name), chirp.string(param.description), chirp.ints8(param.blob)]
        return chirp.Response(0, tuple(values))

    def _prm_set_shadow(self, name: chirp.String, blob: chirp.Array) -> chirp.Response:
        param = self._params.get(name.text)
        if param is None:
            return chirp.Response(-1)
        if param.shadow is not None and len(param.shadow) != len(blob.data):
            return chirp.Response(-2)
        param.shadow = blob.data
        return chirp.Response(0)

    def _prm_reset_shadows(self) -> chirp.Response:
        cleared = 0
        for param in self._params.values():
            if param.shadow is not None:
                param.shadow = None
                cleared += 1
        return chirp.Response(cleared)

    def _prm_reload(self) -> chirp.Response:
        self.stats.reloads += 1
        self._reload()
        return chirp.Response(0)

    @property
    def reloads(self) -> int:
        """``prm_reload`` calls so far."""
        return self.stats.reloads

    def _ser_packet(self, kind: chirp.Int, payload: chirp.Array) -> chirp.Response:
        header = bytes((0xAE, 0xC1, kind.value & 0xFF, payload.count & 0xFF))
        packets = p2.decode(header + payload.data[:255])
        request = packets[0] if packets else None
        reply: p2.Reply | None
        if request is None:
            reply = None
        elif not self.running and not isinstance(request, _CAMERA_REQUESTS):
            reply = p2.ErrorReply(p2.ErrorCode.SER_ERROR_PROG_CHANGING)  # no program while stopped (spec §5.1)
        else:
            reply = self.device.handle(request)
        if reply is None:
            reply = p2.ErrorReply(p2.ErrorCode.SER_ERROR_TYPE_UNSUPPORTED)
        wire = p2.encode(reply, checksum=False)
        return chirp.Response(0, (chirp.int8(wire[2]), chirp.ints8(wire[4:])))


#: Integer parameters -> pyxy.firmware.Params fields (ranges, brightness and the multiplier are floats).
_PARAM_FIELDS = {
    "Max blocks": "max_blocks",
    "Max blocks per signature": "max_blocks_per_signature",
    "Min block area": "min_block_area",
    "Color code mode": "color_code_mode",
    "Signature teach threshold": "teach_threshold",
}


def _same_type(old: chirp.Value, value: int) -> chirp.Value:
    return chirp.Int(old.code, value) if isinstance(old, chirp.Int) else chirp.int32(value)


def _unhinted(values: tuple[chirp.Value, ...]) -> tuple[chirp.Value, ...]:
    return tuple(v for v in values if not v.code & 0x40)


def _words(rows: np.ndarray, names: Sequence[str]) -> list[int]:
    if not len(rows):
        return []
    return np.stack([rows[n].astype(np.int64) & 0xFFFF for n in names], axis=1).reshape(-1).tolist()


def _kinds_match(kinds: str, args: tuple[chirp.Value, ...], name: str) -> bool:
    if name == "prm_getAll":  # one argument on Pixy 1, two on Pixy2; accept either
        return 1 <= len(args) <= 2 and all(isinstance(a, chirp.Int) for a in args)
    if len(args) != len(kinds):
        return False
    wanted = {"i": chirp.Int, "s": chirp.String, "a": chirp.Array}
    return all(isinstance(a, wanted[k]) for a, k in zip(args, kinds, strict=True))


# --------------------------------------------------------------------------- the driver


class ChirpServer:
    """Serves a :class:`ChirpDevice` on a byte-stream link (a pseudo-terminal, a serial port).

    Run :meth:`serve` in a thread and :meth:`stop` it, or call :meth:`step`;
    give frames with :meth:`new_frame` from any thread (a Pixy 1's block
    messages are written under the same lock as the answers, so they never
    interleave). A message half-received when the host goes quiet for the
    device's idle timeout (500 ms) is given up on.

    A write that the link cannot finish within ``send_timeout`` (the
    firmware's 3 s) raises :class:`~pyxy.errors.DeviceTimeout` from the
    link; :meth:`serve` then marks the host disconnected, as the firmware
    does after its send retries fail, until the next INIT.
    """

    def __init__(
        self,
        link: Link,
        device: ChirpDevice,
        *,
        send_timeout: float = _SEND_TIMEOUT,
        idle_timeout: float = _IDLE_TIMEOUT,
    ) -> None:
        self.link = link
        self.device = device
        self.send_timeout = send_timeout
        self.idle_timeout = idle_timeout
        self.send_failures = 0
        self._write_lock = threading.Lock()
        self._last_byte = time.monotonic()
        self._stop = threading.Event()

    def _send(self, wire: bytes) -> None:
        with self._write_lock:
            try:
                self.link.write(wire, self.send_timeout)
            except DeviceError:
                self.send_failures += 1
                self.device.connected = False  # the firmware gives up on the host until it sends INIT again
                raise

    def step(self, timeout: float | None) -> int:
        """Read what arrives within ``timeout``, answer every complete message; the number of answers sent."""
        device = self.device
        if device.decoder.buffered and (timeout is None or timeout > self.idle_timeout):
            timeout = self.idle_timeout
        data = self.link.read(65536, timeout)
        now = time.monotonic()
        if data:
            self._last_byte = now
            answers = device.receive_data(data)
        elif device.decoder.buffered and now - self._last_byte >= self.idle_timeout:
            answers = device.flush()
        else:
            return 0
        for wire in answers:
            self._send(wire)
        return len(answers)

    def new_frame(self, image: np.ndarray, channels: str = "rgb") -> None:
        """Give the device a frame and send what it streams for it (a Pixy 1's blocks)."""
        wire = self.device.new_frame(image, channels)
        if wire is not None:
            try:
                self._send(wire)
            except DeviceError:
                pass  # counted; the host is marked gone

    def serve(self, poll: float = 0.05) -> None:
        """Answer until :meth:`stop` (checked every ``poll`` seconds); a failed send only drops that answer."""
        while not self._stop.is_set():
            try:
                self.step(poll)
            except DeviceError:
                continue
            except OSError:
                if self._stop.is_set():
                    break
                raise

    def stop(self) -> None:
        """Make :meth:`serve` return."""
        self._stop.set()
