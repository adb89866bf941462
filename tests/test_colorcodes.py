"""Colour codes: hand-drawn tags (2, 3 and 5 members, both directions, rotated,
too far apart, mismatched sizes), the four modes, invariants on random tags, and
the grid that finds close boxes against every-pair oracles on random box sets."""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import naive
import pyxy
from pyxy import colorcodes
from pyxy.colorcodes import octal_code

# Every test here runs on each available kernel backend (numba, native).
pytestmark = pytest.mark.usefixtures("backend")

# Saturated patch colours and signatures that accept exactly them.
COLOURS = {
    1: (230, 30, 30),  # red, hue ~0
    2: (30, 210, 30),  # green, hue ~85
    3: (30, 30, 230),  # blue, hue ~171
    4: (230, 230, 30),  # yellow, hue ~43
    5: (200, 30, 200),  # magenta, hue ~213
}
HUES = {1: (245, 10), 2: (70, 100), 3: (160, 185), 4: (35, 50), 5: (200, 225)}


def cc_signatures(plain: tuple[int, ...] = ()) -> pyxy.SignatureSet:
    """Signatures 1..5 for the patch colours; those in ``plain`` are not colour-code signatures."""
    return pyxy.SignatureSet(
        {
            slot: pyxy.Signature(hue=hue, saturation=(120, 255), color_code=slot not in plain)
            for slot, hue in HUES.items()
        }
    )


def draw_tag(
    sigs: list[int], *, size: int = 24, gap: int = 2, origin: tuple[int, int] = (40, 60), vertical: bool = False
) -> np.ndarray:
    """A frame with square patches of ``sigs`` in a row (or column), ``gap`` px apart."""
    frame = np.full((240, 320, 3), 90, np.uint8)
    x, y = origin
    for sig in sigs:
        frame[y : y + size, x : x + size] = COLOURS[sig]
        if vertical:
            y += size + gap
        else:
            x += size + gap
    return frame


def codes(blocks: pyxy.Blocks) -> list[pyxy.Block]:
    return [b for b in blocks if b.signature > 7]


@pytest.mark.parametrize(
    ("members", "code"),
    [
        ([1, 2], 0o12),
        ([2, 1], 0o12),  # read in the other direction: the smaller number wins
        ([1, 2, 3], 0o123),
        ([3, 2, 1], 0o123),
        ([1, 2, 3, 4, 5], 0o12345),
        ([5, 4, 3, 2, 1], 0o12345),
        ([3, 1, 2], 0o213),  # reverse 0o213 < 0o312
    ],
)
def test_codes_of_two_three_and_five_members(members: list[int], code: int) -> None:
    frame = draw_tag(members)
    blocks = pyxy.Pipeline(cc_signatures()).process(frame)
    assert [b.signature for b in blocks] == [code]
    (block,) = blocks
    # The box is the union of the member boxes.
    n = len(members)
    assert (block.left, block.top, block.width, block.height) == (40, 60, n * 24 + (n - 1) * 2, 24)
    assert block.area == n * 24 * 24
    # Angle points from the first member to the last (in code order): 0 or 180 degrees.
    forward = octal_code(members) <= octal_code(members[::-1])
    assert block.angle == (0 if forward else 180)


def test_vertical_tag_reads_top_to_bottom_with_angle_of_ninety_degrees() -> None:
    # Top to bottom: 3, 2, 1. Code order is 1, 2, 3 (reversed), so first = bottom, last = top.
    frame = draw_tag([3, 2, 1], vertical=True, origin=(100, 20))
    (block,) = pyxy.Pipeline(cc_signatures()).process(frame)
    assert block.signature == 0o123
    assert block.angle == 90
    frame = draw_tag([1, 2, 3], vertical=True, origin=(100, 20))
    (block,) = pyxy.Pipeline(cc_signatures()).process(frame)
    assert block.angle == -90


def rotated_tag(members: list[int], degrees: float, size: int = 26) -> np.ndarray:
    """Patches along a line through the frame centre at ``degrees`` (counter-clockwise, y up)."""
    frame = np.full((300, 300, 3), 90, np.uint8)
    theta = math.radians(degrees)
    ux, uy = math.cos(theta), -math.sin(theta)  # image y points down
    vx, vy = -uy, ux
    step = size + 3
    offset = (len(members) - 1) / 2
    for i, sig in enumerate(members):
        cx = 150 + (i - offset) * step * ux
        cy = 150 + (i - offset) * step * uy
        h = size / 2
        corners = [
            (cx + sx * h * ux + sy * h * vx, cy + sx * h * uy + sy * h * vy)
            for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
        ]
        cv2.fillPoly(frame, [np.round(np.array(corners)).astype(np.int32)], COLOURS[sig])
    return frame


