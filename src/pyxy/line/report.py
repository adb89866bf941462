"""The reproduction report: the paper's figures, Table 1 and results, side by side with the simulation's.

Data flow (:func:`write_report`)::

    simulate(track, method, lighting, seed) x 27 ------------> results table, trajectory figures
    the same with seeds + 1 .. + 4 ----------------------------> robustness over seeds
    the splayed-leg robot on the smooth track -----------------> sensitivity (oscillation)
    measure.table1 (rendered frames + ground truth) -----------> Table 1 equivalent
    one frame of the smooth track --otsu / rgb / hs-------------> Figs. 3-5 equivalents, Pixy view
    measure.frame_costs (320x200, interleaved, timed) ----------> per-frame cost vs 20 ms
    all of it --markdown--> DIR/report.md (+ DIR/*.png, written atomically)

The notes beside the tables are written from the numbers (which runs failed,
where the lighting mattered, which method cut the corner more), so they stay
true when a parameter changes.

Everything but the timings is a function of the seed and the resolution.
``pyxy line-demo --out DIR`` runs it from the command line.
"""

from __future__ import annotations

import os
import statistics
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pyxy._atomic import write_atomic
from pyxy.line import figures
from pyxy.line.camera import LIGHTINGS, Camera
from pyxy.line.decision import line_center, steer_limits
from pyxy.line.follower import METHODS, LineFollower, Method
from pyxy.line.gait import ROTATION_DEG, STEP_MS, TRANSLATION_DEG
from pyxy.line.measure import PAPER_TABLE1, SAMPLE_POSES, Table1Cell, frame_costs, pose_at, table1
from pyxy.line.robot import PAPER_ROBOT, SPLAYED_ROBOT
from pyxy.line.simulator import LOST_OFFSET, STALL_SECONDS, LineRun, simulate
from pyxy.line.tracks import ALL_TRACKS, TRACKS, TrackName, track
from pyxy.line.vision import otsu_threshold, rgb_rule, to_gray

__all__ = ["PAPER_TABLE1", "Progress", "Report", "Table1Cell", "frame_costs", "table1", "write_report"]

Progress = Callable[[str], None]


@dataclass(frozen=True)
class Report:
    """What :func:`write_report` wrote and measured.

    Attributes
    ----------
    folder, files:
        Where, and what (``report.md`` first).
    runs:
        The 27 runs with the report's seed.
    table1:
        The Table 1 equivalent.
    costs_us:
        Median per-frame cost of each timed step, µs.
    sensitivity:
        The splayed-leg robot's runs on the smooth track.
    sweep:
        All 27 combinations again with the next ``seeds - 1`` seeds.
    pixy2_runs:
        Pixy2's line program (method ``"pixy2"``) on the four tracks, and the
        paper's three methods on the Y junction, under the three lightings.
    seed, resolution:
        As given.
    """

    folder: Path
    files: tuple[Path, ...]
    runs: tuple[LineRun, ...]
    table1: tuple[Table1Cell, ...]
    costs_us: dict[str, float]
    sensitivity: tuple[LineRun, ...] = field(default=())
    sweep: tuple[LineRun, ...] = field(default=())
    seed: int = 0
    resolution: tuple[int, int] = (320, 200)
    pixy2_runs: tuple[LineRun, ...] = field(default=())


# --------------------------------------------------------------------------- figures


