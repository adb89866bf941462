"""The simulator's fourth method, ``pixy2``: Pixy2's line program steering the robot, and the Y-junction track."""

from __future__ import annotations

import numpy as np
import pytest

from pyxy.errors import ParameterError
from pyxy.line import follower as follower_module
from pyxy.line import simulate, track
from pyxy.line.camera import Camera, lighting
from pyxy.line.follower import ALL_METHODS, BARCODE_TURNS, Pixy2Follower
from pyxy.line.robot import PAPER_ROBOT
from pyxy.line.tracks import ALL_TRACKS, Y_BARCODE


def test_names() -> None:
    assert ALL_METHODS[-1] == "pixy2"
    assert ALL_TRACKS[-1] == "y-junction"
    assert BARCODE_TURNS[Y_BARCODE] == 90  # code 0: left, as the Zumo example
    with pytest.raises(ParameterError, match="method"):
        simulate("straight", "pixy3", 2)  # type: ignore[arg-type]


def test_follower_reads_the_barcode_and_sees_the_fork() -> None:
    cam = Camera(PAPER_ROBOT, 316, 208)
    course = track("y-junction")
    follower = Pixy2Follower()
    decisions = []
    for k in range(8):
        frame = cam.capture(course, (0.05 * k, 0.0, 0.0), lighting(2), "black", seed=0, frame_index=k)
        decisions.append(follower.decide(frame, t=0.42 * k))
    assert decisions[0] == "stop"  # the first frame's line is not valid yet
    assert set(decisions[1:]) <= {"forward", "left", "right"}
    assert follower.turns == [90]  # the barcode was reported once
    assert follower.tracker._next_turn in (90, 0)


def test_y_junction_completed_by_the_barcode() -> None:
    run = simulate("y-junction", "pixy2", 2, seed=0)
    assert run.completed
    assert run.method == "pixy2"
    assert run.max_offset < 0.1


def test_y_junction_lost_without_the_barcode(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(follower_module, "BARCODE_TURNS", {})
    run = simulate("y-junction", "pixy2", 2, seed=0)
    assert run.reason == "lost"  # the first turn takes the right-hand branch: the next turn angle starts at 0
    assert run.progress > 0.5  # it got past the fork


def test_straight_track() -> None:
    run = simulate("straight", "pixy2", 1, seed=1)
    assert run.completed
    assert np.isfinite(run.mean_speed)
