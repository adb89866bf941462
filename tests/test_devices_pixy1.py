"""Pixy1Reader against the emulator's Pixy1Streamer: in memory, on a real pty with pyserial, with garbage."""

from __future__ import annotations

import os
import random
import threading
import time
from collections.abc import Iterator

import pytest

from blocking_fd import BlockingFdLink, fill_until_full
from pyxy import Block
from pyxy.devices import LoopbackLink, Pixy1Reader, SerialLink
from pyxy.devices.emulator import Pixy1Streamer
from pyxy.errors import DeviceTimeout, ParameterError
from pyxy.protocol import pixy1 as p1


def _frame(i: int) -> list[Block]:
    blocks = [Block(signature=1 + i % 7, x=i % 320, y=i % 200, width=5, height=6)]
    if i % 3 == 0:
        blocks.append(Block(signature=0o12, x=10, y=20, width=7, height=8, angle=-30 + i % 60))
    return blocks


def _key(block: Block) -> tuple[int, ...]:
    return (block.signature, block.x, block.y, block.width, block.height, block.angle)


@pytest.mark.parametrize("wire", ["uart", "i2c", "spi"])
def test_frames_in_memory(wire: p1.Wire) -> None:
    host, device_end = LoopbackLink.pair()
    streamer = Pixy1Streamer(device_end, wire, baudrate=None)
    reader = Pixy1Reader(host, wire, timeout=2.0)
    for i in range(20):
        streamer.send_frame(_frame(i))
        assert [_key(b) for b in reader.read_frame().blocks] == [_key(b) for b in _frame(i)]
    with pytest.raises(DeviceTimeout, match="no frame"):
        reader.read_frame(timeout=0.05)


@pytest.mark.parametrize("wire", ["uart", "i2c", "spi"])
def test_commands_reach_the_streamer(wire: p1.Wire) -> None:
    host, device_end = LoopbackLink.pair()
    streamer = Pixy1Streamer(device_end, wire)
    reader = Pixy1Reader(host, wire)
    reader.set_servos(100, 900)
    reader.set_brightness(33)
    reader.set_led(1, 2, 3)
    commands = streamer.poll_commands(1.0)
    while len(commands) < 3:
        more = streamer.poll_commands(1.0)
        assert more or len(commands) == 3
        commands += more
    assert (streamer.servos, streamer.brightness, streamer.led) == ((100, 900), 33, (1, 2, 3))


def test_garbage_between_frames_is_skipped() -> None:
    host, device_end = LoopbackLink.pair()
    reader = Pixy1Reader(host, timeout=2.0)
    device_end.write(b"\x55\xaa\x13\x37" + bytes(range(1, 200)))
    for i in range(5):
        device_end.write(p1.encode_frame(_frame(i)) + b"\x00\x00" + b"\xaa\x55\x99")
    got = [[_key(b) for b in reader.read_frame().blocks] for _ in range(5)]
    assert got == [[_key(b) for b in _frame(i)] for i in range(5)]


def test_slow_reader_drops_the_oldest_frames() -> None:
    host, device_end = LoopbackLink.pair()
    streamer = Pixy1Streamer(device_end, baudrate=None)
    reader = Pixy1Reader(host, max_pending=3, timeout=2.0)
    for i in range(10):
        streamer.send_frame(_frame(i))
    first = reader.read_frame()
    assert reader.frames_dropped == 7
    assert first.blocks[0].x == 7


def test_baud_rate_limits_a_frame() -> None:
    host, device_end = LoopbackLink.pair()
    streamer = Pixy1Streamer(device_end, baudrate=19200, fps=50)  # 38 bytes a frame: two normal blocks
    many = [Block(signature=1, x=i, y=1, width=2, height=2) for i in range(10)]
    assert len(streamer.send_frame(many)) == 38
    assert streamer.blocks_cut == 8
    assert len(Pixy1Reader(host).read_frame().blocks) == 2


