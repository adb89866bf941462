"""Signature and SignatureSet behaviour, and how Pipeline holds them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import naive
import pyxy

S = pyxy.Signature
RED = S(hue=(240, 10), saturation=(120, 255), label="red")
WARM = S(hue=(0, 40), saturation=(100, 255), label="warm")
GREEN = S(hue=(60, 100), saturation=(100, 255), label="green")
RGB_RED, RGB_ORANGE, RGB_GREEN = (220, 10, 10), (255, 128, 0), (20, 200, 30)


def swatches(*colours: tuple[int, int, int], size: int = 6) -> np.ndarray:
    """A frame of side-by-side size x size squares."""
    return np.concatenate([np.full((size, size, 3), c, np.uint8) for c in colours], axis=1)


# --- Signature ------------------------------------------------------------------------------


def test_signature_defaults_and_normalisation() -> None:
    sig = S(hue=[250, 5], saturation=[10, 200])
    assert sig.hue == (250, 5)
    assert sig.saturation == (10, 200)
    assert sig.value == (0, 255)
    assert sig.label == ""
    assert sig.wraps
    assert not S(hue=(5, 250), saturation=(0, 255)).wraps
    assert not S(hue=(7, 7), saturation=(0, 255)).wraps


def test_signature_equality_and_hash() -> None:
    a = S(hue=(240, 10), saturation=(120, 255), label="red")
    b = S(hue=[240, 10], saturation=(120, 255), value=(0, 255), label="red")
    assert a == b
    assert hash(a) == hash(b)
    assert a != S(hue=(240, 10), saturation=(120, 255), label="crimson")
    assert a != S(hue=(240, 11), saturation=(120, 255), label="red")
    assert a != S(hue=(240, 10), saturation=(120, 255), value=(1, 255), label="red")
    assert len({a, b}) == 1


def test_signature_is_immutable() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        RED.hue = (0, 1)  # type: ignore[misc]
    assert RED.hue == (240, 10)


@pytest.mark.parametrize(
    "sig",
    [
        RED,
        WARM,
        S(hue=(255, 0), saturation=(0, 0), value=(255, 255)),
        S(hue=(1, 0), saturation=(5, 250), value=(20, 30)),
        S(hue=(128, 128), saturation=(0, 255)),
    ],
    ids=repr,
)
def test_accepts_every_level(sig: pyxy.Signature) -> None:
    s_mid = (sig.saturation[0] + sig.saturation[1]) // 2
    v_mid = (sig.value[0] + sig.value[1]) // 2
    h_in = sig.hue[0]
    for level in range(256):
        assert sig.accepts(level, s_mid, v_mid) == naive.in_range(level, *sig.hue, cyclic=True)
        assert sig.accepts(h_in, level, v_mid) == naive.in_range(level, *sig.saturation)
        assert sig.accepts(h_in, s_mid, level) == naive.in_range(level, *sig.value)


def test_accepts_is_inclusive_and_wraps() -> None:
    assert RED.accepts(240, 120, 0)
    assert RED.accepts(10, 255, 255)
    assert RED.accepts(0, 200, 100)
    assert RED.accepts(255, 200, 100)
    assert not RED.accepts(239, 200, 100)
    assert not RED.accepts(11, 200, 100)
    assert not RED.accepts(128, 200, 100)
    assert not RED.accepts(0, 119, 100)


levels = st.tuples(st.integers(0, 255), st.integers(0, 255)).map(sorted)


@given(
    hue=st.tuples(st.integers(0, 255), st.integers(0, 255)),
    saturation=levels,
    value=levels,
    slot=st.integers(1, 7),
    hsv=st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255)),
)
def test_accepts_agrees_with_class_tables(hue, saturation, value, slot, hsv) -> None:
    sig = S(hue=hue, saturation=saturation, value=value)
    h_table, s_table, v_table = pyxy.class_tables(pyxy.SignatureSet({slot: sig}))
    h, s, v = hsv
    bits = int(h_table[h]) & int(s_table[s]) & int(v_table[v])
    assert sig.accepts(h, s, v) == (bits == 1 << (slot - 1))
    assert bits in (0, 1 << (slot - 1))


# --- SignatureSet --------------------------------------------------------------------------


def test_iteration_is_in_slot_order() -> None:
    sigs = pyxy.SignatureSet({5: RED, 2: WARM})
    sigs[7] = GREEN
    sigs[1] = GREEN
    assert list(sigs) == [1, 2, 5, 7]
    assert list(sigs.keys()) == [1, 2, 5, 7]
    assert list(sigs.values()) == [GREEN, WARM, RED, GREEN]
    assert list(sigs.items()) == [(1, GREEN), (2, WARM), (5, RED), (7, GREEN)]
    assert [slot for slot, _ in sigs.enabled_items()] == [1, 2, 5, 7]
    assert len(sigs) == 4
    assert 5 in sigs
    assert 3 not in sigs
    del sigs[2]
    assert list(sigs) == [1, 5, 7]
    with pytest.raises(KeyError):
        sigs[2]


def test_empty_set() -> None:
    sigs = pyxy.SignatureSet()
    assert len(sigs) == 0
    assert list(sigs) == []
    assert sigs.enabled_items() == []
    assert pyxy.SignatureSet(None) == sigs


def test_replacing_a_slot() -> None:
    sigs = pyxy.SignatureSet({3: RED})
    sigs[3] = GREEN
    assert sigs[3] == GREEN
    assert len(sigs) == 1


def test_enable_and_disable() -> None:
    sigs = pyxy.SignatureSet({1: RED, 2: GREEN})
    assert sigs.is_enabled(1)
    assert sigs.is_enabled(2)
    assert not sigs.is_enabled(3)
    sigs.disable(1)
    assert not sigs.is_enabled(1)
    assert 1 in sigs  # kept, just not tracked
    assert sigs.enabled_items() == [(2, GREEN)]
    sigs.enable(1)
    assert sigs.is_enabled(1)
    sigs.enable(2, False)
    assert sigs.enabled_items() == [(1, RED)]


def test_deleting_a_disabled_slot_forgets_that_it_was_disabled() -> None:
    sigs = pyxy.SignatureSet({1: RED})
    sigs.disable(1)
    del sigs[1]
    sigs[1] = RED
    assert sigs.is_enabled(1)


def test_disabled_signatures_are_not_classified() -> None:
    frame = swatches(RGB_RED, RGB_ORANGE, RGB_GREEN)
    sigs = pyxy.SignatureSet({1: WARM, 2: RED, 3: GREEN})
    # Red lies in both WARM (slot 1) and RED (slot 2): slot 1 wins while enabled.
    assert pyxy.classify(frame, sigs)[0, ::6].tolist() == [1, 1, 3]
    sigs.disable(1)
    assert pyxy.classify(frame, sigs)[0, ::6].tolist() == [2, 0, 3]
    sigs.disable(2)
    sigs.disable(3)
    assert not pyxy.classify(frame, sigs).any()
    sigs.enable(1)
    assert pyxy.classify(frame, sigs)[0, ::6].tolist() == [1, 1, 0]


def test_disabled_signatures_give_no_blocks() -> None:
    frame = swatches(RGB_RED, RGB_ORANGE, RGB_GREEN)
    sigs = pyxy.SignatureSet({1: WARM, 2: RED, 3: GREEN})
    sigs.disable(1)
    blocks = pyxy.Pipeline(sigs, rules="exact").process(frame)
    assert sorted((b.signature, b.left) for b in blocks) == [(2, 0), (3, 12)]
    assert list(blocks) == naive.process(frame, sigs, rules="exact")


def test_equality() -> None:
    a = pyxy.SignatureSet({1: RED, 2: GREEN})
    b = pyxy.SignatureSet({2: GREEN})
    b[1] = RED
    assert a == b
    b.disable(2)
    assert a != b
    a.disable(2)
    assert a == b
    assert a != pyxy.SignatureSet({1: RED, 3: GREEN})
    assert a != pyxy.SignatureSet({1: RED})


def test_labels() -> None:
    sigs = pyxy.SignatureSet({1: RED, 4: S(hue=(0, 1), saturation=(0, 255))})
    assert sigs.label(1) == "red"
    assert sigs.label(4) == "sig4"
    assert sigs.label(6) == "sig6"


def test_set_built_from_another_set_is_independent() -> None:
    original = pyxy.SignatureSet({1: RED})
    copy = pyxy.SignatureSet(original)
    copy[2] = GREEN
    assert list(original) == [1]


def test_copy_keeps_disabled_state_and_is_independent() -> None:
    original = pyxy.SignatureSet({1: RED, 2: GREEN})
    original.disable(2)
    copy = original.copy()
    assert copy == original
    assert not copy.is_enabled(2)
    copy.enable(2)
    copy[3] = WARM
    assert not original.is_enabled(2)
    assert list(original) == [1, 2]


# --- Pipeline holds a copy -------------------------------------------------------------


def test_pipeline_copies_its_signatures() -> None:
    frame = swatches(RGB_RED, RGB_ORANGE, RGB_GREEN)
    sigs = pyxy.SignatureSet({1: RED})
    pipeline = pyxy.Pipeline(sigs)
    before = list(pipeline.process(frame))
    assert [b.signature for b in before] == [1]
    sigs[2] = GREEN
    sigs[1] = WARM
    sigs.disable(1)
    assert list(pipeline.process(frame)) == before
    del sigs[1]
    assert list(pipeline.process(frame)) == before
    assert pipeline.signatures == pyxy.SignatureSet({1: RED})


def test_pipeline_signatures_property_is_a_copy() -> None:
    frame = swatches(RGB_RED, RGB_GREEN)
    pipeline = pyxy.Pipeline(pyxy.SignatureSet({1: RED}))
    held = pipeline.signatures
    held[2] = GREEN
    assert [b.signature for b in pipeline.process(frame)] == [1]
    assert list(pipeline.signatures) == [1]


def test_pipeline_keeps_disabled_state_when_built() -> None:
    frame = swatches(RGB_RED, RGB_GREEN)
    sigs = pyxy.SignatureSet({1: RED, 2: GREEN})
    sigs.disable(2)
    pipeline = pyxy.Pipeline(sigs)
    sigs.enable(2)
    assert [b.signature for b in pipeline.process(frame)] == [1]


def test_pipeline_signatures_property_keeps_disabled_state() -> None:
    sigs = pyxy.SignatureSet({1: RED, 2: GREEN})
    sigs.disable(2)
    pipeline = pyxy.Pipeline(sigs)
    assert not pipeline.signatures.is_enabled(2)
    assert pipeline.signatures == sigs
    # Round trip: a pipeline built from another's signatures tracks the same things.
    frame = swatches(RGB_RED, RGB_GREEN)
    assert pyxy.Pipeline(pipeline.signatures).process(frame) == pipeline.process(frame)


def test_assigning_new_signatures() -> None:
    frame = swatches(RGB_RED, RGB_GREEN)
    pipeline = pyxy.Pipeline(pyxy.SignatureSet({1: RED}))
    pipeline.signatures = pyxy.SignatureSet({4: GREEN})
    assert [b.signature for b in pipeline.process(frame)] == [4]
    pipeline.signatures = {2: RED, 3: GREEN}
    assert sorted(b.signature for b in pipeline.process(frame)) == [2, 3]
    pipeline.signatures = GREEN
    assert [b.signature for b in pipeline.process(frame)] == [1]


def test_pipeline_accepts_a_signature_or_a_mapping() -> None:
    frame = swatches(RGB_RED, RGB_GREEN)
    assert [b.signature for b in pyxy.Pipeline(RED).process(frame)] == [1]
    assert [b.signature for b in pyxy.Pipeline({6: RED}).process(frame)] == [6]
