"""The pipeline benchmark still runs, and its CMVision-style peer finds exactly pyxy's blobs.

The peer (benchmarks/cmvision/cmvision.c, through benchmarks/cmvision/peer.py)
is loaded by file path, so the benchmark script's own start-up (it sets
NUMBA_NUM_THREADS) stays out of the test process; the script itself runs in a
subprocess on a tiny frame.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import cv2
import numpy as np
import pytest

import pyxy
from conftest import DATA
from pyxy import sample

BENCHMARKS = Path(__file__).parent.parent / "benchmarks"


def _load_peer() -> ModuleType:
    spec = importlib.util.spec_from_file_location("cmvision_peer", BENCHMARKS / "cmvision" / "peer.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


peer = _load_peer()


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> Any:
    if peer.compiler() is None:
        pytest.skip("no C compiler")
    built, why = peer.build(tmp_path_factory.mktemp("cmvision"))
    if built is None:
        pytest.fail(why)
    return built


def pyxy_blobs(frame: np.ndarray, sigs: pyxy.SignatureSet, min_area: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, centroids)`` of ``Pipeline(min_run=1, max_blocks=None)``, rows as the peer gives them."""
    blocks = pyxy.Pipeline(sigs, min_run=1, max_blocks=None, min_area=min_area, rules="exact").process(frame)
    rows = np.array([(b.signature, b.left, b.top, b.width, b.height, b.area) for b in blocks], np.int64)
    return rows.reshape(-1, 6), np.array([(b.cx, b.cy) for b in blocks], np.float64).reshape(-1, 2)


def check_same(lib: Any, frame: np.ndarray, sigs: pyxy.SignatureSet, min_area: int = 20) -> int:
    """Assert the peer's regions are pyxy's blobs (boxes, areas, centroids), sorted by area; returns the count."""
    cmv = peer.CMVision(lib, pyxy.class_tables(sigs), min_area=min_area)
    call = cmv.prepare(cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL))
    n = call()
    assert n >= 0
    theirs, their_centroids = cmv.rows(n), cmv.centroids(n)
    ours, our_centroids = pyxy_blobs(frame, sigs, min_area)
    assert np.all(np.diff(theirs[:, 5]) <= 0), "not sorted by area"
    assert theirs.shape == ours.shape
    to, tt = np.lexsort(ours.T[::-1]), np.lexsort(theirs.T[::-1])
    np.testing.assert_array_equal(theirs[tt], ours[to])
    np.testing.assert_allclose(their_centroids[tt], our_centroids[to], rtol=0, atol=1e-9)
    assert call() == n  # a second call on the same buffers gives the same count
    return n


def test_peer_matches_pyxy_on_astronaut_320x200(lib: Any) -> None:
    frame = np.ascontiguousarray(cv2.resize(sample.astronaut(), (320, 200), interpolation=cv2.INTER_AREA))
    assert check_same(lib, frame, sample.astronaut_signatures()) > 10


def test_peer_matches_pyxy_on_rocket_red_640x400(lib: Any) -> None:
    """Many thin lattice blobs; the run buffer has to grow from its first size."""
    bgr = cv2.imread(str(DATA / "rocket.jpg"), cv2.IMREAD_COLOR)
    small = cv2.resize(bgr, (640, 400), interpolation=cv2.INTER_AREA)
    frame = np.ascontiguousarray(cv2.cvtColor(small, cv2.COLOR_BGR2RGB))
    sigs = pyxy.SignatureSet({1: pyxy.Signature(hue=(230, 30), saturation=(60, 255))})
    assert check_same(lib, frame, sigs) > 10


RED, GREEN, BLACK = (255, 0, 0), (0, 255, 0), (0, 0, 0)
RED_GREEN = pyxy.SignatureSet(
    {1: pyxy.Signature(hue=(245, 10), saturation=(100, 255)), 2: pyxy.Signature(hue=(70, 100), saturation=(100, 255))}
)


