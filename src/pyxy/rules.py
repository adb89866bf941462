"""Pixy's block rules on the HS pipeline's blobs: what a real Pixy reports, not just exact components.

A real Pixy does not report its connected components as they are: after
assembly its firmware drops, merges and deletes boxes (Pixy 1 firmware 2.0,
``Blobs::blobify``; Pixy2's common code has the same stage).
``Pipeline(..., rules="pixy")`` (the default) applies that stage to the HS
pipeline's exact blobs; ``rules="exact"`` reports the exact components.

Data flow (one frame)::

    the kernel's exact blobs (RAW_BLOB_DTYPE, area >= min_area, any order)
        --BlockRules.apply(raw, frame width, frame height)-->
          pyxy.firmware._kernels_m4.hs_block_rules:
            order: signature 1..7, then area descending, then raster position of the first pixel
            --block_rules, the firmware mode's own kernel: collect, combine2 until stable, combine-->
            records: a merged blob keeps combine2's box and the sums of its parts
    --> colour codes (pyxy.colorcodes) --> selection (order, caps) --> Blocks

The rules, in Pixy's 320x200 frame:

1. **Collect.** Signature by signature (1 to 7), largest first: blobs at
   most 2 rows tall (``bottom - top <= 1``) and blobs below the minimum area
   (10 px for colour-code signatures, ``min_area`` for the others) are
   skipped; at most ``max_blocks_per_signature`` blobs are *visited*,
   skipped ones included, and collecting stops once ``max_blocks`` blobs
   are collected (so the lower signatures come first, as on Pixy).
2. **Merge** (``combine2``, normal signatures only, repeated until nothing
   merges). A later (smaller) box whose edge lies within 7 px of one side of
   an earlier box (``left0 - right <= 7``: at most 6 empty columns between;
   overlapping boxes count too) and whose top or bottom lies within the
   earlier box's rows (or left or right within its columns, for the top and
   bottom sides) is dropped, and that one side of the earlier box grows to
   reach it. The earlier box's edges are read once per pass, so a chain of
   boxes may need a second pass.
3. **Delete** (``combine``, across signatures): every box that lies wholly
   inside another box is deleted (of two equal boxes, the later one).
4. Then colour codes are formed (pyxy's :mod:`pyxy.colorcodes`) and the
   caps and the order of :class:`~pyxy.Pipeline` apply.

A merged block's area, pixel sums and second moments (so its centroid and
shape figures) are the sums over the blobs merged into it; its box is the one
combine2 left, which may not hold all its parts: each merge sets one side to
the smaller box's edge, judged against the larger box as it was at the start
of the pass, so a later merge in the same pass can even move that side back,
exactly as on Pixy. A deleted box's pixels are not added anywhere.

**Frame size.** Pixy counts in its 320x200 frame; a pyxy frame may be any
size. The distances scale with the frame, per axis, rounded to the
nearest pixel (halves up): the merge distance is ``7 * width / 320`` across
columns and ``7 * height / 200`` across rows, and a blob is kept only if
``bottom - top >= 2 * height / 200``. So a frame predicts what Pixy reports
for the same view, scaled to Pixy's resolution (as ``pyxy.firmware`` resizes
images to its 640x400 sensor whatever their aspect ratio): the 320x200 frame
gets Pixy's own 7, 7 and 2, Pixy2's 316x208 rounds to them too, a 640x400
frame gets 14, 14 and 4. :func:`rule_limits` gives them for a size. The
frame's size counts, not a ``roi``'s.

Where pyxy differs from the camera: the HS pipeline's ``min_area`` is
applied to every blob before the rules, so with ``min_area`` above 10 a
colour-code patch needs ``min_area`` pixels, not Pixy's 10; ``max_blocks`` is
taken as given, where Pixy's 100-blob buffer also keeps it to 100
(``max_blocks=None``: no limit, at a cost that grows with the square of the
blobs collected, as the firmware's pair loops do); and the order of blocks
is the Pipeline's (largest first), not the firmware's per-signature order.

Why the kernel lives in ``pyxy.firmware._kernels_m4``: numba's cache checks
only the file of the function it compiled, so every ``@njit`` callee of a
kernel lives in the kernel's own module; the firmware's blob stage and
:func:`~pyxy.firmware._kernels_m4.hs_block_rules` call the same
``block_rules`` there. It loads with the firmware package on the first
:class:`BlockRules` (about 50-80 ms).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from pyxy._kernels.blobs import RAW_BLOB_DTYPE
from pyxy._validate import check_int, describe
from pyxy.colorcodes import COLOR_CODE_MODES, ColorCodeMode
from pyxy.errors import FrameError, ParameterError, ParameterTypeError

if TYPE_CHECKING:
    from types import ModuleType

__all__ = [
    "MERGE_DISTANCE",
    "MIN_COLOR_CODE_AREA",
    "MIN_SPAN",
    "PIXY_FRAME_SIZE",
    "RULES",
    "BlockRules",
    "RuleLimits",
    "Rules",
    "apply_rules",
    "check_rules",
    "rule_limits",
]

Rules = Literal["pixy", "exact"]
#: The values of ``Pipeline(rules=...)``: Pixy's block rules, or the exact connected components.
RULES: tuple[str, ...] = ("pixy", "exact")
#: The frame Pixy's rules count in (width, height): Pixy 1's 320x200 after binning.
PIXY_FRAME_SIZE = (320, 200)
#: combine2's distance in Pixy's frame (``MAX_MERGE_DIST``, blobs.h).
MERGE_DISTANCE = 7
#: A blob is collected only if ``bottom - top >= MIN_SPAN`` in Pixy's frame (3 rows or more).
MIN_SPAN = 2
#: Colour-code signatures' minimum area in the collect step (``MIN_COLOR_CODE_AREA``, blobs.h).
MIN_COLOR_CODE_AREA = 10
_RAW = RAW_BLOB_DTYPE


def check_rules(rules: Any) -> Rules:
    """Return ``rules`` if it is ``"pixy"`` or ``"exact"``."""
    if not isinstance(rules, str):
        raise ParameterTypeError(f"rules must be 'pixy' or 'exact', got {describe(rules)}")
    if rules not in RULES:
        raise ParameterError(f"rules must be 'pixy' or 'exact', got {rules!r}")
    return "pixy" if rules == "pixy" else "exact"


@dataclass(frozen=True, slots=True)
class RuleLimits:
    """The rules' distances for one frame size, in that frame's pixels.

    Attributes
    ----------
    merge_x:
        combine2 merges across columns when ``left0 - right <= merge_x``.
    merge_y:
        ... across rows when ``top0 - bottom <= merge_y``.
    min_span:
        A blob is collected only if ``bottom - top >= min_span``.
    """

    merge_x: int
    merge_y: int
    min_span: int

    @property
    def min_rows(self) -> int:
        """The fewest rows a collected blob has (``min_span + 1``)."""
        return self.min_span + 1


def _scaled(value: int, size: int, pixy_size: int) -> int:
    # value * size / pixy_size rounded to the nearest integer, halves up, in integers.
    return (2 * value * size + pixy_size) // (2 * pixy_size)


def rule_limits(width: int, height: int) -> RuleLimits:
    """The rules' distances for a ``width`` x ``height`` frame (see the module docstring).

    >>> rule_limits(320, 200)
    RuleLimits(merge_x=7, merge_y=7, min_span=2)
    >>> rule_limits(316, 208) == rule_limits(320, 200)  # Pixy2's frame
    True
    >>> rule_limits(640, 400)
    RuleLimits(merge_x=14, merge_y=14, min_span=4)
    """
    width = check_int(width, "width", minimum=1)
    height = check_int(height, "height", minimum=1)
    pixy_width, pixy_height = PIXY_FRAME_SIZE
    return RuleLimits(
        _scaled(MERGE_DISTANCE, width, pixy_width),
        _scaled(MERGE_DISTANCE, height, pixy_height),
        _scaled(MIN_SPAN, height, pixy_height),
    )


def _kernels() -> ModuleType:
    from pyxy.firmware import _kernels_m4

    return _kernels_m4


class BlockRules:
    """Pixy's block rules prepared for one pipeline's options: :meth:`apply` them to a frame's blobs.

    Parameters
    ----------
    min_area:
        The minimum area of blobs of normal signatures (Pixy's "Min block
        area"; colour-code signatures use 10).
    max_blocks_per_signature:
        Blobs visited per signature, largest first (``None``: all).
    max_blocks:
        Collecting stops once this many blobs are collected, signature by
        signature (``None``: no limit; the pair loops then cost time
        quadratic in the blobs collected).
    color_codes:
        The colour-code mode (:data:`~pyxy.COLOR_CODE_MODES`): in ``"only"``
        mode every signature counts as a colour-code signature, as on Pixy.

    Colour-code signatures (given to :meth:`apply`) are not merged and use
    the colour-code minimum area, in every mode (as on Pixy, also when
    colour codes are disabled).
    """

    __slots__ = ("_cache", "_kernel", "color_codes", "max_blocks", "max_blocks_per_signature", "min_area")

    def __init__(
        self,
        *,
        min_area: int = 20,
        max_blocks_per_signature: int | None = None,
        max_blocks: int | None = None,
        color_codes: ColorCodeMode = "enabled",
    ) -> None:
        self.min_area: int = check_int(min_area, "min_area", minimum=0)
        self.max_blocks: int | None = check_int(max_blocks, "max_blocks", minimum=0, allow_none=True)
        self.max_blocks_per_signature: int | None = check_int(
            max_blocks_per_signature, "max_blocks_per_signature", minimum=0, allow_none=True
        )
        if not isinstance(color_codes, str) or color_codes not in COLOR_CODE_MODES:
            raise ParameterError(
                f"color_codes must be one of {', '.join(map(repr, COLOR_CODE_MODES))}, got {color_codes!r}"
            )
        self.color_codes: ColorCodeMode = color_codes
        self._kernel = _kernels()
        # The kernel's parameter words per (width, height, colour-code signatures).
        self._cache: dict[tuple[int, int, frozenset[int]], np.ndarray] = {}

    def _params(self, width: Any, height: Any, cc_signatures: Any) -> np.ndarray:
        cc = frozenset(cc_signatures)
        width = check_int(width, "width", minimum=1)
        height = check_int(height, "height", minimum=1)
        params = self._cache.get((width, height, cc))
        if params is None:
            limits = rule_limits(width, height)
            k = self._kernel
            params = np.zeros(k.CFG_SIZE, np.int64)
            params[k.CFG_MAX_BLOBS] = -1 if self.max_blocks is None else self.max_blocks
            params[k.CFG_MAX_PER_MODEL] = -1 if self.max_blocks_per_signature is None else self.max_blocks_per_signature
            params[k.CFG_MIN_AREA] = self.min_area
            params[k.CFG_MERGE_X] = limits.merge_x
            params[k.CFG_MERGE_Y] = limits.merge_y
            params[k.CFG_MIN_SPAN] = limits.min_span
            every = self.color_codes == "only"
            for s in range(1, 8):
                params[k.CFG_CC + s] = every or s in cc
            params.setflags(write=False)
            if len(self._cache) > 64:  # frames of many sizes: keep it small
                self._cache.clear()
            self._cache[(width, height, cc)] = params
        return params

    def apply(
        self,
        raw: Any,
        width: int,
        height: int,
        cc_signatures: frozenset[int] | set[int] | tuple[int, ...] = frozenset(),
    ) -> np.ndarray:
        """The blobs Pixy's rules keep, from a frame's exact blobs.

        Parameters
        ----------
        raw:
            :data:`~pyxy.RAW_BLOB_DTYPE` records of plain blobs (signatures
            1..7), any order: ``Pipeline.find_blobs``'s output.
        width, height:
            The frame's size, which scales the rules' distances (:func:`rule_limits`).
        cc_signatures:
            The colour-code signatures (``Signature.color_code``).

        Returns
        -------
        numpy.ndarray
            ``RAW_BLOB_DTYPE`` records in the firmware's order (signature 1..7,
            largest first within each), merged blobs with the sums of their parts.

        Raises
        ------
        FrameError
            ``raw`` is not a 1-D ``RAW_BLOB_DTYPE`` array, or holds a
            signature outside 1..7 (colour-code blocks come after the rules)
            or a box with left > right or top > bottom.
        """
        if not isinstance(raw, np.ndarray) or raw.ndim != 1 or (raw.dtype is not _RAW and raw.dtype != _RAW):
            raise FrameError(f"raw must be a 1-D array of pyxy.RAW_BLOB_DTYPE, got {describe(raw)}")
        if not raw.flags.c_contiguous:
            raw = np.ascontiguousarray(raw)
        params = None
        if type(width) is int and type(height) is int and type(cc_signatures) is frozenset:  # the fast path
            params = self._cache.get((width, height, cc_signatures))
        if params is None:
            params = self._params(width, height, cc_signatures)
        out, status = self._kernel.hs_block_rules(raw, params)
        if status == -1:
            raise FrameError("raw must hold plain blobs (signatures 1..7); colour codes are formed after the rules")
        if status == -2:
            raise FrameError("raw has a box with left > right or top > bottom")
        return out  # type: ignore[no-any-return]

    def __repr__(self) -> str:
        return (
            f"BlockRules(min_area={self.min_area}, max_blocks_per_signature={self.max_blocks_per_signature}, "
            f"max_blocks={self.max_blocks}, color_codes={self.color_codes!r})"
        )


def apply_rules(
    raw: Any,
    frame_size: tuple[int, int],
    *,
    cc_signatures: frozenset[int] | set[int] | tuple[int, ...] = frozenset(),
    min_area: int = 20,
    max_blocks_per_signature: int | None = None,
    max_blocks: int | None = None,
    color_codes: ColorCodeMode = "enabled",
) -> np.ndarray:
    """Pixy's block rules on blob records: ``BlockRules(...).apply(raw, *frame_size, cc_signatures)``.

    ``frame_size`` is ``(width, height)``. See :class:`BlockRules` and the module docstring.

    >>> import numpy as np, pyxy
    >>> raw = np.zeros(2, pyxy.RAW_BLOB_DTYPE)
    >>> raw["signature"] = 1; raw["area"] = 40, 30; raw["first"] = 0, 1
    >>> raw["left"], raw["right"] = (10, 26), (19, 35); raw["top"], raw["bottom"] = 5, 9  # 26 - 19 = 7: merged
    >>> [(int(r["left"]), int(r["right"]), int(r["area"])) for r in apply_rules(raw, (320, 200))]
    [(10, 35, 70)]
    """
    if isinstance(frame_size, (str, bytes)) or not hasattr(frame_size, "__len__") or len(frame_size) != 2:
        raise ParameterError(f"frame_size must be (width, height), got {describe(frame_size)}")
    rules = BlockRules(
        min_area=min_area,
        max_blocks_per_signature=max_blocks_per_signature,
        max_blocks=max_blocks,
        color_codes=color_codes,
    )
    width, height = frame_size
    return rules.apply(raw, width, height, frozenset(cc_signatures))
