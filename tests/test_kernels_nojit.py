"""Every numba kernel on tiny inputs against its oracle: the module CI runs with ``NUMBA_DISABLE_JIT=1``.

With the JIT disabled numba hands back the plain Python functions, so
coverage.py sees the kernel bodies, as stumpy measures its kernels. Python
runs them about 1000x slower than numba, so the inputs here are small (frames
of at most 14 x 14 pixels, Qval streams of a few lines, one sparse Bayer
frame for the M0 scan); the other test modules hold the kernels to the same
oracles on photographs, with the JIT. The module also runs with the JIT in
the main test command, where it takes a few seconds.

CI's coverage step::

    NUMBA_DISABLE_JIT=1 python -m coverage run -m pytest tests/test_kernels_nojit.py
    python -m coverage report --include='src/pyxy/_kernels/*,src/pyxy/firmware/*'

Oracles: ``naive`` (the HS pipeline, OpenCV's HSV and scipy-free flood
fills), ``firmware_oracle`` (the firmware spec written out literally), and
plain loops written here.
"""

from __future__ import annotations

import operator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import firmware_oracle as oracle
import naive
import pyxy
import strategies
from bayer_quads import frame_of, quads_of
from kernel_checks import check_box_rules, row_runs
from pyxy._kernels import blobs as kb
from pyxy._kernels import colorcodes as kcc
from pyxy._kernels import frame as kf
from pyxy._kernels import select as ks
from pyxy.blocks import BLOCK_DTYPE
from pyxy.firmware import (
    FirmwareSignature,
    Params,
    assembled_blobs,
    blobify,
    blobify_assembled,
    build_lut,
    make_qvals,
    segments,
)
from pyxy.firmware import Pipeline as FirmwarePipeline
from pyxy.firmware import _kernels_m0 as m0
from pyxy.firmware import _kernels_m4 as m4
from pyxy.firmware.signature import as_signature_tuple

# Without the JIT the kernels' integer arithmetic runs on numpy scalars, which
# warn where they wrap; numba wraps silently, and the kernels rely on it
# (uint8 hue differences, the uint64 bit tricks of the run finder).
pytestmark = pytest.mark.filterwarnings("ignore:overflow encountered in scalar:RuntimeWarning")

SMALL = settings(max_examples=25)

# --------------------------------------------------------------------------- _kernels.color


@pytest.mark.parametrize("channels", ["rgb", "bgr"])
def test_hsv_full_equals_opencv(channels: str) -> None:
    rng = np.random.default_rng(7)
    frame = rng.integers(0, 256, (12, 12, 3), dtype=np.uint8)
    # Greys, primaries and the corners of the cube: every branch of the hue formula.
    frame[0, :4] = [(0, 0, 0), (255, 255, 255), (9, 9, 9), (255, 0, 0)]
    frame[1, :4] = [(0, 255, 0), (0, 0, 255), (255, 0, 1), (1, 0, 255)]
    assert np.array_equal(pyxy.hsv_full(frame, channels=channels), naive.hsv(frame, channels))  # type: ignore[arg-type]


# --------------------------------------------------------------------------- _kernels.blobs: classification


def seven_signatures() -> pyxy.SignatureSet:
    return pyxy.SignatureSet(dict(enumerate(strategies.SIGNATURES[:7], start=1)))


@pytest.mark.parametrize("channels", ["rgb", "bgr"])
@pytest.mark.parametrize("n_signatures", [1, 2, 3, 4, 7])
def test_classify_equals_the_pixel_loop(channels: str, n_signatures: int) -> None:
    # One box takes its own fused loop, two and three the three-box loop, four and more the stored H, S, V rows.
    sigs = pyxy.SignatureSet(dict(enumerate(strategies.SIGNATURES[:n_signatures], start=1)))
    frame = strategies.PALETTE[np.arange(13 * 9).reshape(9, 13) % len(strategies.PALETTE)]
    got = pyxy.classify(frame, sigs, channels=channels)  # type: ignore[arg-type]
    assert got.tolist() == naive.classify(frame, sigs, channels)


