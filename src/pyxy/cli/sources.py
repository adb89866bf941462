"""Frames from INPUT for ``track`` and ``emulate``: an image, a video file or a camera, in the source's channel order.

Data flow::

    INPUT --open_source--> Source (kind, name, channels, size, fps, frames expected, frame iterator)
        image path  --read_image-------------> one RGB frame
        video path  --cv2.VideoCapture-------> BGR frames (count and fps from the file)
        camera "0"  --cv2.VideoCapture(0)----> BGR frames until the limit or Ctrl-C
        "pixy", "pixy:PORT" --pyxy.images.frames--> a Pixy's raw frames, demosaiced to RGB

The library's :func:`pyxy.images.frames` reads the same inputs, always as
RGB and with :class:`~pyxy.errors.SourceError`; the verbs keep the source's
order (the pipeline is told ``channels="bgr"``, saving a conversion per
frame) and report an unreadable INPUT as a :class:`UsageError`.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from pyxy.cli.console import UsageError
from pyxy.cli.images import read_image
from pyxy.images import IMAGE_EXTENSIONS, PIXY_SOURCE, quiet_opencv

__all__ = ["DEFAULT_FPS", "IMAGE_EXTENSIONS", "Source", "open_source", "quiet_opencv"]

#: Frames per second assumed for a camera or video that does not say.
DEFAULT_FPS = 30.0


@dataclass
class Source:
    """Frames to process and what they are: an image (one frame), a video file or a camera."""

    kind: Literal["image", "video", "camera"]
    name: str
    channels: Literal["rgb", "bgr"]
    width: int
    height: int
    fps: float
    total: int | None  # frames expected, when known
    frames: Iterator[np.ndarray]
    release: Any = None


def _capture_frames(capture: Any, limit: int | None) -> Iterator[np.ndarray]:
    done = 0
    while limit is None or done < limit:
        ok, frame = capture.read()
        if not ok or frame is None:
            return
        done += 1
        yield frame if frame.ndim == 3 else np.repeat(frame[..., None], 3, axis=2)


def _pixy_source(text: str, limit: int | None) -> Source:
    """A Pixy camera as INPUT: its raw frames, demosaiced (:func:`pyxy.images.frames`), in RGB."""
    from pyxy.errors import SourceError
    from pyxy.images import frames

    try:
        pixy = frames(text, max_frames=limit)
    except SourceError as exc:
        raise UsageError(
            "INPUT", str(exc), "check the cable and the udev rule (README: 'A Pixy or Pixy2 on USB')"
        ) from None
    return Source("camera", pixy.name, "rgb", pixy.width, pixy.height, DEFAULT_FPS, limit, pixy, pixy.close)


def open_source(text: str, limit: int | None) -> Source:
    """INPUT as frames: an image path, a video path or a camera index (``"0"``); at most ``limit`` of them.

    Raises
    ------
    UsageError
        INPUT is missing, a folder, or neither an image nor a video OpenCV reads; the camera cannot be opened.
    """
    import cv2

    if text == PIXY_SOURCE or text.startswith(PIXY_SOURCE + ":"):
        return _pixy_source(text, limit)
    if text.isdigit() and not os.path.exists(text):
        index = int(text)
        with quiet_opencv():
            capture = cv2.VideoCapture(index)
            opened = capture.isOpened()
        if not opened:
            capture.release()
            raise UsageError(
                "INPUT", f"cannot open camera {index}", "check that it is connected and free, or give an image or video"
            )
        width, height = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        fps = capture.get(cv2.CAP_PROP_FPS)
        return Source(
            "camera", f"camera {index}", "bgr", width, height, fps if fps and fps > 0 else DEFAULT_FPS,
            limit, _capture_frames(capture, limit), capture.release,
        )  # fmt: skip
    if not os.path.exists(text):
        raise UsageError("INPUT", f"no such file: {text!r}", "give an image, a video file or a camera index such as 0")
    if os.path.isdir(text):
        raise UsageError("INPUT", f"{text!r} is a directory", "give an image, a video file or a camera index")
    if os.path.splitext(text)[1].lower() in IMAGE_EXTENSIONS:
        rgb = read_image(text, "INPUT")
        return Source("image", text, "rgb", rgb.shape[1], rgb.shape[0], 0.0, 1, iter([rgb]))
    with quiet_opencv():
        capture = cv2.VideoCapture(text)
        opened = capture.isOpened()
        ok, first = capture.read() if opened else (False, None)
    if not ok or first is None:
        capture.release()
        try:  # an image with an unusual extension?
            rgb = read_image(text, "INPUT")
        except UsageError:
            raise UsageError(
                "INPUT", f"cannot read {text!r} as an image or a video", "use a PNG/JPEG image or an AVI/MP4 video"
            ) from None
        return Source("image", text, "rgb", rgb.shape[1], rgb.shape[0], 0.0, 1, iter([rgb]))
    if first.ndim == 2:
        first = np.repeat(first[..., None], 3, axis=2)
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    total = count if count > 0 else None
    if limit is not None:
        total = limit if total is None else min(total, limit)
    fps = capture.get(cv2.CAP_PROP_FPS)

    def frames() -> Iterator[np.ndarray]:
        yield first
        yield from _capture_frames(capture, None if limit is None else limit - 1)

    return Source(
        "video", text, "bgr", first.shape[1], first.shape[0], fps if fps and fps > 0 else DEFAULT_FPS,
        total, frames(), capture.release,
    )  # fmt: skip
