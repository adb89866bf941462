"""Images in and out for the verbs: read as RGB, written atomically, errors as :class:`UsageError`.

Data flow::

    PATH --read_image--> H x W x 3 uint8 RGB   (a missing, unreadable or undecodable file: UsageError naming the option)
    RGB --write_image--> cv2.imencode(by extension) --pyxy._atomic.write_atomic--> PATH

Video and camera sources for ``track`` and ``emulate`` are in :mod:`pyxy.cli.sources`.
"""

from __future__ import annotations

import os

import numpy as np

from pyxy._atomic import write_atomic
from pyxy.cli.console import UsageError

__all__ = ["encode_image", "read_image", "write_image"]


def read_image(path: str, argument: str = "--image") -> np.ndarray:
    """Read an image file as an H x W x 3 ``uint8`` RGB array.

    Parameters
    ----------
    path:
        The file (anything OpenCV decodes: PNG, JPEG, BMP, TIFF, WebP, ...).
        Grey images become three equal channels; alpha is dropped.
    argument:
        The option the path came from, for error messages.

    Raises
    ------
    UsageError
        The file is missing, unreadable or not an image.
    """
    import cv2

    try:
        data = np.fromfile(path, np.uint8)
    except FileNotFoundError:
        raise UsageError(argument, f"no such file: {path!r}", "check the path and the current directory") from None
    except IsADirectoryError:
        raise UsageError(
            argument, f"{path!r} is a directory, not an image file", "give the path of one image"
        ) from None
    except PermissionError:
        raise UsageError(argument, f"permission denied reading {path!r}", "check the file's permissions") from None
    except OSError as exc:
        raise UsageError(argument, f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if bgr is None:
        kind = "an empty file" if data.size == 0 else "not an image OpenCV can decode"
        raise UsageError(argument, f"{path!r} is {kind}", "use a PNG, JPEG, BMP, TIFF or WebP image")
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def encode_image(path: str, bgr: np.ndarray, argument: str) -> bytes:
    import cv2

    ext = os.path.splitext(path)[1].lower()
    if not ext:
        raise UsageError(
            argument, f"{path!r} has no file extension to choose the image format", f"for example {path}.png"
        )
    try:
        ok, buf = cv2.imencode(ext, bgr)
    except cv2.error:
        ok, buf = False, None
    if not ok or buf is None:
        raise UsageError(argument, f"OpenCV cannot write {ext!r} images", "use .png (or .jpg, .bmp, .tif, .webp)")
    return bytes(buf)


def write_image(path: str, rgb: np.ndarray, argument: str = "--out") -> None:
    """Write an RGB image atomically: a temporary file in the same folder, then :func:`os.replace`.

    The format follows the extension (``.png``, ``.jpg``, ...). A crash or a
    full disk never leaves a truncated file at ``path``.
    """
    import cv2

    data = encode_image(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), argument)
    try:
        write_atomic(path, data)
    except OSError as exc:
        folder = os.path.dirname(os.path.abspath(path))
        raise UsageError(
            argument, f"cannot write in {folder!r}: {exc.strerror or exc}", "check the folder's permissions"
        ) from None
