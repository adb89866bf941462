"""ctypes bindings of the C kernel in ``native/`` (``libpyxy.so``): pyxy's ``native`` backend.

The C library is optional. ``pip install`` builds it into the package
(``pyxy/_native/libpyxy.so``, by ``hatch_build.py``) when a C compiler is
found; ``make -C native`` builds ``native/build/libpyxy.so`` in a checkout;
``PYXY_NATIVE_LIB`` names any other (:func:`library_path`). Importing this
module never fails; :func:`load` (and every function here) raises
:class:`NativeLibraryError` when the library is missing.

Data flow (the same contract as ``pyxy._kernels.blobs.find_blobs``)::

    SignatureSet --build_tables (C: pyxy_tables_add on each effective box)--> Tables
        (struct pyxy_tables: one box per enabled slot, in slot order; the
        boxes equal pyxy.color.signature_boxes)
    frame H x W x 3 uint8 --find_blobs--> pyxy_find_blobs: exact HSV in
        integer arithmetic, the first box that holds it, runs, 4-connected
        blobs (C, one row at a time)
        --> struct pyxy_blob records, written straight into a RAW_BLOB_DTYPE array
    blob records --> the shared Python colour-code and selection code --> Blocks

So the C code duplicates only the kernel: the Blocks a Pipeline reports are
made by the same Python code whichever backend found the blobs, and the
records are identical, in the same order, to the numba kernel's.

Every C function gets declared ``argtypes`` (``numpy.ctypeslib.ndpointer``
for arrays, so a wrong dtype, rank or layout raises ``ctypes.ArgumentError``
instead of reaching C) and ``restype``. At load time the library's
``PYXY_ABI_VERSION`` must be :data:`ABI_VERSION`, its struct sizes must
equal these bindings', and the field offsets of ``struct pyxy_blob`` and
``struct pyxy_config`` must be :data:`~pyxy.RAW_BLOB_DTYPE`'s and
``_Config``'s: a library built from another header is a
:class:`NativeLibraryError`, never a crash. The library is built for frames up to
:func:`max_width` pixels wide.

Every value is range-checked here before it is stored in a C struct field
(``frame_width`` and ``min_run`` are 16-bit, ``min_area`` 32-bit, a
``sigmap`` 8-bit): ctypes would otherwise cut it silently (a
``frame_width`` of 70000 became 4464). Pixels must be ``uint8`` arrays. C calls release the GIL, and each thread gets
its own state and blob buffer, so threads may share a Pipeline.

The rest of the C API (blob readout with Python's selection, the Pixy 1 and
Pixy2 encoders, the row-by-row stream) is bound here too, for tests and for
hosts that want exactly the bytes the firmware sends.
"""

from __future__ import annotations

import ctypes
import os
import threading
import weakref
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.ctypeslib import ndpointer

from pyxy._kernels.blobs import RAW_BLOB_DTYPE
from pyxy._validate import MAX_SIDE, check_channels, check_int, describe
from pyxy.blocks import Block
from pyxy.color import BOX_FIELDS
from pyxy.errors import FrameError, FrameTypeError, ParameterError, ProtocolError, PyxyError

if TYPE_CHECKING:
    from pyxy.color import ColourTable
    from pyxy.signatures import SignatureSet

__all__ = [
    "ABI_VERSION",
    "BLOB_DTYPE",
    "CHECKOUT_LIBRARY",
    "LIBRARY_ENV",
    "PACKAGE_LIBRARY",
    "NativeLibraryError",
    "NativeTables",
    "Stream",
    "Tables",
    "available",
    "build_tables",
    "classify",
    "config_layout_problem",
    "encode_pixy1_frame",
    "encode_pixy2_blocks",
    "find_blobs",
    "hsv_full",
    "library_path",
    "load",
    "max_width",
    "select_blobs",
    "tables_for",
]

#: Environment variable naming a ``libpyxy.so`` to load instead of the one :func:`library_path` finds.
LIBRARY_ENV = "PYXY_NATIVE_LIB"
#: Where ``pip install`` puts the library it builds (hatch_build.py).
PACKAGE_LIBRARY = Path(__file__).resolve().parent / "_native" / "libpyxy.so"
_NATIVE_DIR = Path(__file__).resolve().parents[2] / "native"
#: Where ``make -C native`` puts it in a checkout.
CHECKOUT_LIBRARY = _NATIVE_DIR / "build" / "libpyxy.so"

#: The ``PYXY_ABI_VERSION`` of ``native/include/pyxy.h`` these bindings mirror.
ABI_VERSION = 1

