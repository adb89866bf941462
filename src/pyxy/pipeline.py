"""The Pixy colour-connected-components pipeline: frame in, Blocks out.

Data flow::

    Pipeline(signatures, options)     validates once, builds the colour table
    .process(frame)
        check_frame                   H x W x 3 uint8, any strides (skipped, with the region
                                      arithmetic, on the one-call path for a plain C-contiguous
                                      uint8 frame of the shape the buffers were made for)
        one thread, numba backend, no colour-code combining and (rules="pixy") no
        colour-code signature: one numba call
            _kernels.frame.frame_blocks (rules="exact") or
            _kernels.frame_rules.frame_blocks_by_rules (rules="pixy")
                                          find_blobs, the block rules, select_blocks, as below
        otherwise, step by step:
            _kernels.blobs.find_blobs     classify + runs + assembly, one fused pass
                                          (min_area applied here), into a blob buffer
                                          that starts small and grows when a frame
                                          holds more (the frame is found again)
            rules                         rules="pixy": Pixy's block rules (drops, merges,
                                          deletions; pyxy.rules), as the firmware does
                                          before its colour codes
            colorcodes                    colour-code blobs -> code blocks (if any)
            _kernels.select               order, max_blocks_per_signature, max_blocks
        -> Blocks

Ordering (architecture.md): area descending, then signature, then top, then
left; remaining ties (possible only for oddly interleaved blobs) go to the
blob whose first pixel comes first in raster order, so the result is a
deterministic function of the frame.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
import numpy as np

from pyxy import _backend
from pyxy._kernels import blobs as _kb
from pyxy._kernels import frame as _kf
from pyxy._kernels import select as _ks
from pyxy._kernels.blobs import MAX_FRAME_SIDE, RAW_BLOB_DTYPE
from pyxy._validate import MAX_SIDE, check_bool, check_channels, check_choice, check_frame, check_int, describe
from pyxy.blocks import BLOCK_DTYPE, Blocks, wrap_read_only
from pyxy.color import Channels, ColourTable, colour_table
from pyxy.colorcodes import COLOR_CODE_MODES, ColorCodeMode, combine_color_codes
from pyxy.errors import FrameError, ParameterError
from pyxy.rules import BlockRules, Rules, check_rules
from pyxy.signatures import SignatureSet, as_signature_set

__all__ = ["Pipeline", "select_blocks"]

_UINT8 = np.dtype(np.uint8)
#: The one-call kernel's rule words for rules="exact" (it takes none).
_NO_RULES = np.zeros(0, np.int64)
_NO_RULES.setflags(write=False)  # as BlockRules' words are: one array type, one compiled kernel


def _frame_blocks_by_rules() -> Any:
    """The one-call kernel with Pixy's block rules (it loads the firmware kernels, as the rules do)."""
    from pyxy._kernels.frame_rules import frame_blocks_by_rules

    return frame_blocks_by_rules


#: The selection kernel's dtype argument (it allocates the blocks itself).
_NO_BLOCKS = np.empty(0, BLOCK_DTYPE)


def select_blocks(
    raw: np.ndarray,
    max_blocks: int | None = None,
    max_blocks_per_signature: int | None = None,
    orientation: bool = False,
) -> Blocks:
    """Order raw blob records (:data:`~pyxy.RAW_BLOB_DTYPE`), apply the caps, return :class:`Blocks`.

    ``max_blocks`` and ``max_blocks_per_signature`` are as for
    :class:`Pipeline` (``None``: no cap); ``orientation`` gives plain blocks
    their major axis angle.
    """
    max_blocks = check_int(max_blocks, "max_blocks", minimum=0, allow_none=True)
    cap = check_int(max_blocks_per_signature, "max_blocks_per_signature", minimum=0, allow_none=True)
    orientation = check_bool(orientation, "orientation")
    return _selected(
        np.ascontiguousarray(raw, dtype=RAW_BLOB_DTYPE), max_blocks, -1 if cap is None else cap, orientation
    )


def _selected(raw: np.ndarray, max_blocks: int | None, signature_cap: int, orientation: bool) -> Blocks:
    """:func:`select_blocks` on a contiguous record array, the per-signature cap already -1 for none."""
    cap = -1 if max_blocks is None else max_blocks
    return Blocks._trusted(_ks.selected_blocks(raw, len(raw), cap, signature_cap, orientation, _NO_BLOCKS))


