"""Benchmark pyxy's Pipeline against a CMVision-style C peer and the obvious OpenCV pipeline, one thread each.

Run ``python benchmarks/bench_pipeline.py`` (about 2-3 minutes); ``--help``
lists the options, ``--sections`` picks the parts to run.

Data flow::

    photographs: astronaut.png (pyxy.sample) with its three demo signatures;
        tests/data/rocket.jpg with one broad red signature (ROCKET_SIGNATURE)
        --resize--> one RGB frame per --sizes entry (INTER_AREA along an axis
        that shrinks, INTER_CUBIC along one that grows)
    section "cmvision", per photo and frame (pyxy: Pipeline(min_run=--min-run,
        max_blocks=None).process(frame); CMVision: benchmarks/cmvision/cmvision.c
        built with cc -O3 into a temp dir, run through ctypes on the frame
        converted to HSV_FULL beforehand (untimed), tables = pyxy.class_tables):
        rounds, each contender in turn (which goes first alternates):
            write 32 MB (np.add over every cache line), then one timed call
                -> "after eviction"
            one untimed call, then BURST timed calls -> "back to back"
        -> medians; per-round ratio after eviction / back to back; per-pair
           ratios pyxy / CMVision in each condition
        check: CMVision's regions == Pipeline(min_run=1, max_blocks=None) blobs
    section "opencv", per photo and frame: calls alternating between
        pyxy:   Pipeline(min_run=--opencv-min-run, max_blocks=None).process(frame)
        OpenCV: cvtColor(RGB2HSV_FULL); per signature inRange (two OR-ed for a
                hue range that wraps through 0), connectedComponentsWithStats
                (connectivity 4); then area >= 20 and a sort by area
        -> medians, the median of per-pair ratios, the agreement check
    section "native": the same Pipeline on the numba and the native (C)
        backend, interleaved -> a column of the OpenCV table (when native/ is built)
    section "threads": Pipeline(threads=2) against threads=1, astronaut, 1080p and up
    section "startup": subprocesses with a fresh NUMBA_CACHE_DIR, then with it
        populated: import pyxy, Pipeline(...), a second Pipeline, first and
        second process(frame)
    section "memory": Pipeline.table_nbytes; per photo and frame a fresh
        subprocess (numba warmed on another pipeline first) reads VmRSS before
        and after Pipeline(...) and its first process(frame)
    -> markdown tables on stdout (or, with --json, one JSON object per line)

Why interleaved: the machine is a shared VM whose speed drifts by up to 2x
between (and within) runs. Alternating the contenders, and taking the median of
per-pair ratios, makes the ratios robust to drift even when the absolute times
are not. In the "cmvision" section each contender runs in short bursts, so
"back to back" means calls with nothing else between them, not even the other
contender.

Fairness. pyxy with ``min_run=1`` computes exactly the OpenCV result (the
4-connected components of each signature's mask with area >= 20, the lowest
slot winning a pixel two signatures accept), and the OpenCV table checks that
the two block lists are identical. CMVision classifies exactly pyxy's pixels,
so its regions are pyxy's blobs at ``min_run=1``; the table checks that too.
pyxy is timed there at ``--min-run`` (default 2, Pixy's default noise filter,
as the targets are stated), which does less assembly work than ``min_run=1``.
CMVision is handed the frame already in HSV (its native camera colour space);
pyxy converts from RGB inside its timed call. The OpenCV peer masks pixels
already taken by lower slots only when two signatures can accept the same
colour; the benchmark's signatures cannot, so it skips that.
"""

from __future__ import annotations

import os

# numba may start one thread per core, for the band-parallel section only
# (Pipeline(threads=2)); every other pyxy measurement uses threads=1, which
# runs no numba threads at all. Set before numba is imported (pyxy imports it).
os.environ["NUMBA_NUM_THREADS"] = str(os.cpu_count() or 1)

import argparse
import functools
import gc
import json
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
import machine_info  # benchmarks/machine_info.py
from cmvision import peer as cmvision  # benchmarks/cmvision/peer.py

cv2.setNumThreads(1)

ROOT = Path(__file__).resolve().parent.parent
ROCKET = ROOT / "tests" / "data" / "rocket.jpg"
#: One broad red signature for the rocket photograph: hues from 230 through 0
#: to 30 (red to orange) with some saturation, any value. On the photograph it
#: takes the rust-red launch towers, the glow around the pad lights and the
#: lit side of the rocket (about 8% of the pixels): many thin lattice blobs.
ROCKET_SIGNATURE = pyxy.Signature(hue=(230, 30), saturation=(60, 255), label="red")

PIXY_FRAME_BUDGET_NS = 20_000_000
DEFAULT_SIZES = "320x200,640x400,1920x1080,3840x2160"
SECTIONS = ("cmvision", "opencv", "native", "threads", "startup", "memory")
PHOTOS = ("astronaut", "rocket")
#: Seconds of timing per measurement (photo, frame size, section) when --repeat is not given.
TIME_PER_MEASUREMENT_S = 3.0
MIN_REPEATS, MAX_REPEATS = 21, 2000
MIN_ROUNDS, MAX_ROUNDS = 15, 400
WARMUP = 5
#: Timed back-to-back calls per contender per round in the "cmvision" section:
#: BURST, or fewer for slow calls (so that large frames still get MIN_ROUNDS
#: rounds of after-eviction calls in their time budget).
BURST = 5
#: Bytes written between frames to evict the caches (the L3 here is 16 MB).
EVICT_BYTES = 32 << 20
MIN_AREA = 20

#: The targets of the issue "Faster than CMVision" (times in ns).
TARGET_ASTRONAUT_320_B2B_NS = 70_000
TARGET_ASTRONAUT_320_EVICTED_NS = 90_000
TARGET_ASTRONAUT_640_B2B_NS = 250_000
TARGET_OPENCV_SPEEDUP = 10.0
TARGET_OPENCV_SIZES = ((320, 200), (640, 400), (1920, 1080))
TARGET_EVICTED_OVER_B2B = 1.3
TARGET_PIPELINE_NS = 400_000_000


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


