"""The ``pyxy track`` verb: run the Pixy pipeline on an image, a video file or a camera.

Data flow::

    --out PATH --check_out_file--> refused before anything is opened (a folder, a
        missing or unwritable folder, a device or pipe)
    INPUT --open_source--> frames
        image path  --read_image-------------> one RGB frame
        video path  --cv2.VideoCapture-------> BGR frames (count and fps from the file)
        camera "0"  --cv2.VideoCapture(0)----> BGR frames until --frames or Ctrl-C
    --signatures FILE --read_signature_file (the content decides the format)-->
        pyxy JSON    --> Pipeline(channels = the frames' order, --rules: pixy (default)
                         Pixy's block rules after the exact blobs, or exact;
                         --color-codes MODE, --color-code-distance PX)
        PixyMon .prm --> pyxy.firmware.Pipeline with the file's parameters (--color-codes
                         replaces its "Color code mode"): what the camera would report,
                         blocks in Pixy's 320x200 frame; a note on stderr says so
        (make_processor; a warning names a slot a lower one shadows)
    per frame: the processor (timed) --> Blocks
        (--tracking: then Tracker.update, timed with the tracker: every block
         gets Pixy2's tracking index and age)
        --> stdout: a table (one row per block, with its frame for videos; colour
                    codes as "83 (0o123)" with their angle, as decode shows them)
                    or --json: a "frame" record, then one "block" record per block
                    (with angle and the code in octal; --tracking: with index and age)
        --> --out: the frame with boxes drawn (draw_blocks; Pixy-frame blocks scaled
                   onto the image); --tracking adds each object's trail (its last
                   _TRAIL_FRAMES centres) and index
                   image: write_image (atomic)
                   video: cv2.VideoWriter into a pyxy._atomic.AtomicTemporary in the
                          same folder, renamed onto --out at the end
        --> stderr: a progress line when stderr is a terminal (video files and cameras)
    end --> summary on stderr (frames, blocks per frame, time per frame against
            Pixy's 20 ms budget), and a "summary" record with --json

A camera runs until ``--frames`` frames are done or Ctrl-C, which ends it
normally (exit 0; the output video is kept). Ctrl-C on a video file stops it
too: what was processed is summarised and written, and the exit code is 130.
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import sys
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from pyxy._atomic import AtomicTemporary
from pyxy.cli.console import Console, UsageError, format_time_us
from pyxy.cli.core import verb
from pyxy.cli.options import add_color_code_options, add_pipeline_options
from pyxy.cli.outputs import check_out_file, check_out_path
from pyxy.cli.processors import (
    PIXY_FRAME_BUDGET_US,
    block_record,
    firmware_note,
    make_processor,
    scale_blocks,
    signature_text,
)
from pyxy.cli.signature_files import SignatureFile, read_signature_file
from pyxy.cli.sources import open_source, quiet_opencv
from pyxy.draw import block_colour, draw_blocks, is_color_code

if TYPE_CHECKING:
    from pyxy.blocks import Blocks
    from pyxy.signatures import SignatureSet

__all__ = ["VIDEO_CODECS", "track_verb"]

#: Video containers --out can write, with the codec used (FourCC).
VIDEO_CODECS = {".avi": "MJPG", ".mp4": "mp4v", ".m4v": "mp4v", ".mov": "mp4v", ".mkv": "MJPG"}
_PROGRESS_EVERY_S = 0.2
#: Centres kept per tracked object for the trails --tracking draws.
_TRAIL_FRAMES = 30


def _track_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "input", metavar="INPUT",
        help="an image (PNG, JPEG, ...), a video file (AVI, MP4, ...), a camera index such as 0, or 'pixy': "
        "a Pixy on USB, its raw frames demosaiced ('pixy:PORT': a Chirp stream such as 'pyxy emulate "
        "--protocol chirp --pty' prints)",
    )  # fmt: skip
    parser.add_argument(
        "--mode", choices=("blocks", "line"), default="blocks",
        help="blocks (default): colour signatures; line: Pixy2's line program (pyxy.line.pixy2): vectors, "
        "intersections and barcodes, drawn as PixyMon's line view (no --signatures)",
    )  # fmt: skip
    parser.add_argument(
        "--signatures", metavar="FILE", default=None,
        help="signature set file, told apart by content: pyxy JSON (from 'pyxy teach'), or a PixyMon .prm "
        "(from PixyMon or 'pyxy teach --firmware'), which runs Pixy's firmware pipeline on each frame",
    )  # fmt: skip
    parser.add_argument(
        "--out", metavar="PATH", default=None,
        help="also write the input with the blocks drawn: an image for an image, a video for a video or camera "
        f"({', '.join(VIDEO_CODECS)})",
    )  # fmt: skip
    parser.add_argument(
        "--frames", type=_frames, default=None, metavar="N",
        help="stop after N frames (default: the whole video; a camera runs until Ctrl-C)",
    )  # fmt: skip
    parser.add_argument(
        "--tracking", action="store_true",
        help="track blocks from frame to frame (pyxy.Tracker, as Pixy2): show each block's tracking index and "
        "age (frames seen, up to 255), and draw trails in the --out video",
    )  # fmt: skip
    add_pipeline_options(parser, max_blocks=100)
    add_color_code_options(parser)


def _frames(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


# --------------------------------------------------------------------------- output video


class _VideoOut:
    """A cv2.VideoWriter into a temporary file beside ``path``, renamed onto it by :meth:`commit`.

    The temporary is a :class:`pyxy._atomic.AtomicTemporary`: created with the
    permissions a new file gets (or those of the file it replaces) without
    touching the process umask, and locked until it is renamed.
    """

    def __init__(self, path: str, fps: float, size: tuple[int, int]) -> None:
        import cv2

        ext = os.path.splitext(path)[1].lower()
        try:
            self._temporary = AtomicTemporary(path, suffix=os.path.splitext(path)[1])
        except OSError as exc:
            folder = os.path.dirname(os.path.abspath(path))
            raise UsageError(
                "--out", f"cannot write in {folder!r}: {exc.strerror or exc}", "check the folder's permissions"
            ) from None
        self.tmp = self._temporary.path
        self.path = path
        fourcc = cv2.VideoWriter.fourcc(*VIDEO_CODECS[ext])
        with quiet_opencv():
            self.writer = cv2.VideoWriter(self.tmp, fourcc, fps, size)
        if not self.writer.isOpened():
            self.discard()
            raise UsageError("--out", f"OpenCV cannot write {ext!r} video here", "use .avi (Motion JPEG)")
        self.frames = 0

    def write(self, bgr: np.ndarray) -> None:
        self.writer.write(bgr)
        self.frames += 1

    def commit(self) -> None:
        self.writer.release()
        self._temporary.commit()

    def discard(self) -> None:
        self.writer.release()
        self._temporary.discard()


def _check_out(path: str, kind: str) -> None:
    """What --out must be for this kind of input (the folder was checked before the input was opened)."""
    ext = os.path.splitext(path)[1].lower()
    if kind == "image":
        check_out_path(path)
        return
    if ext not in VIDEO_CODECS:
        raise UsageError(
            "--out", f"a {kind} needs a video file to write, got {path!r}", f"use one of {', '.join(VIDEO_CODECS)}"
        )


# --------------------------------------------------------------------------- progress and output


@dataclass
class _Progress:
    enabled: bool
    total: int | None
    started: float = field(default_factory=time.perf_counter)
    shown_at: float = 0.0
    width: int = 0

    def update(self, done: int, final: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not final and now - self.shown_at < _PROGRESS_EVERY_S:
            return
        self.shown_at = now
        elapsed = max(now - self.started, 1e-9)
        rate = done / elapsed
        if self.total:
            left = (self.total - done) / rate if rate > 0 else 0.0
            text = f"frame {done}/{self.total} ({done / self.total:.0%}), {rate:.1f} fps, {left:.0f} s left"
        else:
            text = f"frame {done}, {rate:.1f} fps (Ctrl-C to stop)"
        sys.stderr.write("\r" + text.ljust(self.width))
        self.width = len(text)
        sys.stderr.flush()

    def clear(self) -> None:
        if self.enabled and self.width:
            sys.stderr.write("\r" + " " * self.width + "\r")
            sys.stderr.flush()


def _row_header(tracking: bool = False) -> str:
    head = (
        f"{'frame':>6} {'#':>3} {'sig':>10} {'label':<10} {'x':>5} {'y':>5} {'width':>6} {'height':>6} "
        f"{'angle':>5} {'area':>8}"
    )
    return head + (f" {'index':>5} {'age':>4}" if tracking else "")


def _rows(index: int, blocks: Blocks, sigs: SignatureSet | SignatureFile, tracking: bool = False) -> list[str]:
    """Table rows: a colour code's signature in octal too (``83 (0o123)``, as ``decode`` shows it), and its angle."""
    lines = []
    for rank, b in enumerate(blocks, 1):
        label = sigs.label(b.signature) if not is_color_code(b.signature) and b.signature in sigs else ""
        area = "" if b.area is None else str(b.area)
        line = (
            f"{index:>6} {rank:>3} {signature_text(b.signature):>10} {label:<10} {b.x:>5} {b.y:>5} {b.width:>6} "
            f"{b.height:>6} {b.angle:>5} {area:>8}"
        )
        if tracking:
            line += f" {'' if b.index is None else b.index:>5} {'' if b.age is None else b.age:>4}"
        lines.append(line)
    return lines


