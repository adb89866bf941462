"""The Pixy2 client: the driver of pyxy.devices.exchange over a link.

In memory, against the emulator's device and against a scripted fake device
(errors, retries, garbage, timeouts), with no threads and no sleeps: the
links answer at once and ``pyxy.devices.pixy2`` runs on a fake clock that
moves only when the client waits. The rules themselves are tested event by
event in ``test_exchange_pixy2.py``. Then on real pseudo-terminals through
pyserial, against the emulator's server in a thread.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence

import numpy as np
import pytest

import pyxy.devices.pixy2 as pixy2_module
from blocking_fd import BlockingFdLink, fill_until_full
from pyxy import Block
from pyxy.devices import LoopbackLink, SerialLink
from pyxy.devices.emulator import Pixy2Device, Pixy2Server
from pyxy.devices.pixy2 import Pixy2
from pyxy.errors import DeviceError, DeviceTimeout, ParameterError, PyxyError
from pyxy.protocol import pixy2 as p2

BLOCKS = [
    Block(signature=1, x=100, y=50, width=40, height=30, index=3, age=12),
    Block(signature=2, x=200, y=80, width=20, height=10, index=4, age=1),
    Block(signature=10, x=30, y=40, width=12, height=8, angle=-45, index=5, age=255),
]


def _key(block: Block) -> tuple[int | None, ...]:
    return (block.signature, block.x, block.y, block.width, block.height, block.angle, block.index, block.age)


class FakeClock:
    """``time.monotonic`` and ``time.sleep`` for the client: time moves only when it waits."""

    def __init__(self) -> None:
        self.now = 1000.0

    def monotonic(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += max(0.0, seconds)


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> FakeClock:
    fake = FakeClock()
    monkeypatch.setattr(pixy2_module, "time", fake)
    return fake


Answer = bytes | Sequence[tuple[float, bytes]] | Callable[[p2.Packet], bytes]


class ScriptedLink:
    """A link to a fake camera: each request written gets the next scripted answer, on the fake clock.

    An answer is bytes (there at once), ``(delay, bytes)`` pairs (arriving
    that many seconds after the request), or a function of the request.
    Reads return what has arrived; with nothing there they move the clock
    to the next arrival or by their whole timeout.
    """

    def __init__(
        self,
        clock: FakeClock,
        script: Sequence[Answer] = (),
        *,
        on_request: Callable[[p2.Packet], Answer | None] | None = None,
    ) -> None:
        self.clock = clock
        self.script = list(script)
        self.on_request = on_request
        self.requests: list[p2.Packet] = []
        self.parser = p2.Parser()
        self.incoming: list[tuple[float, bytes]] = []

    def arrive(self, data: bytes, delay: float = 0.0) -> None:
        self.incoming.append((self.clock.now + delay, data))
        self.incoming.sort(key=lambda item: item[0])

    def write(self, data: bytes, timeout: float | None = None) -> None:
        for packet in self.parser.feed(data):
            self.requests.append(packet)
            answer = self.on_request(packet) if self.on_request else (self.script.pop(0) if self.script else None)
            if callable(answer):
                answer = answer(packet)
            if isinstance(answer, bytes):
                self.arrive(answer)
            elif answer is not None:
                for delay, part in answer:
                    self.arrive(part, delay)

    def read(self, n: int, timeout: float | None) -> bytes:
        if not self.incoming or self.incoming[0][0] > self.clock.now:
            wait = float("inf") if timeout is None else timeout
            if self.incoming and self.incoming[0][0] <= self.clock.now + wait:
                self.clock.now = self.incoming[0][0]
            else:
                self.clock.sleep(wait)
                return b""
        arrival, data = self.incoming.pop(0)
        if len(data) > n:
            self.incoming.insert(0, (arrival, data[n:]))
        return data[:n]

    def close(self) -> None:
        pass


def device_link(
    clock: FakeClock, device: Pixy2Device, before: Callable[[p2.Packet], None] | None = None
) -> ScriptedLink:
    """A link to the emulator's device, answering each request at once (``before`` sees it first)."""

    def answer(packet: p2.Packet) -> bytes | None:
        if before is not None:
            before(packet)
        reply = device.handle(packet)
        return None if reply is None else p2.encode(reply)

    return ScriptedLink(clock, on_request=answer)


