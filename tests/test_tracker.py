"""pyxy.tracker: the assignment solver (pyxy._assignment) against scipy, Tracker behaviour, ``pyxy track --tracking``.

Hand-made block sequences check one behaviour each (ids, gate, crossing,
leaving the view, splits, merges, saturation, the id space); hypothesis
checks the invariants on random sequences; the 1000-frame synthetic videos
of ``benchmarks/bench_tracker.py`` (imported from there, so the benchmark
table and these tests count the same thing) check ID switches and
fragmentation, one of them through frames drawn with OpenCV and a real
Pipeline; the CLI tests run ``main([...])`` on a small MJPG video.
"""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment as scipy_lsa

import pyxy
from pyxy.tracker import DEFAULT_LOST_AFTER, INDEX_COUNT, Track, Tracker, linear_sum_assignment

_BENCH = Path(__file__).parent.parent / "benchmarks" / "bench_tracker.py"
_spec = importlib.util.spec_from_file_location("bench_tracker", _BENCH)
assert _spec is not None
assert _spec.loader is not None
bench = importlib.util.module_from_spec(_spec)
sys.modules["bench_tracker"] = bench
_spec.loader.exec_module(bench)

PIXY2_GATE = 0.1 * math.hypot(316, 208)


def block(x: int, y: int, w: int = 10, h: int = 10, sig: int = 1) -> pyxy.Block:
    return pyxy.Block(signature=sig, x=x, y=y, width=w, height=h)


def run(tracker: Tracker, frames: list[list[pyxy.Block]]) -> list[pyxy.Blocks]:
    return [tracker.update(f) for f in frames]


def ids(out: pyxy.Blocks) -> list[int | None]:
    return [b.index for b in out]


def index_at(out: pyxy.Blocks, x: int, y: int) -> int | None:
    """Index of the block centred at (x, y)."""
    (found,) = [b for b in out if (b.x, b.y) == (x, y)]
    return found.index


# --- the assignment solver -------------------------------------------------------------------------------------


SHAPES = [(0, 0), (0, 3), (3, 0), (1, 1), (1, 5), (5, 1), (4, 4), (3, 7), (7, 3), (10, 10), (6, 15), (15, 6)]


