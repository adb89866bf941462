"""Pixy's block rules in the HS pipeline (``Pipeline(rules="pixy")``, :mod:`pyxy.rules`).

Three implementations are held together: the firmware mode's blob stage
(``pyxy.firmware.blobify_assembled``, the kernel both modes share), the HS
pipeline's stage (:func:`pyxy.rules.apply_rules`), and the plain-loop oracle
``naive.pixy_rules``. Hand-made frames show each rule; the frame-size scaling
is tested on frames and their 2x enlargements.
"""

from __future__ import annotations

import doctest
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import naive
import pyxy
from conftest import ASTRONAUT, DATA, load_rgb
from pyxy import firmware as fw
from pyxy import rules
from pyxy.firmware import ASSEMBLED_DTYPE, ColorCodeMode, FirmwareSignature, Params
from pyxy.rules import RuleLimits, apply_rules, rule_limits

# Every test here runs on each available kernel backend (numba, native).
pytestmark = pytest.mark.usefixtures("backend")

RED, GREEN, BLUE = (220, 10, 10), (20, 200, 30), (10, 20, 230)
SIGS = pyxy.SignatureSet(
    {
        1: pyxy.Signature(hue=(240, 10), saturation=(120, 255), label="red"),
        2: pyxy.Signature(hue=(60, 100), saturation=(100, 255), label="green"),
        3: pyxy.Signature(hue=(160, 180), saturation=(100, 255), label="blue"),
    }
)
ONE = {"min_run": 1, "min_area": 1, "max_blocks": None}
# A firmware signature per slot (the box does not matter: blobify_assembled gets blobs), colour-code ones of type 1.
BOX = FirmwareSignature(1000, 3000, 2000, -3000, -1000, -2000)
CC_BOX = FirmwareSignature(1000, 3000, 2000, -3000, -1000, -2000, type=1)


def frame_of(*boxes: tuple[tuple[int, int, int], int, int, int, int], size: tuple[int, int] = (320, 200)) -> np.ndarray:
    """A black frame with filled boxes ``(colour, left, top, right, bottom)``, edges inclusive."""
    frame = np.zeros((size[1], size[0], 3), np.uint8)
    for colour, left, top, right, bottom in boxes:
        frame[top : bottom + 1, left : right + 1] = colour
    return frame


def boxes(blocks) -> list[tuple[int, int, int, int, int]]:
    return sorted((b.signature, b.left, b.top, b.right, b.bottom) for b in blocks)


def pixy(frame: np.ndarray, sigs: pyxy.SignatureSet = SIGS, **opts) -> pyxy.Blocks:
    """Pipeline(rules="pixy"), checked against the plain-loop oracle."""
    opts = {**ONE, **opts}
    got = pyxy.Pipeline(sigs, rules="pixy", **opts).process(frame)
    assert list(got) == oracle(frame, sigs, **opts)
    return got


def as_dicts(raw: np.ndarray) -> list[dict]:
    return [{name: int(row[name]) for name in raw.dtype.names or ()} for row in raw]


def oracle(frame: np.ndarray, sigs: pyxy.SignatureSet, **opts) -> list[pyxy.Block]:
    """naive.process(rules="pixy"), on the kernel's exact blobs (checked against naive.blobs elsewhere)."""
    exact = pyxy.Pipeline(sigs, rules="exact", min_run=opts["min_run"], min_area=opts["min_area"]).find_blobs(frame)
    cc = frozenset(slot for slot, sig in sigs.enabled_items() if sig.color_code)
    per_sig, most = opts.get("max_blocks_per_signature"), opts.get("max_blocks")
    kept = naive.pixy_rules(
        as_dicts(exact), frame.shape[1], frame.shape[0], min_area=opts["min_area"], max_blocks_per_signature=per_sig,
        max_blocks=most, cc_signatures=cc,
    )  # fmt: skip
    return [naive.to_block(b) for b in naive.select(kept, opts["min_area"], most, per_sig)]


# --------------------------------------------------------------------------- the option


