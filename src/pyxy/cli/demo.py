"""The ``pyxy demo`` verb: blocks and frame time on one image (the bundled astronaut photograph by default).

Data flow::

    --image PATH | bundled astronaut.png --read_image--> RGB frame
    --signatures FILE | bundled astronaut.json --read_signature_file--> SignatureFile
    --make_processor--> FrameProcessor --timed over --frames N after warm-up--> median frame time
        --> stdout: the blocks table and the time against Pixy's 20 ms frame budget (or --json records)
        --> --out PATH: the image with the blocks drawn (draw_blocks, atomic write)
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from pyxy.cli.console import Console, format_time_us
from pyxy.cli.core import verb
from pyxy.cli.images import read_image, write_image
from pyxy.cli.options import (
    add_color_code_options,
    add_image_option,
    add_out_option,
    add_pipeline_options,
    add_signatures_option,
    positive_int,
)
from pyxy.cli.outputs import check_out_path
from pyxy.cli.processors import (
    PIXY_FRAME_BUDGET_US,
    PIXY_RESOLUTION,
    FrameProcessor,
    block_record,
    firmware_note,
    make_processor,
    scale_blocks,
)
from pyxy.cli.signature_files import read_signature_file
from pyxy.draw import draw_blocks

__all__ = ["demo"]


def _demo_arguments(parser: argparse.ArgumentParser) -> None:
    add_image_option(parser, "the bundled astronaut photograph, 512x512")
    add_signatures_option(parser, "the bundled astronaut.json: suit, flag red, canton")
    add_out_option(
        parser, "also write the image with the blocks drawn on it (.png, or another extension OpenCV writes)"
    )
    parser.add_argument(
        "--frames", type=positive_int, default=50, metavar="N",
        help="frames timed after warm-up; their median is reported (default 50)",
    )  # fmt: skip
    add_pipeline_options(parser, max_blocks=20)
    add_color_code_options(parser)


def _time_frames(processor: FrameProcessor, frame: np.ndarray, frames: int, console: Console) -> tuple[float, float]:
    """(first call in µs, median of ``frames`` timed calls after warm-up in µs)."""
    t0 = time.perf_counter_ns()
    processor.first(frame, console)
    first = (time.perf_counter_ns() - t0) / 1000
    for _ in range(min(5, frames)):
        processor.process(frame)
    times = []
    for _ in range(frames):
        t0 = time.perf_counter_ns()
        processor.process(frame)
        times.append(time.perf_counter_ns() - t0)
    return first, statistics.median(times) / 1000


@verb(
    "demo",
    description=(
        "Run pyxy's Pixy pipeline on the bundled astronaut photograph (NASA, public domain) with a bundled "
        "signature set, print the blocks found (largest first) and the time per frame, compared with Pixy's "
        "20 ms frame budget. --image and --signatures run it on your own image and signatures."
    ),
    examples=(
        "pyxy demo",
        "pyxy demo --out boxes.png",
        "pyxy demo --json | head -3",
        "pyxy demo --image desk.jpg --signatures mine.json --max-blocks all",
    ),
    arguments=_demo_arguments,
)
def demo(args: argparse.Namespace, console: Console) -> int:
    """The ``demo`` verb: blocks and frame time on one image."""
    from pyxy import sample

    if args.out is not None:
        check_out_path(args.out)
    sigs = read_signature_file(args.signatures, console=console)
    if args.image is None:
        frame, image_name = sample.astronaut(), "astronaut.png (bundled)"
    else:
        frame, image_name = read_image(args.image), args.image
    rows, cols = frame.shape[:2]
    console.detail(f"image {image_name}: {cols}x{rows} px; signatures {sigs.name}")
    if sigs.format == "prm":
        firmware_note(console, sigs)

    processor = make_processor(sigs, args, max_blocks=args.max_blocks)
    first_us, median_us = _time_frames(processor, frame, args.frames, console)
    console.detail(f"first frame {format_time_us(first_us)} (includes loading or compiling numba kernels)")
    every = make_processor(sigs, args, max_blocks=None).process(frame)
    shown = every if args.max_blocks is None else every[: args.max_blocks]
    share = median_us / PIXY_FRAME_BUDGET_US

    if args.out is not None:
        drawn = shown if processor.frame_size is None else scale_blocks(shown, processor.frame_size, (cols, rows))
        write_image(args.out, draw_blocks(frame, drawn, sigs))
        console.info(f"wrote {args.out} ({cols}x{rows} px, {len(shown)} blocks drawn)")

    enabled = [(slot, sigs.label(slot)) for slot in sigs.slots()]
    if console.json:
        for rank, b in enumerate(shown, 1):
            console.record(block_record(rank, b, sigs))
        console.record({
            "type": "summary",
            "verb": "demo",
            "image": image_name,
            "width": cols,
            "height": rows,
            "signatures": {str(slot): label for slot, label in enabled},
            "signatures_format": sigs.format,
            "engine": processor.engine,
            "block_frame": list(processor.frame_size or (cols, rows)),
            "min_run": args.min_run,
            "min_area": args.min_area,
            "rules": args.rules,
            "color_codes": args.color_codes,
            "blocks_found": len(every),
            "blocks_reported": len(shown),
            "frames_timed": args.frames,
            "frame_us_median": round(median_us, 1),
            "first_frame_us": round(first_us, 1),
            "pixy_budget_us": PIXY_FRAME_BUDGET_US,
            "budget_share": round(share, 5),
            "out": args.out,
        })  # fmt: skip
        return 0

    names = ", ".join(f"{slot} {label}" for slot, label in enabled)
    console.result(f"{image_name}: {cols}x{rows} px; signatures {names}")
    console.result()
    console.result(shown.table(sigs))
    console.result()
    more = "" if len(shown) == len(every) else "; --max-blocks all lists every one"
    if processor.engine == "firmware":
        how = "Pixy's firmware pipeline, in its 320x200 frame, in the order Pixy sends them"
    else:
        kind = "Pixy's block rules" if args.rules == "pixy" else "exact blobs"
        how = f"area >= {args.min_area} px, {kind}, largest first"
    console.result(f"{len(shown)} of {len(every)} blocks shown ({how}{more})")
    pixy_w, pixy_h = PIXY_RESOLUTION
    console.result(
        f"frame time: {format_time_us(median_us)} median of {args.frames} frames at {cols}x{rows} px = "
        f"{share:.1%} of Pixy's 20 ms frame budget (Pixy: {pixy_w}x{pixy_h} px at 50 Hz)"
    )
    return 0
