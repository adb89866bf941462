"""``pyxy emulate --protocol chirp|chirp-pixy1``: the camera's USB protocol (Chirp) on a byte-stream link.

Data flow::

    --source frames (the emulate verb's frame reader) --> ChirpServer.new_frame at Pixy's rate
        (60 Hz Pixy2, 50 Hz Pixy 1) --> ChirpDevice: the sensor frame, the raw frame, the camera's
        own blocks from pyxy.firmware with the signatures in its parameter table
    --signatures FILE: a .prm (firmware signatures, parameters, labels, as PixyMon would upload them),
        or JSON (pyxy's HS signatures, converted with pyxy.firmware.from_hs_signature); default the
        bundled astronaut set, converted
    --pty  --> os.openpty(); the slave's path is stdout's first line; writes wait for the reader
               (a raw frame is 64 KB, more than a pty holds), up to the firmware's 3 s send timeout
    --port --> SerialLink(DEVICE, --baud)
    a server thread: link --> ChirpDevice.receive_data --> link  (INIT, ENUMERATE, calls)
    stderr: a status line every second

The client side is any pyxy Chirp host on the other end: ``Pixy2.over_chirp(SerialLink(path))``,
``ChirpCamera(ChirpHost(SerialLink(path)))``, ``pyxy camera ... --port PATH``.
"""

from __future__ import annotations

import argparse
import os
import select
import threading
import time
from typing import Any, Protocol

import numpy as np

from pyxy.cli.console import Console
from pyxy.cli.serving import open_link, serve_frames
from pyxy.cli.signature_files import read_signature_file
from pyxy.devices.chirp_server import ChirpDevice, ChirpServer
from pyxy.devices.emulator import PIXY1_FPS, PIXY2_FPS
from pyxy.devices.links import FdLink
from pyxy.errors import DeviceTimeout

__all__ = ["CHIRP_PROTOCOLS", "WaitingFdLink", "emulate_chirp"]

#: ``--protocol`` values served here: a Pixy2 or a Pixy 1, over Chirp as on USB.
CHIRP_PROTOCOLS = ("chirp", "chirp-pixy1")


class _Frames(Protocol):
    @property
    def channels(self) -> str: ...

    def next(self) -> np.ndarray: ...

    def close(self) -> None: ...


class WaitingFdLink(FdLink):
    """A link on a file descriptor (a pty's master) whose writes wait for room, up to their timeout.

    Unlike :class:`pyxy.devices.links.FdLink`, which drops what the other
    side cannot take at once (as a UART does), a USB camera's answer is
    delivered whole or not at all: a 64 KB raw frame does not fit a pty's
    buffer, so the write waits for the reader. Reads are FdLink's; the verb
    closes the descriptors.
    """

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """Write all of ``data``; :class:`DeviceTimeout` if the reader does not take it within ``timeout``."""
        deadline = time.monotonic() + (3.0 if timeout is None else timeout)
        view = memoryview(data)
        while view:
            try:
                view = view[os.write(self.fd, view) :]
                continue
            except BlockingIOError:
                pass
            left = deadline - time.monotonic()
            if left <= 0:
                raise DeviceTimeout(f"the host did not read {len(view)} of {len(data)} bytes in time")
            select.select([], [self.fd], [], min(left, 0.05))


def _device(args: argparse.Namespace, console: Console) -> ChirpDevice:
    from pyxy.firmware import from_hs_signature

    device = ChirpDevice(pixy2=args.protocol == "chirp")
    loaded = read_signature_file(args.signatures, console=console)
    if loaded.prm is not None:
        prm = loaded.prm
        device.store(prm.signatures, prm.params, prm.labels)
    else:
        assert loaded.hs is not None
        params = device.firmware_params
        device.store({slot: from_hs_signature(loaded.hs[slot], params, slot=slot) for slot in loaded.hs})
        console.detail(f"{loaded.name}: pyxy's HS signatures, converted to firmware (u, v) signatures")
    return device


def emulate_chirp(args: argparse.Namespace, console: Console, frames: _Frames) -> int:
    """Serve a Chirp camera on ``--pty`` or ``--port`` until ``--frames`` frames or Ctrl-C (exit 0)."""
    device = _device(args, console)
    fps = PIXY2_FPS if device.pixy2 else PIXY1_FPS
    if args.size is not None:
        console.warn("--size is ignored with --protocol chirp: the camera's frames have their own sizes")
    link, close, announce = open_link(args, console, WaitingFdLink, "Chirp ")
    server = ChirpServer(link, device)
    thread = threading.Thread(target=server.serve, daemon=True)

    def first() -> None:
        announce()
        thread.start()

    try:
        done, elapsed = serve_frames(
            args.frames,
            fps,
            lambda: server.new_frame(frames.next(), frames.channels),
            first,
            lambda n, seconds, _interval: _status(console, server, n, seconds, final=False),
        )
    finally:
        server.stop()
        if thread.ident is not None:
            thread.join(2)
        frames.close()
        close()
    _status(console, server, done, elapsed, final=True)
    return 0


def _status(console: Console, server: ChirpServer, done: int, elapsed: float, *, final: bool) -> None:
    stats: Any = server.device.stats
    rate = done / elapsed if elapsed > 0 else 0.0
    text = (
        f"{done} frames ({rate:.1f} fps), {stats.answered} Chirp answers, {stats.silent} calls unanswered, "
        f"{stats.reloads} parameter reloads"
    )
    if not server.device.pixy2:
        text += f", {stats.xdata} block messages"
    if server.send_failures:
        text += f", {server.send_failures} answers the host did not read in time"
    console.info(("done: " if final else "") + text)
