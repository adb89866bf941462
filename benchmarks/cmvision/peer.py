"""Build cmvision.c and call it through ctypes: the CMVision-style peer of bench_pipeline.py.

Data flow::

    build()                      cc -O3 -shared -fPIC cmvision.c in a temp dir
                                 -> ctypes.CDLL (None when no C compiler)
    CMVision(lib, tables)        three 256-entry uint32 class tables
    .prepare(hsv)                the buffers for one frame shape, preallocated:
                                 runs, row starts, regions (grown until they fit)
                                 -> a call() that takes no arguments and
                                 allocates nothing: cmv_find_regions on that frame
    .rows(n)                     the last result as (signature, left, top, width,
                                 height, area) rows, plus centroids
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("cmvision.c")
CFLAGS = ("-O3", "-shared", "-fPIC")

RUN_DTYPE = np.dtype(
    [("x", "<i2"), ("y", "<i2"), ("width", "<i2"), ("pad", "<i2"), ("color", "<u4"), ("parent", "<i4")]
)
REGION_DTYPE = np.dtype(
    [
        ("color", "<i4"), ("area", "<i4"), ("x1", "<i4"), ("y1", "<i4"), ("x2", "<i4"), ("y2", "<i4"),
        ("sum_x", "<i8"), ("sum_y", "<i8"),
    ]
)  # fmt: skip
ERR_ARGS, ERR_RUNS, ERR_REGIONS = -1, -2, -3


def compiler() -> str | None:
    """The C compiler to use: $CC, else cc, gcc or clang on PATH; None if there is none."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def build(directory: str | os.PathLike[str] | None = None) -> tuple[ctypes.CDLL | None, str]:
    """Compile cmvision.c; returns ``(library, command)`` or ``(None, why not)``.

    The library goes to ``directory``; by default to a temp dir that is
    removed once the library is loaded (a loaded library outlives its file).
    """
    if directory is None:
        with tempfile.TemporaryDirectory(prefix="pyxy-cmvision-") as tmp:
            return build(tmp)
    cc = compiler()
    if cc is None:
        return None, "no C compiler found (tried $CC, cc, gcc, clang)"
    lib_path = Path(directory) / "libcmvision.so"
    cmd = [cc, *CFLAGS, "-o", str(lib_path), str(SOURCE)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        return None, f"{' '.join(cmd)} failed:\n{proc.stderr}"
    lib = ctypes.CDLL(str(lib_path))
    lib.cmv_run_size.restype = ctypes.c_int
    lib.cmv_region_size.restype = ctypes.c_int
    if lib.cmv_run_size() != RUN_DTYPE.itemsize or lib.cmv_region_size() != REGION_DTYPE.itemsize:
        return None, "cmvision.c struct sizes differ from peer.py's dtypes"
    p, i, i32 = ctypes.c_void_p, ctypes.c_int, ctypes.c_int32
    lib.cmv_find_regions.argtypes = [p, i, i, ctypes.c_ssize_t, p, p, p, p, i32, p, p, i32, i32]
    lib.cmv_find_regions.restype = i32
    return lib, " ".join([cc, *CFLAGS])


class CMVision:
    """The peer with its three class tables (``uint8[256]`` bit tables, as ``pyxy.class_tables`` gives).

    Parameters
    ----------
    lib:
        The library from :func:`build`.
    tables:
        Three 256-entry bit tables for channels 0, 1, 2 (here H, S, V).
    min_area:
        Regions with fewer pixels are dropped.
    """

    def __init__(self, lib: ctypes.CDLL, tables: Sequence[np.ndarray], min_area: int = 20) -> None:
        self.lib = lib
        self.tables = [np.ascontiguousarray(t, dtype=np.uint32) for t in tables]
        if len(self.tables) != 3 or any(t.shape != (256,) for t in self.tables):
            raise ValueError("CMVision needs three 256-entry tables")
        self.min_area = min_area
        self.runs = np.empty(0, RUN_DTYPE)
        self.row_start = np.empty(0, np.int32)
        self.regions = np.empty(0, REGION_DTYPE)

    @property
    def table_nbytes(self) -> int:
        return sum(t.nbytes for t in self.tables)

    def prepare(self, image: np.ndarray) -> Callable[[], int]:
        """A no-argument call finding the regions of ``image`` (H x W x 3 uint8, pixel-contiguous rows).

        The buffers are sized here by running once, doubling the run and
        region buffers until the frame fits; the returned call allocates
        nothing (its ctypes arguments are bound once) and returns the region count.
        """
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError("image must be H x W x 3 uint8")
        if image.strides[1:] != (3, 1):
            image = np.ascontiguousarray(image)
        self.image = image  # kept alive (with self, by the call): the call holds its address
        height, width = image.shape[:2]
        if len(self.row_start) < height + 1:
            self.row_start = np.empty(height + 1, np.int32)
        if len(self.runs) < width:
            self.runs = np.empty(max(width * 8, 4096), RUN_DTYPE)
        if len(self.regions) == 0:
            self.regions = np.empty(1024, REGION_DTYPE)
        while True:
            call = self._bind(image)
            n = call()
            if n == ERR_RUNS:
                self.runs = np.empty(min(2 * len(self.runs), width * height), RUN_DTYPE)
            elif n == ERR_REGIONS:
                self.regions = np.empty(2 * len(self.regions), REGION_DTYPE)
            elif n < 0:
                raise ValueError(f"cmv_find_regions rejected the frame (error {n})")
            else:
                return call

    def _bind(self, image: np.ndarray) -> Callable[[], int]:
        height, width = image.shape[:2]
        fn = self.lib.cmv_find_regions
        args = (
            image.ctypes.data, width, height, image.strides[0],
            *(t.ctypes.data for t in self.tables),
            self.runs.ctypes.data, len(self.runs), self.row_start.ctypes.data,
            self.regions.ctypes.data, len(self.regions), self.min_area,
        )  # fmt: skip
        owner = self  # the call holds raw addresses: keep the peer (and so its buffers) alive with it

        def call() -> int:
            return int(fn(*args))

        call.owner = owner  # type: ignore[attr-defined]
        return call

    def rows(self, n: int) -> np.ndarray:
        """The first ``n`` regions as ``int64[n, 6]`` ``(signature, left, top, width, height, area)`` rows."""
        g = self.regions[:n]
        out = np.empty((n, 6), np.int64)
        out[:, 0] = g["color"]
        out[:, 1] = g["x1"]
        out[:, 2] = g["y1"]
        out[:, 3] = g["x2"] - g["x1"] + 1
        out[:, 4] = g["y2"] - g["y1"] + 1
        out[:, 5] = g["area"]
        return out

    def centroids(self, n: int) -> np.ndarray:
        """The first ``n`` regions' centroids, ``float64[n, 2]`` (x, y)."""
        g = self.regions[:n]
        return np.stack([g["sum_x"] / g["area"], g["sum_y"] / g["area"]], axis=1)