@SMALL
@given(classes=st.lists(st.integers(0, 3), min_size=1, max_size=70), min_run=st.integers(1, 4), x0=st.integers(0, 9))
def test_row_runs_equal_the_byte_loop(classes: list[int], min_run: int, x0: int) -> None:
    assert row_runs(classes, min_run, x0) == naive.runs(classes, min_run)


# --------------------------------------------------------------------------- _kernels.blobs and select: whole frames


@SMALL
@given(scene=strategies.scenes(), options=strategies.options, rules=st.sampled_from(["exact", "pixy"]))
def test_pipeline_equals_the_oracle(scene: tuple[np.ndarray, pyxy.SignatureSet], options: dict, rules: str) -> None:
    # find_blobs, select_blocks and (rules="pixy") hs_block_rules against naive.process.
    frame, sigs = scene
    got = pyxy.Pipeline(sigs, rules=rules, **options).process(frame)  # type: ignore[arg-type]
    assert list(got) == naive.process(frame, sigs, rules=rules, **options)


@SMALL
@given(scene=strategies.scenes(), threads=st.integers(2, 5), min_run=st.integers(1, 2))
def test_bands_equal_one_pass(scene: tuple[np.ndarray, pyxy.SignatureSet], threads: int, min_run: int) -> None:
    frame, sigs = scene
    for rules in ("exact", "pixy"):
        one = pyxy.Pipeline(sigs, rules=rules, min_run=min_run, min_area=0, max_blocks=None).process(frame)
        banded = pyxy.Pipeline(sigs, rules=rules, min_run=min_run, min_area=0, max_blocks=None, threads=threads)
        assert banded.process(frame) == one


def serpentine() -> tuple[np.ndarray, np.ndarray]:
    """A 24 x 14 frame whose one orange blob crosses every band border, and its signature boxes."""
    frame = np.zeros((24, 14, 3), np.uint8)
    frame[:, 1] = (230, 120, 40)
    for y in range(0, 24, 4):
        frame[y, 1:13] = (230, 120, 40)
        frame[y : y + 4, 12] = (230, 120, 40)
    frame[22:, 5:8] = (230, 120, 40)  # a second blob, on the last band
    boxes = pyxy.color.colour_table(pyxy.SignatureSet({1: pyxy.Signature(hue=(10, 30), saturation=(100, 255))})).boxes
    return frame, boxes


def raw_rows(out: np.ndarray, n: int) -> list[tuple[int, ...]]:
    return sorted(tuple(int(v) for v in row) for row in out[:n].tolist())


def naive_raw(frame: np.ndarray, boxes: np.ndarray, min_run: int, min_area: int) -> list[tuple[int, ...]]:
    """The oracle's blobs as RAW_BLOB_DTYPE rows (angle 0)."""
    sigs = pyxy.SignatureSet({1: pyxy.Signature(hue=(10, 30), saturation=(100, 255))})
    found = naive.blobs(naive.run_filter(naive.classify(frame, sigs), min_run))
    return sorted(
        tuple(b[name] if name != "angle" else 0 for name in kb.RAW_BLOB_DTYPE.names)
        for b in found
        if b["area"] >= min_area
    )


@pytest.mark.parametrize(("n_bands", "n_threads"), [(1, 1), (2, 1), (3, 2), (6, 2), (24, 3)])
def test_banded_kernel_stitches_a_blob_across_every_band(n_bands: int, n_threads: int) -> None:
    frame, boxes = serpentine()
    height, width = frame.shape[:2]
    want = naive_raw(frame, boxes, 1, 5)
    out = np.empty(kb.output_capacity(height, width, 1, 5), kb.RAW_BLOB_DTYPE)
    n = kb.find_blobs_banded(frame, boxes, False, 1, 5, 0, width, 0, height, n_bands, n_threads, out)
    assert raw_rows(out, n) == want
    assert len(want) == 2


