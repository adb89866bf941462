"""Links: LoopbackLink, SerialLink on a real pseudo-terminal, SpiLink/I2cLink logic, missing extras.

spidev and smbus2 are not installed here (and there is no SPI or I2C bus to
open), so SpiLink and I2cLink are tested through small in-memory fakes of
the spidev.SpiDev / smbus2.SMBus object interface the links call
(``xfer2``; ``i2c_rdwr`` with ``i2c_msg.read/write``), and the missing
modules are tested to give an error naming the extra to install.
"""

from __future__ import annotations

import errno
import importlib.util
import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from pyxy.devices import I2cLink, Link, LoopbackLink, SerialLink, SpiLink
from pyxy.errors import DeviceError, DeviceNotFound, DeviceOpenError, MissingExtraError, ParameterError, PyxyError


@pytest.fixture
def pty_pair() -> Iterator[tuple[int, str]]:
    """A real pseudo-terminal: the master fd (the "device" side) and the slave's path."""
    master, slave = os.openpty()
    path = os.ttyname(slave)
    try:
        yield master, path
    finally:
        os.close(master)
        os.close(slave)


def _read_master(fd: int, n: int, timeout: float = 5.0) -> bytes:
    import select

    data = b""
    deadline = time.monotonic() + timeout
    while len(data) < n and time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.05)
        if ready:
            data += os.read(fd, n - len(data))
    return data


# --------------------------------------------------------------------------- loopback


def test_loopback_pair_carries_bytes_both_ways() -> None:
    host, device = LoopbackLink.pair()
    assert isinstance(host, Link)
    host.write(b"abc")
    device.write(b"xyz")
    assert device.read(10, 1.0) == b"abc"
    assert host.read(2, 1.0) == b"xy"
    assert host.read(2, 1.0) == b"z"
    assert host.read(2, 0.0) == b""
    assert host.bytes_written == 3
    assert host.bytes_read == 3


def test_loopback_read_waits_for_another_thread() -> None:
    host, device = LoopbackLink.pair()
    timer = threading.Timer(0.05, device.write, args=(b"late",))
    timer.start()
    try:
        assert host.read(10, 5.0) == b"late"
    finally:
        timer.join()


def test_loopback_close_wakes_reader() -> None:
    host, device = LoopbackLink.pair()
    timer = threading.Timer(0.05, device.close)
    timer.start()
    try:
        assert host.read(10, 10.0) == b""
    finally:
        timer.join()
    device.write(b"dropped")  # writing to a closed wire drops the bytes
    assert host.read(10, 0.0) == b""


def test_loopback_alone_is_an_echo() -> None:
    link = LoopbackLink()
    link.write(b"echo")
    assert link.read(4, 0.0) == b"echo"


@pytest.mark.parametrize(("n", "timeout"), [(0, 1.0), (-1, 1.0), (True, 1.0), (1.5, 1.0), (1, -1.0)])
def test_read_arguments_are_checked(n: object, timeout: float) -> None:
    host, _ = LoopbackLink.pair()
    with pytest.raises(ParameterError):
        host.read(n, timeout)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- serial on a pty


def test_serial_link_on_a_pty(pty_pair: tuple[int, str]) -> None:
    master, path = pty_pair
    link = SerialLink(path, 19200)
    try:
        assert isinstance(link, Link)
        link.write(b"\xae\xc1\x0e\x00")
        assert _read_master(master, 4) == b"\xae\xc1\x0e\x00"
        os.write(master, bytes(range(256)))
        got = b""
        while len(got) < 256:
            chunk = link.read(100, 5.0)
            assert chunk, "timed out"
            assert len(chunk) <= 100
            got += chunk
        assert got == bytes(range(256))
        start = time.monotonic()
        assert link.read(10, 0.05) == b""
        assert time.monotonic() - start < 5.0
        assert link.serial.is_open
    finally:
        link.close()


def test_serial_link_wraps_an_open_port(pty_pair: tuple[int, str]) -> None:
    import serial

    master, path = pty_pair
    port = serial.Serial(path, 115200, timeout=0)
    link = SerialLink(port)
    try:
        os.write(master, b"hello")
        assert _read_master_link(link, 5) == b"hello"
    finally:
        link.close()


def _read_master_link(link: SerialLink, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = link.read(n - len(data), 5.0)
        assert chunk
        data += chunk
    return data


def test_serial_link_missing_port_is_an_oserror() -> None:
    with pytest.raises(OSError, match="/dev/does-not-exist") as info:
        SerialLink("/dev/does-not-exist")
    assert isinstance(info.value, DeviceNotFound)  # a DeviceError too
    assert isinstance(info.value, DeviceError)
    assert info.value.errno == errno.ENOENT
    assert "check the name" in str(info.value)


def test_serial_link_that_cannot_be_opened_names_the_port_and_the_fix(tmp_path: Path) -> None:
    not_a_tty = tmp_path / "plain-file"
    not_a_tty.write_bytes(b"")
    with pytest.raises(DeviceOpenError, match="plain-file") as info:
        SerialLink(str(not_a_tty))
    assert isinstance(info.value, OSError)
    assert "no other program" in str(info.value)


# --------------------------------------------------------------------------- missing extras


@pytest.mark.skipif(importlib.util.find_spec("spidev") is not None, reason="spidev is installed")
def test_spi_without_spidev_names_the_extra() -> None:
    with pytest.raises(MissingExtraError, match=r"pip install \"\.\[spi\]\"") as info:
        SpiLink(0, 0)
    assert info.value.extra == "spi"
    assert isinstance(info.value, PyxyError)
    assert isinstance(info.value, ImportError)


@pytest.mark.skipif(importlib.util.find_spec("smbus2") is not None, reason="smbus2 is installed")
def test_i2c_without_smbus2_names_the_extra() -> None:
    with pytest.raises(MissingExtraError, match=r"pip install \"\.\[i2c\]\"") as info:
        I2cLink(1)
    assert info.value.extra == "i2c"


def test_serial_without_pyserial_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "serial", None)  # what Python does for a module that is not there
    with pytest.raises(MissingExtraError, match=r"'pyserial'.*pip install \"\.\[serial\]\""):
        SerialLink("/dev/ttyUSB0")


