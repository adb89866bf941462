"""Frames for pyxy, always in RGB order: image files, videos and cameras.

OpenCV reads and captures in BGR order, and every pyxy function that takes a
frame assumes RGB unless it is told ``channels="bgr"``. Passing
``cv2.imread(path)`` straight to :func:`pyxy.teach` teaches the mirror hue
(an orange ball becomes blue: hue 153..170 instead of 0..18) and nothing
fails. These readers are the way in that cannot make that mistake.

Data flow::

    image path --np.fromfile, cv2.imdecode(IMREAD_COLOR)--> BGR
        --cvtColor--> H x W x 3 uint8 RGB                        (read_image)
    image path | video path | camera index
        --read_image, or cv2.VideoCapture--> BGR frames
        --cvtColor, one frame at a time--> RGB frames            (frames)
    "pixy" (the first Pixy on USB) | "pixy:PORT" (a Chirp byte stream, such
        as ``pyxy emulate --protocol chirp --pty``)
        --ChirpCamera: program stopped for the session, cam_getFrame per
          frame--> Bayer (BGGR) frames --demosaic--> RGB frames  (frames)

Grey images become three equal channels and alpha is dropped. A path is
read with numpy rather than ``cv2.imread``, so names in any encoding work and
a missing or unreadable file is a :class:`~pyxy.errors.SourceError` (also an
``OSError``) that says what is wrong, not a silent ``None``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from pyxy._validate import check_int, describe
from pyxy.errors import ParameterTypeError, SourceError

__all__ = ["IMAGE_EXTENSIONS", "PIXY_SOURCE", "Frames", "demosaic", "frames", "quiet_opencv", "read_image"]

#: The ``source`` of :func:`frames` that means a Pixy camera: ``"pixy"`` (USB) or ``"pixy:PORT"``.
PIXY_SOURCE = "pixy"

#: File name extensions read as a single image by :func:`frames` (others are tried as videos first).
IMAGE_EXTENSIONS = frozenset(
    {".png", ".jpg", ".jpeg", ".jpe", ".bmp", ".dib", ".tif", ".tiff", ".webp", ".pbm", ".pgm", ".ppm", ".pnm"}
)

SourceKind = Literal["image", "video", "camera"]


def _path(path: Any, name: str) -> str:
    if isinstance(path, (str, os.PathLike)):
        return os.fspath(path)
    raise ParameterTypeError(f"{name} must be a path (str or os.PathLike), got {describe(path)}")


def _rgb(bgr: np.ndarray) -> np.ndarray:
    import cv2

    if bgr.ndim == 2:
        return np.ascontiguousarray(np.repeat(bgr[..., None], 3, axis=2))
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def read_image(path: str | os.PathLike[str]) -> np.ndarray:
    """The image file at ``path`` as an H x W x 3 ``uint8`` RGB array.

    Anything OpenCV decodes: PNG, JPEG, BMP, TIFF, WebP, PPM.

    Raises
    ------
    SourceError
        The file is missing, a directory, unreadable, empty or not an image
        (also an ``OSError``; the message names the path).

    Examples
    --------
    >>> import pyxy
    >>> frame = pyxy.read_image("ball.png")  # doctest: +SKIP
    >>> sig = pyxy.teach(frame, roi=(140, 80, 40, 40))  # doctest: +SKIP
    """
    import cv2

    text = _path(path, "path")
    try:
        data = np.fromfile(text, np.uint8)
    except FileNotFoundError:
        raise SourceError(f"no such file: {text!r}") from None
    except IsADirectoryError:
        raise SourceError(f"{text!r} is a directory, not an image file") from None
    except PermissionError:
        raise SourceError(f"permission denied reading {text!r}") from None
    except OSError as exc:
        raise SourceError(f"cannot read {text!r}: {exc.strerror or exc}") from None
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if bgr is None:
        kind = "an empty file" if data.size == 0 else "not an image OpenCV can decode (PNG, JPEG, BMP, TIFF, WebP)"
        raise SourceError(f"{text!r} is {kind}")
    return _rgb(bgr)


#: How the image formats OpenCV decodes begin (PNG, JPEG, BMP, TIFF both ways, WebP, PNM).
_MAGIC = (b"\x89PNG", b"\xff\xd8\xff", b"BM", b"II*\x00", b"MM\x00*", b"P1", b"P2", b"P3", b"P4", b"P5", b"P6")


def _image_magic(path: str) -> bool:
    """Whether the file starts like an image (so a video reader need not be tried on it)."""
    try:
        with open(path, "rb") as f:
            head = f.read(12)
    except OSError:
        return False
    return head.startswith(_MAGIC) or (head[:4] == b"RIFF" and head[8:12] == b"WEBP")


@contextmanager
def quiet_opencv() -> Iterator[None]:
    """OpenCV's own log lines off meanwhile: a camera or video that fails to open is reported by the caller."""
    import cv2

    try:
        level = cv2.utils.logging.getLogLevel()
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    except AttributeError:  # pragma: no cover - OpenCV builds without the logging module
        yield
        return
    try:
        yield
    finally:
        cv2.utils.logging.setLogLevel(level)