def test_a_band_keeps_its_pinned_slot_when_a_run_joins_it_to_a_later_blob() -> None:
    # The second of two bands (rows 8..15): the right arm starts on the band's top row
    # (a pinned slot), the left arm below it; the bar on row 13 meets the left arm
    # first, and the merged blob must keep the pinned slot as its root.
    frame = np.zeros((16, 12, 3), np.uint8)
    frame[10:14, 1] = frame[4:14, 9] = frame[13, 1:10] = (230, 120, 40)
    _, boxes = serpentine()
    out = np.empty(kb.output_capacity(16, 12, 1, 0), kb.RAW_BLOB_DTYPE)
    n = kb.find_blobs_banded(frame, boxes, False, 1, 0, 0, 12, 0, 16, 2, 1, out)
    assert raw_rows(out, n) == naive_raw(frame, boxes, 1, 0)
    assert n == 1


def test_a_full_output_buffer_counts_the_blobs_it_cannot_hold() -> None:
    board = np.zeros((6, 6, 3), np.uint8)
    board[np.indices((6, 6)).sum(0) % 2 == 1] = (230, 120, 40)  # 18 one-pixel blobs
    _, boxes = serpentine()
    want = naive_raw(board, boxes, 1, 0)
    assert len(want) == 18
    small = np.zeros(5, kb.RAW_BLOB_DTYPE)
    work = np.empty(kb.work_size(6, 1), np.int64)
    row_bytes = np.empty(kb.row_bytes_size(6), np.uint8)
    assert kb.find_blobs(board, boxes, False, 1, 0, 0, 6, 0, 6, small, work, row_bytes) == 18
    assert kb.find_blobs_banded(board, boxes, False, 1, 0, 0, 6, 0, 6, 3, 1, small) == 18
    assert set(raw_rows(small, 5)) <= set(want)


@pytest.mark.parametrize("rules", ["exact", "pixy"])
def test_the_one_call_kernels_report_an_overflow_and_the_pipeline_grows_its_buffer(rules: str) -> None:
    # Two 3x3 squares: two blobs, one more than a one-record buffer holds.
    frame = np.zeros((8, 10, 3), np.uint8)
    frame[1:4, 1:4] = frame[4:7, 6:9] = (220, 10, 10)
    sigs = pyxy.SignatureSet({1: pyxy.Signature(hue=(240, 10), saturation=(120, 255))})
    pipeline = pyxy.Pipeline(sigs, rules=rules, min_run=1, min_area=0)  # type: ignore[arg-type]
    expected = pipeline.process(frame)
    assert len(expected) == 2
    (scratch,) = pipeline._spare
    one = np.zeros(kf.BLOB_WORDS, np.int64)  # room for one blob record
    args = (frame, pipeline._state.table.boxes, scratch.params, one, scratch.work, scratch.row_bytes, scratch.rules)
    assert len(pipeline._frame_kernel(*args)) == 0
    assert scratch.params[kf.P_COUNT] == 2
    scratch.grow(1)  # the next frame overflows, grows the buffer and is found again
    assert pipeline.process(frame).array.tobytes() == expected.array.tobytes()
    assert len(scratch.out) >= 2


