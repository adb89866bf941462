"""The closed-loop simulator: the robot follows a track, one frame and one gait step at a time.

Data flow of one cycle (the paper's section 4 routine)::

    pose --Camera.capture (lighting, seeded noise)--> frame        20 ms (Pixy's frame)
    frame --LineFollower(method).decide--> "left" | "forward" | "right" | "stop"
          (method "pixy2": Pixy2Follower.decide(frame, t = simulated time), the line program's
           state carried from frame to frame, turning at intersections where a barcode said)
    decision --step_motion(robot, step)--> four 100 ms body motions --> new pose   400 ms
    "stop": no step; the robot takes the next frame (the paper: it "gets new
            data until Pixy is able to recognize the tracked color")
    pose --Track.locate--> progress along the course, offset from the centre line

A run ends when the body centre crosses the finish line (``completed``),
or fails for one of three reasons, reported in :attr:`LineRun.reason`:

- ``"lost"``: the body centre is more than :data:`LOST_OFFSET` from the line;
- ``"stalled"``: the decision was "stop" for :data:`STALL_SECONDS` in a row.
  The scene does not change while the robot stands, so the paper's robot
  would wait for ever;
- ``"timeout"``: more than four times the time the course takes at
  0.03 m/s, plus 30 s (for example a robot turning left and right for ever).

Everything is a function of the arguments: the noise comes from the seed,
so the same call gives the same run.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pyxy._validate import check_int, describe
from pyxy.errors import ParameterTypeError
from pyxy.line.camera import Camera, Tape
from pyxy.line.camera import lighting as get_lighting
from pyxy.line.decision import Decision, steer, steer_limits
from pyxy.line.follower import ALL_METHODS, LineFollower, Method, Pixy2Follower, check_method
from pyxy.line.gait import STEP_MS
from pyxy.line.robot import PAPER_ROBOT, Robot, step_motion
from pyxy.line.tracks import TrackName
from pyxy.line.tracks import track as get_track

__all__ = ["LOST_OFFSET", "STALL_SECONDS", "LineRun", "simulate"]

#: A run is lost when the body centre is this far (m) from the line.
LOST_OFFSET = 0.25
#: A run has stalled after this many seconds of "stop" in a row.
STALL_SECONDS = 3.0

_CAMERAS: dict[tuple[Robot, int, int], Camera] = {}


@dataclass(frozen=True, eq=False)
class LineRun:
    """The outcome of one simulated run.

    Attributes
    ----------
    track, method, lighting, seed:
        What was simulated.
    completed:
        The body centre crossed the finish line.
    reason:
        ``"completed"``, ``"lost"``, ``"stalled"`` or ``"timeout"``.
    time:
        Simulated seconds (frames and steps).
    distance:
        Metres the body centre travelled.
    mean_speed:
        ``distance / time``, m/s.
    max_offset:
        Largest distance in metres of the body centre from the line's centre.
    progress:
        Metres of the course covered (arc length of the nearest centre-line point).
    decisions:
        How many frames led to each decision.
    trajectory:
        ``float64[N, 4]``: time (s), x, y (m) and heading (rad) of the body
        centre at the start and after every 100 ms of gait.
    frames:
        Frames captured.
    resolution:
        (width, height) of the frames.
    captured:
        The frames themselves, with ``keep_frames=True`` (else empty).
    """

    track: str
    method: str
    lighting: int
    seed: int
    completed: bool
    reason: str
    time: float
    distance: float
    mean_speed: float
    max_offset: float
    progress: float
    decisions: dict[str, int]
    trajectory: np.ndarray = field(repr=False)
    frames: int
    resolution: tuple[int, int]
    captured: tuple[np.ndarray, ...] = field(default=(), repr=False)

    def summary(self) -> dict[str, Any]:
        """The scalar fields as a plain dict (for JSON and tables)."""
        return {
            "track": self.track,
            "method": self.method,
            "lighting": self.lighting,
            "seed": self.seed,
            "completed": self.completed,
            "reason": self.reason,
            "time_s": round(self.time, 2),
            "distance_m": round(self.distance, 4),
            "mean_speed_m_s": round(self.mean_speed, 5),
            "max_offset_m": round(self.max_offset, 4),
            "progress_m": round(self.progress, 4),
            "frames": self.frames,
            "decisions": dict(self.decisions),
        }


def _camera(robot: Robot, width: int, height: int) -> Camera:
    key = (robot, width, height)
    cam = _CAMERAS.get(key)
    if cam is None:
        cam = _CAMERAS[key] = Camera(robot, width, height)
    return cam


def _check_resolution(resolution: Any) -> tuple[int, int]:
    if not (isinstance(resolution, tuple) and len(resolution) == 2):
        raise ParameterTypeError(f"resolution must be a (width, height) tuple, got {describe(resolution)}")
    return resolution[0], resolution[1]


def simulate(
    track: TrackName,
    method: Method,
    lighting: int,
    seed: int = 0,
    *,
    resolution: tuple[int, int] = (320, 200),
    robot: Robot = PAPER_ROBOT,
    keep_frames: bool = False,
) -> LineRun:
    """Run the robot along a track in closed loop and report how it went.

    Parameters
    ----------
    track:
        ``"straight"``, ``"smooth"``, ``"sharp"`` or ``"y-junction"`` (:mod:`pyxy.line.tracks`).
    method:
        ``"otsu"``, ``"rgb"`` (black tape), ``"hs"`` (red tape) or ``"pixy2"``
        (black tape; Pixy2's line program steering by its primary vector,
        turning where the barcode says, :class:`~pyxy.line.follower.Pixy2Follower`).
    lighting:
        1 (darkest) .. 3 (brightest) (:data:`~pyxy.line.camera.LIGHTINGS`).
    seed:
        Seeds the sensor noise (integer >= 0).
    resolution:
        Frame (width, height); default Pixy's 320 x 200. The steering
        limits scale with the width.
    robot:
        Geometry (default :data:`~pyxy.line.robot.PAPER_ROBOT`).
    keep_frames:
        Also return every captured frame (:attr:`LineRun.captured`), for figures.

    Returns
    -------
    LineRun

    Raises
    ------
    ParameterError, ParameterTypeError
        An argument is not one of the listed values.

    Examples
    --------
    >>> run = simulate("straight", "hs", 2, seed=0, resolution=(160, 100))
    >>> run.completed, round(run.mean_speed, 3)
    (True, 0.027)
    """
    course = get_track(track)
    method = check_method(method, ALL_METHODS)
    scenario = get_lighting(lighting)
    seed = check_int(seed, "seed", minimum=0)
    width, height = _check_resolution(resolution)
    if not isinstance(robot, Robot):
        raise ParameterTypeError(f"robot must be a pyxy.line.Robot, got {describe(robot)}")
    cam = _camera(robot, width, height)
    follower = LineFollower(method) if method != "pixy2" else None
    pixy2 = Pixy2Follower() if method == "pixy2" else None
    left, right = steer_limits(width)
    tape: Tape = "red" if method == "hs" else "black"
    capture_s = robot.capture_ms / 1000.0
    time_limit = 4.0 * course.length / 0.03 + 30.0
    stall_frames = max(1, math.ceil(STALL_SECONDS / max(capture_s, 1e-3)))

    x, y, heading = course.start
    now = distance = progress = max_offset = 0.0
    trajectory = [(0.0, x, y, heading)]
    decisions: Counter[Decision] = Counter()
    kept: list[np.ndarray] = []
    frames = 0
    stopped = 0
    reason = "timeout"
    while now <= time_limit:
        frame = cam.capture(course, (x, y, heading), scenario, tape, seed=int(seed), frame_index=frames)
        frames += 1
        now += capture_s
        if keep_frames:
            kept.append(frame)
        if pixy2 is not None:
            decision = pixy2.decide(frame, t=now)
        else:
            assert follower is not None
            decision = steer(follower.line_x(frame), left, right)
        decisions[decision] += 1
        if decision == "stop":
            stopped += 1
            if stopped >= stall_frames:
                reason = "stalled"
                break
            continue
        stopped = 0
        lost = False
        for m in step_motion(robot, decision):
            c, s = math.cos(heading), math.sin(heading)
            dx, dy = c * m.dx - s * m.dy, s * m.dx + c * m.dy
            x, y, heading = x + dx, y + dy, heading + m.dheading
            distance += math.hypot(dx, dy)
            trajectory.append((now + m.time_ms / 1000.0, x, y, heading))
            progress, offset = course.locate(x, y, progress)
            max_offset = max(max_offset, offset)
            lost = lost or offset > LOST_OFFSET
        now += STEP_MS / 1000.0
        if lost:
            reason = "lost"
            break
        if progress >= course.length:
            reason = "completed"
            break
    run = LineRun(
        track=course.name,
        method=method,
        lighting=scenario.scenario,
        seed=int(seed),
        completed=reason == "completed",
        reason=reason,
        time=now,
        distance=distance,
        mean_speed=distance / now if now > 0 else 0.0,
        max_offset=max_offset,
        progress=max(0.0, progress),
        decisions={d: decisions.get(d, 0) for d in ("left", "forward", "right", "stop")},
        trajectory=np.array(trajectory, np.float64),
        frames=frames,
        resolution=(width, height),
        captured=tuple(kept),
    )
    return run
