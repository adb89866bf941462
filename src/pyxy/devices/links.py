"""Links: the byte pipes between a host and a Pixy (UART, SPI, I2C, in memory).

A link moves bytes and nothing else: it never parses (the sans-IO codecs in
:mod:`pyxy.protocol` do). Every link has the same small interface, the
:class:`Link` protocol::

    link.write(data, timeout=None)
        send all of ``data``; raise DeviceTimeout if the link cannot take
        it within ``timeout`` seconds (None: the link's own limit; a link
        that never blocks ignores it)
    link.read(n, timeout) -> bytes
        between 1 and n bytes as soon as some are there, or b"" when
        ``timeout`` seconds pass with nothing (None waits forever)
    link.close()

The clients pass what is left of a call's deadline to both, so a peer that
stops reading cannot hold a call past its timeout.

Implementations:

- :class:`SerialLink` (pyserial, extra ``serial``): UART and USB serial,
  and any pyserial URL (``loop://``, ``socket://host:port``);
- :class:`SpiLink` (spidev, extra ``spi``): SPI is full duplex, so the
  bytes clocked in while writing are kept for the next read, and a read
  clocks out idle bytes. The device's filler (Pixy2's 0x01, Pixy 1's
  zero words) and duplicated bytes come through as they are: the codecs
  skip them. A read always returns ``n`` bytes (the bus cannot tell
  "nothing" from filler), so timeouts are the caller's deadline;
- :class:`I2cLink` (smbus2, extra ``i2c``, address 0x54): plain I2C reads
  and writes; a reply can arrive split over several reads, which the
  codecs reassemble. Like SPI, a read always returns bytes (zero padding
  when Pixy has nothing), so timeouts are the caller's deadline;
- :class:`LoopbackLink`: two connected ends in memory, for tests;
- :class:`FdLink`: an OS file descriptor (a pseudo-terminal's master end,
  the device side ``pyxy emulate --pty`` serves on).

The optional packages are imported when a link is opened; a missing one
raises :class:`pyxy.errors.MissingExtraError` naming the extra to install.
"""

from __future__ import annotations

import errno
import importlib
import os
import select
import threading
import time
from collections.abc import Sequence
from types import ModuleType
from typing import Any, Protocol, runtime_checkable

from pyxy._validate import check_int, check_seconds
from pyxy.errors import (
    DeviceNotFound,
    DeviceOpenError,
    DevicePermissionError,
    DeviceTimeout,
    MissingExtraError,
    ParameterError,
)

__all__ = [
    "DEFAULT_WRITE_TIMEOUT",
    "EXTRAS",
    "PIXY_I2C_ADDRESS",
    "FdLink",
    "I2cLink",
    "Link",
    "LoopbackLink",
    "SerialLink",
    "SpiLink",
    "require",
]

#: The pyxy extra that installs each optional module.
EXTRAS = {"serial": "serial", "spidev": "spi", "smbus2": "i2c"}
#: Pixy's default I2C slave address (both Pixy 1 and Pixy2).
PIXY_I2C_ADDRESS = 0x54
#: Seconds a :class:`SerialLink` write may take when no timeout is given.
DEFAULT_WRITE_TIMEOUT = 5.0


def require(module: str) -> ModuleType:
    """Import an optional module, or raise MissingExtraError naming the pyxy extra that installs it."""
    extra = EXTRAS.get(module)
    try:
        return importlib.import_module(module)
    except ImportError:
        if extra is None:
            raise
        package = {"serial": "pyserial"}.get(module, module)
        raise MissingExtraError(
            f"this needs the optional package {package!r}, which is not installed; "
            f'install it with: pip install ".[{extra}]" in the pyxy checkout',
            extra,
        ) from None


@runtime_checkable
class Link(Protocol):
    """What the Pixy clients need from a byte pipe (see the module docstring)."""

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """Send all of ``data``; :class:`~pyxy.errors.DeviceTimeout` if that takes longer than ``timeout``."""

    def read(self, n: int, timeout: float | None) -> bytes:
        """Between 1 and ``n`` bytes as soon as some arrive, or ``b""`` after ``timeout`` seconds."""
        ...

    def close(self) -> None:
        """Release the port or bus (idempotent)."""


def _check_read(n: int, timeout: float | None) -> None:
    check_int(n, "n", minimum=1)
    if timeout is not None:
        check_seconds(timeout, "timeout", allow_zero=True)


