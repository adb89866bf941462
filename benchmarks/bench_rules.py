"""What Pixy's block rules cost: ``Pipeline(rules="pixy")`` against ``rules="exact"`` in the same run.

Run ``python benchmarks/bench_rules.py`` (about half a minute); ``--help``
lists the options.

Data flow::

    photograph --16 crops shifted by a few px, each resized (INTER_AREA)--> frames (default 320x200)
    per photograph: Pipeline(signatures, max_blocks=None, rules="pixy") and the same with rules="exact"
        --frames in turn, the two pipelines' calls alternating (which one goes first
          alternates too), after warm-up--> perf_counter_ns per call
        -> medians of each, and the median of the per-pair differences and ratios
    the rules stage alone: BlockRules.apply on each frame's exact blobs (find_blobs), frames in turn
    -> a markdown table on stdout (or one JSON object per line with --json)

Why 16 different frames in turn: a CPU's branch predictor learns a frame
processed over and over; a camera never shows the same frame twice. Why
alternate: the machine is a shared VM whose speed drifts, and neighbouring
calls see the same drift, so the per-pair difference is the stable figure.
The firmware's own note on the stage: "about 200 us, or 1 % of frame period"
on its 204 MHz M4 (blobs.cpp; ../shared/spec/pixy1-firmware.md §7).
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import json
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import machine_info  # benchmarks/machine_info.py
import numpy as np

import pyxy
from pyxy import sample
from pyxy.rules import BlockRules

HERE = Path(__file__).parent
PIXY_FRAME_US = 20_000.0  # Pixy: 50 frames per second
#: Broad signatures on the rocket photograph: many blobs close together, a heavy case for the rules.
WIDE = pyxy.SignatureSet(
    {
        1: pyxy.Signature(hue=(0, 30), saturation=(80, 255), label="warm"),
        2: pyxy.Signature(hue=(140, 200), saturation=(30, 255), label="blue"),
        3: pyxy.Signature(hue=(10, 40), saturation=(40, 255), label="orange"),
    }
)


@dataclass
class Photo:
    name: str
    image: np.ndarray
    signatures: pyxy.SignatureSet


def photos() -> list[Photo]:
    rocket = cv2.cvtColor(cv2.imread(str(HERE.parent / "tests" / "data" / "rocket.jpg")), cv2.COLOR_BGR2RGB)
    return [
        Photo("astronaut, its 3 signatures", sample.astronaut(), sample.astronaut_signatures()),
        Photo("astronaut, 3 broad signatures", sample.astronaut(), WIDE),
        Photo("rocket, 3 broad signatures", rocket, WIDE),
    ]


def frames(image: np.ndarray, size: tuple[int, int], n: int = 16) -> list[np.ndarray]:
    """``n`` crops of ``image`` shifted by a few pixels, each resized to ``size``."""
    height, width = image.shape[:2]
    crop_w, crop_h = width - 48, height - 30
    return [
        np.ascontiguousarray(
            cv2.resize(image[(2 * i) % 30 : (2 * i) % 30 + crop_h, (3 * i) % 48 : (3 * i) % 48 + crop_w], size,
                       interpolation=cv2.INTER_AREA)
        )
        for i in range(n)
    ]  # fmt: skip


def measure(photo: Photo, size: tuple[int, int], rounds: int) -> dict[str, Any]:
    shots = frames(photo.image, size)
    pixy = pyxy.Pipeline(photo.signatures, max_blocks=None, rules="pixy")
    exact = pyxy.Pipeline(photo.signatures, max_blocks=None, rules="exact")
    for frame in shots:  # warm-up (and compile, if the cache is cold)
        pixy.process(frame)
        exact.process(frame)
    pixy_ns: list[int] = []
    exact_ns: list[int] = []
    for r in range(rounds):
        for frame in shots:
            first, second = (pixy, exact) if r % 2 == 0 else (exact, pixy)
            t0 = time.perf_counter_ns()
            first.process(frame)
            t1 = time.perf_counter_ns()
            second.process(frame)
            t2 = time.perf_counter_ns()
            a, b = (t1 - t0, t2 - t1) if r % 2 == 0 else (t2 - t1, t1 - t0)
            pixy_ns.append(a)
            exact_ns.append(b)
    # The stage alone, on each frame's exact blobs.
    rules = BlockRules(min_area=pixy.min_area)
    raws = [exact.find_blobs(frame) for frame in shots]
    stage_ns: list[int] = []
    for _ in range(rounds):
        for raw in raws:
            t0 = time.perf_counter_ns()
            rules.apply(raw, size[0], size[1])
            stage_ns.append(time.perf_counter_ns() - t0)
    diffs = [a - b for a, b in zip(pixy_ns, exact_ns, strict=True)]
    ratios = [a / b for a, b in zip(pixy_ns, exact_ns, strict=True)]
    return {
        "type": "rules",
        "photo": photo.name,
        "frame": f"{size[0]}x{size[1]}",
        "calls": len(pixy_ns),
        "blobs_per_frame": round(float(np.mean([len(raw) for raw in raws])), 1),
        "exact_blocks_per_frame": round(float(np.mean([len(exact.process(f)) for f in shots])), 1),
        "pixy_blocks_per_frame": round(float(np.mean([len(pixy.process(f)) for f in shots])), 1),
        "exact_us": round(statistics.median(exact_ns) / 1000, 1),
        "pixy_us": round(statistics.median(pixy_ns) / 1000, 1),
        "difference_us": round(statistics.median(diffs) / 1000, 2),
        "ratio": round(statistics.median(ratios), 3),
        "stage_us": round(statistics.median(stage_ns) / 1000, 2),
        "stage_share_of_pixy_frame": round(statistics.median(stage_ns) / 1000 / PIXY_FRAME_US, 5),
    }


def _size(text: str) -> tuple[int, int]:
    width, _, height = text.lower().partition("x")
    return int(width), int(height)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=40, help="passes over the 16 frames (default 40)")
    parser.add_argument(
        "--sizes", type=_size, nargs="+", default=[(320, 200)], metavar="WxH", help="frame sizes (default 320x200)"
    )
    parser.add_argument("--json", action="store_true", help="one JSON object per line instead of a table")
    args = parser.parse_args(argv)
    info = machine_info.describe("bench_rules.py")
    records = [measure(photo, size, args.rounds) for size in args.sizes for photo in photos()]
    if args.json:
        for record in [info, *records]:
            print(json.dumps(record))
        return 0
    print("# Pixy's block rules: Pipeline(rules='pixy') against rules='exact'\n")
    print(f"Machine: {machine_info.summary(info)}; one thread.\n")
    print(
        f"Medians over 16 different frames in turn (shifted crops) x {args.rounds} rounds after warm-up, the two "
        "pipelines' calls alternating. 'rules cost' is the median of the per-pair differences; 'stage alone' "
        "times BlockRules.apply on the frames' exact blobs.\n"
    )
    print(
        "| photo | frame | blobs | blocks exact / pixy | exact | pixy | rules cost | pixy / exact | stage alone "
        "| stage / Pixy's 20 ms |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in records:
        print(
            f"| {r['photo']} | {r['frame']} | {r['blobs_per_frame']} | {r['exact_blocks_per_frame']} / "
            f"{r['pixy_blocks_per_frame']} | {r['exact_us']} us | {r['pixy_us']} us | {r['difference_us']} us | "
            f"{r['ratio']:.3f} | {r['stage_us']} us | {100 * r['stage_share_of_pixy_frame']:.3f}% |"
        )
    print(f"\nCommand: {info['command']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
