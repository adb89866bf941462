"""Parameter bounds over the public API, and the kernel-side failures of the robustness campaign.

Every integer parameter has an upper bound its kernel can hold
(``pyxy._validate``: 65535 for sides, lengths and distances, 2**31 - 1 for
counts and areas), checked at construction with a ParameterError that names
the argument; the largest accepted value works on every backend. Then the
native boundary (silent truncation to the C struct's 16-bit fields, float
pixels wrapped to bytes), masked-array frames, reassigning signatures while
other threads process frames, and output buffers that grow on demand
instead of being sized for the worst case.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import naive
import pyxy
from pyxy import _validate, colorcodes, native
from pyxy.pipeline import select_blocks
from pyxy.rules import BlockRules
from pyxy.teach import teach
from pyxy.tracker import Tracker

RED = (220, 20, 20)
SIGS = pyxy.SignatureSet({1: pyxy.Signature(hue=(245, 10), saturation=(120, 255))})
HUGE = (2**31, 2**32, 2**63, 2**64, 10**30)


def red_frame() -> np.ndarray:
    frame = np.zeros((60, 80, 3), np.uint8)
    frame[10:30, 10:40] = RED
    return frame


def native_tables() -> native.NativeTables:
    return native.tables_for(pyxy.Pipeline(SIGS)._state.table, SIGS)


needs_native = pytest.mark.skipif(not native.available(), reason="the pyxy C library is not built")


# --------------------------------------------------------------------------- bounds, whole public API

#: (what, build(value), the largest value accepted)
BOUNDED: list[tuple[str, Callable[[Any], object], int | None]] = [
    ("min_run", lambda v: pyxy.Pipeline(SIGS, min_run=v), _validate.MAX_SIDE),
    ("min_area", lambda v: pyxy.Pipeline(SIGS, min_area=v), _validate.MAX_INT),
    ("max_blocks", lambda v: pyxy.Pipeline(SIGS, max_blocks=v), _validate.MAX_INT),
    ("max_blocks_per_signature", lambda v: pyxy.Pipeline(SIGS, max_blocks_per_signature=v), _validate.MAX_INT),
    ("color_code_distance", lambda v: pyxy.Pipeline(SIGS, color_code_distance=v), _validate.MAX_SIDE),
    ("threads", lambda v: pyxy.Pipeline(SIGS, threads=v), 256),
    ("roi x", lambda v: pyxy.Pipeline(SIGS, roi=(v, 0, 1, 1)), _validate.MAX_SIDE - 1),
    ("roi y", lambda v: pyxy.Pipeline(SIGS, roi=(0, v, 1, 1)), _validate.MAX_SIDE - 1),
    ("roi width", lambda v: pyxy.Pipeline(SIGS, roi=(0, 0, v, 1)), _validate.MAX_SIDE),
    ("roi height", lambda v: pyxy.Pipeline(SIGS, roi=(0, 0, 1, v)), _validate.MAX_SIDE),
    ("max_blocks", lambda v: select_blocks(np.zeros(0, pyxy.RAW_BLOB_DTYPE), max_blocks=v), _validate.MAX_INT),
    (
        "max_blocks_per_signature",
        lambda v: select_blocks(np.zeros(0, pyxy.RAW_BLOB_DTYPE), max_blocks_per_signature=v),
        _validate.MAX_INT,
    ),
    (
        "distance",
        lambda v: colorcodes.combine_color_codes(np.zeros(0, pyxy.RAW_BLOB_DTYPE), frozenset({1}), "enabled", v),
        _validate.MAX_SIDE,
    ),
    ("max_age", lambda v: Tracker(None, max_age=v), _validate.MAX_INT),
    ("lost_after", lambda v: Tracker(None, lost_after=v), _validate.MAX_INT),
    ("frame_size width", lambda v: Tracker(None, frame_size=(v, 10)), _validate.MAX_SIDE),
    ("frame_size height", lambda v: Tracker(None, frame_size=(10, v)), _validate.MAX_SIDE),
    ("min_area", lambda v: BlockRules(min_area=v), _validate.MAX_INT),
    ("max_blocks", lambda v: BlockRules(max_blocks=v), _validate.MAX_INT),
    # teach clips a roi to the image (and warns), so only the bound is checked: -(2**31 - 1)..2**31 - 1.
    ("roi", lambda v: teach(np.full((20, 30, 3), RED, np.uint8), roi=(2, 2, v, 5)), None),
    ("point", lambda v: teach(red_frame(), point=(v, 12)), None),
]


@pytest.mark.parametrize(("what", "build", "largest"), BOUNDED, ids=[f"{i}-{b[0]}" for i, b in enumerate(BOUNDED)])
@pytest.mark.parametrize("value", [*HUGE, -(2**63)])
def test_integer_parameters_out_of_range_are_parameter_errors(
    what: str, build: Callable[[Any], object], largest: int | None, value: int
) -> None:
    if largest is not None and 0 <= value <= largest:
        pytest.skip("in range")
    with pytest.raises(pyxy.ParameterError, match=what.split()[0]):
        build(value)
    with pytest.raises(pyxy.ParameterError, match=what.split()[0]):
        build(np.uint64(min(value, 2**64 - 1)) if value >= 0 else np.int64(value))


@pytest.mark.parametrize(("what", "build", "largest"), [b for b in BOUNDED if b[2] is not None])
def test_the_largest_accepted_value_is_accepted(what: str, build: Callable[[Any], object], largest: int) -> None:
    build(largest)
    with pytest.raises(pyxy.ParameterError, match=what.split()[0]):
        build(largest + 1)


@pytest.mark.usefixtures("backend")
@pytest.mark.parametrize(
    "options",
    [
        {"min_run": _validate.MAX_SIDE},
        {"min_area": _validate.MAX_INT},
        {"max_blocks": _validate.MAX_INT, "max_blocks_per_signature": _validate.MAX_INT},
        {"color_code_distance": _validate.MAX_SIDE, "color_codes": "only"},
        {"min_run": _validate.MAX_SIDE, "rules": "exact"},
        {"min_area": _validate.MAX_INT, "rules": "exact"},
        {"max_blocks": _validate.MAX_INT, "max_blocks_per_signature": _validate.MAX_INT, "rules": "exact"},
        {"color_code_distance": _validate.MAX_SIDE, "color_codes": "only", "rules": "exact"},
    ],
)
def test_bounds_hold_in_the_kernels(options: dict[str, Any]) -> None:
    """The largest values run on every backend and every frame (before: OverflowError on some frames)."""
    pipe = pyxy.Pipeline(SIGS, **options)
    for frame, blobs in (
        (red_frame(), 1),
        (np.zeros((3, 3, 3), np.uint8), 0),
        (np.full((20, 30, 3), RED, np.uint8), 1),
    ):
        blocks = pipe.process(frame)
        if "min_run" in options or "min_area" in options or options.get("color_codes") == "only":
            assert len(blocks) == 0
        else:
            assert len(blocks) == blobs


# --------------------------------------------------------------------------- the native boundary


@needs_native
@pytest.mark.parametrize(
    ("kwargs", "what"),
    [
        ({"frame_width": 70000}, "frame_width"),
        ({"frame_width": 0}, "frame_width"),
        ({"frame_width": 2**16}, "frame_width"),
        ({"frame_width": 100, "min_run": 65537}, "min_run"),
        ({"frame_width": 100, "min_run": 0}, "min_run"),
        ({"frame_width": 100, "min_area": -1}, "min_area"),
        ({"frame_width": 100, "min_area": 2**32}, "min_area"),
        ({"frame_width": 100, "capacity": -1}, "capacity"),
        ({"frame_width": 100, "capacity": 2**63}, "capacity"),
        ({"frame_width": 100, "min_run": 2.0}, "min_run"),
    ],
)
def test_native_stream_checks_its_ranges(kwargs: dict[str, Any], what: str) -> None:
    """Before: the values were cast to the C struct's fields (70000 -> 4464, 65537 -> 1, -1 -> 2**32 - 1)."""
    with pytest.raises(pyxy.ParameterError, match=what):
        native.Stream(native_tables(), **kwargs)


