"""The ``pyxy emulate`` verb: a laptop acting as a Pixy on a real serial port or a pseudo-terminal.

Data flow::

    --source IMAGE|VIDEO|CAMERA_INDEX --(pyxy.cli.sources.open_source)--> frames (an image repeats,
        a video starts again at its end, a camera runs)
    each frame, at Pixy's rate (50 Hz Pixy 1, 60 Hz Pixy2), scaled to 320x200 / 316x208 (or --size):
        Pipeline(rules=--rules): Pixy's block rules by default, so no block lies inside
        another, as on the camera (--rules exact: the exact components)
        pixy2:       Tracker(Pipeline).process --> Pixy2Device.new_frame(blocks, image)
                     (after changeProg("line"): Pixy2Device.new_line_frame(frame), Pixy2's line program)
                     a server thread: link --> requests --> replies --> link
        pixy1-*:     Pipeline.process --> Pixy1Streamer.send_frame (as many blocks as the
                     baud rate carries per frame) and the host's commands read back
    --port DEVICE --> SerialLink(DEVICE, --baud)
    --pty         --> os.openpty(); the slave's path is the first line of stdout
                      (with --json a record: {"event": "pty", "path": ...})
    stderr: a status line every second (frames, requests per second, frames served/dropped);
    with --json the same figures as JSON lines on stdout ({"event": "status", ...}, every
    second, and {"event": "done", ...} at the end)

It runs until ``--frames`` frames or Ctrl-C (exit 0 either way).
"""

from __future__ import annotations

import argparse
import sys
import threading
from typing import Any

import numpy as np

from pyxy.cli.console import Console, UsageError
from pyxy.cli.core import verb
from pyxy.cli.emulate_chirp import CHIRP_PROTOCOLS, emulate_chirp
from pyxy.cli.options import add_rules_option
from pyxy.cli.serving import open_link, serve_frames
from pyxy.cli.signature_files import load_signatures
from pyxy.devices.emulator import (
    PIXY1_FPS,
    PIXY1_FRAME_SIZE,
    PIXY2_FPS,
    PIXY2_FRAME_SIZE,
    Pixy1Streamer,
    Pixy2Device,
    Pixy2Server,
)
from pyxy.devices.links import FdLink
from pyxy.protocol.pixy1 import Wire

__all__ = ["emulate_verb"]

PROTOCOLS: dict[str, Wire | None] = {"pixy2": None, "pixy1-uart": "uart", "pixy1-spi": "spi", "pixy1-i2c": "i2c"}
#: The baud rates --baud takes: the standard UART rates from 1200 to 4 Mbaud (those POSIX and
#: Linux termios name, and Windows drivers take). Pixy 1's UART offers 9600..230400 in PixyMon.
BAUD_RATES = (
    1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600,
    1000000, 1152000, 1500000, 2000000, 2500000, 3000000, 3500000, 4000000,
)  # fmt: skip


def _size(text: str) -> tuple[int, int]:
    width, sep, height = text.lower().partition("x")
    if not sep or not width.isdigit() or not height.isdigit() or int(width) < 1 or int(height) < 1:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 316x208, got {text!r}")
    return int(width), int(height)


def _positive(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def _baud(text: str) -> int:
    if not text.isdigit() or int(text) not in BAUD_RATES:
        rates = ", ".join(map(str, BAUD_RATES))
        raise argparse.ArgumentTypeError(f"expected a standard UART baud rate ({rates}), got {text!r}")
    return int(text)


def _emulate_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--protocol",
        choices=(*PROTOCOLS, *CHIRP_PROTOCOLS),
        default="pixy2",
        help="what to emulate (pixy2); chirp / chirp-pixy1: a Pixy2 / Pixy 1 as on USB (Chirp)",
    )
    parser.add_argument(
        "--source", required=True, metavar="IMAGE|VIDEO|CAMERA_INDEX", help="what the emulated camera sees"
    )
    parser.add_argument(
        "--signatures",
        metavar="FILE",
        help="signature set file: JSON, or a PixyMon .prm (converted to pyxy's HS signatures) "
        "(default: the bundled astronaut set)",
    )
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", metavar="DEVICE", help="serial port to serve on (/dev/ttyUSB0, COM3)")
    where.add_argument("--pty", action="store_true", help="make a pseudo-terminal; its path is stdout's first line")
    parser.add_argument(
        "--baud",
        type=_baud,
        default=19200,
        help="baud rate, a standard UART rate from 1200 to 4000000 (default 19200, Pixy's)",
    )
    parser.add_argument(
        "--size", type=_size, metavar="WxH", help="scale frames to this size (default 316x208 Pixy2, 320x200 Pixy 1)"
    )
    parser.add_argument("--frames", type=_positive, metavar="N", help="stop after N frames (default: until Ctrl-C)")
    add_rules_option(parser)


class _Frames:
    """Frames forever: an image repeats, a video starts again at its end."""

    def __init__(self, text: str) -> None:
        from pyxy.cli.sources import open_source

        self._text = text
        self._open = open_source
        self._source = open_source(text, None)
        self.channels = self._source.channels
        self._last: np.ndarray | None = None

    def next(self) -> np.ndarray:
        for _ in range(2):
            frame = next(self._source.frames, None)
            if frame is not None:
                self._last = frame
                return frame
            if self._source.kind == "image" and self._last is not None:
                return self._last
            if self._source.kind == "video":
                if self._source.release is not None:
                    self._source.release()
                self._source = self._open(self._text, None)
        raise UsageError("--source", f"{self._text!r} gives no more frames", "check the camera or the file")

    def close(self) -> None:
        if self._source.release is not None:
            self._source.release()


