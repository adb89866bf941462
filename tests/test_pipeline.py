"""Pipeline.process against the plain-loop oracle (tests/naive.py) and scipy.ndimage.label.

Hand-drawn frames are ASCII pictures: ``.`` background, ``r`` red (slot 1),
``g`` green (slot 2), ``b`` blue (slot 3), ``o`` orange (no signature).
"""

from __future__ import annotations

import threading
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

import naive
import pyxy
from conftest import ASTRONAUT, DATA, load_rgb
from strategies import options, scenes

# Every test here runs on each available kernel backend (numba, native).
pytestmark = pytest.mark.usefixtures("backend")

S = pyxy.Signature
SIGS = pyxy.SignatureSet(
    {
        1: S(hue=(240, 10), saturation=(120, 255), label="red"),
        2: S(hue=(60, 100), saturation=(100, 255), label="green"),
        3: S(hue=(160, 180), saturation=(100, 255), label="blue"),
    }
)
COLOURS = {".": (0, 0, 0), "r": (220, 10, 10), "g": (20, 200, 30), "b": (10, 20, 230), "o": (255, 128, 0)}


def picture(text: str) -> np.ndarray:
    """An RGB frame from an ASCII picture (one line per row)."""
    lines = [line.strip() for line in text.strip().splitlines()]
    assert len({len(line) for line in lines}) == 1, "ragged picture"
    return np.array([[COLOURS[c] for c in line] for line in lines], np.uint8).reshape(len(lines), len(lines[0]), 3)


def scipy_blobs(frame: np.ndarray, sigs: pyxy.SignatureSet, channels: str, min_run: int, min_area: int) -> Counter:
    """(signature, area, left, top, right, bottom) of every blob, by scipy.ndimage.label per signature."""
    found: Counter = Counter()
    if frame.shape[0] == 0 or frame.shape[1] == 0:
        return found
    classes = np.array(naive.classify(frame, sigs, channels), np.uint8)
    horizontal = np.array([[0, 0, 0], [1, 1, 1], [0, 0, 0]])
    for sig in range(1, pyxy.MAX_SIGNATURES + 1):
        mask = classes == sig
        runs, _ = ndimage.label(mask, structure=horizontal)
        run_length = np.bincount(runs.ravel())
        kept = mask & (run_length[runs] >= min_run)
        labels, n = ndimage.label(kept)
        if n == 0:
            continue
        areas = np.bincount(labels.ravel())
        for label, (rows, cols) in enumerate(ndimage.find_objects(labels), 1):
            if areas[label] >= min_area:
                found[(sig, int(areas[label]), cols.start, rows.start, cols.stop - 1, rows.stop - 1)] += 1
    return found


def as_boxes(blocks) -> Counter:
    return Counter((b.signature, b.area, b.left, b.top, b.right, b.bottom) for b in blocks)


def check(frame: np.ndarray, sigs: pyxy.SignatureSet = SIGS, *, channels: str = "rgb", **opts) -> pyxy.Blocks:
    """Pipeline == oracle, and (without caps) the blob multiset == scipy's; returns the blocks."""
    got = pyxy.Pipeline(sigs, rules="exact", channels=channels, **opts).process(frame)
    assert isinstance(got, pyxy.Blocks)
    expected = naive.process(frame, sigs, channels=channels, **opts, rules="exact")
    assert list(got) == expected
    min_run = opts.get("min_run", 2)
    min_area = opts.get("min_area", 20)
    uncapped = pyxy.Pipeline(
        sigs, rules="exact", channels=channels, min_run=min_run, min_area=min_area, max_blocks=None
    )
    assert as_boxes(uncapped.process(frame)) == scipy_blobs(frame, sigs, channels, min_run, min_area)
    return got


def fields(blocks) -> list[tuple[int, int, int, int, int, int]]:
    return [(b.signature, b.x, b.y, b.width, b.height, b.area) for b in blocks]


ONE = {"min_run": 1, "min_area": 1, "max_blocks": None}


# --- hand-drawn frames ----------------------------------------------------------


