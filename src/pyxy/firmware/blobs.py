"""Stage 5, the M4 core: a frame's Qvals -> the blocks Pixy reports, quirks included.

Data flow::

    Qvals (QVAL_DTYPE) --check_qvals--> int16[n, 4], pool size
    signatures, Params --runtime_boxes, CC_SIGNATURE flags, m_miny
        --_kernels_m4.blob_stage--> normal rows (sig, left, right, top, bottom)
                                    colour-code rows (+ angle)
            (assembly and sort, then block_rules: collect, combine2, combine --
             the same kernel the HS pipeline's rules="pixy" runs, pyxy.rules --
             then colour codes; blobify_assembled enters after the sort)
        --> FirmwareBlocks: normal blocks by signature 1..7, largest first
            within each, then colour-code blocks; as pyxy.Block objects
            with the firmware's x, y, width, height

What the firmware does that a tidy implementation would not (each one has a
hand-built Qval test in ``tests/test_firmware_blobs.py``):

- Each Qval is re-tested against its own signature's box with
  brightness-normalised u and v; a Qval in an overlap that fails is lost.
- The first Qval of a run becomes a 3-pixel segment at once, and again
  part of the run's segment when the run ends: its area counts twice.
  A run still open when the frame ends is dropped.
- Segments connect to the previous row's *span* of a blob (first segment's
  start to last segment's end), so a segment under a gap connects too.
- Blobs only 1 or 2 rows tall are deleted when they finish, except those
  still active at the end of the frame (those are dropped later instead).
- "Max blocks per signature" counts blobs *visited*, skipped ones included.
- combine2 grows one side of a box at a time and repeats until nothing
  changes; combine deletes boxes inside other boxes, across signatures.
- Colour codes: close blobs of colour-code signatures are tagged and
  clumped; per clump the similar-sized members are sorted along the code's
  axis, neighbours of one signature merged, at most 5 kept; the code is the
  smaller of the octal number read either way, with the matching angle.
- The order is not global: signature by signature, then colour codes.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any, overload

import numpy as np

from pyxy._validate import describe
from pyxy.blocks import BLOCK_DTYPE, Block, Blocks
from pyxy.errors import FirmwareError, ParameterTypeError
from pyxy.firmware import _kernels_m0, _kernels_m4
from pyxy.firmware.qvals import QVAL_DTYPE, QVAL_OVERRUN
from pyxy.firmware.signature import (
    CL_NUM_SIGNATURES,
    ColorCodeMode,
    Params,
    as_signature_tuple,
    runtime_boxes,
)

__all__ = [
    "ASSEMBLED_DTYPE",
    "CC_BLOCK_DTYPE",
    "NORMAL_BLOCK_DTYPE",
    "SEGMENT_DTYPE",
    "BlobStage",
    "FirmwareBlocks",
    "assembled_blobs",
    "blobify",
    "blobify_assembled",
    "check_assembled",
    "check_qvals",
    "segments",
]

#: A normal block as the firmware stores it (``BlobA``): signature and inclusive box edges.
NORMAL_BLOCK_DTYPE = np.dtype(
    [("signature", "<u2"), ("left", "<u2"), ("right", "<u2"), ("top", "<u2"), ("bottom", "<u2")]
)
#: A colour-code block (``BlobB``): the octal-coded signature, the box, the angle in degrees.
CC_BLOCK_DTYPE = np.dtype(
    [
        ("signature", "<u2"),
        ("left", "<u2"),
        ("right", "<u2"),
        ("top", "<u2"),
        ("bottom", "<u2"),
        ("angle", "<i2"),
    ]
)

#: A segment handed to an assembler (``SSegment``): both columns inclusive.
SEGMENT_DTYPE = np.dtype([("signature", "<i4"), ("row", "<i4"), ("start", "<i4"), ("end", "<i4")])
#: A blob as an assembler finishes it: its area (pixel count, first Qvals
#: of runs counted twice) and box (``bottom`` is its last row).
ASSEMBLED_DTYPE = np.dtype(
    [
        ("signature", "<i4"),
        ("area", "<i4"),
        ("left", "<i4"),
        ("right", "<i4"),
        ("top", "<i4"),
        ("bottom", "<i4"),
    ]
)

_MAX_LINES = 200
_MAX_COLUMN = 319

# Frames without blocks share these (read-only, so sharing is safe).
_NO_NORMAL = np.empty(0, NORMAL_BLOCK_DTYPE)
_NO_NORMAL.setflags(write=False)
_NO_CODES = np.empty(0, CC_BLOCK_DTYPE)
_NO_CODES.setflags(write=False)


def _block_rows(normal: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """Both kinds of block as ``BLOCK_DTYPE`` rows in wire order, with the firmware's formulas."""
    n = len(normal) + len(codes)
    out = np.empty(n, BLOCK_DTYPE)
    for name in ("area", "index", "age"):
        out[name] = -1
    for name in ("cx", "cy", "major", "minor", "density", "elongation"):
        out[name] = np.nan
    parts = [(0, normal, False), (len(normal), codes, True)]
    for start, part, has_angle in parts:
        if not len(part):
            continue
        left = part["left"].astype(np.int64)
        top = part["top"].astype(np.int64)
        width = part["right"].astype(np.int64) - left
        height = part["bottom"].astype(np.int64) - top
        view = out[start : start + len(part)]
        view["signature"] = part["signature"]
        view["width"] = width
        view["height"] = height
        view["x"] = left + width // 2
        view["y"] = top + height // 2
        view["angle"] = part["angle"] if has_angle else 0
    return out