def _scaled(frame: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    import cv2

    if (frame.shape[1], frame.shape[0]) == size:
        return np.ascontiguousarray(frame)
    return cv2.resize(frame, size, interpolation=cv2.INTER_AREA)


@verb(
    "emulate",
    description=(
        "Run the Pixy pipeline on an image, a video or a camera at Pixy's frame rate and serve the "
        "results as a Pixy2 (answering requests: blocks with tracking index and age, version, "
        "resolution, fps, lamp, LED, servos) or a Pixy 1 (streaming frames) would, so host programs "
        "can be tested without the camera. The blocks follow Pixy's block rules (--rules pixy, the default), "
        "as the camera's firmware reports them. --pty prints the pseudo-terminal's path on stdout's first line "
        "(a JSON record with --json, which also writes the status lines as JSON records on stdout)."
    ),
    examples=(
        "pyxy emulate --source scene.png --pty",
        "pyxy emulate --protocol pixy1-uart --source 0 --signatures sigs.json --port /dev/ttyUSB0 --baud 115200",
        "pyxy emulate --protocol chirp --source scene.png --signatures sigs.prm --pty",
    ),
    arguments=_emulate_arguments,
)
def emulate_verb(args: argparse.Namespace, console: Console) -> int:
    """Serve frames as a Pixy until --frames or Ctrl-C."""
    if args.protocol in CHIRP_PROTOCOLS:
        return emulate_chirp(args, console, _Frames(args.source))
    from pyxy.pipeline import Pipeline
    from pyxy.tracker import Tracker

    wire = PROTOCOLS[args.protocol]
    fps = PIXY2_FPS if wire is None else PIXY1_FPS
    size = args.size or (PIXY2_FRAME_SIZE if wire is None else PIXY1_FRAME_SIZE)
    sigs = load_signatures(args.signatures, console=console)
    frames = _Frames(args.source)
    pipeline = Pipeline(sigs, channels=frames.channels, rules=args.rules)
    device = Pixy2Device(resolution=size, fps=fps) if wire is None else None
    tracker = Tracker(pipeline, frame_size=size)

    link, close, announce = open_link(args, console, FdLink, "")
    server = Pixy2Server(link, device) if device is not None else None
    streamer = Pixy1Streamer(link, wire, baudrate=args.baud, fps=fps) if wire is not None else None
    thread = threading.Thread(target=server.serve, daemon=True) if server is not None else None
    last_requests = 0

    def show() -> None:
        frame = _scaled(frames.next(), size)
        if device is not None:
            rgb = frame[..., ::-1] if frames.channels == "bgr" else frame
            if device.program == "line_tracking":
                device.new_line_frame(rgb)  # Pixy2's line program, pyxy.line.pixy2
            else:
                device.new_frame(tracker.process(frame), image=rgb)
        else:
            assert streamer is not None
            streamer.send_frame(pipeline.process(frame))
            streamer.poll_commands(0.0)

    def first() -> None:
        announce()
        if thread is not None:
            thread.start()

    def status(done: int, seconds: float, interval: float) -> None:
        nonlocal last_requests
        last_requests = _status(console, device, streamer, done, seconds, interval, last_requests)

    try:
        done, elapsed = serve_frames(args.frames, fps, show, first, status)
    finally:
        if server is not None and thread is not None:
            server.stop()
            if thread.ident is not None:
                thread.join(2)
        frames.close()
        close()
    _status(console, device, streamer, done, elapsed, None, last_requests)
    return 0


def _status(
    console: Console,
    device: Pixy2Device | None,
    streamer: Pixy1Streamer | None,
    done: int,
    elapsed: float,
    interval: float | None,
    last_requests: int,
) -> int:
    rate = done / elapsed if elapsed > 0 else 0.0
    text = f"{done} frames ({rate:.1f} fps)"
    record: dict[str, Any] = {"event": "status" if interval else "done", "frames": done, "fps": round(rate, 2)}
    requests = 0
    if device is not None:
        stats = device.stats
        requests = stats.requests
        per_s = (requests - last_requests) / interval if interval else (requests / elapsed if elapsed > 0 else 0.0)
        text += (
            f", {per_s:.0f} requests/s ({requests} in all), {stats.frames_served} frames served, "
            f"{stats.frames_dropped} dropped, {stats.busy} busy answers"
        )
        record.update(
            requests=requests,
            requests_per_s=round(per_s, 1),
            frames_served=stats.frames_served,
            frames_dropped=stats.frames_dropped,
            busy=stats.busy,
        )
    elif streamer is not None:
        text += f", {streamer.frames} frames sent, {streamer.blocks_cut} blocks cut by the baud rate"
        text += f", {streamer.commands} commands received"
        if streamer.commands_rejected:
            text += f" ({streamer.commands_rejected} rejected as malformed)"
        record.update(
            frames_sent=streamer.frames,
            blocks_cut=streamer.blocks_cut,
            commands=streamer.commands,
            commands_rejected=streamer.commands_rejected,
        )
    if console.json:
        console.record(record)
        sys.stdout.flush()  # a reader of the pipe sees each record as it comes
    console.info(("" if interval else "done: ") + text)
    return requests