@pytest.fixture
def served(clock: FakeClock) -> Iterator[tuple[Pixy2, Pixy2Device]]:
    device = Pixy2Device()
    with Pixy2(device_link(clock, device), timeout=5.0) as pixy:
        yield pixy, device


def test_camera_calls(served: tuple[Pixy2, Pixy2Device]) -> None:
    pixy, _ = served
    version = pixy.get_version()
    assert (version.hardware, version.firmware_major, version.firmware_type) == (0x2222, 3, "general")
    assert pixy.get_resolution() == (316, 208)
    assert pixy.get_fps() == 60


def test_controls_reach_the_device(served: tuple[Pixy2, Pixy2Device]) -> None:
    pixy, device = served
    pixy.set_lamp(True, False)
    pixy.set_led(255, 0, 16)
    pixy.set_servos(0, 1000)
    pixy.set_camera_brightness(42)
    assert (device.lamp, device.led, device.servos, device.brightness) == ((1, 0), (255, 0, 16), (0, 1000), 42)
    with pytest.raises(PyxyError):  # out of range: caught before anything is sent
        pixy.set_servos(1001, 0)


def test_get_blocks_polls_on_busy_until_a_frame(clock: FakeClock) -> None:
    device = Pixy2Device()
    seen: list[p2.Packet] = []

    def frame_after_three_polls(packet: p2.Packet) -> None:
        seen.append(packet)
        if len(seen) == 4:
            device.new_frame(BLOCKS)

    pixy = Pixy2(device_link(clock, device, frame_after_three_polls), timeout=5.0)
    blocks = pixy.get_blocks()
    assert [_key(b) for b in blocks] == [_key(b) for b in BLOCKS]
    assert pixy.stats.busy == 3
    device.new_frame(BLOCKS)
    assert [b.signature for b in pixy.get_blocks(sigmap=0x02)] == [2]
    device.new_frame(BLOCKS)
    assert [b.signature for b in pixy.get_blocks(sigmap=0x80)] == [10]
    device.new_frame(BLOCKS)
    assert len(pixy.get_blocks(max_blocks=1)) == 1


def test_block_limit_is_18_per_reply(served: tuple[Pixy2, Pixy2Device]) -> None:
    pixy, device = served
    many = [Block(signature=1, x=i, y=i, width=2, height=2) for i in range(30)]
    device.new_frame(many)
    assert [b.x for b in pixy.get_blocks()] == list(range(18))


def test_frames_dropped_when_the_host_is_slow(served: tuple[Pixy2, Pixy2Device]) -> None:
    pixy, device = served
    for i in range(5):
        device.new_frame([Block(signature=1, x=i, y=1, width=2, height=2)])
    assert [b.x for b in pixy.get_blocks()] == [4]  # only the latest
    assert device.stats.frames_dropped == 4


