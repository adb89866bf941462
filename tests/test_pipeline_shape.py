"""Shape statistics of blocks: orientation, major and minor axes, density and elongation against cv2.moments."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy import ndimage

import pyxy
from conftest import ASTRONAUT, load_rgb
from pyxy import sample

# Every test here runs on each available kernel backend (numba, native).
pytestmark = pytest.mark.usefixtures("backend")

SIGS = sample.astronaut_signatures()

RED = pyxy.Signature(hue=(245, 10), saturation=(100, 255))


def moments_reference(mask: np.ndarray) -> tuple[float, float, float]:
    """Orientation (degrees, counter-clockwise, y up), major, minor from cv2.moments."""
    m = cv2.moments(mask.astype(np.uint8), binaryImage=True)
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    spread = np.hypot((mu20 - mu02) / 2, mu11)
    major = 4 * np.sqrt((mu20 + mu02) / 2 + spread)
    minor = 4 * np.sqrt(max((mu20 + mu02) / 2 - spread, 0))
    return float(-np.degrees(0.5 * np.arctan2(2 * mu11, mu20 - mu02))), float(major), float(minor)


@pytest.mark.parametrize("degrees", [0, 15, 30, 45, 60, 89, -20, -45, -75])
def test_orientation_and_axes_match_opencv_moments(degrees: int) -> None:
    frame = np.zeros((240, 320, 3), np.uint8)
    # cv2.ellipse turns clockwise in image coordinates: -degrees is counter-clockwise with y up.
    cv2.ellipse(frame, (160, 120), (70, 22), -degrees, 0, 360, (230, 20, 20), -1)
    (block,) = pyxy.Pipeline(RED, min_run=1, orientation=True, rules="exact").process(frame)
    angle, major, minor = moments_reference(pyxy.classify(frame, RED) == 1)
    assert block.angle == round(angle) or abs(block.angle - angle) <= 0.5 + 1e-9
    assert abs(((block.angle - degrees) + 90) % 180 - 90) <= 1
    assert block.major == pytest.approx(major, rel=1e-9)
    assert block.minor == pytest.approx(minor, rel=1e-9)
    assert block.major == pytest.approx(140, rel=0.03)
    assert block.minor == pytest.approx(44, rel=0.05)
    assert 0.6 < block.elongation < 0.72


def test_shape_of_rectangle_disc_and_pixel() -> None:
    frame = np.zeros((100, 100, 3), np.uint8)
    frame[10:20, 10:50] = (230, 20, 20)
    cv2.circle(frame, (70, 70), 15, (230, 20, 20), -1)
    frame[95, 95] = (230, 20, 20)
    disc, rect, pixel = pyxy.Pipeline(RED, min_run=1, min_area=1, orientation=True, rules="exact").process(
        frame
    )  # by area
    assert (rect.area, disc.area, pixel.area) == (400, disc.area, 1)
    assert rect.density == 1.0
    assert rect.angle == 0
    assert disc.elongation < 0.03
    assert disc.density == disc.area / (disc.width * disc.height)
    assert disc.density == pytest.approx(np.pi * 15**2 / 31**2, abs=0.02)
    assert (pixel.major, pixel.minor, pixel.elongation, pixel.angle) == (0.0, 0.0, 0.0, 0)
    # Without orientation=True plain blocks keep Pixy's angle 0.
    assert all(b.angle == 0 for b in pyxy.Pipeline(RED, min_run=1, min_area=1, rules="exact").process(frame))


def test_shape_on_photo_blobs_matches_opencv_per_blob() -> None:
    frame = load_rgb(ASTRONAUT, 256)
    blocks = pyxy.Pipeline(SIGS, min_run=1, min_area=30, max_blocks=None, orientation=True, rules="exact").process(
        frame
    )
    labels = pyxy.classify(frame, SIGS)
    checked = 0
    for slot in SIGS:
        components, count = ndimage.label(labels == slot)
        for i in range(1, count + 1):
            mask = components == i
            area = int(mask.sum())
            if area < 30:
                continue
            ys, xs = np.nonzero(mask)
            (block,) = [
                b for b in blocks if b.signature == slot and (b.left, b.top) == (xs.min(), ys.min()) and b.area == area
            ]
            angle, major, minor = moments_reference(mask)
            assert abs(block.angle - angle) <= 0.5 + 1e-6 or abs(abs(block.angle - angle) - 180) <= 0.5 + 1e-6
            assert block.major == pytest.approx(major, rel=1e-6, abs=1e-6)
            assert block.minor == pytest.approx(minor, rel=1e-6, abs=1e-6)
            assert block.density == pytest.approx(area / (block.width * block.height))
            checked += 1
    assert checked >= 10
