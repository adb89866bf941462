"""What colour codes cost on frames crowded with colour-code patches, and the every-pair code they replaced.

Run ``python benchmarks/bench_colorcodes.py`` (about a minute; ``--quadratic``
adds the previous every-pair code, about a minute more per case at the
default sizes); ``--help`` lists the options.

Data flow::

    scene (5 px red and blue squares; red and blue noise; the astronaut) at each size
    Pipeline(codes, rules="exact", max_blocks=None) and the same with color_codes="disabled"
        --calls alternating, after warm-up--> perf_counter_ns per call -> medians
    the stage alone: combine_color_codes on the frame's exact blobs (find_blobs)
        --grid (pyxy.colorcodes now) and, with --quadratic, every pair (the code before)--> times
    -> a markdown table on stdout (or one JSON object per line with --json)

The squares are the worst case the robustness campaign found: every blob is
a colour-code patch within the distance of four others, so the previous
code compared 83,000 boxes with each other on a 1920 x 1080 frame (35 s a
frame). ``rules="exact"`` because Pixy's block rules merge same-signature
boxes within 7 px first, which leaves few patches in these scenes; with the
exact blobs every patch reaches the colour-code stage.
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
from typing import Any

import machine_info  # benchmarks/machine_info.py
import numpy as np

import pyxy
from pyxy import colorcodes, sample

#: Red and blue colour-code signatures (the squares' colours).
CODES = pyxy.SignatureSet(
    {
        1: pyxy.Signature(hue=(245, 10), saturation=(120, 255), color_code=True, label="red"),
        2: pyxy.Signature(hue=(160, 185), saturation=(120, 255), color_code=True, label="blue"),
    }
)


def squares(width: int, height: int, side: int = 5) -> np.ndarray:
    """A checkerboard of ``side`` px red and blue squares."""
    yy, xx = np.mgrid[0:height, 0:width]
    frame = np.empty((height, width, 3), np.uint8)
    frame[(yy // side + xx // side) % 2 == 0] = (230, 30, 30)
    frame[(yy // side + xx // side) % 2 == 1] = (30, 30, 230)
    return frame


def noise(width: int, height: int) -> np.ndarray:
    """Each pixel red or blue at random (a fixed seed): thousands of ragged patches."""
    pick = np.random.default_rng(1).random((height, width)) < 0.5
    return np.array([(230, 30, 30), (30, 30, 230)], np.uint8)[pick.astype(np.intp)]


def astronaut(width: int, height: int) -> np.ndarray:
    import cv2

    return np.ascontiguousarray(cv2.resize(sample.astronaut(), (width, height), interpolation=cv2.INTER_AREA))


SCENES: dict[str, Callable[[int, int], np.ndarray]] = {"squares": squares, "noise": noise, "astronaut": astronaut}


def quadratic_combine(raw: np.ndarray, cc: frozenset[int], distance: int) -> None:
    """The previous code's stage: every candidate box compared with every other (chunks of 512), groups in Python."""
    candidates = raw[np.isin(raw["signature"], np.fromiter(cc, np.int64))]
    boxes = np.stack([candidates[f].astype(np.int64) for f in ("left", "top", "right", "bottom")], axis=1)
    left, top, right, bottom = boxes.T
    pairs: list[tuple[int, int]] = []
    for start in range(0, len(boxes), 512):
        sl = slice(start, start + 512)
        l0, t0, r0, b0 = left[sl, None], top[sl, None], right[sl, None], bottom[sl, None]
        overlap_x = (l0 <= right) & (left <= r0)
        overlap_y = (t0 <= bottom) & (top <= b0)
        gap_x = np.maximum(left - r0, l0 - right)
        gap_y = np.maximum(top - b0, t0 - bottom)
        ii, jj = np.nonzero((overlap_x & (gap_y <= distance)) | (overlap_y & (gap_x <= distance)))
        ii = ii + start
        keep = ii < jj
        pairs.extend(zip(ii[keep].tolist(), jj[keep].tolist(), strict=True))
    parent = list(range(len(boxes)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in pairs:
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    members: dict[int, list[int]] = {}
    for i in range(len(boxes)):
        members.setdefault(find(i), []).append(i)
    for group in members.values():
        if len(group) >= 2:
            colorcodes._code_row(candidates, np.array(group))


def _median_ns(call: Callable[[], object], rounds: int) -> float:
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter_ns()
        call()
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times)


def measure(scene: str, size: tuple[int, int], rounds: int, quadratic: bool) -> dict[str, Any]:
    frame = SCENES[scene](*size)
    codes = pyxy.Pipeline(CODES, rules="exact", max_blocks=None)
    plain = pyxy.Pipeline(CODES, rules="exact", max_blocks=None, color_codes="disabled")
    codes.process(frame)  # warm-up (and compile, if the cache is cold)
    plain.process(frame)
    with_ns: list[int] = []
    without_ns: list[int] = []
    for r in range(rounds):
        first, second = (codes, plain) if r % 2 == 0 else (plain, codes)
        t0 = time.perf_counter_ns()
        first.process(frame)
        t1 = time.perf_counter_ns()
        second.process(frame)
        t2 = time.perf_counter_ns()
        with_ns.append(t1 - t0 if r % 2 == 0 else t2 - t1)
        without_ns.append(t2 - t1 if r % 2 == 0 else t1 - t0)
    raw = codes.find_blobs(frame)
    cc = frozenset({1, 2})
    stage_ns = _median_ns(lambda: colorcodes.combine_color_codes(raw, cc, "enabled", 8), rounds)
    record: dict[str, Any] = {
        "type": "colorcodes",
        "scene": scene,
        "frame": f"{size[0]}x{size[1]}",
        "blobs": len(raw),
        "code_blocks": int((codes.process(frame).array["signature"] > 7).sum()),
        "with_codes_ms": round(statistics.median(with_ns) / 1e6, 2),
        "codes_disabled_ms": round(statistics.median(without_ns) / 1e6, 2),
        "stage_ms": round(stage_ns / 1e6, 2),
        "quadratic_stage_ms": None,
    }
    if quadratic:
        record["quadratic_stage_ms"] = round(_median_ns(lambda: quadratic_combine(raw, cc, 8), 1) / 1e6, 1)
    return record


def _size(text: str) -> tuple[int, int]:
    width, _, height = text.lower().partition("x")
    return int(width), int(height)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=10, help="calls per pipeline (default 10)")
    parser.add_argument(
        "--sizes", type=_size, nargs="+", default=[(640, 480), (1920, 1080)], metavar="WxH",
        help="frame sizes (default 640x480 1920x1080)",
    )  # fmt: skip
    parser.add_argument(
        "--scenes", nargs="+", choices=sorted(SCENES), default=list(SCENES), help="scenes (default all)"
    )
    parser.add_argument("--quadratic", action="store_true", help="also time the previous every-pair stage, once")
    parser.add_argument("--json", action="store_true", help="one JSON object per line instead of a table")
    args = parser.parse_args(argv)
    info = machine_info.describe("bench_colorcodes.py")
    records = [measure(scene, size, args.rounds, args.quadratic) for size in args.sizes for scene in args.scenes]
    if args.json:
        for record in [info, *records]:
            print(json.dumps(record))
        return 0
    print("# Colour codes on crowded frames: Pipeline(rules='exact', max_blocks=None), codes on and off\n")
    print(f"Machine: {machine_info.summary(info)}; one thread.\n")
    print(
        f"Medians of {args.rounds} calls after warm-up, the two pipelines' calls alternating. 'stage' times "
        "combine_color_codes alone on the frame's exact blobs; 'every pair' is the code before the grid (one call).\n"
    )
    print("| scene | frame | blobs | code blocks | codes on | codes off | stage | stage, every pair |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in records:
        old = "-" if r["quadratic_stage_ms"] is None else f"{r['quadratic_stage_ms']} ms"
        print(
            f"| {r['scene']} | {r['frame']} | {r['blobs']} | {r['code_blocks']} | {r['with_codes_ms']} ms | "
            f"{r['codes_disabled_ms']} ms | {r['stage_ms']} ms | {old} |"
        )
    print(f"\nCommand: {info['command']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