@needs_native
def test_native_stream_wider_than_the_library_is_refused() -> None:
    with pytest.raises(pyxy.ParameterError, match=f"frame_width.*{native.max_width()}"):
        native.Stream(native_tables(), native.max_width() + 1)


@needs_native
def test_native_stream_finds_a_blob_far_along_a_wide_row() -> None:
    width = min(native.max_width(), 6000)
    stream = native.Stream(native_tables(), width, min_area=1)
    stream.begin()
    row = np.zeros((width, 3), np.uint8)
    row[width - 1000 : width - 990] = RED
    for _ in range(3):
        stream.push_row(row)
    (blob,) = stream.end()
    assert (blob["left"], blob["right"], blob["area"]) == (width - 1000, width - 991, 30)


@needs_native
@pytest.mark.parametrize(
    ("call", "what"),
    [
        (lambda: native.select_blobs(np.zeros(0, native.BLOB_DTYPE), max_blocks=2**64), "max_blocks"),
        (lambda: native.select_blobs(np.zeros(0, native.BLOB_DTYPE), max_blocks=-1), "max_blocks"),
        (
            lambda: native.select_blobs(np.zeros(0, native.BLOB_DTYPE), max_blocks_per_signature=2**64),
            "max_blocks_per_signature",
        ),
        (lambda: native.encode_pixy2_blocks([], sigmap=256), "sigmap"),
        (lambda: native.encode_pixy2_blocks([], max_blocks=-1), "max_blocks"),
        (lambda: native.encode_pixy1_frame([], link="usb"), "link"),  # type: ignore[arg-type]
        (lambda: native.hsv_full(np.zeros((2, 3), np.uint8), channels="hsv"), "channels"),  # type: ignore[arg-type]
        (
            lambda: native.find_blobs(
                red_frame(), native_tables(), 2**63, 0, 0, 80, 0, 60, np.zeros(10, native.BLOB_DTYPE)
            ),
            "min_run",
        ),
        (
            lambda: native.find_blobs(
                red_frame(), native_tables(), 1, -1, 0, 80, 0, 60, np.zeros(10, native.BLOB_DTYPE)
            ),
            "min_area",
        ),
    ],
)
def test_native_functions_check_their_ranges(call: Callable[[], object], what: str) -> None:
    with pytest.raises(pyxy.ParameterError, match=what):
        call()


