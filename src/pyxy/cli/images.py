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
    """Read an image file as an H x W x 3 ``uint8`` RGB array (:func:`pyxy.images.read_image`).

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
    from pyxy import images
    from pyxy.errors import SourceError

    try:
        return images.read_image(path)
    except SourceError as exc:
        if not os.path.lexists(path):
            hint = "check the path and the current directory"
        elif os.path.isdir(path):
            hint = "give the path of one image"
        elif not os.access(path, os.R_OK):
            hint = "check the file's permissions"
        else:
            hint = "use a PNG, JPEG, BMP, TIFF or WebP image"
        raise UsageError(argument, str(exc), hint) from None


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
