"""Band-parallel frames (``Pipeline(threads=N)``, ``find_blobs_banded``) identical to one pass."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import pyxy
from conftest import ASTRONAUT, DATA, load_rgb
from pyxy import sample
from pyxy._kernels import blobs as kb

# Every test here runs on each available kernel backend (numba, native).
pytestmark = pytest.mark.usefixtures("backend")

SIGS = sample.astronaut_signatures()
PALETTE = np.array([(0, 0, 0), (230, 120, 40), (200, 20, 20), (30, 40, 200), (128, 128, 128)], np.uint8)


def all_blocks(frame: np.ndarray, **options: object) -> pyxy.Blocks:
    """Every block; the exact components unless ``rules`` says otherwise."""
    options.setdefault("rules", "exact")
    return pyxy.Pipeline(SIGS, max_blocks=None, **options).process(frame)  # type: ignore[arg-type]


@pytest.mark.parametrize("threads", [2, 3, 4, 7, 200])
@pytest.mark.parametrize(("min_run", "min_area"), [(1, 0), (2, 20), (3, 5)])
def test_bands_give_the_single_pass_blocks_on_photos(threads: int, min_run: int, min_area: int) -> None:
    for frame in (load_rgb(ASTRONAUT), load_rgb(DATA / "rocket.jpg", 320), load_rgb(DATA / "retina.jpg", 400)):
        for rules in ("exact", "pixy"):
            one = all_blocks(frame, min_run=min_run, min_area=min_area, rules=rules)
            assert all_blocks(frame, min_run=min_run, min_area=min_area, threads=threads, rules=rules) == one


def test_bands_on_a_tall_1080p_frame_and_a_checkerboard() -> None:
    frame = cv2.resize(load_rgb(ASTRONAUT), (1920, 1080), interpolation=cv2.INTER_CUBIC)
    assert all_blocks(frame, threads=2) == all_blocks(frame)
    board = np.zeros((64, 48, 3), np.uint8)
    board[(np.indices((64, 48)).sum(0) % 2) == 1] = (230, 120, 40)
    board[(np.indices((64, 48)).sum(0) % 2) == 0] = (200, 20, 20)
    assert all_blocks(board, min_run=1, min_area=0, threads=5) == all_blocks(board, min_run=1, min_area=0)


def test_a_blob_spanning_every_band_is_stitched_once() -> None:
    # A serpentine of one colour that crosses every band border several times.
    frame = np.zeros((120, 60, 3), np.uint8)
    frame[:, 2:4] = (230, 120, 40)
    for y in range(0, 120, 10):
        frame[y : y + 2, 2:58] = (230, 120, 40)
        frame[y : y + 10, 56:58] = (230, 120, 40)
    one = all_blocks(frame, min_run=1, min_area=1)
    assert len(one) == 1
    for threads in (2, 3, 6, 11, 120):
        assert all_blocks(frame, min_run=1, min_area=1, threads=threads) == one


def test_band_count_keeps_bands_between_threads_and_rows() -> None:
    assert kb.band_count(2160, 2) == 6  # three bands per thread on a tall frame
    assert kb.band_count(130, 2) == 4  # bands of at least MIN_BAND_ROWS rows ...
    assert kb.band_count(100, 2) == 2  # ... and as many for every thread
    assert kb.band_count(40, 4) == 4  # never fewer bands than threads
    assert kb.band_count(3, 8) == 3  # nor more bands than rows
    for rows in range(1, 300, 7):
        for threads in range(1, 10):
            bands = kb.band_count(rows, threads)
            assert min(threads, rows) <= bands <= min(rows, 3 * threads)
            assert bands % threads == 0 or bands == rows


@pytest.mark.parametrize("min_run", [1, 2])
def test_more_bands_than_threads_are_dealt_out_and_stitched_exactly(min_run: int) -> None:
    # The kernel directly: every band count on 1, 2 and 3 threads gives the
    # single-pass rows (as a set: the banded kernel emits in another order).
    frame = load_rgb(ASTRONAUT)
    boxes = pyxy.color.colour_table(SIGS).boxes
    height, width = frame.shape[:2]

    def rows(n: int, out: np.ndarray) -> list[tuple[int, ...]]:
        return sorted(tuple(int(v) for v in row) for row in out[:n].tolist())

    out = np.empty(kb.output_capacity(height, width, min_run, 0), kb.RAW_BLOB_DTYPE)
    work = np.empty(kb.work_size(width, min_run), np.int64)
    row_bytes = np.empty(kb.row_bytes_size(width), np.uint8)
    one = rows(kb.find_blobs(frame, boxes, False, min_run, 0, 0, width, 0, height, out, work, row_bytes), out)
    for n_threads in (1, 2, 3):
        for n_bands in (1, 2, 5, 6, 13, height):
            n = kb.find_blobs_banded(frame, boxes, False, min_run, 0, 0, width, 0, height, n_bands, n_threads, out)
            assert rows(n, out) == one, (n_bands, n_threads)


@given(
    cells=st.lists(st.integers(0, 4), min_size=1, max_size=600),
    width=st.integers(1, 30),
    threads=st.integers(2, 9),
    min_run=st.integers(1, 3),
    min_area=st.integers(0, 6),
)
def test_bands_property(cells: list[int], width: int, threads: int, min_run: int, min_area: int) -> None:
    rows = max(1, len(cells) // width)
    index = np.resize(np.array(cells), rows * width).reshape(rows, width)
    frame = PALETTE[index]
    one = all_blocks(frame, min_run=min_run, min_area=min_area)
    assert all_blocks(frame, min_run=min_run, min_area=min_area, threads=threads) == one
    pixy = all_blocks(frame, min_run=min_run, min_area=min_area, rules="pixy")
    assert all_blocks(frame, min_run=min_run, min_area=min_area, threads=threads, rules="pixy") == pixy