def test_the_default_is_pixy_and_the_option_is_checked() -> None:
    assert pyxy.Pipeline(SIGS).rules == "pixy"
    assert pyxy.Pipeline(SIGS, rules="exact").rules == "exact"
    assert "rules='pixy'" in repr(pyxy.Pipeline(SIGS))
    assert pyxy.RULES == ("pixy", "exact")
    with pytest.raises(pyxy.ParameterError, match="rules must be 'pixy' or 'exact', got 'firmware'"):
        pyxy.Pipeline(SIGS, rules="firmware")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="rules"):
        pyxy.Pipeline(SIGS, rules=1)  # type: ignore[arg-type]


def test_find_blobs_gives_the_exact_blobs_either_way() -> None:
    frame = frame_of((RED, 10, 10, 40, 30), (RED, 47, 10, 60, 30))
    for mode in ("pixy", "exact"):
        assert len(pyxy.Pipeline(SIGS, rules=mode).find_blobs(frame)) == 2  # type: ignore[arg-type]
    assert len(pyxy.Pipeline(SIGS).process(frame)) == 1


def test_module_doctests() -> None:
    assert doctest.testmod(rules).failed == 0


# --------------------------------------------------------------------------- each rule on hand-made frames


@pytest.mark.parametrize(("gap", "merged"), [(6, True), (7, True), (8, False), (9, False)])
def test_boxes_within_7_px_merge_and_8_px_apart_do_not(gap: int, merged: bool) -> None:
    # "7 px apart" as the firmware counts: left of one minus right of the other (6 empty columns between).
    a = (RED, 100, 50, 129, 69)
    b = (RED, 129 + gap, 52, 150 + gap, 67)
    got = pixy(frame_of(a, b))
    assert boxes(got) == (
        [(1, 100, 50, 150 + gap, 69)] if merged else [(1, 100, 50, 129, 69), (1, 129 + gap, 52, 150 + gap, 67)]
    )
    below = pixy(frame_of(a, (RED, 105, 69 + gap, 120, 80 + gap)))  # the same across rows
    assert len(below) == (1 if merged else 2)
    exact = pyxy.Pipeline(SIGS, rules="exact", **ONE).process(frame_of(a, b))
    assert len(exact) == 2


def test_a_merged_block_sums_its_parts() -> None:
    frame = frame_of((RED, 100, 50, 129, 69), (RED, 135, 52, 150, 67))
    (block,) = pixy(frame)
    ys, xs = np.nonzero(pyxy.classify(frame, SIGS) == 1)
    assert block.area == len(xs) == 30 * 20 + 16 * 16
    assert (block.cx, block.cy) == (pytest.approx(xs.mean()), pytest.approx(ys.mean()))
    assert block.density == block.area / (block.width * block.height)


def test_a_box_inside_another_of_a_different_signature_is_deleted() -> None:
    ring = [(GREEN, 100, 50, 199, 149), ((0, 0, 0), 110, 60, 189, 139)]  # a green frame around a hole
    inner = (RED, 140, 90, 159, 109)
    got = pixy(frame_of(*ring, inner))
    assert boxes(got) == [(2, 100, 50, 199, 149)]
    exact = pyxy.Pipeline(SIGS, rules="exact", **ONE).process(frame_of(*ring, inner))
    assert boxes(exact) == [(1, 140, 90, 159, 109), (2, 100, 50, 199, 149)]
    # Overlapping but not inside: both stay.
    assert len(pixy(frame_of(*ring, (RED, 180, 90, 220, 109)))) == 2


@pytest.mark.parametrize(("rows", "kept"), [(1, False), (2, False), (3, True), (4, True)])
def test_blobs_of_2_rows_or_fewer_are_dropped(rows: int, kept: bool) -> None:
    frame = frame_of((BLUE, 50, 20, 99, 19 + rows))
    assert len(pixy(frame)) == int(kept)
    assert len(pyxy.Pipeline(SIGS, rules="exact", **ONE).process(frame)) == 1


def test_a_chain_merges_only_on_a_second_pass() -> None:
    # combine2 reads a box's edges once per pass: B joins A (A's right grows to 85), but C is
    # compared with A's right as it was (59, 33 px away) until the next pass.
    a, b, c = (RED, 10, 50, 59, 69), (RED, 66, 50, 85, 69), (RED, 92, 50, 105, 69)
    (block,) = pixy(frame_of(a, b, c))
    assert (block.left, block.right, block.area) == (10, 105, 50 * 20 + 20 * 20 + 14 * 20)
    limits = rule_limits(320, 200)
    assert 92 - 59 > limits.merge_x  # C is not within reach of A's first box