# pyxy_result (native/include/pyxy.h)
PYXY_OK = 0
PYXY_DROPPED = 1
_ERRORS = {
    -1: "PYXY_E_NULL (a required pointer is NULL)",
    -2: "PYXY_E_ARGUMENT (a parameter is out of range)",
    -3: "PYXY_E_WIDTH (the region is wider than the library's PYXY_MAX_WIDTH)",
    -4: "PYXY_E_HEIGHT (a row below y = 65535)",
    -5: "PYXY_E_RUNS (a row kept more runs than PYXY_MAX_RUNS)",
    -6: "PYXY_E_BLOBS (more blobs open than PYXY_MAX_OPEN)",
    -7: "PYXY_E_STATE (called out of order)",
    -8: "PYXY_E_BUFFER (the output buffer is too small)",
    -9: "PYXY_E_BLOCK (a block the wire format cannot carry)",
    -10: "PYXY_E_BUILD (built from another header or with other limits)",
}
_CHANNELS: dict[str, int] = {"rgb": 0, "bgr": 1}
_LINKS = {"uart": 0, "i2c": 1, "spi": 2}
_NO_LIMIT = ctypes.c_size_t(-1).value
_MAX_COORDINATE = 65535
_MAX_SIGNATURES = 7  # PYXY_MAX_SIGNATURES


class NativeLibraryError(PyxyError, OSError):
    """The C library (``libpyxy.so``) is not built, not loadable, or not the one this module expects."""


class _Box(ctypes.Structure):
    _fields_ = [(name, ctypes.c_uint8) for name in BOX_FIELDS]


class Tables(ctypes.Structure):
    """C's ``struct pyxy_tables``: ``count`` boxes (``struct pyxy_box``) of the enabled signatures, lowest slot first.

    Build one with :func:`build_tables`; :attr:`boxes` reads them back as
    ``uint8[count, 7]`` rows, the layout of :func:`pyxy.color.signature_boxes`.
    """

    _fields_ = [("count", ctypes.c_uint8), ("_boxes", _Box * _MAX_SIGNATURES)]

    @property
    def boxes(self) -> np.ndarray:
        """The boxes in use: ``uint8[count, 7]`` rows as :data:`pyxy.color.BOX_FIELDS`."""
        rows = np.frombuffer(bytes(self._boxes), np.uint8).reshape(_MAX_SIGNATURES, len(BOX_FIELDS))
        return rows[: min(self.count, _MAX_SIGNATURES)].copy()


class _Signature(ctypes.Structure):
    _fields_ = [(name, ctypes.c_uint8) for name in ("hue_min", "hue_max", "sat_min", "sat_max", "val_min", "val_max")]


class _Config(ctypes.Structure):
    _fields_ = [
        ("tables", ctypes.c_void_p),
        ("min_area", ctypes.c_uint32),
        ("min_run", ctypes.c_uint16),
        ("frame_width", ctypes.c_uint16),
        ("x0", ctypes.c_uint16),
        ("x1", ctypes.c_uint16),
        ("y0", ctypes.c_uint16),
        ("channels", ctypes.c_uint8),
    ]


class _Blob(ctypes.Structure):
    """``struct pyxy_blob`` (PYXY_MOMENTS=1): RAW_BLOB_DTYPE's fields, in its order."""

    _fields_ = [
        ("sum_x", ctypes.c_int64),
        ("sum_y", ctypes.c_int64),
        ("sum_xx", ctypes.c_int64),
        ("sum_yy", ctypes.c_int64),
        ("sum_xy", ctypes.c_int64),
        ("area", ctypes.c_uint32),
        ("first", ctypes.c_uint32),
        ("left", ctypes.c_uint16),
        ("top", ctypes.c_uint16),
        ("right", ctypes.c_uint16),
        ("bottom", ctypes.c_uint16),
        ("signature", ctypes.c_uint16),
        ("angle", ctypes.c_int16),
    ]


class _Block(ctypes.Structure):
    _fields_ = [
        ("area", ctypes.c_uint32),
        ("signature", ctypes.c_uint16),
        ("x", ctypes.c_uint16),
        ("y", ctypes.c_uint16),
        ("width", ctypes.c_uint16),
        ("height", ctypes.c_uint16),
        ("angle", ctypes.c_int16),
        ("index", ctypes.c_uint8),
        ("age", ctypes.c_uint8),
    ]


#: ``struct pyxy_blob`` as a numpy dtype (the library is built with PYXY_MOMENTS=1): RAW_BLOB_DTYPE itself.
BLOB_DTYPE = RAW_BLOB_DTYPE
_BLOCK_DTYPE = np.dtype(_Block)