@pytest.mark.parametrize("shape", SHAPES)
def test_assignment_equals_scipy_on_random_real_matrices(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(sum(shape))
    for _ in range(25):
        cost = rng.normal(size=shape) * 100  # unique optimum almost surely: the pairs themselves must agree
        rows, cols = linear_sum_assignment(cost)
        want_rows, want_cols = scipy_lsa(cost)
        assert rows.tolist() == want_rows.tolist()
        assert cols.tolist() == want_cols.tolist()
        assert rows.dtype == np.int64
        assert cols.dtype == np.int64


@pytest.mark.parametrize("shape", SHAPES)
def test_assignment_has_scipys_optimum_on_matrices_with_ties_and_forbidden_pairs(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(1000 + sum(shape))
    for trial in range(40):
        cost = rng.integers(0, 4, shape).astype(np.float64)  # many equal optima
        if trial % 2:
            cost[rng.random(shape) < 0.3] = np.inf
        try:
            want_rows, want_cols = scipy_lsa(cost)
        except ValueError:
            with pytest.raises(pyxy.ParameterError, match="no complete assignment"):
                linear_sum_assignment(cost)
            continue
        rows, cols = linear_sum_assignment(cost)
        assert len(rows) == len(want_rows) == min(shape)
        assert cost[rows, cols].sum() == cost[want_rows, want_cols].sum()
        assert len(set(rows.tolist())) == len(rows)
        assert len(set(cols.tolist())) == len(cols)
        assert rows.tolist() == sorted(rows.tolist())


@given(
    st.integers(0, 7).flatmap(
        lambda n: st.integers(0, 7).flatmap(
            lambda m: st.lists(st.integers(-5, 5), min_size=n * m, max_size=n * m).map(
                lambda values: np.array(values, np.float64).reshape(n, m)
            )
        )
    )
)
def test_assignment_optimum_property(cost: np.ndarray) -> None:
    rows, cols = linear_sum_assignment(cost)
    want_rows, want_cols = scipy_lsa(cost)
    assert cost[rows, cols].sum() == cost[want_rows, want_cols].sum()
    assert len(rows) == min(cost.shape)


def test_assignment_accepts_lists_and_ints() -> None:
    rows, cols = linear_sum_assignment([[4, 1, 3], [2, 0, 5], [3, 2, 2]])
    assert (rows.tolist(), cols.tolist()) == ([0, 1, 2], [1, 0, 2])


@pytest.mark.parametrize(
    ("cost", "error", "match"),
    [
        ([1, 2, 3], pyxy.ParameterError, "2-D"),
        ([[1, np.nan]], pyxy.ParameterError, "NaN"),
        ([[1, -np.inf]], pyxy.ParameterError, "-inf"),
        ([[np.inf, np.inf]], pyxy.ParameterError, "no complete assignment"),
        ([["a", "b"]], pyxy.ParameterTypeError, "numbers"),
        (object(), pyxy.ParameterTypeError, "numbers"),
    ],
)
def test_assignment_rejects_bad_costs(cost: object, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        linear_sum_assignment(cost)


# --- ids, ages and outputs -------------------------------------------------------------------------------------


def test_new_blocks_get_ids_in_input_order_and_age_counts_frames_seen() -> None:
    tracker = Tracker(None)
    first = tracker.update([block(50, 50), block(200, 50), block(50, 150)])
    assert ids(first) == [0, 1, 2]
    assert [b.age for b in first] == [1, 1, 1]
    later = run(tracker, [[block(52, 50), block(198, 51), block(50, 152)]] * 3)[-1]
    assert ids(later) == [0, 1, 2]
    assert [b.age for b in later] == [4, 4, 4]


def test_output_is_the_input_with_index_and_age_filled() -> None:
    given_blocks = pyxy.Blocks.from_blocks(
        [pyxy.Block(signature=2, x=40, y=30, width=9, height=7, angle=0, area=50, cx=40.2, cy=29.5, index=77, age=9)]
    )
    before = given_blocks.array.copy()
    (out,) = Tracker(None).update(given_blocks)
    assert out == pyxy.Block(signature=2, x=40, y=30, width=9, height=7, area=50, cx=40.2, cy=29.5, index=0, age=1)
    assert list(given_blocks) == list(pyxy.Blocks(before))  # the input is not changed
    assert isinstance(Tracker(None).update([]), pyxy.Blocks)
    assert len(Tracker(None).update(pyxy.Blocks.from_blocks([]))) == 0


def test_age_saturates_at_255_like_pixy2() -> None:
    tracker = Tracker(None)
    ages = [tracker.update([block(100 + t % 2, 100)])[0].age for t in range(300)]
    assert ages[:255] == list(range(1, 256))
    assert ages[255:] == [255] * 45
    assert tracker.tracks[0].age == 255


def test_max_age_sets_the_saturation() -> None:
    tracker = Tracker(None, max_age=5)
    assert [tracker.update([block(100, 100)])[0].age for _ in range(8)] == [1, 2, 3, 4, 5, 5, 5, 5]


def test_ids_count_up_wrap_after_255_and_skip_remembered_ids() -> None:
    # lost_after=0: each object is forgotten the first frame it is missing.
    tracker = Tracker(None, lost_after=0, frame_size=(3000, 100), max_distance=5)
    # Object "keeper" stays at x=10 all along and holds id 0; a new far-away object every frame.
    got = [ids(tracker.update([block(10, 50), block(100 + 10 * t, 50)]))[1] for t in range(260)]
    assert got[:255] == list(range(1, 256))
    assert got[255:] == [1, 2, 3, 4, 5]  # wrapped, skipping 0 which the keeper still holds


def test_an_id_is_not_reused_while_remembered() -> None:
    tracker = Tracker(None, lost_after=3, max_distance=5, frame_size=(3000, 100))
    tracker.update([block(10, 50)])  # id 0
    for t in range(3):  # id 0 is lost but remembered: new objects never get it
        assert ids(tracker.update([block(500 + 50 * t, 50)])) == [t + 1]
    assert [(tr.index, tr.lost) for tr in tracker.tracks] == [(0, 3), (1, 2), (2, 1), (3, 0)]


def test_more_than_256_blocks_the_rest_are_untracked_and_lost_tracks_give_up_their_ids() -> None:
    frame_size = (2000, 2000)
    grid = [block(20 + 60 * (k % 30), 20 + 60 * (k // 30)) for k in range(300)]
    tracker = Tracker(None, frame_size=frame_size, max_distance=10)
    first = tracker.update(grid)
    assert ids(first)[:INDEX_COUNT] == list(range(INDEX_COUNT))
    assert ids(first)[INDEX_COUNT:] == [None] * (300 - INDEX_COUNT)
    assert [b.age for b in first][INDEX_COUNT:] == [None] * (300 - INDEX_COUNT)
    second = tracker.update(grid)
    assert ids(second) == ids(first)  # still no id free: all 256 are in view
    # Ten tracked objects vanish; ten new ones appear elsewhere and must take the lost tracks' ids.
    vanished = list(range(100, 110))
    newcomers = [block(1950, 20 + 60 * k) for k in range(10)]
    third = tracker.update([b for k, b in enumerate(grid[:INDEX_COUNT]) if k not in vanished] + newcomers)
    assert sorted(ids(third)[-10:]) == vanished  # type: ignore[type-var]
    assert len(set(ids(third))) == len(third)


def test_reset_forgets_everything() -> None:
    tracker = Tracker(None)
    run(tracker, [[block(10, 10), block(100, 100)]] * 3)
    tracker.reset()
    assert tracker.tracks == ()
    assert ids(tracker.update([block(100, 100)])) == [0]


def test_same_input_same_output() -> None:
    scenario = bench.scenarios(frames=200)["crowd"]
    a = run(Tracker(None), scenario.blocks)
    b = run(Tracker(None), scenario.blocks)
    assert [list(x) for x in a] == [list(y) for y in b]


def test_tracks_report_what_is_remembered() -> None:
    tracker = Tracker(None)
    run(tracker, [[block(100, 50, 12, 8)], [block(104, 52, 12, 8)]])
    (track,) = tracker.tracks
    assert isinstance(track, Track)
    assert (track.index, track.signature, track.x, track.y, track.width, track.height) == (0, 1, 104, 52, 12, 8)
    assert (track.vx, track.vy, track.age, track.lost, track.merged) == (4, 2, 2, 0, False)
    tracker.update([])
    assert tracker.tracks[0].lost == 1


# --- association: signature, gate, optimal assignment, motion ---------------------------------------------------


def test_association_is_per_signature() -> None:
    tracker = Tracker(None)
    tracker.update([block(100, 100, sig=1), block(130, 100, sig=2)])
    # The two objects swap places: position says swap, signature says not.
    out = tracker.update([block(130, 100, sig=1), block(100, 100, sig=2)])
    assert [(b.signature, b.index, b.age) for b in out] == [(1, 0, 2), (2, 1, 2)]


def test_colour_code_blocks_are_tracked_under_their_code() -> None:
    tracker = Tracker(None)
    code = pyxy.Block(signature=10, x=100, y=100, width=20, height=10, angle=45)
    tracker.update([code, block(100, 100)])
    out = tracker.update([pyxy.Block(signature=10, x=103, y=100, width=20, height=10, angle=50), block(101, 101)])
    assert [(b.signature, b.index, b.age, b.angle) for b in out] == [(10, 0, 2, 50), (1, 1, 2, 0)]


def test_default_gate_is_a_tenth_of_the_frame_diagonal() -> None:
    assert Tracker(None).max_distance == pytest.approx(PIXY2_GATE)
    assert pytest.approx(37.83, abs=0.01) == PIXY2_GATE
    assert Tracker(None, frame_size=(1280, 720)).max_distance == pytest.approx(146.86, abs=0.01)
    assert Tracker(None, max_distance=12.5).max_distance == 12.5
    sigs = pyxy.SignatureSet({1: bench.RED})
    tracker = Tracker(sigs)
    tracker.process(np.zeros((400, 640, 3), np.uint8))
    assert tracker.frame_size == (640, 400)
    assert tracker.max_distance == pytest.approx(0.1 * math.hypot(640, 400))


@pytest.mark.parametrize("gate", [10.0, 25.0])
def test_pairs_beyond_the_gate_are_never_matched(gate: float) -> None:
    tracker = Tracker(None, max_distance=gate, lost_after=0)
    tracker.update([block(100, 100)])
    # A jump of exactly the gate still matches (distance <= gate); anything farther does not.
    assert ids(tracker.update([block(100 + int(gate), 100)])) == [0]
    tracker.reset()
    tracker.update([block(100, 100)])
    far = tracker.update([block(100 + int(gate) + 1, 100)])
    assert ids(far) == [1]
    assert far[0].age == 1


def test_the_assignment_is_optimal_not_greedy() -> None:
    # Two objects at rest, 10 px apart, then both step 6 px right. Greedy nearest-first would pair
    # the right track with the left detection (4 px) and the left track with the right one (16 px):
    # 20 px in all, both ids swapped. The optimum pairs each with its own (6 + 6 = 12 px).
    tracker = Tracker(None, max_distance=20, size_weight=0)
    run(tracker, [[block(100, 50), block(110, 50)]] * 3)
    out = tracker.update([block(106, 50), block(116, 50)])
    assert index_at(out, 106, 50) == 0
    assert index_at(out, 116, 50) == 1


def test_a_lost_object_coasts_at_constant_velocity() -> None:
    tracker = Tracker(None, max_distance=15)
    for t in range(5):
        tracker.update([block(50 + 6 * t, 100)])
    for _ in range(6):  # hidden for 6 frames; it moves on 36 px meanwhile
        tracker.update([])
    back = tracker.update([block(50 + 6 * 11, 100)])
    assert ids(back) == [0]  # 36 px from where it was last seen, 0 px from the prediction
    assert back[0].age == 6


# --- crossing objects ------------------------------------------------------------------------------------------


def crossing(frames: int = 40, noise: float = 0.0, seed: int = 0) -> tuple[list[list[pyxy.Block]], list[tuple]]:
    """Two same-signature boxes crossing in an X, reported separately; truth positions per frame."""
    rng = np.random.default_rng(seed)
    sequence, truth = [], []
    for t in range(frames):
        a = (60 + 5 * t, 40 + 3 * t)
        b = (60 + 5 * t, 160 - 3 * t)
        sequence.append(
            [block(round(a[0] + rng.normal(0, noise)), round(a[1] + rng.normal(0, noise)), 14, 14),
             block(round(b[0] + rng.normal(0, noise)), round(b[1] + rng.normal(0, noise)), 14, 14)]
        )  # fmt: skip
        truth.append((a, b))
    return sequence, truth


@pytest.mark.parametrize("seed", range(5))
def test_crossing_objects_keep_their_ids(seed: int) -> None:
    sequence, truth = crossing(noise=0.7, seed=seed)
    out = run(Tracker(None, frame_size=(320, 200)), sequence)
    # Block 0 is always the one moving down, block 1 the one moving up; in frame 20 both are at the
    # same place and nothing can tell them apart, so only the frames around it are checked.
    apart = [t for t, (a, b) in enumerate(truth) if a != b]
    assert len(apart) == len(out) - 1
    assert all(ids(out[t]) == [0, 1] for t in apart)


def test_crossing_objects_that_merge_into_one_block_keep_their_ids() -> None:
    # As the camera sees it: while the boxes overlap they are one union block.
    frames = []
    for t in range(60):
        a, b = (80 + 3 * t, 100), (280 - 3 * t, 100)  # head-on along one row, 12-px boxes
        if abs(a[0] - b[0]) <= 12:
            left, right = min(a[0], b[0]) - 6, max(a[0], b[0]) + 5
            width = right - left + 1
            frames.append([pyxy.Block(signature=1, x=left + width // 2, y=100, width=width, height=12)])
        else:
            frames.append([block(a[0], 100, 12, 12), block(b[0], 100, 12, 12)])
    tracker = Tracker(None, frame_size=(360, 200))
    out = run(tracker, frames)
    merged_frames = [t for t, f in enumerate(frames) if len(f) == 1]
    assert len(merged_frames) == 4
    assert len({out[t][0].index for t in merged_frames}) == 1  # the merged block keeps one id all along
    after = out[-1]
    assert index_at(after, 80 + 3 * 59, 100) == 0  # the one moving right
    assert index_at(after, 280 - 3 * 59, 100) == 1


def render_discs(centres: list[tuple[float, float]], colours: list[int]) -> np.ndarray:
    frame = np.full((200, 320, 3), 24, np.uint8)
    for (x, y), sig in zip(centres, colours, strict=True):
        cv2.circle(frame, (round(x), round(y)), 9, bench.RENDER_COLOURS[sig], -1, cv2.LINE_8)
    return frame


@pytest.mark.parametrize("offset", [0, 8, 30])
def test_crossing_discs_in_rendered_frames_keep_their_ids(offset: int) -> None:
    # Two red discs (radius 9) cross head-on; offset 0: dead centre, they merge into one blob for
    # a few frames; 8: they merge while passing; 30: they pass clear. Wherever they are apart,
    # each disc's block must carry the index it started with.
    tracker = Tracker(pyxy.Pipeline(bench.RENDER_SIGNATURES, rules="exact"))
    apart_frames = 0
    for t in range(50):
        a = (40 + 5 * t, 100 - offset / 2)
        b = (280 - 5 * t, 100 + offset / 2)
        out = tracker.process(render_discs([a, b], [1, 1]))
        if math.dist(a, b) <= 20:
            continue
        apart_frames += 1
        assert len(out) == 2
        assert index_at(out, round(a[0]), round(a[1])) == 0, t
        assert index_at(out, round(b[0]), round(b[1])) == 1, t
    assert apart_frames >= 45


# --- leaving and re-entering the view ---------------------------------------------------------------------------


def leave_and_return(gone: int) -> list[list[pyxy.Block]]:
    """A box moving right at 5 px/frame leaves the 316-px view, stays out ``gone`` frames, comes back left."""
    frames = [[block(260 + 5 * t, 100)] for t in range(11)]  # x = 260 .. 310
    frames += [[] for _ in range(gone)]
    frames += [[block(310 - 5 * t, 100 + t)] for t in range(10)]  # back at the edge, moving left (and down)
    return frames


@pytest.mark.parametrize("gone", [1, 5, DEFAULT_LOST_AFTER])
def test_an_object_back_within_lost_after_frames_keeps_its_index(gone: int) -> None:
    out = run(Tracker(None), leave_and_return(gone))
    # Its prediction stops at the border (x = 315) where it left, so it is found where it comes back.
    assert {b.index for o in out for b in o} == {0}
    assert [o[0].age for o in out if o][-1] == 21


def test_an_object_back_after_more_than_lost_after_frames_is_new() -> None:
    out = run(Tracker(None), leave_and_return(DEFAULT_LOST_AFTER + 1))
    assert [o[0].index for o in out if o] == [0] * 11 + [1] * 10
    assert [o[0].age for o in out if o][11] == 1


def test_lost_after_zero_forgets_at_the_first_missing_frame() -> None:
    out = run(Tracker(None, lost_after=0), [[block(100, 100)], [], [block(100, 100)]])
    assert [ids(o) for o in out] == [[0], [], [1]]


@pytest.mark.parametrize("lost_after", [2, 20])
def test_lost_after_is_configurable(lost_after: int) -> None:
    for gone, same in ((lost_after, True), (lost_after + 1, False)):
        out = run(Tracker(None, lost_after=lost_after), [[block(100, 100)]] + [[]] * gone + [[block(101, 100)]])
        assert (out[-1][0].index == 0) is same


# --- splits and merges -----------------------------------------------------------------------------------------


SPLIT = [
    pyxy.Block(signature=1, x=97, y=100, width=14, height=20),
    pyxy.Block(signature=1, x=108, y=100, width=4, height=20),
]
WHOLE = [pyxy.Block(signature=1, x=100, y=100, width=20, height=20)]


@pytest.mark.parametrize(("joined", "piece_index"), [(5, 1), (DEFAULT_LOST_AFTER + 1, 1), (DEFAULT_LOST_AFTER + 2, 2)])
def test_split_the_larger_piece_keeps_the_index_and_the_joined_block_too(joined: int, piece_index: int) -> None:
    # A 20 x 20 ball at rest; a pole hides its columns 106..107, so it splits into 14 + 4 px pieces.
    tracker = Tracker(None)
    run(tracker, [WHOLE] * 5)
    assert [(b.index, b.age) for b in tracker.update(SPLIT)] == [(0, 6), (1, 1)]
    rejoined = run(tracker, [WHOLE] * joined)
    assert [[(b.index, b.age) for b in r] for r in rejoined] == [[(0, 7 + k)] for k in range(joined)]
    # The piece's track, seen once, is merged into the ball for one frame (as long as it was seen),
    # then missed: it keeps its index for lost_after more frames, then the next piece is new.
    again = tracker.update(SPLIT)
    assert [b.index for b in again] == [0, piece_index]
    assert again[1].age == (2 if piece_index == 1 else 1)


def union(*parts: pyxy.Block) -> list[pyxy.Block]:
    """What the camera reports for same-signature boxes: one block per group of touching boxes."""
    boxes = [(b.signature, b.left, b.top, b.right, b.bottom) for b in parts]
    out = []
    for sig, left, top, right, bottom in bench.merge_overlapping(boxes):
        w, h = right - left + 1, bottom - top + 1
        out.append(pyxy.Block(signature=sig, x=left + w // 2, y=top + h // 2, width=w, height=h))
    return out


def test_two_objects_that_merge_for_long_get_their_ids_back_when_they_part() -> None:
    # A slow and a fast box on one row: the fast one catches up and overtakes. They are one block for
    # about 50 frames (five times lost_after); the tracks held inside it coast on their own speeds.
    frames = [union(block(100 + 2 * t, 100, 16, 12), block(40 + round(2.5 * t), 100, 16, 12)) for t in range(220)]
    together = [t for t, f in enumerate(frames) if len(f) == 1]
    assert len(together) >= 5 * DEFAULT_LOST_AFTER
    assert together == list(range(together[0], together[-1] + 1))
    tracker = Tracker(None, frame_size=(640, 200))
    out = run(tracker, frames)
    slow_id, fast_id = ids(out[0])
    assert len({out[t][0].index for t in together}) == 1  # the merged block's index stays put
    for t in [*range(together[0]), *range(together[-1] + 1, 220)]:
        assert index_at(out[t], 100 + 2 * t, 100) == slow_id
        assert index_at(out[t], 40 + round(2.5 * t), 100) == fast_id


def test_a_merge_is_remembered_for_at_most_as_long_as_the_object_was_seen() -> None:
    # Seen for 3 frames, then hidden in its neighbour's block: merged for 3 frames, then missed,
    # forgotten after lost_after more.
    tracker = Tracker(None, lost_after=2)
    run(tracker, [[block(100, 100, 20, 20), block(100, 125, 12, 12)]] * 3)  # rows 90..109 and 119..130
    merged_block = block(100, 110, 20, 41)  # rows 90..130, both objects: it fits track 0 better
    states = []
    for _ in range(7):
        tracker.update([merged_block])
        states.append([(t.index, t.lost, t.merged) for t in tracker.tracks])
    hidden = [s[1] if len(s) > 1 else None for s in states]
    assert hidden == [(1, 1, True), (1, 2, True), (1, 3, True), (1, 4, False), (1, 5, False), None, None]


def test_a_merged_block_does_not_drag_the_holders_velocity() -> None:
    # Head-on merge: the union stays put while both objects move; after they part each continues.
    frames = []
    for t in range(40):
        a, b = 100 + 4 * t, 260 - 4 * t
        if abs(a - b) < 14:
            frames.append([pyxy.Block(signature=1, x=(a + b) // 2, y=100, width=abs(a - b) + 12, height=12)])
        else:
            frames.append([block(a, 100, 12, 12), block(b, 100, 12, 12)])
    tracker = Tracker(None, frame_size=(400, 200))
    out = run(tracker, frames)
    assert index_at(out[-1], 100 + 4 * 39, 100) == 0
    assert index_at(out[-1], 260 - 4 * 39, 100) == 1
    assert [t.vx for t in tracker.tracks] == pytest.approx([4, -4], abs=0.5)


# --- hypothesis: invariants ------------------------------------------------------------------------------------


block_lists = st.lists(
    st.builds(
        block,
        x=st.integers(0, 315),
        y=st.integers(0, 207),
        w=st.integers(1, 40),
        h=st.integers(1, 40),
        sig=st.integers(1, 3),
    ),
    max_size=8,
)


@given(
    frames=st.lists(block_lists, min_size=1, max_size=15),
    max_age=st.integers(1, 12),
    lost_after=st.integers(0, 4),
    max_distance=st.none() | st.floats(1, 200),
)
def test_invariants_on_random_block_sequences(
    frames: list[list[pyxy.Block]], max_age: int, lost_after: int, max_distance: float | None
) -> None:
    tracker = Tracker(None, max_age=max_age, lost_after=lost_after, max_distance=max_distance)
    appearances: dict[int, int] = {}
    for given_blocks in frames:
        out = tracker.update(given_blocks)
        # the same blocks, in the same order
        assert [(b.signature, b.x, b.y, b.width, b.height) for b in out] == [
            (b.signature, b.x, b.y, b.width, b.height) for b in given_blocks
        ]
        # ids unique within a frame, in 0..255; fewer than 256 ids were ever needed, so all are set
        frame_ids = ids(out)
        assert len(set(frame_ids)) == len(frame_ids)
        assert all(i is not None and 0 <= i < INDEX_COUNT for i in frame_ids)
        # fewer than 256 ids handed out: an index is one track for ever, and its age counts its frames
        for b in out:
            assert b.index is not None
            appearances[b.index] = appearances.get(b.index, 0) + 1
            assert b.age == min(appearances[b.index], max_age)
        assert {t.index for t in tracker.tracks} >= set(frame_ids)


@st.composite
def slow_walks(draw: st.DrawFn) -> tuple[float, list[list[pyxy.Block]]]:
    """Up to 3 objects (two of one signature, far apart) each moving less than half the gate per frame."""
    gate = draw(st.floats(6, 40))
    n_frames = draw(st.integers(2, 30))
    bands = [(1, 100), (1, 1900), (2, 1000)][: draw(st.integers(1, 3))]  # y bands 900+ px apart
    start = [draw(st.integers(300, 1700)) for _ in bands]
    tracks = []
    for (sig, y0), x0 in zip(bands, start, strict=True):
        x, y = float(x0), float(y0)
        path = []
        for _ in range(n_frames):
            path.append(block(round(x), round(y), draw(st.integers(2, 60)), draw(st.integers(2, 60)), sig))
            # step of length < gate / 2 after rounding
            angle = draw(st.floats(0, 2 * math.pi))
            length = draw(st.floats(0, gate / 2 - 1.5))
            x, y = x + length * math.cos(angle), y + length * math.sin(angle)
        tracks.append(path)
    frames = [[path[t] for path in tracks] for t in range(n_frames)]
    return gate, frames


@given(slow_walks())
def test_index_is_stable_while_an_object_moves_less_than_half_the_gate(case: tuple[float, list]) -> None:
    # Constant-velocity prediction is off by at most |step| + |velocity| < gate when every step is < gate / 2.
    gate, frames = case
    tracker = Tracker(None, max_distance=gate, frame_size=(2000, 2000))
    out = run(tracker, frames)
    n = len(frames[0])
    assert all(ids(o) == list(range(n)) for o in out)
    assert [o[0].age for o in out] == list(range(1, len(out) + 1))


# --- argument checks -------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("options", "error", "name"),
    [
        ({"max_distance": 0}, pyxy.ParameterError, "max_distance"),
        ({"max_distance": -3.0}, pyxy.ParameterError, "max_distance"),
        ({"max_distance": math.nan}, pyxy.ParameterError, "max_distance"),
        ({"max_distance": math.inf}, pyxy.ParameterError, "max_distance"),
        ({"max_distance": "10"}, pyxy.ParameterTypeError, "max_distance"),
        ({"max_distance": True}, pyxy.ParameterTypeError, "max_distance"),
        ({"max_age": 0}, pyxy.ParameterError, "max_age"),
        ({"max_age": 2.5}, pyxy.ParameterTypeError, "max_age"),
        ({"lost_after": -1}, pyxy.ParameterError, "lost_after"),
        ({"lost_after": None}, pyxy.ParameterTypeError, "lost_after"),
        ({"size_weight": -0.1}, pyxy.ParameterError, "size_weight"),
        ({"size_weight": "1"}, pyxy.ParameterTypeError, "size_weight"),
        ({"frame_size": (0, 208)}, pyxy.ParameterError, "frame_size width"),
        ({"frame_size": (316, -1)}, pyxy.ParameterError, "frame_size height"),
        ({"frame_size": "316x208"}, pyxy.ParameterTypeError, "frame_size"),
        ({"frame_size": (316, 208, 3)}, pyxy.ParameterTypeError, "frame_size"),
    ],
)
def test_bad_options_raise_errors_naming_the_argument(options: dict, error: type[Exception], name: str) -> None:
    with pytest.raises(error, match=name):
        Tracker(None, **options)


def test_option_errors_are_also_builtin_errors() -> None:
    with pytest.raises(ValueError, match="max_distance"):
        Tracker(None, max_distance=-1)
    with pytest.raises(TypeError, match="max_age"):
        Tracker(None, max_age="255")


def test_bad_pipeline_or_signatures() -> None:
    with pytest.raises(pyxy.SignatureError, match="pipeline_or_signatures"):
        Tracker(5)


@pytest.mark.parametrize("bad", [5, "blocks", b"\x00", [1, 2], [block(1, 1), "x"], None])
def test_update_rejects_what_is_not_blocks(bad: object) -> None:
    with pytest.raises(pyxy.ParameterTypeError, match="blocks"):
        Tracker(None).update(bad)  # type: ignore[arg-type]


def test_process_needs_a_pipeline_and_a_frame() -> None:
    with pytest.raises(pyxy.ParameterError, match="pipeline_or_signatures=None"):
        Tracker(None).process(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(pyxy.FrameError, match="frame"):
        Tracker(pyxy.SignatureSet({1: bench.RED})).process(np.zeros((10, 10), np.uint8))


def test_tracker_uses_the_given_pipeline_or_builds_one() -> None:
    pipeline = pyxy.Pipeline(bench.RENDER_SIGNATURES, min_area=5, rules="exact")
    assert Tracker(pipeline).pipeline is pipeline
    built = Tracker(bench.RENDER_SIGNATURES).pipeline
    assert isinstance(built, pyxy.Pipeline)
    assert built.signatures == bench.RENDER_SIGNATURES
    assert Tracker(None).pipeline is None
    assert "Tracker(None, max_distance=None, max_age=255, lost_after=10" in repr(Tracker(None))


# --- the MOT counter and the 1000-frame videos ----------------------------------------------------------------


def test_mot_counter_counts_switches_and_fragmentation() -> None:
    counter = bench.MotCounter(lost_after=2)
    box = (50.0, 50.0, 10.0, 10.0)
    tracked = [[0], [0], [], [0], [3], [], [], [], [], [7]]  # index reported for the object, [] = missed
    for frame in tracked:
        counter.frame({0: box}, [pyxy.Block(signature=1, x=50, y=50, width=10, height=10, index=i) for i in frame])
    r = counter.result
    assert (r.truth_boxes, r.matched) == (10, 5)
    assert r.id_switches == 2  # 0 -> 3, 3 -> 7
    assert r.renewed == 1  # 3 -> 7 after 5 missed frames (> lost_after = 2)
    assert r.fragmentations == 2  # resumed after frame 2 and after frames 5-8
    assert r.ids_per_object == 3


def test_mot_counter_keeps_a_merged_block_with_the_object_whose_index_it_carries() -> None:
    counter = bench.MotCounter()
    a, b = (40.0, 50.0, 12.0, 12.0), (52.0, 50.0, 12.0, 12.0)
    counter.frame({0: a, 1: b}, [pyxy.Block(signature=1, x=40, y=50, width=12, height=12, index=0),
                                 pyxy.Block(signature=1, x=52, y=50, width=12, height=12, index=1)])  # fmt: skip
    union = pyxy.Block(signature=1, x=46, y=50, width=24, height=12, index=0)
    counter.frame({0: a, 1: b}, [union])
    assert counter.result.id_switches == 0
    assert counter.result.matched == 3


#: Upper bounds on (ID switches that are tracker mistakes, all ID switches) per 1000-frame video, as measured
#: (see the benchmark's table). Renewals after an absence longer than lost_after are by design.
EXPECTED = {
    "bounce": (0, 0),
    "crowd": (19, 22),
    "dropout": (0, 0),
    "leave": (3, 11),
    "frames": (0, 0),
    "frames-leave": (0, 7),
}


@pytest.fixture(scope="module")
def videos() -> dict[str, object]:
    return bench.scenarios(frames=1000, seed=6)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_thousand_frame_videos_id_switches_and_fragmentation(name: str, videos: dict) -> None:
    result = bench.run(videos[name])
    mot = result.mot
    mistakes, switches = EXPECTED[name]
    assert mot.id_switches - mot.renewed <= mistakes
    assert mot.id_switches <= switches
    assert mot.matched >= 0.9 * mot.truth_boxes
    assert mot.fragmentations <= mot.truth_boxes // 25
    for out in result.tracked:
        frame_ids = ids(out)
        assert len(set(frame_ids)) == len(frame_ids)


def test_thousand_rendered_frames_through_tracker_process(videos: dict) -> None:
    # The "frames" video, this time through Tracker.process: cv2 drawing -> Pipeline -> Tracker.
    scenario = videos["frames"]
    tracker = Tracker(pyxy.Pipeline(bench.RENDER_SIGNATURES, rules="exact"))
    counter = bench.MotCounter()
    for t in range(scenario.frames):
        out = tracker.process(scenario.render(t))
        counter.frame(scenario.truth[t], out)
    assert tracker.frame_size == (320, 200)
    assert counter.result.id_switches == 0
    assert counter.result.ids_per_object == 1.0
    assert counter.result.matched >= 0.98 * counter.result.truth_boxes


# --- pyxy track --tracking -------------------------------------------------------------------------------------


@pytest.fixture
def crossing_video(tmp_path: Path) -> Path:
    """A 30-frame MJPG AVI: two red discs pass each other, touching (one blob) around frame 20."""
    path = tmp_path / "cross.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 25.0, (320, 200))
    assert writer.isOpened()
    for t in range(30):
        writer.write(cv2.cvtColor(render_discs([(40 + 6 * t, 90), (280 - 6 * t, 110)], [1, 1]), cv2.COLOR_RGB2BGR))
    writer.release()
    return path


@pytest.fixture
def render_signatures(tmp_path: Path) -> Path:
    path = tmp_path / "sigs.json"
    bench.RENDER_SIGNATURES.save(path)
    return path


def test_cli_track_tracking_json_carries_stable_index_and_age(
    crossing_video: Path, render_signatures: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pyxy.cli import main

    assert main(["track", str(crossing_video), "--signatures", str(render_signatures), "--tracking", "--json"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    blocks = [r for r in records if r["type"] == "block"]
    assert blocks
    assert all(isinstance(r["index"], int) and isinstance(r["age"], int) for r in blocks)
    upper = [r for r in blocks if abs(r["y"] - 90) <= 2]
    lower = [r for r in blocks if abs(r["y"] - 110) <= 2]
    assert len(upper) >= 25
    assert len(lower) >= 25
    assert len({r["index"] for r in upper}) == 1  # one index each, all along (they touch around frame 20)
    assert len({r["index"] for r in lower}) == 1
    assert {r["index"] for r in upper + lower} == {0, 1}
    assert [r["age"] for r in upper] == sorted(r["age"] for r in upper)
    assert [r["age"] for r in lower] == sorted(r["age"] for r in lower)
    (summary,) = [r for r in records if r["type"] == "summary"]
    assert summary["tracking_indices"] == 2


def test_cli_track_tracking_table_and_trails_video(
    crossing_video: Path, render_signatures: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pyxy.cli import main

    out = tmp_path / "trails.avi"
    args = ["track", str(crossing_video), "--signatures", str(render_signatures), "--tracking", "--out", str(out)]
    assert main([*args, "--rules", "exact"]) == 0  # the tracker on the exact blobs (the discs meet)
    captured = capsys.readouterr()
    header, *rows = captured.out.splitlines()
    assert header.split()[-2:] == ["index", "age"]
    assert rows[0].split()[-2:] == ["0", "1"]
    assert sorted(row.split()[-1] for row in rows[-2:]) == ["29", "30"]  # one was hidden in the merged blob once
    assert "2 tracking indices" in captured.err
    assert "pipeline and tracker" in captured.err
    capture = cv2.VideoCapture(str(out))
    frames = 0
    while capture.read()[0]:
        frames += 1
    capture.release()
    assert frames == 30


def test_cli_track_without_tracking_has_no_index(
    crossing_video: Path, render_signatures: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pyxy.cli import main

    assert main(["track", str(crossing_video), "--signatures", str(render_signatures), "--json", "--frames", "3"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert all("index" not in r for r in records)


def test_cli_track_tracking_on_an_image(
    render_signatures: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pyxy.cli import main

    image = tmp_path / "discs.png"
    assert cv2.imwrite(str(image), cv2.cvtColor(render_discs([(60, 60), (200, 120)], [1, 2]), cv2.COLOR_RGB2BGR))
    out = tmp_path / "boxes.png"
    assert main(["track", str(image), "--signatures", str(render_signatures), "--tracking", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2].split()[-2:] == ["index", "age"]
    assert [line.split()[-2:] for line in lines[3:]] == [["0", "1"], ["1", "1"]]
    assert cv2.imread(str(out)) is not None


def test_tracked_blocks_go_through_the_pixy2_encoder_with_their_index_and_age() -> None:
    from pyxy.protocol import pixy2

    tracker = Tracker(None)
    for t in range(300):  # ages saturate at 255, which is what one wire byte holds
        out = tracker.update([block(100 + t % 3, 80, 20, 10), block(200, 150, 8, 8, sig=2)])
    reply = pixy2.BlocksReply.from_blocks(out)
    (decoded,) = pixy2.decode(pixy2.encode(reply))
    assert [(b.signature, b.x, b.y, b.index, b.age) for b in decoded.blocks] == [
        (1, 102, 80, 0, 255),
        (2, 200, 150, 1, 255),
    ]