def test_combine2_grows_one_side_as_the_firmware_does() -> None:
    # B, left of A and reaching below it, grows only A's left side: the box is not the union,
    # the area is the sum (so the density exceeds 1 here), as Pixy's box and pyxy's honest sums.
    a, b = (RED, 10, 50, 59, 69), (RED, 0, 60, 7, 89)
    (block,) = pixy(frame_of(a, b))
    assert (block.left, block.top, block.right, block.bottom) == (0, 50, 59, 69)
    assert block.area == 50 * 20 + 8 * 30
    assert block.density > 1


def test_signatures_merge_only_with_their_own() -> None:
    got = pixy(frame_of((RED, 10, 50, 59, 69), (GREEN, 63, 50, 80, 69)))
    assert len(got) == 2


def test_colour_code_patches_do_not_merge_and_codes_come_after_the_rules() -> None:
    cc = pyxy.SignatureSet(
        {
            1: pyxy.Signature(hue=(240, 10), saturation=(120, 255), color_code=True),
            2: pyxy.Signature(hue=(60, 100), saturation=(100, 255), color_code=True),
            3: pyxy.Signature(hue=(160, 180), saturation=(100, 255)),
        }
    )
    tag = frame_of((RED, 100, 50, 119, 69), (GREEN, 121, 50, 140, 69))
    (code,) = pyxy.Pipeline(cc, rules="pixy").process(tag)
    assert code.signature == 0o12
    # Two red patches 4 px apart: a normal signature would merge them; colour-code ones stay apart.
    two = pyxy.Pipeline(cc, rules="pixy", color_codes="disabled", **ONE).process(
        frame_of((RED, 100, 50, 119, 69), (RED, 124, 50, 143, 69))
    )
    assert len(two) == 2
    # A tag inside a blue box: its patches are deleted before codes are formed.
    boxed = frame_of(
        (BLUE, 80, 30, 170, 90), ((0, 0, 0), 90, 40, 160, 80), (RED, 100, 50, 119, 69), (GREEN, 121, 50, 140, 69)
    )
    assert [b.signature for b in pyxy.Pipeline(cc, rules="pixy").process(boxed)] == [3]
    assert sorted(b.signature for b in pyxy.Pipeline(cc, rules="exact").process(boxed)) == [3, 0o12]


def test_max_blocks_per_signature_counts_visited_blobs() -> None:
    # Largest first: the 2-row blob is visited (and skipped) and uses up the one place.
    frame = frame_of((RED, 10, 10, 109, 11), (RED, 10, 50, 29, 59))
    assert boxes(pixy(frame)) == [(1, 10, 50, 29, 59)]
    assert pixy(frame, max_blocks_per_signature=1) == pyxy.Blocks(np.empty(0, pyxy.blocks.BLOCK_DTYPE))


# --------------------------------------------------------------------------- scaling with the frame size


def test_the_limits_scale_with_the_frame_per_axis() -> None:
    assert rule_limits(320, 200) == RuleLimits(7, 7, 2)
    assert rule_limits(316, 208) == RuleLimits(7, 7, 2)  # Pixy2's frame: Pixy's own numbers
    assert rule_limits(640, 400) == RuleLimits(14, 14, 4)
    assert rule_limits(512, 512) == RuleLimits(11, 18, 5)
    assert rule_limits(1920, 1080) == RuleLimits(42, 38, 11)
    assert rule_limits(160, 100) == RuleLimits(4, 4, 1)  # 3.5 rounds up
    assert rule_limits(20, 10) == RuleLimits(0, 0, 0)
    assert rule_limits(640, 400).min_rows == 5
    with pytest.raises(pyxy.ParameterError, match="width"):
        rule_limits(0, 200)


@pytest.mark.parametrize(("gap", "merged"), [(14, True), (15, False)])
def test_the_merge_distance_at_640x400(gap: int, merged: bool) -> None:
    frame = frame_of((RED, 200, 100, 259, 139), (RED, 259 + gap, 104, 300 + gap, 135), size=(640, 400))
    assert len(pixy(frame)) == (1 if merged else 2)