def config_layout_problem(lib: object) -> str | None:
    """Where ``lib``'s ``struct pyxy_config`` (``pyxy_sizeof_config``, ``pyxy_config_offset``) differs from
    these bindings' mirror of it, or None when they agree."""
    size = lib.pyxy_sizeof_config()  # type: ignore[attr-defined]
    if size != ctypes.sizeof(_Config):
        return f"struct pyxy_config is {size} bytes, pyxy.native's {ctypes.sizeof(_Config)}"
    for index, field in enumerate(_Config._fields_):
        name = field[0]
        got = lib.pyxy_config_offset(index)  # type: ignore[attr-defined]
        expected = getattr(_Config, name).offset
        if got != expected:
            return f"struct pyxy_config has {name} at offset {got}, pyxy.native at {expected}"
    return None


def _blob_layout_problem(offset_of: Callable[[int, str], int], size: int, what: str) -> str | None:
    """Where ``what``'s blob layout (``offset_of(index, name)``, ``size``) differs from RAW_BLOB_DTYPE's, or None."""
    if size != RAW_BLOB_DTYPE.itemsize:
        return f"{what} is {size} bytes, RAW_BLOB_DTYPE {RAW_BLOB_DTYPE.itemsize}"
    for index, name in enumerate(RAW_BLOB_DTYPE.names or ()):
        expected = RAW_BLOB_DTYPE.fields[name][1]  # type: ignore[index]
        got = offset_of(index, name)
        if got != expected:
            return f"{what} has {name} at offset {got}, RAW_BLOB_DTYPE at {expected}"
    return None


# The ctypes mirror must agree with the numpy record before any library is involved.
assert [field[0] for field in _Blob._fields_] == list(RAW_BLOB_DTYPE.names or ())
assert _blob_layout_problem(lambda i, name: getattr(_Blob, name).offset, ctypes.sizeof(_Blob), "_Blob") is None

_u8 = ndpointer(np.uint8, flags="C_CONTIGUOUS")
_u8_out = ndpointer(np.uint8, flags=("C_CONTIGUOUS", "WRITEABLE"))
_tables = ctypes.POINTER(Tables)
_frame = ndpointer(np.uint8, ndim=3)  # rows may be strided; pixels are checked to be packed
_blobs = ndpointer(BLOB_DTYPE, ndim=1, flags=("C_CONTIGUOUS", "WRITEABLE"))
_blocks_in = ndpointer(_BLOCK_DTYPE, ndim=1, flags="C_CONTIGUOUS")
_blocks_out = ndpointer(_BLOCK_DTYPE, ndim=1, flags=("C_CONTIGUOUS", "WRITEABLE"))
_size_p = ctypes.POINTER(ctypes.c_size_t)
_int = ctypes.c_int
_size = ctypes.c_size_t
_void = ctypes.c_void_p

# name: (restype, argtypes)
_PROTOTYPES: dict[str, tuple[object, list[object]]] = {
    "pyxy_tables_clear": (_int, [_tables]),
    "pyxy_tables_add": (_int, [_tables, ctypes.c_uint, ctypes.POINTER(_Signature)]),
    "pyxy_hsv_row": (_int, [_u8, _size, _int, _u8_out]),
    "pyxy_classify_row": (_int, [_tables, _int, _u8, _size, _u8_out]),
    "pyxy_begin": (_int, [_void, ctypes.POINTER(_Config), _blobs, _size]),
    "pyxy_push_row": (_int, [_void, _void]),
    "pyxy_end": (_int, [_void, _size_p]),
    "pyxy_dropped": (ctypes.c_uint32, [_void]),
    "pyxy_find_blobs": (_int, [_void, ctypes.POINTER(_Config), _frame, _size, ctypes.c_uint, _blobs, _size, _size_p]),
    "pyxy_select": (_int, [_blobs, _size, _size, _blocks_out, _size, _size_p]),
    "pyxy_pixy1_frame_size": (_size, [_blocks_in, _size]),
    "pyxy_pixy1_encode_frame": (_int, [_blocks_in, _size, _int, _u8_out, _size, _size_p]),
    "pyxy_pixy2_encode_blocks": (_int, [_blocks_in, _size, ctypes.c_uint8, ctypes.c_uint8, _u8_out, _size, _size_p]),
    "pyxy_sizeof_state": (_size, []),
    "pyxy_sizeof_blob": (_size, []),
    "pyxy_sizeof_block": (_size, []),
    "pyxy_sizeof_tables": (_size, []),
    "pyxy_sizeof_config": (_size, []),
    "pyxy_blob_offset": (_size, [ctypes.c_uint]),
    "pyxy_config_offset": (_size, [ctypes.c_uint]),
    "pyxy_abi_version": (ctypes.c_uint, []),
    "pyxy_check_build": (_int, [ctypes.c_uint, _size, _size, ctypes.c_uint]),
    "pyxy_max_width": (ctypes.c_uint, []),
    "pyxy_max_runs": (ctypes.c_uint, []),
    "pyxy_max_open": (ctypes.c_uint, []),
}