def test_change_prog_polls_until_the_program_runs_and_line_calls_work(served: tuple[Pixy2, Pixy2Device]) -> None:
    pixy, device = served
    device.prog_changing_replies = 3
    assert pixy.change_prog("line") == 1  # 0 for the request that starts it and the 3 during the change
    assert pixy.stats.prog_changing == 4
    assert pixy.resolution == (79, 52)  # refreshed once the line program runs
    assert pixy.change_prog("line_tracking") == 1  # running already: no change
    assert pixy.stats.prog_changing == 4
    features = p2.FeaturesReply(vectors=(p2.Vector(1, 2, 3, 4, index=7),))
    device.new_frame([], features=features)
    assert pixy.get_main_features() == features
    pixy.set_mode(p2.LineMode.LINE_MODE_WHITE_LINE)
    pixy.set_next_turn(-90)
    pixy.set_default_turn(45)
    pixy.set_vector(7)
    pixy.reverse_vector()
    assert (device.line_mode, device.next_turn, device.default_turn, device.vector) == (0x80, -90, 45, 7)
    device.new_frame([], features=p2.FeaturesReply())  # nothing to follow in this frame
    assert pixy.get_all_features() == p2.FeaturesReply()
    with pytest.raises(DeviceError) as info:
        pixy.reverse_vector()  # no vector in the latest frame
    assert info.value.code == p2.ErrorCode.SER_ERROR_GENERAL


def test_unsupported_request_is_a_device_error(served: tuple[Pixy2, Pixy2Device]) -> None:
    pixy, _ = served
    with pytest.raises(DeviceError, match="SER_ERROR_TYPE_UNSUPPORTED") as info:
        pixy.get_main_features()  # colour tracking is running
    assert info.value.code is p2.ErrorCode.SER_ERROR_TYPE_UNSUPPORTED
    with pytest.raises(DeviceError) as info:
        pixy.change_prog("nonesuch")
    assert info.value.code == p2.ErrorCode.SER_ERROR_INVALID_REQUEST  # serial.cpp: no program of that name


def test_get_rgb(served: tuple[Pixy2, Pixy2Device]) -> None:
    pixy, device = served
    image = np.zeros((208, 316, 3), np.uint8)
    image[:, :] = (100, 50, 0)
    device.new_frame([], image=image)
    assert pixy.get_rgb(10, 10, saturate=False) == (100, 50, 0)
    red, green, blue = pixy.get_rgb(10, 10)
    assert (red, blue) == (255, 0)
    assert abs(green - 127.5) <= 1
    with pytest.raises(DeviceError):
        pixy.get_rgb(400, 10)


def test_requests_during_a_program_change(served: tuple[Pixy2, Pixy2Device]) -> None:
    # The firmware: changeProg answers 0 until the program runs; the camera's
    # own requests are answered; getResolution and the program's requests
    # meet "program changing", which the client retries until the program runs.
    pixy, device = served
    device.prog_changing_replies = 2
    assert device.handle(p2.ChangeProg("video")) == p2.ResultReply(0)  # starts the change
    assert device.program == "color_connected_components"
    assert pixy.get_fps() == 60  # during the change, answered
    assert pixy.get_resolution() == (316, 208)  # "program changing" once, then the video program runs
    assert pixy.stats.prog_changing == 1
    assert device.program == "video"


def test_a_program_change_the_host_does_not_wait_for_is_a_timeout(served: tuple[Pixy2, Pixy2Device]) -> None:
    pixy, device = served
    device.prog_changing_replies = 10**9  # a program that never starts
    pixy.timeout = 0.2
    with pytest.raises(DeviceTimeout, match="did not start"):
        pixy.change_prog("line")
    assert pixy.stats.prog_changing > 1


def test_arguments_are_checked() -> None:
    host, _ = LoopbackLink.pair()
    with pytest.raises(ParameterError):
        Pixy2(host, timeout=0)
    with pytest.raises(ParameterError):
        Pixy2(host, read_size=0)


# --------------------------------------------------------------------------- a scripted fake device


@pytest.fixture
def scripted(clock: FakeClock) -> Callable[[Sequence[Answer]], tuple[Pixy2, ScriptedLink]]:
    def make(script: Sequence[Answer]) -> tuple[Pixy2, ScriptedLink]:
        link = ScriptedLink(clock, script)
        return Pixy2(link, timeout=0.5), link

    return make


def _corrupt(packet: p2.Packet) -> bytes:
    wire = bytearray(p2.encode(packet))
    wire[-1] ^= 0xFF
    return bytes(wire)


RESOLUTION = p2.encode(p2.ResolutionReply(316, 208))


