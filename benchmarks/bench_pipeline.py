"""Benchmark pyxy's Pipeline against the obvious OpenCV pipeline, one thread each.

Run ``python benchmarks/bench_pipeline.py`` (about 1-2 minutes); ``--help``
lists the options.

Data flow::

    astronaut.png (pyxy.sample) --resize--> one RGB frame per --sizes entry
        (INTER_AREA along an axis that shrinks, INTER_CUBIC along one that grows)
    per frame: warm-up, then calls alternating between
        pyxy:   Pipeline(signatures, min_run=1, max_blocks=None).process(frame)
        OpenCV: cvtColor(RGB2HSV_FULL) once; per signature inRange (two OR-ed
                for a hue range that wraps through 0), connectedComponentsWithStats
                (connectivity 4); then area >= 20 and a sort by area
        -> perf_counter_ns per call -> medians, and the median of per-pair ratios
    per frame, when native/ is built: the same Pipeline on the numba and the
        native (C) backend, interleaved too -> the native column
    subprocesses with a fresh NUMBA_CACHE_DIR, then with it populated:
        import pyxy, Pipeline(...), first and second process(frame) -> start-up table
    -> markdown tables on stdout (or, with --json, one JSON object per line)

Why interleaved: the machine is a shared VM whose speed drifts by up to 2x
between (and within) runs. Alternating the two contenders call by call, and
taking the median of the per-pair ratios, makes the speed-up robust to drift
even when the absolute times are not.

Fairness: with ``min_run=1`` pyxy computes exactly the peer's result (the
4-connected components of each signature's mask with area >= 20, the lowest
slot winning a pixel two signatures accept), and the table checks that the two
block lists are identical. Pixy's own noise filter (``min_run=2``, the
Pipeline default) does strictly less assembly work; ``--min-run 2`` measures it.
The peer masks pixels already taken by lower slots only when two signatures
can accept the same colour; the astronaut signatures cannot, so it skips that.
"""

from __future__ import annotations

import os

# numba may start one thread per core, for the band-parallel section only
# (Pipeline(threads=2)); every other pyxy measurement uses threads=1, which
# runs no numba threads at all. Set before numba is imported (pyxy imports it).
os.environ["NUMBA_NUM_THREADS"] = str(os.cpu_count() or 1)

import argparse
import gc
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numba
import numpy as np

import pyxy
from pyxy import _backend, native, sample

cv2.setNumThreads(1)

PIXY_FRAME_BUDGET_NS = 20_000_000
DEFAULT_SIZES = "320x200,640x400,1920x1080,3840x2160"
#: Seconds of interleaved timing per frame size when --repeat is not given.
TIME_PER_SIZE_S = 7.0
MIN_REPEATS, MAX_REPEATS = 21, 2000
WARMUP = 5


# --------------------------------------------------------------------------- frames


