"""pyxy.line.pixy2: each rule of the spec on a hand-built green plane or grid, and every 0x31 payload layout."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from pyxy.errors import FrameError, ParameterError, PrmError
from pyxy.firmware import read_prm
from pyxy.line import _pixy2_frame as F
from pyxy.line.pixy2 import LineFeatures, LineParams, LineTracker, PointMap, Primary
from pyxy.protocol.pixy2 import Barcode, Branch, FeaturesReply, Intersection, Vector, decode, encode
from test_line_pixy2 import DARK, LIGHT, bar, blank, slanted, y_plane


def vertical(x: float = 30.5, width: float = 16, top: float = 0) -> np.ndarray:
    plane = blank()
    slanted(plane, (x, 52), (x, top), width)
    return plane


# --- edges -------------------------------------------------------------------------------------


@pytest.mark.parametrize(("step", "edges"), [(35, 1), (34, 0)])
def test_edge_threshold(step: int, edges: int) -> None:
    plane = blank(100)
    plane[:, 300:] = 100 + step
    tracker = LineTracker()
    tracker.process_green(plane)
    assert tracker.hcount[10] == edges
    if edges:
        assert tracker.hedges[10, 0] == 300 - 4  # positive: brighter to the right, at s - dist


def test_hysteresis_holds_an_edge() -> None:
    # A ramp falling 40 per 4 columns over 22 columns: every difference passes the threshold, but S1 holds
    # (D <= -hThresh) after the first edge, so there is one edge, not one every 3 columns.
    plane = blank(250)
    plane[:, 200:222] = (250 - 10 * np.arange(22)).astype(np.uint8)
    plane[:, 222:] = 30
    tracker = LineTracker()
    tracker.process_green(plane)
    assert tracker.hedges[0, : tracker.hcount[0]].tolist() == [0x8000 | 200]


def test_polarity_and_white_line() -> None:
    dark = vertical()
    light = 255 - dark
    assert len(LineTracker().process_green(dark).vectors) == 1
    assert LineTracker().process_green(light).vectors == ()
    white = LineTracker(LineParams(white_line=True))
    assert len(white.process_green(light).vectors) == 1
    moded = LineTracker()
    moded.set_mode(0x80)
    assert moded.mode == 0x80
    assert len(moded.process_green(light).vectors) == 1


@pytest.mark.parametrize(("width", "cell"), [(99, True), (100, False)])
def test_max_line_width(width: int, cell: bool) -> None:
    plane = blank()
    plane[:, 200 : 200 + width] = DARK
    tracker = LineTracker()
    tracker.process_green(plane)
    assert tracker.hedges[0, : tracker.hcount[0]].tolist() == [0x8000 | 196, 196 + width]
    assert bool((tracker._grid & 0x400).any()) is cell


@pytest.mark.parametrize(("width", "cell"), [(10, False), (11, True)])
def test_min_line_width(width: int, cell: bool) -> None:
    plane = blank()
    plane[:, 200 : 200 + width] = DARK
    tracker = LineTracker(LineParams(min_line_width=10))
    tracker.process_green(plane)
    assert bool((tracker._grid & 0x400).any()) is cell


def test_vertical_width_limit() -> None:
    # A horizontal dark band 26 rows high is (26 - 1) x 4 = 100 "wide" across: not below the maximum 100.
    for rows, cell in ((25, True), (26, False)):
        plane = blank()
        plane[40 : 40 + rows, :] = DARK
        tracker = LineTracker()
        tracker.process_green(plane)
        assert bool((tracker._grid & 0x800).any()) is cell


# --- segments (hand-built grids) ---------------------------------------------------------------


def grid_of(cells: list[tuple[int, int]]) -> list[int]:
    grid = [0] * (79 * 52 + 8)
    for x, y in cells:
        grid[79 * y + x] |= 0x400
    return grid


def starts_of(grid: list[int]) -> list[int]:
    return [79 * y + x for y in range(51, -1, -1) for x in range(79) if grid[79 * y + x] & 0xC00]


def test_segment_split_on_mean_error() -> None:
    # 12 points bulging to the right: mean signed error 28/11 >= 0.9, split after the first largest (index 4).
    xs = [40, 41, 42, 43, 44, 44, 44, 44, 43, 42, 41, 40]
    cells = [(x, 51 - i) for i, x in enumerate(xs)]
    grid = grid_of(cells)
    lines, nodes, counter = F.extract_lines(grid, starts_of(grid))
    assert [(ln.p0, ln.p1, ln.label) for ln in lines] == [((40, 51), (44, 46), 1), ((44, 46), (40, 40), 2)]
    assert nodes == [(40, 51), (44, 46), (44, 46), (40, 40)]
    assert counter == 3
    assert grid[79 * 46 + 44] & 0x3FF == 2  # the split point carries the next label


def test_straight_chain_is_one_line_and_side_cells_visited() -> None:
    cells = [(40, y) for y in range(51, 20, -1)] + [(41, y) for y in range(51, 20, -1)]  # a doubled line
    grid = grid_of(cells)
    lines, _, _ = F.extract_lines(grid, starts_of(grid))
    # The top point's side cells are not yet marked when the chain reaches it: it steps right, once.
    assert [(ln.p0, ln.p1) for ln in lines] == [((40, 51), (41, 21))]


def test_angle_break_at_45_degrees() -> None:
    # Two segments up, then diagonally up-right: the segments meet at 45 degrees (t = 1000 > 999).
    cells = [(40, 51 - i) for i in range(24)] + [(41 + i, 27 - i) for i in range(22)]
    grid = grid_of(cells)
    lines, _, _ = F.extract_lines(grid, starts_of(grid))
    assert [(ln.p0, ln.p1) for ln in lines] == [((40, 51), (40, 28)), ((41, 27), (62, 6))]
    # One point less up: the second segment takes the bend's first diagonal point, 40 degrees: no break.
    cells = [(40, 51 - i) for i in range(23)] + [(41 + i, 28 - i) for i in range(22)]
    grid = grid_of(cells)
    lines, _, _ = F.extract_lines(grid, starts_of(grid))
    assert [(ln.p0, ln.p1) for ln in lines] == [((40, 51), (62, 7))]


def test_short_chain_gives_no_line() -> None:
    grid = grid_of([(10, 10), (10, 9)])
    lines, nodes, counter = F.extract_lines(grid, starts_of(grid))
    assert (lines, nodes, counter) == ([], [], 1)


# --- intersections -----------------------------------------------------------------------------


def test_short_spur_removed_and_junction_simplified() -> None:
    # A vertical line with a short spur (< "Minimum line length") at its middle: C1 drops the free
    # spur, C3 joins the two halves: one line, no intersection.
    plane = vertical(40.5, 16)
    bar(plane, 26, 41, 46)
    f = LineTracker().process_green(plane)
    assert f.intersections == ()
    assert [(v.x0, v.y0, v.x1, v.y1) for v in f.vectors] == [(40, 51, 40, 0)]


def test_short_free_line_dropped() -> None:
    plane = vertical(20.5, 16, top=46)  # 6 cells long
    assert LineTracker().process_green(plane).vectors == ()
    plane = vertical(20.5, 16, top=38)
    assert len(LineTracker().process_green(plane).vectors) == 1


def test_intersection_outside_the_band_is_not_turned_at() -> None:
    # The Y moved up: its junction at y 11 is outside 14 < y < 38; the primary never reports it.
    plane = blank()
    slanted(plane, (40.5, 52), (40.5, 12.5), 24)
    slanted(plane, (40.5, 12.5), (28.5, -0.5), 24)
    slanted(plane, (40.5, 12.5), (52.5, -0.5), 24)
    tracker = LineTracker()
    for _ in range(6):
        f = tracker.process_green(plane)
        assert f.payload("main", 0x02) == b""
    assert len(f.intersections) == 1
    assert f.primary.vector is not None
    assert f.primary.vector.index == 0  # no turn


# --- tracking ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("period", "valid_at"), [(1 / 60, 1), (0.016384, 1), (0.016, 2), (0.008, 3)])
def test_validity_after_the_time_threshold(period: float, valid_at: int) -> None:
    plane = vertical()
    tracker = LineTracker()
    flags = [tracker.process_green(plane, t=k * period).vectors[0].flags for k in range(5)]
    assert flags == [2] * valid_at + [0] * (5 - valid_at)


def test_default_timestamps_validate_on_the_second_frame() -> None:
    tracker = LineTracker()
    assert [tracker.process_green(vertical()).vectors[0].flags for _ in range(3)] == [2, 0, 0]


def test_trailing_then_removed() -> None:
    tracker = LineTracker()
    plane = vertical()
    tracker.process_green(plane)
    tracker.process_green(plane)
    held = tracker.process_green(blank())
    assert held.vectors == (Vector(30, 51, 30, 0, 0, 1),)  # TRAILING keeps the last geometry
    assert tracker.process_green(blank()).vectors == ()


def test_line_filtering_zero() -> None:
    tracker = LineTracker(LineParams(line_filtering=0))
    plane = vertical()
    assert [tracker.process_green(plane).vectors[0].flags for _ in range(2)] == [2, 0]
    assert tracker.process_green(blank()).vectors == ()  # removed on its first miss


def test_index_wraps_at_256() -> None:
    tracker = LineTracker()
    plane = vertical()
    seen = []
    for _ in range(258):
        seen.append(tracker.process_green(plane).vectors[0].index)
        tracker.process_green(blank())  # LEADING and missed: removed
    assert seen[:3] == [0, 1, 2]
    assert seen[255:] == [255, 0, 1]


def test_d1_non_priority_tracker_takes_any_line() -> None:
    tracker = LineTracker()
    tracker.process_green(vertical(10.5))
    moved = tracker.process_green(vertical(70.5))  # far beyond "Maximum line compare"
    assert [(v.x0, v.index) for v in moved.vectors] == [(70, 0)]


def test_primary_selection_lowest_long_line() -> None:
    plane = vertical(15.5, top=20)
    slanted(plane, (60.5, 40), (60.5, 0), 16)  # does not reach as low
    slanted(plane, (40.5, 52), (40.5, 46), 16)  # lowest, but 6 cells: shorter than 15, and dropped anyway
    tracker = LineTracker()
    tracker.process_green(plane)
    f = tracker.process_green(plane)
    assert f.primary.vector is not None
    assert (f.primary.vector.x0, f.primary.vector.y0) == (15, 51)


def test_tail_memory_through_45_degrees() -> None:
    # A line pivoting about its middle, 10 degrees a frame: the tail stays at the end that was at the bottom.
    tracker = LineTracker()
    tails = []
    for k in range(8):
        angle = np.radians(80 - 10 * k)  # from nearly vertical (leaning right) to 10 degrees
        dx, dy = 22 * np.cos(angle), 22 * np.sin(angle)
        plane = blank()
        if abs(dy) > 3:
            slanted(plane, (40 - dx, 26 + dy), (40 + dx, 26 - dy), 16)
        f = tracker.process_green(plane)
        if f.primary.vector is not None:
            tails.append((f.primary.vector.x0, f.primary.vector.y0, int(f.primary.point_map)))
    assert len(tails) >= 4
    assert all(x < 40 and y > 26 for x, y, _ in tails)  # always the lower-left end
    assert tails[-1][2] & PointMap.LEFT


def test_turn_default_mode_first_turn_takes_the_right_branch() -> None:
    # Next turn angle starts at 0, even with a default turn angle: |-47| = |47|, the first (-47) wins.
    tracker = LineTracker(LineParams(default_turn_angle=45))
    plane = y_plane()
    replies = [tracker.process_green(plane).payload("main") for _ in range(5)]
    assert replies[3][:8] == bytes.fromhex("01 06 28 17 41 00 02 04")  # tail (40,23) head (65,0) index 2


def test_turn_manual_mode_waits_for_set_vector() -> None:
    tracker = LineTracker()
    tracker.set_mode(0x02)
    plane = y_plane()
    for _ in range(3):
        assert tracker.process_green(plane).primary.vector is None
    tracker.set_vector(2)
    f = tracker.process_green(plane)
    assert f.primary.vector == Vector(40, 23, 65, 0, 2, 4)  # x-major, no RIGHT: the tail is the smaller x


def test_reverse_vector() -> None:
    tracker = LineTracker()
    assert tracker.reverse_vector() is False
    plane = vertical()
    tracker.process_green(plane)
    tracker.process_green(plane)
    assert tracker.reverse_vector() is True
    f = tracker.process_green(plane)
    assert f.primary.vector == Vector(30, 0, 30, 51, 0, 0)
    assert f.primary.point_map == PointMap.UP


# --- bytes -------------------------------------------------------------------------------------


def fake(vectors: int = 0, intersections: int = 0, barcodes: int = 0) -> LineFeatures:
    vs = tuple(Vector(i % 79, 51, i % 79, 0, i, i % 3) for i in range(vectors))
    xs = tuple(Intersection(i, 20, (Branch(1, -90), Branch(2, 0), Branch(3, 179))) for i in range(intersections))
    bs = tuple(Barcode(i, 10, 0, i % 16) for i in range(barcodes))
    primary = Primary(False, False, 0, None, None, False, PointMap(0))
    return LineFeatures(LineTracker(), 99, vs, xs, bs, primary, None)


def reply_of(payload: bytes) -> FeaturesReply:
    packet = struct.pack("<HBBH", 0xC1AF, 0x31, len(payload), sum(payload) & 0xFFFF) + payload
    (reply,) = decode(packet)
    assert isinstance(reply, FeaturesReply)
    return reply


@pytest.mark.parametrize(("nv", "ni", "nb"), [(0, 0, 0), (3, 1, 2), (10, 5, 10), (42, 0, 0), (50, 3, 3), (0, 9, 0)])
def test_all_payload_layout_and_limits(nv: int, ni: int, nb: int) -> None:
    f = fake(nv, ni, nb)
    for mask in range(8):
        payload = f.payload("all", mask)
        assert len(payload) <= 255
        reply = reply_of(payload)
        kept_v = min(nv, 42) if mask & 1 else 0
        assert reply.vectors == f.vectors[:kept_v]
        used = (2 + 6 * kept_v) if kept_v else 0
        kept_i = 0
        if mask & 2:
            while kept_i < ni and used + 28 * kept_i < 225:
                kept_i += 1
        assert reply.intersections == f.intersections[:kept_i]
        if reply.intersections or reply.vectors:
            # the same records as pyxy.protocol.pixy2's encoder gives
            same = FeaturesReply(reply.vectors, reply.intersections, ())
            assert encode(same)[6:] == payload[: len(encode(same)) - 6]


def test_all_payload_42_vectors_fill_the_buffer() -> None:
    payload = fake(50, 2, 2).payload("all")
    assert len(payload) == 254
    assert payload[:2] == bytes((1, 252))


def test_main_payload_layouts() -> None:
    tracker = LineTracker()
    plane = y_plane()
    tracker.set_next_turn(45)
    for _ in range(3):
        tracker.process_green(plane).payload("main")
    f = tracker.process_green(plane)
    assert f.payload("main", 0x01) == bytes.fromhex("01 06 28 17 0f 00 01 04")
    assert f.payload("main", 0x00) == b""
    reply = reply_of(f.payload("main", 0x02))
    assert reply.vectors == ()
    assert reply.intersections == (Intersection(40, 23, (Branch(2, -47), Branch(1, 47), Branch(0, 180))),)
    assert f.payload("main", 0x06) == b""  # consumed by the 0x02 request


def test_payload_arguments_checked() -> None:
    f = fake()
    with pytest.raises(ParameterError, match="request"):
        f.payload("most")
    with pytest.raises(ParameterError, match="mask"):
        f.payload("all", 256)


# --- parameters, frames ------------------------------------------------------------------------


def test_params_defaults_ranges_and_prm(tmp_path) -> None:
    p = LineParams()
    assert (p.edge_distance, p.edge_threshold, p.max_line_width, p.max_line_compare) == (4, 35, 100, 5000)
    with pytest.raises(ParameterError, match="edge_threshold"):
        LineParams(edge_threshold=151)
    with pytest.raises(ParameterError, match="white_line"):
        LineParams(white_line=2)
    changed = p.replace(edge_threshold=50, white_line=True, default_turn_angle=-30, barcode_labels=("a",) * 16)
    path = tmp_path / "line.prm"
    changed.write_prm(path)
    assert LineParams.from_prm(path) == changed
    assert LineParams.from_prm(read_prm(path)) == changed
    text = path.read_text()
    assert '<data key="Edge threshold" type="INT16" value="50" />' in text
    path.write_text(text.replace('value="50"', 'value="500"'))
    with pytest.raises(PrmError, match="Edge threshold") as info:
        LineParams.from_prm(path)
    assert info.value.key == "Edge threshold"


def test_params_reload_undoes_set_mode() -> None:
    tracker = LineTracker()
    tracker.set_mode(0x83)
    assert tracker.mode == 0x83
    tracker.params = tracker.params
    assert tracker.mode == 0


def test_bad_frames_and_times() -> None:
    tracker = LineTracker()
    with pytest.raises(FrameError, match="plane"):
        tracker.process_green(np.zeros((104, 635), np.uint8))
    with pytest.raises(FrameError, match="raw"):
        tracker.process_bayer(np.zeros((104, 636), np.uint8))
    tracker.process_green(blank(), t=1.0)
    with pytest.raises(ParameterError, match="back in time"):
        tracker.process_green(blank(), t=0.5)
    with pytest.raises(ParameterError, match="angle"):
        tracker.set_next_turn(40000)


def test_frames_of_any_size_and_bayer() -> None:
    # A 316x208 video frame with a dark band at video columns 150..157 is a band at G columns 300..315.
    video = np.full((208, 316, 3), LIGHT, np.uint8)
    video[:, 150:158] = DARK
    a = LineTracker().process(video).vectors
    plane = blank()
    plane[:, 300:316] = DARK
    assert a == LineTracker().process_green(plane).vectors
    big = np.repeat(np.repeat(video, 2, axis=0), 2, axis=1)
    assert LineTracker().process(big[:, :, 1]).vectors == a
    raw = np.full((418, 648), LIGHT, np.uint8)
    raw[:, 300:316] = DARK
    assert LineTracker().process_bayer(raw).vectors == a


def test_intersection_needs_the_same_branch_count() -> None:
    # §5.8.5: a LEADING primary intersection accepts a candidate only with as many lines as it stored.
    four = y_plane()
    bar(four, 23.5, 41, 75)  # a fourth branch to the right
    tracker = LineTracker()
    y = y_plane()
    states = []
    turned_at = None
    for k, plane in enumerate([y, y, y, four, y, y]):
        reply = tracker.process_green(plane).reply("main")
        states.append(int(tracker._pit.state))
        if reply.intersections and turned_at is None:
            turned_at = k
    assert states == [2, 3, 2, 3, 2, 3]  # LEADING at power-up; INVALID at acquisition; the 4 lines: a miss
    assert turned_at == 5  # two frames later than with the Y alone (frame 3)