@pytest.mark.parametrize("orientation", [False, True])
def test_select_blocks_sorts_caps_and_shapes_like_the_oracle(orientation: bool) -> None:
    # More than 16 blobs (the merge sort's stretches), equal areas, a colour code
    # (signature > 7 keeps its angle), both caps.
    rng = np.random.default_rng(3)
    blobs = []
    for i in range(40):
        left, top = (int(v) for v in rng.integers(0, 50, 2))
        right, bottom = left + int(rng.integers(0, 6)), top + int(rng.integers(0, 6))
        xs, ys = np.meshgrid(np.arange(left, right + 1), np.arange(top, bottom + 1))
        keep = rng.random(xs.shape) < 0.8
        keep[0, 0] = True
        xs, ys = xs[keep], ys[keep]
        blobs.append(
            {
                "signature": int(rng.integers(1, 4)) if i % 9 else 0o12,
                "area": int(xs.size), "left": int(xs.min()), "top": int(ys.min()),
                "right": int(xs.max()), "bottom": int(ys.max()),
                "sum_x": int(xs.sum()), "sum_y": int(ys.sum()), "sum_xx": int((xs * xs).sum()),
                "sum_yy": int((ys * ys).sum()), "sum_xy": int((xs * ys).sum()),
                "first": int(ys.min()) * 64 + int(xs[ys == ys.min()].min()),
                "angle": 33 if i % 9 == 0 else 0,
            }
        )  # fmt: skip
    # Equal areas and signatures: top, then left, then the first pixel decide (two L shapes can
    # share a box corner: only the sums matter here, not whether the pixels exist).
    for x, y, first in ((3, 70, 4483), (9, 70, 4489), (5, 72, 4613), (3, 70, 4486)):
        blobs.append(
            {"signature": 1, "area": 1, "left": x, "top": y, "right": x, "bottom": y, "sum_x": x, "sum_y": y,
             "sum_xx": x * x, "sum_yy": y * y, "sum_xy": x * y, "first": first, "angle": 0}
        )  # fmt: skip
    raw = np.zeros(len(blobs), kb.RAW_BLOB_DTYPE)
    for i, b in enumerate(blobs):
        for name in kb.RAW_BLOB_DTYPE.names:
            raw[i][name] = b[name]
    for max_blocks, per_signature in ((None, None), (7, None), (None, 2), (30, 3)):
        out = np.zeros(len(blobs), BLOCK_DTYPE)
        k = ks.select_blocks(
            raw, len(raw), -1 if max_blocks is None else max_blocks, -1 if per_signature is None else per_signature,
            orientation, out,
        )  # fmt: skip
        want = naive.select(blobs, 0, max_blocks, per_signature)
        assert k == len(want)
        for row, b in zip(out[:k], want, strict=True):
            block = naive.to_block(b)
            assert (int(row["signature"]), int(row["x"]), int(row["y"]), int(row["width"]), int(row["height"])) == (
                block.signature, block.x, block.y, block.width, block.height,
            )  # fmt: skip
            assert (int(row["area"]), float(row["cx"]), float(row["cy"])) == (block.area, block.cx, block.cy)
            assert float(row["major"]) == pytest.approx(block.major)
            assert float(row["minor"]) == pytest.approx(block.minor)
            assert float(row["elongation"]) == pytest.approx(block.elongation)
            assert float(row["density"]) == block.density
            if b["signature"] > 7 or not orientation:
                assert int(row["angle"]) == b["angle"]
            else:
                mu20 = b["sum_xx"] / b["area"] - block.cx**2
                mu02 = b["sum_yy"] / b["area"] - block.cy**2
                mu11 = b["sum_xy"] / b["area"] - block.cx * block.cy
                degrees = -np.degrees(0.5 * np.arctan2(2 * mu11, mu20 - mu02))
                assert abs(int(row["angle"]) - degrees) <= 0.5 + 1e-9 or (int(row["angle"]) == 90 and degrees < -89.5)


# --------------------------------------------------------------------------- _kernels.colorcodes


@SMALL
@given(
    boxes=st.lists(
        st.tuples(st.integers(0, 300), st.integers(0, 300), st.integers(0, 12), st.integers(0, 12)),
        min_size=1,
        max_size=30,
    ),
    distance=st.integers(0, 10),
    cell=st.sampled_from([1, 4, 16]),
)
def test_close_pairs_and_groups_equal_every_pair(boxes: list, distance: int, cell: int) -> None:
    rects = [(x, y, x + w, y + h) for x, y, w, h in boxes]
    array = np.array(rects, np.int64).reshape(-1, 4)
    want = naive.close_pairs(rects, distance)
    out = np.empty((len(want) + 1, 2), np.int64)
    n = kcc.close_pairs(array, distance, cell, out)
    assert n == len(want)
    assert sorted(map(tuple, out[:n].tolist())) == want
    if want:  # a buffer too small still counts every pair
        assert kcc.close_pairs(array, distance, cell, out[:0]) == n
    labels = kcc.components(len(rects), out[:n])
    groups: dict[int, list[int]] = {}
    for i, label in enumerate(labels.tolist()):
        groups.setdefault(label, []).append(i)
    assert [g for g in groups.values() if len(g) >= 2] == naive.groups(len(rects), want)