def parse_sizes(text: str) -> list[tuple[int, int]]:
    """``"320x200,640x400"`` -> ``[(320, 200), (640, 400)]`` (width, height)."""
    sizes = []
    for item in text.replace(",", " ").split():
        try:
            w, h = (int(v) for v in item.lower().split("x"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"sizes are WIDTHxHEIGHT, e.g. 320x200; got {item!r}") from None
        if w < 1 or h < 1:
            raise argparse.ArgumentTypeError(f"sizes must be positive, got {item!r}")
        sizes.append((w, h))
    if not sizes:
        raise argparse.ArgumentTypeError("give at least one size, e.g. 320x200")
    return sizes


def resize(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """Resize with INTER_AREA along an axis that shrinks and INTER_CUBIC along one that grows."""

    def interp(new: int, old: int) -> int:
        return cv2.INTER_AREA if new < old else cv2.INTER_CUBIC

    rows, cols = image.shape[:2]
    if (width - cols) * (height - rows) < 0:  # one axis shrinks, the other grows: one axis at a time
        out = cv2.resize(image, (width, rows), interpolation=interp(width, cols))
        out = cv2.resize(out, (width, height), interpolation=interp(height, rows))
    else:
        shrink = width < cols or height < rows
        out = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_CUBIC)
    return np.ascontiguousarray(out)


# --------------------------------------------------------------------------- the peer


STAT_COLUMNS = [cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT, cv2.CC_STAT_AREA]


class OpenCVPipeline:
    """The OpenCV equivalent of pyxy's pipeline, written as an OpenCV user would.

    Parameters
    ----------
    signatures:
        The :class:`pyxy.SignatureSet` to track (enabled signatures only).
    min_area:
        Components with fewer pixels are dropped.

    ``__call__(frame)`` returns an ``int64[n, 6]`` array of
    ``(signature, left, top, width, height, area)``, largest area first.
    """

    def __init__(self, signatures: pyxy.SignatureSet, min_area: int = 20) -> None:
        self.min_area = min_area
        self.ranges: list[tuple[int, list[tuple[np.ndarray, np.ndarray]]]] = []
        for slot, sig in signatures.enabled_items():
            (h0, h1), (s0, s1), (v0, v1) = sig.hue, sig.saturation, sig.value
            if h0 <= h1:
                parts = [((h0, s0, v0), (h1, s1, v1))]
            else:
                parts = [((h0, s0, v0), (255, s1, v1)), ((0, s0, v0), (h1, s1, v1))]
            self.ranges.append((slot, [(np.array(lo, np.uint8), np.array(hi, np.uint8)) for lo, hi in parts]))
        # Masking pixels taken by lower slots only matters if two signatures can accept one colour.
        h, s, v = pyxy.class_tables(signatures)
        bits = [1 << (slot - 1) for slot, _ in self.ranges]
        self.mask_lower = any(
            all(np.any(((t & a) > 0) & ((t & b) > 0)) for t in (h, s, v))
            for i, a in enumerate(bits)
            for b in bits[i + 1 :]
        )

    def __call__(self, frame: np.ndarray) -> np.ndarray:
        hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL)
        taken = None
        found = []
        for slot, parts in self.ranges:
            mask = cv2.inRange(hsv, parts[0][0], parts[0][1])
            if len(parts) == 2:
                mask = cv2.bitwise_or(mask, cv2.inRange(hsv, parts[1][0], parts[1][1]))
            if self.mask_lower:
                if taken is None:
                    taken = mask
                else:
                    mask = cv2.bitwise_and(mask, cv2.bitwise_not(taken))
                    taken = cv2.bitwise_or(taken, mask)
            _, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=4)
            stats = stats[1:]  # label 0 is the background
            keep = stats[stats[:, cv2.CC_STAT_AREA] >= self.min_area]
            rows = np.empty((len(keep), 6), np.int64)
            rows[:, 0] = slot
            rows[:, 1:] = keep[
                :, [cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT, cv2.CC_STAT_AREA]
            ]
            found.append(rows)
        out = np.concatenate(found) if found else np.empty((0, 6), np.int64)
        return out[np.argsort(-out[:, 5], kind="stable")]


def pyxy_rows(blocks: pyxy.Blocks) -> np.ndarray:
    """pyxy blocks as the peer's ``(signature, left, top, width, height, area)`` rows."""
    return np.array([(b.signature, b.left, b.top, b.width, b.height, b.area) for b in blocks], np.int64).reshape(-1, 6)