# --------------------------------------------------------------------------- in memory


class _Pipe:
    # One direction of a loopback: a byte buffer and a condition to wait on.
    def __init__(self) -> None:
        self.buf = bytearray()
        self.closed = False
        self.cond = threading.Condition()


class LoopbackLink:
    """One end of an in-memory link; :meth:`pair` makes two connected ends.

    What one end writes, the other reads. Reads wait on a condition variable
    (no polling), so it is safe between threads. Writing to an end whose
    peer is closed drops the bytes, as a wire would.

    Examples
    --------
    >>> host, device = LoopbackLink.pair()
    >>> host.write(b"ping")
    >>> device.read(10, timeout=1.0)
    b'ping'
    >>> device.read(10, timeout=0.0)
    b''
    """

    def __init__(self, incoming: _Pipe | None = None, outgoing: _Pipe | None = None) -> None:
        self._in = incoming if incoming is not None else _Pipe()
        self._out = outgoing if outgoing is not None else self._in  # alone: an echo
        self.bytes_written = 0
        self.bytes_read = 0

    @classmethod
    def pair(cls) -> tuple[LoopbackLink, LoopbackLink]:
        """Two connected ends: ``(host, device)``."""
        a, b = _Pipe(), _Pipe()
        return cls(a, b), cls(b, a)

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """Append ``data`` to what the peer reads (never blocks: ``timeout`` is unused)."""
        with self._out.cond:
            if not self._out.closed:
                self._out.buf += data
                self.bytes_written += len(data)
                self._out.cond.notify_all()

    def read(self, n: int, timeout: float | None) -> bytes:
        """Up to ``n`` bytes the peer wrote, waiting at most ``timeout`` seconds for the first."""
        _check_read(n, timeout)
        pipe = self._in
        with pipe.cond:
            if not pipe.buf and not pipe.closed:
                pipe.cond.wait_for(lambda: bool(pipe.buf) or pipe.closed, timeout)
            data = bytes(pipe.buf[:n])
            del pipe.buf[:n]
        self.bytes_read += len(data)
        return data

    def close(self) -> None:
        """Close both directions; the peer's reads then return at once."""
        for pipe in (self._in, self._out):
            with pipe.cond:
                pipe.closed = True
                pipe.cond.notify_all()


# --------------------------------------------------------------------------- file descriptors


class FdLink:
    """A link on an open file descriptor, such as a pseudo-terminal's master end (POSIX).

    Writes never block: what the other side's buffer cannot take is dropped
    and counted in :attr:`bytes_dropped`, as a UART's bytes are lost when
    nobody listens. The descriptor is not closed by :meth:`close` unless
    ``owns=True``.
    """

    def __init__(self, fd: int, *, owns: bool = False) -> None:
        self.fd = fd
        self._owns = owns
        self.bytes_dropped = 0
        os.set_blocking(fd, False)

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """Write what the descriptor takes now; drop the rest (never blocks: ``timeout`` is unused)."""
        view = memoryview(data)
        while view:
            try:
                view = view[os.write(self.fd, view) :]
            except BlockingIOError:
                self.bytes_dropped += len(view)
                return

    def read(self, n: int, timeout: float | None) -> bytes:
        """Up to ``n`` bytes, waiting at most ``timeout`` seconds for the first."""
        _check_read(n, timeout)
        ready, _, _ = select.select([self.fd], [], [], timeout)
        if not ready:
            return b""
        try:
            return os.read(self.fd, n)
        except BlockingIOError:
            return b""

    def close(self) -> None:
        """Close the descriptor if this link owns it."""
        if self._owns:
            os.close(self.fd)
            self._owns = False


# --------------------------------------------------------------------------- serial


