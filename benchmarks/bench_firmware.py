"""Benchmark pyxy.firmware.Pipeline.process_bayer: one 640x400 Bayer frame -> the blocks Pixy 2.0.19 reports.

Run ``python benchmarks/bench_firmware.py`` (about a minute); ``--help``
lists the options. The issue's bar: at most 200 us per frame on this machine.

Data flow::

    scene (a photograph or a synthetic image) --16 crops shifted by a few px-->
        mosaic -> 16 different 640x400 Bayer frames
    signatures taught on the scene with teach_region (as in PixyMon)
    Pipeline(signatures).process_bayer(frame), frames in turn, after warm-up
        -> perf_counter_ns per call -> median, and the median of each stage
           (M0: Qvals, M4: blobs) from Pipeline.last_timing_us
    beside it, the same frames through pyxy's own HS Pipeline (RGB 640x400),
        calls alternating with the firmware ones
    subprocesses with a fresh, then a warm NUMBA_CACHE_DIR: import, Pipeline(),
        first process_bayer -> start-up times
    -> markdown tables on stdout (or one JSON object per line with --json)

Why 16 different frames in turn: a CPU's branch predictor learns the exact
branch pattern of a frame processed over and over, which made the same
frame up to 2x faster than a stream of different ones; a camera never
shows the same frame twice. Why alternate with the HS pipeline: the
machine is a shared VM whose speed drifts; the ratio of neighbouring calls
is robust to that.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Any

import cv2
import machine_info  # benchmarks/machine_info.py
import numpy as np

import pyxy
from pyxy import firmware as fw
from pyxy import sample

BUDGET_US = 200.0  # issue 9
PIXY_FRAME_US = 20_000.0  # Pixy: 50 frames per second


@dataclass
class Scene:
    """16 Bayer frames, their RGB originals, and signatures taught on the first one."""

    name: str
    rgb: list[np.ndarray]
    bayer: list[np.ndarray]
    signatures: dict[int, fw.FirmwareSignature]
    hs: pyxy.SignatureSet


def _frames(image: np.ndarray, n: int = 16) -> tuple[list[np.ndarray], list[np.ndarray]]:
    big = cv2.resize(image, (704, 448), interpolation=cv2.INTER_AREA)
    rgb = [
        np.ascontiguousarray(big[(3 * i) % 48 : (3 * i) % 48 + 400, (5 * i) % 64 : (5 * i) % 64 + 640])
        for i in range(n)
    ]
    return rgb, [fw.mosaic(f) for f in rgb]


def _hs_of(signatures: dict[int, fw.FirmwareSignature]) -> pyxy.SignatureSet:
    return pyxy.SignatureSet({s: fw.to_hs_signature(sig) for s, sig in signatures.items()})


def astronaut_scene() -> Scene:
    """The bundled photograph; the suit, a flag stripe and the canton taught as in PixyMon (8x8 boxes)."""
    rgb, bayer = _frames(sample.astronaut())
    raw = fw.teach_frame(bayer[0])
    sigs = {
        1: fw.teach_region(raw, (60, 132, 8, 8)),  # orange suit
        2: fw.teach_region(raw, (0, 99, 8, 8)),  # flag red
        3: fw.teach_region(raw, (11, 31, 8, 8)),  # blue canton
    }
    return Scene("astronaut photo, 3 taught signatures", rgb, bayer, sigs, _hs_of(sigs))


def balls_scene() -> Scene:
    """Six coloured discs on a grey table with sensor noise; three colours taught."""
    rng = np.random.default_rng(2)
    img = np.full((448, 704, 3), 110.0)
    colours = [(210, 50, 40), (40, 160, 60), (40, 70, 200)]
    for i, (cx, cy) in enumerate([(120, 140), (330, 120), (560, 160), (200, 330), (430, 320), (620, 360)]):
        cv2.circle(img, (cx, cy), 45, colours[i % 3], -1)
    img += rng.normal(0, 5, img.shape)
    image = np.clip(img, 0, 255).astype(np.uint8)
    rgb, bayer = _frames(image)
    raw = fw.teach_frame(fw.mosaic(np.ascontiguousarray(image[:400, :640])))
    sigs = {
        s + 1: fw.teach_point(raw, (cx // 2, cy // 2))
        for s, (cx, cy) in enumerate([(120, 140), (330, 120), (560, 160)])
    }
    return Scene("synthetic: 6 discs, 3 colours (button teach)", rgb, bayer, sigs, _hs_of(sigs))


def dense_scene() -> Scene:
    """The photograph with a deliberately broad signature that covers half the frame (a heavy frame)."""
    rgb, bayer = _frames(sample.astronaut())
    raw = fw.teach_frame(bayer[0])
    sigs = {
        1: fw.teach_region(raw, (150, 40, 12, 12)),
        2: fw.teach_region(raw, (60, 150, 10, 10), type=1),
        3: fw.teach_region(raw, (250, 100, 8, 8), type=1),
    }
    return Scene("astronaut, broad signatures (~14k Qvals)", rgb, bayer, sigs, _hs_of(sigs))


def median_us(samples: list[int]) -> float:
    return statistics.median(samples) / 1000


def measure(scene: Scene, rounds: int) -> dict[str, Any]:
    pipeline = fw.Pipeline(scene.signatures)
    hs = pyxy.Pipeline(scene.hs, max_blocks=None)
    for b, r in zip(scene.bayer, scene.rgb, strict=True):  # warm-up (and compile, if the cache is cold)
        pipeline.process_bayer(b)
        hs.process(r)
    # Alone: the firmware pipeline on the frames in turn (the figure the bar is about).
    fw_ns: list[int] = []
    m0: list[float] = []
    m4: list[float] = []
    for _ in range(rounds):
        for b in scene.bayer:
            t0 = time.perf_counter_ns()
            pipeline.process_bayer(b)
            fw_ns.append(time.perf_counter_ns() - t0)
            m0.append(pipeline.last_timing_us["scan"])
            m4.append(pipeline.last_timing_us["blobs"])
    # Beside the HS pipeline, calls alternating: the ratio is robust to the VM's drift
    # (each one also runs with the other's data in the caches, so both are slower here).
    pair_fw: list[int] = []
    hs_ns: list[int] = []
    ratios: list[float] = []
    for _ in range(max(1, rounds // 2)):
        for b, r in zip(scene.bayer, scene.rgb, strict=True):
            t0 = time.perf_counter_ns()
            pipeline.process_bayer(b)
            t1 = time.perf_counter_ns()
            hs.process(r)
            t2 = time.perf_counter_ns()
            pair_fw.append(t1 - t0)
            hs_ns.append(t2 - t1)
            ratios.append((t2 - t1) / (t1 - t0))
    qvals = [len(pipeline.qvals(b)) - 201 for b in scene.bayer]
    blocks = [len(pipeline.process_bayer(b)) for b in scene.bayer]
    return {
        "type": "frame",
        "scene": scene.name,
        "frames": len(scene.bayer),
        "calls": len(fw_ns),
        "qvals_per_frame": round(float(np.mean(qvals))),
        "blocks_per_frame": round(float(np.mean(blocks)), 1),
        "process_bayer_us": round(median_us(fw_ns), 1),
        "m0_qvals_us": round(statistics.median(m0), 1),
        "m4_blobs_us": round(statistics.median(m4), 1),
        "interleaved_process_bayer_us": round(median_us(pair_fw), 1),
        "hs_pipeline_us": round(median_us(hs_ns), 1),
        "hs_over_firmware": round(statistics.median(ratios), 2),
        "budget_us": BUDGET_US,
        "within_budget": median_us(fw_ns) <= BUDGET_US,
    }


_STARTUP = """
import time
t0 = time.perf_counter()
import numpy as np
from pyxy import firmware as fw
t1 = time.perf_counter()
sig = fw.FirmwareSignature(10351, 12371, 11360, -3883, -2867, -3374)
p = fw.Pipeline({1: sig})
bayer = np.zeros((400, 640), np.uint8)
t2 = time.perf_counter()
p.process_bayer(bayer)
t3 = time.perf_counter()
p.process_bayer(bayer)
t4 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2, t4 - t3)
"""


def startup() -> list[dict[str, Any]]:
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold cache (compiles)", "warm cache"):
            out = subprocess.run([sys.executable, "-c", _STARTUP], env=env, capture_output=True, text=True, check=True)
            imp, make, first, second = (float(v) for v in out.stdout.split())
            rows.append({
                "type": "startup",
                "numba_cache": label,
                "import_s": round(imp, 2),
                "pipeline_s": round(make, 3),
                "first_frame_s": round(first, 2),
                "second_frame_us": round(second * 1e6),
            })  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=(__doc__ or "").splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--rounds", type=int, default=20, help="passes over the 16 frames of each scene (default 20)")
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="measure each scene this many times and keep the fastest median (default 3)",
    )
    parser.add_argument("--no-startup", action="store_true", help="skip the start-up (numba compile) measurement")
    parser.add_argument("--json", action="store_true", help="one JSON object per line instead of tables")
    args = parser.parse_args(argv)

    info = machine_info.describe("bench_firmware.py", firmware=fw.FIRMWARE_VERSION)
    rows = []
    for scene in (astronaut_scene(), balls_scene(), dense_scene()):
        # The VM is shared: keep the repeat with the fastest median (the least disturbed one).
        rows.append(min((measure(scene, args.rounds) for _ in range(max(1, args.repeats))), key=_frame_us))
    starts = [] if args.no_startup else startup()
    if args.json:
        for obj in [info, *rows, *starts]:
            print(json.dumps(obj))
        return 0

    print(f"# pyxy.firmware: Pixy {fw.FIRMWARE_VERSION} colour pipeline, one 640x400 Bayer frame\n")
    print(f"Machine: {machine_info.summary(info)}; one thread.\n")
    print(
        f"Medians over 16 different frames in turn (shifted crops) x {args.rounds} rounds, after warm-up; "
        f"the fastest of {args.repeats} such medians. Bar: {BUDGET_US:.0f} us per frame (issue 9); "
        f"Pixy itself has {PIXY_FRAME_US / 1000:.0f} ms.\n"
    )
    print(
        "| scene | Qvals/frame | blocks/frame | process_bayer | scan (M0 + segments) | blobs (M4) | <= 200 us "
        "| alternating with the HS pipeline: firmware / pyxy HS Pipeline (RGB) |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | :---: | ---: |")
    for r in rows:
        print(
            f"| {r['scene']} | {r['qvals_per_frame']} | {r['blocks_per_frame']} | {r['process_bayer_us']:.0f} us | "
            f"{r['m0_qvals_us']:.0f} us | {r['m4_blobs_us']:.0f} us | {'yes' if r['within_budget'] else 'no'} | "
            f"{r['interleaved_process_bayer_us']:.0f} us / {r['hs_pipeline_us']:.0f} us "
            f"(HS {r['hs_over_firmware']:.2f}x slower) |"
        )
    if starts:
        print("\n| start-up | import pyxy.firmware | Pipeline() | first frame | second frame |")
        print("| --- | ---: | ---: | ---: | ---: |")
        for s in starts:
            print(
                f"| {s['numba_cache']} | {s['import_s']:.2f} s | {s['pipeline_s'] * 1000:.0f} ms | "
                f"{s['first_frame_s']:.2f} s | {s['second_frame_us']} us |"
            )
    given = list(sys.argv[1:] if argv is None else argv)
    print(f"\nCommand: python benchmarks/bench_firmware.py {' '.join(given)}".rstrip())
    return 0


def _frame_us(row: dict[str, Any]) -> float:
    return float(row["process_bayer_us"])


if __name__ == "__main__":
    sys.exit(main())
