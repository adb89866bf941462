"""The region of interest (``Pipeline(roi=...)``): the cropped frame's blocks in frame coordinates."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import pyxy
from conftest import ASTRONAUT, load_rgb
from pyxy import sample

# Every test here runs on each available kernel backend (numba, native).
pytestmark = pytest.mark.usefixtures("backend")

SIGS = sample.astronaut_signatures()


def all_blocks(frame: np.ndarray, **options: object) -> pyxy.Blocks:
    """Every block; the exact components unless ``rules`` says otherwise."""
    options.setdefault("rules", "exact")
    return pyxy.Pipeline(SIGS, max_blocks=None, **options).process(frame)  # type: ignore[arg-type]


@given(data=st.data())
def test_roi_equals_the_cropped_frame_in_frame_coordinates(data: st.DataObject) -> None:
    frame = load_rgb(ASTRONAUT, 160)
    height, width = frame.shape[:2]
    x = data.draw(st.integers(0, width - 1))
    y = data.draw(st.integers(0, height - 1))
    w = data.draw(st.integers(1, width - x))
    h = data.draw(st.integers(1, height - y))
    threads = data.draw(st.sampled_from([1, 2, 3]))
    got = all_blocks(frame, min_run=1, min_area=1, roi=(x, y, w, h), threads=threads)
    crop = all_blocks(np.ascontiguousarray(frame[y : y + h, x : x + w]), min_run=1, min_area=1)
    assert [(b.signature, b.x - x, b.y - y, b.width, b.height, b.area) for b in got] == [
        (b.signature, b.x, b.y, b.width, b.height, b.area) for b in crop
    ]
    for a, b in zip(got, crop, strict=True):
        assert a.cx == pytest.approx(b.cx + x)
        assert a.cy == pytest.approx(b.cy + y)


def test_roi_errors_name_the_argument() -> None:
    frame = np.zeros((200, 320, 3), np.uint8)
    with pytest.raises(pyxy.FrameError, match=r"roi .* does not fit in the frame of 320x200"):
        pyxy.Pipeline(SIGS, roi=(300, 0, 40, 10)).process(frame)
    for roi, match in [((0, 0, 0, 5), "roi width and height"), ((1, 2, 3), r"roi must be \(x, y"), ("abcd", "roi")]:
        with pytest.raises(pyxy.ParameterError, match=match):
            pyxy.Pipeline(SIGS, roi=roi)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="roi x"):
        pyxy.Pipeline(SIGS, roi=(0.5, 0, 4, 4))  # type: ignore[arg-type]
    with pytest.raises(pyxy.ParameterError, match="threads"):
        pyxy.Pipeline(SIGS, threads=0)
    with pytest.raises(TypeError, match="orientation"):
        pyxy.Pipeline(SIGS, orientation="yes")  # type: ignore[arg-type]
