"""One numba call per frame: the blobs of a region, then its blocks.

Data flow::

    frame, colour boxes, params (int64[N_PARAMS]: channel order, min_run,
    min_area, region, caps, orientation), blob words (an int64 view of a
    RAW_BLOB_DTYPE buffer), work, row bytes
        --frame_blobs (blobs.find_blobs)--> blob records in the words; their count -> params[P_COUNT]
        [frame_rules.frame_blocks_by_rules: --Pixy's block rules--> the blobs Pixy keeps]
        --frame_selection (select.select_blocks)--> BLOCK_DTYPE[k], allocated here, read-only, returned
    (more blobs than the words hold: nothing is selected and an empty array
    comes back; the caller grows the buffer and calls again)

Why one call: ``Pipeline.process`` used to make two numba calls a frame
(find, then select; three with the block rules). After the caches are
evicted, as in a program that does other work between frames, each numba
call costs tens of microseconds that come back from memory: the argument
typing, the unboxing, the array handed back, Python's frames around it.
One call, with the numbers packed in one int64 array and the blob buffer
passed as plain int64 words (a record-array argument takes the
dispatcher's slower typing path), pays that once. The kernel and the
selection are the functions ``Pipeline.find_blobs`` and
:func:`pyxy.pipeline.select_blocks` use, so the blocks are the same.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import types
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic, overload

from pyxy import blocks as _blocks
from pyxy._kernels import blobs, select
from pyxy._kernels._cache import njit_across
from pyxy._kernels.blobs import RAW_BLOB_DTYPE
from pyxy.blocks import BLOCK_DTYPE

# Slots of the params array (int64): the numbers of one pipeline and region.
P_BGR = 0  # 1: frames are BGR
P_MIN_RUN = 1
P_MIN_AREA = 2
P_X0, P_X1, P_Y0, P_Y1 = 3, 4, 5, 6  # the region
P_MAX_BLOCKS = 7  # -1: no cap
P_SIGNATURE_CAP = 8  # -1: no cap
P_ORIENTATION = 9  # 1: plain blocks get their major axis angle
P_COUNT = 10  # written: the blobs the region holds
N_PARAMS = 11

#: int64 words per blob record.
BLOB_WORDS = RAW_BLOB_DTYPE.itemsize // 8


def read_only(array: np.ndarray) -> np.ndarray:
    """``array``, no longer writeable.

    Compiled, the array is typed read-only, so numba hands it to Python
    with numpy's WRITEABLE flag already clear: setting the flag from
    Python afterwards costs tens of microseconds a frame once the caches
    are evicted (about 1.5 µs warm; ``benchmarks/bench_call_overhead.py``).
    """
    array.flags.writeable = False
    return array


@intrinsic
def _read_only(typingctx: Any, array: Any) -> Any:  # pragma: no cover - compiled
    if not isinstance(array, types.Array):
        return None
    signature = array.copy(readonly=True)(array)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return impl_ret_borrowed(context, builder, sig.return_type, args[0])  # type: ignore[no-untyped-call]

    return signature, codegen


@overload(read_only, inline="always")
def _read_only_impl(array: Any) -> Any:  # pragma: no cover - compiled
    def impl(array: Any) -> Any:
        return _read_only(array)  # type: ignore[call-arg]

    return impl


@njit_across(blobs, inline="always")
def frame_blobs(frame, boxes, params, out, work, row_bytes):
    """How many blobs the region ``params`` names holds (also written to ``params[P_COUNT]``); into ``out``.

    As :func:`~pyxy._kernels.blobs.find_blobs`: when they are more than
    ``out`` holds, only the first ``len(out)`` are written.
    """
    x0, x1, y0, y1 = params[P_X0], params[P_X1], params[P_Y0], params[P_Y1]
    n = 0
    if x1 > x0 and y1 > y0:
        n = blobs.find_blobs(
            frame, boxes, params[P_BGR] != 0, params[P_MIN_RUN], params[P_MIN_AREA], x0, x1, y0, y1, out, work,
            row_bytes,
        )  # fmt: skip
    params[P_COUNT] = n
    return n


@njit_across(select, _blocks, inline="always")
def frame_selection(raw, n, params):
    """The blocks of ``raw[:n]`` under the caps in ``params``, largest first: a new read-only ``BLOCK_DTYPE`` array."""
    blocks = select.selected_blocks(
        raw, n, params[P_MAX_BLOCKS], params[P_SIGNATURE_CAP], params[P_ORIENTATION] != 0, np.empty(0, BLOCK_DTYPE)
    )
    return read_only(blocks)


@njit_across(blobs, select, _blocks)
def frame_blocks(frame, boxes, params, blob_words, work, row_bytes, rule_params):
    """The blocks of the region ``params`` names, largest first (``BLOCK_DTYPE[k]``, read-only).

    ``blob_words`` is an int64 view of a ``RAW_BLOB_DTYPE`` buffer; ``work``
    and ``row_bytes`` as for :func:`~pyxy._kernels.blobs.find_blobs`. The
    count of blobs goes to ``params[P_COUNT]``: when it is more than the
    buffer holds, the result is empty and the caller calls again with a
    buffer that large. ``rule_params`` is unused: it is there so that this
    kernel and :func:`~pyxy._kernels.frame_rules.frame_blocks_by_rules`
    take the same arguments.
    """
    out = blob_words.view(RAW_BLOB_DTYPE)
    n = frame_blobs(frame, boxes, params, out, work, row_bytes)
    return frame_selection(out, 0 if n > len(out) else n, params)