def parse_choices(allowed: Sequence[str]) -> Callable[[str], list[str]]:
    """A parser of comma-separated names out of ``allowed`` ("all": every one)."""

    def parse(text: str) -> list[str]:
        names = [n.strip() for n in text.split(",") if n.strip()]
        if names == ["all"]:
            return list(allowed)
        bad = [n for n in names if n not in allowed]
        if bad or not names:
            raise argparse.ArgumentTypeError(f"choose from {', '.join(allowed)} (or all); got {text!r}")
        return [n for n in allowed if n in names]

    return parse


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


@dataclass
class Photo:
    name: str
    image: np.ndarray  # RGB
    signatures: pyxy.SignatureSet
    about: str


def load_photo(name: str) -> Photo:
    if name == "astronaut":
        sigs = sample.astronaut_signatures()
        labels = ", ".join(sigs.label(slot) for slot, _ in sigs.enabled_items())
        return Photo(name, sample.astronaut(), sigs, f"pyxy.sample.astronaut(), its three demo signatures ({labels})")
    bgr = cv2.imread(str(ROCKET), cv2.IMREAD_COLOR)
    if bgr is None:
        raise FileNotFoundError(f"cannot read {ROCKET}")
    sig = ROCKET_SIGNATURE
    return Photo(
        name,
        np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)),
        pyxy.SignatureSet({1: sig}),
        f"tests/data/rocket.jpg, one broad red signature in slot 1 (hue {sig.hue}, saturation {sig.saturation})",
    )


# --------------------------------------------------------------------------- the peers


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

    def __init__(self, signatures: pyxy.SignatureSet, min_area: int = MIN_AREA) -> None:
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
    """pyxy blocks as the peers' ``(signature, left, top, width, height, area)`` rows."""
    return np.array([(b.signature, b.left, b.top, b.width, b.height, b.area) for b in blocks], np.int64).reshape(-1, 6)