# --------------------------------------------------------------------------- SPI and I2C logic


class FakeSpiDev:
    """The spidev.SpiDev interface SpiLink uses: xfer2(list) -> list, full duplex, and close()."""

    def __init__(self, device_out: bytes) -> None:
        self.device_out = bytearray(device_out)  # what the slave shifts out next (then 0x01 filler)
        self.host_out = bytearray()
        self.transfers: list[int] = []
        self.closed = False

    def xfer2(self, data: list[int]) -> list[int]:
        self.host_out += bytes(data)
        self.transfers.append(len(data))
        out = self.device_out[: len(data)]
        del self.device_out[: len(data)]
        return list(out + b"\x01" * (len(data) - len(out)))

    def close(self) -> None:
        self.closed = True


def test_spi_link_full_duplex() -> None:
    fake = FakeSpiDev(b"\x01\x01\xaf")
    link = SpiLink(fake, chunk=4)
    link.write(b"\xae\xc1\x0e\x00\x00")  # 5 bytes: two transfers of at most 4
    assert fake.transfers == [4, 1]
    assert bytes(fake.host_out) == b"\xae\xc1\x0e\x00\x00"
    assert link.read(2, 1.0) == b"\x01\x01"  # clocked in while writing
    assert link.read(10, 1.0) == b"\xaf\x01\x01"
    fake.device_out += b"\xaf\xc1"
    assert link.read(3, 1.0) == b"\xaf\xc1\x01"
    assert bytes(fake.host_out[5:]) == b"\x00\x00\x00"  # reads clock out the idle byte
    link.close()
    assert fake.closed


def test_spi_link_idle_pattern_keeps_its_phase() -> None:
    fake = FakeSpiDev(b"")
    link = SpiLink(fake, idle=b"\x5a\x00")
    link.read(3, None)
    link.read(3, None)
    assert bytes(fake.host_out) == b"\x5a\x00\x5a\x00\x5a\x00"
    with pytest.raises(ParameterError):
        SpiLink(fake, idle=b"")


class FakeMessage:
    """smbus2.i2c_msg's interface: read(address, n) / write(address, data), iterable bytes."""

    def __init__(self, address: int, data: bytes, length: int) -> None:
        self.address, self.data, self.length = address, bytearray(data), length

    @classmethod
    def read(cls, address: int, length: int) -> FakeMessage:
        return cls(address, b"", length)

    @classmethod
    def write(cls, address: int, data: bytes) -> FakeMessage:
        return cls(address, data, len(data))

    def __iter__(self) -> Iterator[int]:
        return iter(self.data)


class FakeSMBus:
    """smbus2.SMBus's i2c_rdwr: a slave at one address that pads with zeros."""

    def __init__(self, address: int, device_out: bytes) -> None:
        self.address = address
        self.device_out = bytearray(device_out)
        self.written = bytearray()
        self.reads: list[int] = []
        self.closed = False

    def i2c_rdwr(self, *messages: FakeMessage) -> None:
        for message in messages:
            if message.address != self.address:
                raise OSError(121, "Remote I/O error")
            if message.data:
                self.written += message.data
            else:
                self.reads.append(message.length)
                out = self.device_out[: message.length]
                del self.device_out[: message.length]
                message.data = out + b"\x00" * (message.length - len(out))

    def close(self) -> None:
        self.closed = True


def test_i2c_link_reads_in_chunks_and_pads() -> None:
    reply = bytes.fromhex("af c1 21 0e 8b 02 01 00 80 00 4e 00 30 00 28 00 00 00 65 ff")
    bus = FakeSMBus(0x54, reply)
    link = I2cLink(bus, i2c_msg=FakeMessage, chunk=16, poll_interval=0)
    link.write(b"\xae\xc1\x20\x02\xff\xff")
    assert bytes(bus.written) == b"\xae\xc1\x20\x02\xff\xff"
    first = link.read(100, 1.0)
    second = link.read(100, 1.0)
    assert bus.reads == [16, 16]
    assert (first + second)[:20] == reply  # split over two reads, zero padding after
    assert second[4:] == bytes(12)
    link.close()
    assert bus.closed


def test_i2c_link_address_is_checked() -> None:
    bus = FakeSMBus(0x54, b"")
    with pytest.raises(ParameterError, match="address"):
        I2cLink(bus, 0x100, i2c_msg=FakeMessage)
    link = I2cLink(bus, 0x55, i2c_msg=FakeMessage)
    with pytest.raises(OSError, match="Remote I/O"):
        link.read(4, 0.1)


def test_fd_link_on_a_pty_master(pty_pair: tuple[int, str]) -> None:
    from pyxy.devices import FdLink

    master, path = pty_pair
    device = FdLink(master)
    host = SerialLink(path, 115200)
    try:
        device.write(b"from the device")
        assert _read_master_link(host, 15) == b"from the device"
        host.write(b"from the host")
        got = b""
        while len(got) < 13:
            chunk = device.read(100, 5.0)
            assert chunk
            got += chunk
        assert got == b"from the host"
        assert device.read(10, 0.01) == b""
        device.write(b"x" * 1_000_000)  # nobody reads: dropped, never blocks
        assert device.bytes_dropped > 0
    finally:
        host.close()
        device.close()
