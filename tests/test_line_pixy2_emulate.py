"""The emulator in line mode: Pixy2's line program served over a real pty, read by ``pyxy.devices.Pixy2``."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest

from pyxy.devices import Pixy2
from pyxy.devices.emulator import Pixy2Device
from pyxy.protocol import pixy2 as p2
from test_line_pixy2 import y_plane


def _scene() -> np.ndarray:
    # The Y scene as a 316x208 video frame: G(c, r) ~ video(c / 2, 2r).
    grey = y_plane()[:, ::2]  # 104 x 318
    grey = cv2.resize(grey[:, :316], (316, 208), interpolation=cv2.INTER_NEAREST)
    return np.repeat(grey[..., None], 3, axis=2)


@pytest.fixture
def emulator_line(tmp_path: Path) -> Iterator[str]:
    image = tmp_path / "y.png"
    cv2.imwrite(str(image), _scene())
    process = subprocess.Popen(
        [sys.executable, "-m", "pyxy", "emulate", "--source", str(image), "--pty", "-q", "--protocol", "pixy2",
         "--frames", "100000"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert process.stdout is not None
    path = process.stdout.readline().strip()
    try:
        assert path.startswith("/dev/"), process.stderr.read() if process.stderr else path
        yield path
    finally:
        process.kill()
        process.communicate(timeout=10)


def _until(fetch, done, seconds: float = 20.0):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + seconds
    while True:
        reply = fetch()
        if done(reply) or time.monotonic() > deadline:
            return reply


def test_line_features_through_a_pty(emulator_line: str) -> None:
    with Pixy2.open_serial(emulator_line, 115200, timeout=20.0) as pixy:  # the first frame may compile numba
        pixy.change_prog("line")
        assert pixy.resolution == (79, 52)
        everything = _until(
            pixy.get_all_features, lambda r: len(r.vectors) == 3 and not any(v.flags for v in r.vectors)
        )
        assert sorted((v.x0, v.y0, v.x1, v.y1) for v in everything.vectors) == [
            (40, 23, 15, 0),
            (40, 23, 65, 0),
            (40, 51, 40, 23),
        ]
        (node,) = everything.intersections
        assert [b.angle for b in node.branches] == [-47, 47, 180]
        turned = _until(pixy.get_main_features, lambda r: bool(r.intersections))
        (node,) = turned.intersections  # reported once, with the vector it turned onto
        assert (node.x, node.y) == (40, 23)
        # The next turn angle starts at 0: |-47| = |47|, the first (the right-hand branch) wins.
        (vector,) = turned.vectors
        assert (vector.x0, vector.y0, vector.x1, vector.y1) == (40, 23, 65, 0)
        assert vector.flags == p2.VectorFlag.LINE_FLAG_INTERSECTION_PRESENT
        later = pixy.get_main_features()
        assert later.intersections == ()
        pixy.reverse_vector()  # RESULT 0: the primary vector is active


def test_device_answers_each_request_with_the_tracker() -> None:
    device = Pixy2Device(prog_changing_replies=0)
    device.handle(p2.ChangeProg("line"))
    device.handle(p2.GetVersion())  # the change completes at the next request
    assert device.program == "line_tracking"
    frame = _scene()
    device.new_line_frame(frame, t=0.0)
    assert device.handle(p2.ReverseVector()) == p2.ResultReply(-1)  # no active vector yet: the result is -1
    device.new_line_frame(frame, t=1 / 61)
    main = device.handle(p2.GetFeatures(0, 0x07))
    assert isinstance(main, p2.FeaturesReply)
    assert [(v.x0, v.y0, v.x1, v.y1) for v in main.vectors] == [(40, 51, 40, 23)]
    busy = device.handle(p2.GetFeatures(1, 0x07))  # one reply per frame, shared by main and all
    assert isinstance(busy, p2.ErrorReply)
    assert busy.code == p2.ErrorCode.SER_ERROR_BUSY
    device.new_line_frame(frame, t=2 / 61)
    every = device.handle(p2.GetFeatures(1, 0x01))
    assert isinstance(every, p2.FeaturesReply)
    assert len(every.vectors) == 3
    assert every.intersections == ()
    assert device.handle(p2.SetNextTurn(45)) == p2.ResultReply(0)
    device.new_line_frame(frame, t=3 / 61)
    turned = device.handle(p2.GetFeatures(0, 0x07))
    assert isinstance(turned, p2.FeaturesReply)
    assert [(v.x0, v.y0, v.x1, v.y1, v.index) for v in turned.vectors] == [(40, 23, 15, 0, 1)]
    assert len(turned.intersections) == 1
    assert device.handle(p2.ReverseVector()) == p2.ResultReply(0)
    assert device.handle(p2.SetMode(0x80)) == p2.ResultReply(0)
    assert device.line.mode == 0x80