@pytest.mark.parametrize("degrees", [0, 20, 45, 70, -30, 135, -160])
def test_rotated_tag_reports_its_angle(degrees: float) -> None:
    frame = rotated_tag([1, 2], degrees)
    (block,) = codes(pyxy.Pipeline(cc_signatures()).process(frame))
    assert block.signature == 0o12
    # Box centres of rotated squares move a little: allow a few degrees.
    diff = (block.angle - degrees + 180) % 360 - 180
    assert abs(diff) <= 4, (block.angle, degrees)


@pytest.mark.parametrize(("gap", "is_code"), [(7, True), (8, True), (9, False), (20, False)])
def test_gap_limit_is_the_distance_option(gap: int, is_code: bool) -> None:
    # gap = pixels of background between the patches; the box gap is gap + 1.
    frame = draw_tag([1, 2], gap=gap - 1)
    blocks = pyxy.Pipeline(cc_signatures()).process(frame)
    assert bool(codes(blocks)) is is_code
    wider = pyxy.Pipeline(cc_signatures(), color_code_distance=25).process(frame)
    assert [b.signature for b in wider] == [0o12]


def test_patches_overlapping_in_neither_axis_are_not_close() -> None:
    frame = np.full((200, 200, 3), 90, np.uint8)
    frame[20:44, 20:44] = COLOURS[1]
    frame[46:70, 46:70] = COLOURS[2]  # diagonal neighbour, 2 px apart on both axes
    assert codes(pyxy.Pipeline(cc_signatures()).process(frame)) == []


def test_mismatched_sizes_are_dropped() -> None:
    frame = np.full((240, 320, 3), 90, np.uint8)
    frame[60:84, 40:64] = COLOURS[1]
    frame[60:84, 66:90] = COLOURS[2]
    frame[60:64, 92:96] = COLOURS[3]  # a 4x4 patch: 36 times smaller than its neighbours
    pipe = pyxy.Pipeline(cc_signatures(), min_area=1)
    assert [b.signature for b in codes(pipe.process(frame))] == [0o12]
    # Two members only, one of them far too small: no code at all.
    frame[60:84, 66:90] = 90
    frame[60:64, 66:70] = COLOURS[2]
    assert codes(pipe.process(frame)) == []


def test_consecutive_members_of_one_signature_count_once() -> None:
    frame = draw_tag([1, 1, 2])
    (block,) = pyxy.Pipeline(cc_signatures()).process(frame)
    assert block.signature == 0o12
    assert block.width == 3 * 24 + 2 * 2  # every member's box is in the union


def test_more_than_five_members_are_capped() -> None:
    frame = draw_tag([1, 2, 3, 4, 5, 1], size=20)
    (block,) = pyxy.Pipeline(cc_signatures()).process(frame)
    assert block.signature in (0o12345, 0o15432)
    assert len(oct(block.signature)) - 2 == 5


def test_modes() -> None:
    sigs = cc_signatures(plain=(4,))
    frame = draw_tag([1, 2])
    frame[150:180, 200:240] = COLOURS[4]  # a plain signature's object
    frame[150:180, 40:70] = COLOURS[3]  # a lone colour-code patch

    def found(mode: str) -> list[int]:
        return sorted(b.signature for b in pyxy.Pipeline(sigs, color_codes=mode).process(frame))

    assert found("enabled") == [4, 0o12]
    assert found("mixed") == [1, 2, 3, 4, 0o12]
    assert found("disabled") == [1, 2, 3, 4]
    # "only": every signature is a colour-code signature, only codes are reported.
    assert found("only") == [0o12]


def test_no_colour_code_signatures_changes_nothing() -> None:
    sigs = pyxy.SignatureSet({slot: pyxy.Signature(hue=hue, saturation=(120, 255)) for slot, hue in HUES.items()})
    frame = draw_tag([1, 2, 3])
    assert pyxy.Pipeline(sigs).process(frame) == pyxy.Pipeline(sigs, color_codes="disabled").process(frame)


def test_bad_mode_and_distance() -> None:
    with pytest.raises(pyxy.ParameterError, match="color_codes"):
        pyxy.Pipeline(cc_signatures(), color_codes="on")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="color_code_distance"):
        pyxy.Pipeline(cc_signatures(), color_code_distance=-1)


