"""The simulated robot: body and leg geometry, the camera's mounting, and how a gait step moves the body.

Data flow::

    Robot (geometry) + gait(step) keyframes
        --feet on the floor through each 100 ms interval, their positions
          before and after--> rigid fit (feet do not slip)
        --> body motion of the interval (dx, dy, dheading in the body frame)
    step_motion(step) = the four intervals of one step, composed by the simulator

A foot on the floor stays put in the world, so when its shoulder turns, the
body moves instead. Over each interval the body's motion is the rigid
transform that best keeps the stance feet where they were (least squares,
2-D Kabsch). When the stroke changes the distance between the two stance
feet, no rigid motion keeps both in place and they slip by the residual:
at most 0.26 mm per 100 ms in a forward step, but 3.3 mm (left) and 3.9 mm
(right) in a rotation step, whose strokes move the diagonal feet in opposite
directions. Real legs slip like that too; the fit shares the slip evenly.

Why this geometry (:data:`PAPER_ROBOT`). The paper gives the robot's speed,
0.03 m/s, and its stroke angles (10 degrees to translate, 15 to rotate), not
its dimensions. Legs pointing sideways, 35 mm from shoulder axis to foot, on
a body whose shoulders are 200 x 100 mm apart make one 400 ms forward step
12.2 mm long: 0.030 m/s while walking, 0.029 m/s with the 20 ms Pixy frame
before each step. The same legs turn the body about 5-6 degrees per rotation
step. That matters: Eq. (4)'s forward band is 40 of 320 pixels, about 11
degrees of Pixy's 75-degree view, and a robot that turns by more than the
band per step jumps across it and oscillates left-right for ever. With the
legs splayed at 45 degrees instead (:data:`SPLAYED_ROBOT`, same speed) a
rotation step turns 11.7 degrees and the paper's controller does exactly
that; the report shows it. The paper's remark that larger rotation ranges
make "the robot deviate too much from the path" is this effect.

The camera sits on the body's centre line, :attr:`Robot.camera_x` ahead of
the centre, :attr:`Robot.camera_height` above the floor, pitched down by
:attr:`Robot.camera_tilt_deg`, with Pixy's field of view (75 x 47 degrees).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from pyxy._validate import check_real
from pyxy.errors import ParameterError
from pyxy.line.gait import QUADRANTS, STEP_MS, Step, feet_on_floor, gait

__all__ = ["PAPER_ROBOT", "PIXY_FOV_DEG", "SPLAYED_ROBOT", "Motion", "Robot", "rigid_fit", "step_motion"]

#: Pixy's lens: horizontal and vertical field of view in degrees.
PIXY_FOV_DEG = (75.0, 47.0)


@dataclass(frozen=True, slots=True)
class Motion:
    """A body motion over one gait interval, in the body frame at its start.

    Attributes
    ----------
    time_ms:
        End of the interval, from the start of the step.
    dx, dy:
        Displacement in metres (x forwards, y to the left).
    dheading:
        Turn in radians, positive to the left (counter-clockwise seen from above).
    """

    time_ms: int
    dx: float
    dy: float
    dheading: float


@dataclass(frozen=True, slots=True)
class Robot:
    """Geometry of the four-legged robot and its camera (metres and degrees).

    Attributes
    ----------
    shoulder_x, shoulder_y:
        Shoulder axes at (+-shoulder_x, +-shoulder_y) from the body centre.
    leg_reach:
        Horizontal distance from a shoulder axis to its foot.
    leg_angle_deg:
        Neutral direction of the front-left leg from +x (90: straight out
        sideways); the others are its mirror images.
    camera_x, camera_height, camera_tilt_deg:
        The camera's position ahead of the body centre, its height and its
        downward pitch.
    fov_deg:
        Horizontal and vertical field of view.
    capture_ms:
        Time to take one frame before a step (Pixy: 20 ms at 50 Hz).
    """

    shoulder_x: float = 0.10
    shoulder_y: float = 0.05
    leg_reach: float = 0.035
    leg_angle_deg: float = 90.0
    camera_x: float = 0.05
    camera_height: float = 0.12
    camera_tilt_deg: float = 40.0
    fov_deg: tuple[float, float] = PIXY_FOV_DEG
    capture_ms: float = 20.0

    def __post_init__(self) -> None:
        for name in ("shoulder_x", "shoulder_y", "leg_reach", "camera_height"):
            check_real(getattr(self, name), f"{name} (metres)", positive=True)
        h, v = self.fov_deg
        if not (0 < h < 180 and 0 < v < 180):
            raise ParameterError(f"fov_deg must be two angles in (0, 180), got {self.fov_deg!r}")
        check_real(self.capture_ms, "capture_ms", minimum=0)

    def foot_positions(self, angles: dict[str, float] | None = None) -> dict[str, tuple[float, float]]:
        """Each foot's (x, y) in the body frame for shoulder ``angles`` (neutral stance if ``None``)."""
        out = {}
        for q in QUADRANTS:
            front = q in ("I", "IV")
            left = q in ("I", "II")
            sx = self.shoulder_x if front else -self.shoulder_x
            sy = self.shoulder_y if left else -self.shoulder_y
            base = self.leg_angle_deg if front else 180.0 - self.leg_angle_deg
            if not left:
                base = -base
            # A positive shoulder angle moves the foot forwards on either side.
            sign = -1.0 if left else 1.0
            theta = 0.0 if angles is None else angles[f"shoulder_{q}"]
            phi = math.radians(base + sign * theta)
            out[q] = (sx + self.leg_reach * math.cos(phi), sy + self.leg_reach * math.sin(phi))
        return out

    def forward_speed(self) -> float:
        """Speed in m/s of repeated forward steps, including the frame taken before each one."""
        dx = _compose(step_motion(self, "forward"))[0]
        return dx / ((STEP_MS + self.capture_ms) / 1000.0)

    def turn_per_step(self, step: Step) -> float:
        """Degrees the body turns in one ``"left"`` (positive) or ``"right"`` (negative) step."""
        return math.degrees(_compose(step_motion(self, step))[2])