def _paper_figures(folder: Path, seed: int, resolution: tuple[int, int]) -> tuple[list[Path], dict[str, Any]]:
    """Figs. 3-5 equivalents and the Pixy view, from one frame of the smooth track entering its curve."""
    width, height = resolution
    cam = Camera(PAPER_ROBOT, width, height)
    course = track("smooth")
    pose = pose_at(course, 0.55)
    cover = np.empty((height, width), np.float32)
    frame = cam.capture(course, pose, LIGHTINGS[2], "black", seed=seed, coverage=cover)
    red = cam.capture(course, pose, LIGHTINGS[2], "red", seed=seed)
    gray = to_gray(frame)
    threshold = otsu_threshold(gray)
    otsu, rule = gray <= threshold, rgb_rule(frame)
    row = height // 6
    x_otsu, x_rule = line_center(otsu, row), line_center(rule, row)
    k = max(1, 480 // width)
    big = figures.enlarge

    def centre(img: np.ndarray, x: float | None) -> np.ndarray:
        return figures.mark_centre(big(img, k), row, x, k)

    grey3 = np.repeat(gray[:, :, None], 3, axis=2)
    paths = []
    fig3 = figures.side_by_side([
        figures.label(big(frame, k), "(a) original"),
        figures.label(big(grey3, k), "(b) gray levels"),
        figures.label(centre(figures.binary_panel(otsu), x_otsu), f"(c) Otsu, T = {threshold}"),
    ])  # fmt: skip
    fig4 = figures.side_by_side([
        figures.label(big(frame, k), "original"),
        figures.label(centre(figures.binary_panel(rule), x_rule), "experimental RGB rule"),
    ])  # fmt: skip
    fig5 = figures.side_by_side([
        figures.label(centre(frame, x_rule), "line centre (red) on row H/6"),
        figures.label(centre(figures.binary_panel(rule), x_rule), "RGB-rule binary"),
    ])  # fmt: skip
    follower = LineFollower("hs")
    assert follower._pipeline is not None
    blocks = follower._pipeline.process(red)
    view = big(red, k)
    left, right = steer_limits(width)
    for limit in (left, right):
        cv2.line(view, (int(limit * k), 0), (int(limit * k), view.shape[0] - 1), (255, 255, 255), 1)
    if len(blocks):
        b = blocks[0]
        cv2.rectangle(view, (b.left * k, b.top * k), ((b.right + 1) * k - 1, (b.bottom + 1) * k - 1), (255, 255, 0), 2)
        cv2.drawMarker(view, (int((b.x + 0.5) * k), int((b.y + 0.5) * k)), (255, 255, 0), cv2.MARKER_CROSS, 12, 2)
    hs_x = float(blocks[0].x) if len(blocks) else None
    fig6 = figures.label(view, f"Pixy HS: largest block x = {hs_x}, limits {left:g} / {right:g}")
    for name, img in (
        ("fig3_otsu.png", fig3),
        ("fig4_rgb_rule.png", fig4),
        ("fig5_line_centre.png", fig5),
        ("fig6_pixy_hs.png", fig6),
    ):
        figures.save_png(folder / name, img)
        paths.append(folder / name)

    on_tape = cover >= 0.999
    clear = cv2.dilate((cover > 0.001).astype(np.uint8), np.ones((5, 5), np.uint8)) == 0
    # Bare floor: half a metre beside the straight track, no tape in view.
    aside = (0.75, 0.5, 0.0)
    bare = {
        m: LineFollower(m).decide(cam.capture(track("straight"), aside, LIGHTINGS[2], "red" if m == "hs" else "black"))
        for m in METHODS
    }
    facts = {
        "bare_floor": bare,
        "threshold": threshold,
        "x_otsu": x_otsu,
        "x_rule": x_rule,
        "x_hs": hs_x,
        "row": row,
        "otsu_false_line": int((otsu & clear).sum()),
        "rule_false_line": int((rule & clear).sum()),
        "otsu_missed": int((~otsu & on_tape).sum()),
        "rule_missed": int((~rule & on_tape).sum()),
        "masks_differ": int((otsu != rule).sum()),
        "masks_differ_on_edges": int(((otsu != rule) & (cover > 0.001) & (cover < 0.999)).sum()),
        "pixels": width * height,
    }
    return paths, facts


def _lighting_figure(folder: Path, seed: int, resolution: tuple[int, int]) -> Path:
    width, height = resolution
    cam = Camera(PAPER_ROBOT, width, height)
    course = track("straight")
    pose = pose_at(course, 1.3)  # near the lamp, where the tape glints
    rows = []
    for tape in ("black", "red"):
        panels = [
            figures.label(cam.capture(course, pose, LIGHTINGS[n], tape, seed=seed), f"scenario {n}, {tape} tape")
            for n in (1, 2, 3)
        ]
        rows.append(figures.side_by_side(panels))
    path = folder / "lighting.png"
    figures.save_png(path, figures.stacked(rows))
    return path


# --------------------------------------------------------------------------- markdown


def _mm(metres: float) -> str:
    return f"{metres * 1000:.0f} mm"


def _results_table(runs: tuple[LineRun, ...]) -> list[str]:
    lines = [
        "| track | method | lighting | completed | time (s) | distance (m) | mean speed (m/s) | max offset | "
        "left / forward / right / stop |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in runs:
        done = "yes" if r.completed else f"**no: {r.reason}** at {r.progress:.2f} m"
        d = r.decisions
        lines.append(
            f"| {r.track} | {r.method} | {r.lighting} | {done} | {r.time:.1f} | {r.distance:.3f} | "
            f"{r.mean_speed:.4f} | {_mm(r.max_offset)} | {d['left']} / {d['forward']} / {d['right']} / {d['stop']} |"
        )
    return lines


def _table1_lines(cells: tuple[Table1Cell, ...]) -> list[str]:
    lines = [
        "| method | point | scenario | collected | properly classified | success | all pixels | scan row |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in cells:
        kind = {"line": "red" if c.method == "hs" else "black"}.get(c.kind, "white")
        lines.append(
            f"| {c.method} | {kind} | {c.scenario} | {c.collected} | {c.proper} | {c.rate:.0%} | "
            f"{c.all_pixels:.2%} | {c.scan_row:.2%} |"
        )
    for method in METHODS:
        mine = [c for c in cells if c.method == method]
        proper, collected = sum(c.proper for c in mine), sum(c.collected for c in mine)
        lines.append(f"| {method} | total | | {collected} | {proper} | {proper / collected:.0%} | | |")
    return lines


def _lighting_note(runs: tuple[LineRun, ...]) -> str:
    """Whether the lighting changed what the robot did, from the runs."""
    same: list[str] = []
    differ: list[str] = []
    for name in TRACKS:
        for method in METHODS:
            trio = [r for r in runs if r.track == name and r.method == method]
            if len(trio) < 2:
                continue
            alike = all(r.decisions == trio[0].decisions and r.completed == trio[0].completed for r in trio)
            (same if alike else differ).append(f"{name}/{method}")
    text = (
        f"In {len(same)} of {len(same) + len(differ)} track/method pairs the robot took the same decisions under "
        "all three lighting scenarios: the tape is dark (or red) enough on white paper that brightness and noise "
        "change no decision."
    )
    if differ:
        text += " The lighting changed the run for " + ", ".join(differ) + "."
    return text


def _corner_note(runs: tuple[LineRun, ...], row_ahead: float) -> str:
    """How much each method cuts the sharp corner, from the runs."""
    cut = {
        m: statistics.mean(r.max_offset for r in runs if r.track == "sharp" and r.method == m)
        for m in METHODS
        if any(r.track == "sharp" and r.method == m for r in runs)
    }
    if not cut:
        return ""
    text = "On the sharp corner the body centre cuts inside by " + ", ".join(f"{_mm(v)} ({m})" for m, v in cut.items())
    if cut.get("hs", 0) < min(cut.get("otsu", 1), cut.get("rgb", 1)):
        text += (
            f" (mean max offset over the lightings). Otsu and the RGB rule steer towards where the scan row, "
            f"{row_ahead * 100:.0f} cm ahead, crosses the line, and like any pursuit of a point that far ahead they "
            "cut a corner by a good part of that distance. The largest Pixy block's x is the middle of the box "
            "round all the tape in view, which reaches down to the nearest tape, so HS tracking pursues a nearer "
            "point and cuts less."
        )
    else:
        text += " (mean max offset over the lightings)."
    return text


def _table1_notes(cells: tuple[Table1Cell, ...]) -> list[str]:
    """What the Table 1 equivalent shows against the paper's, from the numbers."""

    def rates(method: str, kind: str, field: str) -> str:
        mine = sorted((c for c in cells if c.method == method and c.kind == kind), key=lambda c: c.scenario)
        if field == "rate":
            return ", ".join(f"{c.rate:.0%}" for c in mine)
        return ", ".join(f"{c.all_pixels:.2%}" for c in mine)

    paper = ", ".join(f"{PAPER_TABLE1[('line', n)] * 2}%" for n in (1, 2, 3))
    return [
        f"Against the paper, for the RGB rule. Black points: the paper {paper} in scenarios 1, 2, 3; here "
        f"{rates('rgb', 'line', 'rate')} of the 50 samples ({rates('rgb', 'line', 'all')} of all black pixels). "
        "The black pixels the rule misses here are where the lamp's glint on the glossy tape pushes R+G+B past "
        "250. The lamp is on only in scenarios 2 and 3, the scenarios in which the paper's black points failed, "
        "but the glint covers far fewer pixels of these frames than the paper's 5-10 % failures suggest; the "
        "paper does not describe its scenes, its tape or how it picked its points. White points: the paper "
        f"100 % in every scenario; here {rates('rgb', 'floor', 'rate')} of the samples "
        f"({rates('rgb', 'floor', 'all')} of all white pixels). In the darkest scenario the lens's fall-off "
        "takes the white paper near the image's edges under R+G+B = 250 and the rule calls it black; the paper "
        "reports no such failure (its camera was a phone, whose lens and processing it does not describe). "
        "Both are the rule's fixed brightness limit.",
        "",
        f"Otsu's threshold follows each frame's histogram: black {rates('otsu', 'line', 'all')}, white "
        f"{rates('otsu', 'floor', 'all')} of all pixels (its few misses are in scenarios 2 and 3, where the lamp "
        "glints). "
        f"HS tracking ignores brightness: red {rates('hs', 'line', 'all')}, white {rates('hs', 'floor', 'all')}.",
    ]


def _failure_notes(runs: tuple[LineRun, ...], cells: tuple[Table1Cell, ...]) -> list[str]:
    failed = [r for r in runs if not r.completed]
    if not failed:
        return ["Every method completed every track under every lighting scenario."]
    notes = []
    for r in failed:
        floor = next(c for c in cells if c.method == r.method and c.scenario == r.lighting and c.kind == "floor")
        line = next(c for c in cells if c.method == r.method and c.scenario == r.lighting and c.kind == "line")
        text = (
            f"- **{r.track} / {r.method} / lighting {r.lighting}: {r.reason}** after {r.progress:.2f} m of "
            f"{track(r.track).length:.2f} m ({r.time:.0f} s). "  # type: ignore[arg-type]
            f"On the scan row in this scenario {1 - floor.scan_row:.1%} of the white floor pixels count as line "
            f"and {1 - line.scan_row:.1%} of the line pixels as floor."
        )
        if r.method == "rgb" and r.lighting == 1 and floor.scan_row < 0.99:
            text += (
                " Cause: the rule's fixed R+G+B < 250 is a brightness threshold. In the darkest scenario the "
                "white paper near the image's left and right edges, darkened by the lens's fall-off, sums to "
                "less than 250 and is taken for line. The line centre on the scan row is the mean x of all those "
                "pixels, so edge pixels on both sides pull it towards the image centre; the robot sees the line "
                "as straight ahead while it curves away, and leaves it."
            )
            others = [o for o in runs if o.track == r.track and o.lighting == r.lighting and o.method != "rgb"]
            if all(o.completed for o in others):
                text += (
                    " Otsu's threshold adapts to each frame and HS tracking ignores brightness: both complete this "
                    "track in this light."
                )
        elif r.reason == "timeout":
            text += " The robot turned left and right without progressing (see the sensitivity section)."
        elif r.reason == "stalled":
            text += " The scan row saw no line, so the robot stopped; standing still, it never sees one again."
        notes.append(text)
    return notes


def _sweep_lines(runs: tuple[LineRun, ...], sweep: tuple[LineRun, ...]) -> list[str]:
    """Completion over all seeds per track, method and lighting, and which cases depend on the seed."""
    every = runs + sweep
    seeds = sorted({r.seed for r in every})
    lines = [
        f"## Over {len(seeds)} seeds",
        "",
        f"The same 27 runs with seeds {seeds[0]}..{seeds[-1]} (the noise differs, nothing else): runs completed, and "
        "the range of max offset over the seeds.",
        "",
        "| track | method | lighting 1 | lighting 2 | lighting 3 |",
        "| --- | --- | --- | --- | --- |",
    ]
    fragile, failing = [], []
    for name in TRACKS:
        for method in METHODS:
            cells = []
            for n in (1, 2, 3):
                mine = [r for r in every if r.track == name and r.method == method and r.lighting == n]
                done = sum(r.completed for r in mine)
                lo, hi = min(r.max_offset for r in mine), max(r.max_offset for r in mine)
                cells.append(f"{done}/{len(mine)}, {lo * 1000:.0f}-{hi * 1000:.0f} mm")
                if 0 < done < len(mine):
                    fragile.append(f"{name}/{method}/lighting {n} ({done} of {len(mine)})")
                elif done == 0:
                    failing.append(f"{name}/{method}/lighting {n}")
            lines.append(f"| {name} | {method} | " + " | ".join(cells) + " |")
    lines.append("")
    if not fragile and not failing:
        lines.append("Every combination completed with every seed.")
    if fragile:
        lines.append(
            "Completed with some seeds only: " + ", ".join(fragile) + ". Where that happens the method works on a "
            "knife edge: the sensor noise decides whether enough misclassified pixels land on the scan row to "
            "pull the line centre off the line."
        )
    if failing:
        lines.append("Failed with every seed: " + ", ".join(failing) + ".")
    return lines


def _pixy2_lines(runs: tuple[LineRun, ...]) -> list[str]:
    """The section on Pixy2's line program and the Y junction (nothing without its runs)."""
    if not runs:
        return []
    done = sum(r.completed for r in runs)
    return [
        "## Pixy2's line program, and a Y junction",
        "",
        "Not in the paper. Method `pixy2` is Pixy2's own line-tracking program, exact to its firmware "
        "(`pyxy.line.pixy2`: edges on the green channel, the 79 x 52 grid, vectors, intersections, barcodes), "
        "steering as Pixy2's Zumo line-following example does: towards the head of the primary vector (here "
        "through Eq. (4) with the limits scaled to the grid's 79 columns), and at an intersection taking the "
        "branch nearest the angle the last barcode asked for (code 0: 90° left, code 5: 90° right). The "
        "`y-junction` track is 0.55 m straight, then a fork of two straights 20° either side; the course goes "
        "left, and a code-0 barcode lies beside the stem, its bars along the line. Black tape for `pixy2`.",
        "",
        f"{done} of {len(runs)} runs completed.",
        "",
        *_results_table(runs),
        "",
    ]


def _markdown(report: Report, facts: dict[str, Any], timing_frames: int) -> str:
    seed, resolution = report.seed, report.resolution
    runs, cells, costs, sensitivity = report.runs, report.table1, report.costs_us, report.sensitivity
    width, height = resolution
    robot = PAPER_ROBOT
    cam = Camera(robot, width, height)
    row = height // 6
    left, right = steer_limits(width)
    done = sum(r.completed for r in runs)
    out = [
        "# The paper's four-legged line follower, reproduced in simulation",
        "",
        f"Generated by `pyxy line-demo --seed {seed} --seeds {1 + len(report.sweep) // max(1, len(runs))} "
        f"--resolution {width}x{height}` (pyxy.line). "
        "Everything below except the per-frame costs is a deterministic function of the seed and the "
        "resolution. The paper is Asfora, *Embedded computer vision system applied to a four-legged line "
        "follower robot*; its sections 2-4 describe the robot, the two thresholding methods and Pixy's "
        "colour tracking.",
        "",
        "## What is simulated",
        "",
        "- **Track**: 25 mm tape on white paper, black for Otsu and the RGB rule, red for HS tracking. Straight "
        "(1.5 m), smooth (0.4 m, a 90° left arc of 0.5 m radius, 0.6 m: 1.79 m) and sharp (0.6 m, a square 90° "
        "right corner, 0.6 m: 1.2 m).",
        f"- **Camera**: Pixy's 75° x 47° view rendered at {width} x {height}, {robot.camera_height * 100:.0f} cm above "
        f"the floor, {robot.camera_x * 100:.0f} cm ahead of the body centre, pitched {robot.camera_tilt_deg:.0f}° "
        f"down. It sees the floor from {cam.row_distance(height - 1) * 100:.0f} to {cam.row_distance(0) * 100:.0f} "
        f"cm ahead of the body centre; the scan row (row {row}, 1/6 of the height) looks "
        f"{cam.row_distance(row) * 100:.0f} cm ahead. Lens fall-off, sensor read and shot noise (seeded).",
        "- **Lighting**: " + "; ".join(f"scenario {n}: {LIGHTINGS[n].description}" for n in (1, 2, 3)) + ". The "
        "exposure is fixed, so scenario 1 is darkest and 3 brightest; the lamp makes the glossy tape glint.",
        f"- **Loop**: capture (20 ms) → vision → Eq. (4) with the limits scaled to the width "
        f'({left:g} / {right:g} px) → one {STEP_MS} ms gait step, or a new frame after "stop".',
        f"- **Gait and geometry**: eight servos; a step is a 200 ms stroke, a 100 ms lift and a 100 ms place, "
        f"diagonal pairs together, {TRANSLATION_DEG:g}° strokes to translate and {ROTATION_DEG:g}° to rotate. "
        f"Legs {robot.leg_reach * 1000:.0f} mm long pointing sideways from shoulders "
        f"{2 * robot.shoulder_x * 1000:.0f} x {2 * robot.shoulder_y * 1000:.0f} mm apart: a forward step moves "
        f"the body {robot.forward_speed() * (STEP_MS + robot.capture_ms) / 1000 * 1000:.1f} mm, "
        f"**{robot.forward_speed():.4f} m/s** with the frame before each step (the paper: 0.03 m/s); a rotation "
        f"step turns it {robot.turn_per_step('left'):.1f}° left or {-robot.turn_per_step('right'):.1f}° right.",
        f"- **Outcome**: completed when the body centre crosses the finish line; lost when it is more than "
        f"{LOST_OFFSET * 100:.0f} cm from the line (beyond what the camera sees beside it); stalled after "
        f'{STALL_SECONDS:g} s of "stop"; timeout after four times the course\'s time at 0.03 m/s plus 30 s.',
        "",
        "## Results",
        "",
        f"{done} of {len(runs)} runs completed (seed {seed}). Max offset is the largest distance of the body centre "
        "from the tape's centre line; mean speed is the distance the body centre travelled over the time, "
        "turns and frames included.",
        "",
        *_results_table(runs),
        "",
        *_failure_notes(runs, cells),
        "",
        _lighting_note(runs),
        "",
        'The paper drove only the Pixy version on the robot ("capable of correctly following the path if it is a '
        'straight line, smooth turn and also if it is a sharp turn, with an average velocity of 0.03m/s"); it '
        "compared Otsu and the RGB rule on still images. The closed-loop runs of those two are this "
        "simulation's extrapolation. Mean speeds come out below the forward speed because rotation steps "
        "turn without advancing. " + _corner_note(runs, cam.row_distance(row)),
        "",
        "![trajectories, straight](trajectories_straight.png)",
        "",
        "![trajectories, smooth](trajectories_smooth.png)",
        "",
        "![trajectories, sharp](trajectories_sharp.png)",
        "",
        "*Trajectories* (not in the paper, which reports no paths): the body centre's path per method on each "
        "track and lighting; a cross marks where a failed run ended.",
        "",
        *(_sweep_lines(runs, report.sweep) if report.sweep else []),
        "",
        *_pixy2_lines(report.pixy2_runs),
        "## Table 1: black/white classification per lighting scenario",
        "",
        "The paper's Table 1 (RGB rule, 50 points of each kind per scenario): black 50, 45, 47 and white 50, 50, "
        "50 properly classified in scenarios 1, 2, 3. Its own numbers do not add up: six columns of 50 are 300 "
        "samples and 292 properly classified, while its TOTAL column says 250 and 242 (and the text says 200 "
        "samples); 97 % fits either. Here the points are drawn as the paper drew them, 50 line and 50 floor "
        f"points per scenario from frames the robot sees at {len(SAMPLE_POSES)} poses on the three tracks, but "
        '"visually black" and "white" come from the renderer\'s ground truth (a pixel wholly on the tape, or at '
        "least two pixels clear of it) instead of a person's eye. *All pixels* is the same rate over every such "
        "pixel of those frames, *scan row* over those on the row the decision reads.",
        "",
        *_table1_lines(cells),
        "",
        *_table1_notes(cells),
        "",
        "![lighting scenarios](lighting.png)",
        "",
        "*The three lighting scenarios* at the same pose near the lamp, black and red tape.",
        "",
        "## Figures 3-5: Otsu and the RGB rule on one frame",
        "",
        "![Fig. 3](fig3_otsu.png)",
        "",
        f"*Fig. 3 equivalent*: (a) the frame, (b) gray levels, (c) Otsu's binary image, T = {facts['threshold']}; "
        f"the dashed red row is the scan row, the red dot the line centre (x = {facts['x_otsu']}). The paper's "
        "Fig. 3 is a photograph from the robot's phone on a real track; this is a rendered frame from the "
        "simulated camera, the smooth track entering its curve under scenario 2, with a pinhole lens (no "
        f'distortion). The paper saw "few misidentified foreground regions near the image border"; here Otsu '
        f"marks {facts['otsu_false_line']} floor pixels as line and misses {facts['otsu_missed']} tape pixels "
        f"of {facts['pixels']}"
        + (
            ": in this frame the darkened corners stay above Otsu's threshold."
            if facts["otsu_false_line"] == 0
            else ", the false ones where the lens's fall-off darkens the floor below Otsu's threshold."
        ),
        "",
        "![Fig. 4](fig4_rgb_rule.png)",
        "",
        f"*Fig. 4 equivalent*: the RGB rule on the same frame ({facts['rule_false_line']} floor pixels taken for "
        f"line, {facts['rule_missed']} tape pixels missed). As in the paper it looks like Otsu's result; the two "
        f"masks differ in {facts['masks_differ']} pixels, {facts['masks_differ_on_edges']} of them on the tape's "
        "edges, where a pixel is part tape and part paper.",
        "",
        "![Fig. 5](fig5_line_centre.png)",
        "",
        f"*Fig. 5 equivalent*: the line centre in red on the scan row, on the frame and on the RGB-rule binary "
        f"(x = {facts['x_rule']}). The paper marks it on its own photograph.",
        "",
        "![Pixy HS](fig6_pixy_hs.png)",
        "",
        f"*Pixy's view* (the paper's Fig. 6 is a photograph of the robot instead): the red tape, the largest "
        f"block's box and its x = {facts['x_hs']}, and Eq. (4)'s limits as white lines.",
        "",
        "## Per-frame cost against Pixy's 20 ms frame",
        "",
        f"Medians of {timing_frames} frames after 10 warm-up calls, on one 320 x 200 frame, calls interleaved, "
        "one thread, on this machine. The paper measured no times; it argues that the RGB rule costs less than "
        "Otsu (three comparisons per pixel instead of a histogram and a search).",
        "",
        "| what | median per frame | share of 20 ms |",
        "| --- | --- | --- |",
        *(f"| {name} | {us:.0f} µs | {us / 20_000:.2%} |" for name, us in costs.items()),
        "",
        "![per-frame cost](frame_cost.png)",
        "",
        "## Sensitivity: why the legs point sideways",
        "",
        f"A robot with the same speed but legs splayed at 45° ({SPLAYED_ROBOT.leg_reach * 1000:.0f} mm legs, "
        f"shoulders {2 * SPLAYED_ROBOT.shoulder_x * 1000:.0f} x {2 * SPLAYED_ROBOT.shoulder_y * 1000:.0f} mm apart) "
        f"turns {SPLAYED_ROBOT.turn_per_step('left'):.1f}° per 15° rotation step, more than the forward band "
        f"of Eq. (4) spans (40 of 320 px, about 11° of the view). It jumps across the band and turns left and "
        "right in turn. On the smooth track, lighting 2:",
        "",
        "| method | outcome | time (s) | mean speed (m/s) | left / forward / right |",
        "| --- | --- | --- | --- | --- |",
        *(
            f"| {r.method} | {r.reason} | {r.time:.0f} | {r.mean_speed:.4f} | "
            f"{r.decisions['left']} / {r.decisions['forward']} / {r.decisions['right']} |"
            for r in sensitivity
        ),
        "",
        'The paper found that "for higher ranges the robot tends to deviate too much from the path"; this is '
        "that effect, and the reason the simulated robot's geometry keeps a rotation step smaller than the band.",
        "",
        "## Where this differs from the paper, and why",
        "",
        "- The robot, track, camera and light are simulated; the paper's are real. Dimensions the paper does "
        "not give (legs, body, camera mounting, lamp) were chosen: the legs' length for the paper's 0.03 m/s, "
        "their direction (sideways) so that a rotation step turns the body by less than Eq. (4)'s band (see "
        "the sensitivity section), the rest as a plausible small robot.",
        "- Pixy reports x in 0..319 for its 320 x 200 frame; the paper writes 0..399. Eq. (4)'s band "
        "130..170 is centred on x = 150, 10 px left of the image centre; it is kept as published, so the robot "
        "holds the line slightly left of straight ahead.",
        "- The paper's timings disagree with each other (a leg's move is 200 + 100 + 100 ms; \"each step takes "
        '200ms"; Pixy is "5 times faster" at 20 ms). Here one step, both diagonal pairs, takes 400 ms and a '
        "frame 20 ms.",
        "- All three methods see the same simulated camera; the paper used a phone for Otsu and the RGB rule and "
        "Pixy for HS tracking. Pixy's HS tracking uses one signature here; the paper set two signatures on two "
        "regions of the path.",
        "- The outcome criteria are this simulation's. With a 15 cm limit instead of 25 cm, Otsu and the RGB rule "
        "would count as lost on the sharp corner, which they cut by more than that before rejoining the line.",
        "- With no line in view (bare floor beside the track) the decisions are: "
        + ", ".join(f"{m} {d!r}" for m, d in facts["bare_floor"].items())
        + '. Otsu\'s threshold always splits a frame in two, so on bare floor it finds a "line" in the noise '
        'and never says "stop"; the paper\'s stop-and-wait applies to the RGB rule and to HS tracking.',
        "- Feet slip in the simulation only as much as the geometry forces (up to 4 mm per 100 ms in a rotation "
        "step, a quarter of a millimetre in a forward step); a real robot's feet slip more and less "
        "repeatably, so its turns are smaller and vary.",
        "",
    ]
    return "\n".join(out)


# --------------------------------------------------------------------------- the report


def write_report(
    folder: str | os.PathLike[str],
    *,
    seed: int = 0,
    resolution: tuple[int, int] = (320, 200),
    timing_frames: int = 200,
    seeds: int = 5,
    progress: Progress | None = None,
) -> Report:
    """Run every simulation, measure, draw, and write ``folder/report.md`` with its PNG figures.

    Parameters
    ----------
    folder:
        An existing folder (files in it with the same names are replaced).
    seed:
        Seeds the sensor noise and the Table 1 sampling.
    resolution:
        Frame (width, height) of the simulations and figures; the per-frame
        costs always use Pixy's 320 x 200.
    timing_frames:
        Frames timed per method.
    seeds:
        Run every combination with this many seeds (``seed``, ``seed + 1``,
        ...) for the robustness table; 1 skips it.
    progress:
        Called with a short message before each stage (for a progress display).
    """
    out = Path(folder)
    say = progress or (lambda _text: None)
    runs: list[LineRun] = []
    total = len(TRACKS) * len(METHODS) * 3
    for name in TRACKS:
        for method in METHODS:
            for scenario in (1, 2, 3):
                say(f"simulating {len(runs) + 1}/{total}: {name} track, {method}, lighting {scenario}")
                runs.append(simulate(name, method, scenario, seed, resolution=resolution))
    sweep: list[LineRun] = []
    for extra in range(seed + 1, seed + max(1, seeds)):
        for name in TRACKS:
            for method in METHODS:
                for scenario in (1, 2, 3):
                    say(f"seed {extra}: simulating {len(sweep) % total + 1}/{total}")
                    sweep.append(simulate(name, method, scenario, extra, resolution=resolution))
    beside: list[tuple[TrackName, Method]] = [(name, "pixy2") for name in ALL_TRACKS]
    beside += [("y-junction", method) for method in METHODS]
    pixy2_runs: list[LineRun] = []
    for name, method in beside:
        for scenario in (1, 2, 3):
            say(f"simulating {len(pixy2_runs) + 1}/{3 * len(beside)}: {name} track, {method}, lighting {scenario}")
            pixy2_runs.append(simulate(name, method, scenario, seed, resolution=resolution))
    say("sensitivity runs (legs splayed at 45 degrees)")
    sensitivity = tuple(
        simulate("smooth", method, 2, seed, resolution=resolution, robot=SPLAYED_ROBOT) for method in METHODS
    )
    say("Table 1: sampling line and floor points")
    cells = table1(seed, resolution)
    say("figures")
    files, facts = _paper_figures(out, seed, resolution)
    files.append(_lighting_figure(out, seed, resolution))
    for name in TRACKS:
        by_lighting = {n: [r for r in runs if r.track == name and r.lighting == n] for n in (1, 2, 3)}
        path = out / f"trajectories_{name}.png"
        figures.save_png(path, figures.trajectory_figure(track(name), by_lighting))
        files.append(path)
    say(f"timing the three methods ({timing_frames} frames each)")
    costs = frame_costs(timing_frames, seed)
    path = out / "frame_cost.png"
    figures.save_png(path, figures.cost_figure(costs))
    files.append(path)
    files.insert(0, out / "report.md")
    report = Report(
        out,
        tuple(files),
        tuple(runs),
        cells,
        costs,
        sensitivity,
        tuple(sweep),
        seed,
        (resolution[0], resolution[1]),
        tuple(pixy2_runs),
    )
    write_atomic(out / "report.md", _markdown(report, facts, timing_frames).encode())
    return report