# --------------------------------------------------------------------------- firmware: the M0 scan


@pytest.mark.parametrize("row", [0, 199])
def test_frame_scan_equals_the_spec_emulation(row: int) -> None:
    # One sparse Bayer frame: a few coloured runs on one line, the rest grey.
    sig = FirmwareSignature(-4000, 9000, 2500, -9000, 2000, -3500)
    params = Params(signature_ranges=2.0)
    red, orange, bright = (40, 60, 200), (30, 110, 220), (80, 100, 240)
    colours = {c: red for c in range(10, 22)} | {c: bright for c in range(22, 26)} | {40: red, 41: red}
    colours |= {c: orange for c in range(60, 75)} | {c: red for c in range(300, 320)}
    bayer = frame_of(quads_of(colours, row=row))
    lut = build_lut({1: sig, 2: sig}, params)
    pipeline = FirmwarePipeline({1: sig, 2: sig}, params)
    got = pipeline.qvals(bayer)
    want = oracle.qvals(bayer, lut)
    assert len(want) > 202
    assert np.array_equal(np.stack([got["col"], got["v"], got["u"], got["y"]], axis=1).astype(np.int64), np.array(want))
    want_normal, want_codes, _ = oracle.blobify(np.array(want, np.int64), as_signature_tuple({1: sig, 2: sig}), params)
    blocks = pipeline.process_bayer(bayer)
    assert [tuple(int(v) for v in r) for r in blocks.normal] == want_normal
    assert [tuple(int(v) for v in r) for r in blocks.color_codes] == want_codes


def test_run_segments_stops_at_the_last_entry_of_a_stream_without_an_end_marker() -> None:
    # The Python layer validates streams (they end with a marker); the kernel on its own
    # treats the last entry as the end.
    boxes = np.zeros((7, 4), np.int64)
    boxes[0] = (1000, 3000, -3000, -1000)
    table = m0.exact_check_table(boxes)
    q = np.array([(0, 0, 0, 0), (10 << 3 | 1, -37, 37, 600), (14 << 3 | 1, -37, 37, 600)], np.int16)
    segs = np.empty((8, 4), np.int64)
    n, end = m0.run_segments(q, table, 1, segs)
    assert end == m0.FRAME_END
    assert segs[:n].tolist() == [[1, 0, 9, 11]]  # the open run [10, 14] is dropped, as at the end of a frame


# --------------------------------------------------------------------------- firmware: the M4 blob stage


BOX = FirmwareSignature(1000, 3000, 2000, -3000, -1000, -2000)
CC_BOX = FirmwareSignature(1000, 3000, 2000, -3000, -1000, -2000, type=1)


def ok(c: int, sig: int = 1) -> tuple[int, int, int, int, int]:
    """A Qval at column c that passes BOX's exact check."""
    return (c, sig, 37, -37, 600)


def bad(c: int, sig: int = 1) -> tuple[int, int, int, int, int]:
    """A Qval at column c that fails it."""
    return (c, sig, 0, 0, 600)


@st.composite
def streams(draw: st.DrawFn) -> np.ndarray:
    lines = []
    for _ in range(draw(st.integers(1, 12))):
        cols = sorted(draw(st.lists(st.integers(1, 60), max_size=10, unique=True)))
        lines.append(
            [
                (ok if draw(st.booleans()) or draw(st.booleans()) else bad)(c, draw(st.sampled_from([1, 1, 2, 3])))
                for c in cols
            ]
        )
    return make_qvals(lines, end=draw(st.sampled_from([0xFFFF] * 5 + [0xFFFE])))


