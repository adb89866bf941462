"""Which kernel finds the blobs: ``numba`` (default) or ``native`` (the C library in ``native/``).

Data flow::

    PYXY_BACKEND (read once, at the first frame or the first backend() call)
        --> backend() == "numba" | "native"
    Pipeline._find --backend() == "native"--> native_find_blobs --> pyxy.native.find_blobs
                   --otherwise--------------> pyxy._kernels.blobs (numba)

Both kernels write the same blob records (``pyxy.RAW_BLOB_DTYPE``, the C
kernel's ``struct pyxy_blob``) in the same order; everything after them
(colour codes, selection, Blocks) is shared Python code, so a Pipeline
gives identical Blocks on either backend. The native backend runs
one pass per frame: ``Pipeline(threads=N)`` bands are a numba feature, and
the native backend ignores them (the blocks are the same).

:func:`using` switches the backend for a block of code (the tests' backend
fixture uses it to run every kernel test on each available backend).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Literal

from pyxy import native
from pyxy.errors import ParameterError

if TYPE_CHECKING:
    import numpy as np

    from pyxy.color import ColourTable
    from pyxy.signatures import SignatureSet

__all__ = ["BACKENDS", "ENV_VAR", "Backend", "backend", "native_find_blobs", "unavailable", "using"]

Backend = Literal["numba", "native"]
#: The backends, the default first.
BACKENDS: tuple[Backend, ...] = ("numba", "native")
#: The environment variable that selects the backend.
ENV_VAR = "PYXY_BACKEND"

_chosen: Backend | None = None  # from the environment, once
_forced: Backend | None = None  # by using()
_lock = threading.Lock()


def _check_name(name: object, source: str) -> Backend:
    if name == "numba" or name == "native":
        return name
    raise ParameterError(f"{source} must be 'numba' or 'native', got {name!r}")


def _require(name: Backend, source: str) -> None:
    if name == "native":
        try:
            native.load()
        except native.NativeLibraryError as exc:
            raise native.NativeLibraryError(f"{source} asks for the native backend, but {exc}") from None


def backend() -> Backend:
    """The backend in use: ``"numba"`` or ``"native"``.

    Chosen once per process from the ``PYXY_BACKEND`` environment variable
    (unset or empty: ``"numba"``).

    Raises
    ------
    ParameterError
        ``PYXY_BACKEND`` is neither ``numba`` nor ``native``.
    pyxy.native.NativeLibraryError
        ``PYXY_BACKEND=native`` but the C library is not built; the message
        says how to build it (``make -C native``).
    """
    global _chosen
    if _forced is not None:
        return _forced
    if _chosen is None:
        with _lock:
            if _chosen is None:
                raw = os.environ.get(ENV_VAR, "").strip().lower() or "numba"
                name = _check_name(raw, f"the environment variable {ENV_VAR}")
                _require(name, f"{ENV_VAR}={raw}")
                _chosen = name
    return _chosen


def unavailable(name: Backend) -> str | None:
    """Why backend ``name`` cannot run here, or ``None`` when it can."""
    _check_name(name, "backend")
    if name == "native":
        try:
            native.load()
        except native.NativeLibraryError as exc:
            return str(exc)
    return None


@contextmanager
def using(name: Backend) -> Iterator[Backend]:
    """Run the ``with`` block on backend ``name`` (process-wide), then restore the previous choice.

    Raises
    ------
    ParameterError, pyxy.native.NativeLibraryError
        As :func:`backend`.
    """
    global _forced
    name = _check_name(name, "backend")
    _require(name, f"using({name!r})")
    before = _forced
    _forced = name
    try:
        yield name
    finally:
        _forced = before


def native_find_blobs(
    colour_table: ColourTable,
    signatures: SignatureSet,
    frame: np.ndarray,
    min_run: int,
    min_area: int,
    x0: int,
    x1: int,
    y0: int,
    y1: int,
    out: np.ndarray,
) -> int:
    """``pyxy._kernels.blobs.find_blobs`` on the native backend: the same records in ``out``; returns how many."""
    tables = native.tables_for(colour_table, signatures)
    return native.find_blobs(frame, tables, min_run, min_area, x0, x1, y0, y1, out)
