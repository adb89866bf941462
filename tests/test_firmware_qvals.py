"""Tests for the M0 stage (Qvals from a 640x400 Bayer frame): the pair rule, the skipping, the stale green."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import firmware_oracle as oracle
from bayer_quads import frame_of, quads_of
from pyxy import sample
from pyxy.errors import FrameError, FrameTypeError, ParameterError
from pyxy.firmware import QVAL_DTYPE, build_lut, lut_index, mosaic, qvals, teach_frame, teach_region

# Quad colours used below (B, G, R; both greens equal unless a test changes one).
RED = (40, 60, 200)  # u = R-G = 140, v = B-G = -20
BLUE = (200, 60, 40)  # u = -20, v = 140


def lut_for(*colours_and_sigs: tuple[tuple[int, int, int], int]) -> np.ndarray:
    lut = np.zeros(4096, np.uint8)
    for (b, g, r), sig in colours_and_sigs:
        lut[lut_index(r - g, b - g)] = sig
    return lut


LUT = lut_for((RED, 1), (BLUE, 2))


def line(q: np.ndarray, k: int = 0) -> list[tuple[int, int, int, int]]:
    """The Qvals of line k as (column, sig, u, v, y)."""
    starts = np.flatnonzero(q["col"] == 0)
    end = starts[k + 1] if k + 1 < len(starts) else len(q) - 1
    return [
        (int(e["col"]) >> 3, int(e["col"]) & 7, int(e["u"]), int(e["v"]), int(e["y"])) for e in q[starts[k] + 1 : end]
    ]


def test_layout_markers_and_dtype():
    q = qvals(np.zeros((400, 640), np.uint8), np.zeros(4096, np.uint8))
    assert q.dtype == QVAL_DTYPE
    assert QVAL_DTYPE.itemsize == 8
    assert len(q) == 201
    assert (q["col"][:200] == 0).all()
    assert q["col"][200] == 0xFFFF


def test_a_uniform_area_gives_qvals_four_columns_apart():
    q = qvals(frame_of(quads_of(dict.fromkeys(range(320), RED))), LUT)
    got = line(q)
    assert [c for c, *_ in got] == list(range(1, 320, 4))
    b, g, r = RED
    # Sums over the two quads: u = 2(R-G), v = 2(B-G), y = 2R + 2(B + G of the blue row).
    assert set(got) == {(c, 1, 2 * (r - g), 2 * (b - g), 2 * r + 2 * (b + g)) for c in range(1, 320, 4)}
    assert line(q, 1) == []  # the background maps to no signature


def test_the_pair_rule():
    # A single quad gives nothing; two give one Qval at the second one's column.
    assert line(qvals(frame_of(quads_of({10: RED})), LUT)) == []
    assert [c for c, *_ in line(qvals(frame_of(quads_of({10: RED, 11: RED})), LUT))] == [11]
    # Two quads of different signatures: nothing.
    assert line(qvals(frame_of(quads_of({10: RED, 11: BLUE})), LUT)) == []


def test_after_a_mismatch_the_third_quad_starts_a_new_pair():
    # Red, blue, blue, blue: the pair (10, 11) mismatches, so 11 is not tried again as a
    # first quad; the next pair is (12, 13). Blue 11 and 12 are never paired.
    q = qvals(frame_of(quads_of({10: RED, 11: BLUE, 12: BLUE, 13: BLUE})), LUT)
    assert [(c, s) for c, s, *_ in line(q)] == [(13, 2)]
    q = qvals(frame_of(quads_of({10: RED, 11: BLUE, 12: BLUE})), LUT)
    assert line(q) == []


def test_after_a_miss_the_next_quad_is_tried():
    q = qvals(frame_of(quads_of({11: RED, 12: RED})), LUT)
    assert [c for c, *_ in line(q)] == [12]


def test_after_an_emit_two_quads_are_not_examined():
    # Red 10..13 and blue 14, 15: emit at 11, skip 12 and 13, pair (14, 15) is blue.
    colours = {10: RED, 11: RED, 12: RED, 13: RED, 14: BLUE, 15: BLUE}
    q = qvals(frame_of(quads_of(colours)), LUT)
    assert [(c, s) for c, s, *_ in line(q)] == [(11, 1), (15, 2)]
    # Red 10..12 and blue 13, 14: after the emit at 11 the next pair starts at 14 (13 skipped).
    colours = {10: RED, 11: RED, 12: RED, 13: BLUE, 14: BLUE}
    assert [(c, s) for c, s, *_ in line(qvals(frame_of(quads_of(colours)), LUT))] == [(11, 1)]


def test_the_quad_after_the_skip_uses_the_stale_green():
    # Red 10..15; quad 14 (the first quad after the emit at 11 and the skip) has its own
    # red-row green changed so that, with it, it would map to no signature. The M0 uses
    # the green of quad 13 instead: the pair (14, 15) still emits, with u from that green.
    q = quads_of(dict.fromkeys(range(10, 16), RED))
    q[0, 14, 2] = 250  # Gr of quad 14
    got = line(qvals(frame_of(q), LUT))
    _b, g, r = RED
    assert [c for c, *_ in got] == [11, 15]
    assert got[1][2] == (r - g) + (r - g)  # quad 14's u used quad 13's green (60), not 250
    # The other way round: quad 13's green (the stale one) is odd, quad 14's own is normal:
    # quad 14 misses, and the next pair is (15, 16).
    q = quads_of(dict.fromkeys(range(10, 17), RED))
    q[0, 13, 2] = 250
    assert [c for c, *_ in line(qvals(frame_of(q), LUT))] == [11, 16]


def test_v_and_y_use_the_blue_row_green_and_u_the_red_row_green():
    q = quads_of({10: RED, 11: RED})
    q[0, 10, 1] = 50  # Gb of quad 10: changes v (and its LUT cell) and y, not u
    lut = LUT.copy()
    lut[lut_index(140, 40 - 50)] = 1
    got = line(qvals(frame_of(q), lut))
    (_c, _sig, u, v, y) = got[0]
    assert (u, v, y) == (140 + 140, (40 - 50) + (40 - 60), 200 + 200 + (40 + 50) + (40 + 60))


def test_the_last_column():
    # A pair ending at 319 emits; a first quad at 319 has no partner.
    assert [c for c, *_ in line(qvals(frame_of(quads_of({318: RED, 319: RED})), LUT))] == [319]
    assert line(qvals(frame_of(quads_of({319: RED})), LUT)) == []


def test_every_line_has_a_marker_even_when_empty():
    colours = quads_of(dict.fromkeys(range(320), RED), row=199)
    q = qvals(frame_of(colours), LUT)
    assert len(line(q, 199)) == 80
    assert len(q) == 201 + 80


def test_kernel_equals_the_spec_emulation_on_a_photograph():
    bayer = mosaic(sample.astronaut())
    raw = teach_frame(bayer)
    sigs = {
        1: teach_region(raw, (60, 132, 8, 8)),
        2: teach_region(raw, (0, 99, 8, 8)),
        3: teach_region(raw, (11, 31, 8, 8)),
    }
    lut = build_lut(sigs)
    got = qvals(bayer, lut)
    want = oracle.qvals(bayer, lut)
    assert len(got) > 2000
    assert np.array_equal(np.stack([got["col"], got["v"], got["u"], got["y"]], axis=1).astype(np.int64), np.array(want))


@settings(max_examples=8)
@given(st.integers(0, 2**32 - 1), st.integers(1, 7), st.sampled_from([0.0, 0.3, 0.7, 0.95]))
def test_kernel_equals_the_spec_emulation_on_random_frames(seed, levels, density):
    rng = np.random.default_rng(seed)
    # Coarse colours (few levels) so that runs and pairs happen; a random LUT with some empty cells.
    bayer = (rng.integers(0, levels + 1, (400, 640)) * (255 // levels)).astype(np.uint8)
    lut = rng.integers(0, 4, 4096).astype(np.uint8)
    lut[rng.random(4096) < density] = 0
    got = qvals(bayer, lut)
    want = oracle.qvals(bayer, lut)
    assert np.array_equal(np.stack([got["col"], got["v"], got["u"], got["y"]], axis=1).astype(np.int64), np.array(want))


def test_bad_arguments():
    lut = np.zeros(4096, np.uint8)
    with pytest.raises(FrameTypeError):
        qvals([[0]], lut)
    with pytest.raises(FrameTypeError, match="uint8"):
        qvals(np.zeros((400, 640), np.uint16), lut)
    with pytest.raises(FrameError, match=r"\(400, 640\)"):
        qvals(np.zeros((200, 320), np.uint8), lut)
    with pytest.raises(ParameterError, match="4096"):
        qvals(np.zeros((400, 640), np.uint8), np.zeros(100, np.uint8))
    with pytest.raises(ParameterError, match=r"0\.\.7"):
        qvals(np.zeros((400, 640), np.uint8), np.full(4096, 9, np.uint8))
    # Non-contiguous frames are accepted (copied).
    big = np.zeros((400, 1280), np.uint8)
    assert len(qvals(big[:, ::2], lut)) == 201
