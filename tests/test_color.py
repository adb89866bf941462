"""pyxy.color against OpenCV on every one of the 2**24 colours.

The reference classification is the spec's rule written out with numpy:
HSV_FULL from ``cv2.cvtColor``, bit-class tables built level by level from
the signatures' ranges, lowest set bit of ``HClass[h] & SClass[s] & VClass[v]``.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

import pyxy

S = pyxy.Signature
SIGNATURE_SETS = {
    "wrapping red": pyxy.SignatureSet({1: S(hue=(240, 10), saturation=(120, 255))}),
    "overlaps, lowest slot wins": pyxy.SignatureSet(
        {
            5: S(hue=(0, 60), saturation=(100, 255)),
            2: S(hue=(30, 90), saturation=(50, 255), value=(60, 255)),
            3: S(hue=(200, 40), saturation=(0, 255)),
            7: S(hue=(0, 255), saturation=(0, 255)),
        }
    ),
    "narrow ranges": pyxy.SignatureSet(
        {
            1: S(hue=(0, 0), saturation=(255, 255)),
            4: S(hue=(128, 128), saturation=(200, 200), value=(97, 97)),
            6: S(hue=(255, 255), saturation=(29, 29)),
            7: S(hue=(1, 0), saturation=(0, 0), value=(77, 77)),  # lo = hi + 1 wraps to every hue
        }
    ),
    "value ranges": pyxy.SignatureSet(
        {
            1: S(hue=(0, 255), saturation=(0, 255), value=(0, 50)),
            2: S(hue=(0, 255), saturation=(0, 40), value=(200, 255)),
            3: S(hue=(100, 180), saturation=(60, 255), value=(51, 150)),
        }
    ),
    "all seven slots": pyxy.SignatureSet(
        {
            slot: S(hue=((36 * slot - 20) % 256, (36 * slot + 20) % 256), saturation=(20 * slot, 255))
            for slot in range(1, 8)
        }
    ),
    # Up to three boxes take a fused one-loop path (one box its own loop, two
    # the three-box loop padded); overlaps there must still go to the lowest
    # slot. "wrapping red" and "disabled slot" take the one-box loop.
    "two overlapping": pyxy.SignatureSet(
        {
            6: S(hue=(250, 40), saturation=(60, 255)),
            2: S(hue=(20, 60), saturation=(30, 200), value=(40, 230)),
        }
    ),
    "three overlapping": pyxy.SignatureSet(
        {
            4: S(hue=(0, 255), saturation=(200, 255)),
            1: S(hue=(100, 200), saturation=(50, 220)),
            7: S(hue=(180, 20), saturation=(0, 255), value=(30, 255)),
        }
    ),
    "empty": pyxy.SignatureSet(),
}


def _with_disabled_slot() -> pyxy.SignatureSet:
    sigs = pyxy.SignatureSet(
        {
            1: S(hue=(0, 255), saturation=(0, 255)),  # accepts everything, but disabled
            3: S(hue=(220, 30), saturation=(90, 255)),
        }
    )
    sigs.disable(1)
    return sigs


SIGNATURE_SETS["disabled slot"] = _with_disabled_slot()

LOWEST_BIT = np.array([next((b + 1 for b in range(8) if m >> b & 1), 0) for m in range(256)], np.uint8)


def reference_tables(sigs: pyxy.SignatureSet) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """HClass, SClass, VClass built level by level from the ranges (hue cyclic)."""
    tables = np.zeros((3, 256), np.uint8)
    for slot in sigs:
        if not sigs.is_enabled(slot):
            continue
        sig = sigs[slot]
        for level in range(256):
            h_lo, h_hi = sig.hue
            in_hue = (h_lo <= level <= h_hi) if h_lo <= h_hi else (level >= h_lo or level <= h_hi)
            for table, ok in enumerate(
                (in_hue, sig.saturation[0] <= level <= sig.saturation[1], sig.value[0] <= level <= sig.value[1])
            ):
                if ok:
                    tables[table, level] |= 1 << (slot - 1)
    return tables[0], tables[1], tables[2]


def reference_classes(hsv: np.ndarray, sigs: pyxy.SignatureSet) -> np.ndarray:
    h_table, s_table, v_table = reference_tables(sigs)
    bits = h_table[hsv[..., 0]]
    bits &= s_table[hsv[..., 1]]
    bits &= v_table[hsv[..., 2]]
    return LOWEST_BIT[bits]


@pytest.fixture(scope="module")
def every_colour() -> np.ndarray:
    """A 4096 x 4096 image holding each of the 2**24 colours exactly once."""
    code = np.arange(1 << 24, dtype=np.uint32).reshape(4096, 4096)
    image = np.empty((4096, 4096, 3), np.uint8)
    image[..., 0] = code >> 16
    image[..., 1] = (code >> 8) & 255
    image[..., 2] = code & 255
    return image


@pytest.fixture(scope="module")
def cv_hsv(every_colour: np.ndarray) -> dict[str, np.ndarray]:
    return {
        "rgb": cv2.cvtColor(every_colour, cv2.COLOR_RGB2HSV_FULL),
        "bgr": cv2.cvtColor(every_colour, cv2.COLOR_BGR2HSV_FULL),
    }


def assert_same_image(got: np.ndarray, expected: np.ndarray, every_colour: np.ndarray) -> None:
    assert got.shape == expected.shape
    assert got.dtype == np.uint8
    if not np.array_equal(got, expected):
        bad = np.argwhere(got != expected)[:5]
        detail = [(tuple(every_colour[y, x]), got[y, x], expected[y, x]) for y, x, *_ in bad]
        pytest.fail(f"{int(np.count_nonzero(got != expected))} values differ, e.g. (colour, got, expected): {detail}")


def test_every_colour_image_is_complete(every_colour: np.ndarray) -> None:
    packed = every_colour[..., 0].astype(np.uint32) << 16 | every_colour[..., 1].astype(np.uint32) << 8
    packed |= every_colour[..., 2]
    assert np.array_equal(np.sort(packed, axis=None), np.arange(1 << 24, dtype=np.uint32))


@pytest.mark.parametrize("channels", ["rgb", "bgr"])
def test_hsv_full_equals_opencv_for_every_colour(every_colour, cv_hsv, channels) -> None:
    assert_same_image(pyxy.hsv_full(every_colour, channels=channels), cv_hsv[channels], every_colour)


@pytest.mark.parametrize("channels", ["rgb", "bgr"])
@pytest.mark.parametrize("name", list(SIGNATURE_SETS))
def test_classify_every_colour(every_colour, cv_hsv, name, channels) -> None:
    sigs = SIGNATURE_SETS[name]
    expected = reference_classes(cv_hsv[channels], sigs)
    got = pyxy.classify(every_colour, sigs, channels=channels)
    assert_same_image(got, expected, every_colour)
    if name != "empty":
        # Each enabled slot is actually exercised, so a wrong winner would show.
        present = set(np.unique(expected).tolist())
        assert {s for s in sigs if sigs.is_enabled(s)} <= present


def test_overlap_lowest_slot_wins_on_a_pixel() -> None:
    sigs = SIGNATURE_SETS["overlaps, lowest slot wins"]
    # Orange (h 21) and red (h 0) lie in slots 3, 5 and 7; chartreuse (h 64) in 2 and 7; blue (h 171) in 7.
    frame = np.array([[(255, 128, 0), (255, 0, 0), (128, 255, 0), (0, 0, 255)]], np.uint8)
    hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV_FULL)
    assert hsv[0, :, 0].tolist() == [21, 0, 64, 171]
    assert pyxy.classify(frame, sigs).tolist() == [[3, 3, 2, 7]]


def test_classify_accepts_a_signature_or_a_mapping() -> None:
    sig = S(hue=(240, 10), saturation=(120, 255))
    frame = np.array([[(255, 0, 0), (0, 255, 0)], [(200, 0, 40), (255, 255, 255)]], np.uint8)
    assert pyxy.classify(frame, sig).tolist() == [[1, 0], [1, 0]]
    assert pyxy.classify(frame, {4: sig}).tolist() == [[4, 0], [4, 0]]


@pytest.mark.parametrize("shape", [(0, 5, 3), (5, 0, 3), (0, 0, 3)])
def test_empty_frames(shape) -> None:
    frame = np.zeros(shape, np.uint8)
    sigs = SIGNATURE_SETS["wrapping red"]
    classes = pyxy.classify(frame, sigs)
    assert classes.shape == shape[:2]
    assert classes.dtype == np.uint8
    hsv = pyxy.hsv_full(frame)
    assert hsv.shape == shape
    assert hsv.dtype == np.uint8


def test_classify_strided_frame_equals_contiguous_copy(every_colour, cv_hsv) -> None:
    sigs = SIGNATURE_SETS["overlaps, lowest slot wins"]
    view = every_colour[7::3, ::-5]
    expected = reference_classes(cv_hsv["rgb"][7::3, ::-5], sigs)
    assert np.array_equal(pyxy.classify(view, sigs), expected)
    assert np.array_equal(pyxy.hsv_full(view), cv_hsv["rgb"][7::3, ::-5])


# --- class_tables -------------------------------------------------------------


@pytest.mark.parametrize("name", list(SIGNATURE_SETS))
def test_class_tables_match_reference(name) -> None:
    sigs = SIGNATURE_SETS[name]
    got = pyxy.class_tables(sigs)
    assert len(got) == 3
    for table, expected in zip(got, reference_tables(sigs), strict=True):
        assert table.dtype == np.uint8
        assert table.shape == (256,)
        assert np.array_equal(table, expected)


def test_class_tables_wrapping_hue() -> None:
    h, s, v = pyxy.class_tables(pyxy.SignatureSet({3: S(hue=(250, 5), saturation=(10, 20), value=(30, 40))}))
    bit = 1 << 2
    assert np.flatnonzero(h).tolist() == [*range(6), *range(250, 256)]
    assert np.flatnonzero(s).tolist() == list(range(10, 21))
    assert np.flatnonzero(v).tolist() == list(range(30, 41))
    assert set(h[h != 0].tolist()) == set(s[s != 0].tolist()) == set(v[v != 0].tolist()) == {bit}


def test_class_tables_one_bit_per_slot() -> None:
    sigs = pyxy.SignatureSet({slot: S(hue=(0, 255), saturation=(0, 255)) for slot in range(1, 8)})
    for table in pyxy.class_tables(sigs):
        assert table.tolist() == [0x7F] * 256
    sigs.disable(4)
    for table in pyxy.class_tables(sigs):
        assert table.tolist() == [0x7F & ~(1 << 3)] * 256


def test_class_tables_of_empty_set_are_zero() -> None:
    for table in pyxy.class_tables(pyxy.SignatureSet()):
        assert not table.any()
