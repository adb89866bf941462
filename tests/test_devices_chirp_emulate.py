"""``pyxy emulate --protocol chirp`` in its own process on a real pseudo-terminal, reached through the Chirp host stack.

The client side is the USB one (ChirpHost, SerPacketLink, Pixy2, ChirpCamera, Pixy1) over pyserial on
the pty's slave; the device side is pyxy.devices.chirp_server behind the emulate verb. Also the
sans-IO device on its own: bytes in, bytes out.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from importlib import resources

import cv2
import numpy as np
import pytest

from pyxy import sample
from pyxy.devices import SerialLink
from pyxy.devices.camera import SENSOR_SHAPE, ChirpCamera, Pixy1
from pyxy.devices.chirp import ChirpHost, pixy2_over_chirp
from pyxy.devices.chirp_server import ChirpDevice, bggr, firmware_to_pixy2
from pyxy.errors import DeviceError
from pyxy.firmware import FirmwareSignature, Pipeline, mosaic, teach_frame, teach_region
from pyxy.protocol import chirp
from pyxy.protocol import pixy2 as p2

IMAGE = str(resources.files("pyxy") / "data" / "astronaut.png")
TIMEOUT = 20.0  # generous: the first frame pays numba's compile (cached after)


def _start(*args: str) -> tuple[subprocess.Popen[str], str]:
    process = subprocess.Popen(
        [sys.executable, "-m", "pyxy", "emulate", "--source", IMAGE, "--pty", "-q", "--frames", "100000", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None
    path = process.stdout.readline().strip()
    assert path.startswith("/dev/"), process.stderr.read() if process.stderr else path
    return process, path


@pytest.fixture(scope="module")
def pixy2_pty() -> Iterator[str]:
    process, path = _start("--protocol", "chirp")
    try:
        yield path
    finally:
        process.kill()
        process.communicate(timeout=10)


def _source_316x208() -> np.ndarray:
    import cv2

    return cv2.resize(sample.astronaut(), (316, 208), interpolation=cv2.INTER_AREA)  # type: ignore[no-any-return]


def _boxes(blocks: object) -> list[tuple[int, ...]]:
    return [(b.signature, b.x, b.y, b.width, b.height, b.angle) for b in blocks]  # type: ignore[attr-defined]


def test_every_pixy2_request_through_ser_packet(pixy2_pty: str) -> None:
    with pixy2_over_chirp(SerialLink(pixy2_pty, 115200), timeout=TIMEOUT) as pixy:
        camera = ChirpCamera(pixy.link.host)  # type: ignore[attr-defined]
        version = pixy.get_version()
        assert (version.hardware, version.firmware_major, version.firmware_type) == (0x2300, 3, "general")
        assert camera.version() == (3, 0, 18, 2, 3, 0)
        assert pixy.get_resolution() == (316, 208)
        assert pixy.get_fps() == 60
        # the camera's own blocks: pyxy.firmware with the signatures in its flash, on its sensor frame
        expected = firmware_to_pixy2(
            Pipeline(camera.get_signatures(), _params(camera)).process_bayer(mosaic(sample.astronaut()))
        )
        assert len(expected) > 0
        blocks = pixy.get_blocks()
        assert _boxes(blocks) == _boxes(expected)[: len(blocks)]
        assert all(b.index is not None and b.age is not None for b in blocks)
        pixy.set_led(1, 2, 3)
        pixy.set_lamp(1, 0)
        pixy.set_servos(10, 20)
        pixy.set_camera_brightness(70)
        r, g, b = pixy.get_rgb(158, 104, saturate=False)
        assert (r, g, b) == tuple(int(v) for v in np.round(_source_316x208()[102:107, 156:161].mean(axis=(0, 1))))
        pixy.change_prog("line")
        assert pixy.resolution == (79, 52)
        assert isinstance(pixy.get_main_features(), p2.FeaturesReply)
        pixy.set_mode(0)
        pixy.set_next_turn(30)
        pixy.set_default_turn(-30)
        pixy.change_prog("color")
        assert pixy.get_resolution() == (316, 208)
        assert camera.host.stats.timeouts == 0


def _params(camera: ChirpCamera) -> object:
    from pyxy.firmware import Params

    return Params(
        signature_ranges=[camera.get_param(f"Signature {s} range") for s in range(1, 8)],
        min_brightness=camera.get_param("Min brightness"),
        min_block_area=camera.get_param("Min block area"),
        max_blocks=camera.get_param("Max blocks"),
        max_blocks_per_signature=camera.get_param("Max blocks per signature"),
    )


def test_raw_frame_is_the_source_frame_and_parameters_read_back(pixy2_pty: str) -> None:
    with pixy2_over_chirp(SerialLink(pixy2_pty, 115200), timeout=TIMEOUT) as pixy:
        camera = ChirpCamera(pixy.link.host)  # type: ignore[attr-defined]
        camera.get_raw_frame()  # the first grab may pay for the pty's first large transfer
        start = time.perf_counter()
        frame = camera.get_raw_frame()
        elapsed = time.perf_counter() - start
        assert (frame.width, frame.height, frame.fourcc) == (316, 208, "BA81")
        np.testing.assert_array_equal(frame.pixels, bggr(_source_316x208()))
        print(f"full Pixy2 raw frame (316x208, {chirp.message_size(28 + 316 * 208)} bytes): {elapsed * 1000:.1f} ms")
        sensor = camera.get_sensor_frame()
        assert sensor.shape == SENSOR_SHAPE
        np.testing.assert_array_equal(sensor, mosaic(sample.astronaut()))
        assert camera.running() == 1  # resumed
        assert camera.get_param("Min block area") == 20
        camera.set_param("Min block area", 55)
        assert camera.get_param("Min block area") == 55
        camera.set_param("Signature label 3", "sky")
        assert camera.get_param("Signature label 3") == "sky"
        camera.set_param("Min block area", 20)
        with pytest.raises(DeviceError) as info:
            camera.get_param("No such parameter")
        assert info.value.code == -1
        with pytest.raises(DeviceError) as info:
            camera.get_raw_frame((0x21, 0, 0, 400, 300))  # more pixels than the camera's memory holds
        assert info.value.code == -2


def test_a_signature_uploaded_is_used_by_the_cameras_own_blocks(pixy2_pty: str) -> None:
    with pixy2_over_chirp(SerialLink(pixy2_pty, 115200), timeout=TIMEOUT) as pixy:
        camera = ChirpCamera(pixy.link.host)  # type: ignore[attr-defined]
        before = camera.get_signatures()
        sensor = camera.get_sensor_frame()
        # teach slot 7 from the astronaut's flag patch, as the camera's own teaching would
        taught = teach_region(teach_frame(sensor), (10, 60, 20, 20))
        camera.set_signatures({**dict(enumerate(before, 1)), 7: taught})
        assert camera.get_signatures()[6] == taught
        expected = firmware_to_pixy2(Pipeline(camera.get_signatures(), _params(camera)).process_bayer(sensor))
        assert 7 in {b.signature for b in expected}
        deadline = time.monotonic() + TIMEOUT
        while True:  # the next frame after the reload uses it
            blocks = pixy.get_blocks()
            if 7 in {b.signature for b in blocks} or time.monotonic() > deadline:
                break
        assert 7 in {b.signature for b in blocks}
        assert _boxes(blocks) == _boxes(expected)[: len(blocks)]
        camera.set_signatures(before)


def test_pixy1_over_chirp_on_a_pty() -> None:
    process, path = _start("--protocol", "chirp-pixy1")
    try:
        with Pixy1.over_chirp(SerialLink(path, 115200), timeout=TIMEOUT) as pixy:
            assert pixy.get_version() == (2, 0, 19)
            assert not pixy.is_pixy2
            sensor = mosaic(sample.astronaut())
            expected = Pipeline(pixy.get_signatures(), _pixy1_params(pixy)).process_bayer(sensor)
            assert len(expected) > 0
            blocks = pixy.get_blocks()
            assert _boxes(blocks) == _boxes(expected.to_blocks())
            frame = pixy.get_raw_frame()
            assert (frame.width, frame.height) == (320, 200)
            np.testing.assert_array_equal(frame.pixels, teach_frame(sensor))
            pixy.set_led(255, 0, 0)
            pixy.set_servos(100, 900)
            pixy.set_camera_brightness(60)
            assert pixy.get_param("Camera Brightness") == 60
            red = FirmwareSignature(9000, 13000, 11000, -6500, -4500, -5500)
            pixy.set_signatures({1: red})
            assert pixy.get_signatures()[0] == red
            with pytest.raises(DeviceError, match="Pixy 1"):
                pixy2_over_chirp(SerialLink(path, 115200), timeout=2.0)
    finally:
        process.kill()
        process.communicate(timeout=10)


def _pixy1_params(pixy: ChirpCamera) -> object:
    from pyxy.firmware import Params

    return Params(
        signature_ranges=[pixy.get_param(f"Signature {s} range") for s in range(1, 8)],
        min_brightness=pixy.get_param("Min brightness"),
    )


# --------------------------------------------------------------------------- the device on its own


def _exchange(device: ChirpDevice, session: chirp.Session, wire: bytes) -> chirp.Response:
    (answer,) = session.receive_data(b"".join(device.receive_data(wire)))
    assert isinstance(answer, chirp.Answer)
    return answer.response


def test_device_is_silent_before_init_and_to_unknown_ids() -> None:
    device = ChirpDevice()
    session = chirp.Session()
    assert _exchange(device, session, session.enumerate("cam_getFrame")).result >= 0
    assert device.receive_data(session.call("cam_getFrame", *chirp.frame_args(0x21, 0, 0, 8, 8))) == []
    session.abandon()
    assert _exchange(device, session, session.init()).result == 0
    assert device.receive_data(chirp.encode_message(chirp.Call(999))) == []
    assert device.stats.silent == 2
    assert _exchange(device, session, session.enumerate("nope")).result == -1
    info = _exchange(device, session, session.enumerate_info(device.names.index("ser_packet")))
    assert [v.text for v in info.values[:2]] == ["ser_packet", "\x01\x81"]  # type: ignore[union-attr]


def test_device_answers_wrong_arguments_with_a_parse_error_and_never_raises_on_noise() -> None:
    device = ChirpDevice()
    session = chirp.Session()
    _exchange(device, session, session.init())
    _exchange(device, session, session.enumerate("prm_get"))
    assert _exchange(device, session, session.call("prm_get", chirp.int8(1))).result == chirp.ResultCode.ERROR_PARSE
    rng = np.random.default_rng(19)
    for _ in range(50):
        device.receive_data(rng.integers(0, 256, 200, dtype=np.uint8).tobytes())
    device.flush()
    assert _exchange(device, session, session.call("prm_get", chirp.string("Min block area"))).result == 0


def test_pixy1_device_streams_blocks_to_a_connected_host_only() -> None:
    rng = np.random.default_rng(5)
    frame = rng.integers(0, 40, (200, 320, 3)).astype(np.uint8)
    frame[50:120, 60:200] = rng.integers(0, 30, (70, 140, 3)) + np.array([200, 20, 20])
    red = teach_region(teach_frame(mosaic(frame)), (80, 60, 40, 40))
    device = ChirpDevice(pixy2=False, signatures={1: red})
    assert device.new_frame(frame) is None  # nobody connected
    session = chirp.Session(hint_interest=True)
    _exchange(device, session, session.init())
    wire = device.new_frame(frame)
    assert wire is not None
    (message,) = session.receive_data(wire)
    assert isinstance(message, chirp.XData)
    assert message.fourcc == "CCB2"
    from pyxy.devices.chirp import blocks_from_xdata

    blocks = blocks_from_xdata(message)
    assert blocks is not None
    assert _boxes(blocks) == _boxes(device.blocks.to_blocks())
    assert [b.signature for b in blocks] == [1]
    _exchange(device, session, session.enumerate("stop"))
    _exchange(device, session, session.call("stop"))
    assert device.new_frame(frame) is None  # no program, no blocks


class _SlowFirstFrame:
    """A frame source whose first frame takes a while, as a cold numba cache or a camera's first grab does."""

    channels = "rgb"

    def __init__(self, image: np.ndarray, delay: float) -> None:
        self.image, self.delay, self.given, self.closed = image, delay, 0, False

    def next(self) -> np.ndarray:
        if self.given == 0:
            time.sleep(self.delay)
        self.given += 1
        return self.image

    def close(self) -> None:
        self.closed = True


