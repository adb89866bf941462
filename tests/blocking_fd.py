"""A device-side link on a pty master that blocks until every byte is written.

pyxy.devices.FdLink drops what the other side cannot take, as a UART does;
the soak and frame-by-frame tests want every byte delivered instead.
"""

from __future__ import annotations

import os
import select
import time


class BlockingFdLink:
    """The device side on a pty master fd (raw os.read/os.write, writes block)."""

    def __init__(self, fd: int) -> None:
        self.fd = fd

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            view = view[os.write(self.fd, view) :]

    def read(self, n: int, timeout: float | None) -> bytes:
        ready, _, _ = select.select([self.fd], [], [], timeout)
        return os.read(self.fd, n) if ready else b""

    def close(self) -> None:
        pass


def fill_until_full(fd: int) -> int:
    """Write to a pty end until not one more byte fits (the other side stopped reading); the bytes written.

    The kernel moves a pty's bytes between its buffers in the background, so
    room can open up just after a write failed: fill until a pass after a
    short pause takes nothing.
    """
    blocking = os.get_blocking(fd)
    os.set_blocking(fd, False)
    total = 0
    try:
        while True:
            before = total
            for size in (4096, 64, 1):
                try:
                    while True:
                        total += os.write(fd, bytes(size))
                except BlockingIOError:
                    pass
            if total == before:
                return total
            time.sleep(0.02)
    finally:
        os.set_blocking(fd, blocking)
