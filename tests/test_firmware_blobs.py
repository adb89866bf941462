"""Tests for the M4 stage of the firmware-exact mode: hand-built Qval streams, one per quirk.

Every expected value here was worked out by hand from the spec
(``../shared/spec/pixy1-firmware.md`` §3-§4); the property tests at the end
compare the numba kernel with the plain-Python oracle on random streams.
"""

from __future__ import annotations

import functools
import operator

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import firmware_oracle as oracle
from kernel_checks import check_box_rules
from pyxy.errors import FirmwareError
from pyxy.firmware import (
    FirmwareBlocks,
    FirmwareSignature,
    Params,
    assembled_blobs,
    blobify,
    blobify_assembled,
    make_qvals,
    segments,
)
from pyxy.firmware.blobs import ASSEMBLED_DTYPE, CC_BLOCK_DTYPE, NORMAL_BLOCK_DTYPE, BlobStage
from pyxy.firmware.qvals import QVAL_OVERRUN
from pyxy.firmware.signature import as_signature_tuple
from pyxy.protocol.pixy1 import encode_frame

# A signature whose runtime box at range 1.0 is u in (1000, 3000), v in (-3000, -1000).
BOX = FirmwareSignature(1000, 3000, 2000, -3000, -1000, -2000)
CC_BOX = FirmwareSignature(1000, 3000, 2000, -3000, -1000, -2000, type=1)
P1 = Params(signature_ranges=1.0, color_code_multiplier=1.0)
SIGS = {s: BOX for s in range(1, 8)}


def ok(c: int, sig: int = 1) -> tuple[int, int, int, int, int]:
    """A Qval at column c that passes: u = 37*2**15/600 = 2020, v = -2020, brightness 600."""
    return (c, sig, 37, -37, 600)


def bad(c: int, sig: int = 1) -> tuple[int, int, int, int, int]:
    """A Qval at column c that fails the exact check (u = 0)."""
    return (c, sig, 0, 0, 600)


def run(*cols: int, sig: int = 1) -> list[tuple[int, int, int, int, int]]:
    return [ok(c, sig) for c in cols]


def span(left: int, right: int, sig: int = 1) -> list[tuple[int, int, int, int, int]]:
    """Qvals at left+1, left+5, ... and right: one row of a blob spanning columns [left, right]."""
    cols = list(range(left + 1, right, 4))
    if cols[-1] != right:
        cols.append(right)
    return run(*cols, sig=sig)


def row(*parts: list) -> list:
    """One line made of several spans, in column order as the M0 sends them."""
    return sorted(functools.reduce(operator.iadd, parts, []))


def seg_list(q: np.ndarray, sigs=SIGS, params=P1) -> list[tuple[int, int, int, int]]:
    return [tuple(int(v) for v in row) for row in segments(q, sigs, params)]


def blob_list(q: np.ndarray, sigs=SIGS, params=P1) -> list[tuple[int, ...]]:
    return [tuple(int(v) for v in row) for row in assembled_blobs(q, sigs, params)]


def normal(blocks: FirmwareBlocks) -> list[tuple[int, ...]]:
    return [tuple(int(v) for v in row) for row in blocks.normal]


def codes(blocks: FirmwareBlocks) -> list[tuple[int, ...]]:
    return [tuple(int(v) for v in row) for row in blocks.color_codes]


def check_oracle(q: np.ndarray, sigs, params) -> FirmwareBlocks:
    """blobify, and the oracle's answer for the same stream must be the same."""
    got = blobify(q, sigs, params)
    want_normal, want_codes, dropped = oracle.blobify(q, as_signature_tuple(sigs), params)
    assert normal(got) == want_normal
    assert codes(got) == want_codes
    assert got.dropped == dropped
    return got


# --------------------------------------------------------------------------- the exact check


def test_exact_check_uses_normalised_sums_and_strict_bounds():
    # u = (m_u << 15) / y truncated: 31*32768/1000 = 1015 passes, 30 -> 983 fails (box is (1000, 3000)).
    q = make_qvals([[(10, 1, 31, -60, 1000), (30, 1, 30, -60, 1000)]])
    assert seg_list(q) == [(1, 0, 9, 11)]
    # Exactly on a bound fails (strict): m_u = 125 at y = 4096 gives u = 1000 exactly.
    q = make_qvals([[(10, 1, 125, -250, 4096), (30, 1, 126, -250, 4096)]])
    assert seg_list(q) == [(1, 0, 29, 31)]


def test_exact_check_truncates_negative_quotients_towards_zero():
    # v = (-31 << 15) / 1000 = -1015.8 -> -1015 in C (Python's // would give -1016).
    box = FirmwareSignature(1000, 3000, 2000, -1016, -1015, -1015)
    q = make_qvals([[(10, 1, 40, -31, 1000)]])
    # runtime v box (-1016, -1015) strict: -1015 is not < -1015, so it fails; -1016 would fail too.
    assert seg_list(q, {1: box}) == []
    box2 = FirmwareSignature(1000, 3000, 2000, -1016, -1014, -1015)
    assert seg_list(q, {1: box2}) == [(1, 0, 9, 11)]