def _draw_tracking(
    rgb: np.ndarray,
    blocks: Blocks,
    sigs: SignatureSet | SignatureFile,
    trails: dict[int, list[tuple[int, int]]],
    remembered: set[int],
) -> np.ndarray:
    """``draw_blocks`` plus, for each tracked block, its trail and ``#index`` under its box.

    ``trails`` maps an index to its last _TRAIL_FRAMES centres; it is updated
    here, and indices the tracker no longer remembers are dropped from it (a
    trail survives a merge or a few missed frames).
    """
    import cv2

    for gone in set(trails) - remembered:
        del trails[gone]
    for b in blocks:
        if b.index is not None:
            trails.setdefault(b.index, []).append((b.x, b.y))
            del trails[b.index][:-_TRAIL_FRAMES]
    out = np.ascontiguousarray(rgb.copy())
    scale = max(1, round(min(out.shape[:2]) / 400))
    font, font_scale = cv2.FONT_HERSHEY_SIMPLEX, 0.4 * scale
    tracked = [b for b in blocks if b.index is not None]
    colours = [block_colour(sigs, b.signature) for b in tracked]
    for b, colour in zip(tracked, colours, strict=True):  # trails first, under the boxes and labels
        points = np.array(trails[b.index], np.int32).reshape(-1, 1, 2)  # type: ignore[index]
        cv2.polylines(out, [points], False, (0, 0, 0), 3 * scale, cv2.LINE_AA)
        cv2.polylines(out, [points], False, colour, scale, cv2.LINE_AA)
    out = draw_blocks(out, blocks, sigs)
    for b, colour in zip(tracked, colours, strict=True):
        text = f"#{b.index}"
        (_, th), _ = cv2.getTextSize(text, font, font_scale, scale)
        y = min(b.bottom + th + 3, out.shape[0] - 2)
        cv2.putText(out, text, (max(b.left, 0), y), font, font_scale, (0, 0, 0), 3 * scale, cv2.LINE_AA)
        cv2.putText(out, text, (max(b.left, 0), y), font, font_scale, colour, scale, cv2.LINE_AA)
    return out


