"""The C kernel (native/) against the Python pyxy: colours, blob records, Blocks, selection, wire bytes.

Tests marked with the ``backend`` fixture (tests/conftest.py) run once per
available backend; the others compare the two backends directly and are
skipped when the C library is not built (``make -C native``).
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import naive
import pyxy
from conftest import ASTRONAUT, DATA, load_rgb
from pyxy import _backend, native
from pyxy._kernels import blobs as kb
from pyxy.cli import main
from pyxy.color import LOWEST_BIT, colour_table, signature_boxes
from pyxy.export_c import c_header
from pyxy.pipeline import select_blocks
from pyxy.protocol import pixy1, pixy2
from strategies import SIGNATURES, options, scenes, signature_sets

NATIVE = Path(__file__).resolve().parents[1] / "native"
needs_native = pytest.mark.skipif(not native.available(), reason="the C library is not built (make -C native)")
ASTRONAUT_SIGS = pyxy.sample.astronaut_signatures()
ALL_COLOURS = np.arange(1 << 24, dtype=np.uint32)


def every_colour() -> np.ndarray:
    """All 2**24 colours as a 4096 x 4096 x 3 frame."""
    c = ALL_COLOURS
    return np.stack([(c >> 16) & 255, (c >> 8) & 255, c & 255], -1).astype(np.uint8).reshape(4096, 4096, 3)


def numba_find_blobs(
    frame: np.ndarray, boxes: np.ndarray, bgr: bool, min_run: int, min_area: int, x0: int, x1: int, y0: int, y1: int,
    out: np.ndarray,
) -> int:  # fmt: skip
    """The numba kernel (``pyxy._kernels.blobs.find_blobs``) with its scratch made here."""
    work = np.empty(kb.work_size(x1 - x0, min_run), np.int64)
    row_bytes = np.empty(kb.row_bytes_size(x1 - x0), np.uint8)
    return int(kb.find_blobs(frame, boxes, bgr, min_run, min_area, x0, x1, y0, y1, out, work, row_bytes))


def both_kernels(
    frame: np.ndarray,
    sigs: pyxy.SignatureSet,
    min_run: int,
    min_area: int,
    roi: tuple[int, int, int, int] | None = None,
    channels: str = "rgb",
) -> np.ndarray:
    """Blob records of the numba and the C kernel on one frame; asserts they are identical (order too)."""
    rows, cols = frame.shape[:2]
    x0, x1, y0, y1 = roi or (0, cols, 0, rows)
    table = colour_table(sigs, channels)  # type: ignore[arg-type]
    capacity = kb.output_capacity(y1 - y0, x1 - x0, min_run, min_area)
    numba_blobs = np.zeros(capacity, kb.RAW_BLOB_DTYPE)
    c_blobs = np.zeros(capacity, kb.RAW_BLOB_DTYPE)
    packed = np.ascontiguousarray(frame)  # the numba kernel's contract; C reads strided rows in place
    n = numba_find_blobs(packed, table.boxes, channels == "bgr", min_run, min_area, x0, x1, y0, y1, numba_blobs)
    m = native.find_blobs(frame, native.tables_for(table, sigs), min_run, min_area, x0, x1, y0, y1, c_blobs)
    assert m == n
    assert np.array_equal(c_blobs[:m], numba_blobs[:n])  # field by field, record by record
    assert np.array_equal(c_blobs[m:], np.zeros(capacity - m, kb.RAW_BLOB_DTYPE))  # nothing written past them
    return c_blobs[:m]


def by_bit_tables(frame: np.ndarray, sigs: pyxy.SignatureSet, channels: str) -> np.ndarray:
    """Pixy's definition: the lowest set bit of HClass[h] & SClass[s] & VClass[v] of cv2's HSV_FULL."""
    code = cv2.COLOR_RGB2HSV_FULL if channels == "rgb" else cv2.COLOR_BGR2HSV_FULL
    hsv = cv2.cvtColor(frame, code)
    hue, saturation, value = pyxy.class_tables(sigs)
    return np.asarray(LOWEST_BIT[hue[hsv[..., 0]] & saturation[hsv[..., 1]] & value[hsv[..., 2]]])


# --------------------------------------------------------------------------- colour: all 2**24 colours


@needs_native
@pytest.mark.parametrize("channels", ["rgb", "bgr"])
def test_hsv_of_every_colour_equals_opencv(channels: str) -> None:
    frame = every_colour()
    code = cv2.COLOR_RGB2HSV_FULL if channels == "rgb" else cv2.COLOR_BGR2HSV_FULL
    np.testing.assert_array_equal(native.hsv_full(frame, channels), cv2.cvtColor(frame, code))  # type: ignore[arg-type]


@needs_native
@pytest.mark.parametrize(
    "sigs",
    [
        ASTRONAUT_SIGS,
        pyxy.SignatureSet(dict(enumerate(SIGNATURES[:7], 1))),  # overlaps: the lowest slot wins
        pyxy.SignatureSet({2: SIGNATURES[0], 5: SIGNATURES[7], 7: SIGNATURES[8]}),  # wraps, value limits
        pyxy.SignatureSet(
            {
                1: pyxy.Signature(hue=(250, 20), saturation=(60, 200), value=(30, 220), range=1.4),
                3: pyxy.Signature(hue=(100, 140), saturation=(10, 250), range=0.6),
            }
        ),
    ],
    ids=["astronaut", "overlapping", "wrapping", "range"],
)
@pytest.mark.parametrize("channels", ["rgb", "bgr"])
def test_classify_every_colour_equals_pyxy_classify(sigs: pyxy.SignatureSet, channels: str) -> None:
    tables = native.build_tables(sigs)
    np.testing.assert_array_equal(tables.boxes, signature_boxes(sigs))
    frame = every_colour()
    got = native.classify(frame, tables, channels)  # type: ignore[arg-type]
    np.testing.assert_array_equal(got, pyxy.classify(frame, sigs, channels=channels))  # type: ignore[arg-type]
    np.testing.assert_array_equal(got, by_bit_tables(frame, sigs, channels))


@needs_native
@given(signature_sets())
def test_c_tables_are_python_s_boxes(sigs: pyxy.SignatureSet) -> None:
    tables = native.build_tables(sigs)
    np.testing.assert_array_equal(tables.boxes, signature_boxes(sigs))
    for channels in ("rgb", "bgr"):
        native_tables = native.tables_for(colour_table(sigs, channels), sigs)
        np.testing.assert_array_equal(native_tables.tables.boxes, signature_boxes(sigs))


@needs_native
def test_c_tables_api() -> None:
    sigs = pyxy.SignatureSet({3: SIGNATURES[0], 1: SIGNATURES[3]})
    tables = native.build_tables(sigs)
    assert tables.count == 2
    assert ctypes.sizeof(tables) == 50
    assert [int(row[0]) for row in tables.boxes] == [1, 3]  # slot order
    frame = np.random.default_rng(1).integers(0, 256, (40, 50, 3)).astype(np.uint8)
    native_tables = native.tables_for(colour_table(sigs, "bgr"), sigs)
    # NativeTables carry their channel order; an explicit one wins.
    np.testing.assert_array_equal(native.classify(frame, native_tables), pyxy.classify(frame, sigs, channels="bgr"))
    np.testing.assert_array_equal(native.classify(frame, native_tables, "rgb"), native.classify(frame, tables))
    tables.count = 9  # not valid: refused by C, never read past its boxes
    with pytest.raises(pyxy.PyxyError, match="PYXY_E_ARGUMENT"):
        native.classify(frame, tables)
    assert native.build_tables(pyxy.SignatureSet({})).count == 0
    with pytest.raises(pyxy.ParameterError, match="not built for these signatures"):
        native.tables_for(colour_table(ASTRONAUT_SIGS), sigs)
    with pytest.raises(pyxy.ParameterError, match="build_tables"):
        native.NativeTables(np.zeros((3, 256), np.uint8), "rgb")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- blob records: C == numba, in order


@needs_native
@given(scenes(max_side=24), st.integers(1, 4), st.integers(0, 8))
def test_records_equal_numba_on_scenes(
    scene: tuple[np.ndarray, pyxy.SignatureSet], min_run: int, min_area: int
) -> None:
    frame, sigs = scene
    both_kernels(frame, sigs, min_run, min_area)
    both_kernels(np.ascontiguousarray(frame[..., ::-1]), sigs, min_run, min_area, channels="bgr")


@needs_native
@given(scenes(max_side=20), st.data())
def test_records_equal_numba_in_a_region(scene: tuple[np.ndarray, pyxy.SignatureSet], data: st.DataObject) -> None:
    frame, sigs = scene
    rows, cols = frame.shape[:2]
    x0 = data.draw(st.integers(0, cols - 1))
    y0 = data.draw(st.integers(0, rows - 1))
    roi = (x0, data.draw(st.integers(x0 + 1, cols)), y0, data.draw(st.integers(y0 + 1, rows)))
    both_kernels(frame, sigs, data.draw(st.integers(1, 3)), data.draw(st.integers(0, 5)), roi)


@needs_native
@pytest.mark.parametrize(
    ("width", "min_run", "min_area", "roi"),
    [
        (512, 1, 0, None),
        (512, 2, 20, None),
        (320, 1, 0, (17, 300, 9, 190)),
        (1024, 3, 5, None),
        (97, 1, 1, None),
    ],
)
def test_records_equal_numba_on_the_astronaut(width: int, min_run: int, min_area: int, roi: tuple | None) -> None:
    frame = load_rgb(ASTRONAUT, width)
    assert len(both_kernels(frame, ASTRONAUT_SIGS, min_run, min_area, roi)) > 0
    both_kernels(np.ascontiguousarray(frame[..., ::-1]), ASTRONAUT_SIGS, min_run, min_area, roi, "bgr")


@needs_native
@pytest.mark.parametrize("name", sorted(p.name for p in DATA.glob("*.jpg")) or ["none"])
def test_records_equal_numba_on_photographs(name: str) -> None:
    if name == "none":
        pytest.skip("no photographs in tests/data")
    frame = load_rgb(DATA / name, 480)
    sigs = pyxy.SignatureSet(dict(enumerate(SIGNATURES[:7], 1)))
    both_kernels(frame, sigs, 1, 0)
    both_kernels(frame, sigs, 2, 20)


@needs_native
def test_worst_case_frames_fit_the_host_limits() -> None:
    """A full-size checkerboard (the most runs and blobs) and noise at min_run 1."""
    sigs = pyxy.SignatureSet({1: SIGNATURES[0], 2: SIGNATURES[3]})
    checker = np.zeros((200, 320, 3), np.uint8)
    parity = np.indices((200, 320)).sum(0) % 2
    checker[parity == 0] = (255, 0, 0)
    checker[parity == 1] = (0, 0, 255)
    assert len(both_kernels(checker, sigs, 1, 0)) == 200 * 320
    noise = np.random.default_rng(0).integers(0, 256, (240, 640, 3)).astype(np.uint8)
    both_kernels(noise, pyxy.SignatureSet(dict(enumerate(SIGNATURES[:7], 1))), 1, 0)
    wide = np.zeros((3, native.max_width(), 3), np.uint8)
    wide[:, ::2] = (255, 0, 0)
    assert len(both_kernels(wide, sigs, 1, 0)) == native.max_width() // 2


@needs_native
def test_strided_and_reversed_frames() -> None:
    frame = load_rgb(ASTRONAUT, 256)
    table = colour_table(ASTRONAUT_SIGS)
    tables = native.tables_for(table, ASTRONAUT_SIGS)
    for view in (frame[::2], frame[:, ::2], frame[..., ::-1][..., ::-1], np.asfortranarray(frame)):
        copy = np.ascontiguousarray(view)
        cap = kb.output_capacity(copy.shape[0], copy.shape[1], 1, 0)
        a, b = np.empty(cap, kb.RAW_BLOB_DTYPE), np.empty(cap, kb.RAW_BLOB_DTYPE)
        n = native.find_blobs(view, tables, 1, 0, 0, copy.shape[1], 0, copy.shape[0], a)
        m = native.find_blobs(copy, tables, 1, 0, 0, copy.shape[1], 0, copy.shape[0], b)
        assert n == m > 0
        assert np.array_equal(a[:n], b[:m])
    both_kernels(frame[::2], ASTRONAUT_SIGS, 1, 0)  # every other row: strided rows, read in place


# --------------------------------------------------------------------------- Blocks through the Pipeline


CC_SIGS = pyxy.SignatureSet(
    {
        1: pyxy.Signature(hue=(240, 10), saturation=(120, 255), color_code=True),
        2: pyxy.Signature(hue=(60, 100), saturation=(100, 255), color_code=True),
        3: pyxy.Signature(hue=(160, 180), saturation=(100, 255)),
    }
)


def tag_frame() -> np.ndarray:
    """Two colour-code tags (red-green, green-red-green) and a blue blob."""
    frame = np.zeros((60, 90, 3), np.uint8)
    frame[5:20, 5:20] = (220, 10, 10)
    frame[5:20, 21:36] = (20, 200, 30)
    frame[30:45, 40:52] = (20, 200, 30)
    frame[30:45, 53:65] = (220, 10, 10)
    frame[30:45, 66:78] = (20, 200, 30)
    frame[48:58, 2:30] = (10, 20, 230)
    return frame


def frames_and_options() -> list[tuple[np.ndarray, pyxy.SignatureSet, dict]]:
    astronaut = load_rgb(ASTRONAUT, 320)
    return [
        (astronaut, ASTRONAUT_SIGS, {}),
        (astronaut, ASTRONAUT_SIGS, {"min_run": 1, "min_area": 0, "max_blocks": None, "orientation": True}),
        (astronaut, ASTRONAUT_SIGS, {"max_blocks": 5, "max_blocks_per_signature": 2, "roi": (30, 40, 250, 200)}),
        (astronaut, ASTRONAUT_SIGS, {"threads": 2, "min_run": 1}),
        (tag_frame(), CC_SIGS, {"min_area": 10}),
        (tag_frame(), CC_SIGS, {"min_area": 10, "color_codes": "mixed"}),
        (tag_frame(), CC_SIGS, {"min_area": 10, "color_codes": "only"}),
    ]


@needs_native
def test_pipeline_blocks_identical_on_both_backends() -> None:
    for frame, sigs, opts in frames_and_options():
        results = {}
        for name in _backend.BACKENDS:
            with _backend.using(name):
                assert _backend.backend() == name
                pipeline = pyxy.Pipeline(sigs, **opts)
                results[name] = (pipeline.process(frame), pipeline.find_blobs(frame))
        assert results["native"][0] == results["numba"][0], opts
        assert len(results["native"][0]) > 0
        c_blobs, numba_blobs = results["native"][1], results["numba"][1]
        assert c_blobs.dtype == numba_blobs.dtype == pyxy.RAW_BLOB_DTYPE
        if opts.get("threads", 1) > 1:  # numba's bands finish blobs in another order
            c_blobs = c_blobs[np.argsort(c_blobs["first"])]
            numba_blobs = numba_blobs[np.argsort(numba_blobs["first"])]
        assert np.array_equal(c_blobs, numba_blobs)


@pytest.mark.usefixtures("backend")
@given(scenes(), options)
def test_pipeline_equals_the_oracle_on_each_backend(scene: tuple[np.ndarray, pyxy.SignatureSet], opts: dict) -> None:
    frame, sigs = scene
    expected = naive.process(frame, sigs, rules="exact", **opts)
    assert list(pyxy.Pipeline(sigs, rules="exact", **opts).process(frame)) == expected


@pytest.mark.usefixtures("backend")
def test_colour_codes_on_each_backend() -> None:
    blocks = pyxy.Pipeline(CC_SIGS, min_area=10).process(tag_frame())
    assert sorted(b.signature for b in blocks) == [3, 0o12, 0o212]


def test_backend_fixture_runs_the_named_backend(backend: str) -> None:
    assert _backend.backend() == backend


@needs_native
def test_threads_share_a_native_pipeline() -> None:
    frame = load_rgb(ASTRONAUT, 400)
    with _backend.using("native"):
        pipeline = pyxy.Pipeline(ASTRONAUT_SIGS, min_run=1, min_area=0, max_blocks=None)
        expected = pipeline.process(frame)
        results: list[pyxy.Blocks] = []

        def work() -> None:
            for _ in range(5):
                results.append(pipeline.process(frame))

        threads = [threading.Thread(target=work) for _ in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert len(results) == 15
    assert all(r == expected for r in results)


# --------------------------------------------------------------------------- PYXY_BACKEND


def run_python(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    environ = {k: v for k, v in os.environ.items() if k not in ("PYXY_BACKEND", native.LIBRARY_ENV)}
    environ.update(env)
    return subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True, text=True, timeout=120)


PROBE = (
    "import numpy as np, pyxy\n"
    "from pyxy import _backend\n"
    "frame = np.zeros((4, 4, 3), np.uint8)\n"
    "try:\n"
    "    pyxy.Pipeline(pyxy.sample.astronaut_signatures()).process(frame)\n"
    "    print(_backend.backend())\n"
    "except pyxy.PyxyError as exc:\n"
    "    print(type(exc).__name__, '|', exc)\n"
)


def test_backend_is_numba_by_default() -> None:
    assert run_python(PROBE).stdout.strip() == "numba"
    assert run_python(PROBE, PYXY_BACKEND="").stdout.strip() == "numba"


@needs_native
def test_backend_native_from_the_environment() -> None:
    assert run_python(PROBE, PYXY_BACKEND="native").stdout.strip() == "native"


def test_backend_native_without_the_library_says_how_to_build_it(tmp_path: Path) -> None:
    out = run_python(PROBE, PYXY_BACKEND="native", PYXY_NATIVE_LIB=str(tmp_path / "libpyxy.so")).stdout
    assert out.startswith("NativeLibraryError |")
    assert "PYXY_BACKEND=native" in out
    assert "make -C" in out


def test_backend_unknown_name_is_a_parameter_error() -> None:
    out = run_python(PROBE, PYXY_BACKEND="cuda").stdout
    assert out.startswith("ParameterError |")
    assert "PYXY_BACKEND" in out
    assert "'cuda'" in out


def test_using_an_unknown_backend() -> None:
    with pytest.raises(pyxy.ParameterError, match="numba' or 'native'"), _backend.using("gpu"):  # type: ignore[arg-type]
        pass
    assert _backend.unavailable("numba") is None


# --------------------------------------------------------------------------- the C API beyond find_blobs


@needs_native
def test_stream_row_by_row_equals_the_whole_frame() -> None:
    frame = load_rgb(ASTRONAUT, 200)
    tables = native.tables_for(colour_table(ASTRONAUT_SIGS), ASTRONAUT_SIGS)
    whole = both_kernels(frame, ASTRONAUT_SIGS, 1, 3)
    stream = native.Stream(tables, frame.shape[1], min_run=1, min_area=3, capacity=len(whole))
    for _ in range(2):  # a stream is reusable
        stream.begin()
        for row in frame:
            stream.push_row(row)
        assert np.array_equal(stream.end(), whole)
        assert stream.dropped == 0
    # Too small a blob array keeps the largest blobs, in selection order.
    small = native.Stream(tables, frame.shape[1], min_run=1, min_area=3, capacity=7)
    small.begin()
    for row in frame:
        small.push_row(row)
    kept = small.end()
    assert small.dropped == len(whole) - 7
    assert select_blocks(kept) == select_blocks(whole, max_blocks=7)
    with pytest.raises(pyxy.PyxyError, match="PYXY_E_STATE"):
        small.push_row(frame[0])


@needs_native
@given(
    scenes(max_side=20),
    st.integers(1, 3),
    st.one_of(st.none(), st.integers(0, 6)),
    st.one_of(st.none(), st.integers(0, 3)),
)
def test_c_selection_equals_python(
    scene: tuple[np.ndarray, pyxy.SignatureSet], min_run: int, most: int | None, per: int | None
) -> None:
    frame, sigs = scene
    raw = both_kernels(frame, sigs, min_run, 0)
    expected = [(b.signature, b.x, b.y, b.width, b.height, b.angle, b.area) for b in select_blocks(raw, most, per)]
    assert native.select_blobs(raw, most, per) == expected


@needs_native
def test_c_selection_of_colour_codes() -> None:
    pipeline = pyxy.Pipeline(CC_SIGS, min_area=10, max_blocks=None)
    from pyxy.colorcodes import combine_color_codes

    raw = combine_color_codes(pipeline.find_blobs(tag_frame()), frozenset({1, 2}), "mixed", 8)
    for most, per in ((None, None), (2, None), (None, 1), (3, 1)):
        expected = [(b.signature, b.x, b.y, b.width, b.height, b.angle, b.area) for b in select_blocks(raw, most, per)]
        assert native.select_blobs(raw, most, per) == expected


blocks_strategy = st.lists(
    st.builds(
        pyxy.Block,
        signature=st.one_of(st.integers(1, 7), st.integers(8, 0xFFFF)),
        x=st.integers(0, 0xFFFF),
        y=st.integers(0, 0xFFFF),
        width=st.integers(0, 0xFFFF),
        height=st.integers(0, 0xFFFF),
        index=st.one_of(st.none(), st.integers(0, 255)),
        age=st.one_of(st.none(), st.integers(0, 255)),
    ).map(lambda b: b if b.signature <= 7 else pyxy.Block(b.signature, b.x, b.y, b.width, b.height, b.x % 360 - 180)),
    max_size=25,
)


@needs_native
@given(blocks_strategy, st.sampled_from(["uart", "i2c", "spi"]))
def test_pixy1_frames_equal_the_python_codec(blocks: list[pyxy.Block], link: str) -> None:
    assert native.encode_pixy1_frame(blocks, link) == pixy1.encode_frame(blocks, link)  # type: ignore[arg-type]


@needs_native
@given(blocks_strategy, st.integers(0, 255), st.integers(0, 255))
def test_pixy2_replies_equal_the_python_codec(blocks: list[pyxy.Block], sigmap: int, most: int) -> None:
    chosen = [b for b in blocks if (sigmap & 0x80 if b.signature > 7 else sigmap >> (b.signature - 1) & 1)]
    expected = pixy2.encode(pixy2.BlocksReply.from_blocks(chosen[: min(most, 18)]))
    assert native.encode_pixy2_blocks(blocks, sigmap, most) == expected
    # The bytes are one well-formed reply: decoded, or (a block outside Pixy2's frame or ranges) dropped and counted.
    parser = pixy2.Parser()
    packets = parser.feed(expected) + parser.close()
    assert len(packets) + parser.stats.implausible == 1


@needs_native
def test_wire_bytes_of_pipeline_blocks() -> None:
    blocks = pyxy.Pipeline(ASTRONAUT_SIGS).process(load_rgb(ASTRONAUT, 320))
    assert native.encode_pixy1_frame(blocks, "spi") == pixy1.encode_frame(blocks, "spi")
    assert native.encode_pixy2_blocks(blocks) == pixy2.encode(pixy2.BlocksReply.from_blocks(list(blocks)[:18]))
    with pytest.raises(pyxy.errors.ProtocolError, match="angle"):
        native.encode_pixy1_frame([pyxy.Block(1, 2, 3, 4, 5, angle=7)])
    with pytest.raises(pyxy.errors.ProtocolError):
        native.encode_pixy1_frame([pyxy.Block(0, 2, 3, 4, 5)])
    assert native.encode_pixy1_frame([]) == b""


@needs_native
def test_arguments_are_checked_before_c() -> None:
    frame = np.zeros((4, 5, 3), np.uint8)
    tables = native.tables_for(colour_table(ASTRONAUT_SIGS), ASTRONAUT_SIGS)
    with pytest.raises(pyxy.ParameterError, match="RAW_BLOB_DTYPE"):  # int64 rows are not blob records
        native.find_blobs(frame, tables, 1, 0, 0, 5, 0, 4, np.empty((20, 13), np.int64))
    records = np.empty(20, kb.RAW_BLOB_DTYPE)
    records.setflags(write=False)
    with pytest.raises(pyxy.ParameterError, match="writeable"):
        native.find_blobs(frame, tables, 1, 0, 0, 5, 0, 4, records)
    with pytest.raises(pyxy.ParameterError, match="RAW_BLOB_DTYPE"):
        native.select_blobs(np.zeros((3, 13), np.int64))
    lib = native.load()
    with pytest.raises(ctypes.ArgumentError):  # ndpointer: the C function itself refuses a wrong dtype
        lib.pyxy_select(np.zeros(3, np.int64), 3, 1, np.zeros(3, native._BLOCK_DTYPE), 3, None)
    with pytest.raises(ctypes.ArgumentError):  # and tables of the wrong type
        lib.pyxy_classify_row(np.zeros((3, 256), np.uint8), 0, frame.reshape(-1), 20, np.zeros(20, np.uint8))
    with pytest.raises(pyxy.FrameError, match="outside"):
        native.find_blobs(frame, tables, 1, 0, 0, 6, 0, 4, np.empty(20, kb.RAW_BLOB_DTYPE))
    too_wide = np.zeros((1, native.max_width() + 1, 3), np.uint8)
    with pytest.raises(pyxy.FrameError, match="PYXY_BACKEND=numba"):
        native.find_blobs(too_wide, tables, 1, 0, 0, too_wide.shape[1], 0, 1, np.empty(9999, kb.RAW_BLOB_DTYPE))


@needs_native
def test_blob_layout_is_checked_at_load() -> None:
    lib = native.load()
    names = kb.RAW_BLOB_DTYPE.names or ()
    assert lib.pyxy_sizeof_blob() == kb.RAW_BLOB_DTYPE.itemsize == 64
    offsets = {name: field[1] for name, field in (kb.RAW_BLOB_DTYPE.fields or {}).items()}
    assert [lib.pyxy_blob_offset(i) for i in range(len(names))] == [offsets[name] for name in names]
    assert lib.pyxy_blob_offset(len(names)) == ctypes.c_size_t(-1).value
    assert lib.pyxy_sizeof_tables() == ctypes.sizeof(native.Tables) == 50
    # What load() would say of a library whose record differs.
    problem = native._blob_layout_problem
    assert problem(lambda i, name: 8 * i, 64, "x") == "x has first at offset 48, RAW_BLOB_DTYPE at 44"
    shifted = problem(lambda i, name: offsets[name] + (name == "angle"), 64, "x")
    assert shifted == "x has angle at offset 59, RAW_BLOB_DTYPE at 58"
    assert problem(lambda i, name: 0, 20, "x") == "x is 20 bytes, RAW_BLOB_DTYPE 64"


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_a_library_without_moments_is_refused(tmp_path: Path) -> None:
    build = tmp_path / "build"
    subprocess.run(
        ["make", "-s", "-C", str(NATIVE), f"BUILD={build}", "CFLAGS=-O0 -DPYXY_MOMENTS=0", "HOST_ARCH=",
         f"{build}/libpyxy.so"],
        check=True, capture_output=True,
    )  # fmt: skip
    out = run_python(PROBE, PYXY_BACKEND="native", PYXY_NATIVE_LIB=str(build / "libpyxy.so")).stdout
    assert out.startswith("NativeLibraryError |"), out
    assert "struct pyxy_blob is 20 bytes, RAW_BLOB_DTYPE 64" in out


# --------------------------------------------------------------------------- export-c and the C tests' inputs


def test_export_c_writes_the_header_the_c_tests_use(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "pyxy_signatures.h"
    assert main(["export-c", str(NATIVE / "tests" / "sigs.json"), "-o", str(out)]) == 0
    assert out.read_text() == (NATIVE / "tests" / "pyxy_signatures.h").read_text()
    assert "wrote" in capsys.readouterr().err
    assert main(["export-c", str(NATIVE / "tests" / "sigs.json")]) == 0
    sigs = pyxy.SignatureSet.load(NATIVE / "tests" / "sigs.json")
    assert capsys.readouterr().out == c_header(sigs, source="sigs.json", command="pyxy export-c sigs.json")
    assert main(["export-c", str(NATIVE / "tests" / "sigs.json"), "--out", str(out), "--json"]) == 0
    assert '"verb": "export-c"' in capsys.readouterr().out


def test_export_c_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sigs = str(NATIVE / "tests" / "sigs.json")
    assert main(["export-c", str(tmp_path / "missing.json")]) == 2
    assert main(["export-c", sigs, "-o", str(tmp_path)]) == 2
    assert main(["export-c", sigs, "-o", str(tmp_path / "no" / "such.h")]) == 2
    assert main(["export-c", sigs, "--json"]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err
    assert "is a directory" in err
    assert "does not exist" in err


def test_vectors_of_the_c_tests_are_current() -> None:
    """native/tests/vectors.h and pyxy_signatures.h are what the current Python computes."""
    result = subprocess.run(
        [sys.executable, str(NATIVE / "tests" / "make_vectors.py"), "--check"], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_exported_header_compiles_and_its_boxes_are_python_s(tmp_path: Path) -> None:
    sigs = pyxy.SignatureSet(
        {
            1: pyxy.Signature(hue=(250, 10), saturation=(100, 255), label="tricky */ label\n\u00e9"),
            4: pyxy.Signature(hue=(30, 60), saturation=(50, 255), value=(40, 200), range=1.2, color_code=True),
        }
    )
    (tmp_path / "pyxy_signatures.h").write_text(c_header(sigs, source="a */ b.json"))
    (tmp_path / "probe.c").write_text(
        '#include <stdio.h>\n#include "pyxy_signatures.h"\n'
        "int main(void) { unsigned i, f; const pyxy_tables *t = &PYXY_SIGNATURE_TABLES;\n"
        'printf("%u\\n", t->count);\n'
        "for (i = 0; i < PYXY_MAX_SIGNATURES; ++i) { const pyxy_box *b = &t->boxes[i];\n"
        "const unsigned v[7] = {b->slot, b->hue_min, b->hue_span, b->sat_min, b->sat_span, b->val_min, b->val_span};\n"
        'for (f = 0; f < 7; ++f) { printf("%u ", v[f]); }\nprintf("\\n"); }\n'
        'printf("%u %u %u\\n", PYXY_SIGNATURE_MASK, PYXY_COLOR_CODE_MASK, PYXY_SIGNATURES[3].hue_max); return 0; }\n'
    )
    subprocess.run(
        ["cc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", f"-I{NATIVE / 'include'}",
         str(tmp_path / "probe.c"), "-o", str(tmp_path / "probe")],
        check=True,
    )  # fmt: skip
    lines = subprocess.run([str(tmp_path / "probe")], capture_output=True, text=True, check=True).stdout.split("\n")
    boxes = signature_boxes(sigs)
    assert int(lines[0]) == len(boxes) == 2
    got = np.array([[int(v) for v in line.split()] for line in lines[1:8]])
    np.testing.assert_array_equal(got[: len(boxes)], boxes)
    assert not got[len(boxes) :].any()  # the unused boxes are zero
    assert lines[8].split() == ["9", "8", str(sigs[4].effective_box()[0][1])]
