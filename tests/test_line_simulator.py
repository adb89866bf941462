"""Tests of the closed-loop simulator: tracks, the rendered camera, lighting, and whole runs.

Runs use 160 x 100 frames (half Pixy's size) to stay fast; the steering
limits scale with the width. One known failure at Pixy's full 320 x 200 is
tested as such, with its cause: see ``test_rgb_rule_loses_the_smooth_curve_in_the_dark``
(seed 0; the report's sweep finds it in 2 of 5 seeds, a case on a knife edge).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import pyxy
from pyxy.line import LIGHTINGS, METHODS, TRACKS, Camera, LineFollower, simulate, track
from pyxy.line.camera import lighting
from pyxy.line.robot import PAPER_ROBOT, SPLAYED_ROBOT
from pyxy.line.simulator import LOST_OFFSET, STALL_SECONDS
from pyxy.line.vision import rgb_rule

SMALL = (160, 100)


@pytest.fixture(scope="module")
def camera() -> Camera:
    return Camera(PAPER_ROBOT, *SMALL)


# --------------------------------------------------------------------------- tracks


def test_tracks_have_the_papers_shapes() -> None:
    lengths = {"straight": 1.5, "smooth": 0.4 + 0.5 * math.pi / 2 + 0.6, "sharp": 1.2}
    for name in TRACKS:
        course = track(name)
        assert course.length == pytest.approx(lengths[name])
        assert course.start == (0.0, 0.0, 0.0)
        s = course.centre[:, 2]
        assert np.all(np.diff(s) > 0)
        steps = np.hypot(*np.diff(course.centre[:, :2], axis=0).T)
        assert steps.max() < 0.0011  # a centre-line point every millimetre
        assert course.locate(0.2, 0.0, 0.0) == pytest.approx((0.2, 0.0), abs=1e-3)
        assert course.offset(0.2, 0.05) == pytest.approx(0.05, abs=1e-3)
    assert track("smooth").finish[:2] == pytest.approx((0.9, 1.1), abs=2e-3)  # 90 degrees left
    assert track("sharp").finish[:2] == pytest.approx((0.6, -0.6), abs=2e-3)  # 90 degrees right
    with pytest.raises(pyxy.ParameterError, match="track must be one of"):
        track("oval")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- camera and lighting


def test_camera_sees_the_tape_ahead_centred(camera: Camera) -> None:
    cover = np.empty(SMALL[::-1], np.float32)
    frame = camera.capture(track("straight"), (0.0, 0.0, 0.0), LIGHTINGS[2], "black", coverage=cover)
    assert frame.shape == (100, 160, 3)
    for row in (0, 16, 50, 99):
        cols = np.nonzero(cover[row] > 0.5)[0]
        assert abs((cols.min() + cols.max()) / 2 - 79.5) <= 1  # the tape runs straight ahead
        # 25 mm of tape over the pixel footprint at this row
        across = abs(camera.floor_y[row, 81] - camera.floor_y[row, 80])
        assert cover[row].sum() == pytest.approx(0.025 / across, rel=0.05)
    # Nearer rows see nearer floor.
    assert camera.row_distance(0) > camera.row_distance(16) > camera.row_distance(99) > PAPER_ROBOT.camera_x


def test_turning_the_robot_moves_the_line_across_the_view(camera: Camera) -> None:
    follower = LineFollower("rgb")
    x0 = follower.line_x(camera.capture(track("straight"), (0.0, 0.0, 0.0), LIGHTINGS[2]))
    x_left = follower.line_x(camera.capture(track("straight"), (0.0, 0.0, math.radians(5)), LIGHTINGS[2]))
    x_right = follower.line_x(camera.capture(track("straight"), (0.0, 0.0, math.radians(-5)), LIGHTINGS[2]))
    assert x0 is not None
    assert x_left is not None
    assert x_right is not None
    assert x_right < x0 < x_left  # turned left, the line appears to the right


def test_lighting_scenarios_go_from_darkest_to_brightest(camera: Camera) -> None:
    cover = np.empty(SMALL[::-1], np.float32)
    means = []
    for n in (1, 2, 3):
        frame = camera.capture(track("straight"), (0.3, 0.0, 0.0), LIGHTINGS[n], "black", coverage=cover)
        means.append(frame[cover == 0].mean())
    assert means[0] < means[1] < means[2]
    assert lighting(1).lamp == (0.0, 0.0, 0.0)  # no lamp, no glint, in the dark
    with pytest.raises(pyxy.ParameterError, match=r"lighting \(1 darkest, 3 brightest\) must be in 1\.\.3, got 4"):
        lighting(4)
    with pytest.raises(pyxy.ParameterTypeError):
        lighting("2")  # type: ignore[arg-type]


def test_noise_comes_from_the_seed_and_the_frame_index(camera: Camera) -> None:
    args = (track("straight"), (0.3, 0.0, 0.0), LIGHTINGS[1], "black")
    a = camera.capture(*args, seed=4, frame_index=7)
    assert np.array_equal(a, camera.capture(*args, seed=4, frame_index=7))
    b = camera.capture(*args, seed=5, frame_index=7)
    c = camera.capture(*args, seed=4, frame_index=8)
    assert not np.array_equal(a, b)
    assert not np.array_equal(a, c)
    noise = a.astype(int) - b.astype(int)
    assert 3 < noise[40:60, 10:40].std() < 12  # read and shot noise of a few DN, in both frames


def test_the_lamp_makes_the_glossy_tape_glint() -> None:
    camera = Camera(PAPER_ROBOT, 320, 200)
    cover = np.empty((200, 320), np.float32)
    near_lamp = (1.3, 0.0, 0.0)
    dark = camera.capture(track("straight"), near_lamp, LIGHTINGS[1], coverage=cover)
    lit = camera.capture(track("straight"), near_lamp, LIGHTINGS[3])
    tape = cover >= 0.999
    assert dark[tape].astype(int).sum(axis=1).max() < 100
    assert lit[tape].astype(int).sum(axis=1).max() > 250  # bright enough to fool R+G+B < 250


def test_camera_rejects_bad_arguments(camera: Camera) -> None:
    with pytest.raises(pyxy.ParameterError, match="width"):
        Camera(PAPER_ROBOT, 4, 100)
    with pytest.raises(pyxy.ParameterTypeError, match="height"):
        Camera(PAPER_ROBOT, 160, 100.0)  # type: ignore[arg-type]
    with pytest.raises(pyxy.ParameterError, match="tape"):
        camera.capture(track("straight"), (0, 0, 0), LIGHTINGS[1], "blue")  # type: ignore[arg-type]
    with pytest.raises(pyxy.ParameterError, match="seed"):
        camera.capture(track("straight"), (0, 0, 0), LIGHTINGS[1], seed=-1)


# --------------------------------------------------------------------------- closed loop


@pytest.mark.parametrize("scenario", [1, 2, 3])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", TRACKS)
def test_every_method_completes_every_track_under_every_lighting(name: str, method: str, scenario: int) -> None:
    run = simulate(name, method, scenario, seed=0, resolution=SMALL)  # type: ignore[arg-type]
    assert run.completed, run.summary()
    assert run.reason == "completed"
    assert run.progress >= track(name).length  # type: ignore[arg-type]
    assert 0.02 < run.mean_speed < 0.031  # the paper: 0.03 m/s on average
    assert run.max_offset < (0.2 if name == "sharp" else 0.1)
    assert run.mean_speed == pytest.approx(run.distance / run.time)
    assert run.decisions["stop"] == 0
    # The trajectory starts on the start line and ends past the finish.
    t, x, y, heading = run.trajectory.T
    assert (t[0], x[0], y[0], heading[0]) == (0.0, 0.0, 0.0, 0.0)
    assert np.all(np.diff(t) > 0)
    assert t[-1] == pytest.approx(run.time, abs=0.11)
    # Time is a frame (20 ms) per decision plus 400 ms per step taken.
    steps = run.decisions["left"] + run.decisions["forward"] + run.decisions["right"]
    assert run.time == pytest.approx(0.02 * run.frames + 0.4 * steps)


def test_a_run_is_a_function_of_its_arguments() -> None:
    a = simulate("smooth", "hs", 1, seed=3, resolution=SMALL)
    b = simulate("smooth", "hs", 1, seed=3, resolution=SMALL)
    assert np.array_equal(a.trajectory, b.trajectory)
    assert a.summary() == b.summary()


def test_the_robot_moves_by_the_steps_it_decides() -> None:
    run = simulate("sharp", "otsu", 2, resolution=SMALL, keep_frames=True)
    assert len(run.captured) == run.frames
    follower = LineFollower("otsu")
    steps = [d for d in (follower.decide(frame) for frame in run.captured) if d != "stop"]
    assert {d: steps.count(d) for d in ("left", "forward", "right")} == {
        d: run.decisions[d] for d in ("left", "forward", "right")
    }
    assert len(run.trajectory) == 1 + 4 * len(steps)  # four 100 ms poses per step
    for k, decision in enumerate(steps):
        before, after = run.trajectory[4 * k], run.trajectory[4 * k + 4]
        turn = math.degrees(math.remainder(after[3] - before[3], 2 * math.pi))
        advance = math.dist(before[1:3], after[1:3])
        if decision == "forward":
            assert abs(turn) < 1
            assert advance == pytest.approx(0.0122, abs=3e-4)
        else:
            assert turn == pytest.approx(PAPER_ROBOT.turn_per_step(decision), abs=1e-6)
            assert advance < 0.003
    assert run.decisions["right"] > 10  # the sharp corner turns right


def test_rgb_rule_loses_the_smooth_curve_in_the_dark() -> None:
    # A documented limitation, not a test to tune away: at 320 x 200 in the darkest scenario, the
    # lens's fall-off takes the white paper at the scan row's ends under R+G+B = 250, the rule calls it
    # black, and those pixels drag the line centre to the middle of the image.
    run = simulate("smooth", "rgb", 1, seed=0)
    assert not run.completed
    assert run.reason == "lost"
    assert run.max_offset > LOST_OFFSET
    camera = Camera(PAPER_ROBOT, 320, 200)
    cover = np.empty((200, 320), np.float32)
    frame = camera.capture(track("smooth"), (0.5, 0.03, 0.3), LIGHTINGS[1], coverage=cover)
    row = 200 // 6
    floor = cover[row] == 0
    black = rgb_rule(frame)[row]
    assert black[floor][:10].mean() > 0.5 or black[floor][-10:].mean() > 0.5  # the ends of the row
    assert black[floor][100:200].mean() == 0  # but not the middle
    assert simulate("smooth", "otsu", 1, seed=0).completed  # Otsu adapts its threshold
    assert simulate("smooth", "rgb", 2, seed=0).completed  # brighter light: the rule works


def test_a_robot_that_turns_more_than_the_forward_band_oscillates() -> None:
    # Legs splayed at 45 degrees: the same speed, but 11.7 degrees per rotation step.
    run = simulate("smooth", "hs", 2, resolution=SMALL, robot=SPLAYED_ROBOT)
    assert not run.completed
    assert run.reason == "timeout"
    assert run.decisions["left"] + run.decisions["right"] > 4 * run.decisions["forward"]


def test_a_robot_that_sees_no_line_stops_and_stalls() -> None:
    # Camera pitched 30 degrees up: it sees only the wall, never the floor. The HS robot finds no red block, stops,
    # takes frame after frame, and since nothing changes while it stands, the run ends stalled after 3 s.
    blind = dataclasses.replace(PAPER_ROBOT, camera_tilt_deg=-30.0)
    run = simulate("straight", "hs", 2, resolution=SMALL, robot=blind)
    assert run.reason == "stalled"
    assert not run.completed
    assert run.distance == 0.0
    assert run.decisions == {"left": 0, "forward": 0, "right": 0, "stop": run.frames}
    assert run.time == pytest.approx(STALL_SECONDS)
    # Otsu always splits a frame in two, so it never says "stop": it drives on blind and leaves the line.
    run = simulate("straight", "otsu", 2, resolution=SMALL, robot=blind)
    assert run.reason == "lost"
    assert run.decisions["stop"] == 0


def test_simulate_rejects_bad_arguments() -> None:
    with pytest.raises(pyxy.ParameterError, match="track"):
        simulate("loop", "hs", 1)  # type: ignore[arg-type]
    with pytest.raises(pyxy.ParameterError, match="method"):
        simulate("straight", "sobel", 1)  # type: ignore[arg-type]
    with pytest.raises(pyxy.ParameterError, match="lighting"):
        simulate("straight", "hs", 0)
    with pytest.raises(pyxy.ParameterError, match="seed"):
        simulate("straight", "hs", 1, seed=-2)
    with pytest.raises(pyxy.ParameterTypeError, match="resolution"):
        simulate("straight", "hs", 1, resolution=160)  # type: ignore[arg-type]
    with pytest.raises(pyxy.ParameterTypeError, match="robot"):
        simulate("straight", "hs", 1, robot="paper")  # type: ignore[arg-type]
