"""ID switches, fragmentation and time per frame of pyxy.Tracker on synthetic videos.

Run ``python benchmarks/bench_tracker.py`` (a few seconds); ``--help`` lists
the options. ``tests/test_tracker.py`` imports this file for its scenarios
and its MOT counter, so the figures in the table are the ones the tests check.

Data flow::

    seed --rng--> objects: box size, signature, start, velocity
         --simulate--> float centres per frame, bouncing off a region
                       (the frame itself, or a larger one so objects leave
                       the view and come back)
    per frame: truth = each object's box clipped to the frame, where >= 20 px show
      "blocks" scenarios: truth + centre noise (sigma 0.7 px) + size noise (+-1 px)
          -> same-signature boxes that overlap merge into one union block
             (as the camera reports two touching blobs)
          -> optional dropouts (missed detections in bursts) and clutter
          -> Tracker.update(blocks)
      "frames" scenarios: discs drawn with cv2.circle on a dark frame (later
          discs occlude earlier ones) -> Pipeline.process -> Tracker.update
    truth + tracked blocks -> MotCounter (CLEAR-MOT matching) -> table

Metrics (Bernardin and Stiefelhagen's CLEAR-MOT matching, Li et al.'s
fragmentation). Each frame, a truth object keeps the tracked block it was
matched to last time if that block's index is present and still covers the
object; the rest are matched by an optimal assignment on centre distance
among the pairs that cover each other. A block covers an object when the
object's centre lies inside the block's box (grown by 2 px), or the block's
centre lies within half the object's larger side + 2 px of the object's
centre: so a block of two merged objects covers both, and stays with the
object whose index it carries.

- ``ID sw``: a truth object matched to a different index than the last time
  it was matched (the tracker swapped or renewed its id);
- ``renewed``: those of the ID switches that came after the object went
  unmatched for more than ``lost_after`` frames (out of view, or hidden), when
  the tracker has forgotten it by design and a new index is expected; the
  other ID switches are the tracker's mistakes;
- ``frag``: a truth object's matched run interrupted by a frame where it is
  in view but unmatched, then resumed (merges, occlusions and dropouts cause
  these, whatever the tracker does);
- ``ids/obj``: distinct indices per truth object (1.00 is perfect);
- ``matched``: share of truth boxes in view that were matched to a block.

Time per frame is the median of ``Tracker.update`` over the video
(perf_counter_ns), and for the rendered scenarios of ``Pipeline.process``
beside it. Timings depend on the machine; the counts do not (everything is
seeded).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field

import cv2
import numpy as np

import pyxy
from pyxy.tracker import DEFAULT_LOST_AFTER, Tracker, linear_sum_assignment

#: Truth box: centre x, centre y, width, height (floats, already clipped to the frame).
Box = tuple[float, float, float, float]

RED = pyxy.Signature(hue=(240, 10), saturation=(120, 255), label="red")
BLUE = pyxy.Signature(hue=(160, 180), saturation=(100, 255), label="blue")
GREEN = pyxy.Signature(hue=(60, 100), saturation=(100, 255), label="green")
RENDER_SIGNATURES = pyxy.SignatureSet({1: RED, 2: BLUE, 3: GREEN})
#: RGB colours the render signatures accept.
RENDER_COLOURS = {1: (220, 30, 30), 2: (30, 60, 230), 3: (30, 200, 40)}

#: Smallest visible part of a box that the camera reports (Pipeline's min_area).
MIN_VISIBLE_AREA = 20


@dataclass
class Scenario:
    """A synthetic video with known ground truth.

    ``truth[t]`` maps object number to its visible box in frame ``t``.
    Exactly one of ``blocks`` (per frame, for ``Tracker.update``) and
    ``render`` (frame number -> RGB frame, for a Pipeline) is set.
    """

    name: str
    description: str
    frame_size: tuple[int, int]
    truth: list[dict[int, Box]]
    signatures: dict[int, int]
    blocks: list[list[pyxy.Block]] | None = None
    render: Callable[[int], np.ndarray] | None = None

    @property
    def frames(self) -> int:
        """Number of frames in the video."""
        return len(self.truth)


def simulate(
    rng: np.random.Generator,
    frames: int,
    sizes: np.ndarray,
    region: tuple[float, float, float, float],
    speed: tuple[float, float],
) -> np.ndarray:
    """Centres ``float[frames, n, 2]`` of boxes bouncing inside ``region`` = (left, top, right, bottom)."""
    n = len(sizes)
    left, top, right, bottom = region
    low = np.array([left, top]) + sizes / 2
    high = np.array([right, bottom]) - sizes / 2
    position = low + rng.random((n, 2)) * (high - low)
    angle = rng.uniform(0, 2 * np.pi, n)
    magnitude = rng.uniform(*speed, n)
    velocity = np.stack([np.cos(angle), np.sin(angle)], axis=1) * magnitude[:, None]
    out = np.empty((frames, n, 2))
    for t in range(frames):
        out[t] = position
        position = position + velocity
        for bound, sign in ((low, -1), (high, 1)):
            over = sign * (position - bound) > 0
            position = np.where(over, 2 * bound - position, position)
            velocity = np.where(over, -velocity, velocity)
    return out


def clip_box(x: float, y: float, w: float, h: float, frame_size: tuple[int, int]) -> Box | None:
    """The part of a box inside the frame, or None if fewer than MIN_VISIBLE_AREA pixels show."""
    fw, fh = frame_size
    left, right = max(0.0, x - w / 2), min(float(fw), x + w / 2)
    top, bottom = max(0.0, y - h / 2), min(float(fh), y + h / 2)
    if (right - left) * (bottom - top) < MIN_VISIBLE_AREA or right - left < 2 or bottom - top < 2:
        return None
    return ((left + right) / 2, (top + bottom) / 2, right - left, bottom - top)


def truth_boxes(centres: np.ndarray, sizes: np.ndarray, frame_size: tuple[int, int]) -> list[dict[int, Box]]:
    """Visible truth boxes per frame."""
    truth = []
    for frame in centres:
        boxes = {}
        for k, ((x, y), (w, h)) in enumerate(zip(frame, sizes, strict=True)):
            box = clip_box(float(x), float(y), float(w), float(h), frame_size)
            if box is not None:
                boxes[k] = box
        truth.append(boxes)
    return truth


def merge_overlapping(boxes: list[tuple[int, int, int, int, int]]) -> list[tuple[int, int, int, int, int]]:
    """Same-signature (signature, left, top, right, bottom) boxes that overlap or touch become their union."""
    boxes = list(boxes)
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                if a[0] == b[0] and a[1] <= b[3] + 1 and b[1] <= a[3] + 1 and a[2] <= b[4] + 1 and b[2] <= a[4] + 1:
                    boxes[i] = (a[0], min(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3]), max(a[4], b[4]))
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    return boxes


def detect(
    rng: np.random.Generator,
    truth: dict[int, Box],
    signatures: dict[int, int],
    frame_size: tuple[int, int],
    *,
    noise: float = 0.7,
    missing: set[int] = frozenset(),  # type: ignore[assignment]
    clutter: int = 0,
) -> list[pyxy.Block]:
    """What a camera would report for one frame of truth: noisy, merged Pixy blocks."""
    fw, fh = frame_size
    boxes = []
    for k, (x, y, w, h) in truth.items():
        if k in missing:
            continue
        x, y = x + rng.normal(0, noise), y + rng.normal(0, noise)
        w, h = max(2.0, w + rng.integers(-1, 2)), max(2.0, h + rng.integers(-1, 2))
        left, top = max(0, round(x - w / 2)), max(0, round(y - h / 2))
        right, bottom = min(fw - 1, round(x + w / 2) - 1), min(fh - 1, round(y + h / 2) - 1)
        if right > left and bottom > top:
            boxes.append((signatures[k], left, top, right, bottom))
    for _ in range(clutter):
        sig = int(rng.choice(sorted(set(signatures.values()))))
        w, h = (int(v) for v in rng.integers(4, 9, 2))
        left, top = int(rng.integers(0, fw - w)), int(rng.integers(0, fh - h))
        boxes.append((sig, left, top, left + w - 1, top + h - 1))
    blocks = []
    for sig, left, top, right, bottom in merge_overlapping(boxes):
        w, h = right - left + 1, bottom - top + 1
        blocks.append(pyxy.Block(signature=sig, x=left + w // 2, y=top + h // 2, width=w, height=h, area=w * h))
    blocks.sort(key=lambda b: (-(b.width * b.height), b.signature, b.top, b.left))  # Pipeline order
    return blocks


def dropouts(rng: np.random.Generator, frames: int, n: int, rate: float, longest: int) -> list[set[int]]:
    """Per frame, the objects the detector misses: bursts of 1..longest frames, about ``rate`` of all frames."""
    missing: list[set[int]] = [set() for _ in range(frames)]
    for k in range(n):
        t = 0
        while t < frames:
            if rng.random() < rate / ((1 + longest) / 2):
                burst = int(rng.integers(1, longest + 1))
                for u in range(t, min(frames, t + burst)):
                    missing[u].add(k)
                t += burst
            t += 1
    return missing


def blocks_scenario(
    name: str,
    description: str,
    *,
    seed: int,
    frames: int,
    signatures: Sequence[int],
    speed: tuple[float, float] = (1.0, 4.0),
    margin: float = 0.0,
    dropout_rate: float = 0.0,
    longest_dropout: int = 4,
    clutter_rate: float = 0.0,
    frame_size: tuple[int, int] = (316, 208),
) -> Scenario:
    """A scenario whose detections are truth plus noise, merges, dropouts and clutter."""
    rng = np.random.default_rng(seed)
    n = len(signatures)
    sizes = rng.integers(10, 25, (n, 2)).astype(np.float64)
    fw, fh = frame_size
    region = (-margin, 0.0, fw + margin, float(fh)) if margin else (0.0, 0.0, float(fw), float(fh))
    centres = simulate(rng, frames, sizes, region, speed)
    truth = truth_boxes(centres, sizes, frame_size)
    sig_of = {k: int(s) for k, s in enumerate(signatures)}
    missing = dropouts(rng, frames, n, dropout_rate, longest_dropout) if dropout_rate else [set()] * frames
    blocks = [
        detect(rng, boxes, sig_of, frame_size, missing=gone, clutter=int(rng.random() < clutter_rate))
        for boxes, gone in zip(truth, missing, strict=True)
    ]
    return Scenario(name, description, frame_size, truth, sig_of, blocks=blocks)


def rendered_scenario(
    name: str,
    description: str,
    *,
    seed: int,
    frames: int,
    signatures: Sequence[int],
    speed: tuple[float, float] = (1.0, 4.0),
    margin: float = 0.0,
    frame_size: tuple[int, int] = (320, 200),
) -> Scenario:
    """A scenario of discs drawn into real frames, for a Pipeline with RENDER_SIGNATURES."""
    rng = np.random.default_rng(seed)
    n = len(signatures)
    radius = rng.integers(6, 12, n)
    sizes = np.repeat(2.0 * radius[:, None] + 1, 2, axis=1)
    fw, fh = frame_size
    region = (-margin, 0.0, fw + margin, float(fh)) if margin else (0.0, 0.0, float(fw), float(fh))
    centres = simulate(rng, frames, sizes, region, speed)
    truth = truth_boxes(centres, sizes, frame_size)
    sig_of = {k: int(s) for k, s in enumerate(signatures)}
    background = np.full((fh, fw, 3), 24, np.uint8)

    def render(t: int) -> np.ndarray:
        frame = background.copy()
        for k in range(n):
            x, y = centres[t, k]
            cv2.circle(frame, (round(x), round(y)), int(radius[k]), RENDER_COLOURS[sig_of[k]], -1, cv2.LINE_8)
        return frame

    return Scenario(name, description, frame_size, truth, sig_of, render=render)


def scenarios(frames: int = 1000, seed: int = 6) -> dict[str, Scenario]:
    """The benchmark's scenarios, deterministic for a given ``frames`` and ``seed``."""
    made = [
        blocks_scenario(
            "bounce", "8 boxes, 3 signatures, bouncing; noise; same-signature overlaps merge",
            seed=seed, frames=frames, signatures=[1, 1, 1, 2, 2, 2, 3, 3],
        ),
        blocks_scenario(
            "crowd", "10 boxes of one signature, faster (2-6 px/frame); many crossings and merges",
            seed=seed + 1, frames=frames, signatures=[1] * 10, speed=(2.0, 6.0),
        ),
        blocks_scenario(
            "dropout", "as bounce, plus missed detections (5% of frames, bursts of 1-4) and clutter",
            seed=seed + 2, frames=frames, signatures=[1, 1, 1, 2, 2, 2, 3, 3],
            dropout_rate=0.05, clutter_rate=0.05,
        ),
        blocks_scenario(
            "leave", "6 boxes bouncing 24 px beyond the left and right edges: they leave and come back",
            seed=seed + 3, frames=frames, signatures=[1, 1, 1, 2, 2, 2], margin=24.0,
        ),
        rendered_scenario(
            "frames", "6 discs in 3 colours drawn into 320x200 frames -> Pipeline -> Tracker",
            seed=seed + 4, frames=frames, signatures=[1, 1, 2, 2, 3, 3],
        ),
        rendered_scenario(
            "frames-leave", "as frames, discs bouncing 20 px beyond the left and right edges",
            seed=seed + 5, frames=frames, signatures=[1, 1, 2, 2, 3, 3], margin=20.0,
        ),
    ]  # fmt: skip
    return {s.name: s for s in made}