@pytest.mark.parametrize(("rows", "kept"), [(4, False), (5, True)])
def test_the_row_rule_at_640x400(rows: int, kept: bool) -> None:
    assert len(pixy(frame_of((BLUE, 50, 20, 149, 19 + rows), size=(640, 400)))) == int(kept)


def test_the_roi_does_not_change_the_limits() -> None:
    frame = frame_of((RED, 100, 50, 129, 69), (RED, 137, 52, 150, 67))  # 8 px apart: two blocks at 320x200
    assert len(pyxy.Pipeline(SIGS, roi=(90, 40, 80, 40), **ONE).process(frame)) == 2


@st.composite
def rectangle_frames(draw: st.DrawFn, size: tuple[int, int] = (320, 200)) -> np.ndarray:
    """Up to 14 filled boxes of three colours crowded into the frame's top-left 120x80 (gaps near 7)."""
    items = []
    for _ in range(draw(st.integers(1, 14))):
        left, top = draw(st.integers(0, 110)), draw(st.integers(0, 70))
        right, bottom = left + draw(st.integers(0, 30)), top + draw(st.integers(0, 20))
        items.append((draw(st.sampled_from([RED, RED, GREEN, BLUE, (0, 0, 0)])), left, top, right, bottom))
    return frame_of(*items, size=size)


@settings(max_examples=60)
@given(rectangle_frames(), st.sampled_from([None, None, 1, 3]), st.sampled_from([None, None, 2, 5]))
def test_rules_equal_the_oracle_on_crowded_frames(frame: np.ndarray, per_sig: int | None, most: int | None) -> None:
    pixy(frame, max_blocks_per_signature=per_sig, max_blocks=most)


def test_blobs_are_collected_signature_by_signature_until_max_blocks() -> None:
    # As Pixy's "Max blocks": signature 1's blobs are collected first, so the
    # largest blob of all (signature 2) is never reached with room for 2.
    frame = frame_of((RED, 10, 10, 29, 29), (RED, 40, 10, 54, 24), (RED, 70, 10, 79, 19), (GREEN, 10, 60, 89, 99))
    assert boxes(pixy(frame, max_blocks=2)) == [(1, 10, 10, 29, 29), (1, 40, 10, 54, 24)]
    exact = pyxy.Pipeline(SIGS, rules="exact", min_run=1, min_area=1, max_blocks=2).process(frame)
    assert boxes(exact) == [(1, 10, 10, 29, 29), (2, 10, 60, 89, 99)]


@settings(max_examples=40)
@given(rectangle_frames())
def test_a_frame_enlarged_2x_gives_the_same_blocks_enlarged(frame: np.ndarray) -> None:
    big = np.ascontiguousarray(frame.repeat(2, axis=0).repeat(2, axis=1))
    small = pyxy.Pipeline(SIGS, **ONE).process(frame)
    large = pyxy.Pipeline(SIGS, **ONE).process(big)
    assert [
        (b.signature, 2 * b.left, 2 * b.top, 2 * b.right + 1, 2 * b.bottom + 1, 4 * (b.area or 0)) for b in small
    ] == [(b.signature, b.left, b.top, b.right, b.bottom, b.area) for b in large]


# --------------------------------------------------------------------------- the firmware's stage on the same boxes


def assembled_rows(raw: np.ndarray) -> np.ndarray:
    """HS blob records as the firmware's assembled blobs: by signature, largest first, ties by raster position."""
    order = np.lexsort((raw["first"], -raw["area"].astype(np.int64), raw["signature"]))
    out = np.empty(len(raw), ASSEMBLED_DTYPE)
    for name in ASSEMBLED_DTYPE.names or ():
        out[name] = raw[name][order]
    return out


def firmware_params(min_area: int, per_sig: int | None, most: int | None = None) -> Params:
    return Params(
        color_code_mode=ColorCodeMode.DISABLED,  # the HS pipeline forms its own colour codes after the rules
        min_block_area=min_area,
        max_blocks_per_signature=1000 if per_sig is None else per_sig,
        max_blocks=1000 if most is None else most,  # the firmware's buffer: at most 100 in any case
    )