@dataclass(eq=False)
class Frames:
    """RGB frames from one source; iterate over it, and close it (or use ``with``) when done.

    ``count`` is the number of frames when known (an image: 1; a video: its
    frame count, capped by ``max_frames``; a camera: ``max_frames`` or None),
    ``fps`` the source's frame rate (0.0 for an image).
    """

    kind: SourceKind
    name: str
    width: int
    height: int
    fps: float
    count: int | None
    _frames: Iterator[np.ndarray] = field(repr=False)
    _capture: Any = field(default=None, repr=False)

    def __iter__(self) -> Iterator[np.ndarray]:
        return self

    def __next__(self) -> np.ndarray:
        return next(self._frames)

    def close(self) -> None:
        """Release the video file or the camera (frames already returned stay valid)."""
        if self._capture is not None:
            self._capture.release()
            self._capture = None

    def __enter__(self) -> Frames:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _captured(capture: Any, first: np.ndarray | None, limit: int | None) -> Iterator[np.ndarray]:
    done = 0
    if first is not None:
        if limit is not None and limit <= 0:
            return
        done = 1
        yield _rgb(first)
    while limit is None or done < limit:
        ok, bgr = capture.read()
        if not ok or bgr is None:
            return
        done += 1
        yield _rgb(bgr)


def demosaic(bayer: np.ndarray) -> np.ndarray:
    """A Pixy raw frame (BGGR: blue at even row and column) as H x W x 3 RGB, OpenCV's bilinear interpolation."""
    import cv2

    # OpenCV names a Bayer pattern from its second row and column: BGGR is its "RG".
    return np.ascontiguousarray(cv2.cvtColor(np.ascontiguousarray(bayer, np.uint8), cv2.COLOR_BayerRG2RGB))


class _PixyCapture:
    """A Pixy held stopped while its raw frames are read; :meth:`release` resumes it and closes the link."""

    def __init__(self, camera: Any) -> None:
        self.camera = camera

    def release(self) -> None:
        from pyxy.errors import DeviceError

        camera, self.camera = self.camera, None
        if camera is None:
            return
        try:
            camera.run()
        except (OSError, DeviceError):  # unplugged meanwhile: closing is all that is left
            pass
        camera.close()


def _pixy_frames(source: str, limit: int | None) -> Frames:
    """:func:`frames` of a Pixy camera: ``"pixy"`` (USB) or ``"pixy:PORT"`` (a Chirp byte stream)."""
    from pyxy.devices.camera import ChirpCamera
    from pyxy.devices.chirp import ChirpHost
    from pyxy.errors import DeviceError

    port = source[len(PIXY_SOURCE) + 1 :] if source.startswith(PIXY_SOURCE + ":") else None
    where = f"on {port}" if port else "on USB"
    try:
        if port is None:
            camera = ChirpCamera.open_usb()
        else:
            from pyxy.devices.links import SerialLink

            camera = ChirpCamera(ChirpHost(SerialLink(port, 115200)))
    except (OSError, DeviceError) as exc:
        raise SourceError(
            f"cannot reach a Pixy {where}: {exc} (without a camera: 'pyxy emulate --protocol chirp --pty' "
            "and source 'pixy:PTY')"
        ) from None
    capture = _PixyCapture(camera)
    try:
        camera.stop()  # once for the session: each grab would otherwise stop and resume the program
        first = camera.get_raw_frame(stop=False).pixels
    except (OSError, DeviceError) as exc:
        capture.release()
        raise SourceError(f"the Pixy {where} sent no frame: {exc}") from None
    name = f"Pixy{'2' if camera.is_pixy2 else ''} {where}"

    def grabbed() -> Iterator[np.ndarray]:
        done = 0
        bayer = first
        while capture.camera is not None and (limit is None or done < limit):
            yield demosaic(bayer)
            done += 1
            if limit is not None and done >= limit:
                return
            try:
                bayer = capture.camera.get_raw_frame(stop=False).pixels
            except (OSError, DeviceError):  # unplugged, or gone quiet: the source ends
                return

    height, width = first.shape
    return Frames("camera", name, width, height, 0.0, limit, grabbed(), capture)