@dataclass
class MotResult:
    """Counts for one video (see the module docstring)."""

    objects: int = 0
    truth_boxes: int = 0
    matched: int = 0
    id_switches: int = 0
    renewed: int = 0
    fragmentations: int = 0
    ids_per_object: float = 0.0
    ids: dict[int, set[int]] = field(default_factory=dict)

    def row(self) -> dict[str, float | int]:
        """The figures, without the per-object id sets."""
        d = asdict(self)
        del d["ids"]
        return d


class MotCounter:
    """CLEAR-MOT style matching of truth boxes to tracked blocks, frame by frame."""

    def __init__(self, lost_after: int = DEFAULT_LOST_AFTER) -> None:
        self.result = MotResult()
        self.lost_after = lost_after
        self._frame = -1
        self._last_matched: dict[int, int] = {}  # truth object -> frame it was last matched in
        self._last_index: dict[int, int] = {}  # truth object -> index it was last matched to
        self._interrupted: set[int] = set()  # truth objects unmatched in view since their last match

    @staticmethod
    def covers(block: pyxy.Block, box: Box) -> bool:
        """Whether ``block`` may match the truth ``box`` (see the module docstring)."""
        x, y = box[0], box[1]
        if block.left - 2 <= x <= block.right + 2 and block.top - 2 <= y <= block.bottom + 2:
            return True
        return bool(np.hypot(block.x - x, block.y - y) <= max(box[2], box[3]) / 2 + 2)

    def frame(self, truth: dict[int, Box], tracked: Sequence[pyxy.Block]) -> None:
        """Count one frame."""
        r = self.result
        self._frame += 1
        blocks = [b for b in tracked if b.index is not None]
        by_index = {b.index: b for b in blocks}
        matches: dict[int, int] = {}
        for obj, box in truth.items():  # keep last frame's correspondences while they hold
            index = self._last_index.get(obj)
            b = by_index.get(index) if index is not None else None
            if b is not None and index not in matches.values() and self.covers(b, box):
                matches[obj] = b.index  # type: ignore[assignment]
        objs = [o for o in truth if o not in matches]
        free = [b for b in blocks if b.index not in matches.values()]
        if objs and free:
            dist = np.array([[np.hypot(b.x - truth[o][0], b.y - truth[o][1]) for b in free] for o in objs])
            allowed = np.array([[self.covers(b, truth[o]) for b in free] for o in objs])
            rows, cols = linear_sum_assignment(np.where(allowed, dist, 1e9))
            for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
                if allowed[i, j]:
                    matches[objs[i]] = free[j].index  # type: ignore[assignment]
        r.truth_boxes += len(truth)
        r.matched += len(matches)
        for obj in truth:
            if obj not in matches:
                if obj in self._last_index:
                    self._interrupted.add(obj)
                continue
            index = matches[obj]
            if obj in self._last_index and self._last_index[obj] != index:
                r.id_switches += 1
                if self._frame - self._last_matched[obj] > self.lost_after + 1:
                    r.renewed += 1
            if obj in self._interrupted:
                r.fragmentations += 1
                self._interrupted.discard(obj)
            self._last_index[obj] = index
            self._last_matched[obj] = self._frame
            r.ids.setdefault(obj, set()).add(index)
        r.objects = len(r.ids)
        r.ids_per_object = sum(len(s) for s in r.ids.values()) / max(1, len(r.ids))