def same_blocks(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two row arrays hold the same blocks, in any order."""
    if a.shape != b.shape:
        return False
    return bool(np.array_equal(a[np.lexsort(a.T[::-1])], b[np.lexsort(b.T[::-1])]))


# --------------------------------------------------------------------------- timing


@dataclass
class FrameResult:
    """Timings of one frame size; times in ns."""

    width: int
    height: int
    repeats: int
    pyxy_ns: list[int]
    opencv_ns: list[int]
    pyxy_blocks: int
    opencv_blocks: int
    identical: bool
    alone_ns: list[int]
    native_ns: list[int] | None = None  # the native backend, interleaved with ...
    numba_ns: list[int] | None = None  # ... the numba backend (the same Pipeline options)
    native_identical: bool | None = None

    @property
    def native_ratio(self) -> float | None:
        """Median of per-pair ratios native time / numba time (above 1: the C kernel is slower)."""
        if not self.native_ns or not self.numba_ns:
            return None
        return statistics.median(c / n for c, n in zip(self.native_ns, self.numba_ns, strict=True))

    @property
    def alone_median(self) -> float:
        """pyxy called back to back, nothing else between frames (caches stay warm)."""
        return statistics.median(self.alone_ns)

    @property
    def pyxy_median(self) -> float:
        return statistics.median(self.pyxy_ns)

    @property
    def opencv_median(self) -> float:
        return statistics.median(self.opencv_ns)

    @property
    def ratios(self) -> list[float]:
        return [c / p for p, c in zip(self.pyxy_ns, self.opencv_ns, strict=True)]

    @property
    def speedup(self) -> float:
        """Median of per-pair ratios OpenCV / pyxy (robust to drift in machine speed)."""
        return statistics.median(self.ratios)

    @property
    def speedup_iqr(self) -> tuple[float, float]:
        q = statistics.quantiles(self.ratios, n=4)
        return q[0], q[2]

    def record(self) -> dict[str, Any]:
        lo, hi = self.speedup_iqr
        return {
            "type": "frame",
            "frame": f"{self.width}x{self.height}",
            "repeats": self.repeats,
            "pyxy_median_us": round(self.pyxy_median / 1e3, 2),
            "pyxy_alone_median_us": round(self.alone_median / 1e3, 2),
            "opencv_median_us": round(self.opencv_median / 1e3, 2),
            "speedup": round(self.speedup, 3),
            "speedup_iqr": [round(lo, 3), round(hi, 3)],
            "pyxy_budget_share": round(self.pyxy_median / PIXY_FRAME_BUDGET_NS, 5),
            "pyxy_blocks": self.pyxy_blocks,
            "opencv_blocks": self.opencv_blocks,
            "identical_blocks": self.identical,
            "native_median_us": None if not self.native_ns else round(statistics.median(self.native_ns) / 1e3, 2),
            "native_vs_numba_time": None if self.native_ratio is None else round(self.native_ratio, 3),
            "native_identical_blocks": self.native_identical,
        }


def interleaved(
    frame: np.ndarray, a: Callable[[np.ndarray], Any], b: Callable[[np.ndarray], Any], repeats: int | None
) -> tuple[list[int], list[int]]:
    """Time ``a(frame)`` and ``b(frame)`` alternately; which goes first alternates too.

    With ``repeats=None`` the count is chosen from the warm-up so the size
    takes about TIME_PER_SIZE_S seconds.
    """
    clock = time.perf_counter_ns
    t0 = clock()
    for _ in range(WARMUP):
        a(frame)
        b(frame)
    if repeats is None:
        pair = (clock() - t0) / WARMUP
        repeats = int(min(MAX_REPEATS, max(MIN_REPEATS, TIME_PER_SIZE_S * 1e9 / max(pair, 1))))
    ta, tb = [], []
    enabled = gc.isenabled()
    gc.disable()
    try:
        for i in range(repeats):
            if i % 2 == 0:
                s = clock()
                a(frame)
                m = clock()
                b(frame)
                e = clock()
                ta.append(m - s)
                tb.append(e - m)
            else:
                s = clock()
                b(frame)
                m = clock()
                a(frame)
                e = clock()
                tb.append(m - s)
                ta.append(e - m)
    finally:
        if enabled:
            gc.enable()
    return ta, tb


def on_backend(name: _backend.Backend, process: Callable[[np.ndarray], pyxy.Blocks]) -> Callable[[np.ndarray], Any]:
    """``process`` run on backend ``name`` (both contenders pay the same switch, about a microsecond)."""

    def call(frame: np.ndarray) -> pyxy.Blocks:
        with _backend.using(name):
            return process(frame)

    return call


def bench_frame(
    image: np.ndarray,
    size: tuple[int, int],
    sigs: pyxy.SignatureSet,
    min_run: int,
    repeats: int | None,
    with_native: bool = True,
) -> FrameResult:
    frame = resize(image, *size)
    pipeline = pyxy.Pipeline(sigs, min_run=min_run, min_area=20, max_blocks=None)
    peer = OpenCVPipeline(sigs, min_area=20)
    ours, theirs = pyxy_rows(pipeline.process(frame)), peer(frame)
    tp, tc = interleaved(frame, pipeline.process, peer, repeats)
    alone = back_to_back(frame, pipeline.process, max(MIN_REPEATS, len(tp) // 4))
    result = FrameResult(size[0], size[1], len(tp), tp, tc, len(ours), len(theirs), same_blocks(ours, theirs), alone)
    if with_native and native.available():
        numba_call, native_call = on_backend("numba", pipeline.process), on_backend("native", pipeline.process)
        result.native_identical = native_call(frame) == numba_call(frame)
        result.numba_ns, result.native_ns = interleaved(frame, numba_call, native_call, repeats)
    return result


def back_to_back(frame: np.ndarray, a: Callable[[np.ndarray], Any], repeats: int) -> list[int]:
    """Time ``a(frame)`` called repeatedly with nothing in between (after a warm-up)."""
    clock = time.perf_counter_ns
    for _ in range(WARMUP):
        a(frame)
    times = []
    for _ in range(repeats):
        s = clock()
        a(frame)
        times.append(clock() - s)
    return times


# --------------------------------------------------------------------------- start-up


STARTUP_SNIPPET = r"""
import json, time
t0 = time.perf_counter_ns()
import pyxy
t1 = time.perf_counter_ns()
from pyxy import sample
import cv2
frame = cv2.resize(sample.astronaut(), (320, 200), interpolation=cv2.INTER_AREA)
sigs = sample.astronaut_signatures()
t2 = time.perf_counter_ns()
pipeline = pyxy.Pipeline(sigs)
t3 = time.perf_counter_ns()
pipeline.process(frame)
t4 = time.perf_counter_ns()
pipeline.process(frame)
t5 = time.perf_counter_ns()
print(json.dumps({"import_ns": t1 - t0, "pipeline_ns": t3 - t2, "first_ns": t4 - t3, "second_ns": t5 - t4}))
"""


def startup_run(cache_dir: str) -> dict[str, Any]:
    """One subprocess: import pyxy, build a Pipeline, process two 320x200 frames."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, NUMBA_NUM_THREADS="1")
    t0 = time.perf_counter_ns()
    proc = subprocess.run(
        [sys.executable, "-c", STARTUP_SNIPPET], env=env, capture_output=True, text=True, check=False, timeout=600
    )
    wall = time.perf_counter_ns() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"start-up subprocess failed:\n{proc.stderr}")
    result: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    result["process_ns"] = wall
    return result


