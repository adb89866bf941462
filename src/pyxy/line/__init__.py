"""The paper's four-legged line follower: vision, decision, gait, a closed-loop simulator and a report.

The paper (Asfora, "Embedded computer vision system applied to a four-legged
line follower robot") follows a 25 mm line three ways and decides from where
the line centre lies. This package is that system, and a simulated robot to
run it on::

    camera frame
      --vision:   otsu_mask (Otsu's threshold on grey) | rgb_rule | Pixy HS pipeline (RED_LINE)
      --decision: line_center (row at 1/6 of the height) | largest block's x
                  --> steer: "left" | "forward" | "right" | "stop"
      --gait:     gait(step): eight servos' keyframes --> body motion (robot.step_motion)
      --> new pose --> camera.Camera renders the next frame (simulate runs the loop)

    pyxy.line.report.write_report(folder) --> report.md + PNG figures (the paper's
        Figs. 3-5 and Table 1, trajectories, robustness over seeds, per-frame cost);
        the same as ``pyxy line-demo --out DIR``.

Modules: :mod:`~pyxy.line.vision`, :mod:`~pyxy.line.decision`,
:mod:`~pyxy.line.gait`, :mod:`~pyxy.line.robot`, :mod:`~pyxy.line.tracks`,
:mod:`~pyxy.line.camera`, :mod:`~pyxy.line.follower`,
:mod:`~pyxy.line.simulator`, :mod:`~pyxy.line.report` (with :mod:`~pyxy.line.figures`;
imported on demand, it is not needed to follow a line).

:mod:`~pyxy.line.pixy2` is the other way to follow a line: Pixy2's own line
program, exact to its firmware (:class:`LineTracker`: vectors, intersections,
barcodes, the primary vector and turns, the 0x31 reply bytes).
"""

from pyxy.line.camera import LIGHTINGS, Camera, Lighting, lighting
from pyxy.line.decision import DECISIONS, PAPER_LIMITS, Decision, line_center, steer, steer_limits
from pyxy.line.follower import ALL_METHODS, BARCODE_TURNS, METHODS, LineFollower, Method, Pixy2Follower
from pyxy.line.gait import (
    QUADRANTS,
    ROTATION_DEG,
    SERVOS,
    STEP_MS,
    STEPS,
    TRANSLATION_DEG,
    Keyframe,
    feet_on_floor,
    gait,
    servo_angles,
)
from pyxy.line.pixy2 import LineFeatures, LineParams, LineTracker
from pyxy.line.robot import PAPER_ROBOT, SPLAYED_ROBOT, Robot, step_motion
from pyxy.line.simulator import LineRun, simulate
from pyxy.line.tracks import ALL_TRACKS, LINE_WIDTH, TRACKS, Y_BARCODE, Track, track
from pyxy.line.vision import RED_LINE, otsu_mask, otsu_threshold, red_line_pipeline, rgb_rule, to_gray

__all__ = [
    "ALL_METHODS",
    "ALL_TRACKS",
    "BARCODE_TURNS",
    "DECISIONS",
    "LIGHTINGS",
    "LINE_WIDTH",
    "METHODS",
    "PAPER_LIMITS",
    "PAPER_ROBOT",
    "QUADRANTS",
    "RED_LINE",
    "ROTATION_DEG",
    "SERVOS",
    "SPLAYED_ROBOT",
    "STEPS",
    "STEP_MS",
    "TRACKS",
    "TRANSLATION_DEG",
    "Y_BARCODE",
    "Camera",
    "Decision",
    "Keyframe",
    "Lighting",
    "LineFeatures",
    "LineFollower",
    "LineParams",
    "LineRun",
    "LineTracker",
    "Method",
    "Pixy2Follower",
    "Robot",
    "Track",
    "feet_on_floor",
    "gait",
    "lighting",
    "line_center",
    "otsu_mask",
    "otsu_threshold",
    "red_line_pipeline",
    "rgb_rule",
    "servo_angles",
    "simulate",
    "steer",
    "steer_limits",
    "step_motion",
    "to_gray",
    "track",
]