def test_arguments_are_checked() -> None:
    host, _ = LoopbackLink.pair()
    with pytest.raises(ParameterError):
        Pixy1Reader(host, timeout=-1)
    with pytest.raises(ParameterError):
        Pixy1Reader(host, "usb")  # type: ignore[arg-type]
    with pytest.raises(ParameterError):
        Pixy1Reader(host, max_pending=0)


@pytest.fixture
def pty() -> Iterator[tuple[BlockingFdLink, str]]:
    master, slave = os.openpty()
    try:
        yield BlockingFdLink(master), os.ttyname(slave)
    finally:
        os.close(master)
        os.close(slave)


def test_reader_on_a_pty(pty: tuple[BlockingFdLink, str]) -> None:
    device_end, path = pty
    streamer = Pixy1Streamer(device_end, baudrate=None)
    with Pixy1Reader(SerialLink(path, 115200), timeout=5.0, max_pending=1000) as reader:
        frames = 500

        def stream() -> None:
            for i in range(frames):
                streamer.send_frame(_frame(i))
            streamer.send_frame(_frame(frames))  # its start ends the last checked frame

        thread = threading.Thread(target=stream)
        thread.start()
        try:
            for i, frame in zip(range(frames), reader, strict=False):
                assert [_key(b) for b in frame.blocks] == [_key(b) for b in _frame(i)]
        finally:
            thread.join(10)
        assert reader.stats.checksum_errors == 0
        assert reader.frames_dropped == 0
        reader.set_led(9, 8, 7)
        assert streamer.poll_commands(5.0) == [p1.SetLED(9, 8, 7)]


def test_reader_on_a_pty_times_out_when_the_stream_stops(pty: tuple[BlockingFdLink, str]) -> None:
    device_end, path = pty
    with Pixy1Reader.open_serial(path, timeout=2.0) as reader:  # opening flushes what came before
        Pixy1Streamer(device_end).send_frame(_frame(1))
        assert reader.read_frame().blocks[0].x == 1
        with pytest.raises(DeviceTimeout):
            next(iter(reader))


def test_streamer_sends_at_most_the_blocks_a_pixy_sends() -> None:
    host, device_end = LoopbackLink.pair()
    streamer = Pixy1Streamer(device_end, baudrate=None)
    many = [Block(signature=1, x=i % 320, y=1, width=2, height=2) for i in range(150)]
    streamer.send_frame(many)
    assert streamer.blocks_cut == 50
    frame = Pixy1Reader(host).read_frame()
    assert len(frame) == p1.MAX_FRAME_BLOCKS
    assert frame.blocks[-1].x == 99


def test_streamer_takes_no_commands_from_garbage() -> None:
    # Issue 15, item 5: the emulator decoded 2 commands from 100 KB of garbage.
    host, device_end = LoopbackLink.pair()
    streamer = Pixy1Streamer(device_end)
    for seed in range(3):
        host.write(random.Random(seed).randbytes(100_000))
    for _ in range(3 * 100_000 // 4096 + 1):  # the streamer reads 4 KiB a poll
        assert streamer.poll_commands(0.0) == []
    assert streamer.commands == 0
    assert streamer.commands_rejected > 0
    host.write(b"\x00" + p1.encode_command(p1.SetLED(1, 2, 3)))  # after an idle byte, a command is one
    assert streamer.poll_commands(1.0) == [p1.SetLED(1, 2, 3)]


def test_a_command_to_a_pty_that_stops_reading_is_a_timeout(pty: tuple[BlockingFdLink, str]) -> None:
    # Issue 15, item 4 for Pixy 1: writes are bounded by the reader's timeout.
    _, path = pty
    with Pixy1Reader.open_serial(path, timeout=0.3) as reader:
        fill_until_full(reader.link.serial.fd)  # type: ignore[attr-defined]
        t0 = time.monotonic()
        with pytest.raises(DeviceTimeout, match="SetLED"):
            reader.set_led(1, 2, 3)
        assert time.monotonic() - t0 < 0.3 + 0.5
