"""pyxy.line.pixy2: the spec's worked examples, exactly, on hand-built green planes.

The drawing helpers here are shared by the other ``test_line_pixy2_*`` files.
Coordinates given to them are grid cells (x 0..79, y 0..52); one cell is 8
G columns by 2 G rows.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyxy.line.pixy2 import GREEN_SHAPE, LineParams, LineTracker
from pyxy.protocol.pixy2 import Barcode, Branch, FeaturesReply, Intersection, Vector

LIGHT, DARK = 200, 30


def blank(level: int = LIGHT) -> np.ndarray:
    return np.full(GREEN_SHAPE, level, np.uint8)


def slanted(plane: np.ndarray, a: tuple[float, float], b: tuple[float, float], width: float, level: int = DARK) -> None:
    """A band ``width`` G columns wide along a -> b (not horizontal), each G row cut horizontally."""
    (x0, y0), (x1, y1) = a, b
    cols = np.arange(plane.shape[1]) + 0.5
    for r in range(plane.shape[0]):
        gy = (r + 0.5) / 2
        if not min(y0, y1) <= gy <= max(y0, y1):
            continue
        cx = (x0 + (gy - y0) / (y1 - y0) * (x1 - x0)) * 8
        plane[r, np.abs(cols - cx) < width / 2] = level


def bar(plane: np.ndarray, y: float, x0: float, x1: float, rows: int = 4, level: int = DARK) -> None:
    """A horizontal band ``rows`` G rows high centred on grid row y, from grid x0 to x1."""
    r0 = round(2 * y - rows / 2)
    plane[r0 : r0 + rows, int(x0 * 8) : int(x1 * 8)] = level


def y_plane() -> np.ndarray:
    """The spec's Y scene (§4): a stem from the bottom centre to (40, 23), branches to the top corners."""
    plane = blank()
    slanted(plane, (40.5, 52), (40.5, 24.5), 24)
    slanted(plane, (40.5, 24.5), (14.5, -0.5), 24)
    slanted(plane, (40.5, 24.5), (66.5, -0.5), 24)
    return plane


def code_plane(code: int, x: int = 300, rows: tuple[int, int] = (50, 58)) -> np.ndarray:
    """A barcode of the spec's form (§6.1 example): dark start bar, then four bits, narrow 8 and wide 20.

    A 1 bit is a dark element, a 0 bit a light one; a narrow bit is a pair of 8 each ending in the
    bit's colour. Narrow light-dark pairs follow until there are at least 7 widths and the code ends
    dark (a light last element would run into the light quiet zone, which has no edge).
    """
    plane = blank()
    widths = [(8, True)]
    for k in range(3, -1, -1):
        bit = (code >> k) & 1
        dark_next = not widths[-1][1]
        if dark_next == bool(bit):
            widths.append((20, dark_next))  # one wide element of the bit's colour
        else:
            widths += [(8, dark_next), (8, not dark_next)]  # a narrow pair ending in the bit's colour
    while len(widths) < 7 or not widths[-1][1]:
        widths.append((8, not widths[-1][1]))
    col = x
    for w, dark in widths:
        if dark:
            plane[rows[0] : rows[1], col : col + w] = DARK
        col += w
    return plane


def test_issue_example_straight_line() -> None:
    # Issue 20: a straight dark line from (39.5, 51.75) to (47.5, 0) in the grid.
    plane = blank()
    slanted(plane, (39.5, 51.75), (47.5, 0), 16)
    tracker = LineTracker()
    first = tracker.process_green(plane)
    assert first.vectors == (Vector(39, 51, 47, 0, 0, 2),)  # LEADING: LINE_FLAG_INVALID
    assert first.primary.vector is None
    second = tracker.process_green(plane)
    assert second.vectors == (Vector(39, 51, 47, 0, 0, 0),)
    assert second.primary.vector == Vector(39, 51, 47, 0, 0, 0)


def test_hscan_examples() -> None:
    # §3.2: a dark band at c 100..119 gives -96, +116 and an HLINE cell at gx 13.
    plane = blank()
    plane[:, 100:120] = 30
    plane[:, 50:54] = (160, 120, 80, 40)
    plane[:, 54:60] = 40
    tracker = LineTracker()
    tracker.process_green(plane)
    edges = tracker.hedges[0, : tracker.hcount[0]].tolist()
    assert edges[:1] == [0x8000 | 46]  # the ramp: one edge, S1 held through 52
    assert 0x8000 | 96 in edges
    assert 116 in edges
    t2 = LineTracker()
    p2 = blank()
    p2[:, 100:120] = 30
    t2.process_green(p2)
    assert t2.hedges[0, : t2.hcount[0]].tolist() == [0x8000 | 96, 116]
    assert t2._grid[13] & 0x400


def test_vline_example() -> None:
    # §3.2: a dark band on G rows 40..45 (k = 2): run = 42, the first positive edge closes it: gy 22.
    plane = blank()
    plane[40:46, :] = DARK
    tracker = LineTracker()
    tracker.process_green(plane)
    assert tracker.vcount[40] == tracker.vcount[41] == 159
    assert tracker.vcount[46] == tracker.vcount[47] == 159
    grid = tracker._grid[: 79 * 52].reshape(52, 79)
    assert (grid[22, :] & 0x800).all()
    others = grid[np.arange(52) != 22] & 0x800
    assert others.sum() == 0x800
    assert grid[23, 0] & 0x800