_lib: ctypes.CDLL | None = None
_load_lock = threading.Lock()


def library_path() -> Path:
    """Where :func:`load` looks: ``$PYXY_NATIVE_LIB`` when set; else the library ``pip install`` built into
    the package (:data:`PACKAGE_LIBRARY`), unless this checkout's ``make -C native`` output
    (:data:`CHECKOUT_LIBRARY`) is newer or the only one.

    (The newer of the two, so that a developer who changes the C code and runs
    ``make`` in an editable install tests the new library, not the one the
    install built; with neither, the package's path, for the error message.)
    """
    explicit = os.environ.get(LIBRARY_ENV)
    if explicit:
        return Path(explicit)
    found = []
    for candidate in (PACKAGE_LIBRARY, CHECKOUT_LIBRARY):
        try:
            found.append((candidate.stat().st_mtime, candidate))
        except OSError:
            continue
    if not found:
        return PACKAGE_LIBRARY
    return max(found, key=lambda item: item[0])[1]  # the first (the package's) on a tie


def _how_to_build() -> str:
    if (_NATIVE_DIR / "Makefile").exists():
        return f"build it with 'make -C {_NATIVE_DIR}', or reinstall pyxy with a C compiler on PATH"
    return (
        f"install a C compiler (cc, gcc or clang) and reinstall pyxy ('pip install -v' shows the C build), or build "
        f"native/ of a pyxy checkout with 'make -C native' and set {LIBRARY_ENV} to its build/libpyxy.so"
    )


def load() -> ctypes.CDLL:
    """The loaded C library, with every function's argtypes and restype declared.

    Raises
    ------
    NativeLibraryError
        The library file is missing or cannot be loaded, or its struct
        layout is not the one these bindings declare.
    """
    global _lib
    if _lib is not None:
        return _lib
    with _load_lock:
        if _lib is not None:
            return _lib
        path = library_path()
        if not path.is_file():
            where = f"no file {path}" if os.environ.get(LIBRARY_ENV) else (
                f"neither {PACKAGE_LIBRARY} nor {CHECKOUT_LIBRARY} exists")  # fmt: skip
            raise NativeLibraryError(f"the pyxy C library is not built: {where}; {_how_to_build()}")
        try:
            lib = ctypes.CDLL(str(path))
        except OSError as exc:
            raise NativeLibraryError(f"cannot load the pyxy C library {path}: {exc}; {_how_to_build()}") from None
        try:
            for name, (restype, argtypes) in _PROTOTYPES.items():
                function = getattr(lib, name)
                function.restype = restype
                function.argtypes = argtypes
        except AttributeError as exc:
            raise NativeLibraryError(
                f"{path} is not a current pyxy C library ({exc}); rebuild: {_how_to_build()}"
            ) from None
        if lib.pyxy_abi_version() != ABI_VERSION:
            raise NativeLibraryError(
                f"{path} was built from a pyxy.h of ABI version {lib.pyxy_abi_version()}, pyxy.native expects "
                f"{ABI_VERSION}; rebuild: {_how_to_build()}"
            )
        if not 1 <= lib.pyxy_max_width() <= MAX_SIDE:
            raise NativeLibraryError(f"{path}: PYXY_MAX_WIDTH {lib.pyxy_max_width()} is not in 1..{MAX_SIDE}")
        for what, c_size, py_size in (
            ("pyxy_block", lib.pyxy_sizeof_block(), _BLOCK_DTYPE.itemsize),
            ("pyxy_tables", lib.pyxy_sizeof_tables(), ctypes.sizeof(Tables)),
        ):
            if c_size != py_size:
                raise NativeLibraryError(
                    f"{path}: struct {what} is {c_size} bytes but pyxy.native expects {py_size} "
                    f"(built with other PYXY_* settings?); rebuild: {_how_to_build()}"
                )
        problem = _blob_layout_problem(
            lambda index, name: lib.pyxy_blob_offset(index), lib.pyxy_sizeof_blob(), "struct pyxy_blob"
        ) or config_layout_problem(lib)
        if problem is not None:
            raise NativeLibraryError(
                f"{path}: {problem} (built with PYXY_MOMENTS=0 or another ABI?); rebuild: {_how_to_build()}"
            )
        _lib = lib
        return lib


