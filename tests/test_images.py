"""pyxy.read_image and pyxy.frames: RGB frames from real image files, videos and (absent) cameras.

The trap they close: ``cv2.imread`` gives BGR, and a BGR frame taught as RGB
gives the mirror hue without any error.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

import pyxy
from conftest import DATA


def _write_png(path: Path, rgb: np.ndarray) -> None:
    assert cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def _orange_card() -> np.ndarray:
    image = np.full((60, 80, 3), (120, 120, 120), np.uint8)
    image[15:45, 20:60] = (230, 120, 20)  # orange, in RGB order
    return image


def test_read_image_gives_rgb(tmp_path: Path) -> None:
    rgb = _orange_card()
    _write_png(tmp_path / "card.png", rgb)
    got = pyxy.read_image(tmp_path / "card.png")
    assert got.dtype == np.uint8
    assert got.flags.c_contiguous
    assert np.array_equal(got, rgb)


def test_the_bgr_trap_and_its_way_out(tmp_path: Path) -> None:
    _write_png(tmp_path / "card.png", _orange_card())
    roi = (25, 20, 30, 20)
    right = pyxy.teach(pyxy.read_image(tmp_path / "card.png"), roi=roi)
    mirrored = pyxy.teach(cv2.imread(str(tmp_path / "card.png")), roi=roi)  # BGR read as RGB
    told = pyxy.teach(cv2.imread(str(tmp_path / "card.png")), roi=roi, channels="bgr")
    assert right == told
    assert right.hue[0] < 30
    assert mirrored.hue[0] > 120


def test_grey_and_alpha_images_become_three_channels(tmp_path: Path) -> None:
    grey = np.arange(48, dtype=np.uint8).reshape(6, 8)
    assert cv2.imwrite(str(tmp_path / "grey.png"), grey)
    got = pyxy.read_image(tmp_path / "grey.png")
    assert got.shape == (6, 8, 3)
    assert np.array_equal(got[..., 0], grey)
    assert np.array_equal(got[..., 2], grey)
    bgra = np.zeros((4, 5, 4), np.uint8)
    bgra[..., 2] = 200  # red
    bgra[..., 3] = 10
    assert cv2.imwrite(str(tmp_path / "alpha.png"), bgra)
    assert pyxy.read_image(str(tmp_path / "alpha.png"))[0, 0].tolist() == [200, 0, 0]


def test_read_image_of_a_real_photograph_matches_opencv() -> None:
    got = pyxy.read_image(DATA / "coffee.png")
    assert np.array_equal(got, cv2.cvtColor(cv2.imread(str(DATA / "coffee.png")), cv2.COLOR_BGR2RGB))


@pytest.mark.parametrize(
    ("name", "content", "match"),
    [
        ("missing.png", None, "no such file"),
        ("", None, "is a directory"),
        ("empty.png", b"", "an empty file"),
        ("noise.png", b"\x89PNG not really", "not an image"),
    ],
    ids=["missing", "directory", "empty", "garbage"],
)
def test_read_image_errors_are_source_errors(tmp_path: Path, name: str, content: bytes | None, match: str) -> None:
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(pyxy.SourceError, match=match) as info:
        pyxy.read_image(path)
    assert isinstance(info.value, OSError)


def test_read_image_needs_a_path() -> None:
    with pytest.raises(pyxy.ParameterTypeError, match="path must be a path"):
        pyxy.read_image(b"frame")  # type: ignore[arg-type]


def _write_video(path: Path, frames: list[np.ndarray], fps: float = 10.0) -> None:
    height, width = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (width, height))
    assert writer.isOpened()
    for rgb in frames:
        writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    writer.release()


def test_frames_of_a_video_are_rgb(tmp_path: Path) -> None:
    colours = [(220, 30, 30), (30, 200, 40), (40, 50, 210), (230, 120, 20)]
    video = [np.full((48, 64, 3), c, np.uint8) for c in colours]
    _write_video(tmp_path / "clip.avi", video)
    with pyxy.frames(tmp_path / "clip.avi") as source:
        assert (source.kind, source.width, source.height, source.count) == ("video", 64, 48, 4)
        assert source.fps == pytest.approx(10.0)
        got = list(source)
    assert len(got) == 4
    for frame, colour in zip(got, colours, strict=True):
        assert np.abs(frame[24, 32].astype(int) - colour).max() <= 12  # JPEG-compressed


def test_frames_stops_at_max_frames(tmp_path: Path) -> None:
    _write_video(tmp_path / "clip.avi", [np.full((16, 16, 3), i * 20, np.uint8) for i in range(6)])
    source = pyxy.frames(str(tmp_path / "clip.avi"), max_frames=2)
    assert source.count == 2
    assert len(list(source)) == 2
    source.close()
    source.close()  # twice is fine


def test_frames_of_an_image_is_one_frame(tmp_path: Path) -> None:
    _write_png(tmp_path / "card.png", _orange_card())
    source = pyxy.frames(tmp_path / "card.png")
    assert (source.kind, source.count, source.fps) == ("image", 1, 0.0)
    (only,) = list(source)
    assert np.array_equal(only, _orange_card())


def test_frames_of_an_image_without_an_image_extension(tmp_path: Path) -> None:
    _write_png(tmp_path / "card.png", _orange_card())
    (tmp_path / "card.data").write_bytes((tmp_path / "card.png").read_bytes())
    assert pyxy.frames(tmp_path / "card.data").kind == "image"


def test_frames_errors(tmp_path: Path) -> None:
    with pytest.raises(pyxy.SourceError, match="no such file"):
        pyxy.frames(tmp_path / "missing.mp4")
    with pytest.raises(pyxy.SourceError, match="is a directory"):
        pyxy.frames(tmp_path)
    (tmp_path / "noise.mp4").write_bytes(bytes(range(256)) * 8)
    with pytest.raises(pyxy.SourceError, match=r"cannot read .* as an image or a video"):
        pyxy.frames(tmp_path / "noise.mp4")
    with pytest.raises(pyxy.SourceError, match="cannot open camera 97"):
        pyxy.frames(97)
    with pytest.raises(pyxy.ParameterError, match="max_frames"):
        pyxy.frames(tmp_path / "missing.mp4", max_frames=0)
    with pytest.raises(pyxy.ParameterTypeError, match="source must be"):
        pyxy.frames(3.5)  # type: ignore[arg-type]
    with pytest.raises(pyxy.ParameterTypeError, match="source must be"):
        pyxy.frames(True)  # type: ignore[arg-type]


def test_a_mirrored_teach_shows_in_the_colour_name(tmp_path: Path) -> None:
    _write_png(tmp_path / "card.png", _orange_card())
    roi = (25, 20, 30, 20)
    assert pyxy.teach(pyxy.read_image(tmp_path / "card.png"), roi=roi, report=True).colour == "orange"
    assert pyxy.teach(cv2.imread(str(tmp_path / "card.png")), roi=roi, report=True).colour == "blue"