class SerialLink:
    """A UART or USB-serial port through pyserial (extra ``serial``).

    Parameters
    ----------
    port:
        A device (``/dev/ttyUSB0``, ``/dev/serial0``, ``COM3``) or any
        pyserial URL; or an already open ``serial.Serial``-like object.
    baudrate:
        Pixy's default is 19200 (8N1).

    Raises
    ------
    DeviceNotFound
        No such port (a :class:`~pyxy.errors.DeviceOpenError`, so also an ``OSError``).
    DevicePermissionError
        The system refused access (also a ``PermissionError``).
    DeviceOpenError
        The port could not be opened for another reason (another program
        has it, a bad setting); the message names the port and what to check.
    """

    def __init__(self, port: str | Any, baudrate: int = 19200) -> None:
        if isinstance(port, str):
            serial = require("serial")
            try:
                self._serial = serial.serial_for_url(
                    port, baudrate=baudrate, timeout=0, write_timeout=DEFAULT_WRITE_TIMEOUT
                )
            except serial.SerialException as exc:
                raise _open_error(port, exc) from exc
        else:
            self._serial = port
        self._timeout: float | None = self._serial.timeout
        self._write_timeout: float | None = getattr(self._serial, "write_timeout", None)
        try:
            self._write_timed_out: tuple[type[BaseException], ...] = (
                importlib.import_module("serial").SerialTimeoutException,
            )
        except ImportError:  # a Serial-like object without pyserial: it raises what it raises
            self._write_timed_out = ()

    @property
    def serial(self) -> Any:
        """The underlying ``serial.Serial`` object."""
        return self._serial

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """Hand all of ``data`` to the driver within ``timeout`` seconds (None: 5 s).

        Returns once the driver has taken every byte (they may still be on
        their way out of the UART). When the other side stops reading (a
        full buffer, flow control holding the line) that is bounded too:
        :class:`~pyxy.errors.DeviceTimeout`, never pyserial's
        ``SerialTimeoutException``. Some bytes may have gone out by then.
        """
        wait = DEFAULT_WRITE_TIMEOUT if timeout is None else max(0.0, timeout)
        if wait != self._write_timeout:
            self._serial.write_timeout = wait  # pyserial reconfigures the port on every set
            self._write_timeout = wait
        try:
            written = self._serial.write(data)
        except self._write_timed_out:
            written = -1
        if written is not None and written != len(data):  # 0 s is non-blocking in pyserial: a count comes back
            raise DeviceTimeout(
                f"serial port: {len(data)} bytes not taken within {wait:g} s (is the other side reading?)"
            )

    def read(self, n: int, timeout: float | None) -> bytes:
        """Up to ``n`` bytes: what is waiting, else the first ones to arrive within ``timeout``."""
        _check_read(n, timeout)
        waiting = self._serial.in_waiting
        if waiting:
            return bytes(self._serial.read(min(n, waiting)))
        if timeout != self._timeout:
            self._serial.timeout = timeout  # pyserial reconfigures the port on every set
            self._timeout = timeout
        first = bytes(self._serial.read(1))
        if not first or n == 1:
            return first
        more = min(n - 1, self._serial.in_waiting)
        return first + bytes(self._serial.read(more)) if more else first

    def close(self) -> None:
        """Close the port."""
        self._serial.close()


def _open_error(port: str, exc: BaseException) -> DeviceOpenError:
    # pyserial keeps the system's errno on its SerialException (None for its own checks).
    number = getattr(exc, "errno", None)
    error: DeviceOpenError
    if number == errno.ENOENT:
        error = DeviceNotFound(
            f"cannot open serial port {port!r}: there is no such port; check the name "
            "(ls /dev/ttyUSB* /dev/ttyACM* /dev/serial*, COM3 on Windows) and that the camera is plugged in"
        )
    elif number in (errno.EACCES, errno.EPERM):
        error = DevicePermissionError(
            f"cannot open serial port {port!r}: permission denied; on Linux add yourself to the port's group "
            "(sudo usermod -aG dialout $USER, then log in again)"
        )
    else:
        error = DeviceOpenError(
            f"cannot open serial port {port!r}: {exc}; check the name, the baud rate and that no other "
            "program (PixyMon, a serial monitor, another pyxy) has the port open"
        )
    error.errno = number
    return error


# --------------------------------------------------------------------------- SPI


