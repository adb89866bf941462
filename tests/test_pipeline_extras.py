"""Beyond Pixy 1: band-parallel frames identical to one pass, ROI, shape statistics."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import ndimage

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


# --------------------------------------------------------------------------- threads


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


# --------------------------------------------------------------------------- ROI


@given(data=st.data())
def test_roi_equals_the_cropped_frame_in_frame_coordinates(data: st.DataObject) -> None:
    frame = load_rgb(ASTRONAUT, 160)
    height, width = frame.shape[:2]
    x = data.draw(st.integers(0, width - 1))
    y = data.draw(st.integers(0, height - 1))
    w = data.draw(st.integers(1, width - x))
    h = data.draw(st.integers(1, height - y))
    threads = data.draw(st.sampled_from([1, 2, 3]))
    got = all_blocks(frame, min_run=1, min_area=1, roi=(x, y, w, h), threads=threads)
    crop = all_blocks(np.ascontiguousarray(frame[y : y + h, x : x + w]), min_run=1, min_area=1)
    assert [(b.signature, b.x - x, b.y - y, b.width, b.height, b.area) for b in got] == [
        (b.signature, b.x, b.y, b.width, b.height, b.area) for b in crop
    ]
    for a, b in zip(got, crop, strict=True):
        assert a.cx == pytest.approx(b.cx + x)
        assert a.cy == pytest.approx(b.cy + y)


def test_roi_errors_name_the_argument() -> None:
    frame = np.zeros((200, 320, 3), np.uint8)
    with pytest.raises(pyxy.FrameError, match=r"roi .* does not fit in the frame of 320x200"):
        pyxy.Pipeline(SIGS, roi=(300, 0, 40, 10)).process(frame)
    for roi, match in [((0, 0, 0, 5), "roi width and height"), ((1, 2, 3), r"roi must be \(x, y"), ("abcd", "roi")]:
        with pytest.raises(pyxy.ParameterError, match=match):
            pyxy.Pipeline(SIGS, roi=roi)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="roi x"):
        pyxy.Pipeline(SIGS, roi=(0.5, 0, 4, 4))  # type: ignore[arg-type]
    with pytest.raises(pyxy.ParameterError, match="threads"):
        pyxy.Pipeline(SIGS, threads=0)
    with pytest.raises(TypeError, match="orientation"):
        pyxy.Pipeline(SIGS, orientation="yes")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- shape


RED = pyxy.Signature(hue=(245, 10), saturation=(100, 255))


def moments_reference(mask: np.ndarray) -> tuple[float, float, float]:
    """Orientation (degrees, counter-clockwise, y up), major, minor from cv2.moments."""
    m = cv2.moments(mask.astype(np.uint8), binaryImage=True)
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    spread = np.hypot((mu20 - mu02) / 2, mu11)
    major = 4 * np.sqrt((mu20 + mu02) / 2 + spread)
    minor = 4 * np.sqrt(max((mu20 + mu02) / 2 - spread, 0))
    return float(-np.degrees(0.5 * np.arctan2(2 * mu11, mu20 - mu02))), float(major), float(minor)


@pytest.mark.parametrize("degrees", [0, 15, 30, 45, 60, 89, -20, -45, -75])
def test_orientation_and_axes_match_opencv_moments(degrees: int) -> None:
    frame = np.zeros((240, 320, 3), np.uint8)
    # cv2.ellipse turns clockwise in image coordinates: -degrees is counter-clockwise with y up.
    cv2.ellipse(frame, (160, 120), (70, 22), -degrees, 0, 360, (230, 20, 20), -1)
    (block,) = pyxy.Pipeline(RED, min_run=1, orientation=True, rules="exact").process(frame)
    angle, major, minor = moments_reference(pyxy.classify(frame, RED) == 1)
    assert block.angle == round(angle) or abs(block.angle - angle) <= 0.5 + 1e-9
    assert abs(((block.angle - degrees) + 90) % 180 - 90) <= 1
    assert block.major == pytest.approx(major, rel=1e-9)
    assert block.minor == pytest.approx(minor, rel=1e-9)
    assert block.major == pytest.approx(140, rel=0.03)
    assert block.minor == pytest.approx(44, rel=0.05)
    assert 0.6 < block.elongation < 0.72


def test_shape_of_rectangle_disc_and_pixel() -> None:
    frame = np.zeros((100, 100, 3), np.uint8)
    frame[10:20, 10:50] = (230, 20, 20)
    cv2.circle(frame, (70, 70), 15, (230, 20, 20), -1)
    frame[95, 95] = (230, 20, 20)
    disc, rect, pixel = pyxy.Pipeline(RED, min_run=1, min_area=1, orientation=True, rules="exact").process(
        frame
    )  # by area
    assert (rect.area, disc.area, pixel.area) == (400, disc.area, 1)
    assert rect.density == 1.0
    assert rect.angle == 0
    assert disc.elongation < 0.03
    assert disc.density == disc.area / (disc.width * disc.height)
    assert disc.density == pytest.approx(np.pi * 15**2 / 31**2, abs=0.02)
    assert (pixel.major, pixel.minor, pixel.elongation, pixel.angle) == (0.0, 0.0, 0.0, 0)
    # Without orientation=True plain blocks keep Pixy's angle 0.
    assert all(b.angle == 0 for b in pyxy.Pipeline(RED, min_run=1, min_area=1, rules="exact").process(frame))


def test_shape_on_photo_blobs_matches_opencv_per_blob() -> None:
    frame = load_rgb(ASTRONAUT, 256)
    blocks = pyxy.Pipeline(SIGS, min_run=1, min_area=30, max_blocks=None, orientation=True, rules="exact").process(
        frame
    )
    labels = pyxy.classify(frame, SIGS)
    checked = 0
    for slot in SIGS:
        components, count = ndimage.label(labels == slot)
        for i in range(1, count + 1):
            mask = components == i
            area = int(mask.sum())
            if area < 30:
                continue
            ys, xs = np.nonzero(mask)
            (block,) = [
                b for b in blocks if b.signature == slot and (b.left, b.top) == (xs.min(), ys.min()) and b.area == area
            ]
            angle, major, minor = moments_reference(mask)
            assert abs(block.angle - angle) <= 0.5 + 1e-6 or abs(abs(block.angle - angle) - 180) <= 0.5 + 1e-6
            assert block.major == pytest.approx(major, rel=1e-6, abs=1e-6)
            assert block.minor == pytest.approx(minor, rel=1e-6, abs=1e-6)
            assert block.density == pytest.approx(area / (block.width * block.height))
            checked += 1
    assert checked >= 10
