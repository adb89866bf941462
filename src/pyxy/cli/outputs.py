"""Output paths checked before any work: a verb fails in a second, not after a long run.

Data flow::

    --out PATH --check_out_file | check_out_folder | check_out_path (also: can the extension be encoded?)
        --> nothing, or UsageError naming the option with a hint
"""

from __future__ import annotations

import os

import numpy as np

from pyxy.cli.console import UsageError
from pyxy.cli.images import encode_image

__all__ = ["check_out_file", "check_out_folder", "check_out_path"]


def check_out_file(path: str, argument: str = "--out", example: str = "out.png") -> None:
    """Fail early, before any work, if ``path`` cannot be written as a file (``example`` names a file in the hint).

    Refused: a folder; something that exists but is not a regular file (a
    device, a pipe: pyxy replaces files by renaming); a folder that does not
    exist, or that this user cannot create files in (permissions, a
    read-only filesystem). Symlinks are followed, as the writers follow them.
    """
    if os.path.isdir(path):
        raise UsageError(argument, f"{path!r} is a directory", f"give a file name, e.g. {os.path.join(path, example)}")
    if os.path.exists(path) and not os.path.isfile(path):
        raise UsageError(
            argument, f"{path!r} exists and is not a regular file (a device or a pipe?)", "give a file name"
        )
    folder = os.path.dirname(os.path.realpath(path))
    if not os.path.isdir(folder):
        raise UsageError(argument, f"folder {folder!r} does not exist", "create it first, or write somewhere else")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(
            argument,
            f"cannot write in folder {folder!r} (permission denied or a read-only filesystem)",
            "check the folder's permissions, or write somewhere else",
        )


def check_out_folder(path: str, argument: str = "--out") -> bool:
    """Fail early if the folder ``path`` cannot be written in or created; True when it exists already.

    Nothing is created: a verb makes the folder when it has something to put
    in it (see :mod:`pyxy.cli.line_demo` for one that removes it again when
    interrupted before anything was written).
    """
    if os.path.exists(path) and not os.path.isdir(path):
        raise UsageError(argument, f"{path!r} exists and is not a folder", "give a folder name")
    if os.path.isdir(path):
        where = os.path.realpath(path)
    else:
        where = os.path.dirname(os.path.realpath(path))
        if not os.path.isdir(where):
            raise UsageError(argument, f"folder {where!r} does not exist", "create it first, or write somewhere else")
    if not os.access(where, os.W_OK | os.X_OK):
        raise UsageError(
            argument,
            f"cannot write in folder {where!r} (permission denied or a read-only filesystem)",
            "check the folder's permissions, or write somewhere else",
        )
    return os.path.isdir(path)


def check_out_path(path: str, argument: str = "--out") -> None:
    """Fail early (before long work) if ``path`` cannot be written as an image."""
    check_out_file(path, argument, "out.png")
    encode_image(path, np.zeros((1, 1, 3), np.uint8), argument)