@SMALL
@given(q=streams(), mode=st.sampled_from([0, 1, 2, 3]), min_area=st.integers(0, 30), per_sig=st.integers(0, 4))
def test_blob_stage_equals_the_spec_emulation(q: np.ndarray, mode: int, min_area: int, per_sig: int) -> None:
    sigs = {1: BOX, 2: CC_BOX, 3: CC_BOX}
    params = Params(
        signature_ranges=1.0,
        color_code_multiplier=1.0,
        color_code_mode=mode,
        min_block_area=min_area,
        max_blocks_per_signature=per_sig or 1000,
    )
    got = blobify(q, sigs, params)
    want_normal, want_codes, dropped = oracle.blobify(q, as_signature_tuple(sigs), params)
    assert [tuple(int(v) for v in r) for r in got.normal] == want_normal
    assert [tuple(int(v) for v in r) for r in got.color_codes] == want_codes
    assert got.dropped == dropped
    if not dropped:  # the stage after assembly on its own: the same blocks
        assert blobify_assembled(assembled_blobs(q, sigs, params), sigs, params) == got
    boxes = [tuple(int(v) for v in oracle.runtime_box(s, 1.0, 1.0)) for s in as_signature_tuple(sigs)]
    want, _ = oracle.segments([tuple(int(x) for x in e) for e in q], boxes, params.min_brightness_level)
    assert [tuple(int(v) for v in r) for r in segments(q, sigs, params)] == want


def spans(left: int, right: int, sig: int) -> list[tuple[int, int, int, int, int]]:
    """Passing Qvals at left+1, left+5, ... and right: one row of a blob spanning [left, right]."""
    cols = list(range(left + 1, right, 4))
    if cols[-1] != right:
        cols.append(right)
    return [ok(c, sig) for c in cols]


@pytest.mark.parametrize("mode", [1, 2, 3])
def test_colour_codes_of_hand_drawn_clumps_equal_the_spec_emulation(mode: int) -> None:
    # Three clumps of colour-code blobs side by side and one above another, one
    # with a member far too small, one with a repeated signature, one of seven digits (five kept).
    sigs = {s: CC_BOX for s in range(1, 8)}
    params = Params(signature_ranges=1.0, color_code_multiplier=1.0, color_code_mode=mode)
    lines = []
    for _ in range(6):
        lines.append(
            sorted(
                spans(2, 10, 1) + spans(14, 22, 2) + spans(26, 34, 3)  # a code 123 along x
                + spans(40, 44, 4) + spans(48, 56, 4) + spans(60, 68, 5)  # 4, 4, 5: cleanup2 keeps one 4
                + [q for s, x in zip(range(1, 8), range(80, 300, 12), strict=False) for q in spans(x, x + 8, s)]
            )
        )  # fmt: skip
    for s in (6, 7):  # a vertical code: 6 above 7
        lines += [spans(200, 210, s)] * 4
    q = make_qvals(lines)
    got = blobify(q, sigs, params)
    want_normal, want_codes, dropped = oracle.blobify(q, as_signature_tuple(sigs), params)
    assert [tuple(int(v) for v in r) for r in got.normal] == want_normal
    assert [tuple(int(v) for v in r) for r in got.color_codes] == want_codes
    assert got.dropped == dropped
    assert want_codes


@SMALL
@given(
    boxes=st.lists(
        st.tuples(
            st.sampled_from([1, 1, 2, 3, 4]), st.integers(0, 60), st.integers(0, 40), st.integers(2, 20),
            st.integers(2, 20),
        ),
        max_size=30,
    ),
    mode=st.sampled_from([0, 1, 2, 3]),
)  # fmt: skip
def test_box_rules_equal_the_spec_emulation(boxes: list, mode: int) -> None:
    rows = sorted(([s, x, x + w, y, y + h] for s, x, y, w, h in boxes), key=operator.itemgetter(0))
    check_box_rules(rows, mode)


