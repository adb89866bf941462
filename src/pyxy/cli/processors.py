"""Frames to blocks in both signature formats, and how blocks are shown to people and in JSON.

Data flow::

    SignatureFile + args (--min-run, --min-area, --rules, --color-codes, ...)
        --make_processor--> FrameProcessor: pyxy.Pipeline (JSON) | pyxy.firmware.Pipeline (.prm, Pixy's 320x200 frame)
    frame --FrameProcessor.process--> Blocks --scale_blocks--> the image's frame, for drawing
    Block --block_record--> {"type": "block", ...} (--json); signature_text --> "83 (0o123)"
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from pyxy.cli.console import Console
from pyxy.cli.signature_files import SignatureFile
from pyxy.draw import is_color_code

if TYPE_CHECKING:
    from pyxy.blocks import Block, Blocks
    from pyxy.signatures import SignatureSet

__all__ = [
    "PIXY_FRAME_BUDGET_US",
    "PIXY_RESOLUTION",
    "FrameProcessor",
    "block_record",
    "firmware_note",
    "make_processor",
    "scale_blocks",
    "signature_text",
]

#: Pixy processes 320x200 frames at 50 Hz: 20 ms per frame.
PIXY_FRAME_BUDGET_US = 20_000.0
#: Pixy's frame size (width, height) in pixels.
PIXY_RESOLUTION = (320, 200)


#: Pixy's "Color code mode" values for ``--color-codes`` (pyxy.colorcodes.COLOR_CODE_MODES, in that order).
_FIRMWARE_CC_MODES = {"disabled": 0, "enabled": 1, "only": 2, "mixed": 3}


def signature_text(signature: int) -> str:
    """A block's signature for people: ``"3"``, or a colour code as ``decode`` shows it, ``"83 (0o123)"``."""
    return f"{signature} ({signature:#o})" if is_color_code(signature) else str(signature)


@dataclass
class FrameProcessor:
    """One frame in, its blocks out: pyxy's pipeline for JSON signatures, Pixy's firmware pipeline for a ``.prm``.

    Attributes
    ----------
    process:
        ``process(frame) -> Blocks``, the frame in the source's channel order.
    engine:
        ``"hs"`` (:class:`pyxy.Pipeline`) or ``"firmware"`` (:class:`pyxy.firmware.Pipeline`).
    frame_size:
        ``(width, height)`` the blocks' coordinates refer to when they are
        not the image's (Pixy's 320x200 for the firmware pipeline), else None.
    description:
        What runs, for the verbs' messages.
    """

    process: Callable[[np.ndarray], Blocks]
    engine: Literal["hs", "firmware"]
    frame_size: tuple[int, int] | None
    description: str

    def first(self, frame: np.ndarray, console: Console) -> Blocks:
        """Process the first frame; on a terminal, say that Pixy's firmware kernels may be compiling meanwhile."""
        if self.engine == "firmware":
            console.status("loading Pixy's firmware kernels (compiled on first use: about 10 s, then cached) ...")
        try:
            return self.process(frame)
        finally:
            console.end_status()


def make_processor(
    signatures: SignatureFile,
    args: argparse.Namespace,
    *,
    channels: Literal["rgb", "bgr"] = "rgb",
    max_blocks: int | None = None,
) -> FrameProcessor:
    """The :class:`FrameProcessor` for ``signatures`` and the pipeline and colour-code options in ``args``.

    JSON signatures run :class:`pyxy.Pipeline` with ``--min-run``,
    ``--min-area``, ``--rules``, ``--color-codes`` and
    ``--color-code-distance``; a ``.prm`` runs Pixy's firmware pipeline with
    the file's parameters (``--color-codes``, when given, replaces its
    "Color code mode"), and its blocks are in Pixy's 320x200 frame.
    """
    color_codes = getattr(args, "color_codes", None)
    if signatures.hs is not None:
        from pyxy.pipeline import Pipeline

        pipeline = Pipeline(
            signatures.hs,
            channels=channels,
            min_run=args.min_run,
            min_area=args.min_area,
            max_blocks=max_blocks,
            rules=args.rules,
            color_codes=color_codes or "enabled",
            color_code_distance=getattr(args, "color_code_distance", 8),
        )
        kind = "Pixy's block rules" if args.rules == "pixy" else "exact blobs"
        return FrameProcessor(pipeline.process, "hs", None, f"pyxy's pipeline ({kind})")
    import dataclasses

    from pyxy.firmware import FIRMWARE_VERSION
    from pyxy.firmware.pipeline import Pipeline as FirmwarePipeline
    from pyxy.firmware.signature import ColorCodeMode

    assert signatures.prm is not None
    params = signatures.prm.params
    if color_codes is not None:
        params = dataclasses.replace(params, color_code_mode=ColorCodeMode(_FIRMWARE_CC_MODES[color_codes]))
    firmware = FirmwarePipeline(signatures.prm.signatures, params)

    def process(frame: np.ndarray) -> Blocks:
        blocks = firmware.process(frame, channels).to_blocks()
        return blocks if max_blocks is None else blocks[:max_blocks]

    return FrameProcessor(
        process, "firmware", PIXY_RESOLUTION, f"Pixy's firmware pipeline (firmware {FIRMWARE_VERSION})"
    )


def firmware_note(console: Console, signatures: SignatureFile) -> None:
    """Say on stderr that a ``.prm`` runs Pixy's firmware pipeline, and what that changes."""
    pixy_w, pixy_h = PIXY_RESOLUTION
    console.info(
        f"{signatures.name} is a PixyMon .prm (firmware (u, v) signatures): running Pixy's "
        f"firmware pipeline with the file's parameters; blocks are in Pixy's {pixy_w}x{pixy_h} frame "
        "(--min-run, --min-area and --rules apply to JSON signatures only; 'pyxy convert' makes one)"
    )


def scale_blocks(blocks: Blocks, frame_size: tuple[int, int], size: tuple[int, int]) -> Blocks:
    """``blocks`` in a ``frame_size`` (width, height) frame moved into a ``size`` one, for drawing."""
    from pyxy.blocks import Blocks as BlocksType

    sx, sy = size[0] / frame_size[0], size[1] / frame_size[1]
    array = blocks.array.copy()
    left = array["x"] - array["width"] // 2
    top = array["y"] - array["height"] // 2
    new_left = np.floor(left * sx).astype(np.int64)
    new_top = np.floor(top * sy).astype(np.int64)
    width = np.maximum(1, np.round(array["width"] * sx)).astype(np.int64)
    height = np.maximum(1, np.round(array["height"] * sy)).astype(np.int64)
    array["width"], array["height"] = width, height
    array["x"], array["y"] = new_left + width // 2, new_top + height // 2
    return BlocksType(array)


def block_record(rank: int, b: Block, sigs: SignatureSet | SignatureFile) -> dict[str, Any]:
    code = is_color_code(b.signature)
    return {
        "type": "block",
        "rank": rank,
        "signature": b.signature,
        "code": f"{b.signature:#o}" if code else None,  # a colour code's octal digits, its members' signatures
        "label": sigs.label(b.signature) if not code and b.signature in sigs else "",
        "x": b.x,
        "y": b.y,
        "width": b.width,
        "height": b.height,
        "angle": b.angle,
        "left": b.left,
        "top": b.top,
        "area": b.area,
        "cx": None if b.cx is None else round(b.cx, 2),
        "cy": None if b.cy is None else round(b.cy, 2),
    }
