"""Tests for FirmwareSignature, Params, the runtime box and the 64x64 LUT (against a plain triple loop)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import firmware_oracle as oracle
from pyxy.errors import ParameterError, ParameterTypeError, SignatureError
from pyxy.firmware import ColorCodeMode, FirmwareSignature, Params, build_lut, lut_index, runtime_boxes
from pyxy.firmware.signature import as_signature_tuple

ORANGE = FirmwareSignature(10351, 12371, 11360, -3883, -2867, -3374, rgb=0xDC5D37)
RED = FirmwareSignature(21983, 22481, 22232, 1441, 2979, 2210)
BLUE = FirmwareSignature(2555, 3955, 3254, 13341, 18671, 16006)


# --------------------------------------------------------------------------- FirmwareSignature


def test_signature_is_the_32_byte_little_endian_struct():
    data = ORANGE.to_bytes()
    assert len(data) == 32
    assert data[:4] == (10351).to_bytes(4, "little")
    assert data[12:16] == (-3883).to_bytes(4, "little", signed=True)
    assert data[24:28] == (0xDC5D37).to_bytes(4, "little")
    assert FirmwareSignature.from_bytes(data) == ORANGE


@given(st.tuples(*[st.integers(-(2**31), 2**31 - 1)] * 6, st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1)))
def test_signature_bytes_round_trip(fields):
    sig = FirmwareSignature(*fields)
    assert FirmwareSignature.from_bytes(sig.to_bytes()) == sig


def test_signature_validation_and_flags():
    assert not FirmwareSignature.unset().is_set
    assert FirmwareSignature(0, 0, 0, -5, 5, 0).is_set is False  # only u decides, as in generateLUT
    assert FirmwareSignature(0, 1, 0, 0, 0, 0).is_set
    assert FirmwareSignature(1, 2, 1, 1, 2, 1, type=1).is_color_code
    with pytest.raises(SignatureError, match="u_min"):
        FirmwareSignature(2**31, 0, 0, 0, 0, 0)
    with pytest.raises(SignatureError, match="rgb"):
        FirmwareSignature(0, 0, 0, 0, 0, 0, rgb=-1)
    with pytest.raises(SignatureError):
        FirmwareSignature(1.5, 0, 0, 0, 0, 0)
    with pytest.raises(SignatureError, match="32 bytes"):
        FirmwareSignature.from_bytes(b"\0" * 31)


def test_signature_collections():
    sigs = as_signature_tuple({2: RED})
    assert len(sigs) == 7
    assert sigs[1] == RED
    assert not sigs[0].is_set
    assert as_signature_tuple([ORANGE, None, BLUE])[2] == BLUE
    with pytest.raises(SignatureError, match=r"slot must be in 1\.\.7"):
        as_signature_tuple({8: RED})
    with pytest.raises(SignatureError, match="at most 7"):
        as_signature_tuple([RED] * 8)
    with pytest.raises(SignatureError, match="FirmwareSignature"):
        as_signature_tuple({1: "red"})
    with pytest.raises(SignatureError):
        as_signature_tuple("red")


# --------------------------------------------------------------------------- Params


def test_params_firmware_defaults():
    p = Params()
    assert p.signature_ranges == (3.0,) * 7
    assert p.min_brightness == float(np.float32(0.1))
    assert p.color_code_multiplier == float(np.float32(1.8))
    assert (p.max_blocks, p.max_blocks_per_signature, p.min_block_area) == (1000, 1000, 20)
    assert p.color_code_mode is ColorCodeMode.ENABLED
    assert p.teach_threshold == 2000
    assert p.effective_max_blocks == 100
    assert p.min_brightness_level == 76


@pytest.mark.parametrize(("miny", "level"), [(0.1, 76), (0.0, 1), (0.5, 382), (0.2, 153), (0.001, 1)])
def test_min_brightness_level(miny, level):
    # m_miny = 3*255*miny in float32, truncated; 0 becomes 1.
    assert Params(min_brightness=miny).min_brightness_level == level


def test_params_validation():
    assert Params(signature_ranges=2).signature_ranges == (2.0,) * 7
    with pytest.raises(ParameterError, match="7 numbers"):
        Params(signature_ranges=(1.0, 2.0))
    with pytest.raises(ParameterError, match=r"Signature 3 range"):
        Params(signature_ranges=(1, 1, float("nan"), 1, 1, 1, 1))
    with pytest.raises(ParameterTypeError):
        Params(min_brightness="0.1")
    with pytest.raises(ParameterError, match="min_brightness"):
        Params(min_brightness=2.0)
    with pytest.raises(ParameterError, match="color_code_mode"):
        Params(color_code_mode=4)
    with pytest.raises(ParameterError, match="max_blocks"):
        Params(max_blocks=70000)
    with pytest.raises(ParameterTypeError):
        Params(max_blocks=True)
    assert Params(color_code_mode=3).color_code_mode is ColorCodeMode.MIXED


# --------------------------------------------------------------------------- runtime box


def test_runtime_box_is_the_taught_box_scaled_about_its_mean():
    sig = FirmwareSignature(-1, 201, 100, -300, -100, -200)
    (box, *_) = runtime_boxes({1: sig}, Params(signature_ranges=3.0))
    assert tuple(box) == (100 - 303, 100 + 303, -200 - 300, -200 + 300)


def test_runtime_box_truncates_towards_zero():
    sig = FirmwareSignature(-3, 3, 0, -3, 3, 0)
    (box, *_) = runtime_boxes({1: sig}, Params(signature_ranges=0.5))
    assert tuple(box) == (-1, 1, -1, 1)  # -1.5 -> -1, not -2


def test_runtime_box_is_float32_arithmetic():
    # 2**24 + 1 is not a float32: the firmware's box edge is 2**24.
    sig = FirmwareSignature(-(2**24 + 1), 2**24 + 1, 0, -5, 5, 0)
    (box, *_) = runtime_boxes({1: sig}, Params(signature_ranges=1.0))
    assert tuple(box[:2]) == (-(2**24), 2**24)
    # 3.0 * 1.8 in float32 is 5.3999996, and 100 times that truncates to 539 (540 in double).
    sig = FirmwareSignature(-100, 100, 0, -100, 100, 0, type=1)
    (box, *_) = runtime_boxes({1: sig}, Params())
    assert tuple(box) == (-539, 539, -539, 539)


def test_runtime_box_saturates_like_the_arm_conversion():
    sig = FirmwareSignature(-(2**31), 2**31 - 1, 0, -1, 1, 0)
    (box, *_) = runtime_boxes({1: sig}, Params(signature_ranges=1000.0))
    assert tuple(box[:2]) == (-(2**31), 2**31 - 1)


def test_colour_code_multiplier_applies_to_colour_code_signatures_only():
    normal = FirmwareSignature(-10, 10, 0, -10, 10, 0)
    coded = FirmwareSignature(-10, 10, 0, -10, 10, 0, type=1)
    boxes = runtime_boxes({1: normal, 2: coded}, Params(signature_ranges=2.0, color_code_multiplier=1.5))
    assert tuple(boxes[0]) == (-20, 20, -20, 20)
    assert tuple(boxes[1]) == (-30, 30, -30, 30)
    assert tuple(boxes[2]) == (0, 0, 0, 0)  # an empty slot


# --------------------------------------------------------------------------- LUT


@pytest.mark.parametrize(
    ("sigs", "params"),
    [
        ({1: ORANGE, 2: RED, 3: BLUE}, Params()),
        ({2: ORANGE, 5: FirmwareSignature(-2000, 2000, 0, -2000, 2000, 0, type=1)}, Params(min_brightness=0.3)),
        (
            {1: FirmwareSignature(-8000, 8000, 0, -8000, 8000, 0), 2: ORANGE},
            Params(signature_ranges=(1.0, 11.0) + (3.0,) * 5),
        ),
        ({7: BLUE}, Params(min_brightness=0.0)),
    ],
)
def test_lut_equals_the_plain_loop(sigs, params):
    got = build_lut(sigs, params)
    assert got.dtype == np.uint8
    assert got.shape == (4096,)
    assert np.array_equal(got, oracle.lut(as_signature_tuple(sigs), params))


def test_lut_lowest_signature_wins_a_cell():
    wide = FirmwareSignature(-8000, 8000, 0, -8000, 8000, 0)
    alone = build_lut({2: ORANGE})
    both = build_lut({1: wide, 2: ORANGE})
    cells = np.flatnonzero(alone)
    assert len(cells) > 0
    assert (both[cells] == 1).all()
    # A box inside a lower slot's box never gets a cell at all.
    assert set(np.unique(build_lut({2: wide, 3: ORANGE})).tolist()) == {0, 2}


def test_lut_tests_are_strict_and_skip_dark_colours():
    # A box whose upper u edge is exactly the normalised u of grey-ish colours: none marked.
    sig = FirmwareSignature(-1, 0, 0, -1, 1, 0)  # unset? u_min=-1, so it is set
    params = Params(signature_ranges=1.0)
    lut = build_lut({1: sig}, params)
    # u must satisfy -1 < u < 0 and -1 < v < 1: only u = v = 0 fails strictly (u < 0), so nothing.
    assert not lut.any()
    # Dark colours never mark cells: with a floor of 382 only r+g+b >= 382 count.
    grey = FirmwareSignature(-100, 100, 0, -100, 100, 0)
    assert build_lut({1: grey}, Params(min_brightness=0.0))[lut_index(0, 0)] == 1
    assert build_lut({1: grey}, Params(min_brightness=1.0))[lut_index(0, 0)] == 0


def test_lut_skips_unset_signatures():
    assert not build_lut({1: FirmwareSignature(0, 0, 0, -5000, 5000, 0)}).any()
    assert not build_lut({}).any()


def test_lut_index():
    assert lut_index(0, 0) == 0
    assert lut_index(-1, -1) == (63 << 6) | 63
    assert lut_index(255, -256) == (31 << 6) | 32
    assert np.array_equal(lut_index(np.array([8, 16]), np.array([0, 0])), [1 << 6, 2 << 6])


@settings(max_examples=5)
@given(
    st.lists(
        st.tuples(st.integers(-30000, 30000), st.integers(1, 15000), st.integers(-30000, 30000), st.integers(1, 15000)),
        min_size=1,
        max_size=3,
    ),
    st.floats(0.2, 11.0),
    st.floats(0.0, 0.5),
)
def test_lut_equals_the_plain_loop_on_random_signatures(boxes, rng, miny):
    sigs = {
        i + 1: FirmwareSignature(u - du, u + du, u, v - dv, v + dv, v, type=i % 2)
        for i, (u, du, v, dv) in enumerate(boxes)
    }
    params = Params(signature_ranges=rng, min_brightness=miny)
    assert np.array_equal(build_lut(sigs, params), oracle.lut(as_signature_tuple(sigs), params))