@pytest.mark.parametrize("gap", [7, 8])
@pytest.mark.parametrize("side", ["left", "right", "above", "below"])
def test_box_rules_at_their_distances(gap: int, side: str) -> None:
    dx, dy = {"left": (-1, 0), "right": (1, 0), "above": (0, -1), "below": (0, 1)}[side]
    a = [20, 30, 30, 40]
    b = [a[0] + dx * (10 + gap), a[1] + dx * (10 + gap), a[2] + dy * (10 + gap), a[3] + dy * (10 + gap)]
    for mode in (1, 3):
        check_box_rules([[1, *a], [1, *b]], mode)
        check_box_rules([[2, *a], [3, *b]], mode)
        check_box_rules([[1, a[0], a[1], a[2], a[3] + 1], [2, *a], [3, *b]], mode)


def test_hs_block_rules_refuses_records_no_kernel_makes() -> None:
    params = np.zeros(m4.CFG_SIZE, np.int64)
    raw = np.zeros(2, kb.RAW_BLOB_DTYPE)
    raw["signature"] = 1
    raw["right"] = raw["bottom"] = 3
    out, status = m4.hs_block_rules(raw[:0], params)
    assert (len(out), status) == (0, 0)
    raw[1]["signature"] = 9
    assert m4.hs_block_rules(raw, params)[1] == -1
    raw[1]["signature"] = 1
    raw[1]["left"] = 5
    assert m4.hs_block_rules(raw, params)[1] == -2


def records(boxes: list[tuple[int, int, int, int, int]], width: int = 320) -> tuple[np.ndarray, list[dict]]:
    """RAW_BLOB_DTYPE records of full rectangles (signature, left, right, top, bottom), and the same as dicts."""
    found = []
    for sig, left, right, top, bottom in boxes:
        xs, ys = np.meshgrid(np.arange(left, right + 1), np.arange(top, bottom + 1))
        found.append(
            {
                "signature": sig, "area": int(xs.size), "left": left, "top": top, "right": right, "bottom": bottom,
                "sum_x": int(xs.sum()), "sum_y": int(ys.sum()), "sum_xx": int((xs * xs).sum()),
                "sum_yy": int((ys * ys).sum()), "sum_xy": int((xs * ys).sum()), "first": top * width + left,
                "angle": 0,
            }
        )  # fmt: skip
    raw = np.zeros(len(found), kb.RAW_BLOB_DTYPE)
    for i, b in enumerate(found):
        for name in kb.RAW_BLOB_DTYPE.names:
            raw[i][name] = b[name]
    return raw, found


def check_hs_block_rules(boxes: list[tuple[int, int, int, int, int]]) -> list[tuple[int, ...]]:
    """hs_block_rules at Pixy's own distances (a 320 x 200 frame) against naive.pixy_rules; returns the rows."""
    raw, found = records(boxes)
    params = np.zeros(m4.CFG_SIZE, np.int64)
    params[m4.CFG_MAX_BLOBS] = params[m4.CFG_MAX_PER_MODEL] = -1
    params[m4.CFG_MERGE_X] = params[m4.CFG_MERGE_Y] = m4.MAX_MERGE_DIST
    params[m4.CFG_MIN_SPAN] = m4.MIN_SPAN
    out, status = m4.hs_block_rules(raw, params)
    assert status == 0
    got = [tuple(int(v) for v in row) for row in out.tolist()]
    want = [tuple(b[name] for name in kb.RAW_BLOB_DTYPE.names) for b in naive.pixy_rules(found, 320, 200, min_area=0)]
    assert got == want
    return got