@given(
    members=st.lists(st.integers(1, 5), min_size=1, max_size=7),
    size=st.integers(8, 22),
    gap=st.integers(0, 12),
    vertical=st.booleans(),
)
def test_invariants_of_random_tags(members: list[int], size: int, gap: int, vertical: bool) -> None:
    frame = draw_tag(members, size=size, gap=gap, origin=(8, 8), vertical=vertical)
    blocks = pyxy.Pipeline(cc_signatures(), min_area=1, max_blocks=None).process(frame)
    # Enabled mode: no colour-code patch is reported on its own.
    assert all(b.signature > 7 for b in blocks)
    distinct_runs = [s for i, s in enumerate(members) if i == 0 or s != members[i - 1]]
    close = gap + 1 <= 8
    if len(distinct_runs) >= 2 and close:
        (block,) = blocks
        digits = [int(d) for d in oct(block.signature)[2:]]
        expected = distinct_runs[:5]
        assert digits in (expected, expected[::-1])
        assert octal_code(digits) <= octal_code(digits[::-1])
        assert all(a != b for a, b in itertools.pairwise(digits))
        assert block.angle in (0, 180, 90, -90)
    else:
        assert list(blocks) == []


# --------------------------------------------------------------------------- close boxes and groups


def quadratic_close_pairs(boxes: np.ndarray, distance: int) -> list[tuple[int, int]]:
    """pyxy.colorcodes._close_pairs before the grid: every box against every other, in chunks of 512."""
    left, top, right, bottom = boxes.T
    pairs: list[tuple[int, int]] = []
    chunk = 512
    for start in range(0, len(boxes), chunk):
        sl = slice(start, start + chunk)
        l0, t0, r0, b0 = left[sl, None], top[sl, None], right[sl, None], bottom[sl, None]
        overlap_x = (l0 <= right) & (left <= r0)
        overlap_y = (t0 <= bottom) & (top <= b0)
        gap_x = np.maximum(left - r0, l0 - right)
        gap_y = np.maximum(top - b0, t0 - bottom)
        close = (overlap_x & (gap_y <= distance)) | (overlap_y & (gap_x <= distance))
        ii, jj = np.nonzero(close)
        ii = ii + start
        keep = ii < jj
        pairs.extend(zip(ii[keep].tolist(), jj[keep].tolist(), strict=True))
    return pairs


def union_find_groups(n: int, pairs: list[tuple[int, int]]) -> list[list[int]]:
    """pyxy.colorcodes._groups before the kernel: union-find in Python."""
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in pairs:
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    members: dict[int, list[int]] = {}
    for i in range(n):
        members.setdefault(find(i), []).append(i)
    return [group for group in members.values() if len(group) >= 2]


@st.composite
def box_sets(draw: st.DrawFn, max_boxes: int = 40, side: int = 120) -> np.ndarray:
    """int64[n, 4] boxes (left, top, right, bottom): small and large, nested, repeated, touching."""
    n = draw(st.integers(0, max_boxes))
    rows = []
    for _ in range(n):
        left = draw(st.integers(0, side))
        top = draw(st.integers(0, side))
        width = draw(st.one_of(st.integers(1, 12), st.integers(1, side)))
        height = draw(st.one_of(st.integers(1, 12), st.integers(1, side)))
        rows.append((left, top, left + width - 1, top + height - 1))
    if rows and draw(st.booleans()):
        rows.extend(draw(st.lists(st.sampled_from(rows), max_size=5)))  # the same box twice
    return np.array(rows, np.int64).reshape(-1, 4)


@given(boxes=box_sets(), distance=st.integers(0, 30))
def test_close_pairs_equal_every_pair_tested(boxes: np.ndarray, distance: int) -> None:
    expected = naive.close_pairs([tuple(int(v) for v in row) for row in boxes], distance)
    assert quadratic_close_pairs(boxes, distance) == expected  # the two oracles agree
    assert colorcodes._close_pairs(boxes, distance).tolist() == [list(p) for p in expected]
    groups = [g.tolist() for g in colorcodes._groups(len(boxes), colorcodes._close_pairs(boxes, distance))]
    assert groups == naive.groups(len(boxes), expected) == union_find_groups(len(boxes), expected)