def firmware_boxes(
    raw: np.ndarray, cc: frozenset[int], min_area: int, per_sig: int | None, most: int | None = None
) -> list[tuple[int, ...]]:
    sigs = {s: CC_BOX if s in cc else BOX for s in range(1, 8)}
    got = fw.blobify_assembled(assembled_rows(raw), sigs, firmware_params(min_area, per_sig, most))
    return [tuple(int(v) for v in row) for row in got.normal]


def hs_boxes(kept: np.ndarray) -> list[tuple[int, ...]]:
    return [tuple(int(r[name]) for name in ("signature", "left", "right", "top", "bottom")) for r in kept]


def block_boxes(blocks: pyxy.Blocks) -> list[tuple[int, ...]]:
    return sorted((b.signature, b.left, b.right, b.top, b.bottom) for b in blocks)


@st.composite
def box_records(draw: st.DrawFn) -> np.ndarray:
    """Blob records crowded into a small area, as the firmware's box-rule tests draw them, with areas and sums."""
    n = draw(st.integers(0, 60))
    raw = np.zeros(n, pyxy.RAW_BLOB_DTYPE)
    for i in range(n):
        left, top = draw(st.integers(0, 60)), draw(st.integers(0, 40))
        raw[i]["signature"] = draw(st.sampled_from([1, 1, 2, 3, 4]))
        raw[i]["left"], raw[i]["right"] = left, left + draw(st.integers(0, 20))
        raw[i]["top"], raw[i]["bottom"] = top, top + draw(st.integers(0, 20))
        raw[i]["area"] = draw(st.integers(1, 60))
        raw[i]["sum_x"], raw[i]["sum_y"] = draw(st.integers(0, 9999)), draw(st.integers(0, 9999))
        raw[i]["first"] = i  # distinct raster positions: the order is total
    return raw


@given(
    box_records(),
    st.sampled_from([frozenset(), frozenset({2, 3})]),
    st.integers(0, 30),
    st.sampled_from([None, 2]),
    st.sampled_from([None, None, 3, 20]),
)
def test_the_hs_stage_equals_the_firmware_stage_and_the_oracle_on_box_lists(
    raw: np.ndarray, cc: frozenset[int], min_area: int, per_sig: int | None, most: int | None
) -> None:
    kept = apply_rules(
        raw, (320, 200), cc_signatures=cc, min_area=min_area, max_blocks_per_signature=per_sig, max_blocks=most
    )
    assert hs_boxes(kept) == firmware_boxes(raw, cc, min_area, per_sig, most)
    want = naive.pixy_rules(
        as_dicts(raw), 320, 200, min_area=min_area, max_blocks_per_signature=per_sig, max_blocks=most, cc_signatures=cc
    )
    fields = ("signature", "left", "right", "top", "bottom", "area", "sum_x", "sum_y", "first")
    assert [tuple(int(r[f]) for f in fields) for r in kept] == [tuple(b[f] for f in fields) for b in want]


def test_the_hs_stage_equals_the_firmware_stage_on_the_firmware_modes_own_blobs() -> None:
    # The firmware pipeline's assembled blobs of the photograph, through both stages.
    image = load_rgb(ASTRONAUT)
    bayer = fw.mosaic(image)
    raw_frame = fw.teach_frame(bayer)
    sigs = {1: fw.teach_region(raw_frame, (60, 132, 8, 8)), 2: fw.teach_region(raw_frame, (0, 99, 8, 8))}
    sigs.update({3: fw.teach_region(raw_frame, (150, 40, 12, 12))})
    params = Params(color_code_mode=ColorCodeMode.DISABLED)
    pipeline = fw.Pipeline(sigs, params)
    assembled = fw.assembled_blobs(pipeline.qvals(bayer), sigs, params)
    assert len(assembled) > 20
    want = [tuple(int(v) for v in row) for row in fw.blobify_assembled(assembled, sigs, params).normal]
    assert want == [tuple(int(v) for v in row) for row in pipeline.process_bayer(bayer).normal]
    raw = np.zeros(len(assembled), pyxy.RAW_BLOB_DTYPE)
    for name in ASSEMBLED_DTYPE.names or ():
        raw[name] = assembled[name]
    raw["first"] = np.arange(len(raw))  # the firmware's visiting order, ties included
    assert hs_boxes(apply_rules(raw, (320, 200), min_area=params.min_block_area)) == want


