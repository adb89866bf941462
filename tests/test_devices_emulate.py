"""``pyxy emulate`` as a separate process on a real pseudo-terminal, read by the clients through pyserial."""

from __future__ import annotations

import struct
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import pyxy
from pyxy import sample
from pyxy.cli import main
from pyxy.devices import Pixy1Reader, Pixy2, SerialLink
from pyxy.devices.emulator import line_features
from pyxy.errors import DeviceTimeout
from pyxy.pipeline import Pipeline
from pyxy.protocol import pixy2 as p2

IMAGE = str(resources.files("pyxy") / "data" / "astronaut.png")


def _expected(size: tuple[int, int]) -> list[tuple[int, ...]]:
    import cv2

    frame = cv2.resize(sample.astronaut(), size, interpolation=cv2.INTER_AREA)
    blocks = Pipeline(sample.astronaut_signatures()).process(frame)
    return [(b.signature, b.x, b.y, b.width, b.height, b.angle) for b in blocks]


def _stop(process: subprocess.Popen[str]) -> None:
    process.kill()
    process.communicate(timeout=10)


def _start(*args: str) -> tuple[subprocess.Popen[str], str]:
    process = subprocess.Popen(
        [sys.executable, "-m", "pyxy", "emulate", "--source", IMAGE, "--pty", "-q", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None
    path = process.stdout.readline().strip()
    assert path.startswith("/dev/"), process.stderr.read() if process.stderr else path
    return process, path


@pytest.fixture
def emulator_pixy2() -> Iterator[tuple[subprocess.Popen[str], str]]:
    process, path = _start("--protocol", "pixy2", "--frames", "100000")
    try:
        yield process, path
    finally:
        process.kill()
        process.communicate(timeout=10)


def test_pixy2_emulator_blocks_match_the_pipeline(emulator_pixy2: tuple[subprocess.Popen[str], str]) -> None:
    _, path = emulator_pixy2
    expected = _expected((316, 208))[:18]
    assert expected
    with Pixy2.open_serial(path, 115200, timeout=20.0) as pixy:  # generous: the first frame pays numba's compile
        assert pixy.get_resolution() == (316, 208)
        assert pixy.get_fps() == 60
        ages: list[int] = []
        indexes = None
        for _ in range(5):
            blocks = pixy.get_blocks()
            assert [(b.signature, b.x, b.y, b.width, b.height, b.angle) for b in blocks] == expected
            if indexes is None:
                indexes = [b.index for b in blocks]
            assert [b.index for b in blocks] == indexes  # a still image: the same objects every frame
            ages.append(blocks[0].age or 0)
        assert ages == sorted(ages)
        assert ages[-1] > ages[0]
        pixy.set_led(1, 2, 3)
        pixy.set_servos(10, 20)
        pixy.change_prog("line")  # answered "program changing" first: retried
        assert pixy.resolution == (79, 52)
        assert isinstance(pixy.get_main_features(), p2.FeaturesReply)
        assert pixy.stats.prog_changing >= 1


def test_pixy2_emulator_stops_and_the_client_times_out(emulator_pixy2: tuple[subprocess.Popen[str], str]) -> None:
    process, path = emulator_pixy2
    with Pixy2.open_serial(path, 115200, timeout=20.0) as pixy:
        assert pixy.get_version().firmware_type == "general"
        process.kill()
        process.wait(10)
        pixy.timeout = 0.3
        with pytest.raises((DeviceTimeout, OSError)):  # the pty's master is gone with the process
            pixy.get_version()


def test_pixy1_emulator_streams_frames() -> None:
    process, path = _start("--protocol", "pixy1-uart", "--baud", "115200", "--frames", "100000")
    try:
        expected = _expected((320, 200))
        with Pixy1Reader.open_serial(path, 115200, timeout=20.0) as reader:
            frames = [reader.read_frame() for _ in range(10)]
            for frame in frames[1:]:  # the first may have been joined mid-frame
                got = [(b.signature, b.x, b.y, b.width, b.height, b.angle) for b in frame.blocks]
                assert got
                assert got == expected[: len(got)]
            assert reader.stats.checksum_errors == 0
    finally:
        process.kill()
        process.communicate(timeout=10)


def test_emulate_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["emulate", "--source", IMAGE]) == 2  # neither --port nor --pty
    assert main(["emulate", "--source", IMAGE, "--pty", "--port", "/dev/null"]) == 2
    assert main(["emulate", "--source", "/no/such/file.png", "--pty"]) == 2
    assert main(["emulate", "--source", IMAGE, "--port", "/dev/does-not-exist"]) == 2
    err = capsys.readouterr().err
    assert "--port" in err
    assert "no such file" in err


def test_emulate_in_process_for_a_few_frames(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["emulate", "--source", IMAGE, "--pty", "--frames", "3", "--size", "79x52"]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines()[0].startswith("/dev/")
    assert "done: 3 frames" in err
    argv = ["emulate", "--protocol", "pixy1-spi", "--source", IMAGE, "--pty", "--frames", "2", "--rules", "exact"]
    assert main(argv) == 0
    assert "done: 2 frames" in capsys.readouterr().err


def test_line_features_follow_a_dark_line() -> None:
    frame = np.full((208, 316, 3), 230, np.uint8)
    frame[:104, 100:120] = 20  # a line that bends: top half at x 100..120 of 316
    frame[104:, 200:220] = 20  # bottom half at x 200..220
    (vector,) = line_features(frame).vectors
    assert (vector.y0, vector.y1) == (51, 17)  # tail on the bottom row, head a third of the way down
    assert abs(vector.x0 - 210 * 79 / 316) <= 1.5
    assert abs(vector.x1 - 110 * 79 / 316) <= 1.5
    assert line_features(255 - frame, white_line=True) == line_features(frame)
    assert line_features(np.full((208, 316, 3), 99, np.uint8)) == p2.FeaturesReply()


def test_emulate_loops_a_video(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import cv2

    path = str(tmp_path / "clip.avi")  # three frames, served eight times: the video starts again
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (64, 48))
    for shade in (50, 100, 150):
        writer.write(np.full((48, 64, 3), shade, np.uint8))
    writer.release()
    argv = ["emulate", "--protocol", "pixy1-uart", "--source", path, "--pty", "--frames", "8"]
    assert main(argv) == 0
    assert "done: 8 frames" in capsys.readouterr().err


# --------------------------------------------------------------------------- what a camera would send

#: One broad signature on the photograph: the exact components nest (the suit's
#: box holds the blobs of its folds and shadows), Pixy's rules leave none inside another.
BROAD = pyxy.Signature(hue=(0, 30), saturation=(80, 255), label="broad")


def _inside(a: pyxy.Block, b: pyxy.Block) -> bool:
    return b.left <= a.left and a.right <= b.right and b.top <= a.top and a.bottom <= b.bottom


def _enclosed(blocks: Sequence[pyxy.Block]) -> list[tuple[int, int]]:
    return [(i, j) for i, a in enumerate(blocks) for j, b in enumerate(blocks) if i != j and _inside(a, b)]


@pytest.fixture
def broad_emulator(tmp_path: Path) -> Iterator[str]:
    """``pyxy emulate`` (Pixy2, its default rules) with the broad signature; the pty's path."""
    path = tmp_path / "broad.json"
    pyxy.SignatureSet({1: BROAD}).save(path)
    process, pty = _start("--protocol", "pixy2", "--frames", "100000", "--signatures", str(path))
    try:
        yield pty
    finally:
        _stop(process)


def test_no_block_the_emulated_pixy2_reports_lies_inside_another(broad_emulator: str) -> None:
    import cv2

    frame = cv2.resize(sample.astronaut(), (316, 208), interpolation=cv2.INTER_AREA)
    assert _enclosed(Pipeline({1: BROAD}, rules="exact").process(frame)[:18])  # the exact blobs nest here
    with Pixy2.open_serial(broad_emulator, 115200, timeout=20.0) as pixy:
        for _ in range(5):
            blocks = pixy.get_blocks()
            assert len(blocks) >= 5
            assert _enclosed(blocks) == []


def test_no_block_the_emulated_pixy1_sends_lies_inside_another(tmp_path: Path) -> None:
    import cv2

    frame = cv2.resize(sample.astronaut(), (320, 200), interpolation=cv2.INTER_AREA)
    assert _enclosed(Pipeline({1: BROAD}, rules="exact").process(frame))  # the exact blobs nest here
    path = tmp_path / "broad.json"
    pyxy.SignatureSet({1: BROAD}).save(path)
    process, pty = _start(
        "--protocol", "pixy1-uart", "--baud", "115200", "--frames", "100000", "--signatures", str(path)
    )
    try:
        with Pixy1Reader.open_serial(pty, 115200, timeout=20.0) as reader:
            frames = [reader.read_frame() for _ in range(6)]
        for frame in frames[1:]:  # the first may have been joined mid-frame
            assert frame.blocks
            assert _enclosed(frame.blocks) == []
    finally:
        _stop(process)


# What the Pixy2 host libraries accept as the reply to each request the emulator serves, read
# off their code: charmedlabs/pixy2, src/host/arduino/libraries/Pixy2 (TPixy2.h, Pixy2CCC.h,
# Pixy2Line.h, Pixy2Video.h; libpixyusb2 shares them), and what the firmware sends
# (src/device/main_m4/src: serial.cpp, exec.cpp, progline.cpp). Columns: the program the request
# needs, the request, the reply type, the payload length (an int, "blocks": n * 14 bytes,
# "features": (type, length, data) items), where it comes from. The firmware sends the same:
# serial.cpp ser_sendResult (4 bytes), the version's 16 bytes, the resolution's 4.
_R = 0x01  # PIXY_TYPE_RESPONSE_RESULT; the libraries read its 4 bytes as the (u)int32 result
# fmt: off
HOST_LIBRARY_REPLIES: list[tuple[str, p2.Request, int, int | str, str]] = [
    ("any", p2.GetVersion(), 0x0F, 16, "TPixy2.h getVersion: PIXY_TYPE_RESPONSE_VERSION as struct Version"),
    ("any", p2.GetResolution(), 0x0D, 4, "TPixy2.h getResolution: RESPONSE_RESOLUTION, u16 width, height"),
    ("any", p2.GetFPS(), _R, 4, "TPixy2.h getFPS: m_type == RESULT && m_length == 4"),
    ("any", p2.SetCameraBrightness(80), _R, 4, "TPixy2.h setCameraBrightness: the result at m_buf"),
    ("any", p2.SetServos(500, 500), _R, 4, "TPixy2.h setServos: m_type == RESULT && m_length == 4"),
    ("any", p2.SetLED(1, 2, 3), _R, 4, "TPixy2.h setLED: m_type == RESULT && m_length == 4"),
    ("any", p2.SetLamp(0, 0), _R, 4, "TPixy2.h setLamp: m_type == RESULT && m_length == 4"),
    ("color_connected_components", p2.GetBlocks(0xFF, 255), 0x21, "blocks",
        "Pixy2CCC.h getBlocks: CCC_RESPONSE_BLOCKS, m_length / sizeof(Block) blocks of 14 bytes"),
    ("line_tracking", p2.GetFeatures(0, 0x07), 0x31, "features",
        "Pixy2Line.h getFeatures: LINE_RESPONSE_GET_FEATURES, (type, length, data) items"),
    ("line_tracking", p2.SetMode(0), _R, 4, "Pixy2Line.h setMode: m_type == RESULT && m_length == 4"),
    ("line_tracking", p2.SetNextTurn(0), _R, 4, "Pixy2Line.h setNextTurn: the same test"),
    ("line_tracking", p2.SetDefaultTurn(0), _R, 4, "Pixy2Line.h setDefaultTurn: the same test"),
    ("line_tracking", p2.SetVector(0), _R, 4, "Pixy2Line.h setVector: the same test"),
    ("line_tracking", p2.ReverseVector(), _R, 4, "Pixy2Line.h reverseVector: the same test (a vector is seen)"),
    ("video", p2.GetRGB(10, 10, True), _R, 4, "Pixy2Video.h getRGB: m_type == RESULT && m_length == 4"),
]
# fmt: on
#: changeProg: "TPixy2.h changeProg: the int32 result at m_buf, asked again until it is > 0", and the
#: firmware's exec_runProgName: 0 while the named program is not running yet, 1 once it runs.
CHANGE_PROG_REPLY = (0x01, 4)
_FEATURE_SIZES = {1: 6, 2: 28, 4: 4}  # Pixy2Line.h: sizeof(Vector), sizeof(Intersection), sizeof(Barcode)


def _recv_packet(link: SerialLink, deadline: float) -> tuple[int, bytes]:
    """A reply read as TPixy2::recvPacket reads it: the 0xc1af sync, type, length, checksum, payload."""
    data = bytearray()

    def need(n: int) -> None:
        while len(data) < n:
            assert time.monotonic() < deadline, "no reply"
            data.extend(link.read(4096, 0.05))

    need(2)
    while data[:2] != b"\xaf\xc1":
        del data[0]
        need(2)
    need(6)
    kind, length, checksum = data[2], data[3], struct.unpack_from("<H", data, 4)[0]
    need(6 + length)
    payload = bytes(data[6 : 6 + length])
    assert sum(payload) & 0xFFFF == checksum
    assert len(data) == 6 + length, "more than one reply to one request"
    return kind, payload


def _exchange(link: SerialLink, request: p2.Request, timeout: float = 20.0) -> tuple[int, bytes]:
    link.write(p2.encode(request, checksum=False))  # as the Arduino library sends: ae c1, no checksum
    return _recv_packet(link, time.monotonic() + timeout)


def _change_prog(link: SerialLink, name: str) -> list[int]:
    """changeProg polled as TPixy2.h polls it; the results, every reply a 4-byte RESULT."""
    results: list[int] = []
    while not results or results[-1] <= 0:
        kind, payload = _exchange(link, p2.ChangeProg(name))
        assert (kind, len(payload)) == CHANGE_PROG_REPLY, (kind, payload)
        results.append(struct.unpack("<i", payload)[0])
        assert len(results) < 1000
    return results


def test_every_request_gets_a_reply_the_host_libraries_accept(broad_emulator: str) -> None:
    link = SerialLink(broad_emulator, 115200)
    try:
        running = "color_connected_components"
        for program in ("color_connected_components", "line_tracking", "video"):
            if program != running:
                results = _change_prog(link, program)
                assert results[-1] == 1, results  # 0 while it changes, then 1
                assert set(results[:-1]) == {0}, results
                assert len(results) >= 2, results
                running = program
            assert _change_prog(link, program) == [1]  # running: positive at once
            for needs, request, kind, length, source in HOST_LIBRARY_REPLIES:
                if needs not in ("any", program):
                    continue
                while True:
                    got_kind, payload = _exchange(link, request)
                    if got_kind == 0x03 and payload == b"\xfe" and isinstance(request, (p2.GetBlocks, p2.GetFeatures)):
                        continue  # busy: no new frame yet, polled as the libraries poll
                    break
                assert got_kind == kind, (request, got_kind, payload, source)
                if length == "blocks":
                    assert payload, source
                    assert len(payload) % 14 == 0, source
                elif length == "features":
                    offset = 0
                    while offset < len(payload):
                        item, size = payload[offset], payload[offset + 1]
                        assert size % _FEATURE_SIZES[item] == 0, source
                        offset += 2 + size
                    assert offset == len(payload), source
                else:
                    assert len(payload) == length, (request, payload, source)
        kind, payload = _exchange(link, p2.ChangeProg("nonesuch"))
        assert (kind, payload) == (0x03, b"\xfd")  # serial.cpp: no such program, SER_ERROR_INVALID_REQUEST
    finally:
        link.close()


def test_emulate_json_writes_json_lines(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    for protocol in ("pixy2", "pixy1-uart"):
        argv = ["emulate", "--protocol", protocol, "--source", IMAGE, "--pty", "--frames", "3", "--json", "-q"]
        assert main(argv) == 0
        out, err = capsys.readouterr()
        records = [json.loads(line) for line in out.splitlines()]  # every line is JSON
        assert records[0]["event"] == "pty"
        assert records[0]["path"].startswith("/dev/")
        assert records[-1]["event"] == "done"
        assert records[-1]["frames"] == 3
        assert ("frames_served" if protocol == "pixy2" else "frames_sent") in records[-1]
        assert err == ""


@pytest.mark.parametrize("baud", ["12", "0", "19201", "fast"])
def test_emulate_takes_only_standard_baud_rates(baud: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["emulate", "--source", IMAGE, "--pty", "--frames", "1", "--baud", baud]) == 2
    err = capsys.readouterr().err
    assert "--baud" in err
    assert "standard UART baud rate" in err
    assert "115200" in err


def test_emulate_converts_a_prm_on_its_console(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from pyxy.firmware import FirmwareSignature, write_prm

    prm = tmp_path / "taught.prm"
    write_prm(prm, {1: FirmwareSignature(10351, 12371, 11360, -3883, -2867, -3374, rgb=0xDC5D37)})
    argv = ["emulate", "--source", IMAGE, "--pty", "--frames", "1", "--signatures", str(prm), "--baud", "115200"]
    assert main(argv) == 0
    assert "converted to pyxy's HS signatures" in capsys.readouterr().err
    assert main([*argv, "--quiet"]) == 0
    assert "converted" not in capsys.readouterr().err  # the verb's --quiet reaches the note
