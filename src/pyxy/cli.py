"""The ``pyxy`` command line: ``pyxy VERB [options]`` (also ``python -m pyxy``).

Data flow::

    argv --build_parser()--> argparse.Namespace (verb + common flags)
         --main()----------> Console (stdout: results, stderr: messages)
         --VERBS[verb].run(args, console)--> exit code
    UsageError / PyxyError --main()--> one line on stderr, exit 2

Conventions (``design/cli.md``), shared by every verb:

- stdout carries results: a table for people, or with ``--json`` one JSON
  object per line (``{"type": ...}``); stderr carries messages, and
  ``--quiet`` / ``--verbose`` make it quieter or chattier.
- Exit codes: 0 success; 1 the input was processed but something asked for
  failed; 2 bad usage or an unreadable input, reported as one line naming
  the argument, with a hint. A traceback is printed only with ``--verbose``.
- Options meaning the same thing have the same name and help in every verb:
  they are added by the ``add_*_option`` helpers below.

Adding a verb: write ``_<verb>_arguments(parser)`` that adds its options and
a function ``(args, console) -> int`` decorated with :func:`verb`, which
registers it (help text with an example included). Raise :class:`UsageError`
for anything the user can fix; let :class:`~pyxy.PyxyError` from the library
propagate (it becomes exit 2 as well).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from pyxy._atomic import write_atomic
from pyxy.errors import PyxyError

if TYPE_CHECKING:
    from pyxy.blocks import Block, Blocks
    from pyxy.signatures import SignatureSet

__all__ = [
    "PIXY_FRAME_BUDGET_US",
    "PIXY_RESOLUTION",
    "VERBS",
    "Console",
    "UsageError",
    "Verb",
    "add_pipeline_options",
    "add_rules_option",
    "build_parser",
    "check_out_file",
    "main",
    "read_image",
    "verb",
    "write_image",
]

#: Pixy processes 320x200 frames at 50 Hz: 20 ms per frame.
PIXY_FRAME_BUDGET_US = 20_000.0
#: Pixy's frame size (width, height) in pixels.
PIXY_RESOLUTION = (320, 200)

_BUNDLED = "bundled"


# --------------------------------------------------------------------------- errors and output


class UsageError(Exception):
    """A mistake the user can fix: bad option, missing or unreadable input.

    Parameters
    ----------
    argument:
        The option or argument at fault (``"--image"``), or ``None`` when the
        message already names it (argparse's messages do).
    message:
        What is wrong, in one line.
    hint:
        What to do about it, in one line (optional).
    prog:
        The command the message is about (``"pyxy demo"``), when it is not
        the one being run yet (argparse errors come before that is known).
    """

    def __init__(self, argument: str | None, message: str, hint: str | None = None, *, prog: str | None = None) -> None:
        super().__init__(message)
        self.argument = argument
        self.message = message
        self.hint = hint
        self.prog = prog

    def line(self) -> str:
        """The one-line text shown to the user (without the program name)."""
        text = f"{self.argument}: {self.message}" if self.argument else self.message
        return f"{text} (hint: {self.hint})" if self.hint else text


class Console:
    """Where a verb's output goes: results on stdout, messages on stderr.

    Parameters
    ----------
    prog:
        Prefix for messages, ``"pyxy demo"``.
    quiet, verbose:
        Fewer (only warnings and errors) or more messages on stderr.
    json:
        Results are JSON lines; verbs check ``console.json`` to choose
        between :meth:`record` and :meth:`result`.
    """

    def __init__(self, prog: str = "pyxy", *, quiet: bool = False, verbose: bool = False, json: bool = False) -> None:
        self.prog = prog
        self.quiet = quiet
        self.verbose = verbose
        self.json = json

    def result(self, text: str = "") -> None:
        """Write a line of results for people to stdout."""
        sys.stdout.write(text + "\n")

    def record(self, obj: dict[str, Any]) -> None:
        """Write one JSON object as one line to stdout (NaN becomes null)."""
        sys.stdout.write(json.dumps(_jsonable(obj), ensure_ascii=False, allow_nan=False) + "\n")

    def info(self, text: str) -> None:
        """A message on stderr, unless ``--quiet``."""
        if not self.quiet:
            sys.stderr.write(text + "\n")

    def detail(self, text: str) -> None:
        """A message on stderr only with ``--verbose``."""
        if self.verbose:
            sys.stderr.write(text + "\n")

    def warn(self, text: str) -> None:
        """A warning on stderr (shown even with ``--quiet``)."""
        sys.stderr.write(f"{self.prog}: warning: {text}\n")

    def error(self, text: str) -> None:
        """An error on stderr: one line."""
        sys.stderr.write(f"{self.prog}: error: {text}\n")


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# --------------------------------------------------------------------------- verbs and the parser


@dataclass(frozen=True)
class Verb:
    """One ``pyxy`` verb: its help texts, its options and what it runs.

    Attributes
    ----------
    name:
        The word on the command line.
    summary:
        One line for ``pyxy --help``.
    description:
        The paragraph at the top of ``pyxy NAME --help``.
    examples:
        Command lines shown under "examples" in ``pyxy NAME --help``; the
        first one is the one a newcomer should try.
    arguments:
        Adds the verb's own options to its parser.
    run:
        ``run(args, console) -> exit code``.
    """

    name: str
    summary: str
    description: str
    examples: tuple[str, ...]
    arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, Console], int]


#: The registered verbs, in the order ``pyxy --help`` lists them.
VERBS: dict[str, Verb] = {}

RunFunction = Callable[[argparse.Namespace, Console], int]


def verb(
    name: str,
    *,
    summary: str,
    description: str,
    examples: Sequence[str],
    arguments: Callable[[argparse.ArgumentParser], None],
) -> Callable[[RunFunction], RunFunction]:
    """Register the decorated function as the verb ``name`` (see :class:`Verb`)."""
    if not examples:
        raise ValueError(f"verb {name!r} needs at least one example for its --help")

    def register(run: RunFunction) -> RunFunction:
        VERBS[name] = Verb(name, summary, description, tuple(examples), arguments, run)
        return run

    return register


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and an exit code of 2, via UsageError."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(None, message, f"see '{self.prog} --help'", prog=self.prog)


def _add_common_options(parser: argparse.ArgumentParser, *, top_level: bool) -> None:
    # The same flags are accepted before and after the verb. Copies on the
    # verb's parser default to SUPPRESS so they do not overwrite a flag given
    # before the verb.
    def default(value: bool) -> Any:
        return value if top_level else argparse.SUPPRESS

    group = parser.add_argument_group("output options")
    group.add_argument(
        "--json", action="store_true", default=default(False), help="results as JSON, one object per line on stdout"
    )
    group.add_argument(
        "-q", "--quiet", action="store_true", default=default(False), help="only warnings and errors on stderr"
    )
    group.add_argument(
        "-v", "--verbose", action="store_true", default=default(False), help="more on stderr, and tracebacks on errors"
    )


def _version_text() -> str:
    import numba

    import pyxy

    python = ".".join(map(str, sys.version_info[:3]))
    return f"pyxy {pyxy.__version__} (Python {python}, numpy {np.__version__}, numba {numba.__version__})"


def build_parser() -> argparse.ArgumentParser:
    """The ``pyxy`` parser with one sub-parser per registered verb."""
    parser = _Parser(
        prog="pyxy",
        description="pyxy: the Pixy (CMUcam5) colour-tracking camera, reimplemented in Python.",
        epilog="examples:\n  pyxy demo\n  pyxy VERB --help",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=_version_text())
    _add_common_options(parser, top_level=True)
    subparsers = parser.add_subparsers(dest="verb", metavar="VERB", title="verbs", parser_class=_Parser)
    for v in VERBS.values():
        examples = "\n".join(f"  {line}" for line in v.examples)
        sub = subparsers.add_parser(
            v.name,
            help=v.summary,
            description=v.description,
            epilog=f"examples:\n{examples}",
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        v.arguments(sub)
        _add_common_options(sub, top_level=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``pyxy`` command line.

    Parameters
    ----------
    argv:
        The arguments after the program name; ``None`` reads ``sys.argv``.

    Returns
    -------
    int
        The exit code: 0 success, 1 something asked for failed, 2 bad usage
        or unreadable input.
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    # Until the arguments are parsed, guess --verbose so parse errors honour it.
    console = Console(verbose="--verbose" in args_list or "-v" in args_list)
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(args_list)
        except SystemExit as exc:  # --help and --version print and "exit"
            return exc.code if isinstance(exc.code, int) else 0
        if args.verb is None:
            raise UsageError(
                None, "no verb given", f"the verbs are {', '.join(VERBS)}; try 'pyxy demo' or 'pyxy --help'"
            )
        console = Console(f"pyxy {args.verb}", quiet=args.quiet, verbose=args.verbose, json=args.json)
        if args.quiet and args.verbose:
            raise UsageError("--quiet", "cannot be combined with --verbose", "choose one", prog=console.prog)
        code = VERBS[args.verb].run(args, console)
        sys.stdout.flush()  # a closed pipe shows up here, inside the handlers below
        return code
    except UsageError as exc:
        if exc.prog:  # raised while parsing: argparse's internals are no help in a traceback
            console.prog = exc.prog
            console.error(exc.line())
        else:
            _report(console, exc.line(), exc)
        return 2
    except PyxyError as exc:
        _report(console, str(exc), exc, hint=f"see '{console.prog} --help'")
        return 2
    except BrokenPipeError:
        # The reader of stdout went away (``pyxy demo --json | head -1``): stop quietly.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return 1
    except KeyboardInterrupt:
        console.error("interrupted")
        return 130
    except Exception as exc:
        _report(
            console,
            f"internal error: {type(exc).__name__}: {exc}",
            exc,
            hint="this is a bug in pyxy; rerun with --verbose and report the traceback",
        )
        return 1


def _report(console: Console, text: str, exc: BaseException, hint: str | None = None) -> None:
    if console.verbose:
        traceback.print_exception(exc, file=sys.stderr)
    first, _, _ = text.partition("\n")
    console.error(f"{first} (hint: {hint})" if hint else first)


# --------------------------------------------------------------------------- shared options and I/O


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}")
    return value


def _count_or_all(text: str) -> int | None:
    if text.strip().lower() == "all":
        return None
    try:
        return _count(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0 or 'all', got {text!r}") from None


def add_image_option(parser: argparse.ArgumentParser, default_help: str) -> None:
    """``--image PATH``: a still image (PNG, JPEG, ...), read as RGB."""
    parser.add_argument(
        "--image", metavar="PATH", default=None, help=f"image file to process (PNG, JPEG, ...; default: {default_help})"
    )


def add_signatures_option(parser: argparse.ArgumentParser, default_help: str) -> None:
    """``--signatures FILE``: a pyxy signature set file (JSON)."""
    parser.add_argument(
        "--signatures",
        metavar="FILE",
        default=None,
        help=f"signature set file (pyxy JSON, format 'pyxy-signatures'; default: {default_help})",
    )


def add_out_option(parser: argparse.ArgumentParser, what: str) -> None:
    """``--out PATH``: where the verb writes its main artefact."""
    parser.add_argument("--out", metavar="PATH", default=None, help=what)


_RULES_HELP = (
    "'pixy' (default): report what a real Pixy reports, Pixy's block rules after the exact blobs (blobs 2 rows "
    "tall or less dropped, boxes of one signature within 7 px merged, boxes inside other boxes deleted; the "
    "distances scale with the frame, Pixy's are for 320x200); 'exact': the exact connected components"
)


def _add_rules(container: argparse._ActionsContainer) -> None:
    from pyxy.rules import RULES

    container.add_argument("--rules", choices=RULES, default="pixy", help=_RULES_HELP)


def add_rules_option(parser: argparse.ArgumentParser) -> None:
    """``--rules pixy|exact``: ``Pipeline(rules=...)``, Pixy's block rules (:mod:`pyxy.rules`) or the exact blobs."""
    _add_rules(parser)


def add_pipeline_options(parser: argparse.ArgumentParser, *, max_blocks: int | None = 100) -> None:
    """``--min-run``, ``--min-area``, ``--max-blocks``, ``--rules``: the Pipeline's options."""
    group = parser.add_argument_group("pipeline options")
    group.add_argument(
        "--min-run", type=_positive_int, default=2, metavar="PX",
        help="runs of one signature shorter than this many pixels are noise (default 2)",
    )  # fmt: skip
    group.add_argument(
        "--min-area", type=_count, default=20, metavar="PX",
        help="blocks with fewer pixels are dropped (Pixy's 'Min block area', default 20)",
    )  # fmt: skip
    shown = "all" if max_blocks is None else str(max_blocks)
    group.add_argument(
        "--max-blocks", type=_count_or_all, default=max_blocks, metavar="N",
        help=f"report at most N blocks, largest first, or 'all' (default {shown})",
    )  # fmt: skip
    _add_rules(group)


def read_image(path: str, argument: str = "--image") -> np.ndarray:
    """Read an image file as an H x W x 3 ``uint8`` RGB array.

    Parameters
    ----------
    path:
        The file (anything OpenCV decodes: PNG, JPEG, BMP, TIFF, WebP, ...).
        Grey images become three equal channels; alpha is dropped.
    argument:
        The option the path came from, for error messages.

    Raises
    ------
    UsageError
        The file is missing, unreadable or not an image.
    """
    import cv2

    try:
        data = np.fromfile(path, np.uint8)
    except FileNotFoundError:
        raise UsageError(argument, f"no such file: {path!r}", "check the path and the current directory") from None
    except IsADirectoryError:
        raise UsageError(
            argument, f"{path!r} is a directory, not an image file", "give the path of one image"
        ) from None
    except PermissionError:
        raise UsageError(argument, f"permission denied reading {path!r}", "check the file's permissions") from None
    except OSError as exc:
        raise UsageError(argument, f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if bgr is None:
        kind = "an empty file" if data.size == 0 else "not an image OpenCV can decode"
        raise UsageError(argument, f"{path!r} is {kind}", "use a PNG, JPEG, BMP, TIFF or WebP image")
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def _encode_image(path: str, bgr: np.ndarray, argument: str) -> bytes:
    import cv2

    ext = os.path.splitext(path)[1].lower()
    if not ext:
        raise UsageError(
            argument, f"{path!r} has no file extension to choose the image format", f"for example {path}.png"
        )
    try:
        ok, buf = cv2.imencode(ext, bgr)
    except cv2.error:
        ok, buf = False, None
    if not ok or buf is None:
        raise UsageError(argument, f"OpenCV cannot write {ext!r} images", "use .png (or .jpg, .bmp, .tif, .webp)")
    return bytes(buf)


def check_out_file(path: str, argument: str = "--out", example: str = "out.png") -> None:
    """Fail early if ``path`` is a directory or its folder does not exist (``example`` names a file in the hint)."""
    if os.path.isdir(path):
        raise UsageError(argument, f"{path!r} is a directory", f"give a file name, e.g. {os.path.join(path, example)}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise UsageError(argument, f"folder {folder!r} does not exist", "create it first, or write somewhere else")


def check_out_path(path: str, argument: str = "--out") -> None:
    """Fail early (before long work) if ``path`` cannot be written as an image."""
    check_out_file(path, argument, "out.png")
    _encode_image(path, np.zeros((1, 1, 3), np.uint8), argument)


def write_image(path: str, rgb: np.ndarray, argument: str = "--out") -> None:
    """Write an RGB image atomically: a temporary file in the same folder, then :func:`os.replace`.

    The format follows the extension (``.png``, ``.jpg``, ...). A crash or a
    full disk never leaves a truncated file at ``path``.
    """
    import cv2

    data = _encode_image(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), argument)
    try:
        write_atomic(path, data)
    except OSError as exc:
        folder = os.path.dirname(os.path.abspath(path))
        raise UsageError(
            argument, f"cannot write in {folder!r}: {exc.strerror or exc}", "check the folder's permissions"
        ) from None


def load_signatures(path: str | None, argument: str = "--signatures") -> SignatureSet:
    """The signature set in ``path``, or the bundled astronaut set when ``path`` is None."""
    from pyxy import sample
    from pyxy.errors import SignatureError
    from pyxy.signatures import SignatureSet

    if path is None:
        return sample.astronaut_signatures()
    try:
        sigs = SignatureSet.load(path)
    except FileNotFoundError:
        raise UsageError(argument, f"no such file: {path!r}", "check the path and the current directory") from None
    except IsADirectoryError:
        raise UsageError(argument, f"{path!r} is a directory", "give the path of a signature file (.json)") from None
    except OSError as exc:
        raise UsageError(argument, f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    except SignatureError as exc:
        example = resources.files("pyxy") / "data" / "astronaut.json"
        raise UsageError(argument, str(exc), f"the bundled {example} shows the format") from None
    if not sigs.enabled_items():
        raise UsageError(argument, f"{path!r} has no enabled signature", 'add one, or set "enabled": true')
    return sigs


# --------------------------------------------------------------------------- drawing


def signature_colour(sigs: SignatureSet, slot: int) -> tuple[int, int, int]:
    """A fully saturated RGB colour at the centre of the signature's hue range."""
    import cv2

    lo, hi = sigs[slot].hue
    span = (hi - lo) % 256
    centre = (lo + span // 2) % 256
    hsv = np.array([[[centre, 255, 255]]], np.uint8)
    r, g, b = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB_FULL)[0, 0]
    return int(r), int(g), int(b)


def draw_blocks(rgb: np.ndarray, blocks: Sequence[Block], sigs: SignatureSet) -> np.ndarray:
    """A copy of ``rgb`` with each block's box and label drawn on it.

    Boxes are in the signature's colour with a dark outline so they show on
    any background; the label (rank in ``blocks``, counting from 1, and the
    signature's label) sits above the box, or inside it at the image's top.
    """
    import cv2

    out = np.ascontiguousarray(rgb.copy())
    rows, cols = out.shape[:2]
    scale = max(1, round(min(rows, cols) / 400))
    font, font_scale = cv2.FONT_HERSHEY_SIMPLEX, 0.4 * scale
    items = list(enumerate(blocks, 1))
    for rank, b in reversed(items):  # the largest last, so it is drawn on top
        colour = signature_colour(sigs, b.signature) if b.signature in sigs else (255, 255, 255)
        p0, p1 = (b.left, b.top), (b.right, b.bottom)
        cv2.rectangle(out, p0, p1, (0, 0, 0), 4 * scale)
        cv2.rectangle(out, p0, p1, colour, 2 * scale)
        label = sigs.label(b.signature) if b.signature in sigs else f"sig{b.signature}"
        text = f"{rank} {label}"
        (tw, th), base = cv2.getTextSize(text, font, font_scale, scale)
        x = min(max(b.left, 0), max(cols - tw - 2, 0))
        y = b.top - 3 if b.top - th - base - 3 >= 0 else b.top + th + 3
        cv2.rectangle(out, (x, y - th - 2), (x + tw + 2, y + base), colour, cv2.FILLED)
        ink = (0, 0, 0) if sum(colour) > 380 else (255, 255, 255)
        cv2.putText(out, text, (x + 1, y), font, font_scale, ink, scale, cv2.LINE_AA)
    return out


# --------------------------------------------------------------------------- demo


def format_time_us(us: float) -> str:
    """``"612 µs"``, ``"4.2 ms"``, ``"1.25 s"``."""
    if us < 10_000:
        return f"{us:.0f} µs"
    if us < 1_000_000:
        return f"{us / 1000:.1f} ms"
    return f"{us / 1e6:.2f} s"


def _demo_arguments(parser: argparse.ArgumentParser) -> None:
    add_image_option(parser, "the bundled astronaut photograph, 512x512")
    add_signatures_option(parser, "the bundled astronaut.json: suit, flag red, canton")
    add_out_option(
        parser, "also write the image with the blocks drawn on it (.png, or another extension OpenCV writes)"
    )
    parser.add_argument(
        "--frames", type=_positive_int, default=50, metavar="N",
        help="frames timed after warm-up; their median is reported (default 50)",
    )  # fmt: skip
    add_pipeline_options(parser, max_blocks=20)


def _block_record(rank: int, b: Block, sigs: SignatureSet) -> dict[str, Any]:
    return {
        "type": "block",
        "rank": rank,
        "signature": b.signature,
        "label": sigs.label(b.signature) if b.signature in sigs else "",
        "x": b.x,
        "y": b.y,
        "width": b.width,
        "height": b.height,
        "left": b.left,
        "top": b.top,
        "area": b.area,
        "cx": None if b.cx is None else round(b.cx, 2),
        "cy": None if b.cy is None else round(b.cy, 2),
    }


def _time_frames(process: Callable[[np.ndarray], Blocks], frame: np.ndarray, frames: int) -> tuple[float, float]:
    """(first call in µs, median of ``frames`` timed calls after warm-up in µs)."""
    t0 = time.perf_counter_ns()
    process(frame)
    first = (time.perf_counter_ns() - t0) / 1000
    for _ in range(min(5, frames)):
        process(frame)
    times = []
    for _ in range(frames):
        t0 = time.perf_counter_ns()
        process(frame)
        times.append(time.perf_counter_ns() - t0)
    return first, statistics.median(times) / 1000


@verb(
    "demo",
    summary="track the orange suit, red stripes and blue canton in a bundled photograph",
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
    from pyxy.pipeline import Pipeline

    sigs = load_signatures(args.signatures)
    if args.out is not None:
        check_out_path(args.out)
    if args.image is None:
        frame, image_name = sample.astronaut(), "astronaut.png (bundled)"
    else:
        frame, image_name = read_image(args.image), args.image
    rows, cols = frame.shape[:2]
    console.detail(f"image {image_name}: {cols}x{rows} px; signatures {args.signatures or 'astronaut.json (bundled)'}")

    options = {"min_run": args.min_run, "min_area": args.min_area, "rules": args.rules}
    pipeline = Pipeline(sigs, max_blocks=args.max_blocks, **options)
    first_us, median_us = _time_frames(pipeline.process, frame, args.frames)
    console.detail(f"first frame {format_time_us(first_us)} (includes loading or compiling numba kernels)")
    every = Pipeline(sigs, max_blocks=None, **options).process(frame)
    shown = every if args.max_blocks is None else every[: args.max_blocks]
    share = median_us / PIXY_FRAME_BUDGET_US

    if args.out is not None:
        write_image(args.out, draw_blocks(frame, shown, sigs))
        console.info(f"wrote {args.out} ({cols}x{rows} px, {len(shown)} blocks drawn)")

    enabled = [(slot, sigs.label(slot)) for slot, _ in sigs.enabled_items()]
    if console.json:
        for rank, b in enumerate(shown, 1):
            console.record(_block_record(rank, b, sigs))
        console.record({
            "type": "summary",
            "verb": "demo",
            "image": image_name,
            "width": cols,
            "height": rows,
            "signatures": {str(slot): label for slot, label in enabled},
            "min_run": args.min_run,
            "min_area": args.min_area,
            "rules": args.rules,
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
    kind = "Pixy's block rules" if args.rules == "pixy" else "exact blobs"
    console.result(
        f"{len(shown)} of {len(every)} blocks shown (area >= {args.min_area} px, {kind}, largest first{more})"
    )
    pixy_w, pixy_h = PIXY_RESOLUTION
    console.result(
        f"frame time: {format_time_us(median_us)} median of {args.frames} frames at {cols}x{rows} px = "
        f"{share:.1%} of Pixy's 20 ms frame budget (Pixy: {pixy_w}x{pixy_h} px at 50 Hz)"
    )
    return 0


# --------------------------------------------------------------------------- verbs in their own modules

# Each registers itself with @verb on import; after everything above, which they use.
from pyxy import _cli_export_c, _cli_teach, _cli_track  # noqa: E402, F401
from pyxy.devices import _cli_emulate  # noqa: E402, F401
from pyxy.firmware import _cli as _firmware_cli  # noqa: E402, F401  (teach --firmware; after _cli_teach)
from pyxy.line import _cli as _line_cli  # noqa: E402, F401
from pyxy.protocol import _decode_cli  # noqa: E402, F401
