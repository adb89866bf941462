"""Reading a Pixy 1 (CMUcam5) over any :class:`~pyxy.devices.Link`, and sending it commands.

Data flow::

    link.read --pixy1.Decoder(wire).feed--> frames --> a queue (oldest dropped past max_pending)
        --> Pixy1Reader.read_frame() / iteration: the next frame, or DeviceTimeout
    set_servos / set_brightness / set_led --pixy1.encode_command(wire)--> link.write
        (within the reader's timeout: DeviceTimeout if the link does not take it)

Pixy 1 streams a frame every 20 ms without being asked; an empty frame sends
nothing, so "no frame within the timeout" can also mean "nothing in view".
A frame is complete once the word after its last block is seen (Pixy sends
idle words between frames).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterator
from types import TracebackType

from pyxy._validate import check_int, check_seconds
from pyxy.devices.links import PIXY_I2C_ADDRESS, I2cLink, Link, SerialLink, SpiLink
from pyxy.errors import DeviceTimeout
from pyxy.protocol import pixy1 as p1

__all__ = ["Pixy1Reader"]

#: Pixy 1's idle host word on SPI (0x5a00, high byte first): read without sending a command.
_SPI_IDLE = b"\x5a\x00"


class Pixy1Reader:
    """The frames of a Pixy 1 stream, with a timeout; and the servo, brightness and LED commands.

    Parameters
    ----------
    link:
        Any link; or use :meth:`open_serial`, :meth:`open_spi`, :meth:`open_i2c`.
    wire:
        ``"uart"``, ``"i2c"`` or ``"spi"``: the byte order of the stream and
        how commands are sent.
    timeout:
        Seconds :meth:`read_frame` and iteration wait for a frame (> 0).
    max_pending:
        Frames kept when the caller reads more slowly than Pixy sends; the
        oldest beyond this are dropped and counted in :attr:`frames_dropped`.

    Examples
    --------
    ::

        with Pixy1Reader.open_serial("/dev/ttyUSB0") as pixy:
            for frame in pixy:
                print([(b.signature, b.x, b.y) for b in frame.blocks])
    """

    def __init__(
        self,
        link: Link,
        wire: p1.Wire = "uart",
        *,
        timeout: float = 1.0,
        max_pending: int = 100,
        read_size: int = 4096,
    ) -> None:
        timeout = check_seconds(timeout, "timeout")
        max_pending = check_int(max_pending, "max_pending", minimum=1)
        self.link = link
        self.wire = wire
        self.decoder = p1.Decoder(wire)  # raises ParameterError for an unknown wire
        self.timeout = float(timeout)
        self._pending: deque[p1.Frame] = deque()
        self._max_pending = max_pending
        self._read_size = read_size
        self.frames_dropped = 0

    @classmethod
    def open_serial(cls, port: str, baudrate: int = 19200, timeout: float = 1.0) -> Pixy1Reader:
        """A Pixy 1 on a UART port (pyserial, extra ``serial``)."""
        return cls(SerialLink(port, baudrate), "uart", timeout=timeout)

    @classmethod
    def open_spi(cls, bus: int = 0, device: int = 0, *, speed_hz: int = 1_000_000, timeout: float = 1.0) -> Pixy1Reader:
        """A Pixy 1 on ``/dev/spidev{bus}.{device}`` (spidev, extra ``spi``; mode 0, idle words 0x5a00)."""
        return cls(
            SpiLink(bus, device, speed_hz=speed_hz, mode=0, idle=_SPI_IDLE), "spi", timeout=timeout, read_size=64
        )

    @classmethod
    def open_i2c(cls, bus: int = 1, address: int = PIXY_I2C_ADDRESS, *, timeout: float = 1.0) -> Pixy1Reader:
        """A Pixy 1 on ``/dev/i2c-{bus}`` at ``address`` (smbus2, extra ``i2c``)."""
        return cls(I2cLink(bus, address), "i2c", timeout=timeout, read_size=32)

    @property
    def stats(self) -> p1.DecoderStats:
        """The decoder's counters: frames, blocks, checksum errors, bytes skipped, ..."""
        return self.decoder.stats

    def read_frame(self, timeout: float | None = None) -> p1.Frame:
        """The next frame; DeviceTimeout if none is complete within ``timeout`` (default: the reader's)."""
        wait = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + wait
        while not self._pending:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise DeviceTimeout(f"Pixy 1: no frame within {wait:g} s")
            data = self.link.read(self._read_size, remaining)
            if data:
                self._pending.extend(self.decoder.feed(data))
                excess = len(self._pending) - self._max_pending
                for _ in range(max(0, excess)):
                    self._pending.popleft()
                    self.frames_dropped += 1
        return self._pending.popleft()

    def __iter__(self) -> Iterator[p1.Frame]:
        """Frames as they come; raises DeviceTimeout when none comes within the timeout."""
        while True:
            yield self.read_frame()

    def set_servos(self, pan: int, tilt: int) -> None:
        """Move the pan and tilt servos, 0..1000 each."""
        self._send(p1.SetServos(pan, tilt))

    def set_brightness(self, brightness: int) -> None:
        """Set the camera's brightness (exposure), 0..255."""
        self._send(p1.SetBrightness(brightness))

    def set_led(self, red: int, green: int, blue: int) -> None:
        """Set the RGB LED's colour, 0..255 per channel."""
        self._send(p1.SetLED(red, green, blue))

    def _send(self, command: p1.Command) -> None:
        # Pixy 1 answers nothing, so a command is done once the link took it,
        # which may take at most the reader's timeout (DeviceTimeout otherwise).
        data = p1.encode_command(command, self.wire)
        try:
            self.link.write(data, self.timeout)
        except DeviceTimeout as exc:
            raise DeviceTimeout(
                f"Pixy 1: {type(command).__name__} not sent within {self.timeout:g} s ({exc})"
            ) from None

    def close(self) -> None:
        """Close the link."""
        self.link.close()

    def __enter__(self) -> Pixy1Reader:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