@verb(
    "track",
    description=(
        "Run pyxy's Pixy pipeline with a signature set (from 'pyxy teach') on an image, every frame of a video "
        "file, or a camera (an index such as 0). Blocks are printed as a table, largest first per frame, or as "
        "JSON lines with --json; --out writes the input with the blocks drawn (an image, or a video). A summary "
        "on stderr gives frames, blocks per frame and the time per frame against Pixy's 20 ms budget. A PixyMon "
        ".prm as --signatures runs Pixy's firmware pipeline instead (blocks in Pixy's 320x200 frame). Colour codes "
        "(signatures taught with --color-code) are shown in octal with their angle."
    ),
    examples=(
        "pyxy track desk.png --signatures sigs.json",
        "pyxy track clip.avi --signatures sigs.json --out boxes.avi",
        "pyxy track clip.mp4 --signatures sigs.json --json > blocks.jsonl",
        "pyxy track 0 --signatures sigs.json --frames 300 --out camera.avi",
        "pyxy track clip.avi --signatures sigs.json --tracking --out trails.avi",
        "pyxy track desk.png --signatures sigs.json --rules exact",
        "pyxy track desk.png --signatures pixy.prm",
        "pyxy track tags.mp4 --signatures tags.json --color-codes only --out tags.avi",
        "pyxy track floor.mp4 --mode line --out lines.avi",
    ),
    arguments=_track_arguments,
)
def track_verb(args: argparse.Namespace, console: Console) -> int:
    """The ``track`` verb (see the module docstring)."""
    import cv2

    from pyxy.tracker import Tracker

    if args.out is not None:  # before the input is opened: a camera may take seconds
        check_out_file(args.out, "--out", "out.avi")
    if args.mode == "line":
        return _track_lines(args, console)
    if args.signatures is None:
        raise UsageError("--signatures", "is required (except with --mode line)", "e.g. --signatures sigs.json")
    sigs = read_signature_file(args.signatures, console=console)
    source = open_source(args.input, args.frames)
    video_out: _VideoOut | None = None
    try:
        if args.out is not None:
            _check_out(args.out, source.kind)
            if source.kind != "image":
                video_out = _VideoOut(args.out, source.fps, (source.width, source.height))
        if sigs.format == "prm":
            firmware_note(console, sigs)
        processor = make_processor(sigs, args, channels=source.channels, max_blocks=args.max_blocks)
        block_frame = processor.frame_size or (source.width, source.height)
        tracking: bool = args.tracking
        tracker = Tracker(None, frame_size=block_frame)

        def process(frame: np.ndarray) -> Blocks:
            blocks = processor.process(frame)
            return tracker.update(blocks) if tracking else blocks

        def for_drawing(blocks: Blocks) -> Blocks:  # blocks in Pixy's frame are drawn where they are in the image
            if processor.frame_size is None:
                return blocks
            return scale_blocks(blocks, processor.frame_size, (source.width, source.height))

        trails: dict[int, list[tuple[int, int]]] = {}
        indices: set[int] = set()
        console.detail(
            f"{source.kind} {source.name}: {source.width}x{source.height} px"
            + (f", {source.total} frames" if source.total and source.kind == "video" else "")
            + f"; signatures {sigs.summary()}; {processor.description}"
        )
        progress = _Progress(
            enabled=source.kind != "image" and not console.quiet and sys.stderr.isatty(), total=source.total
        )
        frames_in = iter(source.frames)
        first = next(frames_in, None)
        if first is None:
            raise UsageError("INPUT", f"no frame could be read from {source.name}", "check that the file plays")
        # Warm-up, untimed in the figures: the first call loads (or compiles) the numba kernels.
        t0 = time.perf_counter_ns()
        processor.first(first, console)
        console.detail(f"first frame {format_time_us((time.perf_counter_ns() - t0) / 1000)} (loads the kernels)")
        times_us: list[float] = []
        block_counts: list[int] = []
        last: Blocks | None = None
        last_frame: np.ndarray | None = None
        started = time.perf_counter()
        interrupted = False
        if not console.json and source.kind != "image":
            console.result(_row_header(tracking))
        try:
            for index, frame in enumerate(itertools.chain([first], frames_in)):
                t0 = time.perf_counter_ns()
                blocks = process(frame)
                times_us.append((time.perf_counter_ns() - t0) / 1000)
                block_counts.append(len(blocks))
                if console.json:
                    console.record({
                        "type": "frame", "frame": index, "blocks": len(blocks),
                        "time_us": round(times_us[-1], 1),
                    })  # fmt: skip
                    for rank, b in enumerate(blocks, 1):
                        record = block_record(rank, b, sigs)
                        record["frame"] = index
                        if tracking:
                            record["index"], record["age"] = b.index, b.age
                        console.record(record)
                elif source.kind != "image":
                    for line in _rows(index, blocks, sigs, tracking):
                        console.result(line)
                if tracking:
                    indices.update(b.index for b in blocks if b.index is not None)
                if video_out is not None:
                    rgb = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
                    if tracking:
                        remembered = {t.index for t in tracker.tracks}
                        drawn = _draw_tracking(rgb, for_drawing(blocks), sigs, trails, remembered)
                    else:
                        drawn = draw_blocks(rgb, for_drawing(blocks), sigs)
                    video_out.write(cv2.cvtColor(drawn, cv2.COLOR_RGB2BGR))
                last, last_frame = blocks, frame
                progress.update(index + 1)
        except KeyboardInterrupt:
            interrupted = True
        progress.clear()
        wall_s = time.perf_counter() - started
        if not times_us:  # Ctrl-C before the first frame was done
            raise KeyboardInterrupt
        if source.kind == "image" and last is not None and last_frame is not None:
            if not console.json:
                console.result(f"{source.name}: {source.width}x{source.height} px")
                console.result()
                console.result(
                    "\n".join([_row_header(True), *_rows(0, last, sigs, True)]) if tracking else last.table(sigs)
                )
            if args.out is not None:
                from pyxy.cli.images import write_image

                if tracking:
                    remembered = {t.index for t in tracker.tracks}
                    drawn = _draw_tracking(last_frame, for_drawing(last), sigs, trails, remembered)
                else:
                    drawn = draw_blocks(last_frame, for_drawing(last), sigs)
                write_image(args.out, drawn)
        if video_out is not None:
            video_out.commit()
            video_out = None
    finally:
        if video_out is not None:
            video_out.discard()
        if source.release is not None:
            source.release()

    frames = len(times_us)
    total_blocks = sum(block_counts)
    per_frame = total_blocks / frames
    median_us = statistics.median(times_us)
    share = median_us / PIXY_FRAME_BUDGET_US
    stopped = " (stopped by Ctrl-C)" if interrupted else ""
    # Ctrl-C is how a camera stream ends; on a video file it means the file was not finished.
    code = 130 if interrupted and source.kind == "video" else 0
    stage = ("firmware pipeline" if processor.engine == "firmware" else "pipeline") + (
        " and tracker" if args.tracking else ""
    )
    tracked = f", {len(indices)} tracking indices" if args.tracking else ""
    console.info(
        f"{source.name}: {frames} frame{'s' if frames != 1 else ''}{stopped}, {per_frame:.2f} blocks per frame "
        f"({total_blocks} in all{tracked}); {stage} {format_time_us(median_us)} per frame (median) = {share:.1%} of "
        f"Pixy's 20 ms frame budget, {wall_s / frames * 1000:.1f} ms per frame with decoding and output"
    )
    if args.out is not None:
        console.info(
            f"wrote {args.out} ({source.width}x{source.height} px, {frames} frame{'s' if frames != 1 else ''})"
        )
    if console.json:
        console.record({
            "type": "summary", "verb": "track", "input": source.name, "kind": source.kind,
            "width": source.width, "height": source.height, "frames": frames, "interrupted": interrupted,
            "rules": args.rules, "color_codes": args.color_codes,
            "signatures_format": sigs.format, "engine": processor.engine, "block_frame": list(block_frame),
            "blocks": total_blocks, "blocks_per_frame": round(per_frame, 3),
            "frame_us_median": round(median_us, 1), "frame_us_mean": round(statistics.fmean(times_us), 1),
            "wall_ms_per_frame": round(wall_s / frames * 1000, 3), "pixy_budget_us": PIXY_FRAME_BUDGET_US,
            "budget_share": round(share, 5), "out": args.out,
            **({"tracking_indices": len(indices)} if args.tracking else {}),
        })  # fmt: skip
    return code


