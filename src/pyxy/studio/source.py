"""Where the studio's frames come from: a still image, a looping video, or a camera that may come and go.

Data flow::

    --source TEXT --open_source--> FrameSource
        None            --> the bundled astronaut photograph (pyxy.sample.astronaut), held still
        "0", "1", ...   --> camera index --pyxy.frames(int)--> frames until it stops
        a path          --pyxy.frames(path)--> an image (held still) or a video
    FrameSource.next_frame() --> (RGB frame, notices for the page)
        image   the same frame every call
        video   the next frame while playing, the same one while paused ("step": one on);
                at the end it opens the file again and plays from the start
        camera  the next frame; when the camera stops sending, the last frame is held,
                the page is told, and the camera is opened again every RETRY_SECONDS

It never raises once open: a source that fails is reported as a notice and
the last frame is kept, so the studio goes on.
"""

from __future__ import annotations

import os
import time
from typing import Any, Literal

import numpy as np

from pyxy.errors import SourceError

__all__ = ["RETRY_SECONDS", "FrameSource", "open_source"]

#: Seconds between attempts to open a camera that stopped sending frames.
RETRY_SECONDS = 2.0
_ACTIONS = ("play", "pause", "step")


class FrameSource:
    """Frames for the studio from one source (see the module docstring).

    Use :func:`open_source` to make one. ``kind`` is ``"image"``,
    ``"video"`` or ``"camera"``; ``fps`` the rate frames are shown at.
    """

    def __init__(
        self,
        kind: Literal["image", "video", "camera"],
        name: str,
        spec: str | int | None,
        first: np.ndarray,
        frames: Any = None,
        fps: float = 30.0,
        count: int | None = None,
    ) -> None:
        self.kind = kind
        self.name = name
        self.fps = fps if 1.0 <= fps <= 120.0 else 30.0
        self.count = count
        self.playing = kind != "image"
        self.position = 0
        self._spec = spec
        self._frames = frames
        self._last = first
        self._pending_first = frames is not None  # the first frame was read to open the source
        self._step = False
        self._lost_at: float | None = None

    # ----------------------------------------------------------------------- frames

    def next_frame(self) -> tuple[np.ndarray, list[str]]:
        """The frame to show now, and what to tell the page (a video restarting, a camera lost or back)."""
        if self.kind == "image":
            return self._last, []
        if self._pending_first:
            self._pending_first = False
            return self._last, []
        if not self.playing and not self._step:
            return self._last, []
        self._step = False
        if self._lost_at is not None:
            return self._retry()
        try:
            frame = next(self._frames)
        except StopIteration:
            return self._ended()
        except Exception as exc:  # a camera unplugged mid-read, a damaged video: the studio goes on
            return self._failed(f"{self.name}: reading a frame failed ({exc})")
        self.position += 1
        self._last = frame
        return frame, []

    def _ended(self) -> tuple[np.ndarray, list[str]]:
        if self.kind == "video":
            try:
                self._reopen()
            except SourceError as exc:
                return self._failed(f"{self.name} ended and cannot be opened again: {exc}")
            frame = self._take_first()
            if frame is None:
                return self._failed(f"{self.name} ended and gives no frame when opened again")
            return frame, [f"{self.name} ended: playing it again from the start"]
        return self._failed(f"{self.name} stopped sending frames")

    def _failed(self, what: str) -> tuple[np.ndarray, list[str]]:
        self._close_frames()
        self._lost_at = time.monotonic()
        return self._last, [f"{what}; showing the last frame, trying again every {RETRY_SECONDS:g} s"]

    def _retry(self) -> tuple[np.ndarray, list[str]]:
        assert self._lost_at is not None
        if time.monotonic() - self._lost_at < RETRY_SECONDS:
            return self._last, []
        try:
            self._reopen()
            frame = self._take_first()
        except SourceError:
            frame = None
        if frame is None:
            self._close_frames()
            self._lost_at = time.monotonic()
            return self._last, []
        self._lost_at = None
        return frame, [f"{self.name} is back"]

    def _take_first(self) -> np.ndarray | None:
        try:
            frame: np.ndarray = next(self._frames)
        except Exception:
            return None
        self.position = 1
        self._last = frame
        return frame

    def _reopen(self) -> None:
        import pyxy

        self._close_frames()
        assert self._spec is not None
        self._frames = pyxy.frames(self._spec)
        self.position = 0

    def _close_frames(self) -> None:
        if self._frames is not None:
            self._frames.close()
            self._frames = None

    # ----------------------------------------------------------------------- control

    def control(self, action: str) -> None:
        """``"play"``, ``"pause"`` or ``"step"`` (one frame on, paused) a video; a camera plays or pauses."""
        if action not in _ACTIONS:
            raise ValueError(f"action must be one of {', '.join(_ACTIONS)}, got {action!r}")
        if self.kind == "image":
            raise ValueError("the source is a still image: there is nothing to play")
        if action == "step":
            self.playing, self._step = False, True
        else:
            self.playing = action == "play"

    def info(self) -> dict[str, Any]:
        """What the page shows about the source."""
        rows, cols = self._last.shape[:2]
        return {
            "kind": self.kind, "name": self.name, "width": int(cols), "height": int(rows), "fps": self.fps,
            "playing": self.playing, "position": self.position, "count": self.count,
            "lost": self._lost_at is not None,
        }  # fmt: skip

    def close(self) -> None:
        """Release the video file or the camera."""
        self._close_frames()


def open_source(spec: str | None) -> FrameSource:
    """The :class:`FrameSource` for ``--source``: an image or video path, a camera index, or None (the photograph).

    Raises
    ------
    SourceError
        The file is missing or unreadable, or the camera cannot be opened.
    """
    import pyxy

    if spec is None:
        from pyxy import sample

        return FrameSource("image", "astronaut.png (bundled)", None, sample.astronaut())
    target: str | int = int(spec) if spec.isdigit() else spec
    frames = pyxy.frames(target)
    try:
        first = next(frames)
    except StopIteration:
        frames.close()
        raise SourceError(f"{spec!r} gives no frame") from None
    if frames.kind == "image":
        frames.close()
        return FrameSource("image", os.path.basename(str(spec)), target, first)
    if frames.kind == "camera":
        name = frames.name if isinstance(target, str) else f"camera {spec}"  # "Pixy2 on USB", "camera 0"
    else:
        name = os.path.basename(str(spec))
    kind: Literal["video", "camera"] = "camera" if frames.kind == "camera" else "video"
    fps = frames.fps or 30.0
    return FrameSource(kind, name, target, first, frames, fps, frames.count)