def test_hs_block_rules_merge_chains_and_deleted_roots() -> None:
    # Largest first: h grows right over g in the first round, i over j; in the second
    # round i (with j) joins h. A box of signature 2 around the first group deletes it.
    chain = [(1, 0, 10, 0, 20), (1, 15, 25, 0, 18), (1, 31, 41, 0, 16), (1, 46, 56, 0, 14)]
    assert len(check_hs_block_rules(chain)) == 1
    assert len(check_hs_block_rules([*chain, (2, 0, 60, 0, 30)])) == 1
    # More than 16 records of one signature (the merge sort's stretches), equal areas among them.
    rng = np.random.default_rng(5)
    many = [(int(s), int(x), int(x) + int(w), int(y), int(y) + int(h)) for s, x, y, w, h in zip(
        rng.integers(1, 3, 60), rng.integers(0, 200, 60), rng.integers(0, 150, 60), rng.integers(0, 3, 60),
        rng.integers(2, 5, 60), strict=True,
    )]  # fmt: skip
    assert len(check_hs_block_rules(many)) > 16


def test_components_join_roots_in_either_order() -> None:
    pairs = np.array([(0, 3), (1, 2), (2, 3), (4, 6), (5, 6), (4, 5)], np.int64)
    labels = kcc.components(7, pairs)
    assert labels.tolist() == [0, 0, 0, 0, 4, 4, 4]
    assert naive.groups(7, [tuple(p) for p in pairs.tolist()]) == [[0, 1, 2, 3], [4, 5, 6]]


def test_assembler_merges_a_blob_reaching_further_left_and_higher() -> None:
    # o is wide on its first line and narrow after; q starts later, left of o's
    # narrow part; a line reaching both merges o (further left, higher) into q.
    sigs = {1: BOX}
    lines = [spans(2, 50, 1), spans(40, 50, 1), spans(10, 20, 1) + spans(40, 50, 1), spans(10, 50, 1)] * 2
    q = make_qvals(lines)
    got = blobify(q, sigs, Params(signature_ranges=1.0))
    want_normal, _, _ = oracle.blobify(q, as_signature_tuple(sigs), Params(signature_ranges=1.0))
    assert [tuple(int(v) for v in r) for r in got.normal] == want_normal
    assert want_normal


@pytest.mark.parametrize("mode", [1, 2, 3])
def test_colour_code_clumps_that_tag_merge_and_fall_apart(mode: int) -> None:
    rows = [
        # A C, B below C (A and B diagonal: no gap along either axis): C tagged first, then B.
        [2, 0, 9, 20, 29], [3, 12, 19, 33, 40], [4, 12, 19, 20, 29],
        # A B C D in a row, tagged in the order A-B, D-C: pass 2 joins the two clumps; E, A's
        # signature below A, is near but never close.
        [2, 100, 109, 20, 29], [2, 100, 109, 33, 40], [3, 142, 151, 20, 29], [4, 114, 123, 20, 29],
        [5, 128, 137, 20, 29],
        # 5 beside two 4s one above the other: cleanup2 keeps one 4.
        [4, 200, 208, 60, 68], [4, 200, 208, 72, 80], [5, 188, 196, 60, 80],
        # areas 9 and 1: the small one is dropped and the clump falls apart; 100, 1, 100: only the 4s stay.
        [2, 0, 3, 90, 93], [3, 7, 8, 90, 91], [4, 20, 30, 90, 100], [5, 34, 35, 90, 91], [4, 39, 49, 90, 100],
    ]  # fmt: skip
    check_box_rules(sorted(rows, key=operator.itemgetter(0)), mode, frozenset({2, 3, 4, 5}))
    # A chain of 14 alternating members (more than a clump holds), and a full blob buffer.
    chain = [[2 + k % 2, 6 * k, 6 * k + 3, 120, 124] for k in range(14)]
    check_box_rules(sorted(chain, key=operator.itemgetter(0)), mode)
    grid = [[1, 20 * (k % 10), 20 * (k % 10) + 2, 20 * (k // 10), 20 * (k // 10) + 2] for k in range(94)]
    pairs = [[2, 300, 305, 0, 5], [3, 308, 313, 0, 5], [2, 300, 305, 40, 45], [3, 308, 313, 40, 45]]
    check_box_rules(sorted(grid + pairs, key=operator.itemgetter(0)), mode)