@needs_native
@pytest.mark.parametrize("function", [native.hsv_full, lambda f: native.classify(f, native_tables())])
@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.int64, np.uint16])
def test_native_colour_functions_refuse_other_dtypes(function: Callable[[np.ndarray], object], dtype: Any) -> None:
    """Before: ``native.hsv_full(np.array([[300.7, 0, 0]]))`` gave hue 0, value 44 (300.7 wrapped to a byte)."""
    with pytest.raises(pyxy.FrameTypeError, match="uint8"):
        function(np.array([[300.7, 0, 0]]).astype(dtype))


@needs_native
def test_native_library_reports_its_build() -> None:
    """The library says which header it was built from; load() compares it with these bindings."""
    lib = native.load()
    assert lib.pyxy_abi_version() == native.ABI_VERSION
    assert native.config_layout_problem(lib) is None
    assert lib.pyxy_check_build(native.ABI_VERSION, lib.pyxy_sizeof_state(), 64, native.max_width()) == 0
    # A program built from another header (another PYXY_MAX_WIDTH, so another pyxy_state) is refused.
    assert lib.pyxy_check_build(native.ABI_VERSION, 50640, 64, 320) == -10
    assert lib.pyxy_check_build(native.ABI_VERSION + 1, lib.pyxy_sizeof_state(), 64, native.max_width()) == -10


def test_a_library_of_another_layout_is_a_native_library_error() -> None:
    class Fake:
        def pyxy_sizeof_config(self) -> int:
            return 24

        def pyxy_config_offset(self, field: int) -> int:
            return [0, 8, 12, 16, 14, 18, 20, 22][field]

    problem = native.config_layout_problem(Fake())
    assert problem is not None
    assert "pyxy_config" in problem


# --------------------------------------------------------------------------- frames


@pytest.mark.parametrize(
    "call",
    [
        lambda f: pyxy.Pipeline(SIGS).process(f),
        lambda f: pyxy.Pipeline(SIGS).find_blobs(f),
        lambda f: pyxy.classify(f, SIGS),
        lambda f: pyxy.hsv_full(f),
        lambda f: teach(f, roi=(12, 12, 20, 10)),
    ],
)
def test_masked_arrays_are_refused(call: Callable[[np.ndarray], object]) -> None:
    """Before: the mask was ignored, and a fully masked frame still gave its blob."""
    frame = np.ma.MaskedArray(red_frame(), mask=np.ones((60, 80, 3), bool))
    with pytest.raises(pyxy.FrameTypeError, match="masked"):
        call(frame)


@needs_native
def test_native_refuses_masked_arrays() -> None:
    with pytest.raises(pyxy.FrameTypeError, match="masked"):
        native.hsv_full(np.ma.MaskedArray(red_frame()))


# --------------------------------------------------------------------------- signatures swapped under load