@pytest.mark.parametrize(
    ("n", "side", "seed"),
    [(2000, 640, 1), (3000, 160, 2), (500, 40, 3)],  # sparse, crowded, nearly all boxes close
)
def test_close_pairs_equal_the_quadratic_code_on_many_boxes(n: int, side: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    left, top = rng.integers(0, side, n), rng.integers(0, side, n)
    width = np.where(rng.random(n) < 0.95, rng.integers(1, 10, n), rng.integers(1, side, n))
    height = np.where(rng.random(n) < 0.95, rng.integers(1, 10, n), rng.integers(1, side, n))
    boxes = np.stack([left, top, left + width - 1, top + height - 1], axis=1).astype(np.int64)
    for distance in (0, 8, 40):
        expected = quadratic_close_pairs(boxes, distance)
        pairs = colorcodes._close_pairs(boxes, distance)
        assert pairs.tolist() == [list(p) for p in expected]
        assert [g.tolist() for g in colorcodes._groups(n, pairs)] == union_find_groups(n, expected)


def test_close_pairs_of_identical_boxes_overflow_the_first_guess() -> None:
    boxes = np.tile(np.array([[5, 5, 9, 9]], np.int64), (100, 1))  # 4950 pairs: more than 4 per box
    assert len(colorcodes._close_pairs(boxes, 0)) == 100 * 99 // 2


def random_raw(rng: np.random.Generator, n: int, side: int) -> np.ndarray:
    """Raw blob records with random boxes, signatures 1..5, and sums that fit the boxes."""
    raw = np.zeros(n, pyxy.RAW_BLOB_DTYPE)
    left, top = rng.integers(0, side, n), rng.integers(0, side, n)
    width, height = rng.integers(1, 14, n), rng.integers(1, 14, n)
    raw["left"], raw["top"] = left, top
    raw["right"], raw["bottom"] = left + width - 1, top + height - 1
    raw["signature"] = rng.integers(1, 6, n)
    raw["area"] = width * height
    raw["sum_x"] = (left + (width - 1) / 2) * width * height
    raw["sum_y"] = (top + (height - 1) / 2) * width * height
    raw["first"] = rng.permutation(n * 4)[:n]
    return raw


def loop_code_row(raw: np.ndarray, group: list[int]) -> np.ndarray | None:
    """pyxy.colorcodes._code_row before the grid: members collapsed in a Python loop."""
    rows = raw[group]
    left, top = rows["left"].astype(np.int64), rows["top"].astype(np.int64)
    right, bottom = rows["right"].astype(np.int64), rows["bottom"].astype(np.int64)
    width, height = right - left + 1, bottom - top + 1
    box_area = width * height
    median = float(np.median(box_area))
    comparable = (box_area * colorcodes.AREA_FACTOR >= median) & (box_area <= median * colorcodes.AREA_FACTOR)
    rows, width, height = rows[comparable], width[comparable], height[comparable]
    left, top, right, bottom = left[comparable], top[comparable], right[comparable], bottom[comparable]
    if len(rows) < 2:
        return None
    union_left, union_top = left.min(), top.min()
    union_right, union_bottom = right.max(), bottom.max()
    centre_x = (left + right) / 2
    centre_y = (top + bottom) / 2
    extent_x = (union_right - union_left + 1) / width.mean()
    extent_y = (union_bottom - union_top + 1) / height.mean()
    primary, secondary = (centre_x, centre_y) if extent_x > extent_y else (centre_y, centre_x)
    order = np.lexsort((rows["first"], secondary, primary))
    members = [int(i) for i in order]
    collapsed = [members[0]]
    for i in members[1:]:
        if rows["signature"][i] != rows["signature"][collapsed[-1]]:
            collapsed.append(i)
    collapsed = collapsed[: colorcodes.MAX_MEMBERS]
    if len(collapsed) < 2:
        return None
    sigs = [int(rows["signature"][i]) for i in collapsed]
    forward, backward = octal_code(sigs), octal_code(sigs[::-1])
    if backward < forward:
        collapsed.reverse()
    first, last = collapsed[0], collapsed[-1]
    angle = math.degrees(math.atan2(centre_y[first] - centre_y[last], centre_x[last] - centre_x[first]))
    out = np.zeros((), pyxy.RAW_BLOB_DTYPE)
    out["signature"] = min(forward, backward)
    for field in ("area", "sum_x", "sum_y", "sum_xx", "sum_yy", "sum_xy"):
        out[field] = rows[field].sum()
    out["left"], out["top"], out["right"], out["bottom"] = union_left, union_top, union_right, union_bottom
    out["first"] = rows["first"].min()
    out["angle"] = int(angle)
    return out


@pytest.mark.parametrize("mode", ["enabled", "only", "mixed"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_combine_equals_the_quadratic_code(mode: str, seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    # Long tags of few signatures too (side 600: big groups), where collapsing repeats matters.
    raw = random_raw(np.random.default_rng(seed), 1500, 900 if seed < 3 else 600)
    cc = frozenset({1, 2, 3})
    got = colorcodes.combine_color_codes(raw, cc, mode, 8)  # type: ignore[arg-type]
    monkeypatch.setattr(colorcodes, "_close_pairs", quadratic_close_pairs)
    monkeypatch.setattr(colorcodes, "_groups", union_find_groups)
    monkeypatch.setattr(colorcodes, "_code_row", loop_code_row)
    expected = colorcodes.combine_color_codes(raw, cc, mode, 8)  # type: ignore[arg-type]
    assert (got["signature"] > 7).sum() > 10  # the case holds codes
    np.testing.assert_array_equal(got, expected)