@dataclass
class RunResult:
    """One scenario run: the counts, the tracked blocks and the times."""

    scenario: str
    mot: MotResult
    tracked: list[pyxy.Blocks]
    tracker_us: float
    pipeline_us: float | None


def run(scenario: Scenario, **tracker_options: object) -> RunResult:
    """Track a scenario with a fresh Tracker (``tracker_options`` go to it) and count."""
    counter = MotCounter(int(tracker_options.get("lost_after", DEFAULT_LOST_AFTER)))  # type: ignore[call-overload]
    tracked: list[pyxy.Blocks] = []
    tracker_ns: list[int] = []
    pipeline_ns: list[int] = []
    pipeline = pyxy.Pipeline(RENDER_SIGNATURES, rules="exact") if scenario.render is not None else None
    tracker = Tracker(None, frame_size=scenario.frame_size, **tracker_options)  # type: ignore[arg-type]
    for t in range(scenario.frames):
        if pipeline is not None and scenario.render is not None:
            frame = scenario.render(t)
            start = time.perf_counter_ns()
            blocks: pyxy.Blocks | list[pyxy.Block] = pipeline.process(frame)
            pipeline_ns.append(time.perf_counter_ns() - start)
        else:
            assert scenario.blocks is not None
            blocks = scenario.blocks[t]
        start = time.perf_counter_ns()
        out = tracker.update(blocks)
        tracker_ns.append(time.perf_counter_ns() - start)
        tracked.append(out)
        counter.frame(scenario.truth[t], out)
    return RunResult(
        scenario.name,
        counter.result,
        tracked,
        statistics.median(tracker_ns) / 1000,
        statistics.median(pipeline_ns) / 1000 if pipeline_ns else None,
    )