def test_brightness_is_the_two_quad_sum_against_m_miny():
    # m_miny = 76 at the default 0.1; the Qval's y (two quads) is compared with it as is.
    params = Params(signature_ranges=1.0, min_brightness=0.1)
    q = make_qvals([[(10, 1, 5, -5, 75), (30, 1, 5, -5, 76)]])
    assert seg_list(q, SIGS, params) == [(1, 0, 29, 31)]


def test_zero_brightness_counts_as_one():
    # y == 0 becomes 1: u = m_u << 15. With min brightness 0 (m_miny forced to 1) it can pass.
    box = FirmwareSignature(-10, 10, 0, -10, 10, 0)
    params = Params(signature_ranges=1.0, min_brightness=0.0)
    q = make_qvals([[(10, 1, 0, 0, 0), (30, 1, 1, 0, 0)]])
    assert seg_list(q, {1: box}, params) == [(1, 0, 9, 11)]


def test_a_qval_is_tested_only_against_its_own_signature():
    # Inside slot 2's box but labelled 1 by the LUT: slot 1's box is tested, and the Qval is lost.
    low = FirmwareSignature(5000, 6000, 5500, -3000, -1000, -2000)
    q = make_qvals([[ok(10, sig=1), ok(30, sig=2)]])
    assert seg_list(q, {1: low, 2: BOX}) == [(2, 0, 29, 31)]


def test_an_empty_slot_passes_nothing():
    q = make_qvals([[ok(10, sig=3)]])
    assert seg_list(q, {1: BOX}) == []


# --------------------------------------------------------------------------- segments


def test_first_qval_of_a_run_is_a_segment_at_once_and_again_part_of_the_run():
    q = make_qvals([run(10, 14, 18), []])
    assert seg_list(q) == [(1, 0, 9, 11), (1, 0, 9, 18)]


def test_double_counted_first_qval_shows_in_the_area():
    # Three rows of Qvals 10, 14, 18: per row 3 (single) + 10 (run [9, 18]) = 13 pixels, 39 in all.
    q = make_qvals([run(10, 14, 18)] * 3 + [[]])
    assert blob_list(q) == [(1, 39, 9, 18, 0, 2)]
    assert normal(blobify(q, SIGS, Params(signature_ranges=1.0, min_block_area=39))) == [(1, 9, 18, 0, 2)]
    assert normal(blobify(q, SIGS, Params(signature_ranges=1.0, min_block_area=40))) == []


def test_merge_distance_is_five_columns():
    q = make_qvals([run(10, 15, 21), []])
    # 15 - 10 = 5 merges; 21 - 15 = 6 does not: the run ends, 21 starts anew.
    assert seg_list(q) == [(1, 0, 9, 11), (1, 0, 9, 15), (1, 0, 20, 22)]


def test_a_different_signature_ends_the_run():
    q = make_qvals([[ok(10), ok(14), ok(18, sig=2), ok(22)], []])
    assert seg_list(q) == [(1, 0, 9, 11), (1, 0, 9, 14), (2, 0, 17, 19), (1, 0, 21, 23)]


def test_a_failing_qval_ends_the_run_but_does_not_become_previous():
    # 16 fails: the run [9, 14] ends. 19 is 5 from 14, the last *passing* Qval, so it merges
    # with it: a new run starts at 14 (segment [13, 19]) and 19 gets no single segment.
    q = make_qvals([[ok(10), ok(14), bad(16), ok(19)], []])
    assert seg_list(q) == [(1, 0, 9, 11), (1, 0, 9, 14), (1, 0, 13, 19)]


def test_line_marker_ends_the_run_and_resets_previous():
    q = make_qvals([run(10, 14), run(12, 16), []])
    assert seg_list(q) == [(1, 0, 9, 11), (1, 0, 9, 14), (1, 1, 11, 13), (1, 1, 11, 16)]


def test_a_run_open_at_the_end_of_the_frame_is_dropped():
    q = make_qvals([run(10, 14), run(10, 14)])
    assert seg_list(q) == [(1, 0, 9, 11), (1, 0, 9, 14), (1, 1, 9, 11)]


def test_an_overrun_drops_the_frame():
    q = make_qvals([span(9, 29)] * 4, end=QVAL_OVERRUN)
    result = blobify(q, SIGS, P1)
    assert result.dropped
    assert len(result) == 0
    assert len(assembled_blobs(q, SIGS, P1)) == 0


def test_entries_after_the_end_marker_are_ignored():
    q = make_qvals([span(9, 29)] * 4 + [[]])
    extra = np.concatenate([q, make_qvals([[(300, 0, 0, 0, 0)]])])  # a bad Qval after the end
    assert blobify(extra, SIGS, P1) == blobify(q, SIGS, P1)


