"""A Pixy in software: the device side of both protocols, served over any link.

Data flow::

    frames (image, video, camera) --Tracker(Pipeline).process--> blocks with index and age
        --Pixy2Device.new_frame(blocks, image)--> the latest frame (older unserved ones are dropped)
    link.read --pixy2.Parser--> requests --Pixy2Device.handle--> replies --pixy2.encode--> link.write
        (Pixy2Server: one thread, requests answered in order)

    blocks --Pixy1Streamer.send_frame--> encode_frame (limited to what the baud rate carries
        in one frame time) + idle words filling it --> link.write;  link.read --CommandDecoder--> commands

:class:`Pixy2Device` is sans-IO (requests in, replies out) and keeps Pixy2's
semantics: "busy" when no frame came since the last getBlocks (or
getFeatures), the block limit (``max_blocks``, 18 per reply), the signature
map, blocks in the order given (the pipeline's: largest first), frames
dropped when the host asks more slowly than frames come, and changeProg as
the firmware answers it (``exec_runProgName``): a RESULT of 0 while the
program is changing and 1 once the named program runs, which the host
libraries poll for (:class:`Pixy2Device` says what the requests during a
change get).

``pyxy emulate`` (``pyxy.cli.emulate``) drives these from frames at Pixy's
frame rate on a real serial port or a pseudo-terminal.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass, field, replace

import numpy as np

from pyxy.blocks import Block, Blocks
from pyxy.devices.links import Link
from pyxy.line.pixy2 import LineFeatures, LineTracker
from pyxy.protocol import pixy1 as p1
from pyxy.protocol import pixy2 as p2

__all__ = [
    "PIXY1_FPS",
    "PIXY1_FRAME_SIZE",
    "PIXY2_FPS",
    "PIXY2_FRAME_SIZE",
    "PROGRAMS",
    "Pixy1Streamer",
    "Pixy2Device",
    "Pixy2DeviceStats",
    "Pixy2Server",
    "line_features",
]

PIXY1_FPS = 50
PIXY2_FPS = 60
PIXY1_FRAME_SIZE = (320, 200)
PIXY2_FRAME_SIZE = (316, 208)
_LINE_FRAME_SIZE = (79, 52)
#: The programs changeProg can pick (Pixy2 firmware 3.0), sorted by name as the firmware sorts its table:
#: changeProg takes the first one its name is a prefix of.
PROGRAMS = ("color_connected_components", "line_tracking", "video")
_IDLE = b"\x00\x00\x00\x00"  # two idle words end a frame for any decoder (one could be a checksum)
# Requests the firmware's serial.cpp answers itself, while any program (or none) runs.
_CAMERA_REQUESTS = (p2.GetVersion, p2.GetFPS, p2.SetCameraBrightness, p2.SetServos, p2.SetLED, p2.SetLamp)


@dataclass(slots=True)
class Pixy2DeviceStats:
    """What a :class:`Pixy2Device` has done (counters only grow).

    Attributes
    ----------
    requests:
        Requests handled.
    frames:
        Frames given to :meth:`Pixy2Device.new_frame`.
    frames_served:
        Frames whose blocks went out in a getBlocks reply.
    frames_dropped:
        Frames replaced by a newer one before any getBlocks asked for them.
    busy:
        "Busy" answers (no new frame since the last getBlocks or getFeatures).
    by_type:
        Requests handled, by request class name.
    """

    requests: int = 0
    frames: int = 0
    frames_served: int = 0
    frames_dropped: int = 0
    busy: int = 0
    by_type: dict[str, int] = field(default_factory=dict)


class Pixy2Device:
    """The device side of the Pixy2 protocol: :meth:`handle` answers a request, no I/O.

    Parameters
    ----------
    version:
        What getVersion answers.
    fps:
        What getFPS answers.
    resolution:
        Colour tracking's frame size (getResolution; line tracking answers 79x52).
    prog_changing_replies:
        How many requests after the changeProg that starts a program change
        still find the program changing (a real Pixy2 takes a while to
        switch; 0: it runs from the next request). During the change
        changeProg answers RESULT 0 (1 once the program runs); getResolution
        and the program's own requests (getBlocks, the line and video
        calls) answer ERROR "program changing", which the host libraries
        retry (on the camera getResolution does so, and the program's
        requests get no answer until it runs); the camera's own requests
        (version, FPS, brightness, servos, LED, lamp) are answered.

    Attributes
    ----------
    lamp, led, servos, brightness, program, line_mode, next_turn, default_turn, vector:
        What the host set last.
    line:
        Pixy2's line program (:class:`pyxy.line.pixy2.LineTracker`): :meth:`new_line_frame`
        feeds it, the line requests (getFeatures, setMode, setNextTurn, setDefaultTurn,
        setVector, reverseVector) reach it, and changeProg into line tracking reopens it.
    """

    def __init__(
        self,
        *,
        version: p2.VersionReply | None = None,
        fps: int = PIXY2_FPS,
        resolution: tuple[int, int] = PIXY2_FRAME_SIZE,
        prog_changing_replies: int = 1,
    ) -> None:
        self.version = version or p2.VersionReply(0x2222, 3, 0, 18, "general")
        self.fps = fps
        self.resolution = resolution
        self.prog_changing_replies = prog_changing_replies
        self.stats = Pixy2DeviceStats()
        self.lamp = (0, 0)
        self.led = (0, 0, 0)
        self.servos = (500, 500)
        self.brightness = 80
        self.program = PROGRAMS[0]
        self.line_mode = 0
        self.next_turn = 0
        self.default_turn = 0
        self.vector: int | None = None
        self.line = LineTracker()
        self._clock0 = time.monotonic()
        self._lock = threading.RLock()  # new_line_frame tracks and stores a frame as one step
        self._frame = 0  # number of the latest frame (0: none yet)
        self._blocks: list[Block] = []
        self._image: np.ndarray | None = None
        self._features: p2.FeaturesReply | LineFeatures = p2.FeaturesReply()
        self._features_frame = 0  # number of the latest frame with line features
        self._blocks_served = 0  # frame number the last getBlocks answered
        self._features_served = 0
        self._changing = 0  # requests left that find the program changing
        self._next_program: str | None = None  # the program a change is switching to

    def new_frame(
        self,
        blocks: Blocks | Iterable[Block],
        image: np.ndarray | None = None,
        features: p2.FeaturesReply | LineFeatures | None = None,
    ) -> None:
        """A new frame is ready: its blocks (with index and age), its RGB image (for getRGB), its line features.

        ``features`` is None for a frame line tracking did not see (colour
        tracking ran): getFeatures and reverseVector keep to the latest frame
        that has them.
        """
        blocks = list(blocks)
        with self._lock:
            if self._frame and self._blocks_served != self._frame:
                self.stats.frames_dropped += 1
            self._frame += 1
            self.stats.frames += 1
            self._blocks = blocks
            if image is not None:
                self._image = image
            if features is not None:
                self._features = features
                self._features_frame = self._frame

    def new_line_frame(self, image: np.ndarray, t: float | None = None) -> LineFeatures:
        """A new frame for the line program (RGB): tracked between requests, then served as :meth:`new_frame`.

        ``t`` is the frame's time in seconds (default: since the device was made).
        """
        with self._lock:  # a request never sees the tracker a frame ahead of the features it serves
            features = self.line.process(image, t=time.monotonic() - self._clock0 if t is None else t)
            self.new_frame([], image=image, features=features)
        return features

    def handle(self, request: p2.Packet) -> p2.Reply | None:
        """The reply to one request; ``None`` for a packet a host would not send (a reply)."""
        if not isinstance(request, p2.Request):
            return None
        with self._lock:
            self.stats.requests += 1
            name = type(request).__name__
            self.stats.by_type[name] = self.stats.by_type.get(name, 0) + 1
            if self._next_program is not None:
                if self._changing > 0:
                    self._changing -= 1
                    return self._while_changing(request)
                self.program, self._next_program = self._next_program, None  # it runs from this request on
                if self.program == "line_tracking":
                    self.line.reopen()  # line_open: trackers, counters, the primary state
            return self._answer(request)

    def _change_prog(self, request: p2.ChangeProg) -> p2.Reply:
        # exec_runProgName: the first program (by name) that the request's name
        # is a prefix of (strncmp over strlen(name): "" names the first);
        # the result is whether it is the one running (1) or not yet (0).
        matches = [p for p in PROGRAMS if p.startswith(request.name)]
        if not matches:
            return p2.ErrorReply(p2.ErrorCode.SER_ERROR_INVALID_REQUEST)  # serial.cpp: res < 0
        wanted = matches[0]
        if wanted == self.program:
            self._next_program = None  # asking for the running program again ends a change
            return p2.ResultReply(1)
        if wanted != self._next_program:
            self._next_program = wanted
            self._changing = self.prog_changing_replies
        return p2.ResultReply(0)

    def _while_changing(self, request: p2.Request) -> p2.Reply:
        if isinstance(request, p2.ChangeProg):
            return self._change_prog(request)
        if isinstance(request, _CAMERA_REQUESTS):  # answered by the camera, whatever the program
            return self._answer(request)
        return p2.ErrorReply(p2.ErrorCode.SER_ERROR_PROG_CHANGING)

    def _answer(self, request: p2.Request) -> p2.Reply:
        ok = p2.ResultReply(0)
        if isinstance(request, p2.GetBlocks):
            return self._get_blocks(request)
        if isinstance(request, p2.GetVersion):
            return self.version
        if isinstance(request, p2.GetResolution):
            size = _LINE_FRAME_SIZE if self.program == "line_tracking" else self.resolution
            return p2.ResolutionReply(*size)
        if isinstance(request, p2.GetFPS):
            return p2.ResultReply(self.fps)
        if isinstance(request, p2.SetLamp):
            self.lamp = (request.upper, request.lower)
        elif isinstance(request, p2.SetLED):
            self.led = (request.red, request.green, request.blue)
        elif isinstance(request, p2.SetServos):
            self.servos = (request.pan, request.tilt)
        elif isinstance(request, p2.SetCameraBrightness):
            self.brightness = request.brightness
        elif isinstance(request, p2.ChangeProg):
            return self._change_prog(request)
        elif isinstance(request, p2.GetFeatures):
            return self._get_features(request)
        elif isinstance(request, p2.SetMode):
            self.line_mode = request.mode
            self.line.set_mode(request.mode)
        elif isinstance(request, p2.SetNextTurn):
            self.next_turn = request.angle
            self.line.set_next_turn(request.angle)
        elif isinstance(request, p2.SetDefaultTurn):
            self.default_turn = request.angle
            self.line.set_default_turn(request.angle)
        elif isinstance(request, p2.SetVector):
            self.vector = request.index
            self.line.set_vector(request.index)
        elif isinstance(request, p2.ReverseVector):
            if isinstance(self._features, LineFeatures):
                if not self.line.reverse_vector():  # the primary vector is not active: the setter's result is -1
                    return p2.ResultReply(-1)
            elif not self._features.vectors:
                return p2.ErrorReply(p2.ErrorCode.SER_ERROR_GENERAL)
        elif isinstance(request, p2.GetRGB):
            return self._get_rgb(request)
        else:
            return p2.ErrorReply(p2.ErrorCode.SER_ERROR_TYPE_UNSUPPORTED)
        return ok

    def _get_blocks(self, request: p2.GetBlocks) -> p2.Reply:
        if self.program != "color_connected_components":
            return p2.ErrorReply(p2.ErrorCode.SER_ERROR_TYPE_UNSUPPORTED)
        if self._frame == self._blocks_served:
            self.stats.busy += 1
            return p2.ErrorReply(p2.ErrorCode.SER_ERROR_BUSY)
        self._blocks_served = self._frame
        self.stats.frames_served += 1
        limit = min(request.max_blocks, p2.MAX_BLOCKS_PER_REPLY)
        chosen = [b for b in self._blocks if _selected(b.signature, request.sigmap)][:limit]
        # Pixy2 sends angle 0 for a plain block (a pipeline with orientation=True gives them one).
        chosen = [replace(b, angle=0) if b.angle and b.signature <= p1.MAX_NORMAL_SIGNATURE else b for b in chosen]
        return p2.BlocksReply.from_blocks(chosen)  # type: ignore[no-any-return]

    def _get_features(self, request: p2.GetFeatures) -> p2.Reply:
        if self.program != "line_tracking":
            return p2.ErrorReply(p2.ErrorCode.SER_ERROR_TYPE_UNSUPPORTED)
        if self._features_frame == self._features_served:
            self.stats.busy += 1
            return p2.ErrorReply(p2.ErrorCode.SER_ERROR_BUSY)
        self._features_served = self._features_frame
        features = self._features
        if isinstance(features, LineFeatures):  # the line program's reply to this request and feature map
            return features.reply(0 if request.request == 0 else 1, request.features)
        return features

    def _get_rgb(self, request: p2.GetRGB) -> p2.Reply:
        image = self._image
        if image is None or not (0 <= request.x < image.shape[1] and 0 <= request.y < image.shape[0]):
            return p2.ResultReply(int(p2.ErrorCode.SER_ERROR_INVALID_REQUEST))
        patch = image[max(0, request.y - 2) : request.y + 3, max(0, request.x - 2) : request.x + 3, :3]
        mean = patch.reshape(-1, 3).mean(axis=0)
        if request.saturate and mean.max() > 0:
            mean = mean * (255.0 / mean.max())
        r, g, b = (min(255, round(float(v))) for v in mean)
        return p2.ResultReply(r << 16 | g << 8 | b)


def line_features(rgb: np.ndarray, *, white_line: bool = False) -> p2.FeaturesReply:
    """Line-tracking features of a frame, from :mod:`pyxy.line`: one vector along the line, or none.

    The frame is scaled to Pixy2's 79x52 line grid, thresholded with Otsu
    (the line is the dark class, or the light one with ``white_line``), and
    the line's centre on the bottom row and on the row a third of the way
    down become the vector's tail and head (index 0). No intersections or
    barcodes: ``pyxy.line`` does not find them.
    """
    import cv2

    from pyxy import line

    small = cv2.resize(rgb, _LINE_FRAME_SIZE, interpolation=cv2.INTER_AREA)
    gray = line.to_gray(small)
    threshold = line.otsu_threshold(gray)
    mask = gray > threshold if white_line else gray <= threshold
    if threshold == 0 or mask.all():  # one grey level: nothing to follow
        return p2.FeaturesReply()
    height = _LINE_FRAME_SIZE[1]
    tail_row, head_row = height - 1, height // 3
    tail, head = line.line_center(mask, tail_row), line.line_center(mask, head_row)
    if tail is None or head is None:
        return p2.FeaturesReply()
    return p2.FeaturesReply(vectors=(p2.Vector(round(tail), tail_row, round(head), head_row, index=0),))


def _selected(signature: int, sigmap: int) -> bool:
    if signature <= p1.MAX_NORMAL_SIGNATURE:
        return bool(sigmap & (1 << (signature - 1)))
    return bool(sigmap & p2.Sigmap.CCC_COLOR_CODES)


class Pixy2Server:
    """Serves a :class:`Pixy2Device` on a link: requests in order, each answered at once.

    Run :meth:`serve` in a thread and :meth:`stop` it, or call :meth:`step`.
    Noise from the host that looks like the start of a packet (``af c1 31
    ff`` claims 255 bytes) is given up on once no byte has come for
    ``inter_byte_timeout`` seconds (``pyxy.protocol.pixy2.Parser.flush``),
    so it cannot hold back the request that follows it.
    """

    def __init__(self, link: Link, device: Pixy2Device, *, inter_byte_timeout: float = 0.05) -> None:
        self.link = link
        self.device = device
        self.parser = p2.Parser()
        self.inter_byte_timeout = inter_byte_timeout
        self._last_byte = time.monotonic()
        self._stop = threading.Event()

    def step(self, timeout: float | None) -> int:
        """Read what arrives within ``timeout`` and answer every complete request; the number answered."""
        if self.parser.buffered and timeout is None:
            timeout = self.inter_byte_timeout  # a false header must not wait for bytes forever
        data = self.link.read(4096, timeout)
        now = time.monotonic()
        if data:
            self._last_byte = now
            packets = self.parser.feed(data)
        elif self.parser.buffered and now - self._last_byte >= self.inter_byte_timeout:
            packets = self.parser.flush()
        else:
            return 0
        answered = 0
        for packet in packets:
            reply = self.device.handle(packet)
            if reply is not None:
                self.link.write(p2.encode(reply))
                answered += 1
        return answered

    def serve(self, poll: float = 0.05) -> None:
        """Answer requests until :meth:`stop` (checked every ``poll`` seconds) or the link fails."""
        while not self._stop.is_set():
            try:
                self.step(poll)
            except OSError:
                if self._stop.is_set():
                    break
                raise

    def stop(self) -> None:
        """Make :meth:`serve` return."""
        self._stop.set()


class Pixy1Streamer:
    """The Pixy 1 side: frames streamed unasked, commands received.

    Parameters
    ----------
    link:
        Where frames go.
    wire:
        ``"uart"``, ``"i2c"`` or ``"spi"``: the byte order and the command encoding.
    baudrate:
        With ``fps``, limits a frame to the blocks the line carries in one
        frame time (10 bits a byte), as Pixy 1 does; ``None`` for no limit
        but Pixy 1's own: at most 100 blocks a frame
        (``pyxy.protocol.pixy1.MAX_FRAME_BLOCKS``, the firmware's ``MAX_BLOBS``).

    Attributes
    ----------
    servos, brightness, led:
        What the host's commands set last.
    frames, blocks_cut:
        Frames sent, and blocks left out (the line was too slow, or more than 100).
    commands, commands_rejected:
        Host commands applied, and command syncs rejected because the
        command was not well formed (no checksum protects them; see
        ``pyxy.protocol.pixy1.CommandDecoder``).
    """

    def __init__(self, link: Link, wire: p1.Wire = "uart", *, baudrate: int | None = 19200, fps: int = PIXY1_FPS):
        self.link = link
        self.wire = wire
        self.budget = None if baudrate is None else baudrate // 10 // fps  # bytes per frame time
        self.decoder = p1.CommandDecoder(wire)
        self.servos = (500, 500)
        self.brightness = 80
        self.led = (0, 0, 0)
        self.frames = 0
        self.blocks_cut = 0
        self.commands = 0

    def send_frame(self, blocks: Blocks | Iterable[Block]) -> bytes:
        """Send one frame (as many blocks as fit), then idle words for the rest of the frame time.

        Returns the bytes sent. At least two idle words follow every frame,
        so a receiver sees where it ends without waiting for the next one.
        """
        chosen = list(blocks)
        if len(chosen) > p1.MAX_FRAME_BLOCKS:
            self.blocks_cut += len(chosen) - p1.MAX_FRAME_BLOCKS
            del chosen[p1.MAX_FRAME_BLOCKS :]
        data = p1.encode_frame(chosen, self.wire)
        if self.budget is not None:
            while chosen and len(data) + len(_IDLE) > self.budget:
                chosen.pop()
                self.blocks_cut += 1
                data = p1.encode_frame(chosen, self.wire)
        idle = len(_IDLE) if self.budget is None else max(len(_IDLE), (self.budget - len(data)) & ~1)
        data += bytes(idle)
        self.link.write(data)
        self.frames += 1
        return data

    def poll_commands(self, timeout: float | None = 0.0) -> list[p1.Command]:
        """Read what the host sent within ``timeout`` and apply its commands."""
        data = self.link.read(4096, timeout)
        commands = self.decoder.feed(data) if data else []
        for command in commands:
            if isinstance(command, p1.SetServos):
                self.servos = (command.pan, command.tilt)
            elif isinstance(command, p1.SetBrightness):
                self.brightness = command.brightness
            else:
                self.led = (command.red, command.green, command.blue)
        self.commands += len(commands)
        return commands

    @property
    def commands_rejected(self) -> int:
        """Command syncs the host line carried whose command was not well formed (skipped)."""
        return self.decoder.stats.rejected