def bench_startup(warm_runs: int = 3) -> dict[str, dict[str, Any]]:
    """Cold (fresh NUMBA_CACHE_DIR) once, then ``warm_runs`` runs with it populated (medians)."""
    with tempfile.TemporaryDirectory(prefix="pyxy-numba-cache-") as cache_dir:
        cold = startup_run(cache_dir)
        warms = [startup_run(cache_dir) for _ in range(warm_runs)]
    warm = {key: statistics.median(w[key] for w in warms) for key in warms[0]}
    return {"cold": cold, "warm": warm}


# --------------------------------------------------------------------------- machine


def machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable: int | None
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count()
    commit = ""
    try:
        root = Path(__file__).resolve().parent.parent
        commit = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return {
        "type": "machine",
        "cpu": cpu,
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "opencv": cv2.__version__,
        "pyxy": pyxy.__version__,
        "git": commit,
        "threads": "cv2.setNumThreads(1), pyxy Pipeline(threads=1) (numba runs no threads)",
    }


# --------------------------------------------------------------------------- output


def fmt_ns(ns: float) -> str:
    """``"151 µs"``, ``"4.21 ms"``, ``"36.0 ms"``, ``"418 ms"``, ``"2.45 s"``."""
    if ns < 1e6:
        return f"{ns / 1e3:.0f} µs"
    if ns < 1e7:
        return f"{ns / 1e6:.2f} ms"
    if ns < 1e8:
        return f"{ns / 1e6:.1f} ms"
    if ns < 1e9:
        return f"{ns / 1e6:.0f} ms"
    return f"{ns / 1e9:.2f} s"


def print_machine(m: dict[str, Any]) -> None:
    print("## Machine\n")
    print(f"- CPU: {m['cpu']}, {m['cores']} cores ({m['usable_cores']} usable)")
    print(
        f"- Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}, OpenCV {m['opencv']}, "
        f"pyxy {m['pyxy']}" + (f" (git {m['git']})" if m["git"] else "")
    )
    print(f"- one thread each: {m['threads']}\n")