class SpiLink:
    """An SPI bus through spidev (extra ``spi``); the host is the master.

    Parameters
    ----------
    bus, device:
        ``/dev/spidev{bus}.{device}``; or pass an already open
        ``spidev.SpiDev``-like object (anything with ``xfer2(list) -> list``)
        as ``bus``.
    speed_hz:
        Clock; Pixy's Arduino libraries use 2 MHz.
    mode:
        SPI mode; Pixy2's library uses mode 3, Pixy 1's mode 0.
    idle:
        The bytes clocked out while reading, repeated: ``b"\\x00"`` for
        Pixy2, ``b"\\x5a\\x00"`` (Pixy 1's idle host word) for Pixy 1.
    chunk:
        At most this many bytes per transfer (spidev's default buffer is 4096).
    """

    def __init__(
        self,
        bus: int | Any = 0,
        device: int = 0,
        *,
        speed_hz: int = 2_000_000,
        mode: int = 3,
        idle: bytes = b"\x00",
        chunk: int = 4096,
    ) -> None:
        if not idle:
            raise ParameterError("idle must be at least one byte")
        if isinstance(bus, int):
            spidev = require("spidev")
            self._spi = spidev.SpiDev()
            self._spi.open(bus, device)
            self._spi.max_speed_hz = speed_hz
            self._spi.mode = mode
        else:
            self._spi = bus
        self._idle = bytes(idle)
        self._phase = 0  # where in the idle pattern the next clocked-out byte is
        self._chunk = chunk
        self._received = bytearray()  # clocked in while writing, not read yet

    def _transfer(self, data: Sequence[int]) -> bytes:
        out = bytearray()
        for start in range(0, len(data), self._chunk):
            out += bytes(self._spi.xfer2(list(data[start : start + self._chunk])))
        return bytes(out)

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """Clock ``data`` out; what the device shifted back meanwhile is kept for :meth:`read`.

        The master drives the clock, so this never waits for the device
        (``timeout`` is unused).
        """
        self._received += self._transfer(data)

    def read(self, n: int, timeout: float | None) -> bytes:
        """``n`` bytes: first those kept from writes, then clocked in with idle bytes (``timeout`` is unused)."""
        _check_read(n, timeout)
        if self._received:
            data = bytes(self._received[:n])
            del self._received[:n]
            return data
        pattern = self._idle
        start = self._phase
        idle = bytes(pattern[(start + i) % len(pattern)] for i in range(n))
        self._phase = (start + n) % len(pattern)
        return self._transfer(idle)

    def close(self) -> None:
        """Close the bus."""
        self._spi.close()


# --------------------------------------------------------------------------- I2C


class I2cLink:
    """An I2C bus through smbus2 (extra ``i2c``); Pixy is the slave at ``address``.

    Parameters
    ----------
    bus:
        ``/dev/i2c-{bus}`` (1 on a Raspberry Pi); or an already open
        ``smbus2.SMBus``-like object (anything with ``i2c_rdwr(*messages)``),
        with ``i2c_msg`` the message factory to use with it.
    address:
        Pixy's slave address, 0x54 unless changed in PixyMon.
    chunk:
        At most this many bytes per read transaction (Pixy2's Arduino
        library reads 16 at a time).
    poll_interval:
        Pause after a read that returned only zeros (I2C cannot say
        "nothing to send"; Pixy pads with zeros).
    """

    def __init__(
        self,
        bus: int | Any = 1,
        address: int = PIXY_I2C_ADDRESS,
        *,
        i2c_msg: Any = None,
        chunk: int = 32,
        poll_interval: float = 0.001,
    ) -> None:
        check_int(address, "address (7-bit I2C)", minimum=0x03, maximum=0x77)
        if isinstance(bus, int) or i2c_msg is None:
            smbus2 = require("smbus2")
            self._bus = smbus2.SMBus(bus) if isinstance(bus, int) else bus
            self._msg = smbus2.i2c_msg
        else:
            self._bus = bus
            self._msg = i2c_msg
        self.address = address
        self._chunk = chunk
        self._poll = poll_interval

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """One write transaction with ``data`` (the bus driver bounds it: ``timeout`` is unused)."""
        self._bus.i2c_rdwr(self._msg.write(self.address, bytes(data)))

    def read(self, n: int, timeout: float | None) -> bytes:
        """One read transaction of up to ``n`` bytes (``chunk`` at most); ``timeout`` is unused.

        All-zero padding (nothing to send) is returned as it is, after a
        pause of ``poll_interval`` so a caller polling until its deadline
        does not flood the bus.
        """
        _check_read(n, timeout)
        message = self._msg.read(self.address, min(n, self._chunk))
        self._bus.i2c_rdwr(message)
        data = bytes(list(message))
        if not data.strip(b"\x00") and self._poll:
            time.sleep(self._poll)
        return data

    def close(self) -> None:
        """Close the bus."""
        self._bus.close()