# --------------------------------------------------------------------------- the assembler


def test_segments_connect_through_the_span_of_the_row_above():
    # Row 1 has [9, 11] and [29, 31] on one blob: its span is 9..31, so row 2's [19, 21],
    # under the gap, connects; row 3 on continues it.
    q = make_qvals([run(*range(10, 31, 4)), [ok(10), ok(30)], [ok(20)], [ok(20)], [ok(20)], []])
    blobs = blob_list(q)
    assert [b[4:] for b in blobs] == [(0, 4)]


def test_connection_is_inclusive_overlap_and_diagonals_do_not_connect():
    # [9, 11] then [11, 13] touch at column 11 and connect; [12, 14] under [9, 11] does not.
    touching = make_qvals([[ok(10)], [ok(12)], [ok(14)], []])
    assert [b[2:] for b in blob_list(touching)] == [(9, 15, 0, 2)]
    diagonal = make_qvals([[ok(10)], [ok(13)], []])
    assert sorted(b[2:] for b in blob_list(diagonal)) == [(9, 11, 0, 0), (12, 14, 1, 1)]


def test_segments_of_one_row_never_join_each_other():
    # The single [9, 11] makes a blob; the run [9, 14] is tested against the blob after
    # it (none), so it makes a second one; the next row's segment joins both.
    q = make_qvals([run(10, 14), [ok(10)], []])
    assert blob_list(q) == [(1, 12, 9, 14, 0, 1)]
    one_row = make_qvals([run(10, 14), []])
    assert blob_list(one_row) == [(1, 6, 9, 14, 0, 0), (1, 3, 9, 11, 0, 0)]


def test_a_segment_reaching_several_blobs_merges_them():
    q = make_qvals([[ok(10), ok(30)], [ok(10), ok(30)], run(*range(10, 31, 4)), [ok(20)], []])
    blobs = blob_list(q)
    assert len(blobs) == 1
    assert blobs[0][2:] == (9, 31, 0, 3)


def test_blobs_two_rows_tall_are_deleted_when_they_finish_but_not_at_the_end_of_the_frame():
    # A: rows 0-1, finished (and deleted) at row 3 when the scan passes it. B: the last two rows.
    lines = [[ok(10)], [ok(10)], [], [ok(10)], [ok(10)], [ok(10)], [], [ok(60)], [ok(60)]]
    blobs = blob_list(make_qvals(lines))
    assert sorted(b[2:] for b in blobs) == [(9, 11, 3, 5), (59, 61, 7, 8)]
    # blobify drops the 2-row blob that survived the assembler.
    assert normal(blobify(make_qvals(lines), SIGS, Params(signature_ranges=1.0, min_block_area=0))) == [
        (1, 9, 11, 3, 5)
    ]


def test_blobs_are_checked_lazily_when_a_row_of_their_signature_starts():
    # Each new row of a signature checks the first two active blobs (and those the scan
    # passes). Here row 4 checks the two-row blob at the head and deletes it.
    lines = [[ok(100)], [ok(100)], [], [], [ok(10)], [ok(10)], [ok(10)], []]
    assert [b[4:] for b in blob_list(make_qvals(lines))] == [(4, 6)]
    # If its signature sends nothing more, a two-row blob is never checked: it survives to
    # the end of the frame (other signatures' rows do not matter).
    lines = [[ok(100)], [ok(100)], [], [], [ok(10, sig=2)], [ok(10, sig=2)], [ok(10, sig=2)], []]
    assert [(b[0], b[4], b[5]) for b in blob_list(make_qvals(lines))] == [(1, 0, 1), (2, 4, 6)]


def test_area_ties_keep_the_order_of_the_firmware_merge_sort():
    # Four equal blobs A..D, left to right, still active at the end of the frame: the
    # finished list is D C B A; the list merge sort (split 2 | 2, runs of 1 then 2, ties
    # to the first list) leaves D B C A.
    line = run(10) + run(40) + run(70) + run(100)
    blobs = blob_list(make_qvals([line, line, line]))
    assert [b[2] for b in blobs] == [99, 39, 69, 9]
    three = run(10) + run(40) + run(70)
    assert [b[2] for b in blob_list(make_qvals([three] * 3))] == [69, 39, 9]


def test_blobs_are_sorted_by_area_descending_per_signature():
    lines = [run(10) + run(40, 44, sig=2) + run(70, 74, 78)] * 3 + [[]]
    blobs = blob_list(make_qvals(lines))
    # Signature 1: the run 70..78 is 3 + 10 pixels a row (39 in all); the single at 10 is 9.
    assert [(b[0], b[1]) for b in blobs] == [(1, 39), (1, 9), (2, 27)]


# --------------------------------------------------------------------------- blobify: collection