def _check_roi(roi: Any) -> tuple[int, int, int, int] | None:
    if roi is None:
        return None
    if isinstance(roi, (str, bytes)) or not hasattr(roi, "__len__") or len(roi) != 4:
        raise ParameterError(f"roi must be (x, y, width, height) or None, got {describe(roi)}")
    # Frames are at most MAX_SIDE a side, so no roi beyond that could ever fit one.
    x, y, w, h = (
        check_int(v, f"roi {name}", minimum=0, maximum=MAX_SIDE - (name in "xy"))
        for v, name in zip(roi, ("x", "y", "width", "height"), strict=True)
    )
    if w < 1 or h < 1:
        raise ParameterError(f"roi width and height must be >= 1, got {w}x{h}")
    return x, y, w, h


def first_capacity(rows: int, cols: int, min_run: int, min_area: int) -> int:
    """Blob records a region's output buffer starts with: a few thousand, never more than the region can hold.

    The worst case (one blob per ``max(min_run, min_area, 1)`` pixels, a
    checkerboard) would be 23 GiB of records for a 20000 x 20000 frame with
    ``min_run=1, min_area=0``; photographs give tens to hundreds of blobs.
    A frame that finds more blobs than the buffer holds is found again with
    a buffer that holds them all (:meth:`Pipeline._find`), and the buffer
    is kept for the next frames.
    """
    return min(_kb.output_capacity(rows, cols, min_run, min_area), 4096 + rows * cols // 1024)


class _Scratch:
    """The kernel's buffers for frames of one shape: blob records out (grown on demand), int64 work, row bytes, params.

    ``words`` is ``out`` seen as int64, ``params`` the pipeline's numbers
    for this region and ``rules`` the block rules' words for this frame size
    (empty for ``rules="exact"``), as :func:`~pyxy._kernels.frame.frame_blocks`
    takes them.
    """

    __slots__ = ("frame_shape", "out", "params", "region", "row_bytes", "rules", "words", "work")

    def __init__(
        self,
        frame_shape: tuple[int, ...],
        region: tuple[int, int, int, int],
        params: np.ndarray,
        rules: np.ndarray,
        min_run: int,
        min_area: int,
    ) -> None:
        x0, x1, y0, y1 = region
        rows, cols = y1 - y0, x1 - x0
        self.frame_shape = frame_shape  # the region is a function of it: the roi is fixed
        self.region = region
        self.params = params
        self.rules = rules
        self.grow(first_capacity(rows, cols, min_run, min_area))
        self.work = np.empty(_kb.work_size(max(cols, 1), min_run), np.int64)
        self.row_bytes = np.empty(_kb.row_bytes_size(max(cols, 1)), np.uint8)

    def grow(self, capacity: int) -> None:
        """A new blob buffer of ``capacity`` records."""
        self.out = np.empty(capacity, RAW_BLOB_DTYPE)
        self.words = self.out.view(np.int64)


#: Most bytes of band buffers ``Pipeline(threads=N)`` allocates per frame; a larger frame runs on one thread.
BANDED_BUDGET = 256 * 2**20


def _banded_bytes(rows: int, cols: int, bands: int, min_run: int, min_area: int) -> int:
    """Bytes of blob records :func:`~pyxy._kernels.blobs.find_blobs_banded` allocates for its bands."""
    band_rows = -(-rows // bands)
    return bands * int(_kb.band_capacity(band_rows, cols, min_run, min_area)) * RAW_BLOB_DTYPE.itemsize


class _State(NamedTuple):
    """What a signature set decides, swapped as one object so a frame sees one set (read once per call)."""

    signatures: SignatureSet
    table: ColourTable
    cc_signatures: frozenset[int]
    # One thread, no colour-code combining and, with the block rules, no colour-code signature:
    # one numba call a frame (Pipeline._frame_kernel).
    one_call: bool


class Pipeline:
    """Pixy's per-frame colour tracking: signatures in, :class:`Blocks` per frame out.

    Parameters
    ----------
    signatures:
        A :class:`~pyxy.SignatureSet` (or ``{slot: Signature}``, or one
        Signature for slot 1). It is copied: later changes to it do not
        affect this pipeline.
    channels:
        Channel order of the frames: ``"rgb"`` (default) or ``"bgr"`` (OpenCV).
    min_run:
        Runs of one signature shorter than this many pixels are noise and
        dropped before assembly (1..65535; default 2).
    min_area:
        Blobs with fewer pixels are dropped (Pixy's "Min block area", default
        20; 0..2**31 - 1).
    max_blocks:
        Report at most this many blocks, the largest first (default 100;
        ``None`` for all; at most 2**31 - 1).
    max_blocks_per_signature:
        Keep at most this many blocks of each signature (``None``: no limit;
        at most 2**31 - 1).
    color_codes:
        Pixy's colour-code mode: ``"enabled"`` (default), ``"disabled"``,
        ``"only"`` or ``"mixed"``; see :mod:`pyxy.colorcodes`. It matters only
        when a signature has ``color_code=True`` (or in ``"only"`` mode).
    color_code_distance:
        Largest gap in pixels between the boxes of two patches of one
        colour-code tag (default 8; 0..65535).
    roi:
        ``(x, y, width, height)``: process only that region of each frame.
        Block coordinates stay frame coordinates. ``None`` (default): the
        whole frame. Frames are at most 65535 px a side, and so is the roi.
    orientation:
        Give plain blocks an ``angle``: the direction of the blob's major
        axis in whole degrees (counter-clockwise, y up, -90..90). Default
        False: 0, as on Pixy. Colour-code blocks always carry their angle.
    threads:
        Process frames on this many numba threads: the frame is cut into
        horizontal bands (three per thread, dealt out in turn so that busy
        and quiet parts of the image share out evenly) and the blobs that
        cross band borders are stitched. The blocks are identical to
        ``threads=1``; only tall frames gain, and only when the cores are
        free (a busy second core makes two threads slower than one).
        1..256. The bands' buffers are sized for their worst case, so a
        frame for which they would exceed :data:`BANDED_BUDGET` bytes (with
        ``min_run=1, min_area=0``, about 4 megapixels; with the defaults, 80) runs
        on one thread.
    rules:
        ``"pixy"`` (default): report what a real Pixy reports. After the
        exact connected components, the firmware's block stage runs (the
        same kernel as :mod:`pyxy.firmware`'s): blobs 2 rows tall or less
        are dropped, boxes of one signature within 7 px of each other are
        merged until nothing merges, and boxes inside another box are
        deleted; then colour codes and the caps. As on Pixy, blobs are
        collected signature by signature, largest first, until
        ``max_blocks`` are collected. The distances scale with the frame
        size (Pixy counts in 320x200; see :mod:`pyxy.rules`). A merged
        block's area, centroid and moments are the sums over its parts.
        ``"exact"``: the exact 4-connected components, as OpenCV or
        ``scipy.ndimage.label`` find them.

    Examples
    --------
    >>> import numpy as np, pyxy
    >>> sigs = pyxy.SignatureSet({1: pyxy.Signature(hue=(245, 10), saturation=(100, 255))})
    >>> frame = np.zeros((200, 320, 3), np.uint8); frame[50:80, 100:140] = (220, 20, 20)
    >>> [(b.signature, b.x, b.y, b.width, b.height) for b in pyxy.Pipeline(sigs).process(frame)]
    [(1, 120, 65, 40, 30)]
    """

    def __init__(
        self,
        signatures: SignatureSet | Any,
        *,
        channels: Channels = "rgb",
        min_run: int = 2,
        min_area: int = 20,
        max_blocks: int | None = 100,
        max_blocks_per_signature: int | None = None,
        color_codes: ColorCodeMode = "enabled",
        color_code_distance: int = 8,
        roi: tuple[int, int, int, int] | None = None,
        orientation: bool = False,
        threads: int = 1,
        rules: Rules = "pixy",
    ) -> None:
        self._channels = check_channels(channels)
        self._min_run = check_int(min_run, "min_run", minimum=1, maximum=MAX_SIDE)
        self._min_area = check_int(min_area, "min_area", minimum=0)
        self._max_blocks = check_int(max_blocks, "max_blocks", minimum=0, allow_none=True)
        self._max_per_sig = check_int(max_blocks_per_signature, "max_blocks_per_signature", minimum=0, allow_none=True)
        self._signature_cap = -1 if self._max_per_sig is None else self._max_per_sig  # the selection kernel's "no cap"
        self._cc_mode: ColorCodeMode = check_choice(color_codes, "color_codes", COLOR_CODE_MODES)
        self._cc_distance = check_int(color_code_distance, "color_code_distance", minimum=0, maximum=MAX_SIDE)
        self._roi = _check_roi(roi)
        self._threads = check_int(threads, "threads", minimum=1, maximum=256)
        self._orientation = check_bool(orientation, "orientation")
        self._rules: Rules = check_rules(rules)
        self._block_rules = (
            BlockRules(
                min_area=self._min_area,
                max_blocks_per_signature=self._max_per_sig,
                max_blocks=self._max_blocks,
                color_codes=self._cc_mode,
            )
            if self._rules == "pixy"
            else None
        )
        # The one-call kernel (Pipeline._one_call); the block rules' one loads with them.
        self._frame_kernel = _kf.frame_blocks if self._block_rules is None else _frame_blocks_by_rules()
        self.signatures = signatures
        # The kernel's buffers, reused between frames of one shape (so a frame
        # allocates nothing in the kernel). Taken with list.pop and given back
        # with append, both atomic: cheaper than a lock once the caches are
        # evicted (benchmarks/bench_call_overhead.py). Threads that run frames
        # at once each take or make one; a buffer for another frame shape is
        # replaced, so the list holds at most one per thread that ever ran at
        # the same time as another.
        self._spare: list[_Scratch] = []

    @property
    def signatures(self) -> SignatureSet:
        """A copy of the signature set in use; assign a new set to change it.

        Assigning is safe while other threads call :meth:`process`: each
        frame is processed wholly with the set in use when its call began.
        """
        return self._state.signatures.copy()

    @signatures.setter
    def signatures(self, signatures: SignatureSet | Any) -> None:
        copy = as_signature_set(signatures).copy()
        cc = frozenset(slot for slot, sig in copy.enabled_items() if sig.color_code)
        # One numba call a frame, unless colour codes are formed, or the block rules must treat colour-code
        # signatures apart (they do even with color_codes="disabled"), or frames are cut into bands.
        combines = self._cc_mode == "only" or (self._cc_mode != "disabled" and bool(cc))
        one_call = self._threads == 1 and not combines and not (cc and self._block_rules is not None)
        self._state = _State(copy, colour_table(copy, self._channels), cc, one_call)  # one assignment: atomic

    @property
    def channels(self) -> Channels:
        """Channel order of the frames."""
        return self._channels

    @property
    def min_run(self) -> int:
        """Shortest run kept, in pixels."""
        return self._min_run

    @property
    def min_area(self) -> int:
        """Smallest blob kept, in pixels."""
        return self._min_area

    @property
    def max_blocks(self) -> int | None:
        """Most blocks reported per frame (None: all)."""
        return self._max_blocks

    @property
    def max_blocks_per_signature(self) -> int | None:
        """Most blocks per signature (None: no limit)."""
        return self._max_per_sig

    @property
    def color_codes(self) -> ColorCodeMode:
        """Colour-code mode."""
        return self._cc_mode

    @property
    def color_code_distance(self) -> int:
        """Largest gap within a colour-code tag, px."""
        return self._cc_distance

    @property
    def roi(self) -> tuple[int, int, int, int] | None:
        """Region processed, (x, y, width, height), or None."""
        return self._roi

    @property
    def threads(self) -> int:
        """Numba threads a frame is processed on."""
        return self._threads

    @property
    def orientation(self) -> bool:
        """Whether plain blocks get their major axis angle."""
        return self._orientation

    @property
    def rules(self) -> Rules:
        """``"pixy"``: Pixy's block rules after the exact components; ``"exact"``: the exact components."""
        return self._rules

    @property
    def table_nbytes(self) -> int:
        """Bytes of colour-classification tables this pipeline holds (its signature boxes: at most 49)."""
        return self._state.table.nbytes

    def find_blobs(self, frame: np.ndarray) -> np.ndarray:
        """All blobs of ``frame`` with area >= min_area, unordered.

        Returns the kernel's raw blob records (:data:`~pyxy.RAW_BLOB_DTYPE`:
        box, area, pixel sums and second moments, the first pixel's raster
        position): the exact connected components, before the block rules,
        colour codes and caps, whatever ``rules`` says. For most uses
        :meth:`process` is what you want.
        """
        frame = check_frame(frame)
        region = self._region(frame)
        state = self._state
        scratch = self._take_scratch(frame, region)
        try:
            return self._find(frame, region, scratch, state).copy()
        finally:
            self._spare.append(scratch)

    def process(self, frame: np.ndarray) -> Blocks:
        """The blocks of one frame, largest first. See the class docstring."""
        state = self._state  # read once: another thread may assign new signatures meanwhile
        spare = self._spare
        try:
            scratch: _Scratch | None = spare.pop()
        except IndexError:  # none yet, or another thread's frame has it
            scratch = None
        try:
            # The common case, decided with as few Python steps as can be (each costs microseconds once the
            # caches are evicted): a frame of the shape the buffers were made for, when check_frame and
            # _region accepted a frame of that shape, and so the same region.
            if (
                scratch is not None
                and state.one_call
                and type(frame) is np.ndarray
                and frame.shape == scratch.frame_shape
                and frame.dtype is _UINT8
                and frame.flags.c_contiguous
                and _backend.backend() == "numba"
            ):
                return self._one_call(frame, scratch, state)
            frame = check_frame(frame)
            region = self._region(frame)
            if scratch is None or scratch.frame_shape != frame.shape:
                scratch = self._new_scratch(frame, region)
            return self._blocks(frame, region, scratch, state)
        finally:
            if scratch is not None:
                spare.append(scratch)

    def _blocks(self, frame: np.ndarray, region: tuple[int, int, int, int], scratch: _Scratch, state: _State) -> Blocks:
        if state.one_call and _backend.backend() == "numba":
            return self._one_call(frame, scratch, state)
        return self._select(self._find(frame, region, scratch, state), frame, state)

    def _one_call(self, frame: np.ndarray, scratch: _Scratch, state: _State) -> Blocks:
        """The blocks of a checked frame from one numba call (no colour codes, one thread)."""
        params, kernel = scratch.params, self._frame_kernel
        blocks = kernel(frame, state.table.boxes, params, scratch.words, scratch.work, scratch.row_bytes, scratch.rules)
        if not len(blocks) and params[_kf.P_COUNT] > len(scratch.out):
            self._grow(scratch, int(params[_kf.P_COUNT]))
            blocks = kernel(
                frame, state.table.boxes, params, scratch.words, scratch.work, scratch.row_bytes, scratch.rules
            )
        return wrap_read_only(blocks)

    def _region(self, frame: np.ndarray) -> tuple[int, int, int, int]:
        """``(x0, x1, y0, y1)`` of the pixels to process in ``frame``."""
        rows, cols = frame.shape[0], frame.shape[1]
        if rows > MAX_FRAME_SIDE or cols > MAX_FRAME_SIDE:
            raise FrameError(
                f"frame must be at most {MAX_FRAME_SIDE} px on a side (blob coordinates are 16-bit), got {cols}x{rows}"
            )
        if self._roi is None:
            return 0, cols, 0, rows
        x, y, w, h = self._roi
        if x + w > cols or y + h > rows:
            raise FrameError(f"roi (x={x}, y={y}, width={w}, height={h}) does not fit in the frame of {cols}x{rows} px")
        return x, x + w, y, y + h

    def _new_scratch(self, frame: np.ndarray, region: tuple[int, int, int, int]) -> _Scratch:
        params = np.zeros(_kf.N_PARAMS, np.int64)
        params[_kf.P_BGR] = self._channels == "bgr"
        params[_kf.P_MIN_RUN] = self._min_run
        params[_kf.P_MIN_AREA] = self._min_area
        params[_kf.P_X0], params[_kf.P_X1], params[_kf.P_Y0], params[_kf.P_Y1] = region
        params[_kf.P_MAX_BLOCKS] = -1 if self._max_blocks is None else self._max_blocks
        params[_kf.P_SIGNATURE_CAP] = self._signature_cap
        params[_kf.P_ORIENTATION] = self._orientation
        rules = _NO_RULES
        if self._block_rules is not None and frame.shape[0] and frame.shape[1]:
            # With the block rules, the one-call kernels run only without colour-code signatures (_State.one_call).
            rules = self._block_rules._params(frame.shape[1], frame.shape[0], frozenset())
        return _Scratch(frame.shape, region, params, rules, self._min_run, self._min_area)

    def _take_scratch(self, frame: np.ndarray, region: tuple[int, int, int, int]) -> _Scratch:
        """Buffers for ``frame``: the spare ones if free and of its shape, else new ones (give them back after)."""
        try:
            scratch = self._spare.pop()
        except IndexError:
            return self._new_scratch(frame, region)
        return scratch if scratch.frame_shape == frame.shape else self._new_scratch(frame, region)

    def _grow(self, scratch: _Scratch, n: int) -> None:
        """Room in ``scratch`` for the ``n`` blobs a frame holds, and a quarter more for the frames that follow."""
        x0, x1, y0, y1 = scratch.region
        worst = _kb.output_capacity(y1 - y0, x1 - x0, self._min_run, self._min_area)
        scratch.grow(min(worst, n + n // 4))

    def _find(
        self, frame: np.ndarray, region: tuple[int, int, int, int], scratch: _Scratch, state: _State
    ) -> np.ndarray:
        """The blobs of ``region``, in ``scratch.out`` (grown when the frame holds more than it did)."""
        x0, x1, y0, y1 = region
        if x1 <= x0 or y1 <= y0:
            return scratch.out[:0]
        n = self._run_kernel(frame, region, scratch, state)
        if n > len(scratch.out):
            # The kernels count every blob but write only as many as fit: find them again with room for all.
            self._grow(scratch, n)
            n = self._run_kernel(frame, region, scratch, state)
        return scratch.out[:n]

    def _run_kernel(
        self, frame: np.ndarray, region: tuple[int, int, int, int], scratch: _Scratch, state: _State
    ) -> int:
        """How many blobs the region holds; the first ``len(scratch.out)`` of them are written there."""
        x0, x1, y0, y1 = region
        out = scratch.out
        boxes, bgr, min_run, min_area = state.table.boxes, self._channels == "bgr", self._min_run, self._min_area
        if _backend.backend() == "native":  # the C kernel: the same records (threads are a numba feature)
            return _backend.native_find_blobs(
                state.table, state.signatures, frame, min_run, min_area, x0, x1, y0, y1, out
            )
        threads = 1
        if self._threads > 1:  # (one thread, the common case, skips the band arithmetic)
            threads = min(self._threads, y1 - y0, numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
            bands = _kb.band_count(y1 - y0, threads)
            if threads > 1 and _banded_bytes(y1 - y0, x1 - x0, bands, min_run, min_area) > BANDED_BUDGET:
                threads = 1  # the bands' buffers are sized for their worst case: too big, so one pass, the same blobs
        if threads > 1:
            # Threads for this call only: the caller's numba setting is restored.
            before = numba.get_num_threads()
            numba.set_num_threads(threads)
            try:
                return int(
                    _kb.find_blobs_banded(frame, boxes, bgr, min_run, min_area, x0, x1, y0, y1, bands, threads, out)
                )
            finally:
                numba.set_num_threads(before)
        return int(
            _kb.find_blobs(frame, boxes, bgr, min_run, min_area, x0, x1, y0, y1, out, scratch.work, scratch.row_bytes)
        )

    def _select(self, raw: np.ndarray, frame: np.ndarray, state: _State) -> Blocks:
        cc = state.cc_signatures
        if self._block_rules is not None and len(raw):  # before the colour codes, as in the firmware
            raw = self._block_rules.apply(raw, frame.shape[1], frame.shape[0], cc)
        if self._cc_mode == "only" or (self._cc_mode != "disabled" and cc):
            raw = combine_color_codes(raw, cc, self._cc_mode, self._cc_distance)
        # raw is the kernel's (or the colour-code stage's) contiguous record array already.
        return _selected(raw, self._max_blocks, self._signature_cap, self._orientation)

    __call__ = process

    def __repr__(self) -> str:
        return (
            f"Pipeline({self._state.signatures!r}, channels={self._channels!r}, min_run={self._min_run}, "
            f"min_area={self._min_area}, max_blocks={self._max_blocks}, "
            f"max_blocks_per_signature={self._max_per_sig}, color_codes={self._cc_mode!r}, "
            f"color_code_distance={self._cc_distance}, roi={self._roi}, orientation={self._orientation}, "
            f"threads={self._threads}, rules={self._rules!r})"
        )