def test_the_pty_is_announced_only_once_the_camera_has_seen_its_source(capsys: pytest.CaptureFixture[str]) -> None:
    # The race behind a flaky grab: a host that connects the moment the path appears must get the source.
    import threading

    from pyxy.cli.console import Console
    from pyxy.cli.core import build_parser
    from pyxy.cli.emulate_chirp import emulate_chirp

    args = build_parser(["emulate"]).parse_args(
        ["emulate", "--protocol", "chirp", "--source", IMAGE, "--pty", "--frames", "120"]
    )
    image = np.ascontiguousarray(cv2.resize(sample.astronaut(), (316, 208), interpolation=cv2.INTER_AREA))
    frames = _SlowFirstFrame(image, delay=0.5)
    worker = threading.Thread(target=emulate_chirp, args=(args, Console(quiet=True), frames), daemon=True)
    worker.start()
    deadline = time.monotonic() + TIMEOUT
    path = ""
    while not path and time.monotonic() < deadline:
        path = capsys.readouterr().out.strip()
        time.sleep(0.001)
    assert path.startswith("/dev/"), "no pty was announced"
    assert frames.given >= 1, "the pty was announced before the camera had a frame"
    with ChirpCamera(ChirpHost(SerialLink(path, 115200), timeout=TIMEOUT)) as camera:
        raw = camera.get_raw_frame().pixels
    assert np.array_equal(raw, bggr(image))
    worker.join(TIMEOUT)
    assert frames.closed