def test_max_blocks_per_signature_counts_visited_blobs():
    # Sorted by area: big (kept), a 2-row blob at the end of the frame (skipped: too short),
    # medium (kept). A limit of 2 reaches only big and the skipped one.
    lines = [span(9, 49) + span(200, 212)] * 5 + [[]] * 3 + [span(100, 160)] * 2 + [[]]
    blobs = blob_list(make_qvals(lines))
    assert [(b[2], b[4], b[5]) for b in blobs] == [(9, 0, 4), (100, 8, 9), (200, 0, 4)]
    params = Params(signature_ranges=1.0, max_blocks_per_signature=2)
    assert [b[1] for b in normal(blobify(make_qvals(lines), SIGS, params))] == [9]
    params = Params(signature_ranges=1.0, max_blocks_per_signature=3)
    assert [b[1] for b in normal(blobify(make_qvals(lines), SIGS, params))] == [9, 200]


def test_min_block_area_and_the_firmware_cast_of_huge_values():
    lines = [span(9, 49)] * 3 + [[]]
    (area,) = [b[1] for b in blob_list(make_qvals(lines))]
    assert normal(blobify(make_qvals(lines), SIGS, Params(signature_ranges=1.0, min_block_area=area)))
    assert not normal(blobify(make_qvals(lines), SIGS, Params(signature_ranges=1.0, min_block_area=area + 1)))
    # (int)m_minArea: 2**32 - 1 becomes -1, so every blob is big enough.
    huge = Params(signature_ranges=1.0, min_block_area=2**32 - 1)
    assert normal(blobify(make_qvals(lines), SIGS, huge))


def test_max_blocks_is_capped_at_100_across_signatures():
    # 4 bands x 29 blobs 3 rows tall, 11 columns apart (too far for combine2): 116 blobs.
    line = [ok(c) for c in range(10, 320, 11)]
    lines = ([line] * 3 + [[]] * 9) * 4
    q = make_qvals(lines)
    assert len(blob_list(q)) == 4 * len(line)
    many = Params(signature_ranges=1.0, min_block_area=0, max_blocks=1000)
    assert len(check_oracle(q, SIGS, many)) == 100
    assert len(blobify(q, SIGS, Params(signature_ranges=1.0, min_block_area=0, max_blocks=7))) == 7


# --------------------------------------------------------------------------- combine2 and combine


def three_rows(*parts: list) -> list[list]:
    return [functools.reduce(operator.iadd, parts, [])] * 3


def test_combine2_grows_one_side_only():
    # i = [9, 29] x rows 0-9; j = [36, 52] x rows 5-14, 7 columns right: only i's right side
    # grows (to 52); its bottom stays 9 although j reaches row 14.
    lines = [span(9, 29)] * 5 + [span(9, 29) + span(36, 52)] * 5 + [span(36, 52)] * 5 + [[]]
    q = make_qvals(lines)
    assert normal(check_oracle(q, SIGS, P1)) == [(1, 9, 52, 0, 9)]


def test_combine2_gap_of_eight_does_not_merge():
    lines = [span(9, 29) + span(37, 53)] * 4 + [[]]
    assert len(normal(check_oracle(make_qvals(lines), SIGS, P1))) == 2
    lines = [span(9, 29) + span(36, 52)] * 4 + [[]]
    assert len(normal(check_oracle(make_qvals(lines), SIGS, P1))) == 1


def test_combine2_reads_the_box_once_per_blob_and_repeats_until_nothing_changes():
    # A = [9, 29] rows 0-5 (largest), B = [36, 56] rows 0-3, C = [60, 72] rows 10-13.
    # Pass 1 with i = A: B joins (A's right becomes 56); C is tested against A's *old*
    # box (right 29), too far. Pass 2: C is 4 columns right of 56 but its rows 10-13 are
    # not within A's rows 0-5, so it stays; a second pass still runs (and finds nothing).
    lines = [span(9, 29) + span(36, 56)] * 4 + [span(9, 29)] * 2 + [[]] * 4 + [span(60, 72)] * 4 + [[]]
    assert normal(check_oracle(make_qvals(lines), SIGS, P1)) == [(1, 9, 56, 0, 5), (1, 60, 72, 10, 13)]
    # D = [63, 75] rows 2-4 (its first Qval 8 columns from B's last: no run across them): not
    # within 7 of A's old right (29), but 7 from the grown 56: the second pass takes it.
    lines = (
        [span(9, 29) + span(36, 56)] * 2
        + [span(9, 29) + span(36, 56) + span(63, 75)] * 2
        + [span(9, 29) + span(63, 75)]
        + [span(9, 29)]
        + [[]]
    )
    assert normal(check_oracle(make_qvals(lines), SIGS, P1)) == [(1, 9, 75, 0, 5)]