class FirmwareBlocks(Sequence[Block]):
    """What Pixy reports for one frame: normal blocks, then colour-code blocks, in the firmware's order.

    A sequence of :class:`pyxy.Block` in wire order (serial links: normal
    blocks by signature 1..7, largest first within each signature, then
    colour-code blocks), so ``pyxy.protocol.pixy1.encode_frame(blocks)``
    gives the bytes Pixy sends. The firmware's own records are
    :attr:`normal` and :attr:`color_codes`.

    The Block fields follow the firmware (``getBlock``): ``width = right -
    left`` and ``height = bottom - top`` with both edges inclusive (no +1),
    ``x = left + width // 2``, ``y = top + height // 2``. So a Block's
    ``left``/``top`` equal the firmware's, while its ``right``/``bottom``
    properties (pyxy's ``left + width - 1``) are one less than the
    firmware's edges; use :attr:`normal` for those. ``area`` and the
    centroid are ``None``: Pixy does not report them.

    Attributes
    ----------
    normal:
        :data:`NORMAL_BLOCK_DTYPE` array (signature 1..7, left, right, top, bottom).
    color_codes:
        :data:`CC_BLOCK_DTYPE` array (octal signature, box, angle).
    dropped:
        True when the frame was dropped because the Qval queue overran
        (then there are no blocks).
    """

    __slots__ = ("_blocks", "color_codes", "dropped", "normal")

    def __init__(self, normal: np.ndarray, color_codes: np.ndarray, *, dropped: bool = False) -> None:
        if not isinstance(normal, np.ndarray) or normal.dtype != NORMAL_BLOCK_DTYPE or normal.ndim != 1:
            raise TypeError(f"normal must be a 1-D NORMAL_BLOCK_DTYPE array, got {describe(normal)}")
        if not isinstance(color_codes, np.ndarray) or color_codes.dtype != CC_BLOCK_DTYPE or color_codes.ndim != 1:
            raise TypeError(f"color_codes must be a 1-D CC_BLOCK_DTYPE array, got {describe(color_codes)}")
        normal.setflags(write=False)
        color_codes.setflags(write=False)
        self.normal = normal
        self.color_codes = color_codes
        self.dropped = dropped
        self._blocks: Blocks | None = None  # built on first use: process_bayer() stays cheap

    @classmethod
    def _wrap(cls, normal: np.ndarray, color_codes: np.ndarray) -> FirmwareBlocks:
        """Unchecked: read-only 1-D arrays of the two dtypes (what BlobStage.blocks makes; saves ~0.4 us)."""
        self = cls.__new__(cls)
        self.normal = normal
        self.color_codes = color_codes
        self.dropped = False
        self._blocks = None
        return self

    @classmethod
    def empty(cls, *, dropped: bool = False) -> FirmwareBlocks:
        """No blocks (a frame Pixy sends nothing for)."""
        return cls(np.empty(0, NORMAL_BLOCK_DTYPE), np.empty(0, CC_BLOCK_DTYPE), dropped=dropped)

    def to_blocks(self) -> Blocks:
        """The blocks as :class:`pyxy.Blocks`, in wire order (see the class docstring)."""
        if self._blocks is None:
            self._blocks = Blocks(_block_rows(self.normal, self.color_codes))
        return self._blocks

    def usb_order(self) -> Blocks:
        """The order libpixyusb returns them in: colour-code blocks first, then normal blocks."""
        n = len(self.normal)
        array = self.to_blocks().array
        return Blocks(np.concatenate([array[n:], array[:n]]))

    def __len__(self) -> int:
        return len(self.normal) + len(self.color_codes)

    @overload
    def __getitem__(self, i: int) -> Block: ...
    @overload
    def __getitem__(self, i: slice) -> Blocks: ...
    def __getitem__(self, i: int | slice) -> Block | Blocks:
        return self.to_blocks()[i]

    def __iter__(self) -> Iterator[Block]:
        return iter(self.to_blocks())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, FirmwareBlocks):
            return (
                np.array_equal(self.normal, other.normal)
                and np.array_equal(self.color_codes, other.color_codes)
                and self.dropped == other.dropped
            )
        if isinstance(other, Sequence):
            return list(self) == list(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        normal = [tuple(int(v) for v in row) for row in self.normal]
        codes = [tuple(int(v) for v in row) for row in self.color_codes]
        extra = ", dropped=True" if self.dropped else ""
        return f"FirmwareBlocks(normal={normal}, color_codes={codes}{extra})"


def check_qvals(qvals: Any, name: str = "qvals") -> tuple[np.ndarray, int]:
    """Validate a Qval stream; return it as int16[n, 4] (up to its end marker) and its Qval count.

    Raises
    ------
    FirmwareError
        Something the M0 never sends and the M4 would crash on: no end
        marker (0xffff or 0xfffe), a Qval before the first line marker,
        more than 200 lines, a signature field of 0, a column outside 1..319.
    """
    if not isinstance(qvals, np.ndarray) or qvals.dtype != QVAL_DTYPE or qvals.ndim != 1:
        raise FirmwareError(
            f"{name} must be a 1-D array of pyxy.firmware.QVAL_DTYPE (from qvals() or make_qvals()), "
            f"got {describe(qvals)}"
        )
    col = qvals["col"].astype(np.int64)
    ends = np.flatnonzero(col >= QVAL_OVERRUN)
    if not len(ends):
        raise FirmwareError(f"{name} has no end-of-frame marker (col 0xffff, or 0xfffe for an overrun)")
    stop = int(ends[0]) + 1
    col = col[: stop - 1]
    markers = col == 0
    lines = int(np.count_nonzero(markers))
    if lines > _MAX_LINES:
        raise FirmwareError(f"{name} has {lines} line markers; a frame has at most 200 lines")
    if len(col) and not markers[0]:
        raise FirmwareError(f"{name}[0] is a Qval before the first line marker (col 0)")
    data = col[~markers]
    bad_sig = np.flatnonzero((data & 7) == 0)
    if len(bad_sig):
        value = int(data[bad_sig[0]])
        raise FirmwareError(f"{name} has a Qval with col 0x{value:04x}: its signature bits (col & 7) are 0")
    columns = data >> 3
    bad_col = np.flatnonzero((columns < 1) | (columns > _MAX_COLUMN))
    if len(bad_col):
        raise FirmwareError(
            f"{name} has a Qval at column {int(columns[bad_col[0]])}; the second quad of a pair is in 1..319"
        )
    raw = np.ascontiguousarray(qvals[:stop]).view(np.int16).reshape(stop, 4)
    return raw, len(data)


def _cc_flags(sigs: Sequence[Any], params: Params) -> np.ndarray:
    flags = np.zeros(CL_NUM_SIGNATURES + 1, np.bool_)
    flags[0] = params.color_code_mode == ColorCodeMode.CC_ONLY  # getType(0) is 0
    for i, sig in enumerate(sigs):
        flags[i + 1] = params.is_color_code_signature(sig)
    return flags


class BlobStage:
    """The M4 stage with its tables and buffers prepared once (what :class:`Pipeline` uses).

    Parameters
    ----------
    signatures, params:
        As for :func:`blobify`.
    capacity:
        Qvals per frame the scratch buffers are sized for; larger streams
        grow them.
    """

    def __init__(self, signatures: Any, params: Params | None = None, capacity: int = 0) -> None:
        sigs = as_signature_tuple(signatures)
        if params is None:
            params = Params()
        elif not isinstance(params, Params):
            raise ParameterTypeError(f"params must be a pyxy.firmware.Params, got {describe(params)}")
        self.signatures = sigs
        self.params = params
        self.boxes = runtime_boxes(sigs, params)
        self.table = _kernels_m0.exact_check_table(self.boxes)
        self.miny = params.min_brightness_level
        self._cc = _cc_flags(sigs, params)
        area = params.min_block_area
        self._min_area = area - (1 << 32) if area >= 1 << 31 else area  # the firmware's (int) cast
        self.segs = np.empty((0, 4), np.int64)
        self.work = np.zeros(_kernels_m4.work_size(0), np.int32)
        k = _kernels_m4
        self.work[k.CFG_MODE] = int(params.color_code_mode)
        self.work[k.CFG_MAX_BLOBS] = params.effective_max_blocks
        self.work[k.CFG_MAX_PER_MODEL] = params.max_blocks_per_signature
        self.work[k.CFG_MIN_AREA] = self._min_area
        self.work[k.CFG_MERGE_X] = self.work[k.CFG_MERGE_Y] = k.MAX_MERGE_DIST
        self.work[k.CFG_MIN_SPAN] = k.MIN_SPAN
        self.work[k.CFG_CC : k.CFG_CC + CL_NUM_SIGNATURES + 1] = self._cc
        self.reserve(capacity)
        self._out = np.zeros(_kernels_m4.OUT_SIZE, np.uint16)

    def reserve(self, n_qvals: int) -> None:
        """Size ``segs`` and ``work`` (whose pool has a row per segment) for ``n_qvals`` Qvals.

        Each Qval ends at most one run and starts at most one single segment,
        each line marker ends at most one run, and each segment makes at most
        one blob; two spare rows for the branch-free writes.
        """
        need = 2 * n_qvals + 203
        if self.segs.shape[0] < need:
            self.segs = np.empty((need, 4), np.int64)
            work = np.zeros(_kernels_m4.work_size(need), np.int32)
            work[: _kernels_m4.POOL] = self.work[: _kernels_m4.POOL]  # the parameters
            self.work = work

    def segments_of(self, raw: np.ndarray, n_qvals: int) -> tuple[int, int]:
        """Run-length analysis of a validated stream into ``segs``: (segments, end marker)."""
        self.reserve(n_qvals)
        count, end = _kernels_m0.run_segments(raw, self.table, self.miny, self.segs)
        return int(count), int(end)

    def blocks(self, n_segs: int) -> FirmwareBlocks:
        """The blocks of the ``n_segs`` segments in ``segs`` (assembly, blobify, colour codes)."""
        # The parameters are in ``work`` already; the rows come back as bytes
        # (frombuffer of tobytes: ~0.3 us, read-only; copy().view() took ~0.7 us an array).
        n, n_codes = _kernels_m4.blob_stage(self.segs, n_segs, self.work, self._out)
        return self._rows(n, n_codes)

    def _rows(self, n: int, n_codes: int) -> FirmwareBlocks:
        out = self._out
        normal = np.frombuffer(out[: 5 * n].tobytes(), NORMAL_BLOCK_DTYPE) if n else _NO_NORMAL
        if n_codes:
            start = _kernels_m4.OUT_CODES
            codes = np.frombuffer(out[start : start + 6 * n_codes].tobytes(), CC_BLOCK_DTYPE)
        else:
            codes = _NO_CODES
        return FirmwareBlocks._wrap(normal, codes)

    def blocks_of_assembled(self, rows: np.ndarray) -> FirmwareBlocks:
        """The blocks of assembled blobs (validated :data:`ASSEMBLED_DTYPE` rows, see :func:`blobify_assembled`)."""
        n = len(rows)
        self.reserve(n)
        table = np.empty((n, 6), np.int64)
        for f, name in enumerate(ASSEMBLED_DTYPE.names or ()):
            table[:, f] = rows[name]
        count, n_codes = _kernels_m4.assembled_stage(table, n, self.work, self._out)
        return self._rows(count, n_codes)

    def run(self, raw: np.ndarray, n_qvals: int) -> FirmwareBlocks:
        """Blocks of a validated stream (``check_qvals``'s output)."""
        n_segs, end = self.segments_of(raw, n_qvals)
        if end == QVAL_OVERRUN:  # the firmware drops the frame
            return FirmwareBlocks.empty(dropped=True)
        return self.blocks(n_segs)


def blobify(qvals: Any, signatures: Any, params: Params | None = None) -> FirmwareBlocks:
    """The blocks firmware 2.0.19 reports for a frame's Qval stream.

    Parameters
    ----------
    qvals:
        A :data:`~pyxy.firmware.QVAL_DTYPE` stream, from :func:`pyxy.firmware.qvals`
        or :func:`pyxy.firmware.make_qvals`; read up to its first end marker.
    signatures:
        ``{slot: FirmwareSignature}`` or a sequence for slots 1, 2, ...
    params:
        Firmware parameters (default ``Params()``).

    Returns
    -------
    FirmwareBlocks
        Empty with ``dropped=True`` if the stream ends with the queue-overrun
        marker 0xfffe (the firmware drops that frame).

    Raises
    ------
    FirmwareError
        The stream is not one the M0 core could send (see :func:`check_qvals`).
    """
    raw, n = check_qvals(qvals)
    return BlobStage(signatures, params, n).run(raw, n)


def segments(qvals: Any, signatures: Any, params: Params | None = None) -> np.ndarray:
    """The segments the M4's run-length analysis hands to the assemblers, in order.

    The first stage of :func:`blobify`, exposed so each quirk can be seen:
    the first Qval of a run as ``[c-1, c+1]`` at once, a run of merged Qvals
    as ``[first-1, last]`` when it ends, a failing Qval ending a run without
    becoming "previous", a run still open at the end of the frame dropped.

    Returns
    -------
    numpy.ndarray
        :data:`SEGMENT_DTYPE` rows (signature, row, start, end).
    """
    raw, n = check_qvals(qvals)
    stage = BlobStage(signatures, params, n)
    count, _ = stage.segments_of(raw, n)
    out = np.empty(count, SEGMENT_DTYPE)
    for f, name in enumerate(SEGMENT_DTYPE.names or ()):
        out[name] = stage.segs[:count, f]
    return out


def assembled_blobs(qvals: Any, signatures: Any, params: Params | None = None) -> np.ndarray:
    """Every blob the seven assemblers finish, per signature in their sorted order.

    The stage between :func:`segments` and blobify's filters: blobs 1-2 rows
    tall finished before the end of the frame are already gone, those still
    active at the end are not; within a signature the order is the
    firmware's merge sort by area (descending; ties as the firmware leaves
    them). A frame ending with the overrun marker has no blobs.

    Returns
    -------
    numpy.ndarray
        :data:`ASSEMBLED_DTYPE` rows, signature 1 first.
    """
    raw, n = check_qvals(qvals)
    stage = BlobStage(signatures, params, n)
    count, end = stage.segments_of(raw, n)
    if end == QVAL_OVERRUN:
        return np.empty(0, ASSEMBLED_DTYPE)
    k = _kernels_m4
    work = stage.work
    used = k.assemble(stage.segs, count, work)
    rows = []
    for s in range(CL_NUM_SIGNATURES):
        order, length = k.sort_finished(work[k.FINISHED + s], work, k.POOL + (used << k.SHIFT))
        for b in work[order : order + length]:
            p = k.POOL + (int(b) << k.SHIFT)
            rows.append(
                (s + 1, work[p + k.AREA], work[p + k.LEFT], work[p + k.RIGHT], work[p + k.TOP], work[p + k.LB_ROW])
            )
    return np.array(rows, dtype=ASSEMBLED_DTYPE)


def check_assembled(blobs: Any, name: str = "blobs") -> np.ndarray:
    """Validate assembled blobs for :func:`blobify_assembled`; return them as a contiguous array.

    Raises
    ------
    FirmwareError
        Not a 1-D :data:`ASSEMBLED_DTYPE` array, a signature outside 1..7 or
        out of order (the rows are grouped by signature 1..7), a box with
        left > right or top > bottom or an edge outside 0..65535, or a
        negative area.
    """
    if not isinstance(blobs, np.ndarray) or blobs.dtype != ASSEMBLED_DTYPE or blobs.ndim != 1:
        raise FirmwareError(
            f"{name} must be a 1-D array of pyxy.firmware.ASSEMBLED_DTYPE (from assembled_blobs()), "
            f"got {describe(blobs)}"
        )
    sig = blobs["signature"]
    bad = sig[(sig < 1) | (sig > CL_NUM_SIGNATURES)]
    if len(bad):
        raise FirmwareError(f"{name} has a signature outside 1..{CL_NUM_SIGNATURES}: {int(bad[0])}")
    if np.any(np.diff(sig) < 0):
        raise FirmwareError(f"{name} must be grouped by signature 1..7 in order, as assembled_blobs() returns them")
    for lo, hi in (("left", "right"), ("top", "bottom")):
        if np.any(blobs[lo] > blobs[hi]):
            raise FirmwareError(f"{name} has a box with {lo} > {hi}")
        for edge in (lo, hi):
            if len(blobs) and (blobs[edge].min() < 0 or blobs[edge].max() > 0xFFFF):
                raise FirmwareError(f"{name} has a {edge} edge outside 0..65535")
    if np.any(blobs["area"] < 0):
        raise FirmwareError(f"{name} has a negative area")
    return np.ascontiguousarray(blobs)


def blobify_assembled(blobs: Any, signatures: Any, params: Params | None = None) -> FirmwareBlocks:
    """The blocks firmware 2.0.19 reports for blobs already assembled: blobify's filters, merges and colour codes.

    The second half of :func:`blobify`: ``blobify(q, s, p) ==
    blobify_assembled(assembled_blobs(q, s, p), s, p)``. It takes any box
    list, so the block rules can be tried on blobs from elsewhere (such as
    the HS pipeline's, see :mod:`pyxy.rules`).

    Parameters
    ----------
    blobs:
        :data:`ASSEMBLED_DTYPE` rows grouped by signature 1..7, each group
        in the order blobify visits it (the firmware's sort: largest area
        first). ``bottom`` is the blob's last row.
    signatures, params:
        As for :func:`blobify` (the signatures' types say which are colour-code signatures).

    Raises
    ------
    FirmwareError
        See :func:`check_assembled`.
    """
    rows = check_assembled(blobs)
    return BlobStage(signatures, params, len(rows)).blocks_of_assembled(rows)