WIDE = pyxy.SignatureSet(
    {
        1: pyxy.Signature(hue=(0, 30), saturation=(80, 255)),
        2: pyxy.Signature(hue=(140, 200), saturation=(30, 255)),
        3: pyxy.Signature(hue=(10, 40), saturation=(40, 255)),
    }
)


@pytest.mark.parametrize(
    ("name", "sigs"),
    [("astronaut", pyxy.sample.astronaut_signatures()), ("astronaut", WIDE), ("rocket", WIDE)],
    ids=["astronaut", "astronaut-wide", "rocket-wide"],
)
@pytest.mark.parametrize("min_run", [1, 2])
def test_the_pipeline_gives_the_firmware_stages_boxes_on_photographs(
    name: str, sigs: pyxy.SignatureSet, min_run: int
) -> None:
    photo = ASTRONAUT if name == "astronaut" else DATA / "rocket.jpg"
    frame = cv2.resize(load_rgb(photo), (320, 200), interpolation=cv2.INTER_AREA)
    raw = pyxy.Pipeline(sigs, rules="exact", min_run=min_run).find_blobs(frame)
    assert 10 < len(raw) <= 100  # the firmware collects at most 100
    blocks = pyxy.Pipeline(sigs, min_run=min_run, max_blocks=None).process(frame)
    assert block_boxes(blocks) == sorted(firmware_boxes(raw, frozenset(), 20, None))
    assert len(blocks) < len(raw)


@settings(max_examples=40)
@given(rectangle_frames())
def test_the_pipeline_gives_the_firmware_stages_boxes_on_synthetic_frames(frame: np.ndarray) -> None:
    raw = pyxy.Pipeline(SIGS, rules="exact", **ONE).find_blobs(frame)
    blocks = pyxy.Pipeline(SIGS, **ONE).process(frame)
    assert block_boxes(blocks) == sorted(firmware_boxes(raw, frozenset(), 1, None))


# --------------------------------------------------------------------------- apply_rules on its own


def test_apply_rules_refuses_what_the_kernel_never_makes() -> None:
    raw = np.zeros(1, pyxy.RAW_BLOB_DTYPE)
    raw["signature"], raw["right"], raw["bottom"], raw["area"] = 1, 4, 4, 25
    assert len(apply_rules(raw, (320, 200))) == 1
    assert len(apply_rules(raw[:0], (320, 200))) == 0
    for field, value, match in [
        ("signature", 0, "signatures 1..7"),
        ("signature", 0o12, "signatures 1..7"),
        ("left", 9, "left > right"),
    ]:
        bad = raw.copy()
        bad[field] = value
        with pytest.raises(pyxy.FrameError, match=match):
            apply_rules(bad, (320, 200))
    with pytest.raises(pyxy.FrameError, match="RAW_BLOB_DTYPE"):
        apply_rules(np.zeros(3), (320, 200))
    with pytest.raises(pyxy.ParameterError, match="frame_size"):
        apply_rules(raw, 320)  # type: ignore[arg-type]
    with pytest.raises(pyxy.ParameterError, match="height"):
        apply_rules(raw, (320, 0))
    with pytest.raises(pyxy.ParameterError, match="color_codes"):
        apply_rules(raw, (320, 200), color_codes="on")  # type: ignore[arg-type]
    strided = np.repeat(raw, 4)[::2]  # two equal boxes, not contiguous: the later one is deleted
    strided["first"] = 0, 1
    assert len(apply_rules(strided, (320, 200))) == 1


def test_the_benchmark_runs() -> None:
    """benchmarks/bench_rules.py end to end, one round, in a subprocess (it sets NUMBA_NUM_THREADS)."""
    script = Path(__file__).parent.parent / "benchmarks" / "bench_rules.py"
    proc = subprocess.run(
        [sys.executable, str(script), "--rounds", "1", "--sizes", "160x100", "--json"],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    records = [json.loads(line) for line in proc.stdout.splitlines()]
    assert records[0]["type"] == "machine"
    rows = [r for r in records if r["type"] == "rules"]
    assert len(rows) == 3
    assert all(r["pixy_blocks_per_frame"] <= r["exact_blocks_per_frame"] and r["stage_us"] > 0 for r in rows)