def test_combine2_counts_negative_gaps_as_close_and_still_grows_one_side():
    # A = [30, 50] rows 0-5; B = [9, 35] rows 7-9 (not connected: row 6 is empty). B's left
    # is far out, but it is below A (2 rows) and overlaps A's columns: A's bottom grows to 9
    # and its left stays 30.
    lines = [span(30, 50)] * 6 + [[]] + [span(9, 35)] * 3 + [[]]
    assert normal(check_oracle(make_qvals(lines), SIGS, P1)) == [(1, 30, 50, 0, 9)]
    # Side by side with rows overlapping and B's right past A's left (gap -5): A grows left.
    lines = [span(30, 50)] * 3 + [span(30, 50) + span(60, 70)] + [[]] * 2 + [span(9, 35)] * 3 + [[]]
    assert len(normal(check_oracle(make_qvals(lines), SIGS, P1))) == 1


def test_combine2_only_within_a_signature_and_combine_across_them():
    # Side by side, different signatures: combine2 does not merge them.
    lines = [span(9, 29) + span(32, 52, sig=2)] * 4 + [[]]
    assert [b[0] for b in normal(check_oracle(make_qvals(lines), SIGS, P1))] == [1, 2]
    # A box of signature 2 inside a box of signature 1 goes (combine).
    ring = row(span(9, 29), span(40, 48, sig=2), span(60, 69))
    lines = [span(9, 69)] * 2 + [ring] * 3 + [span(9, 69)] * 2 + [[]]
    assert [b[0] for b in normal(check_oracle(make_qvals(lines), SIGS, P1))] == [1]


def test_combine_drops_the_later_of_two_equal_boxes():
    # Qvals of signatures 1 and 2 at the same columns (the M0 never sends that, the M4 takes
    # it): two identical boxes after combine2; combine keeps the earlier, signature 1.
    side = [[(c, s, 37, -37, 600) for c in range(10, 29, 4) for s in (1, 2)]] * 4 + [[]]
    result = normal(check_oracle(make_qvals(side), SIGS, Params(signature_ranges=1.0, min_block_area=0)))
    assert result == [(1, 9, 27, 0, 3)]


# --------------------------------------------------------------------------- colour codes


CC2 = {1: CC_BOX, 2: CC_BOX, 3: CC_BOX, 4: BOX}


def test_colour_code_two_blobs_left_to_right():
    lines = [span(9, 19) + span(21, 31, sig=2)] * 3 + [[]]
    result = check_oracle(make_qvals(lines), CC2, P1)
    assert normal(result) == []
    # Digits 1, 2 read left to right: 0o12 = 10 < 0o21; angle from the first to the last centre: 0.
    (code,) = codes(result)
    assert code[0] == 0o12
    assert code[5] == 0
    assert code[1:5] == (9, 31, 0, 2)


def test_colour_code_takes_the_smaller_number_and_the_matching_angle():
    lines = [span(9, 19, sig=2) + span(21, 31, sig=1)] * 3 + [[]]
    (code,) = codes(check_oracle(make_qvals(lines), CC2, P1))
    # Read left to right 2, 1 (0o21 = 17); reversed 1, 2 (0o12 = 10) is smaller: angle from the
    # last (right) to the first (left) centre, 180 degrees (atan2 pi * 180 / 3.1415 = 180.05).
    assert code[0] == 0o12
    assert code[5] == 180


def test_colour_code_vertical_and_angle_sign():
    lines = [span(9, 21)] * 3 + [[]] * 2 + [span(9, 21, sig=2)] * 3 + [[]]
    (code,) = codes(check_oracle(make_qvals(lines), CC2, P1))
    # Taller than wide: sorted top to bottom 1, 2: 0o12; from the top centre to the bottom one,
    # y pointing up: -90 (float32 -90.0264 truncated).
    assert code[0] == 0o12
    assert code[5] == -90


def test_colour_code_palindrome_uses_the_reversed_reading():
    lines = [span(9, 19) + span(21, 31, sig=2) + span(33, 43)] * 3 + [[]]
    (code,) = codes(check_oracle(make_qvals(lines), CC2, P1))
    assert code[0] == 0o121
    assert code[5] == 180  # equal readings take the "else": angle from last to first


def test_colour_code_merges_neighbours_of_one_signature():
    # 1, 1, 2 left to right: cleanup2 keeps the first of the two 1s.
    lines = [span(9, 19) + span(21, 31) + span(33, 43, sig=2)] * 3 + [[]]
    (code,) = codes(check_oracle(make_qvals(lines), CC2, P1))
    assert code[0] == 0o12
    assert code[1:3] == (9, 43)


def test_colour_code_keeps_at_most_five_digits():
    parts = []
    for k in range(7):
        parts += span(9 + 12 * k, 19 + 12 * k, sig=1 + k % 3)
    lines = [parts] * 3 + [[]]
    (code,) = codes(check_oracle(make_qvals(lines), CC2, P1))
    # 1 2 3 1 2 (the first five); reversed 2 1 3 2 1 is larger.
    assert code[0] == 0o12312