def table(results: Sequence[RunResult], all_scenarios: dict[str, Scenario]) -> Iterator[str]:
    """Markdown table lines."""
    yield (
        "| scenario | frames | objects | truth boxes | matched | ID sw | renewed | frag | ids/obj "
        "| tracker µs/frame | pipeline µs/frame |"
    )
    yield "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    for res in results:
        m, s = res.mot, all_scenarios[res.scenario]
        pipe = "" if res.pipeline_us is None else f"{res.pipeline_us:.0f}"
        yield (
            f"| {res.scenario} | {s.frames} | {len(s.signatures)} | {m.truth_boxes} | "
            f"{100 * m.matched / max(1, m.truth_boxes):.1f}% | {m.id_switches} | {m.renewed} | {m.fragmentations} | "
            f"{m.ids_per_object:.2f} | {res.tracker_us:.0f} | {pipe} |"
        )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="pyxy.Tracker on seeded synthetic videos: ID switches, fragmentation, time per frame.",
        epilog="example: python benchmarks/bench_tracker.py --frames 1000 --only crowd,frames",
    )
    parser.add_argument("--frames", type=int, default=1000, help="frames per video (default 1000)")
    parser.add_argument("--seed", type=int, default=6, help="random seed (default 6)")
    parser.add_argument("--only", default="", metavar="NAME,...", help="run only these scenarios")
    parser.add_argument("--json", action="store_true", help="one JSON object per line instead of markdown")
    args = parser.parse_args(argv)
    if args.frames < 2:
        parser.error("--frames must be at least 2")
    made = scenarios(args.frames, args.seed)
    names = [n for n in args.only.split(",") if n] or list(made)
    unknown = [n for n in names if n not in made]
    if unknown:
        parser.error(f"unknown scenario(s) {', '.join(unknown)}; choose from {', '.join(made)}")
    results = []
    for name in names:
        print(f"running {name} ...", file=sys.stderr, flush=True)
        results.append(run(made[name]))
    if args.json:
        for res in results:
            row = {"scenario": res.scenario, **res.mot.row(), "tracker_us": res.tracker_us}
            row["pipeline_us"] = res.pipeline_us
            print(json.dumps(row))
    else:
        print(f"pyxy.Tracker defaults (gate 10% of the frame diagonal, lost_after 10); seed {args.seed}\n")
        for name in names:
            print(f"- {name}: {made[name].description}")
        print()
        for line in table(results, made):
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