def test_empty_frame() -> None:
    assert len(check(np.zeros((20, 30, 3), np.uint8), **ONE)) == 0
    assert len(check(picture("oooo\noooo"), **ONE)) == 0  # a colour no signature holds


def test_full_frame() -> None:
    frame = np.zeros((10, 12, 3), np.uint8)
    frame[:] = COLOURS["r"]
    (block,) = check(frame)
    assert fields([block]) == [(1, 6, 5, 12, 10, 120)]
    assert (block.left, block.top, block.right, block.bottom) == (0, 0, 11, 9)
    assert (block.cx, block.cy) == (5.5, 4.5)
    assert block.angle == 0
    assert block.index is None
    assert block.age is None


def test_one_pixel() -> None:
    frame = picture(
        """
        .....
        ...g.
        .....
        """
    )
    (block,) = check(frame, **ONE)
    assert fields([block]) == [(2, 3, 1, 1, 1, 1)]
    assert (block.cx, block.cy) == (3.0, 1.0)
    assert len(check(frame, min_run=2, min_area=1)) == 0
    assert len(check(frame, min_run=1, min_area=2)) == 0


@pytest.mark.parametrize(
    "text",
    [
        "r...\n.r..\n..r.\n...r",
        "...r\n..r.\n.r..\nr...",
        "r.r.r\n.r.r.\nr.r.r",
    ],
    ids=["diagonal", "anti-diagonal", "x-pattern"],
)
def test_diagonal_pixels_do_not_join(text: str) -> None:
    frame = picture(text)
    blocks = check(frame, **ONE)
    assert len(blocks) == text.count("r")
    assert all(b.area == 1 for b in blocks)


@pytest.mark.parametrize(
    ("name", "text", "areas"),
    [
        ("U", "r....r\nr....r\nr....r\nrrrrrr", [12]),
        ("inverted U", "rrrrrr\nr....r\nr....r", [10]),
        ("W", "r.r.r\nr.r.r\nr.r.r\nrrrrr", [14]),
        ("comb", "r.r.r.r.r\nr.r.r.r.r\nrrrrrrrrr", [19]),
        ("nested U", "r.....r\nr.rrr.r\nr.r.r.r\nr...r.r\nrrrrr.r\nr.....r\nrrrrrrr", [29]),
        ("H and two", "r.r.g.g\nrrr.ggg\nr.r.g.g", [7, 7]),
        ("staircase", "r......\nrr.....\n.rr....\n..rr...\n...rr..\n....rr.\n.....rr", [13]),
        ("late merge of three", "r..r..r\nr..r..r\nr..r..r\nr.rrr.r\nrrr.rrr", [20]),
    ],
)
def test_shapes_that_merge(name: str, text: str, areas: list[int]) -> None:
    blocks = check(picture(text), **ONE)
    assert [b.area for b in blocks] == areas, name


def test_merge_into_a_blob_that_reaches_less_far() -> None:
    # On the last row the run (columns 1..5) meets the small blob (top 2,
    # column 2) first and the big one (top 0, columns 0..7) second: the merged
    # blob must take the big one's left, top and right.
    frame = picture(
        """
        rrrrrrrr
        .....r..
        ..r..r..
        .rrrrr..
        """
    )
    (block,) = check(frame, **ONE)
    assert (block.area, block.left, block.top, block.right, block.bottom) == (16, 0, 0, 7, 3)
    mirrored = check(np.ascontiguousarray(frame[:, ::-1]), **ONE)
    assert [(b.area, b.left, b.top, b.right, b.bottom) for b in mirrored] == [(16, 0, 0, 7, 3)]


def test_spiral() -> None:
    text = """
        rrrrrrrrrr
        .........r
        rrrrrrrr.r
        r......r.r
        r.rrrr.r.r
        r.r..r.r.r
        r.r....r.r
        r.rrrrrr.r
        r........r
        rrrrrrrrrr
    """
    (block,) = check(picture(text), **ONE)
    assert block.area == text.count("r")
    assert (block.left, block.top, block.right, block.bottom) == (0, 0, 9, 9)
    # Breaking the spiral's outer arm splits it in two.
    broken = text.replace("r........r", "r.........")
    assert sorted(b.area for b in check(picture(broken), **ONE)) == [17, 41]