def test_colour_code_drops_members_of_very_different_size():
    # A tiny blob (area < a/5) next to two big ones is not part of the code; it stays tagged
    # and goes in the final pass.
    big = span(9, 33)
    lines = [big + span(37, 61, sig=2) + span(66, 69, sig=3)] * 3 + [big + span(37, 61, sig=2)] * 9 + [[]]
    result = check_oracle(make_qvals(lines), CC2, P1)
    (code,) = codes(result)
    assert code[0] == 0o12
    assert normal(result) == []


def test_colour_code_modes():
    lines = [span(9, 19) + span(21, 31, sig=2) + span(200, 220, sig=3) + span(260, 280, sig=4)] * 3 + [[]]
    q = make_qvals(lines)
    # ENABLED: the code; signature 3 (colour-code type, in no code) goes; signature 4 (normal) stays.
    enabled = check_oracle(q, CC2, P1)
    assert [b[0] for b in normal(enabled)] == [4]
    assert [c[0] for c in codes(enabled)] == [0o12]
    # MIXED: signature 3 is also reported on its own.
    mixed = check_oracle(q, CC2, Params(signature_ranges=1.0, color_code_multiplier=1.0, color_code_mode=3))
    assert [b[0] for b in normal(mixed)] == [3, 4]
    # CC_ONLY: every signature is a colour-code one; lone blobs go.
    only = check_oracle(q, CC2, Params(signature_ranges=1.0, color_code_multiplier=1.0, color_code_mode=2))
    assert normal(only) == []
    assert [c[0] for c in codes(only)] == [0o12]
    # DISABLED: no codes; colour-code signatures are normal blocks.
    off = check_oracle(q, CC2, Params(signature_ranges=1.0, color_code_multiplier=1.0, color_code_mode=0))
    assert codes(off) == []
    assert [b[0] for b in normal(off)] == [1, 2, 3, 4]


def test_disabled_mode_uses_min_area_10_and_no_combine2_for_colour_code_signatures():
    # Two signature-1 (colour-code type) blobs 3 columns apart: normal signatures would be
    # merged by combine2; these are not. Each is 3x3 Qvals: area 9 + 3... (>= 10, < 20).
    lines = [[ok(10), ok(16)]] * 4 + [[]]
    params = Params(signature_ranges=1.0, color_code_multiplier=1.0, color_code_mode=0)
    areas = [b[1] for b in blob_list(make_qvals(lines), CC2, params)]
    assert all(10 <= a < 20 for a in areas)
    assert len(normal(check_oracle(make_qvals(lines), CC2, params))) == 2
    normal_sigs = {1: BOX}
    params2 = Params(signature_ranges=1.0, color_code_mode=0, min_block_area=10)
    assert len(normal(check_oracle(make_qvals(lines), normal_sigs, params2))) == 1


def test_colour_code_multiplier_widens_only_colour_code_signatures():
    # A Qval at u = 3300: outside (1000, 3000) at range 1, inside with the multiplier 1.5.
    q = make_qvals([[(10, 1, 100, -60, 993), (30, 2, 100, -60, 993)]])
    params = Params(signature_ranges=1.0, color_code_multiplier=1.5)
    assert seg_list(q, {1: CC_BOX, 2: BOX}, params) == [(1, 0, 9, 11)]


def test_colour_code_blocks_need_room_after_the_normal_blobs():
    # The CC buffer starts after the normal blobs in the 1000-byte blob buffer: with 98
    # blobs one code fits, with 100 none does (its members are tagged, so they go too).
    def frame(fillers: int) -> np.ndarray:
        pair = span(2, 12) + span(14, 24, sig=2)
        line = [ok(c, sig=4) for c in range(40, 320, 11)][: min(fillers, 26)]
        lines = [pair + line] * 3 + [[]] * 9
        left = fillers - len(line)
        while left > 0:
            row = [ok(c, sig=4) for c in range(40, 320, 11)][: min(left, 26)]
            left -= len(row)
            lines += [row] * 3 + [[]] * 9
        return make_qvals(lines[:200])

    params = Params(signature_ranges=1.0, color_code_multiplier=1.0, min_block_area=0, max_blocks=1000)
    assert len(codes(check_oracle(frame(96), CC2, params))) == 1  # 98 blobs: 980 + 0 < 988
    assert codes(check_oracle(frame(98), CC2, params)) == []  # 100 blobs: no room


def test_final_order_is_per_signature_then_colour_codes():
    lines = [row(span(200, 230, sig=4), span(9, 19), span(21, 31, sig=2), span(100, 140, sig=4))] * 3 + [[]]
    result = check_oracle(make_qvals(lines), CC2, P1)
    assert [b[0] for b in normal(result)] == [4, 4]
    assert [b[1] for b in normal(result)] == [100, 200]  # largest first within a signature
    blocks = list(result)
    assert [b.signature for b in blocks] == [4, 4, 0o12]


# --------------------------------------------------------------------------- FirmwareBlocks