def test_checksum_failure_is_retried_once(
    scripted: Callable[..., tuple[Pixy2, ScriptedLink]], clock: FakeClock
) -> None:
    pixy, link = scripted([_corrupt(p2.ResolutionReply(316, 208)), RESOLUTION])
    start = clock.now
    assert pixy.get_resolution() == (316, 208)
    assert pixy.stats.checksum_retries == 1
    assert len(link.requests) == 2
    assert clock.now == pytest.approx(start + pixy.inter_byte_timeout)  # sent again once the line was quiet


def test_checksum_failure_twice_is_raised(scripted: Callable[..., tuple[Pixy2, ScriptedLink]]) -> None:
    bad = _corrupt(p2.ResolutionReply(316, 208))
    pixy, _ = scripted([bad, bad, RESOLUTION])
    with pytest.raises(DeviceError, match="checksum") as info:
        pixy.get_resolution()
    assert info.value.code is None


def test_garbage_and_stale_replies_are_skipped(scripted: Callable[..., tuple[Pixy2, ScriptedLink]]) -> None:
    garbage = bytes(range(256)) + b"\xaf\xc1\x21\x0e"  # ends with a false header
    stale = p2.encode(p2.ResultReply(0))
    pixy, _ = scripted([garbage + stale + RESOLUTION])
    assert pixy.get_resolution() == (316, 208)
    assert pixy.stats.stale_replies == 1


def test_reply_split_byte_by_byte(scripted: Callable[..., tuple[Pixy2, ScriptedLink]]) -> None:
    reply = p2.encode(p2.BlocksReply.from_blocks(BLOCKS))
    pixy, _ = scripted([[(0.001 * i, reply[i : i + 1]) for i in range(len(reply))]])
    assert [_key(b) for b in pixy.get_blocks()] == [_key(b) for b in BLOCKS]


def test_error_reply_carries_the_named_code(scripted: Callable[..., tuple[Pixy2, ScriptedLink]]) -> None:
    pixy, _ = scripted([p2.encode(p2.ErrorReply(p2.ErrorCode.SER_ERROR_BUTTON_OVERRIDE))])
    with pytest.raises(DeviceError, match="SER_ERROR_BUTTON_OVERRIDE") as info:
        pixy.get_blocks()
    assert info.value.code is p2.ErrorCode.SER_ERROR_BUTTON_OVERRIDE


def test_busy_on_a_setter_is_an_error(scripted: Callable[..., tuple[Pixy2, ScriptedLink]]) -> None:
    pixy, _ = scripted([p2.encode(p2.ErrorReply(p2.ErrorCode.SER_ERROR_BUSY))])
    with pytest.raises(DeviceError) as info:
        pixy.set_led(1, 2, 3)
    assert info.value.code is p2.ErrorCode.SER_ERROR_BUSY


def test_silence_is_a_timeout(scripted: Callable[..., tuple[Pixy2, ScriptedLink]], clock: FakeClock) -> None:
    pixy, _ = scripted([])
    start = clock.now
    with pytest.raises(DeviceTimeout, match="GetVersion") as info:
        pixy.get_version()
    assert clock.now == start + 0.5
    assert isinstance(info.value, TimeoutError)
    assert isinstance(info.value, PyxyError)
    assert pixy.stats.timeouts == 1


def test_endless_busy_is_a_timeout(scripted: Callable[..., tuple[Pixy2, ScriptedLink]]) -> None:
    busy = p2.encode(p2.ErrorReply(p2.ErrorCode.SER_ERROR_BUSY))
    pixy, _ = scripted([busy] * 100_000)
    with pytest.raises(DeviceTimeout):
        pixy.get_blocks()
    assert pixy.stats.busy > 100