def test_reassigning_signatures_while_threads_process() -> None:
    """Before: 14-33 of 400 results matched neither set (the table of one and the colour codes of the other)."""
    codes = pyxy.SignatureSet(
        {
            1: pyxy.Signature(hue=(245, 10), saturation=(120, 255), color_code=True),
            2: pyxy.Signature(hue=(160, 185), saturation=(120, 255), color_code=True),
        }
    )
    plain = pyxy.SignatureSet(
        {
            1: pyxy.Signature(hue=(70, 100), saturation=(120, 255)),
            2: pyxy.Signature(hue=(35, 50), saturation=(120, 255)),
        }
    )
    frame = np.full((120, 160, 3), 90, np.uint8)
    frame[40:64, 20:44] = (230, 30, 30)
    frame[40:64, 46:70] = (30, 30, 230)
    frame[80:100, 100:130] = (30, 210, 30)
    frame[10:30, 100:130] = (230, 230, 30)
    expected = [pyxy.Pipeline(s, rules="exact").process(frame) for s in (codes, plain)]
    assert expected[0] != expected[1]
    pipe = pyxy.Pipeline(codes, rules="exact")
    stop = threading.Event()
    wrong: list[pyxy.Blocks] = []
    done = [0]

    def swap() -> None:
        while not stop.is_set():
            pipe.signatures = plain
            pipe.signatures = codes

    def work() -> None:
        for _ in range(300):
            got = pipe.process(frame)
            if got not in expected:
                wrong.append(got)
            done[0] += 1

    swapper = threading.Thread(target=swap)
    workers = [threading.Thread(target=work) for _ in range(2)]
    swapper.start()
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    stop.set()
    swapper.join()
    assert done[0] == 600
    assert wrong == []


# --------------------------------------------------------------------------- output buffers grow on demand


def checkerboard(rows: int, cols: int) -> np.ndarray:
    yy, xx = np.mgrid[0:rows, 0:cols]
    frame = np.zeros((rows, cols, 3), np.uint8)
    frame[(yy + xx) % 2 == 0] = RED
    return frame


@pytest.mark.usefixtures("backend")
@pytest.mark.parametrize("threads", [1, 2])
def test_more_blobs_than_the_first_buffer_holds(threads: int) -> None:
    """A checkerboard: one blob per red pixel, far more than the first output buffer holds."""
    frame = checkerboard(120, 200)
    pipe = pyxy.Pipeline(SIGS, min_run=1, min_area=0, max_blocks=None, rules="exact", threads=threads)
    raw = pipe.find_blobs(frame)
    assert len(raw) == 120 * 200 // 2
    assert sorted(zip(raw["left"].tolist(), raw["top"].tolist(), strict=True)) == sorted(
        (x, y) for y in range(120) for x in range(200) if (x + y) % 2 == 0
    )
    assert len(pipe.process(frame)) == len(raw)
    small = frame[:12, :14]
    expected = naive.process(small, SIGS, min_run=1, min_area=0, max_blocks=None, rules="exact")
    assert list(pipe.process(small)) == expected
    assert len(pipe.process(frame)) == len(raw)  # the grown buffer again


_BIG_FRAME = textwrap.dedent(
    """
    import resource, sys
    import numpy as np
    import pyxy
    from pyxy import _backend
    sigs = pyxy.SignatureSet({1: pyxy.Signature(hue=(245, 10), saturation=(120, 255))})
    pipe = pyxy.Pipeline(sigs, min_run=1, min_area=0, rules="exact")
    frame = np.zeros((6000, 6000, 3), np.uint8)
    frame[100:200, 5000:5100] = (220, 20, 20)
    with _backend.using(sys.argv[1]):
        pipe.process(frame[:8, :8])  # compile and load before the limit
        # 1 GiB more address space than now: the worst case (36 million blobs, 2.3 GB of records) cannot fit.
        with open("/proc/self/status") as status:
            vm = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize"))
        resource.setrlimit(resource.RLIMIT_AS, (vm + 2**30, resource.getrlimit(resource.RLIMIT_AS)[1]))
        (block,) = pipe.process(frame)
    print(block.x, block.y, block.width, block.height)
    """
)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc and RLIMIT_AS")
@pytest.mark.usefixtures("backend")
def test_a_big_frame_with_one_blob_needs_no_worst_case_buffer(backend: str) -> None:
    """Before: the output was sized for the worst case, one blob per pixel (23 GiB for 20000 x 20000)."""
    result = subprocess.run(
        [sys.executable, "-c", _BIG_FRAME, backend], capture_output=True, text=True, timeout=120, check=False
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.split() == ["5050", "150", "100", "100"]