def test_peer_joins_runs_that_share_a_column_only(lib: Any) -> None:
    """Runs ending together on two rows: the next runs touch only diagonally and stay apart (4-connectivity)."""
    frame = np.zeros((4, 9, 3), np.uint8)
    frame[0:2, 0:3] = RED  # ends at column 2 on rows 0 and 1
    frame[2:4, 3:6] = RED  # starts at column 3 on rows 2 and 3: diagonal contact only
    frame[0:2, 6:9] = RED  # and the same the other way round
    assert check_same(lib, frame, RED_GREEN, min_area=1) == 3


@pytest.mark.parametrize("seed", range(6))
def test_peer_matches_pyxy_on_random_frames(lib: Any, seed: int) -> None:
    rng = np.random.default_rng(seed)
    palette = np.array([RED, GREEN, BLACK, (200, 30, 30), (30, 200, 60)], np.uint8)
    h, w = rng.integers(1, 40, size=2)
    # blocky noise: random cells, then upscaled so that runs and blobs of several sizes occur
    cells = palette[rng.integers(0, len(palette), size=(max(h // 2, 1), max(w // 2, 1)))]
    frame = np.ascontiguousarray(cv2.resize(cells, (int(w), int(h)), interpolation=cv2.INTER_NEAREST))
    check_same(lib, frame, RED_GREEN, min_area=1)
    check_same(lib, frame, RED_GREEN, min_area=3)


@pytest.mark.parametrize(("low", "high"), [(1, 2), (2, 1)])
def test_peer_gives_an_overlapping_pixel_to_the_lowest_class(lib: Any, low: int, high: int) -> None:
    """Two signatures accepting one colour: the pixel is the lower slot's, as in pyxy, whatever else accepts it."""
    frame = np.zeros((8, 10, 3), np.uint8)
    frame[1:7, 1:5] = (255, 20, 20)  # saturation 235: both signatures
    frame[1:7, 5:9] = (255, 140, 140)  # saturation 115: the broad one only
    broad = pyxy.Signature(hue=(245, 10), saturation=(50, 255))
    narrow = pyxy.Signature(hue=(250, 5), saturation=(150, 255))
    sigs = pyxy.SignatureSet({low: broad, high: narrow})
    # broad in slot 1: one blob of both colours; broad in slot 2: the narrow one takes the left half
    assert check_same(lib, frame, sigs, min_area=1) == (1 if low == 1 else 2)


def test_benchmark_runs_on_a_tiny_frame() -> None:
    """The benchmark script end to end (the timed sections only), a 64x40 frame, three repeats."""
    proc = subprocess.run(
        [
            sys.executable, str(BENCHMARKS / "bench_pipeline.py"), "--sizes", "64x40", "--repeat", "3",
            "--sections", "cmvision,opencv,native", "--json",
        ],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    records = [json.loads(line) for line in proc.stdout.splitlines()]
    kinds = {r["type"] for r in records}
    assert {"machine", "cmvision", "opencv"} <= kinds
    for r in records:
        if r["type"] == "cmvision":
            assert r["pyxy_back_to_back_us"] > 0
            assert r["pyxy_after_eviction_us"] > 0
            if r["cmvision_regions"] is not None:
                assert r["cmvision_same_blobs"] is True
        if r["type"] == "opencv":
            assert r["identical_blocks"] is True


def test_call_overhead_benchmark_runs_on_a_tiny_frame() -> None:
    """benchmarks/bench_call_overhead.py end to end: a 64x40 frame, three rounds, every contender timed."""
    proc = subprocess.run(
        [sys.executable, str(BENCHMARKS / "bench_call_overhead.py"), "--size", "64x40", "--rounds", "3", "--json"],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    assert record["size"] == [64, 40]
    names = [row["call"] for row in record["calls"]]
    assert 'process, rules="pixy", one numba call' in names
    assert all(row["back_to_back_ns"] > 0 and row["after_eviction_ns"] > 0 for row in record["calls"])