def available() -> bool:
    """Whether the C library can be loaded."""
    try:
        load()
    except NativeLibraryError:
        return False
    return True


def max_width() -> int:
    """The widest region (pixels) the loaded library processes (its PYXY_MAX_WIDTH)."""
    return int(load().pyxy_max_width())


def _check(result: int, what: str) -> int:
    if result < 0:
        raise PyxyError(f"{what} failed in the C library: {_ERRORS.get(result, result)}")
    return result


# --------------------------------------------------------------------------- colour


def build_tables(signatures: SignatureSet) -> Tables:
    """C's classification tables of ``signatures``: ``pyxy_tables_add`` on each enabled slot's effective box.

    Each enabled signature's :meth:`~pyxy.Signature.effective_box` is the C
    ``pyxy_signature``; the result's :attr:`Tables.boxes` equal
    :func:`pyxy.color.signature_boxes`.
    """
    from pyxy.signatures import as_signature_set

    lib = load()
    tables = Tables()
    _check(lib.pyxy_tables_clear(ctypes.byref(tables)), "pyxy_tables_clear")
    for slot, sig in as_signature_set(signatures).enabled_items():
        (h0, h1), (s0, s1), (v0, v1) = sig.effective_box()
        box = _Signature(h0, h1, s0, s1, v0, v1)
        _check(lib.pyxy_tables_add(ctypes.byref(tables), slot, ctypes.byref(box)), "pyxy_tables_add")
    return tables


def _pixels(frame: np.ndarray) -> np.ndarray:
    """``frame`` as C-contiguous uint8 pixels; other dtypes are refused (C would read each value's low byte)."""
    if not isinstance(frame, np.ndarray):
        raise FrameTypeError(f"pixels must be a numpy array of dtype uint8, got {describe(frame)}")
    if isinstance(frame, np.ma.MaskedArray):
        raise FrameTypeError("pixels must be a plain numpy array, got a masked array (its mask would be ignored)")
    if frame.dtype != np.uint8:
        raise FrameTypeError(f"pixels must have dtype uint8 (8-bit colour levels), got dtype {frame.dtype}")
    if frame.ndim < 1 or frame.shape[-1] != 3:
        raise FrameError(f"pixels must have a last axis of 3 channels, got shape {frame.shape}")
    return np.ascontiguousarray(frame)


