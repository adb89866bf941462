"""Where ``pyxy emulate`` serves: a new pseudo-terminal (``--pty``) or a real serial port (``--port``).

Data flow::

    --pty  --os.openpty, raw mode--> the slave's path on stdout (a JSON record with --json);
           the master wrapped in the caller's link class (Pixy's byte streams
           drop what the host does not read; Chirp's waits for it)
    --port --SerialLink(port, baud)--> the link
    -> (link, close, announce): announce() prints the pty's path (or the port
       it serves on) once the caller is ready for a host, so a host that
       connects at once finds a camera that has seen its first frame

    serve_frames(limit, fps, show, first, status): show() each frame at the camera's
       rate; after the first, first() (announce, start the server thread); status()
       every second; until limit frames or Ctrl-C
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable

from pyxy.cli.console import Console, UsageError
from pyxy.devices.links import Link, SerialLink

__all__ = ["STATUS_EVERY_S", "open_link", "serve_frames"]

#: Seconds between two status lines while serving.
STATUS_EVERY_S = 1.0


def open_link(
    args: argparse.Namespace, console: Console, pty_link: Callable[[int], Link], serving: str = ""
) -> tuple[Link, Callable[[], None], Callable[[], None]]:
    """The link ``args`` asks for (``args.pty``, else ``args.port`` at ``args.baud``), its close and its announce.

    ``pty_link`` wraps the pty master's descriptor; ``serving`` names what is
    served in the ``--port`` message (``"Chirp "``). Nothing is printed
    until ``announce()``: a bad ``--port`` is a UsageError at once, and the
    pty's path appears only when the caller is ready for a host.
    """
    if args.pty:
        master, slave = os.openpty()
        import tty  # POSIX only (termios): imported on the --pty path, so `pyxy --help` works on Windows

        tty.setraw(slave)  # raw bytes for any program, even one that does not configure the port

        def announce_pty() -> None:
            if console.json:
                console.record({"event": "pty", "path": os.ttyname(slave)})
            else:
                sys.stdout.write(os.ttyname(slave) + "\n")
            sys.stdout.flush()

        def close() -> None:
            os.close(master)
            os.close(slave)

        return pty_link(master), close, announce_pty
    try:
        link = SerialLink(args.port, args.baud)
    except OSError as exc:
        raise UsageError("--port", str(exc), "check the device name and that no other program has it open") from None

    def announce_port() -> None:
        console.info(f"serving {serving}on {args.port} at {args.baud} baud")

    return link, link.close, announce_port


def serve_frames(
    limit: int | None,
    fps: float,
    show: Callable[[], None],
    first: Callable[[], None],
    status: Callable[[int, float, float], None],
) -> tuple[int, float]:
    """Show frames at ``fps`` until ``limit`` of them (None: no limit) or Ctrl-C; return (frames, seconds).

    ``show()`` gives the camera its next frame. After the first one,
    ``first()`` runs (announce the link, start the server), so a host that
    connects at once finds a camera that has seen its source; the pacing and
    the seconds returned count from then. ``status(frames, seconds,
    interval)`` runs every :data:`STATUS_EVERY_S` seconds. Ctrl-C ends the
    loop quietly, as ``limit`` does; the caller closes what it opened.
    """
    done = 0
    start = last_status = time.monotonic()
    try:
        while limit is None or done < limit:
            show()
            done += 1
            if done == 1:
                first()
                start = last_status = time.monotonic()
            now = time.monotonic()
            if now - last_status >= STATUS_EVERY_S:
                status(done, now - start, now - last_status)
                last_status = now
            wait = start + done / fps - time.monotonic()
            if wait > 0:
                time.sleep(wait)
    except KeyboardInterrupt:
        pass
    return done, time.monotonic() - start
