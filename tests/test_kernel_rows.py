"""The fused kernel's row stages (pyxy._kernels.blobs) against plain-loop oracles.

The whole classification is checked against ``cv2.cvtColor`` for all 2**24
colours in ``test_color.py``; here are the pieces that test cannot see on
its own: the division-free reciprocals on every machine, the boundary
finder, the scratch reused between frames, and the record layout.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba import njit

import naive
import pyxy
from conftest import ASTRONAUT, DATA, load_rgb
from kernel_checks import row_runs
from pyxy._kernels import blobs as kb
from pyxy.color import H_DIV, S_DIV


def test_one_float32_division_gives_both_opencv_division_tables() -> None:
    # The kernel's S_DIV[v] and H_DIV[d] from q = 1 / (v * d), in IEEE float32
    # (correctly rounded everywhere), for every pair with 0 <= d <= v <= 255.
    v, d = np.meshgrid(np.arange(256), np.arange(256), indexing="ij")
    valid = d <= v
    fv = np.maximum(v, 1).astype(np.float32)
    fd = np.maximum(d, 1).astype(np.float32)
    q = np.float32(1.0) / (fv * fd)
    s_div = (np.float32(1044480.0) * (q * fd) + np.float32(0.5)).astype(np.int32)
    h_div = (np.float32(1048576.0 / 6.0) * (q * fv) + np.float32(0.5)).astype(np.int32)
    assert np.array_equal(s_div[valid & (v > 0)], S_DIV[v[valid & (v > 0)]])
    assert np.array_equal(h_div[valid & (d > 0)], H_DIV[d[valid & (d > 0)]])
    assert valid.sum() == 32896


@pytest.mark.parametrize("bgr", [False, True])
def test_row_hsv_equals_the_reference_loop(bgr: bool) -> None:
    # The vectorised row loop against the plain per-pixel form (pyxy.hsv_full),
    # on every (max, min) pair with the third channel at both ends and between.
    hi, lo = np.meshgrid(np.arange(256), np.arange(256), indexing="ij")
    keep = lo <= hi
    hi, lo = hi[keep], lo[keep]
    pixels = []
    for mid in (lo, hi, (lo + hi) // 2):
        for order in ((hi, mid, lo), (lo, hi, mid), (mid, lo, hi), (hi, lo, mid)):
            pixels.append(np.stack(order, axis=1))
    frame = np.ascontiguousarray(np.concatenate(pixels).astype(np.uint8)[None])
    n = frame.shape[1]
    h, s, v = (np.empty(n, np.uint8) for _ in range(3))
    kb._row_hsv(frame.reshape(-1), bgr, n, h, s, v)
    expected = pyxy.hsv_full(frame, channels="bgr" if bgr else "rgb")[0]
    assert np.array_equal(np.stack([h, s, v], axis=1), expected)


@given(
    classes=st.lists(st.integers(0, 7), min_size=1, max_size=140),
    stretch=st.integers(1, 9),
    min_run=st.integers(1, 4),
    x0=st.integers(0, 9),
)
def test_row_runs_equal_a_byte_loop(classes: list[int], stretch: int, min_run: int, x0: int) -> None:
    classes = [c for c in classes for _ in range(stretch)]  # long stretches skip whole 64-pixel steps
    assert row_runs(classes, min_run, x0) == naive.runs(classes, min_run)


def test_row_runs_see_a_boundary_in_every_byte_of_a_word() -> None:
    for width in (1, 7, 8, 9, 16, 17, 63, 64, 65, 127, 128, 129):
        for at in range(width):
            for before, after in ((0, 3), (5, 0), (2, 6)):
                classes = [before] * at + [after] * (width - at)
                for min_run in (1, 2, 8):
                    assert row_runs(classes, min_run) == naive.runs(classes, min_run), (width, at, min_run)


def test_row_runs_of_a_checkerboard_row_fill_every_entry() -> None:
    classes = [1, 2] * 20 + [1]
    assert row_runs(classes, 1) == [(x, x, classes[x]) for x in range(41)]
    assert row_runs(classes, 2) == []


@pytest.mark.usefixtures("backend")
def test_reused_scratch_gives_what_a_fresh_pipeline_gives() -> None:
    # One Pipeline keeps its kernel buffers between frames: nothing of one
    # frame may leak into the next.
    sigs = pyxy.sample.astronaut_signatures()
    photo = load_rgb(ASTRONAUT, 320)
    rocket = load_rgb(DATA / "rocket.jpg", 320)[: photo.shape[0]]
    blank = np.zeros_like(photo)
    used = pyxy.Pipeline(sigs, max_blocks=None)
    for frame in (photo, rocket, blank, photo[::-1].copy(), photo, blank, rocket):
        expected = pyxy.Pipeline(sigs, max_blocks=None).process(frame)
        assert used.process(frame) == expected


def test_raw_blob_record_layout() -> None:
    dt = kb.RAW_BLOB_DTYPE
    assert dt.itemsize == 64
    offsets = {name: dt.fields[name][1] for name in dt.names}
    assert offsets == {
        "sum_x": 0, "sum_y": 8, "sum_xx": 16, "sum_yy": 24, "sum_xy": 32, "area": 40, "first": 44,
        "left": 48, "top": 50, "right": 52, "bottom": 54, "signature": 56, "angle": 58,
    }  # fmt: skip
    assert pyxy.RAW_BLOB_DTYPE is dt


def test_frames_wider_than_the_records_allow_are_refused() -> None:
    pipeline = pyxy.Pipeline(pyxy.sample.astronaut_signatures())
    wide = np.lib.stride_tricks.as_strided(np.zeros(3, np.uint8), (1, kb.MAX_FRAME_SIDE + 1, 3), (0, 0, 1))
    with pytest.raises(pyxy.FrameError, match="65535 px on a side"):
        pipeline.process(wide)


def test_classification_tables_are_the_boxes() -> None:
    pipeline = pyxy.Pipeline(pyxy.sample.astronaut_signatures())
    assert pipeline.table_nbytes == 3 * 7
    assert pyxy.Pipeline(pyxy.SignatureSet()).table_nbytes == 0


# --------------------------------------------------------------------------- the change mask and trailing zeros


@njit(cache=False)
def _compiled_change_mask(row: np.ndarray, x: int) -> np.uint64:
    return kb.change_mask64(row, x)


@njit(cache=False)
def _compiled_trailing_zeros(word: np.uint64) -> int:
    return kb.trailing_zeros(word)


@given(row=st.lists(st.integers(0, 255), min_size=65, max_size=200), data=st.data())
def test_the_compiled_change_mask_is_the_python_one(row: list[int], data: st.DataObject) -> None:
    buf = np.array(row, np.uint8)
    x = data.draw(st.integers(1, len(row) - 64))
    assert int(_compiled_change_mask(buf, x)) == int(kb.change_mask64(buf, x))


def test_the_change_mask_sees_each_of_its_64_bits() -> None:
    for at in range(64):
        buf = np.zeros(80, np.uint8)
        buf[1 + at :] = 7
        assert int(_compiled_change_mask(buf, 1)) == 1 << at
        assert int(kb.change_mask64(buf, 1)) == 1 << at


@given(st.integers(1, 2**64 - 1))
def test_the_compiled_trailing_zeros_are_the_python_ones(word: int) -> None:
    expected = (word & -word).bit_length() - 1
    assert _compiled_trailing_zeros(np.uint64(word)) == expected == kb.trailing_zeros(np.uint64(word))


def test_the_compiled_change_mask_refuses_a_strided_row() -> None:
    from numba.core.errors import TypingError

    with pytest.raises(TypingError):
        _compiled_change_mask(np.zeros(200, np.uint8)[::2], 1)


def test_a_row_of_no_pixels_has_no_runs_and_reads_nothing() -> None:
    buf = np.full(kb.class_room(0), 255, np.uint8)  # the lead only: there is no pixel 0 to read
    runs = np.full(2, -9, np.int64)
    assert kb._row_runs(buf, 0, 0, 1, runs, runs.copy(), runs.copy()) == 0
    assert (buf == 255).all()