def test_blocks_use_the_firmware_formulas_and_encode_as_pixy_sends_them():
    lines = [span(9, 19) + span(21, 31, sig=2) + span(100, 141, sig=4)] * 4 + [[]]
    result = blobify(make_qvals(lines), CC2, P1)
    (n,) = result.normal
    b = result[0]
    assert (b.signature, b.width, b.height) == (4, int(n["right"]) - int(n["left"]), 3)
    assert b.x == int(n["left"]) + b.width // 2
    assert b.y == int(n["top"]) + b.height // 2
    assert b.area is None
    assert b.cx is None
    assert result[1].signature == 0o12
    assert result[1].angle == 0
    assert result.usb_order()[0].signature == 0o12
    wire = encode_frame(result)
    assert wire[:4] == b"\x55\xaa\x55\xaa"
    assert wire[16:18] == b"\x56\xaa"
    assert len(wire) == 2 + 14 + 16


def test_firmware_blocks_equality_repr_and_empty():
    empty = FirmwareBlocks.empty()
    assert len(empty) == 0
    assert list(empty) == []
    assert empty == []
    assert "normal=[]" in repr(empty)
    assert repr(FirmwareBlocks.empty(dropped=True)).endswith("dropped=True)")
    with pytest.raises(TypeError):
        FirmwareBlocks(np.zeros(2), np.zeros(2))


# --------------------------------------------------------------------------- malformed streams


@pytest.mark.parametrize(
    ("stream", "message"),
    [
        ([(0, 0, 0, 0)], "no end-of-frame marker"),
        ([(81, 1, 1, 1), (0xFFFF, 0, 0, 0)], "before the first line marker"),
        ([(0, 0, 0, 0), (80, 1, 1, 1), (0xFFFF, 0, 0, 0)], "signature bits"),
        ([(0, 0, 0, 0), (1, 1, 1, 1), (0xFFFF, 0, 0, 0)], "column 0"),
        ([(0, 0, 0, 0), (320 << 3 | 1, 1, 1, 1), (0xFFFF, 0, 0, 0)], "column 320"),
        ([(0, 0, 0, 0)] * 201 + [(0xFFFF, 0, 0, 0)], "201 line markers"),
    ],
)
def test_malformed_streams_raise(stream, message):
    q = np.array(stream, dtype=make_qvals([]).dtype)
    with pytest.raises(FirmwareError, match=message):
        blobify(q, SIGS, P1)


def test_a_stream_must_be_a_qval_array():
    with pytest.raises(FirmwareError, match="QVAL_DTYPE"):
        blobify(np.zeros((3, 4), np.int16), SIGS, P1)
    with pytest.raises(TypeError):
        blobify(make_qvals([]), SIGS, params={"max_blocks": 3})


# --------------------------------------------------------------------------- property tests


@st.composite
def streams(draw):
    n_lines = draw(st.integers(1, 14))
    lines = []
    for _ in range(n_lines):
        cols = sorted(draw(st.lists(st.integers(1, 60), max_size=10, unique=True)))
        line = []
        for c in cols:
            sig = draw(st.sampled_from([1, 1, 1, 2, 3]))
            good = draw(st.booleans()) or draw(st.booleans())
            line.append(ok(c, sig) if good else bad(c, sig))
        lines.append(line)
    end = draw(st.sampled_from([0xFFFF] * 9 + [0xFFFE]))
    return make_qvals(lines, end=end)


@given(
    streams(),
    st.sampled_from([0, 1, 2, 3]),
    st.integers(0, 30),
    st.integers(0, 6),
)
def test_kernel_equals_oracle_on_random_streams(q, mode, min_area, per_sig):
    sigs = {1: BOX, 2: CC_BOX, 3: CC_BOX}
    params = Params(
        signature_ranges=1.0,
        color_code_multiplier=1.0,
        color_code_mode=mode,
        min_block_area=min_area,
        max_blocks_per_signature=per_sig if per_sig else 1000,
    )
    got = check_oracle(q, sigs, params)
    if not got.dropped:  # the stage after assembly on its own: the same blocks
        assert blobify_assembled(assembled_blobs(q, sigs, params), sigs, params) == got
    boxes = [tuple(int(v) for v in b) for b in oracle_boxes(sigs, params)]
    want, _ = oracle.segments([tuple(int(x) for x in e) for e in q], boxes, params.min_brightness_level)
    assert seg_list(q, sigs, params) == want


def oracle_boxes(sigs, params):
    return [
        oracle.runtime_box(s, params.signature_ranges[i], params.color_code_multiplier)
        for i, s in enumerate(as_signature_tuple(sigs))
    ]


