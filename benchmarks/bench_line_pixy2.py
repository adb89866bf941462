"""Benchmark pyxy.line.pixy2: edge scans + grid (the numba kernel) and the whole line tracker, per frame.

Run ``python benchmarks/bench_line_pixy2.py`` (about 20 s); ``--json`` prints
one JSON object per scene. The issue's bar: scans and grid of a 636x104
green plane in at most 1 ms on one core.

Data flow::

    scene: a Y junction, a line with a barcode beside it, a curve, and a
        photograph (the astronaut, as a green plane: thousands of edges, a
        worst case for the later stages), 16 frames each shifted by a few
        columns (a camera never shows the same frame twice)
    scan_frame(plane, ...)          --perf_counter_ns, frames in turn--> median
    LineTracker().process_green     --the same frames, one tracker--> median,
                                      and the features it found per frame
    -> a markdown table on stdout, the machine named above it

Figures are medians after a warm-up of 50 frames (numba compiled and cached).
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import machine_info  # benchmarks/machine_info.py
import numpy as np

from pyxy.line import pixy2
from pyxy.line._pixy2_kernels import MAX_CANDIDATES, MAX_H_EDGES, MAX_V_EDGES, scan_frame

BUDGET_US = 1000.0  # issue 20: scans and grid at most 1 ms
ASTRONAUT = Path(pixy2.__file__).parent.parent / "data" / "astronaut.png"


def _band(plane: np.ndarray, a: tuple[float, float], b: tuple[float, float], width: float) -> None:
    (x0, y0), (x1, y1) = a, b
    cols = np.arange(plane.shape[1]) + 0.5
    for r in range(plane.shape[0]):
        gy = (r + 0.5) / 2
        if min(y0, y1) <= gy <= max(y0, y1):
            cx = (x0 + (gy - y0) / (y1 - y0) * (x1 - x0)) * 8
            plane[r, np.abs(cols - cx) < width / 2] = 30


def scenes() -> dict[str, np.ndarray]:
    y = np.full(pixy2.GREEN_SHAPE, 200, np.uint8)
    _band(y, (40.5, 52), (40.5, 24.5), 24)
    _band(y, (40.5, 24.5), (14.5, -0.5), 24)
    _band(y, (40.5, 24.5), (66.5, -0.5), 24)
    code = np.full(pixy2.GREEN_SHAPE, 200, np.uint8)
    _band(code, (20.5, 52), (22.5, 0), 20)
    col = 300
    for w, dark in zip((8, 8, 8, 20, 20, 8, 8), (1, 0, 1, 0, 1, 0, 1), strict=True):
        if dark:
            code[50:58, col : col + w] = 30
        col += w
    curve = np.full(pixy2.GREEN_SHAPE, 200, np.uint8)
    cols = np.arange(636)
    for r in range(104):
        cx = 320 + 160 * np.sin(r / 104 * np.pi)
        curve[r, np.abs(cols - cx) < 12] = 30
    out = {"Y junction": y, "line + barcode": code, "curve": curve}
    bgr = cv2.imread(str(ASTRONAUT), cv2.IMREAD_COLOR)
    if bgr is not None:
        out["photograph"] = pixy2.green_plane(bgr)
    return out


def shifted(plane: np.ndarray, n: int = 16) -> list[np.ndarray]:
    return [np.ascontiguousarray(np.roll(plane, k % 5 - 2, axis=1)) for k in range(n)]


def median_us(fn: Callable[[np.ndarray], object], frames: list[np.ndarray], rounds: int) -> float:
    for k in range(50):
        fn(frames[k % len(frames)])
    times = []
    for k in range(rounds):
        frame = frames[k % len(frames)]
        t0 = time.perf_counter_ns()
        fn(frame)
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) / 1000


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=400, help="timed frames per scene (default 400)")
    parser.add_argument("--json", action="store_true", help="one JSON object per scene")
    args = parser.parse_args(argv)
    p = pixy2.LineParams()
    grid = np.zeros(79 * 52 + 8, np.uint16)
    hedges = np.zeros((104, MAX_H_EDGES), np.uint16)
    hcount = np.zeros(104, np.int32)
    vedges = np.zeros((104, MAX_V_EDGES), np.uint16)
    vcount = np.zeros(104, np.int32)
    cand = np.zeros((MAX_CANDIDATES, 4), np.int32)

    def kernel(plane: np.ndarray) -> object:
        args_ = (p.edge_distance, p.edge_threshold, p.min_line_width, p.max_line_width, False)
        return scan_frame(plane, *args_, grid, hedges, hcount, vedges, vcount, cand)

    rows = []
    for name, plane in scenes().items():
        frames = shifted(plane)
        scan = median_us(kernel, frames, args.rounds)
        tracker = pixy2.LineTracker()
        whole = median_us(tracker.process_green, frames, args.rounds)
        f = tracker.process_green(frames[0])
        edges = int(tracker.hcount.sum() + tracker.vcount.sum())
        rows.append(
            {
                "scene": name,
                "edges": edges,
                "vectors": len(f.vectors),
                "intersections": len(f.intersections),
                "barcodes": len(f.barcodes),
                "scan_grid_us": round(scan, 1),
                "tracker_us": round(whole, 1),
            }
        )
    if args.json:
        for row in rows:
            print(json.dumps(row))
        return 0
    info = machine_info.summary(machine_info.describe("bench_line_pixy2.py"))
    print(f"Machine: {info}; one thread; medians of {args.rounds} frames after 50 warm-up frames.")
    print(f"Budget: scans + grid <= {BUDGET_US:.0f} us (issue 20); Pixy2 runs line mode at 60 fps (16.4 ms a frame).")
    print()
    print("| scene | edges | vectors | intersections | barcodes | scans + grid | whole tracker |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(
            f"| {r['scene']} | {r['edges']} | {r['vectors']} | {r['intersections']} | {r['barcodes']} "
            f"| {r['scan_grid_us']} µs | {r['tracker_us']} µs |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