def test_y_scene_and_turn_sequence() -> None:
    # §4 worked example and §5.10's sequence, §8.5's reply bytes.
    tracker = LineTracker()
    tracker.set_next_turn(45)
    plane = y_plane()
    frames = []
    replies = []
    for _ in range(5):  # the robot asks for the main features after every frame
        frames.append(tracker.process_green(plane))
        replies.append(frames[-1].payload("main"))
    f0, f1, f2, f3, _f4 = frames
    assert [v.flags for v in f0.vectors] == [2, 2, 2]
    assert [(v.x0, v.y0, v.x1, v.y1, v.index) for v in f0.vectors] == [
        (40, 51, 40, 23, 0),
        (40, 23, 15, 0, 1),
        (40, 23, 65, 0, 2),
    ]
    assert f0.intersections == (Intersection(40, 23, (Branch(2, -47), Branch(1, 47), Branch(0, 180))),)
    assert f0.payload("main") == b""
    assert f1.payload("main") == bytes.fromhex("01 06 28 33 28 17 00 04")
    assert f2.payload("main") == bytes.fromhex("01 06 28 33 28 17 00 04")
    reply = replies[3]
    assert f3.payload("main", 0x07) == reply  # the same frame and mask: the same bytes
    expected = bytes.fromhex(
        "01 06 28 17 0f 00 01 04 02 1c 28 17 03 00 02 00 d1 ff 01 00 2f 00 00 00 b4 00" + " 00 00 00 00" * 3
    )
    assert reply == expected
    assert len(reply) == 0x26
    assert sum(reply) & 0xFFFF == 0x0370
    assert f3.primary.point_map == 0x08  # RIGHT
    assert replies[4] == bytes.fromhex("01 06 28 17 0f 00 01 04")


def test_y_scene_delayed_turn() -> None:
    # §8.5: in delayed-turn mode the intersection comes with the old vector; the turn follows setNextTurn.
    tracker = LineTracker(LineParams(delayed_turn=True))
    plane = y_plane()
    replies = [tracker.process_green(plane).payload("main") for _ in range(4)]
    assert replies[3] == bytes.fromhex(
        "01 06 28 33 28 17 00 04 02 1c 28 17 03 00 02 00 d1 ff 01 00 2f 00 00 00 b4 00" + " 00 00 00 00" * 3
    )
    assert tracker.process_green(plane).payload("main") == bytes.fromhex("01 06 28 33 28 17 00 04")
    tracker.set_next_turn(45)
    assert tracker.process_green(plane).payload("main") == bytes.fromhex("01 06 28 17 0f 00 01 04")


def test_manual_branch_example() -> None:
    # §5.7: manually selecting branch (40,23)-(15,0): map LEFT, tail (15,0).
    tracker = LineTracker(LineParams(manual_vector_select=True))
    plane = y_plane()
    tracker.process_green(plane)
    tracker.process_green(plane)
    tracker.set_vector(1)
    f = tracker.process_green(plane)
    assert f.primary.vector == Vector(15, 0, 40, 23, 1, 4)
    assert f.primary.point_map == 0x04


def test_l_corner_examples() -> None:
    # §4.4 C3: an L inside the border band becomes one line; near the top it stays two lines.
    plane = blank()
    slanted(plane, (37.5, 52), (37.5, 12), 16)
    bar(plane, 10, 39, 71.5)
    f = LineTracker().process_green(plane)
    assert [(v.x0, v.y0, v.x1, v.y1) for v in f.vectors] == [(37, 51, 71, 10)]
    assert f.intersections == ()
    plane = blank()
    slanted(plane, (37.5, 52), (37.5, 7.5), 16)
    bar(plane, 5, 39, 71.5)
    f = LineTracker().process_green(plane)
    assert [(v.x0, v.y0, v.x1, v.y1) for v in f.vectors] == [(37, 51, 38, 6), (38, 6, 71, 5)]
    assert f.intersections == (Intersection(38, 6, (Branch(1, -88), Branch(0, 178))),)


def test_barcode_example() -> None:
    # §6.1/§6.4: widths 8 8 8 20 20 8 8 from column 300 on rows 50..57: code 11 at (42, 27).
    plane = blank()
    col = 300
    for w, dark in zip((8, 8, 8, 20, 20, 8, 8), (1, 0, 1, 0, 1, 0, 1), strict=True):
        if dark:
            plane[50:58, col : col + w] = DARK
        col += w
    tracker = LineTracker()
    f0 = tracker.process_green(plane)
    assert tracker.hedges[50, : tracker.hcount[50]].tolist() == [
        0x8000 | 296,
        304,
        0x8000 | 312,
        320,
        0x8000 | 340,
        360,
        0x8000 | 368,
        376,
    ]
    assert f0.barcodes == (Barcode(42, 27, 2, 11),)
    assert f0.payload("main") == b""
    f1 = tracker.process_green(plane)
    assert f1.payload("main") == bytes.fromhex("04 04 2a 1b 00 0b")
    assert f1.payload("all") == bytes.fromhex("04 04 2a 1b 00 0b")
    assert tracker.process_green(plane).payload("main") == b""  # reported once in its life


@pytest.mark.parametrize("code", range(16))
def test_every_code(code: int) -> None:
    tracker = LineTracker()
    f = tracker.process_green(code_plane(code))
    assert [b.code for b in f.barcodes] == [code]
    assert f.vectors == ()  # the grid around the code is blanked


def test_payloads_decode() -> None:
    tracker = LineTracker()
    plane = y_plane()
    for _ in range(3):
        f = tracker.process_green(plane)
    for request in ("main", "all"):
        for mask in range(8):
            payload = f.payload(request, mask)
            reply = FeaturesReply._parse(payload)
            assert reply is not None
            if request == "all":
                assert reply.vectors == (f.vectors if mask & 1 else ())
                assert reply.intersections == (f.intersections if mask & 2 else ())