def test_late_reply_is_not_taken_for_the_next_call(scripted: Callable[..., tuple[Pixy2, ScriptedLink]]) -> None:
    pixy, link = scripted([[(0.6, p2.encode(p2.ResolutionReply(1, 1)))], RESOLUTION])  # answered after the timeout
    with pytest.raises(DeviceTimeout):
        pixy.get_resolution()
    link.clock.sleep(0.2)  # the late answer is waiting on the link
    assert pixy.get_resolution() == (316, 208)


VERSION = p2.encode(p2.VersionReply(0x2222, 3, 0, 18, "general"))


@pytest.mark.parametrize(
    "noise",
    [
        "af c1 31 ff",  # issue 15, item 1: a line-features header claiming 255 bytes, which swallowed the reply
        "af c1 0f 10 00 00",  # a version header: its "payload" is the real reply's first 16 bytes
        "af c1 03 01 00 00",  # an ERROR header whose payload is the reply's first byte
        "ae c1 31 ff",  # the same without a checksum
    ],
)
def test_noise_before_every_reply_loses_no_call(
    scripted: Callable[..., tuple[Pixy2, ScriptedLink]], noise: str
) -> None:
    pixy, _ = scripted([bytes.fromhex(noise) + VERSION] * 20)
    for _ in range(20):
        assert pixy.get_version().firmware_type == "general"
    assert pixy.stats.timeouts == 0
    assert pixy.stats.requests == 20  # no request sent twice: noise is no damaged reply


def test_noise_that_fails_its_checksum_is_not_a_damaged_reply(
    scripted: Callable[..., tuple[Pixy2, ScriptedLink]],
) -> None:
    # A false version header takes the reply's first bytes and fails its checksum
    # before the rest of the reply has arrived: the client must read on, not resend.
    split = [(0.0, bytes.fromhex("af c1 0f 10 00 00") + VERSION[:16]), (0.02, VERSION[16:])]
    pixy, link = scripted([split] * 5)
    for _ in range(5):
        assert pixy.get_version().firmware_type == "general"
    assert pixy.stats.checksum_retries == 0
    assert len(link.requests) == 5


def test_client_options_are_checked() -> None:
    host, _ = LoopbackLink.pair()
    for bad in (0, -1.0, True, "1"):
        with pytest.raises(ParameterError, match="inter_byte_timeout"):
            Pixy2(host, inter_byte_timeout=bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="frame_size"):
        Pixy2(host, frame_size=(0, 0))


# --------------------------------------------------------------------------- a real pseudo-terminal


@pytest.fixture
def pty_server() -> Iterator[tuple[str, Pixy2Device, Pixy2Server]]:
    """The emulator's device served on a pty master; the slave's path for the client's SerialLink."""
    master, slave = os.openpty()
    device = Pixy2Device()
    server = Pixy2Server(BlockingFdLink(master), device)
    thread = threading.Thread(target=server.serve, args=(0.01,), daemon=True)
    thread.start()
    try:
        yield os.ttyname(slave), device, server
    finally:
        server.stop()
        thread.join(5)
        os.close(master)
        os.close(slave)


def test_client_on_a_pty_frame_by_frame(pty_server: tuple[str, Pixy2Device, Pixy2Server]) -> None:
    path, device, _ = pty_server
    with Pixy2(SerialLink(path, 115200), timeout=5.0) as pixy:
        assert pixy.get_version().firmware_type == "general"
        for frame in range(50):
            blocks = [Block(signature=1 + frame % 7, x=frame, y=frame + 1, width=3, height=4, index=frame, age=1)]
            device.new_frame(blocks)
            assert [_key(b) for b in pixy.get_blocks()] == [_key(b) for b in blocks]


def test_client_on_a_pty_times_out_when_the_emulator_stops(
    pty_server: tuple[str, Pixy2Device, Pixy2Server],
) -> None:
    path, _, server = pty_server
    with Pixy2.open_serial(path, 115200, timeout=0.3) as pixy:
        assert pixy.get_fps() == 60
        server.stop()
        time.sleep(0.1)
        with pytest.raises(DeviceTimeout):
            pixy.get_fps()


