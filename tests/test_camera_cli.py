"""``pyxy camera``: without a camera, through pyusb on the emulating test backend, and over a pty to ``pyxy emulate``.

The verb's functions take a link, so the pyusb path runs with ``UsbLink.find(backend=...)`` and no
environment switch; the pty path runs the real command line against ``pyxy emulate --protocol chirp``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from collections.abc import Iterator
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from pyxy import sample
from pyxy.blocks import Block
from pyxy.cli import Console, build_parser, main
from pyxy.cli.camera import compare_blocks, run_blocks, run_compare, run_grab, run_list, run_upload
from pyxy.devices.chirp_server import ChirpDevice, bggr
from pyxy.firmware import Params, mosaic, teach_frame, teach_region, write_prm
from pyxy.images import demosaic

pytest.importorskip("usb.core")

from pyxy.devices.usb import UsbLink
from usb_backend import EmulatedPixy, PixyBackend

IMAGE = str(resources.files("pyxy") / "data" / "astronaut.png")


def _args(*argv: str) -> object:
    return build_parser().parse_args(["camera", *argv])


def _taught(slot_box: tuple[int, int, int, int] = (10, 60, 20, 20)) -> object:
    return teach_region(teach_frame(mosaic(sample.astronaut())), slot_box)


def _camera(**kwargs: object) -> EmulatedPixy:
    return EmulatedPixy(model=ChirpDevice(frame=sample.astronaut(), **kwargs))  # type: ignore[arg-type]


def test_no_camera_is_one_sentence_with_what_to_do(capsys: pytest.CaptureFixture[str]) -> None:
    for action in ("blocks", "grab --out x.png", "compare"):
        assert main(["camera", *action.split()]) == 2
        out, err = capsys.readouterr()
        assert out == ""
        assert len(err.strip().splitlines()) == 1
        assert "Pixy" in err
        assert "pyxy emulate --protocol chirp" in err
        assert "udev" in err or "pyusb" in err
    assert main(["camera", "blocks", "--port", "/dev/no-such-port"]) == 2
    assert "--port" in capsys.readouterr().err
    assert main(["camera"]) == 2
    assert "action" in capsys.readouterr().err


def test_list_through_pyusb(capsys: pytest.CaptureFixture[str]) -> None:
    backend = PixyBackend([EmulatedPixy(), EmulatedPixy(vendor=0x1FC9, product=0x000C, address=9)])
    assert run_list(_args("list", "--bootloader"), Console(), backend=backend) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2
    assert "bus 1 address 7" in out[0]
    assert run_list(_args("list"), Console(json=True), backend=backend) == 0
    (line,) = capsys.readouterr().out.splitlines()
    assert json.loads(line) == {"bus": 1, "address": 7, "bootloader": False}
    assert run_list(_args("list"), Console(), backend=PixyBackend([])) == 1
    assert "pyxy emulate" in capsys.readouterr().err


def test_blocks_upload_compare_and_grab_through_pyusb(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    camera = _camera(signatures={1: _taught()})
    backend = PixyBackend([camera])
    assert run_blocks(_args("blocks"), Console(json=True), UsbLink.find(backend=backend)) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert rows
    assert {r["signature"] for r in rows} == {1}
    assert all(r["source"] == "camera" and "index" in r for r in rows)
    camera.frame(sample.astronaut())  # a Pixy2 answers getBlocks once per frame
    assert run_compare(_args("compare"), Console(json=True), UsbLink.find(backend=backend)) == 0
    summary = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert summary["match"] is True
    assert summary["signatures"] == [1]
    # a .prm as pyxy teach --firmware writes it: into the camera's flash
    prm = tmp_path / "sigs.prm"
    write_prm(prm, {2: _taught((200, 20, 16, 16))}, Params(min_block_area=30), ["", "sky"])
    assert run_upload(_args("upload", str(prm)), Console(), UsbLink.find(backend=backend)) == 0
    assert "uploaded signature 2" in capsys.readouterr().out
    assert camera.model.signatures[0].is_set is False
    assert camera.model.signatures[1].is_set
    assert camera.model.firmware_params.min_block_area == 30
    # the camera's blocks of this frame come from signature 2; then its flash changes under it: they differ
    camera.frame(sample.astronaut())
    camera.model.store(signatures={3: _taught((100, 100, 16, 16))})
    assert run_compare(_args("compare"), Console(), UsbLink.find(backend=backend)) == 1
    assert "they differ" in capsys.readouterr().out
    out, rgb = tmp_path / "raw.png", tmp_path / "rgb.png"
    args = _args("grab", "--out", str(out), "--rgb", str(rgb))
    assert run_grab(args, Console(), UsbLink.find(backend=backend)) == 0
    assert "316x208" in capsys.readouterr().out
    import cv2

    grey = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(grey, camera.model.raw_frame())
    assert cv2.imread(str(rgb)).shape == (208, 316, 3)


def test_pixy1_blocks_through_pyusb(capsys: pytest.CaptureFixture[str]) -> None:
    camera = EmulatedPixy(model=ChirpDevice(pixy2=False, frame=sample.astronaut(), signatures={1: _taught()}))
    backend = PixyBackend([camera])
    stop = threading.Event()

    def stream() -> None:  # the camera's 50 frames a second, sent to a host once it has sent INIT
        while not stop.wait(0.02):
            camera.frame(sample.astronaut())

    thread = threading.Thread(target=stream, daemon=True)
    thread.start()
    try:
        assert run_blocks(_args("blocks"), Console(), UsbLink.find(backend=backend)) == 0
    finally:
        stop.set()
        thread.join(2)
    out = capsys.readouterr().out
    assert out.startswith("Pixy (CMUcam5)'s blocks: ")


def test_compare_pairs_blocks_by_signature_and_tolerance() -> None:
    a = [Block(1, 10, 10, 4, 4), Block(2, 50, 50, 10, 10)]
    assert compare_blocks(a, list(reversed(a)), 0) == ([], [])
    assert compare_blocks(a, [Block(1, 11, 10, 4, 4)], 1) == ([1], [])
    assert compare_blocks(a, [Block(1, 13, 10, 4, 4)], 2) == ([0, 1], [0])


def test_demosaic_gives_back_a_flat_colour() -> None:
    rgb = np.zeros((8, 8, 3), np.uint8)
    rgb[...] = (200, 100, 30)
    assert demosaic(bggr(rgb))[4, 4].tolist() == [200, 100, 30]


# --------------------------------------------------------------------------- the command line against the emulator


@pytest.fixture
def emulator() -> Iterator[str]:
    process = subprocess.Popen(
        [sys.executable, "-m", "pyxy", "emulate", "--protocol", "chirp", "--source", IMAGE, "--pty", "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None
    path = process.stdout.readline().strip()
    try:
        assert path.startswith("/dev/"), process.stderr.read() if process.stderr else path
        yield path
    finally:
        process.kill()
        process.communicate(timeout=10)


def test_the_loop_on_the_command_line(emulator: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    port = ["--port", emulator, "--timeout", "20"]  # generous: the emulator's first frame pays numba's compile
    out = tmp_path / "raw.png"
    assert main(["camera", "grab", "--out", str(out), *port]) == 0
    capsys.readouterr()
    import cv2

    raw = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    source = cv2.resize(sample.astronaut(), (316, 208), interpolation=cv2.INTER_AREA)
    np.testing.assert_array_equal(raw, bggr(source))
    prm = tmp_path / "taught.prm"
    write_prm(prm, {4: _taught((200, 20, 16, 16))}, Params(), ["", "", "", "sky"])
    assert main(["camera", "upload", str(prm), *port]) == 0
    capsys.readouterr()
    assert main(["camera", "compare", "--json", *port]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert records[-1]["match"] is True
    assert records[-1]["signatures"] == [4]
    assert {r["signature"] for r in records[:-1] if r["source"] == "camera"} == {4}