def same_blocks(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two row arrays hold the same blocks, in any order."""
    if a.shape != b.shape:
        return False
    return bool(np.array_equal(a[np.lexsort(a.T[::-1])], b[np.lexsort(b.T[::-1])]))


def sorted_by_area(rows: np.ndarray) -> bool:
    return bool(np.all(np.diff(rows[:, 5]) <= 0))


def cmvision_checked(
    lib: Any, frame: np.ndarray, sigs: pyxy.SignatureSet
) -> tuple[Callable[[], int], cmvision.CMVision, bool, int, int]:
    """The peer bound to ``frame`` (converted to HSV_FULL here, untimed) and its check against pyxy.

    Returns ``(call, peer, same, peer_regions, pyxy_blobs)``: ``same`` is
    whether the peer's regions (boxes and areas) are the blobs of
    ``Pipeline(min_run=1, max_blocks=None, min_area=20)``, its centroids
    agree and its list is sorted by area.
    """
    hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL)
    peer = cmvision.CMVision(lib, pyxy.class_tables(sigs), min_area=MIN_AREA)
    call = peer.prepare(hsv)
    n = call()
    theirs = peer.rows(n)
    blocks = pyxy.Pipeline(sigs, min_run=1, max_blocks=None, min_area=MIN_AREA, rules="exact").process(frame)
    ours = pyxy_rows(blocks)
    same = same_blocks(ours, theirs) and sorted_by_area(theirs)
    if same and n:
        key_o, key_t = np.lexsort(ours.T[::-1]), np.lexsort(theirs.T[::-1])
        cen_o = np.array([(b.cx, b.cy) for b in blocks])[key_o]
        same = bool(np.allclose(cen_o, peer.centroids(n)[key_t], rtol=0, atol=1e-6))
    return call, peer, same, n, len(ours)


# --------------------------------------------------------------------------- timing


def timing_count(per_unit_ns: float, budget_s: float, lo: int, hi: int) -> int:
    return int(min(hi, max(lo, budget_s * 1e9 / max(per_unit_ns, 1))))


def interleaved(
    frame: np.ndarray,
    a: Callable[[np.ndarray], Any],
    b: Callable[[np.ndarray], Any],
    repeats: int | None,
    budget_s: float = TIME_PER_MEASUREMENT_S,
) -> tuple[list[int], list[int]]:
    """Time ``a(frame)`` and ``b(frame)`` alternately; which goes first alternates too.

    With ``repeats=None`` the count is chosen from the warm-up so the
    measurement takes about ``budget_s`` seconds.
    """
    clock = time.perf_counter_ns
    t0 = clock()
    for _ in range(WARMUP):
        a(frame)
        b(frame)
    if repeats is None:
        repeats = timing_count((clock() - t0) / WARMUP, budget_s, MIN_REPEATS, MAX_REPEATS)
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


class Evictor:
    """``evict()`` writes every cache line of EVICT_BYTES (twice the L3 here), evicting the caches."""

    def __init__(self, nbytes: int = EVICT_BYTES) -> None:
        self.buf = np.ones(nbytes, np.uint8)  # touched: its pages are resident

    def __call__(self) -> None:
        np.add(self.buf, 1, out=self.buf)


def conditions(
    contenders: Sequence[Callable[[], Any]],
    evict: Callable[[], None],
    rounds: int | None,
    budget_s: float = TIME_PER_MEASUREMENT_S,
    burst: int | None = None,
) -> tuple[list[list[int]], list[list[int]], int, int]:
    """Time each no-argument call after an eviction and back to back, contenders interleaved by round.

    A round gives each contender in turn (the order alternates between
    rounds): ``evict()``, one timed call (after eviction), one untimed call,
    ``burst`` timed calls (back to back). Returns ``(cold, warm, rounds, burst)``:
    ``cold[k]`` has one time per round, ``warm[k]`` ``burst`` per round.
    ``burst=None``: BURST, 3 when the slowest call takes over 1 ms, 2 over 5 ms.
    """
    clock = time.perf_counter_ns
    per_call = []  # median warm-up time of each contender
    for c in contenders:
        times = []
        for _ in range(WARMUP):
            t0 = clock()
            c()
            times.append(clock() - t0)
        per_call.append(statistics.median(times))
    t0 = clock()
    evict()
    evict_ns = clock() - t0
    if burst is None:
        slowest = max(per_call)
        burst = BURST if slowest < 1e6 else 3 if slowest < 5e6 else 2
    if rounds is None:
        round_ns = sum(evict_ns + (burst + 2) * t for t in per_call)
        rounds = timing_count(round_ns, budget_s, MIN_ROUNDS, MAX_ROUNDS)
    cold: list[list[int]] = [[] for _ in contenders]
    warm: list[list[int]] = [[] for _ in contenders]
    order = list(range(len(contenders)))
    enabled = gc.isenabled()
    gc.disable()
    try:
        for r in range(rounds):
            for k in order if r % 2 == 0 else order[::-1]:
                c = contenders[k]
                evict()
                s = clock()
                c()
                cold[k].append(clock() - s)
                c()
                w = warm[k]
                for _ in range(burst):
                    s = clock()
                    c()
                    w.append(clock() - s)
    finally:
        if enabled:
            gc.enable()
    return cold, warm, rounds, burst


def median_ratio(a: Sequence[float], b: Sequence[float]) -> float:
    return statistics.median(x / y for x, y in zip(a, b, strict=True))


def quartiles(values: Sequence[float]) -> tuple[float, float]:
    """The first and third quartiles of ``values`` (both the value itself for one value)."""
    if len(values) < 2:
        return values[0], values[0]
    q = statistics.quantiles(values, n=4)
    return q[0], q[2]


@dataclass
class ConditionResult:
    """The "cmvision" section for one photo and frame size; times in ns."""

    photo: str
    width: int
    height: int
    rounds: int
    burst: int
    min_run: int
    pyxy_cold: list[int]
    pyxy_warm: list[int]
    pyxy_blocks: int
    peer_cold: list[int] | None = None
    peer_warm: list[int] | None = None
    peer_regions: int | None = None
    pyxy1_blocks: int | None = None  # Pipeline(min_run=1): what the peer must equal
    peer_same: bool | None = None
    runs: int | None = None  # the peer's run count (background included)

    @property
    def frame(self) -> str:
        return f"{self.width}x{self.height}"

    @property
    def cold_over_warm(self) -> float:
        """Median over rounds of (time after eviction) / (median back-to-back time of the same round)."""
        b = self.burst
        return statistics.median(
            c / statistics.median(self.pyxy_warm[r * b : (r + 1) * b]) for r, c in enumerate(self.pyxy_cold)
        )

    @property
    def warm_ratios(self) -> list[float] | None:
        """Per-pair ratios pyxy / CMVision, back to back."""
        if self.peer_warm is None:
            return None
        return [p / c for p, c in zip(self.pyxy_warm, self.peer_warm, strict=True)]

    @property
    def cold_ratios(self) -> list[float] | None:
        if self.peer_cold is None:
            return None
        return [p / c for p, c in zip(self.pyxy_cold, self.peer_cold, strict=True)]

    def record(self) -> dict[str, Any]:
        def us(v: Sequence[int] | None) -> float | None:
            return None if not v else round(statistics.median(v) / 1e3, 2)

        def ratio(v: list[float] | None) -> dict[str, Any] | None:
            if v is None:
                return None
            lo, hi = quartiles(v)
            return {"median": round(statistics.median(v), 3), "iqr": [round(lo, 3), round(hi, 3)]}

        return {
            "type": "cmvision",
            "photo": self.photo,
            "frame": self.frame,
            "min_run": self.min_run,
            "rounds": self.rounds,
            "burst": self.burst,
            "pyxy_back_to_back_us": us(self.pyxy_warm),
            "pyxy_after_eviction_us": us(self.pyxy_cold),
            "pyxy_after_eviction_over_back_to_back": round(self.cold_over_warm, 3),
            "cmvision_back_to_back_us": us(self.peer_warm),
            "cmvision_after_eviction_us": us(self.peer_cold),
            "pyxy_over_cmvision_back_to_back": ratio(self.warm_ratios),
            "pyxy_over_cmvision_after_eviction": ratio(self.cold_ratios),
            "pyxy_blocks": self.pyxy_blocks,
            "pyxy_min_run_1_blocks": self.pyxy1_blocks,
            "cmvision_regions": self.peer_regions,
            "cmvision_same_blobs": self.peer_same,
            "cmvision_runs": self.runs,
        }


def bench_conditions(
    photo: Photo,
    size: tuple[int, int],
    min_run: int,
    lib: Any,
    evict: Evictor,
    repeats: int | None,
    budget_s: float,
) -> ConditionResult:
    frame = resize(photo.image, *size)
    pipeline = pyxy.Pipeline(photo.signatures, min_run=min_run, min_area=MIN_AREA, max_blocks=None, rules="exact")
    ours = functools.partial(pipeline.process, frame)
    n_blocks = len(ours())
    contenders: list[Callable[[], Any]] = [ours]
    peer_info = None
    if lib is not None:
        call, peer, same, n_regions, n_pyxy1 = cmvision_checked(lib, frame, photo.signatures)
        contenders.append(call)
        peer_info = (peer, same, n_regions, n_pyxy1)
    cold, warm, rounds, burst = conditions(contenders, evict, repeats, budget_s)
    result = ConditionResult(photo.name, size[0], size[1], rounds, burst, min_run, cold[0], warm[0], n_blocks)
    if peer_info is not None:
        peer, same, n_regions, n_pyxy1 = peer_info
        result.peer_cold, result.peer_warm = cold[1], warm[1]
        result.peer_regions, result.pyxy1_blocks, result.peer_same = n_regions, n_pyxy1, same
        result.runs = int(peer.row_start[size[1]])
    return result


@dataclass
class FrameResult:
    """The "opencv" (and "native") sections for one photo and frame size; times in ns."""

    photo: str
    width: int
    height: int
    min_run: int
    repeats: int
    pyxy_ns: list[int]
    opencv_ns: list[int]
    pyxy_blocks: int
    opencv_blocks: int
    identical: bool
    native_ns: list[int] | None = None  # the native backend, interleaved with ...
    numba_ns: list[int] | None = None  # ... the numba backend (the same Pipeline options)
    native_identical: bool | None = None

    @property
    def native_ratio(self) -> float | None:
        """Median of per-pair ratios native time / numba time (above 1: the C kernel is slower)."""
        if not self.native_ns or not self.numba_ns:
            return None
        return median_ratio(self.native_ns, self.numba_ns)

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
        return quartiles(self.ratios)

    def record(self) -> dict[str, Any]:
        lo, hi = self.speedup_iqr
        return {
            "type": "opencv",
            "photo": self.photo,
            "frame": f"{self.width}x{self.height}",
            "min_run": self.min_run,
            "repeats": self.repeats,
            "pyxy_median_us": round(self.pyxy_median / 1e3, 2),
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


def on_backend(name: _backend.Backend, process: Callable[[np.ndarray], pyxy.Blocks]) -> Callable[[np.ndarray], Any]:
    """``process`` run on backend ``name`` (both contenders pay the same switch, about a microsecond)."""

    def call(frame: np.ndarray) -> pyxy.Blocks:
        with _backend.using(name):
            return process(frame)

    return call


def bench_frame(
    photo: Photo,
    size: tuple[int, int],
    min_run: int,
    repeats: int | None,
    budget_s: float,
    with_opencv: bool = True,
    with_native: bool = True,
) -> FrameResult:
    frame = resize(photo.image, *size)
    pipeline = pyxy.Pipeline(photo.signatures, min_run=min_run, min_area=MIN_AREA, max_blocks=None, rules="exact")
    result = FrameResult(photo.name, size[0], size[1], min_run, 0, [], [], 0, 0, False)
    if with_opencv:
        peer = OpenCVPipeline(photo.signatures, min_area=MIN_AREA)
        ours, theirs = pyxy_rows(pipeline.process(frame)), peer(frame)
        tp, tc = interleaved(frame, pipeline.process, peer, repeats, budget_s)
        result.repeats, result.pyxy_ns, result.opencv_ns = len(tp), tp, tc
        result.pyxy_blocks, result.opencv_blocks, result.identical = len(ours), len(theirs), same_blocks(ours, theirs)
    if with_native and native.available():
        numba_call, native_call = on_backend("numba", pipeline.process), on_backend("native", pipeline.process)
        result.native_identical = native_call(frame) == numba_call(frame)
        result.numba_ns, result.native_ns = interleaved(frame, numba_call, native_call, repeats, budget_s)
    return result


@numba.njit(parallel=True, cache=True)
def sum_bytes(frame: np.ndarray, workers: int) -> int:
    """The sum of every byte of ``frame``, on ``workers`` numba threads: how this machine scales a plain loop."""
    flat = frame.reshape(frame.size)
    share = (flat.size + workers - 1) // workers
    sums = np.zeros(workers, np.int64)
    for w in numba.prange(workers):
        total = 0
        for i in range(w * share, min(flat.size, (w + 1) * share)):
            total += flat[i]
        sums[w] = total
    return int(sums.sum())


def bench_threads(photo: Photo, size: tuple[int, int], repeats: int | None, budget_s: float) -> dict[str, Any]:
    """Pipeline(threads=1) against Pipeline(threads=2) on one frame, interleaved; then, for reference,
    :func:`sum_bytes` on one and on two threads over the same frame."""
    frame = resize(photo.image, *size)
    one = pyxy.Pipeline(photo.signatures, max_blocks=None)
    two = pyxy.Pipeline(photo.signatures, max_blocks=None, threads=2)
    try:
        identical = one.process(frame) == two.process(frame)
    except Exception as exc:  # reported in the table instead of ending the run
        first = (str(exc).strip().splitlines() or [""])[0]
        return {"type": "threads", "photo": photo.name, "frame": f"{size[0]}x{size[1]}",
                "error": f"{type(exc).__name__}: {first[:100]}"}  # fmt: skip
    t1, t2 = interleaved(frame, one.process, two.process, repeats, budget_s)
    ratios = [a / b for a, b in zip(t1, t2, strict=True)]
    r1, r2 = interleaved(frame, lambda f: sum_bytes(f, 1), lambda f: sum_bytes(f, 2), repeats, budget_s / 4)
    return {
        "type": "threads",
        "photo": photo.name,
        "frame": f"{size[0]}x{size[1]}",
        "one_thread_ns": statistics.median(t1),
        "two_threads_ns": statistics.median(t2),
        "speedup": statistics.median(ratios),
        "speedup_iqr": quartiles(ratios),
        "identical_blocks": identical,
        "repeats": len(t1),
        "sum_bytes_speedup": statistics.median([a / b for a, b in zip(r1, r2, strict=True)]),
    }


# --------------------------------------------------------------------------- start-up and memory


STARTUP_SNIPPET = r"""
import json, time
t0 = time.perf_counter_ns()
import pyxy
t1 = time.perf_counter_ns()
from pyxy import sample
import cv2
frame = cv2.resize(sample.astronaut(), (320, 200), interpolation=cv2.INTER_AREA)
sigs = sample.astronaut_signatures()
other = pyxy.SignatureSet({1: pyxy.Signature(hue=(100, 140), saturation=(50, 255))})
t2 = time.perf_counter_ns()
pipeline = pyxy.Pipeline(sigs)
t3 = time.perf_counter_ns()
pyxy.Pipeline(other)
t4 = time.perf_counter_ns()
pipeline.process(frame)
t5 = time.perf_counter_ns()
pipeline.process(frame)
t6 = time.perf_counter_ns()
print(json.dumps({"import_ns": t1 - t0, "pipeline_ns": t3 - t2, "pipeline2_ns": t4 - t3,
                  "first_ns": t5 - t4, "second_ns": t6 - t5}))
"""


def startup_run(cache_dir: str) -> dict[str, Any]:
    """One subprocess: import pyxy, build two Pipelines, process two 320x200 frames."""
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


MEMORY_SNIPPET = r"""
import gc, json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import bench_pipeline as bench
import pyxy

def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024
    return None

photo = bench.load_photo(sys.argv[2])
width, height, min_run = int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
frame = bench.resize(photo.image, width, height)
# Warm numba (load or compile every kernel process() uses) on another pipeline and frame.
other = pyxy.SignatureSet({1: pyxy.Signature(hue=(100, 140), saturation=(50, 255))})
warm = pyxy.Pipeline(other, min_run=min_run, max_blocks=None)
warm.process(bench.resize(photo.image, 64, 40))
del warm
gc.collect()
try:  # reset the peak (VmHWM) to the current RSS, Linux >= 4.0
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
    peak_ok = True
except OSError:
    peak_ok = False
before = status("VmRSS")
pipeline = pyxy.Pipeline(photo.signatures, min_run=min_run, max_blocks=None)
after_pipeline = status("VmRSS")
blocks = pipeline.process(frame)
after_frame = status("VmRSS")
peak = status("VmHWM") if peak_ok else None
# The bytes a second such pipeline allocates through Python and numpy (page-touched or not;
# buffers numba's runtime allocates inside kernels are not traced).
import tracemalloc
tracemalloc.start()
second = pyxy.Pipeline(photo.signatures, min_run=min_run, max_blocks=None)
second_blocks = second.process(frame)
held, traced_peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
print(json.dumps({
    "traced_held_bytes": held, "traced_peak_bytes": traced_peak,
    "rss_before": before, "pipeline_bytes": after_pipeline - before, "first_frame_bytes": after_frame - before,
    "peak_bytes": None if peak is None or before is None else peak - before,
    "table_nbytes": pipeline.table_nbytes, "frame_nbytes": frame.nbytes, "blocks": len(blocks),
}))
"""


def memory_run(photo: str, size: tuple[int, int], min_run: int) -> dict[str, Any]:
    """A fresh subprocess: RSS growth of ``Pipeline(...)`` and its first ``process(frame)``."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    args = [sys.executable, "-c", MEMORY_SNIPPET, str(Path(__file__).resolve().parent), photo, str(size[0])]
    args += [str(size[1]), str(min_run)]
    proc = subprocess.run(args, env=env, capture_output=True, text=True, check=False, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"memory subprocess failed:\n{proc.stderr}")
    result: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    return {"type": "memory", "photo": photo, "frame": f"{size[0]}x{size[1]}", "min_run": min_run, **result}


# --------------------------------------------------------------------------- machine


def machine() -> dict[str, Any]:
    """The machine record (``machine_info.describe``) with how each contender was held to one thread."""
    return machine_info.describe(
        "bench_pipeline.py",
        threads="cv2.setNumThreads(1), pyxy Pipeline(threads=1) (numba runs no threads), CMVision single-threaded C",
    )


# --------------------------------------------------------------------------- output


def fmt_ns(ns: float | None) -> str:
    """``"151 µs"``, ``"4.21 ms"``, ``"36.0 ms"``, ``"418 ms"``, ``"2.45 s"``."""
    if ns is None:
        return "-"
    if ns < 1e4:
        return f"{ns / 1e3:.1f} µs"
    if ns < 1e6:
        return f"{ns / 1e3:.0f} µs"
    if ns < 1e7:
        return f"{ns / 1e6:.2f} ms"
    if ns < 1e8:
        return f"{ns / 1e6:.1f} ms"
    if ns < 1e9:
        return f"{ns / 1e6:.0f} ms"
    return f"{ns / 1e9:.2f} s"


def fmt_bytes(n: int | None) -> str:
    if n is None:
        return "-"
    if abs(n) < 10_000:
        return f"{n} B"
    if abs(n) < 10_000_000:
        return f"{n / 1024:.0f} KiB"
    return f"{n / 2**20:.1f} MiB"


def fmt_ratio(values: Sequence[float] | None, digits: int = 2) -> str:
    if values is None:
        return "-"
    lo, hi = quartiles(values)
    return f"{statistics.median(values):.{digits}f}x [{lo:.{digits}f}-{hi:.{digits}f}]"


def print_machine(m: dict[str, Any]) -> None:
    print("## Machine\n")
    vm = " (virtual machine)" if m["virtual_machine"] else ""
    print(f"- CPU: {m['cpu']}{vm}, {m['cores']} cores ({m['usable_cores']} usable)")
    if m["caches"]:
        print(f"- caches per core: {m['caches']}")
    print(
        f"- Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}, OpenCV {m['opencv']}, "
        f"pyxy {m['pyxy']}" + (f" (git {m['git']})" if m["git"] else "")
    )
    print(f"- one thread each: {m['threads']}\n")


def print_photos(photos: Sequence[Photo]) -> None:
    print("## Photographs\n")
    for p in photos:
        print(f"- **{p.name}**: {p.about}; original {p.image.shape[1]}x{p.image.shape[0]}")
    print("- each resized to every frame size (INTER_AREA shrinking, INTER_CUBIC growing; aspect not kept)\n")


def print_conditions(rows: Sequence[ConditionResult], min_run: int, peer_note: str) -> None:
    print(f"## pyxy after eviction and back to back, against CMVision (pyxy min_run={min_run})\n")
    print(
        f"pyxy: `Pipeline(min_run={min_run}, min_area=20, max_blocks=None).process(rgb_frame)`, one thread. "
        f"CMVision: `benchmarks/cmvision/cmvision.c` ({peer_note}): three 256-entry uint32 bit tables "
        "(`pyxy.class_tables`), run-length encoding of every row, union-find of same-class runs on adjacent rows "
        "(4-connectivity), regions with area >= 20 sorted by area; it is handed the frame already converted to "
        "HSV_FULL (untimed), so it classifies exactly pyxy's pixels and has no run-length noise filter. "
        '"CMVision = pyxy(min_run=1)": its regions (boxes, areas, centroids) are the blobs of '
        "`Pipeline(min_run=1, max_blocks=None)`; the count column gives pyxy's blocks at the timed min_run.\n"
    )
    print(
        f"Each round gives each contender in turn (order alternating): a write of every cache line of "
        f"{EVICT_BYTES >> 20} MB, then one timed call (**after eviction**), one untimed call, then {BURST} timed "
        "calls (**back to back**; 3 when a call takes over 1 ms, 2 over 5 ms: the burst column)."
        " Medians; evicted/b2b = median over rounds of the after-eviction time over that "
        "round's back-to-back median; pyxy/CMVision = median of per-pair time ratios (interquartile range in "
        "brackets; below 1: pyxy is faster).\n"
    )
    print(
        "| photo | frame | pyxy back to back | pyxy after eviction | evicted/b2b | CMVision back to back "
        "| CMVision after eviction | pyxy/CMVision b2b | pyxy/CMVision evicted | CMVision = pyxy(min_run=1) "
        f"| blocks pyxy(min_run={min_run}) | CMVision runs | rounds x burst |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |")
    for r in rows:
        med = statistics.median
        if r.peer_warm is None:
            peer_cells = "- | - | - | - | not built"
            runs = "-"
        else:
            assert r.peer_cold is not None
            same = "same" if r.peer_same else "**DIFFER**"
            peer_cells = (
                f"{fmt_ns(med(r.peer_warm))} | {fmt_ns(med(r.peer_cold))} | {fmt_ratio(r.warm_ratios)} | "
                f"{fmt_ratio(r.cold_ratios)} | {r.peer_regions} / {r.pyxy1_blocks} ({same})"
            )
            runs = str(r.runs)
        print(
            f"| {r.photo} | {r.frame} | {fmt_ns(med(r.pyxy_warm))} | {fmt_ns(med(r.pyxy_cold))} | "
            f"{r.cold_over_warm:.2f}x | {peer_cells} | {r.pyxy_blocks} | {runs} | {r.rounds} x {r.burst} |"
        )
    print()


def print_frames(results: Sequence[FrameResult], min_run: int) -> None:
    with_opencv = any(r.pyxy_ns for r in results)
    print(f"## pyxy vs OpenCV, interleaved (pyxy min_run={min_run})\n" if with_opencv else "## native backend\n")
    if with_opencv:
        print(
            f"pyxy: `Pipeline(min_run={min_run}, min_area=20, max_blocks=None).process`. OpenCV: `cvtColor` "
            "RGB2HSV_FULL, `inRange` per signature (two OR-ed for a wrapping red), `connectedComponentsWithStats` "
            "(4-connectivity), area >= 20, sorted by area. Calls interleaved; medians after warm-up; speed-up = "
            "median of per-pair ratios OpenCV/pyxy (interquartile range in brackets)."
            + (" With min_run=1 the two must find identical blocks." if min_run == 1 else "")
        )
    print(
        '"native": the same Pipeline on the native backend (the C kernel of native/), interleaved with the '
        "numba backend; native/numba = median of per-pair time ratios (below 1: C is faster).\n"
    )
    print(
        "| photo | frame | pyxy median | OpenCV median | speed-up | pyxy share of Pixy's 20 ms "
        "| native median | native/numba | blocks pyxy / OpenCV | repeats |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: |")
    for r in results:
        if r.native_ns is None or r.native_ratio is None:
            native_cells = "not run | -"
        else:
            native_same = "" if r.native_identical else " (BLOCKS DIFFER)"
            native_cells = f"{fmt_ns(statistics.median(r.native_ns))} | {r.native_ratio:.2f}x{native_same}"
        if r.pyxy_ns:
            lo, hi = r.speedup_iqr
            if min_run == 1:
                same = " (identical)" if r.identical else " (**DIFFER**)"
            else:
                same = ""
            cells = (
                f"{fmt_ns(r.pyxy_median)} | {fmt_ns(r.opencv_median)} | {r.speedup:.1f}x [{lo:.1f}-{hi:.1f}] | "
                f"{r.pyxy_median / PIXY_FRAME_BUDGET_NS:.1%}"
            )
            blocks = f"{r.pyxy_blocks} / {r.opencv_blocks}{same}"
        else:
            cells, blocks = "- | - | - | -", "-"
        repeats = r.repeats or (len(r.native_ns) if r.native_ns else 0)
        print(f"| {r.photo} | {r.width}x{r.height} | {cells} | {native_cells} | {blocks} | {repeats} |")
    print()


def print_threads(rows: Sequence[dict[str, Any]]) -> None:
    print("## Band-parallel frames: Pipeline(threads=2) vs threads=1\n")
    print(
        "The frame is cut into three horizontal bands per thread (`pyxy._kernels.blobs.band_count`), dealt to "
        "two numba threads in turn; blobs crossing a border are stitched exactly. Calls interleaved; "
        "speed-up = median of per-pair ratios. For reference, the machine's own scaling: `sum_bytes`, a numba "
        "loop that adds up every byte of the same frame, on two threads against one, timed the same way.\n"
    )
    print(
        "| photo | frame | 1 thread | 2 threads | speed-up [interquartile range] | blocks | repeats "
        "| sum_bytes speed-up |"
    )
    print("| --- | --- | ---: | ---: | ---: | --- | ---: | ---: |")
    for r in rows:
        if "error" in r:
            print(f"| {r['photo']} | {r['frame']} | failed: `{r['error']}` | - | - | - | - | - |")
            continue
        same = "identical" if r["identical_blocks"] else "DIFFER"
        print(
            f"| {r['photo']} | {r['frame']} | {fmt_ns(r['one_thread_ns'])} | {fmt_ns(r['two_threads_ns'])} | "
            f"{r['speedup']:.2f}x [{r['speedup_iqr'][0]:.2f}-{r['speedup_iqr'][1]:.2f}] | {same} | {r['repeats']} | "
            f"{r['sum_bytes_speedup']:.2f}x |"
        )
    print()


def print_startup(s: dict[str, dict[str, Any]]) -> None:
    cold, warm = s["cold"], s["warm"]
    print("## Start-up (fresh subprocesses, 320x200 frame)\n")
    print(
        "Cold: a fresh empty NUMBA_CACHE_DIR, so numba compiles every kernel. Warm: the same cache, populated "
        "(median of 3).\n"
    )
    print("| step | cold cache | warm cache |")
    print("| --- | ---: | ---: |")
    rows = [
        ("`import pyxy`", "import_ns"),
        ("first `Pipeline(signatures)` (cold start of a pipeline)", "pipeline_ns"),
        ("a second `Pipeline(...)`, other signatures", "pipeline2_ns"),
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


def print_memory(footprints: Sequence[dict[str, Any]], memory: Sequence[dict[str, Any]]) -> None:
    print("## Footprint and memory\n")
    if footprints:
        print("| photo | `Pipeline.table_nbytes` | CMVision's three uint32 tables |")
        print("| --- | ---: | ---: |")
        for f in footprints:
            print(f"| {f['photo']} | {fmt_bytes(f['table_nbytes'])} | {fmt_bytes(f['cmvision_table_nbytes'])} |")
        print()
    if memory:
        print(
            "Resident memory growth (VmRSS from /proc/self/status), each row a fresh subprocess: after importing "
            "pyxy and warming numba on another pipeline and frame, the RSS before and after "
            "`Pipeline(signatures, max_blocks=None)` and after its first `process(frame)` (the frame is made "
            "before). Peak: VmHWM, reset just before, minus the RSS before. Pages come in 4 KiB units; growth "
            "under about 100 KiB is within malloc's noise. Allocated: what a second such pipeline and its first frame "
            "allocate through Python and numpy (tracemalloc; pages need not be touched, so this can exceed the RSS "
            "growth), held after the frame and at the peak.\n"
        )
        print(
            "| photo | frame | frame bytes | RSS growth after `Pipeline()` | after first frame | peak "
            "| allocated (tracemalloc) held / peak | min_run |"
        )
        print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
        for m in memory:
            print(
                f"| {m['photo']} | {m['frame']} | {fmt_bytes(m['frame_nbytes'])} | {fmt_bytes(m['pipeline_bytes'])} | "
                f"{fmt_bytes(m['first_frame_bytes'])} | {fmt_bytes(m['peak_bytes'])} | "
                f"{fmt_bytes(m['traced_held_bytes'])} / {fmt_bytes(m['traced_peak_bytes'])} | {m['min_run']} |"
            )
        print()


def targets(
    conds: Sequence[ConditionResult], frames: Sequence[FrameResult], startup: dict[str, Any] | None
) -> list[dict[str, Any]]:
    """The issue's targets against this run's figures (only those this run measured)."""
    out: list[dict[str, Any]] = []

    def add(name: str, value: str, met: bool) -> None:
        out.append({"type": "target", "target": name, "measured": value, "met": bool(met)})

    def cond(photo: str, size: tuple[int, int]) -> ConditionResult | None:
        return next((c for c in conds if c.photo == photo and (c.width, c.height) == size), None)

    for size, goal, which, label in [
        ((320, 200), TARGET_ASTRONAUT_320_B2B_NS, "warm", "back to back"),
        ((320, 200), TARGET_ASTRONAUT_320_EVICTED_NS, "cold", "after eviction"),
        ((640, 400), TARGET_ASTRONAUT_640_B2B_NS, "warm", "back to back"),
    ]:
        c = cond("astronaut", size)
        if c is not None:
            t = statistics.median(c.pyxy_warm if which == "warm" else c.pyxy_cold)
            ratio = ""
            if c.peer_warm is not None:
                ratios = c.warm_ratios if which == "warm" else c.cold_ratios
                assert ratios is not None
                ratio = f" ({statistics.median(ratios):.2f}x CMVision)"
            add(
                f"astronaut {size[0]}x{size[1]} {label} under {fmt_ns(goal)} (min_run={c.min_run})",
                fmt_ns(t) + ratio,
                t < goal,
            )
    for f in frames:
        if f.pyxy_ns and (f.width, f.height) in TARGET_OPENCV_SIZES:
            add(
                f"{f.photo} {f.width}x{f.height}: >= {TARGET_OPENCV_SPEEDUP:.0f}x OpenCV interleaved "
                f"(min_run={f.min_run})",
                f"{f.speedup:.1f}x",
                f.speedup >= TARGET_OPENCV_SPEEDUP,
            )
    for c in conds:
        add(
            f"{c.photo} {c.frame}: after eviction <= {TARGET_EVICTED_OVER_B2B}x back to back",
            f"{c.cold_over_warm:.2f}x",
            c.cold_over_warm <= TARGET_EVICTED_OVER_B2B,
        )
    if startup is not None:
        for cache in ("cold", "warm"):
            t = startup[cache]["pipeline_ns"]
            add(
                f"first `Pipeline()` under {fmt_ns(TARGET_PIPELINE_NS)} ({cache} numba cache)",
                fmt_ns(t),
                t < TARGET_PIPELINE_NS,
            )
    return out


def print_targets(rows: Sequence[dict[str, Any]]) -> None:
    if not rows:
        return
    print('## Targets of the issue "Faster than CMVision"\n')
    print(
        "Absolute times depend on this machine's speed of the moment (it drifts by up to 2x); the ratios are "
        "the stable figures.\n"
    )
    print("| target | measured | met |")
    print("| --- | ---: | --- |")
    for r in rows:
        print(f"| {r['target']} | {r['measured']} | {'yes' if r['met'] else '**no**'} |")
    print()


def progress(text: str) -> None:
    if sys.stderr.isatty():
        sys.stderr.write(f"\r\x1b[K{text}")
        sys.stderr.flush()


# --------------------------------------------------------------------------- main


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="pyxy Pipeline vs a CMVision-style C peer and OpenCV, one thread each, on two photographs.",
        epilog="example: python benchmarks/bench_pipeline.py --sizes 320x200,640x400 --sections cmvision,opencv",
    )
    parser.add_argument(
        "--sizes", type=parse_sizes, default=parse_sizes(DEFAULT_SIZES), metavar="WxH,...",
        help=f"frame sizes (default {DEFAULT_SIZES})",
    )  # fmt: skip
    parser.add_argument(
        "--sections", type=parse_choices(SECTIONS), default=list(SECTIONS), metavar="NAME,...",
        help=f"parts to run, any of {','.join(SECTIONS)} (default all)",
    )  # fmt: skip
    parser.add_argument(
        "--photos", type=parse_choices(PHOTOS), default=list(PHOTOS), metavar="NAME,...",
        help=f"photographs, any of {','.join(PHOTOS)} (default both)",
    )  # fmt: skip
    parser.add_argument(
        "--repeat", type=int, default=None, metavar="N",
        help=f"timed pairs per measurement, or rounds in the cmvision section (default: about "
        f"{TIME_PER_MEASUREMENT_S:.0f} s per measurement)",
    )  # fmt: skip
    parser.add_argument(
        "--seconds", type=float, default=TIME_PER_MEASUREMENT_S, metavar="S",
        help=f"seconds of timing per measurement when --repeat is not given (default {TIME_PER_MEASUREMENT_S})",
    )  # fmt: skip
    parser.add_argument(
        "--min-run", type=int, default=2,
        help="pyxy's min_run in the cmvision section and the memory subprocesses (default 2, Pixy's default)",
    )  # fmt: skip
    parser.add_argument(
        "--opencv-min-run", type=int, default=1,
        help="pyxy's min_run in the opencv and native sections (default 1: exactly OpenCV's result)",
    )  # fmt: skip
    parser.add_argument("--no-startup", action="store_true", help="skip the start-up section")
    parser.add_argument("--no-threads", action="store_true", help="skip the two-thread section")
    parser.add_argument("--threads-only", action="store_true", help="only the two-thread section")
    parser.add_argument("--no-native", action="store_true", help="skip the native (C) backend column")
    parser.add_argument("--json", action="store_true", help="one JSON object per line instead of markdown")
    args = parser.parse_args(argv)
    if args.repeat is not None and args.repeat < 2:
        parser.error("--repeat must be at least 2")
    if args.min_run < 1 or args.opencv_min_run < 1:
        parser.error("min_run must be at least 1")
    sections = set(args.sections)
    if args.threads_only:
        sections = {"threads"}
    for flag, name in ((args.no_startup, "startup"), (args.no_threads, "threads"), (args.no_native, "native")):
        if flag:
            sections.discard(name)

    photos = [load_photo(name) for name in args.photos]
    info = machine()
    lib, peer_note = (None, "")
    if "cmvision" in sections:
        lib, peer_note = cmvision.build()
        if lib is None:
            peer_note = f"CMVision column skipped: {peer_note}"
    evict = Evictor() if "cmvision" in sections else None

    conds: list[ConditionResult] = []
    frames: list[FrameResult] = []
    for photo in photos:
        for w, h in args.sizes:
            if "cmvision" in sections:
                assert evict is not None
                progress(f"{photo.name} {w}x{h}: pyxy and CMVision, after eviction and back to back ...")
                conds.append(bench_conditions(photo, (w, h), args.min_run, lib, evict, args.repeat, args.seconds))
            if "opencv" in sections or ("native" in sections and native.available()):
                progress(f"{photo.name} {w}x{h}: pyxy and OpenCV / native, interleaved ...")
                with_opencv, with_native = "opencv" in sections, "native" in sections
                frames.append(
                    bench_frame(photo, (w, h), args.opencv_min_run, args.repeat, args.seconds, with_opencv, with_native)
                )
    threads = []
    if "threads" in sections and (os.cpu_count() or 1) >= 2:
        for photo in photos[:1]:
            for w, h in [size for size in args.sizes if size[0] * size[1] >= 1920 * 1080]:
                progress(f"{photo.name} {w}x{h} with two threads ...")
                threads.append(bench_threads(photo, (w, h), args.repeat, args.seconds))
    startup = None
    if "startup" in sections:
        progress("start-up subprocesses (cold numba cache, then warm) ...")
        startup = bench_startup()
    footprints, memory = [], []
    if "memory" in sections:
        for photo in photos:
            pipeline = pyxy.Pipeline(photo.signatures, min_run=args.min_run, max_blocks=None)
            tables = sum(t.astype(np.uint32).nbytes for t in pyxy.class_tables(photo.signatures))
            footprints.append(
                {"type": "footprint", "photo": photo.name, "table_nbytes": pipeline.table_nbytes,
                 "cmvision_table_nbytes": tables}
            )  # fmt: skip
            for size in args.sizes:
                progress(f"memory subprocess {photo.name} {size[0]}x{size[1]} ...")
                memory.append(memory_run(photo.name, size, args.min_run))
    progress("")
    goals = targets(conds, frames, startup)

    if args.json:
        print(json.dumps(info))
        if "cmvision" in sections:
            print(json.dumps({"type": "cmvision_build", "built": lib is not None, "note": peer_note}))
        for c in conds:
            print(json.dumps(c.record()))
        for f in frames:
            print(json.dumps(f.record()))
        for t in threads:
            print(json.dumps(t))
        if startup is not None:
            for cache, values in startup.items():
                print(json.dumps({"type": "startup", "cache": cache, **{k: int(v) for k, v in values.items()}}))
        for record in (*footprints, *memory, *goals):
            print(json.dumps(record))
    else:
        print_machine(info)
        if conds or frames:
            print_photos(photos)
        if conds:
            print_conditions(conds, args.min_run, peer_note)
        if frames:
            print_frames(frames, args.opencv_min_run)
        if threads:
            print_threads(threads)
        if startup is not None:
            print_startup(startup)
        if footprints or memory:
            print_memory(footprints, memory)
        print_targets(goals)
    status = 0
    if any(c.peer_same is False for c in conds):
        print("**Warning:** CMVision and pyxy(min_run=1) found different blobs on some frame.", file=sys.stderr)
        status = 1
    if args.opencv_min_run == 1 and not all(f.identical for f in frames if f.pyxy_ns):
        print("**Warning:** pyxy and OpenCV found different blocks on some frame.", file=sys.stderr)
        status = 1
    if any(f.native_identical is False for f in frames):
        print("**Warning:** the native and numba backends gave different blocks on some frame.", file=sys.stderr)
        status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