@given(st.lists(st.tuples(st.integers(-600, 600), st.integers(-600, 600), st.integers(0, 2000)), max_size=40))
def test_exact_check_without_division_equals_c_division(values):
    # The kernel tests lo < trunc(a / y) < hi with multiplications; compare with C division.
    sig = FirmwareSignature(-700, 900, 100, -1200, 40, -580)
    params = Params(signature_ranges=1.7, min_brightness=0.0)
    lines = [[(10, 1, u, v, y)] for u, v, y in values]
    q = make_qvals(lines)
    box = oracle_boxes({1: sig}, params)[0]
    want = []
    for row, (u, v, y) in enumerate(values):
        c = y or 1
        un, vn = oracle.cdiv(u << 15, c), oracle.cdiv(v << 15, c)
        if box[0] < un < box[1] and box[2] < vn < box[3] and c >= 1:
            want.append((1, row, 9, 11))
    assert seg_list(q, {1: sig}, params) == want


# --------------------------------------------------------------------------- the box rules on their own


@st.composite
def box_lists(draw):
    """Blob boxes (signature, left, right, top, bottom) crowded into a small area, grouped by signature.

    Blobs are at least 3 pixels wide and 3 rows tall; gaps of 7 and 8 (the
    combine2 and colour-code distances) and of 6 and 9 are common.
    """
    boxes = []
    for _ in range(draw(st.integers(0, 40))):
        sig = draw(st.sampled_from([1, 1, 2, 3, 4]))
        left = draw(st.integers(0, 60))
        top = draw(st.integers(0, 40))
        boxes.append([sig, left, left + draw(st.integers(2, 20)), top, top + draw(st.integers(2, 20))])
    return sorted(boxes, key=operator.itemgetter(0))


@given(box_lists(), st.sampled_from([0, 1, 2, 3]))
def test_box_rules_equal_the_oracle(boxes, mode):
    check_box_rules(boxes, mode)


@pytest.mark.parametrize("gap", [6, 7, 8, 9])
@pytest.mark.parametrize("side", ["left", "right", "above", "below"])
def test_box_rules_at_their_distances(gap, side):
    # A second blob `gap` away from the first (edge to edge, as the rules
    # count), on each side: combine2 joins up to 7, colour codes up to 8.
    dx, dy = {"left": (-1, 0), "right": (1, 0), "above": (0, -1), "below": (0, 1)}[side]
    a = [20, 30, 30, 40]  # left, right, top, bottom
    b = [a[0] + dx * (10 + gap), a[1] + dx * (10 + gap), a[2] + dy * (10 + gap), a[3] + dy * (10 + gap)]
    assert check_box_rules([[1, *a], [1, *b]], 1) == []
    for mode in (1, 3):
        codes = check_box_rules([[2, *a], [3, *b]], mode)
        assert len(codes) == (gap <= 8)


def test_blocks_of_a_frame_are_read_only_arrays():
    stage = BlobStage(SIGS, P1, 10)
    empty = stage.blocks(0)
    assert len(empty) == 0
    assert not empty.dropped
    q = make_qvals([run(10, 14), run(10, 14), run(10, 14)])
    got = check_oracle(q, SIGS, P1)
    assert got.normal.dtype == NORMAL_BLOCK_DTYPE
    assert got.color_codes.dtype == CC_BLOCK_DTYPE
    for blocks in (empty, got):
        for array in (blocks.normal, blocks.color_codes):
            assert not array.flags.writeable
            with pytest.raises(ValueError, match="read-only"):
                array[...] = 0


def test_blobify_assembled_takes_any_box_list():
    rows = np.array(
        [(1, 60, 10, 19, 5, 9), (1, 50, 26, 35, 5, 9), (1, 40, 50, 60, 5, 6), (2, 30, 12, 14, 6, 8)], ASSEMBLED_DTYPE
    )
    got = blobify_assembled(rows, SIGS, P1)
    # 26 - 19 = 7: merged (one side grows); 2 rows tall: skipped; inside the merged box: deleted.
    assert normal(got) == [(1, 10, 35, 5, 9)]
    assert normal(blobify_assembled(rows[:0], SIGS, P1)) == []


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        (np.zeros(2, np.int32), "ASSEMBLED_DTYPE"),
        (np.array([(0, 9, 1, 2, 1, 4)], ASSEMBLED_DTYPE), "signature outside 1..7: 0"),
        (np.array([(2, 9, 1, 2, 1, 4), (1, 9, 1, 2, 1, 4)], ASSEMBLED_DTYPE), "grouped by signature"),
        (np.array([(1, 9, 3, 2, 1, 4)], ASSEMBLED_DTYPE), "left > right"),
        (np.array([(1, 9, 1, 2, 5, 4)], ASSEMBLED_DTYPE), "top > bottom"),
        (np.array([(1, 9, 1, 70000, 1, 4)], ASSEMBLED_DTYPE), "right edge outside 0..65535"),
        (np.array([(1, -9, 1, 2, 1, 4)], ASSEMBLED_DTYPE), "negative area"),
    ],
)
def test_blobify_assembled_refuses_what_no_assembler_makes(rows, message):
    with pytest.raises(FirmwareError, match=message):
        blobify_assembled(rows, SIGS, P1)