def _track_lines(args: argparse.Namespace, console: Console) -> int:
    """``track --mode line``: Pixy2's line program on every frame (vectors, intersections, barcodes).

    Prints one row per feature (or JSON ``frame``, ``vector``, ``intersection``,
    ``barcode`` and ``summary`` records); --out draws them as PixyMon's line
    view. Coordinates are Pixy2's 79x52 line grid.
    """
    import cv2

    from pyxy.line.pixy2 import GRID_SIZE, LineTracker, draw_features

    source = open_source(args.input, args.frames)
    video_out: _VideoOut | None = None
    tracker = LineTracker()
    LineTracker().process(np.zeros((208, 316), np.uint8))  # untimed: loads (or compiles) the numba kernel
    times_us: list[float] = []
    counts = [0, 0, 0]
    try:
        if args.out is not None:
            _check_out(args.out, source.kind)
            if source.kind != "image":
                video_out = _VideoOut(args.out, source.fps, (source.width, source.height))
        for index, frame in enumerate(source.frames):
            t0 = time.perf_counter_ns()
            features = tracker.process(frame, t=index / source.fps if source.fps else None)
            times_us.append((time.perf_counter_ns() - t0) / 1000)
            found = (features.vectors, features.intersections, features.barcodes)
            for k, items in enumerate(found):
                counts[k] += len(items)
            if console.json:
                console.record({"type": "frame", "frame": index, "time_us": round(times_us[-1], 1),
                                "vectors": len(found[0]), "intersections": len(found[1]),
                                "barcodes": len(found[2])})  # fmt: skip
                for v in features.vectors:
                    primary = features.primary.vector is not None and v.index == features.primary.vector.index
                    console.record({"type": "vector", "frame": index, "x0": v.x0, "y0": v.y0, "x1": v.x1,
                                    "y1": v.y1, "index": v.index, "flags": v.flags, "primary": primary})  # fmt: skip
                for n in features.intersections:
                    branches = [{"index": b.index, "angle": b.angle} for b in n.branches]
                    console.record({"type": "intersection", "frame": index, "x": n.x, "y": n.y,
                                    "branches": branches})  # fmt: skip
                for b in features.barcodes:
                    console.record({"type": "barcode", "frame": index, "x": b.x, "y": b.y, "flags": b.flags,
                                    "code": b.code})  # fmt: skip
            else:
                for v in features.vectors:
                    console.result(
                        f"{index:>6} vector {v.index:>3}: ({v.x0}, {v.y0}) -> ({v.x1}, {v.y1}) flags {v.flags}"
                    )
                for n in features.intersections:
                    text = ", ".join(f"index {b.index} at {b.angle} deg" for b in n.branches)
                    console.result(f"{index:>6} intersection ({n.x}, {n.y}): {text}")
                for b in features.barcodes:
                    console.result(f"{index:>6} barcode {b.code:>2}: ({b.x}, {b.y}) flags {b.flags}")
            if args.out is not None:
                drawn = draw_features(frame, features, source.channels)
                if video_out is not None:
                    video_out.write(drawn if source.channels == "bgr" else cv2.cvtColor(drawn, cv2.COLOR_RGB2BGR))
                else:
                    from pyxy.cli.images import write_image

                    write_image(args.out, drawn)
        if not times_us:
            raise UsageError("INPUT", f"no frame could be read from {source.name}", "check that the file plays")
        if video_out is not None:
            video_out.commit()
            video_out = None
    finally:
        if video_out is not None:
            video_out.discard()
        if source.release is not None:
            source.release()
    frames = len(times_us)
    median_us = statistics.median(times_us)
    console.info(
        f"{source.name}: {frames} frame{'s' if frames != 1 else ''}, {counts[0]} vectors, {counts[1]} intersections, "
        f"{counts[2]} barcodes on the {GRID_SIZE[0]}x{GRID_SIZE[1]} line grid; line program "
        f"{format_time_us(median_us)} per frame (median)"
    )
    if console.json:
        console.record({"type": "summary", "verb": "track", "mode": "line", "input": source.name,
                        "frames": frames, "vectors": counts[0], "intersections": counts[1],
                        "barcodes": counts[2], "frame_us_median": round(median_us, 1), "out": args.out})  # fmt: skip
    return 0