def checkerboard(rows: int, cols: int, a: str, b: str) -> np.ndarray:
    yy, xx = np.mgrid[:rows, :cols]
    frame = np.empty((rows, cols, 3), np.uint8)
    frame[:] = COLOURS[a]
    frame[(yy + xx) % 2 == 1] = COLOURS[b]
    return frame


@pytest.mark.parametrize(("a", "b"), [("r", "g"), ("r", "."), ("g", "b")])
def test_checkerboard_worst_case(a: str, b: str) -> None:
    frame = checkerboard(23, 37, a, b)
    blocks = check(frame, min_run=1, min_area=0, max_blocks=None)
    assert len(blocks) == 23 * 37 if b != "." else (23 * 37 + 1) // 2
    assert all(blk.area == 1 for blk in blocks)


def test_checkerboard_full_size_does_not_overflow() -> None:
    frame = checkerboard(200, 320, "r", "g")
    blocks = pyxy.Pipeline(SIGS, rules="exact", min_run=1, min_area=0, max_blocks=None).process(frame)
    assert len(blocks) == 200 * 320
    assert Counter(blocks.array["signature"].tolist()) == {1: 32000, 2: 32000}
    assert set(blocks.array["area"].tolist()) == {1}
    # Order: equal areas, so by signature, then top, then left.
    first = [(b.signature, b.top, b.left) for b in blocks[:3]]
    assert first == [(1, 0, 0), (1, 0, 2), (1, 0, 4)]
    assert len(pyxy.Pipeline(SIGS, rules="exact", min_run=1, min_area=0).process(frame)) == 100


def test_wide_comb_merges_hundreds_of_blobs_on_one_row() -> None:
    cols = 1001
    frame = np.zeros((4, cols, 3), np.uint8)
    frame[:3, ::2] = COLOURS["r"]  # 501 teeth ...
    frame[3] = COLOURS["r"]  # ... joined by the last row
    frame[0, 1::4] = COLOURS["g"]  # 250 single green pixels between them
    blocks = check(frame, min_run=1, min_area=0, max_blocks=None)
    assert [(b.signature, b.area) for b in blocks[:1]] == [(1, 3 * 501 + cols)]
    assert len(blocks) == 1 + 250


def test_many_runs_in_one_row() -> None:
    frame = checkerboard(1, 4097, "r", "g")
    blocks = check(frame, min_run=1, min_area=0, max_blocks=None)
    assert len(blocks) == 4097
    tall = checkerboard(4097, 1, "r", "b")
    assert len(check(tall, min_run=1, min_area=0, max_blocks=None)) == 4097


def test_vertical_stripes_of_two_signatures() -> None:
    frame = np.empty((9, 16, 3), np.uint8)
    frame[:, 0::2] = COLOURS["r"]
    frame[:, 1::2] = COLOURS["g"]
    blocks = check(frame, min_run=1, min_area=0, max_blocks=None)
    assert len(blocks) == 16
    assert all((b.height, b.width, b.area) == (9, 1, 9) for b in blocks)


@pytest.mark.parametrize("rows", [1, 2, 7, 33])
def test_width_one_frames(rows: int) -> None:
    frame = np.zeros((rows, 1, 3), np.uint8)
    frame[::3] = COLOURS["r"]
    frame[1::3] = COLOURS["r"]
    blocks = check(frame, **ONE)
    assert sum(b.area for b in blocks) == len(range(0, rows, 3)) + len(range(1, rows, 3))
    assert check(frame, min_run=2, min_area=0) == []


@pytest.mark.parametrize("cols", [1, 2, 7, 33])
def test_height_one_frames(cols: int) -> None:
    frame = np.zeros((1, cols, 3), np.uint8)
    frame[0, ::4] = COLOURS["g"]
    frame[0, 1::4] = COLOURS["g"]
    assert sum(b.area for b in check(frame, **ONE)) == np.count_nonzero(frame[0, :, 1])
    assert len(check(frame, min_run=2, min_area=0)) == len(range(1, cols, 4))


