"""A Pixy camera as a frame source: ``pyxy.frames("pixy:PORT")``, ``pyxy track pixy:PORT``, the studio's ``--source``.

The camera is ``pyxy emulate --protocol chirp --pty`` in its own process: the
USB protocol on a real pseudo-terminal, serving raw frames made from the
bundled photograph (scaled to 316x208 and mosaiced), so a demosaiced grab
is that photograph again, up to the demosaicing's blur at edges.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from importlib import resources
from pathlib import Path

import cv2
import numpy as np
import pytest

import pyxy
from pyxy import sample
from pyxy.cli import main
from pyxy.devices import SerialLink
from pyxy.devices.camera import ChirpCamera
from pyxy.devices.chirp import ChirpHost

IMAGE = str(resources.files("pyxy") / "data" / "astronaut.png")


@pytest.fixture(scope="module")
def pixy_port() -> Iterator[str]:
    process = subprocess.Popen(
        [sys.executable, "-m", "pyxy", "emulate", "--protocol", "chirp", "--source", IMAGE, "--pty", "-q",
         "--frames", "100000"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert process.stdout is not None
    path = process.stdout.readline().strip()
    assert path.startswith("/dev/"), process.stderr.read() if process.stderr else path
    try:
        yield path
    finally:
        process.kill()
        process.communicate(timeout=10)


def test_frames_of_a_pixy_are_its_raw_frames_demosaiced(pixy_port: str) -> None:
    with pyxy.frames(f"pixy:{pixy_port}", max_frames=2) as camera:
        assert (camera.kind, camera.width, camera.height, camera.count) == ("camera", 316, 208, 2)
        assert camera.name == f"Pixy2 on {pixy_port}"
        got = list(camera)
    assert len(got) == 2
    expected = cv2.resize(sample.astronaut(), (316, 208), interpolation=cv2.INTER_AREA).astype(int)
    for frame in got:
        assert frame.shape == (208, 316, 3)
        assert frame.dtype == np.uint8
        assert np.median(np.abs(frame.astype(int) - expected)) <= 8


def test_closing_the_source_resumes_the_camera_s_program(pixy_port: str) -> None:
    camera = pyxy.frames(f"pixy:{pixy_port}", max_frames=1)
    next(camera)
    camera.close()
    with ChirpCamera(ChirpHost(SerialLink(pixy_port, 115200), timeout=10.0)) as check:
        assert check.running() != 0


def test_track_reads_a_pixy(pixy_port: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sigs = tmp_path / "sigs.json"
    sample.astronaut_signatures().save(sigs)
    assert main(["track", f"pixy:{pixy_port}", "--signatures", str(sigs), "--frames", "2", "--json"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert any(r.get("type") == "block" for r in records)


def test_the_studio_takes_a_pixy_as_its_source(pixy_port: str) -> None:
    from pyxy.studio.source import open_source

    source = open_source(f"pixy:{pixy_port}")
    try:
        assert source.kind == "camera"
        assert source.name == f"Pixy2 on {pixy_port}"
    finally:
        source.close()


def test_no_pixy_is_one_clear_source_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = str(tmp_path / "no-such-port")
    with pytest.raises(pyxy.SourceError, match=r"cannot reach a Pixy on .*pyxy emulate --protocol chirp --pty"):
        pyxy.frames(f"pixy:{missing}")
    sigs = tmp_path / "sigs.json"
    sample.astronaut_signatures().save(sigs)
    assert main(["track", f"pixy:{missing}", "--signatures", str(sigs)]) == 2
    assert "cannot reach a Pixy" in capsys.readouterr().err