def rigid_fit(source: np.ndarray, target: np.ndarray) -> tuple[float, float, float]:
    """The rotation and translation that best map 2-D points ``source`` onto ``target``.

    Returns ``(tx, ty, angle)`` with ``target ~ R(angle) @ source + (tx, ty)``
    in the least-squares sense (Kabsch in 2-D).
    """
    p = np.asarray(source, np.float64)
    q = np.asarray(target, np.float64)
    pc, qc = p.mean(axis=0), q.mean(axis=0)
    h = (p - pc).T @ (q - qc)
    angle = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = math.cos(angle), math.sin(angle)
    tx = qc[0] - (c * pc[0] - s * pc[1])
    ty = qc[1] - (s * pc[0] + c * pc[1])
    return tx, ty, angle


_MOTION_CACHE: dict[tuple[Robot, str], tuple[Motion, ...]] = {}


def step_motion(robot: Robot, step: Step) -> tuple[Motion, ...]:
    """The body's motion over each keyframe interval of ``gait(step)``.

    Over an interval the stance feet are those on the floor at both of its
    keyframes; the body moves so that they keep their place on the floor.
    """
    key = (robot, step)
    cached = _MOTION_CACHE.get(key)
    if cached is not None:
        return cached
    frames = gait(step)
    motions = []
    for k0, k1 in itertools.pairwise(frames):
        stance = sorted(set(feet_on_floor(k0.angles)) & set(feet_on_floor(k1.angles)))
        if len(stance) < 2:
            raise ParameterError(f"gait {step!r} has fewer than two feet on the floor in {k0.time_ms}..{k1.time_ms} ms")
        before = robot.foot_positions(dict(k0.angles))
        after = robot.foot_positions(dict(k1.angles))
        # The new body frame maps the feet's new body positions onto their old ones.
        tx, ty, angle = rigid_fit(np.array([after[q] for q in stance]), np.array([before[q] for q in stance]))
        motions.append(Motion(k1.time_ms, tx, ty, angle))
    result = tuple(motions)
    _MOTION_CACHE[key] = result
    return result


def _compose(motions: tuple[Motion, ...]) -> tuple[float, float, float]:
    x = y = heading = 0.0
    for m in motions:
        c, s = math.cos(heading), math.sin(heading)
        x += c * m.dx - s * m.dy
        y += s * m.dx + c * m.dy
        heading += m.dheading
    return x, y, heading


#: The geometry the simulator uses (see the module docstring for why).
PAPER_ROBOT = Robot()
#: The same speed with legs splayed at 45 degrees: rotation steps twice as large.
SPLAYED_ROBOT = Robot(shoulder_x=0.06, shoulder_y=0.05, leg_reach=0.05, leg_angle_deg=45.0)