def frames(source: str | os.PathLike[str] | int, *, max_frames: int | None = None) -> Frames:
    """RGB frames from an image file, a video file, a camera (an ``int``: OpenCV's camera index) or a Pixy.

    Parameters
    ----------
    source:
        A path to an image (:data:`IMAGE_EXTENSIONS`: one frame) or a video
        (any file OpenCV's ``VideoCapture`` opens), a camera index, or
        ``"pixy"``: the first Pixy or Pixy2 on USB (``pip install ".[usb]"``),
        its raw frames demosaiced, with its program stopped while the
        frames are read and resumed by :meth:`Frames.close`;
        ``"pixy:PORT"`` reads them from a Chirp byte stream instead (``pyxy
        emulate --protocol chirp --pty`` prints such a PORT).
    max_frames:
        Stop after this many frames (``None``: the whole video, or a camera
        until the caller stops iterating).

    Raises
    ------
    SourceError
        The file is missing or neither an image nor a video OpenCV reads, or
        the camera cannot be opened.

    Examples
    --------
    >>> import pyxy
    >>> pipeline = pyxy.Pipeline(pyxy.sample.astronaut_signatures())
    >>> with pyxy.frames("run.mp4", max_frames=100) as video:  # doctest: +SKIP
    ...     for frame in video:
    ...         blocks = pipeline.process(frame)
    """
    import cv2

    limit = None if max_frames is None else check_int(max_frames, "max_frames", minimum=1)
    if isinstance(source, (bool, np.bool_)) or not isinstance(source, (str, os.PathLike, int, np.integer)):
        raise ParameterTypeError(
            f"source must be an image or video path, or a camera index (int), got {describe(source)}"
        )
    if isinstance(source, (int, np.integer)):
        index = check_int(source, "source (a camera index)", minimum=0)
        with quiet_opencv():
            capture = cv2.VideoCapture(index)
            opened = capture.isOpened()
        if not opened:
            capture.release()
            raise SourceError(f"cannot open camera {index}: check that it is connected and not in use")
        width, height = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        fps = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
        return Frames("camera", f"camera {index}", width, height, fps, limit, _captured(capture, None, limit), capture)
    path = _path(source, "source")
    if path == PIXY_SOURCE or path.startswith(PIXY_SOURCE + ":"):
        return _pixy_frames(path, limit)
    if not os.path.exists(path):
        raise SourceError(f"no such file: {path!r} (give an image, a video file or a camera index such as 0)")
    if os.path.isdir(path):
        raise SourceError(f"{path!r} is a directory, not an image or a video file")
    if os.path.splitext(path)[1].lower() in IMAGE_EXTENSIONS or _image_magic(path):
        rgb = read_image(path)
        return Frames("image", path, rgb.shape[1], rgb.shape[0], 0.0, 1, iter([rgb]))
    with quiet_opencv():
        capture = cv2.VideoCapture(path)
        ok, first = capture.read() if capture.isOpened() else (False, None)
    if not ok or first is None:
        capture.release()
        try:  # an image with an unusual extension
            rgb = read_image(path)
        except SourceError:
            raise SourceError(f"cannot read {path!r} as an image or a video") from None
        return Frames("image", path, rgb.shape[1], rgb.shape[0], 0.0, 1, iter([rgb]))
    known = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    count = known if known > 0 else None
    if limit is not None:
        count = limit if count is None else min(count, limit)
    fps = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
    height, width = first.shape[:2]
    return Frames("video", path, width, height, fps, count, _captured(capture, first, limit), capture)