def hsv_full(frame: np.ndarray, channels: Literal["rgb", "bgr"] = "rgb") -> np.ndarray:
    """C's ``pyxy_hsv`` of every pixel of ``frame`` (uint8, any shape ending in 3): H, S, V as :func:`pyxy.hsv_full`."""
    order = _CHANNELS[check_channels(channels)]
    pixels = _pixels(frame)
    out = np.empty_like(pixels)
    _check(load().pyxy_hsv_row(pixels, pixels.size // 3, order, out), "pyxy_hsv_row")
    return out


def classify(
    frame: np.ndarray, tables: Tables | NativeTables, channels: Literal["rgb", "bgr"] | None = None
) -> np.ndarray:
    """C's per-pixel signature (0..7) of ``frame`` (uint8, any shape ending in 3), as :func:`pyxy.classify`.

    ``tables`` come from :func:`build_tables` (``channels`` default ``"rgb"``)
    or :func:`tables_for` (``channels`` default: the tables' own).
    """
    pixels = _pixels(frame)
    out = np.empty(pixels.shape[:-1], np.uint8)
    if isinstance(tables, NativeTables):
        order = tables.channels if channels is None else _CHANNELS[check_channels(channels)]
        tables = tables.tables
    elif isinstance(tables, Tables):
        order = _CHANNELS[check_channels(channels or "rgb")]
    else:
        raise ParameterError(f"tables must be pyxy.native.Tables or NativeTables, got {describe(tables)}")
    _check(load().pyxy_classify_row(ctypes.byref(tables), order, pixels, out.size, out), "pyxy_classify_row")
    return out


class NativeTables:
    """C tables and channel order for :func:`find_blobs` (what ``pyxy_config`` points at). Not to be changed."""

    __slots__ = ("__weakref__", "address", "channels", "tables")

    def __init__(self, tables: Tables, channels: Literal["rgb", "bgr"]) -> None:
        if not isinstance(tables, Tables):
            raise ParameterError(f"tables must be pyxy.native.Tables (from build_tables), got {describe(tables)}")
        self.channels = _CHANNELS[check_channels(channels)]
        self.tables = Tables.from_buffer_copy(tables)  # a private copy: what the C kernel reads stays as built
        self.address = ctypes.addressof(self.tables)


_tables_cache: weakref.WeakKeyDictionary[ColourTable, NativeTables] = weakref.WeakKeyDictionary()
_tables_lock = threading.Lock()


def tables_for(colour_table: ColourTable, signatures: SignatureSet) -> NativeTables:
    """The :class:`NativeTables` of a Pipeline's ``colour_table`` (built for ``signatures``), cached with it.

    A :class:`~pyxy.color.ColourTable` stands for one set of signature
    boxes and one channel order, so the C tables are built once per colour
    table, not per frame; they are checked to hold the colour table's boxes.
    """
    with _tables_lock:
        found = _tables_cache.get(colour_table)
    if found is None:
        tables = build_tables(signatures)
        if not np.array_equal(tables.boxes, colour_table.boxes):  # the two descriptions must agree
            raise ParameterError("the colour table was not built for these signatures")
        found = NativeTables(tables, colour_table.channels)
        with _tables_lock:
            _tables_cache[colour_table] = found
    return found


# --------------------------------------------------------------------------- blobs


class _Workspace(threading.local):
    """Per thread: a ``pyxy_state`` and a blob buffer, reused between frames."""

    def __init__(self) -> None:
        self.state: ctypes.Array[ctypes.c_char] | None = None
        self.blobs = np.empty(0, BLOB_DTYPE)
        self.config = _Config()
        self.count = ctypes.c_size_t(0)


_workspace = _Workspace()


def _state(lib: ctypes.CDLL) -> ctypes.Array[ctypes.c_char]:
    if _workspace.state is None:
        _workspace.state = ctypes.create_string_buffer(lib.pyxy_sizeof_state())
    return _workspace.state


def _blob_buffer(capacity: int) -> np.ndarray:
    if len(_workspace.blobs) < capacity:
        _workspace.blobs = np.empty(capacity, BLOB_DTYPE)
    return _workspace.blobs


def _check_region(frame: np.ndarray, x0: int, x1: int, y0: int, y1: int, lib: ctypes.CDLL) -> None:
    rows, cols = frame.shape[0], frame.shape[1]
    if not (0 <= x0 < x1 <= cols and 0 <= y0 < y1 <= rows):
        raise FrameError(f"region x {x0}..{x1}, y {y0}..{y1} is empty or outside the {cols}x{rows} frame")
    if x1 - x0 > lib.pyxy_max_width():
        raise FrameError(
            f"the native backend's library handles regions up to {lib.pyxy_max_width()} px wide, got {x1 - x0}; "
            f"rebuild with 'make -C native HOST_MAX_WIDTH=...' or use PYXY_BACKEND=numba"
        )
    if cols > _MAX_COORDINATE or rows > _MAX_COORDINATE + 1:
        raise FrameError(f"the native backend handles frames up to 65535 x 65536 px, got {cols}x{rows}")


def find_blobs(
    frame: np.ndarray,
    tables: NativeTables,
    min_run: int,
    min_area: int,
    x0: int,
    x1: int,
    y0: int,
    y1: int,
    out: np.ndarray,
) -> int:
    """Find the blobs of ``frame[y0:y1, x0:x1]`` in C; write blob records to ``out``; return how many.

    The contract of ``pyxy._kernels.blobs.find_blobs`` (same records, same
    order), with the signature boxes replaced by :class:`NativeTables`:
    when the region holds more blobs than ``out`` has room for, the return
    value is the number of blobs (``out``'s length plus the C kernel's
    ``pyxy_dropped``) and ``out`` holds some of them, so the caller finds
    them again with a large enough ``out``.

    Parameters
    ----------
    frame : uint8[H, W, 3], pixels packed (strides (any, 3, 1)); copied otherwise
    tables : the signatures' C tables and channel order (:func:`tables_for`)
    min_run : int, 1..65535, shorter runs are dropped
    min_area : int, 0..2**31 - 1, smaller blobs are not written
    x0, x1, y0, y1 : the region, 0 <= x0 < x1 <= W, 0 <= y0 < y1 <= H
    out : RAW_BLOB_DTYPE[n], C-contiguous
    """
    lib = load()
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
        raise FrameTypeError(f"frame must be a uint8[H, W, 3] numpy array, got {describe(frame)}")
    min_run = check_int(min_run, "min_run", minimum=1, maximum=MAX_SIDE)
    min_area = check_int(min_area, "min_area", minimum=0)
    x0, x1, y0, y1 = (check_int(v, name, minimum=0, maximum=MAX_SIDE + 1) for v, name in
                      ((x0, "x0"), (x1, "x1"), (y0, "y0"), (y1, "y1")))  # fmt: skip
    if frame.strides[1:] != (3, 1) or frame.strides[0] < 3 * frame.shape[1]:
        frame = np.ascontiguousarray(frame)
    _check_region(frame, x0, x1, y0, y1, lib)
    if out.ndim != 1 or out.dtype != RAW_BLOB_DTYPE or not out.flags.c_contiguous or not out.flags.writeable:
        raise ParameterError(f"out must be a writeable, C-contiguous RAW_BLOB_DTYPE[n] array, got {describe(out)}")
    capacity = len(out)
    config = _workspace.config
    config.tables = tables.address
    config.min_area = min_area
    config.min_run = min_run
    config.frame_width = frame.shape[1]
    config.x0, config.x1, config.y0 = x0, x1, y0
    config.channels = tables.channels
    count = _workspace.count
    result = lib.pyxy_find_blobs(
        _state(lib), ctypes.byref(config), frame, frame.strides[0], y1 - y0, out, capacity, ctypes.byref(count)
    )
    if result == PYXY_DROPPED:  # out was full: say how many there are, for a caller to make room
        return capacity + int(lib.pyxy_dropped(_state(lib)))
    _check(result, "pyxy_find_blobs")
    return count.value


class Stream:
    """The C kernel's row-by-row API: ``begin``, ``push_row`` for each row, ``end``.

    For cameras that deliver a frame line by line: only two rows of runs are
    ever held. ``end()`` returns the blob records (as :func:`find_blobs` writes them).

    Parameters
    ----------
    tables:
        :class:`NativeTables` (or :class:`Tables` from :func:`build_tables`, RGB pixels).
    frame_width:
        Pixels per row (each pushed row has this many): 1..:func:`max_width`
        (the library's PYXY_MAX_WIDTH; at most 65535).
    min_run, min_area:
        As for :class:`pyxy.Pipeline` (1..65535 and 0..2**31 - 1).
    capacity:
        Most blobs kept (0..2**31 - 1); when more finish, the largest are
        kept and :attr:`dropped` counts the others.

    Raises
    ------
    ParameterError
        A value out of its range (nothing is cut to fit a C field).
    """

    def __init__(
        self,
        tables: NativeTables | Tables,
        frame_width: int,
        *,
        min_run: int = 2,
        min_area: int = 20,
        capacity: int = 1024,
    ) -> None:
        self._lib = load()
        widest = int(self._lib.pyxy_max_width())
        frame_width = check_int(frame_width, f"frame_width (this library's PYXY_MAX_WIDTH is {widest})",
                                minimum=1, maximum=widest)  # fmt: skip
        min_run = check_int(min_run, "min_run", minimum=1, maximum=MAX_SIDE)
        min_area = check_int(min_area, "min_area", minimum=0)
        capacity = check_int(capacity, "capacity", minimum=0)
        self._tables = tables if isinstance(tables, NativeTables) else NativeTables(tables, "rgb")
        self._state = ctypes.create_string_buffer(self._lib.pyxy_sizeof_state())
        self._blobs = np.empty(capacity, BLOB_DTYPE)
        self._config = _Config(
            self._tables.address, min_area, min_run, frame_width, 0, frame_width, 0, self._tables.channels
        )
        self._width = frame_width
        self.dropped = 0

    def begin(self) -> None:
        """Start a frame."""
        _check(
            self._lib.pyxy_begin(self._state, ctypes.byref(self._config), self._blobs, len(self._blobs)), "pyxy_begin"
        )

    def push_row(self, row: np.ndarray) -> None:
        """Process the next row: ``uint8[frame_width, 3]``."""
        row = _pixels(row)
        if row.shape != (self._width, 3):
            raise FrameError(f"row must have shape ({self._width}, 3), got {row.shape}")
        _check(self._lib.pyxy_push_row(self._state, row.ctypes.data), "pyxy_push_row")

    def end(self) -> np.ndarray:
        """Finish the frame: its raw blob records (:data:`~pyxy.RAW_BLOB_DTYPE`)."""
        count = ctypes.c_size_t(0)
        result = _check(self._lib.pyxy_end(self._state, ctypes.byref(count)), "pyxy_end")
        self.dropped = int(self._lib.pyxy_dropped(self._state)) if result == PYXY_DROPPED else 0
        return self._blobs[: count.value].copy()


# --------------------------------------------------------------------------- blocks and wire


def _blob_records(raw: np.ndarray) -> np.ndarray:
    """A private, contiguous copy (``pyxy_select`` sorts in place)."""
    if not isinstance(raw, np.ndarray) or raw.dtype != BLOB_DTYPE:
        raise ParameterError(f"raw must be a RAW_BLOB_DTYPE array, got {describe(raw)}")
    return np.array(raw, dtype=BLOB_DTYPE, copy=True).reshape(-1)


def select_blobs(
    raw: np.ndarray, max_blocks: int | None = None, max_blocks_per_signature: int | None = None
) -> list[tuple[int, int, int, int, int, int, int]]:
    """C's ``pyxy_select`` on blob records: ``(signature, x, y, width, height, angle, area)`` per block, in order."""
    lib = load()
    max_blocks = check_int(max_blocks, "max_blocks", minimum=0, allow_none=True)
    max_blocks_per_signature = check_int(
        max_blocks_per_signature, "max_blocks_per_signature", minimum=0, allow_none=True
    )
    blobs = _blob_records(raw)
    limit = len(blobs) if max_blocks is None else min(max_blocks, len(blobs))
    out = np.zeros(limit, _BLOCK_DTYPE)
    count = ctypes.c_size_t(0)
    per_signature = _NO_LIMIT if max_blocks_per_signature is None else max_blocks_per_signature
    _check(lib.pyxy_select(blobs, len(blobs), per_signature, out, limit, ctypes.byref(count)), "pyxy_select")
    return [
        (int(b["signature"]), int(b["x"]), int(b["y"]), int(b["width"]), int(b["height"]), int(b["angle"]),
         int(b["area"]))
        for b in out[: count.value]
    ]  # fmt: skip


def _block_array(blocks: Iterable[Block]) -> np.ndarray:
    items: Sequence[Block] = list(blocks)
    array = np.zeros(len(items), _BLOCK_DTYPE)
    for i, b in enumerate(items):
        fields = (b.signature, b.x, b.y, b.width, b.height)
        if not all(0 <= v <= 0xFFFF for v in fields) or not -0x8000 <= b.angle <= 0x7FFF:
            raise ProtocolError(f"blocks[{i}] does not fit the C pyxy_block (16-bit fields): {b}")
        array[i] = (
            b.area or 0, *fields, b.angle, 0 if b.index is None else b.index, 0 if b.age is None else b.age
        )  # fmt: skip
    return array


def encode_pixy1_frame(blocks: Iterable[Block], link: Literal["uart", "i2c", "spi"] = "uart") -> bytes:
    """C's ``pyxy_pixy1_encode_frame``: the bytes of ``pyxy.protocol.pixy1.encode_frame``."""
    lib = load()
    if not isinstance(link, str) or link not in _LINKS:
        raise ParameterError(f"link must be 'uart', 'i2c' or 'spi', got {describe(link)}")
    array = _block_array(blocks)
    size = lib.pyxy_pixy1_frame_size(array, len(array))
    buf = np.zeros(max(size, 1), np.uint8)
    length = ctypes.c_size_t(0)
    result = lib.pyxy_pixy1_encode_frame(array, len(array), _LINKS[link], buf, size, ctypes.byref(length))
    if result == -9:
        raise ProtocolError("a block has signature 0, or a normal block (signature 1..7) has an angle")
    _check(result, "pyxy_pixy1_encode_frame")
    return buf[: length.value].tobytes()


def encode_pixy2_blocks(blocks: Iterable[Block], sigmap: int = 0xFF, max_blocks: int = 0xFF) -> bytes:
    """C's ``pyxy_pixy2_encode_blocks``: the getBlocks reply for ``GetBlocks(sigmap, max_blocks)``."""
    lib = load()
    sigmap = check_int(sigmap, "sigmap", minimum=0, maximum=0xFF)
    max_blocks = check_int(max_blocks, "max_blocks", minimum=0, maximum=0xFF)
    array = _block_array(blocks)
    buf = np.zeros(6 + 14 * 18, np.uint8)
    length = ctypes.c_size_t(0)
    _check(
        lib.pyxy_pixy2_encode_blocks(array, len(array), sigmap, max_blocks, buf, len(buf), ctypes.byref(length)),
        "pyxy_pixy2_encode_blocks",
    )
    return buf[: length.value].tobytes()