@pytest.mark.parametrize("cols", list(range(1, 18)))
def test_widths_not_multiple_of_eight(cols: int) -> None:
    frame = np.zeros((5, cols, 3), np.uint8)
    frame[1:4, cols // 2 :] = COLOURS["r"]  # touches the right edge
    frame[0, :] = COLOURS["b"]
    frame[4, : (cols + 1) // 2] = COLOURS["g"]
    blocks = check(frame, **ONE)
    assert {b.signature for b in blocks} == {1, 2, 3}
    red = next(b for b in blocks if b.signature == 1)
    assert red.right == cols - 1


@pytest.mark.parametrize("shape", [(0, 10, 3), (10, 0, 3), (0, 0, 3)])
def test_frames_without_pixels(shape) -> None:
    blocks = check(np.zeros(shape, np.uint8), min_run=1, min_area=0)
    assert isinstance(blocks, pyxy.Blocks)
    assert len(blocks) == 0
    assert list(blocks) == []
    assert blocks.array.shape == (0,)
    red = np.full(shape, COLOURS["r"], np.uint8)
    assert len(check(red, min_run=1, min_area=0)) == 0


# --- run filter, min_area, caps ------------------------------------------------------


@pytest.mark.parametrize("min_run", [1, 2, 3, 5, 8])
@pytest.mark.parametrize("at_edge", [False, True])
def test_run_filter_boundary(min_run: int, at_edge: bool) -> None:
    cols = 3 * min_run + 4
    for length, kept in ((min_run - 1, False), (min_run, True), (min_run + 1, True)):
        if length == 0:
            continue
        frame = np.zeros((1, cols, 3), np.uint8)
        start = cols - length if at_edge else 2
        frame[0, start : start + length] = COLOURS["r"]
        blocks = check(frame, min_run=min_run, min_area=0)
        assert len(blocks) == int(kept), (length, min_run)
        if kept:
            assert (blocks[0].left, blocks[0].width) == (start, length)


def test_dropped_run_breaks_a_blob() -> None:
    frame = picture("rrrr\nr...\nrrrr")
    assert sorted(b.area for b in check(frame, min_run=2, min_area=0)) == [4, 4]
    assert [b.area for b in check(frame, min_run=1, min_area=0)] == [9]


def test_runs_are_per_signature() -> None:
    # Abutting runs of two signatures are separate runs, each judged on its own
    # length; the dropped single green pixel leaves the green rows unconnected.
    frame = picture("rrgg\nrrrg\nrggg")
    blocks = check(frame, min_run=2, min_area=0, max_blocks=None)
    assert sorted((b.signature, b.area) for b in blocks) == [(1, 5), (2, 2), (2, 3)]
    # A different colour ends a run even when neither side has a signature ('o' and '.').
    frame = picture("rrorr\nrr.rr")
    assert sorted(b.area for b in check(frame, min_run=2, min_area=0)) == [4, 4]


@pytest.mark.parametrize("min_area", [0, 1, 11, 12, 13])
def test_min_area_boundary(min_area: int) -> None:
    frame = picture("rrrr..\nrrrr..\nrrrr.g\n.....g")  # areas 12 and 2
    areas = [b.area for b in check(frame, min_run=1, min_area=min_area)]
    assert areas == [a for a in (12, 2) if a >= min_area]


BLOBS = picture(
    """
    rrrrr..gggg..bb.
    rrrrr..gggg..bb.
    rrrrr...........
    ........rrr..ggg
    gg......rrr.....
    gg..bbb.....rr..
    """
)  # red 15, 6, 2; green 8, 3, 4; blue 4, 3


@pytest.mark.parametrize("max_blocks", [None, 0, 1, 3, 8, 100])
@pytest.mark.parametrize("per_sig", [None, 0, 1, 2, 3])
def test_caps(max_blocks, per_sig) -> None:
    blocks = check(BLOBS, min_run=1, min_area=0, max_blocks=max_blocks, max_blocks_per_signature=per_sig)
    everything = [(1, 15), (2, 8), (1, 6), (2, 4), (3, 4), (2, 3), (3, 3), (1, 2)]
    if per_sig is not None:
        seen: Counter = Counter()
        chosen = []
        for sig, area in everything:
            seen[sig] += 1
            if seen[sig] <= per_sig:
                chosen.append((sig, area))
        everything = chosen
    if max_blocks is not None:
        everything = everything[:max_blocks]
    assert [(b.signature, b.area) for b in blocks] == everything


def test_default_options() -> None:
    pipeline = pyxy.Pipeline(SIGS, rules="exact")
    assert (pipeline.min_run, pipeline.min_area, pipeline.max_blocks, pipeline.max_blocks_per_signature) == (
        2,
        20,
        100,
        None,
    )
    frame = np.zeros((40, 40, 3), np.uint8)
    frame[0:4, 0:5] = COLOURS["r"]  # area 20: kept
    frame[10:13, 10:16] = COLOURS["r"]  # area 18: dropped
    frame[20:30, 20] = COLOURS["g"]  # runs of 1: dropped
    assert fields(check(frame)) == [(1, 2, 2, 5, 4, 20)]
    stripes = np.zeros((4, 400, 3), np.uint8)
    stripes[:, ::4] = stripes[:, 1::4] = COLOURS["b"]  # 100 blobs of 8 pixels
    assert len(pyxy.Pipeline(SIGS, rules="exact", min_area=8).process(stripes)) == 100
    stripes[:, -4:] = COLOURS["b"]
    assert len(pyxy.Pipeline(SIGS, rules="exact", min_area=8).process(stripes)) == 100  # 101 blobs, capped at 100


# --- ordering -----------------------------------------------------------------------


def test_order_area_then_signature_then_top_then_left() -> None:
    frame = picture(
        """
        ....gg..rr
        bb........
        ..........
        rr.....rr.
        """
    )
    blocks = check(frame, min_run=1, min_area=0)
    assert [(b.signature, b.top, b.left) for b in blocks] == [(1, 0, 8), (1, 3, 0), (1, 3, 7), (2, 0, 4), (3, 1, 0)]
    bigger = frame.copy()
    bigger[2, 0] = COLOURS["b"]  # blue grows to area 3 and comes first
    assert [b.signature for b in check(bigger, min_run=1, min_area=0)] == [3, 1, 1, 1, 2]


def test_order_left_before_first_pixel() -> None:
    # Equal area (12), signature and top: the L's left (0) beats the square's
    # (1) although the square's first pixel comes first in raster order.
    frame = picture(
        """
        .rrrr..r
        .rrrr..r
        .rrrr..r
        .......r
        rrrrrrrr
        """
    )
    blocks = check(frame, min_run=1, min_area=0)
    assert [(b.area, b.left, b.top, b.width) for b in blocks] == [(12, 0, 0, 8), (12, 1, 0, 4)]


def test_order_tie_on_area_signature_top_and_left() -> None:
    # Two blobs of area 9, signature 1, top 0, left 0: the square, whose first
    # pixel comes first in raster order, goes before the L around it.
    frame = picture(
        """
        rrr.r
        rrr.r
        rrr.r
        ....r
        rrrrr
        """
    )
    blocks = check(frame, min_run=1, min_area=0)
    assert [(b.area, b.left, b.top, b.width, b.height) for b in blocks] == [(9, 0, 0, 3, 3), (9, 0, 0, 5, 5)]
    (first,) = check(frame, min_run=1, min_area=0, max_blocks=1)
    assert first.width == 3
    (first,) = check(frame, min_run=1, min_area=0, max_blocks_per_signature=1)
    assert first.width == 3


def test_order_tie_uses_first_pixel_of_merged_blob() -> None:
    # Both blobs: area 11, signature 1, top 0, left 0. The inner one's first
    # pixel (0, 3) belongs to its right arm, which its left arm (first pixel
    # (1, 0)) absorbs on row 3; it still comes before the outer one's (0, 5).
    frame = picture(
        """
        ...r.r
        rr.r.r
        rr.r.r
        rrrr.r
        .....r
        rrrrrr
        """
    )
    blocks = check(frame, min_run=1, min_area=0)
    assert [(b.area, b.left, b.top, b.width, b.height) for b in blocks] == [(11, 0, 0, 4, 4), (11, 0, 0, 6, 6)]


def test_result_is_deterministic_and_pipeline_reusable() -> None:
    photo = load_rgb(ASTRONAUT, 160)
    small = BLOBS
    pipeline = pyxy.Pipeline(ASTRONAUT_SIGS, rules="exact", min_run=1, min_area=0, max_blocks=None)
    first = pipeline.process(photo)
    assert pipeline.process(small) == pyxy.Pipeline(
        ASTRONAUT_SIGS, rules="exact", min_run=1, min_area=0, max_blocks=None
    ).process(small)
    assert pipeline.process(np.zeros((0, 4, 3), np.uint8)) == []
    again = pipeline.process(photo)
    assert again == first
    assert again.array.tobytes() == first.array.tobytes()
    assert pipeline(photo) == first


def test_threads_share_one_pipeline() -> None:
    photo = load_rgb(ASTRONAUT, 160)
    frames_ = [photo, photo[::-1].copy(), photo[:, ::-1].copy(), BLOBS]
    pipeline = pyxy.Pipeline(ASTRONAUT_SIGS, rules="exact", min_run=1, min_area=0, max_blocks=None)
    expected = [list(pipeline.process(f)) for f in frames_]
    results: dict[int, list] = {}

    def work(n: int) -> None:
        results[n] = [list(pipeline.process(frames_[(n + i) % 4])) for i in range(12)]

    threads = [threading.Thread(target=work, args=(n,)) for n in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for n in range(4):
        assert results[n] == [expected[(n + i) % 4] for i in range(12)]


# --- random frames -----------------------------------------------------------------------


@given(scene=scenes(), opts=options)
def test_pipeline_equals_oracle(scene: tuple[np.ndarray, pyxy.SignatureSet], opts: dict) -> None:
    frame, sigs = scene
    expected = naive.process(frame, sigs, **opts, rules="exact")
    assert list(pyxy.Pipeline(sigs, rules="exact", **opts).process(frame)) == expected
    bgr = np.ascontiguousarray(frame[..., ::-1])
    assert naive.process(bgr, sigs, channels="bgr", **opts, rules="exact") == expected
    assert list(pyxy.Pipeline(sigs, rules="exact", channels="bgr", **opts).process(bgr)) == expected


@settings(max_examples=25)
@given(scene=scenes(max_side=40), opts=options)
def test_pipeline_equals_oracle_larger_frames(scene: tuple[np.ndarray, pyxy.SignatureSet], opts: dict) -> None:
    frame, sigs = scene
    assert list(pyxy.Pipeline(sigs, rules="exact", **opts).process(frame)) == naive.process(
        frame, sigs, **opts, rules="exact"
    )


@given(scene=scenes(max_side=10), min_run=st.integers(1, 3), min_area=st.integers(0, 4))
def test_blobs_equal_scipy_label(scene: tuple[np.ndarray, pyxy.SignatureSet], min_run: int, min_area: int) -> None:
    frame, sigs = scene
    got = pyxy.Pipeline(sigs, rules="exact", min_run=min_run, min_area=min_area, max_blocks=None).process(frame)
    assert as_boxes(got) == scipy_blobs(frame, sigs, "rgb", min_run, min_area)


# --- photographs ----------------------------------------------------------------------------

ASTRONAUT_SIGS = pyxy.SignatureSet(
    {
        1: S(hue=(4, 18), saturation=(150, 255), label="orange suit"),
        2: S(hue=(240, 3), saturation=(170, 255), label="red stripes"),
        3: S(hue=(170, 195), saturation=(120, 255), label="blue canton"),
    }
)
PHOTOS = {
    "astronaut": (
        ASTRONAUT,
        ASTRONAUT_SIGS,
    ),
    "rocket": (
        DATA / "rocket.jpg",
        pyxy.SignatureSet(
            {1: S(hue=(145, 160), saturation=(100, 255), label="sky"), 2: S(hue=(10, 30), saturation=(100, 255))}
        ),
    ),
    "retina": (
        DATA / "retina.jpg",
        pyxy.SignatureSet(
            {
                1: S(hue=(0, 6), saturation=(200, 255)),
                2: S(hue=(7, 20), saturation=(150, 255)),
                3: S(hue=(210, 250), saturation=(80, 255)),
            }
        ),
    ),
}
PHOTO_OPTIONS = [{}, {"min_run": 1, "min_area": 0, "max_blocks": None}, {"min_run": 3, "max_blocks_per_signature": 2}]


@pytest.mark.parametrize("opts", PHOTO_OPTIONS, ids=["defaults", "everything", "capped"])
@pytest.mark.parametrize("name", list(PHOTOS))
def test_photographs(name: str, opts: dict) -> None:
    path, sigs = PHOTOS[name]
    photo = load_rgb(path, 160)
    blocks = check(photo, sigs, **opts)
    assert len(blocks) >= 2
    assert {b.signature for b in blocks} == set(sigs)
    bgr = np.ascontiguousarray(photo[..., ::-1])
    assert pyxy.Pipeline(sigs, rules="exact", channels="bgr", **opts).process(bgr) == blocks


def test_astronaut_at_pixy_resolution() -> None:
    photo = load_rgb(ASTRONAUT, 320)
    blocks = check(photo, ASTRONAUT_SIGS)
    suit = blocks[0]
    assert suit.signature == 1
    assert suit.area > 10000


# --- memory layouts -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def photo() -> np.ndarray:
    return load_rgb(ASTRONAUT, 160)


def layouts(frame: np.ndarray) -> dict[str, np.ndarray]:
    """The same pixels as ``frame`` in other memory layouts (C-contiguous copies are the reference)."""
    fortran = np.asfortranarray(frame)
    readonly = frame.copy()
    readonly.setflags(write=False)
    rgba = np.zeros((*frame.shape[:2], 4), np.uint8)
    rgba[..., :3] = frame
    planar = np.moveaxis(np.ascontiguousarray(np.moveaxis(frame, 2, 0)), 0, 2)
    flipped = frame[::-1, ::-1].copy()[::-1, ::-1]
    return {
        "fortran": fortran,
        "readonly": readonly,
        "rgba[..., :3]": rgba[..., :3],
        "planar": planar,
        "flipped": flipped,
    }


@pytest.mark.parametrize("name", ["fortran", "readonly", "rgba[..., :3]", "planar", "flipped"])
def test_memory_layouts_give_the_same_blocks(photo: np.ndarray, name: str) -> None:
    frame = layouts(photo)[name]
    assert np.array_equal(frame, photo)
    assert not frame.flags.c_contiguous or not frame.flags.writeable
    pipeline = pyxy.Pipeline(ASTRONAUT_SIGS, rules="exact", min_run=1, min_area=0, max_blocks=None)
    expected = pipeline.process(np.ascontiguousarray(photo))
    assert len(expected) > 10
    assert pipeline.process(frame) == expected


@pytest.mark.parametrize("view", ["[::2, ::3]", "[::-1]", "[:, ::-1]", "[5:-7, 3:101]"])
def test_strided_views_equal_their_copy(photo: np.ndarray, view: str) -> None:
    index = {
        "[::2, ::3]": np.s_[::2, ::3],
        "[::-1]": np.s_[::-1],
        "[:, ::-1]": np.s_[:, ::-1],
        "[5:-7, 3:101]": np.s_[5:-7, 3:101],
    }[view]
    frame = photo[index]
    copy = np.ascontiguousarray(frame)
    opts = {"min_run": 1, "min_area": 0, "max_blocks": None}
    blocks = pyxy.Pipeline(ASTRONAUT_SIGS, rules="exact", **opts).process(frame)
    assert len(blocks) > 5
    assert blocks == pyxy.Pipeline(ASTRONAUT_SIGS, rules="exact", **opts).process(copy)
    assert list(blocks) == naive.process(copy, ASTRONAUT_SIGS, **opts, rules="exact")


def test_reversed_channel_view_with_bgr(photo: np.ndarray) -> None:
    bgr_view = photo[..., ::-1]  # a negative-stride channel axis
    rgb = pyxy.Pipeline(ASTRONAUT_SIGS, rules="exact").process(photo)
    assert len(rgb) > 5
    assert pyxy.Pipeline(ASTRONAUT_SIGS, rules="exact", channels="bgr").process(bgr_view) == rgb


def test_frame_is_not_modified(photo: np.ndarray) -> None:
    frame = photo.copy()
    pyxy.Pipeline(ASTRONAUT_SIGS, rules="exact").process(frame)
    assert np.array_equal(frame, photo)


# --- Block and Blocks ---------------------------------------------------------------------------


def test_block_keyword_construction_with_six_fields() -> None:
    block = pyxy.Block(signature=3, x=10, y=5, width=4, height=3, angle=0)
    assert (block.area, block.cx, block.cy, block.index, block.age) == (None, None, None, None, None)
    assert pyxy.Block(signature=3, x=10, y=5, width=4, height=3) == block


@given(
    left=st.integers(0, 400),
    top=st.integers(0, 300),
    width=st.integers(1, 320),
    height=st.integers(1, 200),
)
def test_block_box_derivation(left: int, top: int, width: int, height: int) -> None:
    block = pyxy.Block(signature=1, x=left + width // 2, y=top + height // 2, width=width, height=height)
    assert (block.left, block.top) == (left, top)
    assert (block.right, block.bottom) == (left + width - 1, top + height - 1)
    assert block.bbox == (left, top, width, height)


def test_block_box_examples() -> None:
    even = pyxy.Block(signature=1, x=10, y=5, width=4, height=3)
    assert (even.left, even.top, even.right, even.bottom) == (8, 4, 11, 6)
    odd = pyxy.Block(signature=1, x=10, y=5, width=5, height=1)
    assert (odd.left, odd.top, odd.right, odd.bottom) == (8, 5, 12, 5)


def test_blocks_sequence_behaviour() -> None:
    blocks = check(BLOBS, min_run=1, min_area=0)
    items = list(blocks)
    assert len(blocks) == len(items) == 8
    assert blocks[0] == items[0]
    assert blocks[-1] == items[-1]
    assert isinstance(blocks[0], pyxy.Block)
    with pytest.raises(IndexError):
        blocks[8]
    head = blocks[1:4]
    assert isinstance(head, pyxy.Blocks)
    assert list(head) == items[1:4]
    assert list(blocks[::-2]) == items[::-2]
    assert [b for b in blocks] == items
    assert list(reversed(blocks)) == items[::-1]
    assert items[2] in blocks
    assert blocks == items
    assert blocks != items[:-1]
    assert blocks.array.shape == (8,)
    assert blocks.array["area"].tolist() == [b.area for b in items]
    assert blocks.array["x"].tolist() == [b.x for b in items]


def test_blocks_array_is_read_only() -> None:
    blocks = check(BLOBS, min_run=1, min_area=0)
    assert not blocks.array.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        blocks.array["x"][0] = 99
    assert not blocks[2:5].array.flags.writeable


def test_blocks_from_blocks_round_trip() -> None:
    decoded = [
        pyxy.Block(signature=1, x=10, y=5, width=4, height=3),
        pyxy.Block(signature=2, x=1, y=2, width=3, height=4, angle=-45, area=7, cx=1.5, cy=2.25, index=3, age=9),
    ]
    blocks = pyxy.Blocks.from_blocks(decoded)
    assert list(blocks) == decoded
    assert blocks[0].area is None
    assert blocks[0].cx is None
    assert blocks[1].angle == -45
