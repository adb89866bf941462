"""The fused frame kernel: classify, run-length filter and blob assembly, one row at a time.

Data flow, per row (no full-frame mask or label image exists)::

    row of pixels --_row_classes1 (one signature box) or _row_classes3
        (two or three: one loop) or _row_hsv then _row_box once per box
        (four to seven)--> C: each pixel's signature 0..7 (a row buffer,
        in cache), from its exact OpenCV HSV_FULL levels (max, max - min
        and the hue numerator, then one division), boxes tested highest
        slot first
    C --_row_runs, 64 pixels per step (a change mask, its set bits)--> segments
        (maximal stretches of one signature, 0 included)
    segments --drop signature 0 and runs shorter than min_run--> runs
    runs x runs of the previous row --same signature, shared column--> union-find
    blobs that no run of this row continued --area >= min_area--> RAW_BLOB_DTYPE rows

**Classification.** Every loop of the first step is branch-free and has
no table lookup, so LLVM vectorises it (AVX2 here: 8 to 32 pixels per
instruction). The levels are exactly OpenCV's: ``s = (d * S_DIV[v] + 2048)
>> 12`` and ``h = (num * H_DIV[d] + 2048) >> 12 mod 256`` with OpenCV's
12-bit division tables, but the two table entries are computed, not looked
up (a vector gather is slow): with one float32 division ``q = 1 / (v * d)``
(``v``, ``d`` at least 1), ``S_DIV[v] = int(1044480 * (q * d) + 0.5)`` and
``H_DIV[d] = int(174762.67 * (q * v) + 0.5)``. IEEE float32 division and
multiplication are correctly rounded on every machine (numba contracts
nothing into FMAs without ``fastmath``), so this is a fixed function of
``(v, d)``; ``tests/test_kernel_rows.py`` checks it equals both tables for
every one of the 32896 pairs with ``d <= v``, and ``tests/test_color.py``
the whole classification against ``cv2.cvtColor`` for all 2**24 colours. A box test
is ``(h - hue_min) mod 256 <= hue_span`` and the same for S and V: boxes
are tested from the highest slot down, each overwriting, so the lowest slot
wins an overlap as on Pixy. With at most three boxes (the demo's, and most
users' sets) the tests run inside the levels loop, on 32-bit lanes, and the
levels are never stored (one box has a loop of its own, which tests it
once: the whole kernel took 0.94-0.97x the time of the padded three-box
loop on the rocket photograph, 320x200 to 1080p); with more, each box is
its own loop over stored H, S and V rows, on uint8 lanes (32 pixels per
instruction), because a box costs about as much in the fused loop as the
stores it saves.

Measured on the astronaut photograph with the three demo signatures,
classification alone, one thread, this project's 2-core AMD EPYC VM. The
VM's speed drifts by up to 2x from minute to minute, so each comparison
below times both methods in the same process, calls interleaved, and the
ratio is the median of per-pair ratios:

| method | tables | time against the flat table | after a 32 MB write |
| --- | ---: | ---: | ---: |
| flat table over all 2**24 colours (the previous default) | 16 MB | 1 | 1 |
| these row loops, 320x200 | 21 B | 0.58x (131 against 230 µs) | 0.22x (189 against 873 µs) |
| these row loops, 640x400 | 21 B | 0.74x | 0.30x |
| these row loops, 1920x1080 | 21 B | 0.68x | 0.60x |

Approaches measured and dropped on the way (320x200, against the kept
form in the same process):

| method | tables | time |
| --- | ---: | ---: |
| the same arithmetic per pixel, branchy, not vectorised | 2 KB | about 5x |
| S_DIV and H_DIV looked up per pixel (scalar loads stop the vectoriser) | 2 KB | 2.5x for the S/H loop |
| a (v, d) saturation-value table and a triangular (sector, d, num) hue table | 256 KB | about 3x the flat table |
| two float32 divisions (1044480 / v and 1048576 / 6d) instead of one | 21 B | about 1.1x for the S/H loop |
| levels, then H and S, in two loops through row buffers | 21 B | 1.15x (fused since) |
| a classifier called per row that carved its buffers each time | 21 B | 1.14x (carved once per frame since) |
| three boxes tested on stored uint8 H, S, V rows, not in the loop | 21 B | 1.11x (astronaut), 1.06x (rocket) |
| all seven boxes in the levels loop, the unused ones padded | 21 B | 1.19x with three real boxes |
| a gate: skip 32-pixel blocks no box can take (below) | 21 B | 1.2x (rocket), 0.97x at 640x400, 0.72x at 1080p |

The gate was a conservative pre-pass per row: a pixel can be in a box only
if its hue branch (which channel is the max) reaches the box's hues and
``255 d >= (T - 1) v`` for the lowest saturation minimum ``T``. Blocks with
no such pixel were left 0; the others were copied together (branch-free
32-byte copies) and classified in one loop, and their classes copied back.
On the rocket's single red box it skipped 48 % of the blocks at 320x200
and 72 % at 1080p, and the pre-pass alone cost 26 % of the classification
(deinterleaving the pixels is most of both loops). But each row then runs
four loops instead of one, and each vectorised loop has a set-up (alias
checks, broadcast constants, remainders): about 100 ns a row more, which
320x200 rows cannot pay back (the same steps fused into the frame loop, so
that LLVM hoisted the set-up, took 0.91x). The pre-pass also needs ``bgr``
as a compile-time constant (numba literal dispatch): with a run-time flag
it cost twice as much. The astronaut's blocks are only 25-41 % skippable.
Not built: a gain only for selective signature sets on wide frames.

Where the classification's time goes (the three-box loop over the
astronaut at 320x200, each part replaced by a trivial stand-in in turn,
interleaved in one process): the box tests about 19 %, the float32
division 5 %, and the arithmetic from the levels to H and S with its
conversions between 8-, 16- and 32-bit and float lanes about 70 %. So a
faster reciprocal (an estimate and a Newton step) could gain at most 5 %,
and was not built.

Measure kernels where they are used (``find_band``), not only in a harness
of their own: the fused loop ran 10-18 % slower in a classification-only
harness when reached through a per-row helper than when called straight
from the frame loop, yet calling it straight from ``find_band`` gained
nothing measurable there.

Three rules made the difference between a vectorised loop and a scalar one
(each measured at 3-10x): ``error_model="numpy"`` (else numba guards every
division with a zero test and a branch), every load unconditional (``cur =
o[x]; o[x] = a if ok else cur``, never ``a if ok else o[x]``), and explicit
int32/int16 casts after each operation (numba widens integer arithmetic to
int64, which halves the lanes).

**Runs.** The class row is read 64 pixels per step as a mask of the
pixels whose class differs from the one before (:func:`change_mask64`: one
vector compare packed into a word); a step with no boundary costs one test,
and each boundary is found from the mask's lowest set bit (a 320-pixel row
of a photograph has about 14 boundaries). A run is kept or dropped
(signature 0, shorter than ``min_run``) without a branch. Against the
previous form, which read 8 pixels per step as a uint64 and found their
boundaries with byte arithmetic, the runs alone took 0.70-0.76x the time
(astronaut, 320x200 and 640x400, interleaved in one process), and the whole
kernel about 0.92x at 320x200.

**Assembly.** Each blob lives in a *slot* of a small pool while it is open.
A run that touches no run of the previous row opens a slot; a run that
touches several blobs merges them (union-find with path halving; the
absorbed slots are freed at the end of the row, once no run refers to
them). A blob no run of the current row continued is finished: it is
written out (when big enough) and its slot freed. At most two rows of runs
are alive, so the pool needs ``2 * (width // min_run + 1)`` slots whatever
the frame holds. The indices of the run finder's and the assembly's loops
are cast to unsigned (``_u``), which spares numba's negative-index
wraparound on each access: the whole kernel took 0.90x the time with the
casts (0.89x with ``min_run=1``, 0.91x at 640x400; astronaut, interleaved
in one process), of which the run finder 0.97x and the assembly the rest. The classification
loops gained nothing from them (1.01x): LLVM already drops the test there.

Frames can be cut into horizontal bands processed in parallel
(:func:`find_blobs_banded`); blobs crossing a band border are stitched
afterwards, exactly.

Output rows are :data:`RAW_BLOB_DTYPE` records, the layout of the C
kernel's ``struct pyxy_blob`` (``native/include/pyxy.h``), so the native
backend writes the same array: the signature, area, bounding box, the pixel
sums from which the centroid and second moments follow, the raster
position of the blob's first pixel (a unique, deterministic tie-break) and
an angle (0 here; the colour-code stage fills it for code blocks).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic, overload

#: One blob as the kernels report it: ``struct pyxy_blob`` of the C kernel
#: (``native/include/pyxy.h``, built with PYXY_MOMENTS=1), 64 bytes.
#: Coordinates are pixels of the whole frame; ``first = y * frame_width + x``
#: of the blob's first pixel in raster order; the sums run over the blob's
#: pixels (centroid ``sum_x / area``, ...). Coordinates are unsigned 16-bit,
#: so read them into wider integers before subtracting
#: (``blobs["left"].astype(np.int64)``); frames are at most 65535 px a side.
RAW_BLOB_DTYPE = np.dtype(
    {
        "names": [
            "sum_x", "sum_y", "sum_xx", "sum_yy", "sum_xy", "area", "first",
            "left", "top", "right", "bottom", "signature", "angle",
        ],
        "formats": ["<i8"] * 5 + ["<u4", "<u4"] + ["<u2"] * 5 + ["<i2"],
    },
    align=True,
)  # fmt: skip
#: Widest and tallest frame the blob rows can describe.
MAX_FRAME_SIDE = 0xFFFF

# Columns of the kernel's private blob pool (int64, one row per open blob).
_AREA, _LEFT, _TOP, _RIGHT, _BOTTOM = 0, 1, 2, 3, 4
_SUM_X, _SUM_Y, _SUM_XX, _SUM_YY, _SUM_XY = 5, 6, 7, 8, 9
_FIRST, _SIG = 10, 11
_N_STATS = 12

_OPEN = -1
_DONE = -2

_I16 = np.int16
_I32 = np.int32
_F32 = np.float32
_U8 = np.uint8
# Indices that LLVM cannot prove non-negative (those read from the work
# arrays, or sums of them) are cast to unsigned: numba makes a signed index
# wrap around (a negative one counts from the end), a compare and a select
# on each access. In the run finder and the assembly that took 10 % of the
# whole kernel (see the module docstring); the firmware kernels do the same.
_u = np.uint64


def output_capacity(rows: int, cols: int, min_run: int, min_area: int) -> int:
    """Most blobs a rows x cols region can produce: each kept blob has at least
    ``max(min_run, min_area, 1)`` pixels and blobs are disjoint."""
    return rows * cols // max(min_run, min_area, 1) + 1


@njit(cache=True, nogil=True)
def row_stride(cols):
    """Bytes per H, S or V row buffer for rows of ``cols`` pixels: a multiple of 8, at least ``cols + 8``."""
    return (cols + 15) // 8 * 8


#: Bytes before a row's first class in the class buffer (the run finder reads the byte before each pixel).
CLASS_LEAD = 8


@njit(cache=True, nogil=True)
def class_room(cols):
    """Bytes of the class buffer for rows of ``cols`` pixels: the lead, then whole 64-pixel steps."""
    return CLASS_LEAD + (cols + 63) // 64 * 64


@njit(cache=True, nogil=True)
def row_bytes_size(cols):
    """Length of the ``row_bytes`` scratch (uint8) of :func:`find_band` for ``cols`` pixels a row:
    H, S, V and the classes."""
    return 3 * row_stride(cols) + class_room(cols)


@njit(cache=True, nogil=True)
def work_size(cols, min_run):
    """Length of the ``work`` scratch (int64) of :func:`find_blobs` for ``cols`` pixels a row
    (``find_band``'s, plus two words for its edge counts)."""
    max_runs = cols // min_run + 1
    pool = 3 * max_runs + 2
    return 2 + 8 * (max_runs + 1) + 2 + pool * (6 + _N_STATS)


BANDS_PER_THREAD = 3
MIN_BAND_ROWS = 32


def band_count(rows: int, threads: int) -> int:
    """How many bands :func:`find_blobs_banded` should cut ``rows`` rows into for ``threads`` threads.

    Three bands per thread, dealt out in turn, balance frames whose halves
    differ in work (on the astronaut photograph at 4K the bottom half costs
    about 1.3x the top; the 2-thread kernel went from 1.72x to 1.88x the
    one-thread speed with 6 bands instead of 2). The count is a multiple
    of ``threads``, so every thread gets as many bands (else the first
    would get one more), bands keep at least ``MIN_BAND_ROWS`` rows where
    the frame allows (short frames are not cut finer than is worth the
    stitching), and there are never fewer bands than threads, nor more
    than rows.
    """
    per_thread = max(1, min(BANDS_PER_THREAD, rows // (MIN_BAND_ROWS * threads)))
    return max(1, min(per_thread * threads, rows))


@njit(cache=True, nogil=True)
def band_capacity(rows, cols, min_run, min_area):
    """Most rows :func:`find_band` writes for a rows x cols band: the blobs
    :func:`output_capacity` allows, plus border blobs (one per run on the
    band's top and bottom rows) which may be smaller than ``min_area``."""
    return rows * cols // max(min_run, min_area, 1) + 2 * (cols // min_run + 1) + 2


# --------------------------------------------------------------------------- two bit operations in LLVM IR
#
# numba offers neither, so they are written as LLVM IR: the change mask is
# two unaligned 64-byte loads and one vector compare whose lanes are packed
# into a word (vpcmpeqb and vpmovmskb on x86, twice with AVX2; LLVM's
# portable <64 x i1> to i64 bitcast elsewhere, NEON included), the count is
# llvm.cttz (tzcnt). Each is also a plain Python function of the same
# meaning, which runs when numba's JIT is disabled (the no-JIT coverage run)
# and which the tests hold the compiled form to. They live here, not in a
# module of their own, because numba's on-disk cache of a kernel is not
# invalidated when a callee in another module changes.


def change_mask64(row: np.ndarray, x: int) -> np.uint64:
    """Bit ``i`` (0..63) set where ``row[x + i] != row[x + i - 1]``; reads ``row[x - 1 : x + 64]``.

    ``row`` is a C-contiguous uint8 array; ``x >= 1`` and ``x + 64 <=
    len(row)`` are the caller's to ensure (the compiled form does not
    check bounds).
    """
    mask = 0
    for i in range(64):
        if row[x + i] != row[x + i - 1]:
            mask |= 1 << i
    return np.uint64(mask)


def trailing_zeros(word: np.uint64) -> int:
    """The index of the lowest set bit of ``word`` (64 for 0)."""
    value = int(word)
    return (value & -value).bit_length() - 1 if value else 64


@intrinsic
def _change_mask64(typingctx: Any, row: Any, x: Any) -> Any:  # pragma: no cover - compiled
    if not (
        isinstance(row, types.Array) and row.layout == "C" and row.dtype == types.uint8 and isinstance(x, types.Integer)
    ):  # contiguous only: the loads assume one byte between elements
        return None
    signature = types.uint64(row, x)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        array = context.make_array(sig.args[0])(context, builder, args[0])
        index = context.cast(builder, args[1], sig.args[1], types.intp)
        lanes = ir.VectorType(ir.IntType(8), 64)
        here = builder.gep(array.data, [index])
        before = builder.gep(here, [ir.Constant(index.type, -1)])
        a = builder.load(builder.bitcast(here, lanes.as_pointer()), align=1)
        b = builder.load(builder.bitcast(before, lanes.as_pointer()), align=1)
        return builder.bitcast(builder.icmp_unsigned("!=", a, b), ir.IntType(64))

    return signature, codegen


@intrinsic
def _trailing_zeros(typingctx: Any, word: Any) -> Any:  # pragma: no cover - compiled
    if not isinstance(word, types.Integer):
        return None
    signature = types.int64(types.uint64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        i64 = ir.IntType(64)
        fn = builder.module.declare_intrinsic("llvm.cttz", [i64], ir.FunctionType(i64, [i64, ir.IntType(1)]))
        return builder.call(fn, [args[0], ir.Constant(ir.IntType(1), 0)])

    return signature, codegen


@overload(change_mask64, inline="always")
def _change_mask64_impl(row: Any, x: Any) -> Any:  # pragma: no cover - compiled
    def impl(row: Any, x: Any) -> Any:
        return _change_mask64(row, x)  # type: ignore[call-arg]

    return impl


@overload(trailing_zeros, inline="always")
def _trailing_zeros_impl(word: Any) -> Any:  # pragma: no cover - compiled
    def impl(word: Any) -> Any:
        return _trailing_zeros(word)  # type: ignore[call-arg]

    return impl


# --------------------------------------------------------------------------- one row's classes


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _levels(r, g, b):
    """``(v, d, num)`` of one pixel: max, max - min, and OpenCV's hue numerator (which channel is max)."""
    v = max(r, max(g, b))
    d = _U8(v - min(r, min(g, b)))
    di = _I16(d)
    from_r = _I16(_I16(g) - _I16(b))
    from_g = _I16(_I16(_I16(b) - _I16(r)) + _I16(di * _I16(2)))
    from_b = _I16(_I16(_I16(r) - _I16(g)) + _I16(di * _I16(4)))
    num = from_b if v != g else from_g
    num = from_r if v == r else num
    return v, d, num


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _hue_saturation(v, d, num):
    """Exact HSV_FULL ``(h, s)`` from ``_levels`` (see the module docstring)."""
    vi = _I32(v)
    di = _I32(d)
    fv = _F32(max(vi, _I32(1)))
    fd = _F32(max(di, _I32(1)))
    q = _F32(1.0) / (fv * fd)
    s_div = _I32(_F32(1044480.0) * (q * fd) + _F32(0.5))
    h_div = _I32(_F32(1048576.0 / 6.0) * (q * fv) + _F32(0.5))
    s = _I32(_I32(_I32(di * s_div) + _I32(2048)) >> _I32(12))
    h = _I32(_I32(_I32(_I32(_I32(num) * h_div) + _I32(2048)) >> _I32(12)) & _I32(255))
    return _U8(h), _U8(s)


@njit(cache=True, nogil=True, error_model="numpy")
def _row_hsv(pixels, bgr, n, h_out, s_out, v_out):
    """Exact HSV_FULL levels of ``n`` packed pixels (``uint8[3 n]``) into ``h_out``, ``s_out``, ``v_out``.

    Two loops rather than a channel index, so each is a constant-stride
    load that LLVM vectorises.
    """
    if bgr:
        for x in range(n):
            v, d, num = _levels(pixels[3 * x + 2], pixels[3 * x + 1], pixels[3 * x])
            h, s = _hue_saturation(v, d, num)
            h_out[x] = h
            s_out[x] = s
            v_out[x] = v
    else:
        for x in range(n):
            v, d, num = _levels(pixels[3 * x], pixels[3 * x + 1], pixels[3 * x + 2])
            h, s = _hue_saturation(v, d, num)
            h_out[x] = h
            s_out[x] = s
            v_out[x] = v


@njit(cache=True, nogil=True, error_model="numpy")
def _row_box(h_in, s_in, v_in, n, slot, h_lo, h_span, s_lo, s_span, v_lo, v_span, out):
    """``out[x] = slot`` where pixel x lies in the box, else unchanged."""
    for x in range(n):
        inside = (_U8(h_in[x] - h_lo) <= h_span) & (_U8(s_in[x] - s_lo) <= s_span) & (_U8(v_in[x] - v_lo) <= v_span)
        cur = out[x]
        out[x] = slot if inside else cur


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _in_box(h, s, v, h_lo, h_span, s_lo, s_span, v_lo, v_span):
    return (_U8(h - h_lo) <= h_span) & (_U8(s - s_lo) <= s_span) & (_U8(v - v_lo) <= v_span)


@njit(cache=True, nogil=True, inline="always")
def _box_fields(boxes, k):
    """Row ``k`` of ``boxes`` as seven scalars: slot, hue_min, hue_span, sat_min, sat_span, val_min, val_span."""
    return boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3], boxes[k, 4], boxes[k, 5], boxes[k, 6]


@njit(cache=True, nogil=True, error_model="numpy")
def _row_classes3(pixels, bgr, n, boxes, out):
    """Signatures of ``n`` packed pixels for two or three boxes, in one loop with no row buffers.

    The levels never leave the vector registers: each pixel's H, S and V
    are tested against the boxes where they are computed. Two boxes are
    padded by repeating the highest, which changes nothing (a box tested
    twice in a row gives the same answer); one box has its own loop,
    :func:`_row_classes1`. The box fields are read into scalars before the
    loop, which LLVM then vectorises.
    """
    k = boxes.shape[0]
    b1 = min(1, k - 1)
    b2 = min(2, k - 1)
    k0, hl0, hs0, sl0, ss0, vl0, vs0 = _box_fields(boxes, 0)
    k1, hl1, hs1, sl1, ss1, vl1, vs1 = _box_fields(boxes, b1)
    k2, hl2, hs2, sl2, ss2, vl2, vs2 = _box_fields(boxes, b2)
    # Two loops rather than a channel index, so each is a constant-stride load.
    if bgr:
        for x in range(n):
            v, d, num = _levels(pixels[3 * x + 2], pixels[3 * x + 1], pixels[3 * x])
            h, s = _hue_saturation(v, d, num)
            c = k2 if _in_box(h, s, v, hl2, hs2, sl2, ss2, vl2, vs2) else _U8(0)
            c = k1 if _in_box(h, s, v, hl1, hs1, sl1, ss1, vl1, vs1) else c
            out[x] = k0 if _in_box(h, s, v, hl0, hs0, sl0, ss0, vl0, vs0) else c
    else:
        for x in range(n):
            v, d, num = _levels(pixels[3 * x], pixels[3 * x + 1], pixels[3 * x + 2])
            h, s = _hue_saturation(v, d, num)
            c = k2 if _in_box(h, s, v, hl2, hs2, sl2, ss2, vl2, vs2) else _U8(0)
            c = k1 if _in_box(h, s, v, hl1, hs1, sl1, ss1, vl1, vs1) else c
            out[x] = k0 if _in_box(h, s, v, hl0, hs0, sl0, ss0, vl0, vs0) else c


@njit(cache=True, nogil=True, error_model="numpy")
def _row_classes1(pixels, bgr, n, boxes, out):
    """:func:`_row_classes3` for exactly one box, which it tests once instead of three times.

    One signature is a common set (a ball, a line); on the rocket
    photograph the whole kernel took 0.94-0.97x the time of the padded
    three-box loop (see the module docstring).
    """
    k0, hl0, hs0, sl0, ss0, vl0, vs0 = _box_fields(boxes, 0)
    if bgr:
        for x in range(n):
            v, d, num = _levels(pixels[3 * x + 2], pixels[3 * x + 1], pixels[3 * x])
            h, s = _hue_saturation(v, d, num)
            out[x] = k0 if _in_box(h, s, v, hl0, hs0, sl0, ss0, vl0, vs0) else _U8(0)
    else:
        for x in range(n):
            v, d, num = _levels(pixels[3 * x], pixels[3 * x + 1], pixels[3 * x + 2])
            h, s = _hue_saturation(v, d, num)
            out[x] = k0 if _in_box(h, s, v, hl0, hs0, sl0, ss0, vl0, vs0) else _U8(0)


@njit(cache=True, nogil=True, error_model="numpy")
def _row_clear(out, n):
    for x in range(n):
        out[x] = 0


@njit(cache=True, nogil=True, inline="always")
def _row_views(row_bytes, stride):
    """The row buffers in ``row_bytes`` (:func:`row_bytes_size`): H, S, V and the class buffer.

    A row's classes are written from ``CLASS_LEAD`` on in the class buffer
    (``classes[CLASS_LEAD:]``), as :func:`_row_runs` reads them.
    """
    return (
        row_bytes[0:stride],
        row_bytes[stride : 2 * stride],
        row_bytes[2 * stride : 3 * stride],
        row_bytes[3 * stride :],
    )


@njit(cache=True, nogil=True, inline="always")
def classify_row(pixels, n, bgr, boxes, h, s, v, out):
    """Signatures 0..7 of ``n`` packed pixels into ``out[:n]``.

    Parameters
    ----------
    pixels : uint8[>= 3 n], the pixels' bytes in memory order
    n : int, pixels
    bgr : bool, channel order (else RGB)
    boxes : uint8[k, 7], ``pyxy.color.signature_boxes`` (slot order)
    h, s, v : uint8[>= n], scratch (from :func:`_row_views`)
    out : uint8[>= n]

    Inlined into its callers, which carve the buffers once per frame (a
    call per row that carved them cost 14 % of the classification).
    """
    if boxes.shape[0] == 1:
        _row_classes1(pixels, bgr, n, boxes, out)
    elif 2 <= boxes.shape[0] <= 3:
        _row_classes3(pixels, bgr, n, boxes, out)
    else:
        _row_boxes(pixels, n, bgr, boxes, h, s, v, out)


@njit(cache=True, nogil=True, error_model="numpy")
def _row_boxes(pixels, n, bgr, boxes, h, s, v, out):
    """:func:`classify_row` for any number of boxes, through stored H, S and V rows."""
    _row_hsv(pixels, bgr, n, h, s, v)
    _row_clear(out, n)
    for k in range(boxes.shape[0] - 1, -1, -1):
        _row_box(
            h, s, v, n, boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3], boxes[k, 4], boxes[k, 5], boxes[k, 6], out
        )


@njit(cache=True, nogil=True)
def classify_frame(frame, boxes, bgr, out):
    """Fill ``out`` (H x W uint8) with each pixel's signature 0..7; ``frame`` is C-contiguous H x W x 3."""
    rows, cols = frame.shape[0], frame.shape[1]
    stride = row_stride(cols)
    h, s, v, _ = _row_views(np.empty(row_bytes_size(cols), np.uint8), stride)
    flat = frame.reshape(rows * cols * 3)
    for y in range(rows):
        classify_row(flat[y * cols * 3 : (y + 1) * cols * 3], cols, bgr, boxes, h, s, v, out[y])


@njit(cache=True, nogil=True, inline="always")
def _row_runs(row, n, x0, min_run, starts, ends, sigs):
    """The kept runs of a row's classes: maximal stretches of one non-zero class, at least ``min_run`` long.

    ``row`` is the class buffer of :func:`_row_views`: pixel ``x``'s class
    at ``row[CLASS_LEAD + x]``, with room for :func:`class_room` bytes; the
    byte before the first pixel and those after the last are overwritten.
    Writes each run's first and last column (plus ``x0``) and its class to
    ``starts``, ``ends``, ``sigs`` (each with room for ``n // min_run + 2``
    entries: one more than can be kept) and returns how many.

    The classes are read 64 pixels per step as a mask of the pixels whose
    class differs from the one before (:func:`change_mask64`),
    and each boundary is found from the mask's lowest set bit, so a step
    costs one test and a few instructions per boundary (a photograph's
    320-pixel row has about 14). At each boundary the stretch that ends
    there is written whatever it is, and the count advances only when it
    is kept, so keeping or dropping costs no branch either.
    """
    if n <= 0:
        return 0
    first = row[CLASS_LEAD]
    row[CLASS_LEAD - 1] = first  # pixel 0 continues "itself": the first boundary is inside the row
    last = row[CLASS_LEAD + n - 1]
    for x in range(CLASS_LEAD + n, CLASS_LEAD + ((n + 63) >> 6 << 6)):
        row[x] = last
    count = 0
    run_start = 0
    run_sig = np.int64(first)
    for base in range(0, n, 64):
        changed = change_mask64(row, CLASS_LEAD + base)
        while changed != 0:
            x = base + trailing_zeros(changed)
            starts[_u(count)] = x0 + run_start
            ends[_u(count)] = x0 + x - 1
            sigs[_u(count)] = run_sig
            count += (run_sig != 0) & (x - run_start >= min_run)
            run_start = x
            run_sig = np.int64(row[_u(CLASS_LEAD + x)])
            changed &= changed - np.uint64(1)
    starts[_u(count)] = x0 + run_start
    ends[_u(count)] = x0 + n - 1
    sigs[_u(count)] = run_sig
    count += (run_sig != 0) & (n - run_start >= min_run)
    return count


# --------------------------------------------------------------------------- assembly


@njit(cache=True, nogil=True, inline="always")
def _find(parent, slot):
    while parent[_u(slot)] != slot:
        parent[_u(slot)] = parent[_u(parent[_u(slot)])]
        slot = parent[_u(slot)]
    return slot


@njit(cache=True, nogil=True, inline="always")
def _absorb(stats, i, j):
    """Fold pool row ``j`` into ``i``: areas and sums add, boxes union."""
    stats[_u(i), _AREA] += stats[_u(j), _AREA]
    stats[_u(i), _LEFT] = min(stats[_u(i), _LEFT], stats[_u(j), _LEFT])
    stats[_u(i), _TOP] = min(stats[_u(i), _TOP], stats[_u(j), _TOP])
    stats[_u(i), _RIGHT] = max(stats[_u(i), _RIGHT], stats[_u(j), _RIGHT])
    stats[_u(i), _BOTTOM] = max(stats[_u(i), _BOTTOM], stats[_u(j), _BOTTOM])
    for f in range(_SUM_X, _SUM_XY + 1):
        stats[_u(i), f] += stats[_u(j), f]
    stats[_u(i), _FIRST] = min(stats[_u(i), _FIRST], stats[_u(j), _FIRST])


@njit(cache=True, nogil=True, inline="always")
def _write_blob(out, k, stats, i):
    blob = out[k]
    blob["sum_x"] = stats[i, _SUM_X]
    blob["sum_y"] = stats[i, _SUM_Y]
    blob["sum_xx"] = stats[i, _SUM_XX]
    blob["sum_yy"] = stats[i, _SUM_YY]
    blob["sum_xy"] = stats[i, _SUM_XY]
    blob["area"] = stats[i, _AREA]
    blob["first"] = stats[i, _FIRST]
    blob["left"] = stats[i, _LEFT]
    blob["top"] = stats[i, _TOP]
    blob["right"] = stats[i, _RIGHT]
    blob["bottom"] = stats[i, _BOTTOM]
    blob["signature"] = stats[i, _SIG]
    blob["angle"] = 0


@njit(cache=True, nogil=True, inline="always")
def absorb_blob(dst, i, src, j):
    """Fold blob record ``src[j]`` into ``dst[i]``: areas and sums add, boxes union."""
    a = dst[i]
    b = src[j]
    a["area"] += b["area"]
    a["left"] = min(a["left"], b["left"])
    a["top"] = min(a["top"], b["top"])
    a["right"] = max(a["right"], b["right"])
    a["bottom"] = max(a["bottom"], b["bottom"])
    a["sum_x"] += b["sum_x"]
    a["sum_y"] += b["sum_y"]
    a["sum_xx"] += b["sum_xx"]
    a["sum_yy"] += b["sum_yy"]
    a["sum_xy"] += b["sum_xy"]
    a["first"] = min(a["first"], b["first"])


@njit(cache=True, nogil=True)
def find_band(
    frame, boxes, bgr, min_run, min_area, x0, x1, y0, y1, pin_top, keep_bottom, out, is_border, top_runs, bottom_runs,
    n_edge, work, row_bytes,
):  # fmt: skip
    """Find the blobs of rows ``y0..y1-1``, columns ``x0..x1-1`` of ``frame``; return how many were written.

    Coordinates stay frame coordinates. With ``pin_top`` / ``keep_bottom``
    the band is one of several that will be stitched (see
    :func:`find_blobs_banded`): blobs touching the band's top row (or still
    open at its bottom row) are written whatever their area, flagged in
    ``is_border``, and the runs of the top and bottom rows are written to
    ``top_runs`` / ``bottom_runs`` as ``(start, end, signature, out row)``
    with their counts in ``n_edge[0]``, ``n_edge[1]``.

    Slots opened on the top row are *pinned*: never freed or reused, and a
    merge keeps a pinned slot as the surviving root, so a top run's slot
    still leads to its blob's root when the band is done.

    Parameters
    ----------
    frame : uint8[H, W, 3], C-contiguous, H and W at most MAX_FRAME_SIDE
    boxes : uint8[k, 7], ``pyxy.color.signature_boxes``
    bgr : bool, channel order of the frame (else RGB)
    min_run : int >= 1, shorter runs are dropped
    min_area : int >= 0, smaller blobs are not written (unless border blobs)
    x0, x1, y0, y1 : the region, 0 <= x0 < x1 <= W, 0 <= y0 < y1 <= H
    pin_top, keep_bottom : bool, see above
    out : RAW_BLOB_DTYPE[n]; blobs beyond the first n are counted, not written (a band to be
        stitched needs them all: n >= band_capacity(y1 - y0, x1 - x0, ...))
    is_border : bool[len(out)] (written only when pin_top or keep_bottom)
    top_runs, bottom_runs : int64[(x1 - x0) // min_run + 1, 4]
    n_edge : int64[2]
    work : int64[>= work_size(x1 - x0, min_run)], scratch
    row_bytes : uint8[>= row_bytes_size(x1 - x0)], scratch
    """
    cols = frame.shape[1]
    width = x1 - x0
    flat = frame.reshape(frame.shape[0] * cols * 3)
    stride = row_stride(width)
    h, s, v, classes = _row_views(row_bytes, stride)
    row_classes = classes[CLASS_LEAD:]
    max_runs = width // min_run + 1
    pool = 3 * max_runs + 2
    # The scratch, carved in the order work_size counts it. Runs of the
    # previous and current row: row parity p uses entries
    # p * run_room ... p * run_room + n_runs[p] - 1 (one spare entry each,
    # which _row_runs may write past the last kept run).
    run_room = max_runs + 1
    r_start = work[0 : 2 * run_room]
    r_end = work[2 * run_room : 4 * run_room]
    r_sig = work[4 * run_room : 6 * run_room]
    r_slot = work[6 * run_room : 8 * run_room]
    at = 8 * run_room
    n_runs = work[at : at + 2]
    at += 2
    parent = work[at : at + pool]
    state = work[at + pool : at + 2 * pool]  # row last continued, _OPEN or _DONE
    pinned = work[at + 2 * pool : at + 3 * pool]  # 1 for a pinned slot
    emitted = work[at + 3 * pool : at + 4 * pool]  # out row of a written root
    free = work[at + 4 * pool : at + 5 * pool]
    merged = work[at + 5 * pool : at + 6 * pool]
    at += 6 * pool
    stats = work[at : at + pool * _N_STATS].reshape((pool, _N_STATS))
    n_runs[_u(0)] = 0
    n_runs[_u(1)] = 0
    for i in range(pool):
        free[_u(i)] = pool - 1 - i
        pinned[_u(i)] = 0
        emitted[_u(i)] = -1
    n_free = pool
    n_out = 0
    n_top = 0
    n_bottom = 0

    for y in range(y0, y1 + 1):
        cur = (y - y0) & 1
        prev = cur ^ 1
        curo = cur * run_room
        prevo = prev * run_room
        n_prev = n_runs[_u(prev)] if y > y0 else 0
        n_cur = 0
        n_merged = 0
        if y < y1:
            first = (y * cols + x0) * 3
            classify_row(flat[first : first + 3 * width], width, bgr, boxes, h, s, v, row_classes)
            n_cur = _row_runs(
                classes, width, x0, min_run, r_start[curo : curo + run_room], r_end[curo : curo + run_room],
                r_sig[curo : curo + run_room],
            )  # fmt: skip
            j = 0
            for g in range(n_cur):
                sig = r_sig[_u(curo + g)]
                start = r_start[_u(curo + g)]
                end = r_end[_u(curo + g)]
                # Join every blob of the previous row this run touches.
                while j < n_prev and r_end[_u(prevo + j)] < start:
                    j += 1
                label = -1
                k = j
                while k < n_prev and r_start[_u(prevo + k)] <= end:
                    if r_sig[_u(prevo + k)] == sig:
                        root = _find(parent, r_slot[_u(prevo + k)])
                        if label == -1:
                            label = root
                        elif root != label:
                            if pinned[_u(root)] != 0 and pinned[_u(label)] == 0:
                                label, root = root, label
                            parent[_u(root)] = label
                            _absorb(stats, label, root)
                            merged[_u(n_merged)] = root
                            n_merged += 1
                    k += 1
                if label == -1:
                    n_free -= 1
                    label = free[_u(n_free)]
                    parent[_u(label)] = label
                    state[_u(label)] = _OPEN
                    pinned[_u(label)] = 1 if pin_top and y == y0 else 0
                    stats[_u(label), _u(_SIG)] = sig
                    stats[_u(label), _u(_AREA)] = 0
                    stats[_u(label), _u(_LEFT)] = start
                    stats[_u(label), _u(_TOP)] = y
                    stats[_u(label), _u(_RIGHT)] = end
                    stats[_u(label), _u(_BOTTOM)] = y
                    for f in range(_SUM_X, _SUM_XY + 1):
                        stats[_u(label), _u(f)] = 0
                    stats[_u(label), _u(_FIRST)] = y * cols + start
                # Add the run: closed-form sums over x = start..end on row y.
                n = end - start + 1
                sum_x = (start + end) * n // 2
                sum_xx = (end * (end + 1) * (2 * end + 1) - (start - 1) * start * (2 * start - 1)) // 6
                stats[_u(label), _u(_AREA)] += n
                stats[_u(label), _u(_LEFT)] = min(stats[_u(label), _u(_LEFT)], start)
                stats[_u(label), _u(_RIGHT)] = max(stats[_u(label), _u(_RIGHT)], end)
                stats[_u(label), _u(_BOTTOM)] = y
                stats[_u(label), _u(_SUM_X)] += sum_x
                stats[_u(label), _u(_SUM_Y)] += y * n
                stats[_u(label), _u(_SUM_XX)] += sum_xx
                stats[_u(label), _u(_SUM_YY)] += y * y * n
                stats[_u(label), _u(_SUM_XY)] += y * sum_x
                r_slot[_u(curo + g)] = label
        # End of row: point this row's runs at their roots, mark those blobs continued.
        for i in range(n_cur):
            root = _find(parent, r_slot[_u(curo + i)])
            r_slot[_u(curo + i)] = root
            state[_u(root)] = y
        if pin_top and y == y0:
            for i in range(n_cur):
                top_runs[i, 0] = r_start[_u(curo + i)]
                top_runs[i, 1] = r_end[_u(curo + i)]
                top_runs[i, 2] = r_sig[_u(curo + i)]
                top_runs[i, 3] = r_slot[_u(curo + i)]  # a pinned slot; mapped to its out row below
            n_top = n_cur
        if keep_bottom and y == y1 - 1:
            for i in range(n_cur):
                bottom_runs[i, 0] = r_start[_u(curo + i)]
                bottom_runs[i, 1] = r_end[_u(curo + i)]
                bottom_runs[i, 2] = r_sig[_u(curo + i)]
                bottom_runs[i, 3] = r_slot[_u(curo + i)]  # a root, written at the closing row below
            n_bottom = n_cur
        # Blobs of the previous row that nothing continued are finished.
        for i in range(n_prev):
            root = _find(parent, r_slot[_u(prevo + i)])
            if state[_u(root)] != y and state[_u(root)] != _DONE:
                state[_u(root)] = _DONE
                border = pinned[_u(root)] != 0 or (keep_bottom and y == y1)
                if border or stats[_u(root), _u(_AREA)] >= min_area:
                    if n_out < out.shape[0]:  # a full out: counted, not written (the caller grows it)
                        _write_blob(out, n_out, stats, root)
                        if pin_top or keep_bottom:
                            is_border[n_out] = border
                    emitted[_u(root)] = n_out
                    n_out += 1
                if pinned[_u(root)] == 0:
                    free[_u(n_free)] = root
                    n_free += 1
        for i in range(n_merged):
            if pinned[merged[_u(i)]] == 0:
                free[_u(n_free)] = merged[_u(i)]
                n_free += 1
        n_runs[_u(cur)] = n_cur
    for i in range(n_top):
        top_runs[i, 3] = emitted[_find(parent, top_runs[i, 3])]
    for i in range(n_bottom):
        bottom_runs[i, 3] = emitted[bottom_runs[i, 3]]
    n_edge[0] = n_top
    n_edge[1] = n_bottom
    return n_out


@njit(cache=True, nogil=True, inline="always")
def find_blobs(frame, boxes, bgr, min_run, min_area, x0, x1, y0, y1, out, work, row_bytes):
    """Find the blobs of the region ``x0..x1-1`` x ``y0..y1-1`` of ``frame``; return how many.

    ``out`` is ``RAW_BLOB_DTYPE[n]``, any ``n``: when the region holds more
    blobs than that, the first ``n`` are written and the return value is
    still the number of blobs, so a caller whose ``out`` was too small calls
    again with one that large (at most :func:`output_capacity`).
    Blobs with area < ``min_area`` are not written. ``work`` and
    ``row_bytes`` are scratch as for :func:`find_band`; nothing is allocated
    here, so a caller that keeps them makes a frame allocation-free.
    """
    return find_band(
        frame, boxes, bgr, min_run, min_area, x0, x1, y0, y1, False, False, out, row_bytes[:0].view(np.bool_),
        work[:0].reshape((0, 4)), work[:0].reshape((0, 4)), work[:2], work[2:], row_bytes,
    )  # fmt: skip


@njit(cache=True, nogil=True, inline="always")
def _join(parent, a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra != rb:
        parent[max(ra, rb)] = min(ra, rb)


@njit(cache=True, parallel=True)
def find_blobs_banded(frame, boxes, bgr, min_run, min_area, x0, x1, y0, y1, n_bands, n_threads, out):
    """:func:`find_blobs` with the region cut into ``n_bands`` horizontal bands run on ``n_threads`` threads.

    Each band is processed by :func:`find_band`; blobs that touch a band
    border are then stitched: runs on the two rows either side of a border
    that share a column and a signature join their blobs, whose areas,
    boxes and pixel sums add up exactly as in one pass. Only then is
    ``min_area`` applied to them, so the result is the same set of blobs as
    :func:`find_blobs` gives (in another order; selection sorts).
    """
    rows = y1 - y0
    width = x1 - x0
    max_runs = width // min_run + 1
    band_rows = (rows + n_bands - 1) // n_bands
    cap = band_capacity(band_rows, width, min_run, min_area)
    outs = np.empty((n_bands, cap), RAW_BLOB_DTYPE)
    borders = np.zeros((n_bands, cap), np.bool_)
    tops = np.empty((n_bands, max_runs, 4), np.int64)
    bottoms = np.empty((n_bands, max_runs, 4), np.int64)
    edges = np.zeros((n_bands, 2), np.int64)
    counts = np.zeros(n_bands, np.int64)
    works = np.empty((n_bands, work_size(width, min_run)), np.int64)
    row_bytes = np.empty((n_bands, row_bytes_size(width)), np.uint8)
    # Bands are dealt to the threads in turn (thread t takes bands t, t + T,
    # t + 2T, ...): neighbouring bands cost about the same, so with several
    # bands per thread the threads finish together even when one half of
    # the frame holds far more colour edges than the other.
    n_workers = max(1, min(n_threads, n_bands))
    for w in prange(n_workers):
        for b in range(w, n_bands, n_workers):
            top = y0 + b * band_rows
            bottom = min(y1, top + band_rows)
            if top < bottom:
                counts[b] = find_band(
                    frame, boxes, bgr, min_run, min_area, x0, x1, top, bottom, b > 0, b < n_bands - 1,
                    outs[b], borders[b], tops[b], bottoms[b], edges[b], works[b], row_bytes[b],
                )  # fmt: skip
    # Blob i of band b gets id offset[b] + i; join border blobs that meet across a border.
    offset = np.zeros(n_bands + 1, np.int64)
    for b in range(n_bands):
        offset[b + 1] = offset[b] + counts[b]
    parent = np.arange(offset[n_bands])
    for b in range(n_bands - 1):
        n_low = edges[b, 1]
        n_high = edges[b + 1, 0]
        j = 0
        for i in range(n_low):
            start = bottoms[b, i, 0]
            end = bottoms[b, i, 1]
            while j < n_high and tops[b + 1, j, 1] < start:
                j += 1
            k = j
            while k < n_high and tops[b + 1, k, 0] <= end:
                if tops[b + 1, k, 2] == bottoms[b, i, 2]:
                    _join(parent, offset[b] + bottoms[b, i, 3], offset[b + 1] + tops[b + 1, k, 3])
                k += 1
    # Fold every border blob into its root (the lowest id of its set), in id order.
    n_out = 0
    # As in find_blobs, an out too small for them all gets the first blobs and the count of all.
    capacity = out.shape[0]
    for b in range(n_bands):
        for i in range(counts[b]):
            if not borders[b, i]:
                if n_out < capacity:
                    out[n_out] = outs[b, i]
                n_out += 1
                continue
            root = _find(parent, offset[b] + i)
            if root == offset[b] + i:
                continue
            rb = 0
            while offset[rb + 1] <= root:
                rb += 1
            absorb_blob(outs[rb], root - offset[rb], outs[b], i)
    for b in range(n_bands):
        for i in range(counts[b]):
            if borders[b, i] and _find(parent, offset[b] + i) == offset[b] + i and outs[b, i]["area"] >= min_area:
                if n_out < capacity:
                    out[n_out] = outs[b, i]
                n_out += 1
    return n_out