def print_frames(results: Sequence[FrameResult], sigs: pyxy.SignatureSet, min_run: int) -> None:
    labels = ", ".join(sigs.label(slot) for slot, _ in sigs.enabled_items())
    print("## Per frame: pyxy vs OpenCV\n")
    print(
        f"Astronaut photograph resized; signatures: {labels}. pyxy: `Pipeline(min_run={min_run}, min_area=20, "
        "max_blocks=None).process`. OpenCV: `cvtColor` RGB2HSV_FULL, `inRange` per signature (two OR-ed for the "
        "wrapping red), `connectedComponentsWithStats` (4-connectivity), area >= 20, sorted by area. "
        "Calls interleaved; medians after warm-up; speed-up = median of per-pair ratios OpenCV/pyxy "
        '(interquartile range in brackets). "pyxy alone": pyxy called back to back with nothing between '
        "frames, so its colour table stays in cache (the interleaved OpenCV calls evict it). "
        '"native": the same Pipeline on the native backend (the C kernel of native/: integer HSV per pixel, no '
        "16 MB table), interleaved with the numba backend; native/numba = median of per-pair time ratios "
        "(below 1: C is faster).\n"
    )
    print(
        "| frame | pyxy median | OpenCV median | speed-up | pyxy share of Pixy's 20 ms "
        "| pyxy alone | native median | native/numba | blocks pyxy / OpenCV | repeats |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: |")
    for r in results:
        lo, hi = r.speedup_iqr
        same = "identical" if r.identical else "differ"
        if r.native_ns is None or r.native_ratio is None:
            native_cells = "not built | -"
        else:
            native_same = "" if r.native_identical else " (BLOCKS DIFFER)"
            native_cells = f"{fmt_ns(statistics.median(r.native_ns))} | {r.native_ratio:.2f}x{native_same}"
        print(
            f"| {r.width}x{r.height} | {fmt_ns(r.pyxy_median)} | {fmt_ns(r.opencv_median)} | "
            f"{r.speedup:.1f}x [{lo:.1f}-{hi:.1f}] | {r.pyxy_median / PIXY_FRAME_BUDGET_NS:.1%} | "
            f"{fmt_ns(r.alone_median)} | {native_cells} | {r.pyxy_blocks} / {r.opencv_blocks} ({same}) | "
            f"{r.repeats} |"
        )
    print()


def print_startup(s: dict[str, dict[str, Any]]) -> None:
    cold, warm = s["cold"], s["warm"]
    print("## Start-up (fresh subprocesses, 320x200 frame)\n")
    print("Cold: a fresh empty NUMBA_CACHE_DIR, so numba compiles every kernel. Warm: the same cache, populated.\n")
    print("| step | cold cache | warm cache |")
    print("| --- | ---: | ---: |")
    rows = [
        ("`import pyxy`", "import_ns"),
        ("`Pipeline(signatures)` (builds the colour table)", "pipeline_ns"),
        ("first `process(frame)`", "first_ns"),
        ("second `process(frame)`", "second_ns"),
    ]
    for name, key in rows:
        print(f"| {name} | {fmt_ns(cold[key])} | {fmt_ns(warm[key])} |")
    total = ("import_ns", "pipeline_ns", "first_ns")
    print(
        f"| **import + Pipeline + first frame** | **{fmt_ns(sum(cold[k] for k in total))}** | "
        f"**{fmt_ns(sum(warm[k] for k in total))}** |"
    )
    whole = "whole subprocess (interpreter start to exit)"
    print(f"| {whole} | {fmt_ns(cold['process_ns'])} | {fmt_ns(warm['process_ns'])} |")
    print()


def quartiles(values: Sequence[float]) -> tuple[float, float]:
    """The first and third quartiles of ``values``."""
    q = statistics.quantiles(values, n=4)
    return q[0], q[2]


def bench_threads(
    image: np.ndarray, size: tuple[int, int], sigs: pyxy.SignatureSet, repeats: int | None
) -> dict[str, Any]:
    """Pipeline(threads=1) against Pipeline(threads=2) on one frame, interleaved."""
    frame = resize(image, *size)
    one = pyxy.Pipeline(sigs, max_blocks=None)
    two = pyxy.Pipeline(sigs, max_blocks=None, threads=2)
    identical = one.process(frame) == two.process(frame)
    t1, t2 = interleaved(frame, one.process, two.process, repeats)
    ratios = [a / b for a, b in zip(t1, t2, strict=True)]
    return {
        "type": "threads",
        "frame": f"{size[0]}x{size[1]}",
        "one_thread_ns": statistics.median(t1),
        "two_threads_ns": statistics.median(t2),
        "speedup": statistics.median(ratios),
        "speedup_iqr": quartiles(ratios),
        "identical_blocks": identical,
        "repeats": len(t1),
    }


