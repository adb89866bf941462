"""The robot's gait as data: timed servo keyframes for one step forward, left or right.

Section 2.2 of the paper, turned into a schedule::

    gait(step) --> (Keyframe(t=0 ms), Keyframe(100), ..., Keyframe(400))
    keyframes --servo_angles(t)--> the 8 servo angles at any time (linear between keyframes)
    angles --feet_on_floor--> the quadrants whose feet touch the floor

The robot has eight servos: a shoulder and an elbow in each quadrant of
Fig. 2 (the camera looks along +x; quadrant I is front-left, II rear-left,
III rear-right, IV front-right). One leg's move, as the paper describes it:
the shoulder contracts for 200 ms with the foot on the floor (the stroke
that moves the body), then the elbow lifts the leg for 100 ms while the
shoulder starts to extend, then the elbow places it for 100 ms while the
shoulder finishes extending. Diagonal legs move together (I with III, II
with IV), and one diagonal pair strokes while the other is in the air, so
two legs are always on the floor.

One step is 400 ms and starts and ends in the neutral stance (every
shoulder at 0, every foot down), so steps chain in any order::

    time (ms)          0 ---- 100 ---- 200 ---- 300 ---- 400
    pair A (I, III)    stroke 0 -> d*a         lift     place (back to 0)
    pair B (II, IV)    lift     place (to -d*a) stroke -d*a -> 0

``a`` is the stroke: 10 degrees per translation step, 15 per rotation step
(the paper's "optimum angle range"). ``d`` is the direction the foot moves
on the floor: backwards (-1) for every leg to go forward; for a left turn
the left feet push forwards (+1) and the right feet backwards (-1), and the
reverse for a right turn.

Angle conventions. A shoulder angle is degrees from the leg's neutral
direction, positive when it moves the foot towards +x (forwards). For the
front legs a backward stroke turns the leg towards the y axis, the paper's
"contracts towards the y axis"; the rear legs, mounted mirror-wise, make the
same foot motion turning the other way, so in servo terms the two shoulders
of one side receive the same command at the same instants ("the shoulders
in quadrants I and II are synchronised"). An elbow angle is 0 with the foot
on the floor and :data:`LIFT_DEG` with the leg lifted.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal

from pyxy._validate import check_real, describe
from pyxy.errors import ParameterError, ParameterTypeError

__all__ = [
    "DIAGONAL_PAIRS",
    "LEFT_LEGS",
    "LIFT_DEG",
    "QUADRANTS",
    "ROTATION_DEG",
    "SERVOS",
    "STEPS",
    "STEP_MS",
    "TRANSLATION_DEG",
    "Keyframe",
    "Step",
    "feet_on_floor",
    "gait",
    "servo_angles",
    "stroke_directions",
]

Step = Literal["forward", "left", "right"]

#: The gait steps the decision can ask for ("stop" takes no step).
STEPS: tuple[Step, ...] = ("forward", "left", "right")
#: The four legs by quadrant of Fig. 2: I front-left, II rear-left, III rear-right, IV front-right.
QUADRANTS = ("I", "II", "III", "IV")
#: Legs on the robot's left (+y) side.
LEFT_LEGS = frozenset({"I", "II"})
#: Diagonal pairs that lift together: A = (I, III) strokes first, B = (II, IV) second.
DIAGONAL_PAIRS = (("I", "III"), ("II", "IV"))
#: The eight servos, shoulder and elbow of each quadrant.
SERVOS = tuple(f"{joint}_{q}" for q in QUADRANTS for joint in ("shoulder", "elbow"))
#: Shoulder stroke per translation step (paper, section 2.2).
TRANSLATION_DEG = 10.0
#: Shoulder stroke per rotation step (paper, section 2.2).
ROTATION_DEG = 15.0
#: Elbow angle with the leg lifted (the paper gives no number; any lift works).
LIFT_DEG = 30.0
#: One step: 200 ms stroke + 100 ms lift + 100 ms place.
STEP_MS = 400
#: Keyframe spacing: the lift and the place take 100 ms each.
_TICK_MS = 100


@dataclass(frozen=True, slots=True)
class Keyframe:
    """The target angle of every servo at one time; servos move linearly between keyframes.

    Attributes
    ----------
    time_ms:
        Milliseconds from the start of the step.
    angles:
        Degrees for each of :data:`SERVOS` (read-only mapping).
    """

    time_ms: int
    angles: Mapping[str, float]

    def __post_init__(self) -> None:
        if set(self.angles) != set(SERVOS):
            raise ParameterError(f"angles must give all of {', '.join(SERVOS)}, got {sorted(self.angles)}")
        object.__setattr__(self, "angles", MappingProxyType({s: float(self.angles[s]) for s in SERVOS}))


def _check_step(step: Any) -> Step:
    if not isinstance(step, str):
        raise ParameterTypeError(f"step must be one of {', '.join(map(repr, STEPS))}, got {describe(step)}")
    if step not in STEPS:
        hint = " ('stop' takes no step)" if step == "stop" else ""
        raise ParameterError(f"step must be one of {', '.join(map(repr, STEPS))}, got {step!r}{hint}")
    return step


def stroke_directions(step: Step) -> dict[str, int]:
    """The direction each foot moves on the floor during its stroke: +1 forwards, -1 backwards."""
    step = _check_step(step)
    if step == "forward":
        return dict.fromkeys(QUADRANTS, -1)
    left_sign = 1 if step == "left" else -1
    return {q: left_sign if q in LEFT_LEGS else -left_sign for q in QUADRANTS}


def gait(step: Step) -> tuple[Keyframe, ...]:
    """The servo schedule of one step: five keyframes at 0, 100, 200, 300 and 400 ms.

    Parameters
    ----------
    step:
        ``"forward"`` (10-degree strokes) or ``"left"`` / ``"right"`` (15-degree
        strokes that turn the robot on the spot).

    Returns
    -------
    tuple of Keyframe
        Starts and ends in the neutral stance (all angles 0).

    Raises
    ------
    ParameterError, ParameterTypeError
        ``step`` is not one of the three steps.

    Examples
    --------
    >>> frames = gait("forward")
    >>> [k.time_ms for k in frames]
    [0, 100, 200, 300, 400]
    >>> [k.angles["shoulder_I"] for k in frames], [k.angles["elbow_I"] for k in frames]
    ([0.0, -5.0, -10.0, -5.0, 0.0], [0.0, 0.0, 0.0, 30.0, 0.0])
    """
    step = _check_step(step)
    stroke = TRANSLATION_DEG if step == "forward" else ROTATION_DEG
    direction = stroke_directions(step)
    pair_a, _ = DIAGONAL_PAIRS
    keyframes = []
    for tick in range(STEP_MS // _TICK_MS + 1):
        angles: dict[str, float] = {}
        for q in QUADRANTS:
            d = direction[q] * stroke
            if q in pair_a:  # stroke 0 -> d over 0..200, lift at 300, placed back at 0 by 400
                shoulder = (0.0, d / 2, d, d / 2, 0.0)[tick]
                elbow = (0.0, 0.0, 0.0, LIFT_DEG, 0.0)[tick]
            else:  # lift at 100, placed at -d by 200, stroke -d -> 0 over 200..400
                shoulder = (0.0, -d / 2, -d, -d / 2, 0.0)[tick]
                elbow = (0.0, LIFT_DEG, 0.0, 0.0, 0.0)[tick]
            angles[f"shoulder_{q}"] = shoulder
            angles[f"elbow_{q}"] = elbow
        keyframes.append(Keyframe(tick * _TICK_MS, angles))
    return tuple(keyframes)


def servo_angles(keyframes: Sequence[Keyframe], time_ms: float) -> dict[str, float]:
    """The servo angles at ``time_ms``, linear between the keyframes around it.

    Parameters
    ----------
    keyframes:
        A schedule from :func:`gait` (increasing times).
    time_ms:
        Milliseconds from the start of the step, within the schedule.

    Raises
    ------
    ParameterError
        ``time_ms`` lies outside the schedule, or ``keyframes`` is empty.
    """
    if not keyframes:
        raise ParameterError("keyframes must not be empty")
    first, last = keyframes[0].time_ms, keyframes[-1].time_ms
    time_ms = check_real(time_ms, "time_ms", minimum=first, maximum=last)
    for k0, k1 in itertools.pairwise(keyframes):
        if k0.time_ms <= time_ms <= k1.time_ms:
            span = k1.time_ms - k0.time_ms
            w = 0.0 if span == 0 else (time_ms - k0.time_ms) / span
            return {s: (1 - w) * k0.angles[s] + w * k1.angles[s] for s in SERVOS}
    return dict(keyframes[-1].angles)


def feet_on_floor(angles: Mapping[str, float]) -> tuple[str, ...]:
    """The quadrants whose foot is on the floor: elbow angle 0 (a lifted leg has a positive elbow)."""
    return tuple(q for q in QUADRANTS if abs(angles[f"elbow_{q}"]) < 1e-9)
