"""One numba call per frame with Pixy's block rules: the blobs, the rules, the blocks.

Data flow::

    as frame.frame_blocks, and between the blobs and the selection
        --firmware._kernels_m4.hs_block_rules (rule_params: BlockRules' CFG words
          for the frame's size, no colour-code signatures)--> the blobs Pixy keeps

``Pipeline(rules="pixy")`` (the default) takes it for frames with no colour
codes, on one thread and the numba backend; the steps are the functions of
``Pipeline.find_blobs``, :meth:`pyxy.BlockRules.apply` and
:func:`pyxy.pipeline.select_blocks`, so the blocks are theirs. It is a
module of its own, loaded with the block rules (and the firmware kernels
they live in) on the first ``Pipeline`` that uses them, so that
``rules="exact"`` compiles and loads neither.
"""

from __future__ import annotations

from pyxy import blocks as _blocks
from pyxy._kernels import blobs, select
from pyxy._kernels import frame as _kf
from pyxy._kernels._cache import njit_across
from pyxy._kernels.blobs import RAW_BLOB_DTYPE
from pyxy.firmware import _kernels_m4 as m4

__all__ = ["frame_blocks_by_rules"]


@njit_across(_kf, blobs, select, _blocks, m4)
def frame_blocks_by_rules(frame, boxes, params, blob_words, work, row_bytes, rule_params):
    """:func:`~pyxy._kernels.frame.frame_blocks` with Pixy's block rules between the blobs and the selection."""
    out = blob_words.view(RAW_BLOB_DTYPE)
    n = _kf.frame_blobs(frame, boxes, params, out, work, row_bytes)
    # More blobs than out holds: no blocks (the caller calls again). One call of each kernel, with one
    # argument type: a second call site with another array type would compile the selection twice.
    kept, _ = m4.hs_block_rules(out[: n if n <= len(out) else 0], rule_params)  # status 0: the kernel's own records
    return _kf.frame_selection(kept, len(kept), params)
