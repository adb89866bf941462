"""The fused M0 scan's segments equal the M4's segments of the same Qval stream.

``frame_scan`` with segments does the exact check and the segment rules on
each Qval as it makes it, over the passing Qvals only (a failing Qval just
ends the open run); ``run_segments`` applies the rules to every entry of a
Qval stream, as the firmware's M4 does. Both must give the same segments,
in the same order, on any frame: the noisy and coarse frames here make
failing Qvals inside runs, at line ends and on the last line.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bayer_quads import frame_of, quads_of
from pyxy import sample
from pyxy.firmware import FirmwareSignature, Params, Pipeline, build_lut, mosaic
from pyxy.firmware import _kernels_m0 as m0


def _segments_both_ways(bayer: np.ndarray, sigs: dict[int, FirmwareSignature], params: Params) -> tuple:
    pipeline = Pipeline(sigs, params)
    stage = pipeline._stage
    words = bayer.view(np.uint16)
    lut = build_lut(sigs, params)
    stream = np.empty((m0.MAX_QVALS, 4), np.int16)
    n_q, _ = m0.frame_scan(words, lut, stream, stage.table, stage.miny, np.empty((0, 4), np.int64), False)
    fused = np.empty((m0.MAX_SEGMENTS, 4), np.int64)
    n_fused_q, n_fused = m0.frame_scan(words, lut, np.empty_like(stream), stage.table, stage.miny, fused, True)
    ref = np.empty((m0.MAX_SEGMENTS, 4), np.int64)
    n_ref, end = m0.run_segments(stream[:n_q], stage.table, stage.miny, ref)
    assert end == m0.FRAME_END
    assert n_fused_q == n_q
    return fused[:n_fused], ref[:n_ref]


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12), st.floats(0.5, 6.0), st.floats(0.0, 0.3))
def test_fused_segments_equal_the_stream_segments(
    seed: int, levels: int, rng_range: float, min_brightness: float
) -> None:
    gen = np.random.default_rng(seed)
    bayer = (gen.integers(0, levels + 1, (400, 640)) * (255 // levels)).astype(np.uint8)
    sigs = {}
    for slot in range(1, int(gen.integers(2, 8))):
        u, v = (int(x) for x in gen.integers(-12000, 12000, 2))
        du, dv = (int(x) for x in gen.integers(300, 9000, 2))
        sigs[slot] = FirmwareSignature(u - du, u + du, u, v - dv, v + dv, v)
    params = Params(signature_ranges=rng_range, min_brightness=min_brightness)
    fused, ref = _segments_both_ways(bayer, sigs, params)
    assert np.array_equal(fused, ref)


def test_fused_segments_on_the_photograph_with_broad_signatures() -> None:
    bayer = mosaic(sample.astronaut())
    sigs = {
        1: FirmwareSignature(-4000, 9000, 2500, -9000, 2000, -3500),
        2: FirmwareSignature(2000, 14000, 8000, -12000, -2000, -7000),
    }
    for ranges in (1.0, 3.0, 6.0):
        fused, ref = _segments_both_ways(bayer, sigs, Params(signature_ranges=ranges))
        assert len(ref) > 50
        assert np.array_equal(fused, ref)


def test_a_failing_qval_ends_the_run_even_on_the_last_line() -> None:
    # Red quads 10..21 give Qvals at 11, 15 and 19, which pass and merge into a run.
    # Brighter quads 22..25 with the same R-G and B-G: quad 22 (stale) misses, and the
    # pair (23, 24) makes a Qval in the same LUT cell whose normalised u is too small
    # for the box. That failing Qval ends the run: a segment [10, 19]. On the last
    # line this matters: a run still open at the end of the frame would be dropped.
    red, bright = (40, 60, 200), (80, 100, 240)
    quads = {c: red for c in range(10, 22)} | {c: bright for c in range(22, 26)}
    lut = np.zeros(4096, np.uint8)
    lut[((140 >> 3) & 63) << 6 | ((-20 >> 3) & 63)] = 1
    boxes = np.zeros((7, 4), np.int64)
    boxes[0] = (12000, 20000, -3000, -1000)  # red's Qvals: u 15291, v -2184; the bright one: u 10922
    table = m0.exact_check_table(boxes)
    for row in (0, 137, 199):
        words = frame_of(quads_of(quads, row=row)).view(np.uint16)
        stream = np.empty((m0.MAX_QVALS, 4), np.int16)
        n_q, _ = m0.frame_scan(words, lut, stream, table, 1, np.empty((0, 4), np.int64), False)
        assert [int(c) >> 3 for c in stream[:n_q, 0] if c > 0] == [11, 15, 19, 24]
        fused = np.empty((m0.MAX_SEGMENTS, 4), np.int64)
        _, n_fused = m0.frame_scan(words, lut, np.empty_like(stream), table, 1, fused, True)
        ref = np.empty((m0.MAX_SEGMENTS, 4), np.int64)
        n_ref, _ = m0.run_segments(stream[:n_q], table, 1, ref)
        assert fused[:n_fused].tolist() == ref[:n_ref].tolist() == [[1, row, 10, 12], [1, row, 10, 19]]