def print_threads(rows: Sequence[dict[str, Any]]) -> None:
    print("## Band-parallel frames: Pipeline(threads=2) vs threads=1\n")
    print(
        "The frame is cut into three horizontal bands per thread (`pyxy._kernels.blobs.band_count`), dealt to "
        "two numba threads in turn; blobs crossing a border are stitched exactly. Calls interleaved; "
        "speed-up = median of per-pair ratios.\n"
    )
    print("| frame | 1 thread | 2 threads | speed-up [interquartile range] | blocks | repeats |")
    print("| --- | ---: | ---: | ---: | --- | ---: |")
    for r in rows:
        same = "identical" if r["identical_blocks"] else "DIFFER"
        print(
            f"| {r['frame']} | {fmt_ns(r['one_thread_ns'])} | {fmt_ns(r['two_threads_ns'])} | "
            f"{r['speedup']:.2f}x [{r['speedup_iqr'][0]:.2f}-{r['speedup_iqr'][1]:.2f}] | {same} | {r['repeats']} |"
        )
    print()


def progress(text: str) -> None:
    if sys.stderr.isatty():
        sys.stderr.write(f"\r\x1b[K{text}")
        sys.stderr.flush()


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="pyxy Pipeline vs OpenCV, one thread each, on the astronaut photograph at several sizes.",
        epilog="example: python benchmarks/bench_pipeline.py --sizes 320x200,640x400 --repeat 200",
    )
    parser.add_argument(
        "--sizes", type=parse_sizes, default=parse_sizes(DEFAULT_SIZES), metavar="WxH,...",
        help=f"frame sizes (default {DEFAULT_SIZES})",
    )  # fmt: skip
    parser.add_argument(
        "--repeat", type=int, default=None, metavar="N",
        help=f"timed pairs per size (default: about {TIME_PER_SIZE_S:.0f} s per size, {MIN_REPEATS}..{MAX_REPEATS})",
    )  # fmt: skip
    parser.add_argument("--min-run", type=int, default=1, help="pyxy's min_run (default 1: the peer's exact result)")
    parser.add_argument("--no-startup", action="store_true", help="skip the start-up subprocesses")
    parser.add_argument("--no-threads", action="store_true", help="skip the two-thread section")
    parser.add_argument(
        "--threads-only", action="store_true", help="only the two-thread section (frames of 1920x1080 and up)"
    )
    parser.add_argument("--no-native", action="store_true", help="skip the native (C) backend column")
    parser.add_argument("--json", action="store_true", help="one JSON object per line instead of markdown")
    args = parser.parse_args(argv)
    if args.repeat is not None and args.repeat < 2:
        parser.error("--repeat must be at least 2")

    sigs = sample.astronaut_signatures()
    image = sample.astronaut()
    info = machine()
    results = []
    for w, h in [] if args.threads_only else args.sizes:
        progress(f"timing {w}x{h} ...")
        results.append(bench_frame(image, (w, h), sigs, args.min_run, args.repeat, not args.no_native))
    threads = []
    if not args.no_threads and (os.cpu_count() or 1) >= 2:
        for w, h in [size for size in args.sizes if size[0] * size[1] >= 1920 * 1080]:
            progress(f"timing {w}x{h} with two threads ...")
            threads.append(bench_threads(image, (w, h), sigs, args.repeat))
    startup = None
    if not args.no_startup and not args.threads_only:
        progress("start-up subprocesses (cold numba cache, then warm) ...")
        startup = bench_startup()
    progress("")

    if args.json:
        print(json.dumps(info))
        for r in results:
            print(json.dumps(r.record()))
        for t in threads:
            print(json.dumps(t))
        if startup is not None:
            for cache, values in startup.items():
                print(json.dumps({"type": "startup", "cache": cache, **{k: int(v) for k, v in values.items()}}))
        return 0
    print_machine(info)
    if results:
        print_frames(results, sigs, args.min_run)
    if threads:
        print_threads(threads)
    if startup is not None:
        print_startup(startup)
    if not all(r.identical for r in results) and args.min_run == 1:
        print("**Warning:** pyxy and OpenCV found different blocks on some frame; see the blocks column.")
        return 1
    if any(r.native_identical is False for r in results):
        print("**Warning:** the native and numba backends gave different blocks on some frame.")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
