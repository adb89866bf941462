"""The ``pyxy line-demo`` verb: simulate the paper's line follower and write the reproduction report.

Data flow::

    --out DIR (checked first; created if its parent exists, removed again if the run is
              stopped before anything was written in it) --seed N --seeds N --resolution WxH --timing-frames N
        --pyxy.line.report.write_report--> DIR/report.md + DIR/*.png
        --> stdout: the results table (track x method x lighting) and the per-frame costs,
                    or with --json one "run" record per run, one "cost" record per timing, a "summary"
        --> stderr: progress when stderr is a terminal (Console.status, cleared before any other
                    message, so Ctrl-C's "interrupted" starts its own line); one summary line at the end

Imported only when ``pyxy line-demo`` runs (:data:`pyxy.cli.core.COMMANDS`).
"""

from __future__ import annotations

import argparse
import os
import re
import time

from pyxy.cli.console import Console, UsageError, format_time_us
from pyxy.cli.core import verb
from pyxy.cli.options import add_out_option, positive_int
from pyxy.cli.outputs import check_out_folder
from pyxy.cli.processors import PIXY_FRAME_BUDGET_US

__all__ = ["line_demo"]

_MIN_SIDE, _MAX_SIDE = 32, 1920


def _resolution(text: str) -> tuple[int, int]:
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match:
        raise argparse.ArgumentTypeError(f"must be WIDTHxHEIGHT such as 320x200, got {text!r}")
    width, height = int(match[1]), int(match[2])
    if not (_MIN_SIDE <= width <= _MAX_SIDE and _MIN_SIDE <= height <= _MAX_SIDE):
        raise argparse.ArgumentTypeError(f"each side must be in {_MIN_SIDE}..{_MAX_SIDE} pixels, got {text!r}")
    return width, height


def _line_demo_arguments(parser: argparse.ArgumentParser) -> None:
    add_out_option(parser, "folder for report.md and its PNG figures (created if missing; required)")
    parser.add_argument(
        "--seed", type=int, default=0, metavar="N",
        help="seed of the sensor noise and the Table 1 sampling (integer >= 0, default 0)",
    )  # fmt: skip
    parser.add_argument(
        "--resolution", type=_resolution, default=(320, 200), metavar="WxH",
        help="camera frame size of the simulations and figures (default Pixy's 320x200)",
    )  # fmt: skip
    parser.add_argument(
        "--seeds", type=positive_int, default=5, metavar="N",
        help="also run every track, method and lighting with the next N-1 seeds, for the robustness table "
        "(default 5; 1 skips it)",
    )  # fmt: skip
    parser.add_argument(
        "--timing-frames", type=positive_int, default=200, metavar="N",
        help="frames timed per method for the per-frame costs; their median is reported (default 200)",
    )  # fmt: skip


def _check_folder(path: str | None) -> bool:
    """Check ``--out`` before any work; True when the folder exists already (nothing is created here)."""
    if path is None:
        raise UsageError("--out", "is required: the folder to write the report in", "e.g. pyxy line-demo --out report")
    return check_out_folder(path)


def _make_folder(path: str) -> None:
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise UsageError("--out", f"cannot create {path!r}: {exc.strerror or exc}", "check the permissions") from None


def _remove_if_empty(path: str) -> bool:
    """Remove the folder ``path`` if nothing is in it; True if it is gone."""
    try:
        os.rmdir(path)
    except OSError:
        return not os.path.exists(path)
    return True


@verb(
    "line-demo",
    description=(
        "Run the paper's line follower (Otsu's threshold, the experimental RGB rule and Pixy's hue/saturation "
        "tracking; steering by the line centre; the diagonal gait) in a closed-loop simulation on three "
        "tracks under three lighting scenarios, and write DIR/report.md with the equivalents of the paper's "
        "Figs. 3-5 and Table 1, the trajectories, and the per-frame cost of each method against Pixy's 20 ms "
        "frame, and how the outcomes vary over several noise seeds. Takes about a minute at 320x200 with the "
        "default 5 seeds."
    ),
    examples=(
        "pyxy line-demo --out line-report",
        "pyxy line-demo --out quick --resolution 160x100 --seeds 1 --timing-frames 50",
        "pyxy line-demo --out line-report --seed 7 --json",
    ),
    arguments=_line_demo_arguments,
)
def line_demo(args: argparse.Namespace, console: Console) -> int:
    """The ``line-demo`` verb (see the module docstring)."""
    if args.seed < 0:
        raise UsageError("--seed", f"must be an integer >= 0, got {args.seed}", "e.g. --seed 0")
    existed = _check_folder(args.out)
    folder: str = args.out
    from pyxy.line.report import write_report

    started = time.perf_counter()

    def progress(text: str) -> None:
        if console.live:
            console.status(text)
        else:
            console.detail(text)

    _make_folder(folder)  # write_report writes into an existing folder
    try:
        report = write_report(
            folder,
            seed=args.seed,
            resolution=args.resolution,
            timing_frames=args.timing_frames,
            seeds=args.seeds,
            progress=progress,
        )
    except BaseException:  # Ctrl-C or an error: no empty folder of ours is left behind
        console.end_status()
        if not existed and not _remove_if_empty(folder):
            console.warn(f"{folder!r} holds the figures written before the report was stopped")
        raise
    console.end_status()
    completed = sum(r.completed for r in report.runs)
    if console.json:
        for run in report.runs + report.pixy2_runs:
            console.record({"type": "run", **run.summary()})
        for name, us in report.costs_us.items():
            console.record({
                "type": "cost", "what": name, "median_us": round(us, 1),
                "pixy_budget_us": PIXY_FRAME_BUDGET_US, "budget_share": round(us / PIXY_FRAME_BUDGET_US, 5),
            })  # fmt: skip
        console.record({
            "type": "summary", "verb": "line-demo", "out": folder, "seed": args.seed,
            "resolution": list(args.resolution), "runs": len(report.runs) + len(report.pixy2_runs),
            "completed": completed + sum(r.completed for r in report.pixy2_runs),
            "seeds": args.seeds, "completed_over_seeds": completed + sum(r.completed for r in report.sweep),
            "runs_over_seeds": len(report.runs) + len(report.sweep),
            "files": [str(p) for p in report.files],
        })  # fmt: skip
    else:
        console.result("track      method  lighting  completed        mean speed  max offset")
        for r in report.runs + report.pixy2_runs:
            done = "yes" if r.completed else f"no ({r.reason})"
            console.result(
                f"{r.track:<10} {r.method:<7} {r.lighting:<9} {done:<16} {r.mean_speed:.4f} m/s  "
                f"{r.max_offset * 1000:5.0f} mm"
            )
        console.result()
        console.result("per-frame cost at 320x200 (median), against Pixy's 20 ms frame:")
        for name, us in report.costs_us.items():
            console.result(f"  {name:<34} {format_time_us(us):>8} = {us / PIXY_FRAME_BUDGET_US:.2%}")
    over = ""
    if report.sweep:
        over_seeds = completed + sum(r.completed for r in report.sweep)
        over = f", {over_seeds} of {len(report.runs) + len(report.sweep)} over {args.seeds} seeds"
    console.info(
        f"wrote {os.path.join(folder, 'report.md')} and {len(report.files) - 1} figures; "
        f"{completed} of {len(report.runs)} runs completed with seed {args.seed}{over} "
        f"({time.perf_counter() - started:.0f} s)"
    )
    return 0