def test_soak_10000_requests_on_a_pty(pty_server: tuple[str, Pixy2Device, Pixy2Server]) -> None:
    path, device, _ = pty_server
    with Pixy2.open_serial(path, 115200, timeout=5.0) as pixy:
        for i in range(10_000):
            if i % 2:
                device.new_frame([Block(signature=1, x=i % 316, y=i % 208, width=1, height=1, index=i % 256, age=1)])
                (block,) = pixy.get_blocks()
                assert (block.x, block.y, block.index) == (i % 316, i % 208, i % 256)
            else:
                assert pixy.get_resolution() == (316, 208)
        assert pixy.stats.requests == 10_000
        assert pixy.stats.checksum_retries == pixy.stats.stale_replies == pixy.stats.timeouts == 0
    assert device.stats.requests == 10_000


class _NoisyLink(BlockingFdLink):
    """The device side with garbage (false syncs, SPI filler, a corrupt copy) before every reply."""

    def __init__(self, fd: int) -> None:
        super().__init__(fd)
        self.count = 0

    def write(self, data: bytes) -> None:
        self.count += 1
        noise = b"\x01\x01\xaf\xaf\xc1\xff\x00" + bytes((self.count * 37) % 256 for _ in range(self.count % 17))
        corrupt = bytearray(data)
        corrupt[-1] ^= 0x5A
        super().write(noise + (bytes(corrupt) if self.count % 50 == 0 else b"") + data)


def test_garbage_on_a_pty(pty_server: tuple[str, Pixy2Device, Pixy2Server]) -> None:
    path, device, server = pty_server
    server.link = _NoisyLink(server.link.fd)  # type: ignore[attr-defined]
    with Pixy2.open_serial(path, 115200, timeout=5.0) as pixy:
        for i in range(300):
            blocks = [Block(signature=1, x=i, y=7, width=2, height=2, index=i % 256, age=3)]
            device.new_frame(blocks)
            assert [_key(b) for b in pixy.get_blocks()] == [_key(b) for b in blocks]
        assert pixy.stats.checksum_retries <= 300 // 50  # at most one per corrupt copy sent
    assert device.stats.frames_served == 300


def test_a_peer_that_stops_reading_is_a_timeout_within_the_call_s_time() -> None:
    # Issue 15, item 4: get_version(timeout=0.3) blocked 5.0 s in the write and
    # raised pyserial's SerialTimeoutException.
    master, slave = os.openpty()
    try:
        with Pixy2(SerialLink(os.ttyname(slave), 115200), timeout=0.3) as pixy:
            fill_until_full(pixy.link.serial.fd)  # type: ignore[attr-defined]
            for call in (pixy.get_version, pixy.get_resolution, lambda: pixy.set_led(1, 2, 3)):
                t0 = time.monotonic()
                with pytest.raises(DeviceTimeout, match="not sent") as info:
                    call()
                assert time.monotonic() - t0 < 0.3 + 0.5
                assert isinstance(info.value, TimeoutError)
            assert pixy.stats.timeouts == 3
    finally:
        os.close(master)
        os.close(slave)


def test_the_emulator_gives_up_on_a_false_header_from_the_host() -> None:
    # The device side of issue 15, item 1: host-line noise claiming 255 bytes must not swallow the request.
    host, device_end = LoopbackLink.pair()
    server = Pixy2Server(device_end, Pixy2Device())
    host.write(bytes.fromhex("af c1 31 ff") + p2.encode(p2.GetFPS()))
    assert server.step(0.0) == 0  # the header waits for its payload...
    deadline = time.monotonic() + 2.0
    while not server.step(0.01) and time.monotonic() < deadline:
        pass  # ... until the line has been quiet for the inter-byte timeout
    assert p2.decode(host.read(100, 1.0)) == [p2.ResultReply(60)]
    assert server.parser.stats.resyncs == 1
