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
from typing import TYPE_CHECKING, Any, Literal, NoReturn

import numpy as np

from pyxy._atomic import write_atomic
from pyxy.errors import PyxyError

if TYPE_CHECKING:
    from pyxy.blocks import Block, Blocks
    from pyxy.firmware.prm import PrmFile
    from pyxy.signatures import Signature, SignatureSet

__all__ = [
    "PIXY_FRAME_BUDGET_US",
    "PIXY_RESOLUTION",
    "VERBS",
    "Console",
    "FrameProcessor",
    "SignatureFile",
    "SignatureFormat",
    "UsageError",
    "Verb",
    "add_color_code_options",
    "add_pipeline_options",
    "add_rules_option",
    "build_parser",
    "check_out_file",
    "check_out_folder",
    "check_out_path",
    "draw_blocks",
    "file_signature_format",
    "hs_from_prm",
    "load_signatures",
    "main",
    "make_processor",
    "read_image",
    "read_signature_file",
    "shadowed_slots",
    "signature_format",
    "signature_text",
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
        self._status_shown = False

    @property
    def live(self) -> bool:
        """Whether :meth:`status` lines are shown: stderr is a terminal and not ``--quiet``."""
        try:
            return not self.quiet and sys.stderr.isatty()
        except (AttributeError, ValueError):  # replaced or closed stderr
            return False

    def status(self, text: str) -> None:
        """A transient line on stderr, redrawn in place (progress, "compiling..."); only when :attr:`live`.

        Any other message first clears it, so nothing is printed stuck onto it.
        """
        if not self.live:
            return
        self._status_shown = True  # first: a Ctrl-C during the write below must still clear the line
        sys.stderr.write(f"\r\x1b[K{text}")
        sys.stderr.flush()

    def end_status(self) -> None:
        """Clear the :meth:`status` line, if one is shown."""
        if self._status_shown:
            self._status_shown = False
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()

    def result(self, text: str = "") -> None:
        """Write a line of results for people to stdout."""
        sys.stdout.write(text + "\n")

    def record(self, obj: dict[str, Any]) -> None:
        """Write one JSON object as one line to stdout (NaN becomes null)."""
        sys.stdout.write(json.dumps(_jsonable(obj), ensure_ascii=False, allow_nan=False) + "\n")

    def info(self, text: str) -> None:
        """A message on stderr, unless ``--quiet``."""
        if not self.quiet:
            self.end_status()
            sys.stderr.write(text + "\n")

    def detail(self, text: str) -> None:
        """A message on stderr only with ``--verbose``."""
        if self.verbose:
            self.end_status()
            sys.stderr.write(text + "\n")

    def warn(self, text: str) -> None:
        """A warning on stderr (shown even with ``--quiet``)."""
        self.end_status()
        sys.stderr.write(f"{self.prog}: warning: {text}\n")

    def error(self, text: str) -> None:
        """An error on stderr: one line."""
        self.end_status()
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
    console.end_status()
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
    """``--signatures FILE``: pyxy JSON or a PixyMon ``.prm``, told apart by content (:func:`read_signature_file`)."""
    parser.add_argument(
        "--signatures",
        metavar="FILE",
        default=None,
        help="signature set file, told apart by content: pyxy JSON, or a PixyMon .prm, which runs Pixy's firmware "
        f"pipeline (default: {default_help})",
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
    """Fail early, before any work, if ``path`` cannot be written as a file (``example`` names a file in the hint).

    Refused: a folder; something that exists but is not a regular file (a
    device, a pipe: pyxy replaces files by renaming); a folder that does not
    exist, or that this user cannot create files in (permissions, a
    read-only filesystem). Symlinks are followed, as the writers follow them.
    """
    if os.path.isdir(path):
        raise UsageError(argument, f"{path!r} is a directory", f"give a file name, e.g. {os.path.join(path, example)}")
    if os.path.exists(path) and not os.path.isfile(path):
        raise UsageError(
            argument, f"{path!r} exists and is not a regular file (a device or a pipe?)", "give a file name"
        )
    folder = os.path.dirname(os.path.realpath(path))
    if not os.path.isdir(folder):
        raise UsageError(argument, f"folder {folder!r} does not exist", "create it first, or write somewhere else")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(
            argument,
            f"cannot write in folder {folder!r} (permission denied or a read-only filesystem)",
            "check the folder's permissions, or write somewhere else",
        )


def check_out_folder(path: str, argument: str = "--out") -> bool:
    """Fail early if the folder ``path`` cannot be written in or created; True when it exists already.

    Nothing is created: a verb makes the folder when it has something to put
    in it (see :func:`pyxy.line._cli` for one that removes it again when
    interrupted before anything was written).
    """
    if os.path.exists(path) and not os.path.isdir(path):
        raise UsageError(argument, f"{path!r} exists and is not a folder", "give a folder name")
    if os.path.isdir(path):
        where = os.path.realpath(path)
    else:
        where = os.path.dirname(os.path.realpath(path))
        if not os.path.isdir(where):
            raise UsageError(argument, f"folder {where!r} does not exist", "create it first, or write somewhere else")
    if not os.access(where, os.W_OK | os.X_OK):
        raise UsageError(
            argument,
            f"cannot write in folder {where!r} (permission denied or a read-only filesystem)",
            "check the folder's permissions, or write somewhere else",
        )
    return os.path.isdir(path)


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


# --------------------------------------------------------------------------- signature files in both formats

#: The two signature file formats: pyxy's JSON (HS signatures) and PixyMon's ``.prm`` (firmware (u, v) signatures).
SignatureFormat = Literal["json", "prm"]
_SNIFF_BYTES = 65536


def signature_format(data: bytes) -> SignatureFormat | None:
    """The format of a signature file from its first bytes: ``"prm"`` for XML, ``"json"`` for JSON, else None.

    The content decides, never the extension: a PixyMon file saved as
    ``x.json`` is still a ``.prm``. A byte-order mark and leading white
    space are skipped.

    >>> signature_format(b'<?xml version="1.0"?><Pixy_parameters/>'), signature_format(b' {"format": 1}')
    ('prm', 'json')
    """
    text = data[:_SNIFF_BYTES].removeprefix(b"\xef\xbb\xbf").lstrip(b" \t\r\n")
    if text.startswith(b"<"):
        return "prm"
    if text.startswith((b"{", b"[")):
        return "json"
    return None


def file_signature_format(
    path: str, argument: str = "--signatures", kind: str = "a signature file (.json or .prm)"
) -> SignatureFormat | None:
    """The format of the file at ``path`` by its content (see :func:`signature_format`).

    Raises
    ------
    UsageError
        The file is missing, a folder or unreadable (``kind`` names what to give in the hint).
    """
    try:
        with open(path, "rb") as fh:
            head = fh.read(_SNIFF_BYTES)
    except FileNotFoundError:
        raise UsageError(argument, f"no such file: {path!r}", "check the path and the current directory") from None
    except IsADirectoryError:
        raise UsageError(argument, f"{path!r} is a directory", f"give the path of {kind}") from None
    except PermissionError:
        raise UsageError(argument, f"permission denied reading {path!r}", "check the file's permissions") from None
    except OSError as exc:
        raise UsageError(argument, f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    return signature_format(head)


@dataclass(frozen=True)
class SignatureFile:
    """What a ``--signatures`` file held: pyxy HS signatures (JSON) or a PixyMon ``.prm``'s firmware signatures.

    Attributes
    ----------
    path:
        The file, or ``None`` for the bundled astronaut set.
    format:
        ``"json"`` or ``"prm"``, from the content (:func:`signature_format`).
    hs:
        The :class:`~pyxy.SignatureSet` of a JSON file, else ``None``.
    prm:
        The :class:`~pyxy.firmware.PrmFile` of a ``.prm``, else ``None``.
    """

    path: str | None
    format: SignatureFormat
    hs: SignatureSet | None = None
    prm: PrmFile | None = None

    @property
    def name(self) -> str:
        """The file's name for messages."""
        return self.path if self.path is not None else "astronaut.json (bundled)"

    def slots(self) -> list[int]:
        """The slots in use: enabled HS signatures, or set firmware signatures."""
        if self.hs is not None:
            return [slot for slot, _ in self.hs.enabled_items()]
        assert self.prm is not None
        return [i + 1 for i, sig in enumerate(self.prm.signatures) if sig.is_set]

    def __contains__(self, slot: object) -> bool:
        return slot in self.slots()

    def label(self, slot: int) -> str:
        """The slot's label, ``"sig<slot>"`` when it has none (as :meth:`SignatureSet.label`); "" for a colour code."""
        if not 1 <= slot <= 7:
            return ""
        if self.hs is not None:
            return self.hs.label(slot)
        assert self.prm is not None
        return self.prm.labels[slot - 1] or f"sig{slot}"

    def colour(self, slot: int) -> tuple[int, int, int]:
        """An RGB colour to draw the slot's blocks in (a colour code: its first member's)."""
        if slot > 7:  # a colour code: its first octal digit is its first member's signature
            slot = int(f"{slot:o}"[0])
        if self.hs is not None:
            return signature_colour(self.hs, slot) if slot in self.hs else (255, 255, 255)
        assert self.prm is not None
        sig = self.prm.signatures[slot - 1] if 1 <= slot <= 7 else None
        if sig is None or not sig.is_set or sig.rgb == 0:
            return (255, 255, 255)
        return (sig.rgb >> 16 & 255, sig.rgb >> 8 & 255, sig.rgb & 255)

    def summary(self) -> str:
        """``"1 suit, 2 flag red"``: the slots in use and their labels."""
        return ", ".join(f"{slot} {self.label(slot)}".rstrip() for slot in self.slots())


def read_signature_file(
    path: str | None, argument: str = "--signatures", *, console: Console | None = None
) -> SignatureFile:
    """Read a signature file in either format, decided by its content; the bundled set when ``path`` is None.

    Warns on ``console`` (stderr) about a slot another one shadows
    (:func:`shadowed_slots`).

    Raises
    ------
    UsageError
        The file is missing, unreadable, neither format, malformed, or has
        no signature in use.
    """
    from pyxy import sample

    console = console if console is not None else Console()
    if path is None:
        loaded = SignatureFile(None, "json", hs=sample.astronaut_signatures())
    else:
        kind = file_signature_format(path, argument)
        loaded = _read_prm(path, argument) if kind == "prm" else _read_json(path, argument)
    if not loaded.slots():
        if loaded.format == "json":
            raise UsageError(argument, f"{path!r} has no enabled signature", 'add one, or set "enabled": true')
        raise UsageError(argument, f"{path!r} has no signature set", "teach one with 'pyxy teach --firmware'")
    for hidden, by in shadowed_slots(loaded):
        console.warn(_shadow_message(loaded, hidden, by))
    return loaded


def _read_json(path: str, argument: str) -> SignatureFile:
    from pyxy.errors import SignatureError
    from pyxy.signatures import SignatureSet

    try:
        sigs = SignatureSet.load(path)
    except OSError as exc:
        raise UsageError(argument, f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    except SignatureError as exc:
        example = resources.files("pyxy") / "data" / "astronaut.json"
        raise UsageError(argument, str(exc), f"the bundled {example} shows the format") from None
    return SignatureFile(path, "json", hs=sigs)


def _read_prm(path: str, argument: str) -> SignatureFile:
    from pyxy.errors import PrmError
    from pyxy.firmware.prm import read_prm

    try:
        prm = read_prm(path)
    except OSError as exc:
        raise UsageError(argument, f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    except PrmError as exc:
        raise UsageError(
            argument, f"{path!r} looks like a PixyMon .prm (XML) but {exc}", "export it again from PixyMon"
        ) from None
    return SignatureFile(path, "prm", prm=prm)


def shadowed_slots(signatures: SignatureFile) -> list[tuple[int, int]]:
    """Slots that can never be reported, as ``(hidden slot, lower slot hiding it)`` pairs.

    Where signatures overlap the lowest slot wins (pyxy's lookup and Pixy's
    colour table alike), so a slot whose every colour a lower slot accepts
    too is never reported: a duplicate taught twice, or one taught inside
    another. HS signatures compare their boxes (range applied; hue as an
    arc of the circle); firmware signatures their run-time (u, v) boxes.
    Only slots in use count. The library does not warn about this (a
    program may mean it); the verbs that load signatures do.
    """
    pairs: list[tuple[int, int]] = []
    slots = signatures.slots()
    if signatures.hs is not None:
        masks = {slot: _level_masks(signatures.hs[slot]) for slot in slots}
        for i, hidden in enumerate(slots):
            by = next((low for low in slots[:i] if (masks[hidden] <= masks[low]).all()), None)
            if by is not None:
                pairs.append((hidden, by))
        return pairs
    from pyxy.firmware.signature import runtime_boxes

    assert signatures.prm is not None
    boxes = runtime_boxes(signatures.prm.signatures, signatures.prm.params)
    for i, hidden in enumerate(slots):
        u_min, u_max, v_min, v_max = boxes[hidden - 1]
        for low in slots[:i]:
            lu_min, lu_max, lv_min, lv_max = boxes[low - 1]
            if lu_min <= u_min and u_max <= lu_max and lv_min <= v_min and v_max <= lv_max:
                pairs.append((hidden, low))
                break
    return pairs


def _level_masks(sig: Signature) -> np.ndarray:
    """``bool[3, 256]``: the hue, saturation and value levels ``sig`` accepts (range applied)."""
    levels = np.arange(256)
    masks = np.zeros((3, 256), bool)
    for row, (lo, hi) in enumerate(sig.effective_box()):
        masks[row] = (levels >= lo) & (levels <= hi) if lo <= hi else (levels >= lo) | (levels <= hi)
    return masks


def _shadow_message(signatures: SignatureFile, hidden: int, by: int) -> str:
    def name(slot: int) -> str:
        label = signatures.label(slot)
        return f"slot {slot} ({label!r})" if label != f"sig{slot}" else f"slot {slot}"

    if signatures.hs is not None:
        same = signatures.hs[hidden].effective_box() == signatures.hs[by].effective_box()
    else:
        from pyxy.firmware.signature import runtime_boxes

        assert signatures.prm is not None
        boxes = runtime_boxes(signatures.prm.signatures, signatures.prm.params)
        same = bool((boxes[hidden - 1] == boxes[by - 1]).all())
    how = "is identical to" if same else "lies inside"
    return (
        f"{signatures.name}: {name(hidden)} {how} {name(by)}, and the lower slot wins where they overlap: "
        f"{name(hidden)} will never be reported (re-teach one of them, or disable one)"
    )


def hs_from_prm(prm: PrmFile, console: Console, source: str = "the .prm") -> SignatureSet:
    """The firmware signatures of a ``.prm`` as HS signatures (:func:`pyxy.firmware.to_hs_signature`).

    Each result accepts every colour Pixy reports for its signature, with
    the slot's "Signature N range" applied, and usually more: the two
    colour spaces' boxes do not map onto each other. Labels and colour-code
    flags are kept. A slot with no HS equivalent is skipped with a warning.
    """
    from pyxy.errors import SignatureError
    from pyxy.firmware.convert import to_hs_signature
    from pyxy.signatures import SignatureSet

    sigs = SignatureSet()
    for i, fw in enumerate(prm.signatures):
        if not fw.is_set:
            continue
        try:
            try:
                sigs[i + 1] = to_hs_signature(fw, prm.params, slot=i + 1, label=prm.labels[i])
            except SignatureError:  # a box too narrow for the 64**3 grid: try the 128**3 one
                sigs[i + 1] = to_hs_signature(fw, prm.params, slot=i + 1, label=prm.labels[i], step=2)
        except SignatureError as exc:
            console.warn(f"{source}: slot {i + 1} skipped: {exc}")
    if not sigs:
        raise UsageError(None, f"{source} has no signature that converts to an HS signature", "re-teach it")
    return sigs


def load_signatures(
    path: str | None, argument: str = "--signatures", *, console: Console | None = None
) -> SignatureSet:
    """The HS signature set in ``path`` (JSON, or a ``.prm`` converted), or the bundled astronaut set for None.

    For verbs that need pyxy's own signatures (``export-c``, ``emulate``): a
    PixyMon ``.prm`` is converted with :func:`hs_from_prm`, and a note on
    ``console`` (stderr) says so. Verbs that can run Pixy's firmware
    pipeline use :func:`read_signature_file` instead.
    """
    console = console if console is not None else Console()
    loaded = read_signature_file(path, argument, console=console)
    if loaded.hs is not None:
        return loaded.hs
    assert loaded.prm is not None
    sigs = hs_from_prm(loaded.prm, console, loaded.name)
    console.info(
        f"{loaded.name} is a PixyMon .prm (firmware (u, v) signatures): converted to pyxy's "
        f"HS signatures (slots {', '.join(map(str, sigs))}; approximate: each accepts every colour Pixy reports "
        "for its slot, and usually more; 'pyxy convert' writes them to a JSON file)"
    )
    return sigs


# --------------------------------------------------------------------------- frames to blocks, in both formats


#: Pixy's "Color code mode" values for ``--color-codes`` (pyxy.colorcodes.COLOR_CODE_MODES, in that order).
_FIRMWARE_CC_MODES = {"disabled": 0, "enabled": 1, "only": 2, "mixed": 3}


def add_color_code_options(parser: argparse.ArgumentParser) -> None:
    """``--color-codes MODE``, ``--color-code-distance PX``: ``Pipeline(color_codes=..., color_code_distance=...)``."""
    from pyxy.colorcodes import COLOR_CODE_MODES

    group = parser.add_argument_group("colour codes (signatures marked with 'pyxy teach --color-code')")
    group.add_argument(
        "--color-codes", choices=COLOR_CODE_MODES, default=None, metavar="MODE",
        help="Pixy's 'Color code mode': 'enabled' (default; adjacent patches of colour-code signatures are "
        "reported as one block, numbered in octal, with an angle), 'disabled' (every signature gives plain "
        "blocks), 'only' (every signature takes part, only codes are reported), 'mixed' (codes, and their "
        "patches alone too); for a .prm the default is the file's",
    )  # fmt: skip
    group.add_argument(
        "--color-code-distance", type=_count, default=8, metavar="PX",
        help="largest gap in pixels between two patches of one colour code (default 8; JSON signatures)",
    )  # fmt: skip


def is_color_code(signature: int) -> bool:
    """Whether a block's signature is a colour-code number (two or more octal digits) rather than a slot 1..7."""
    return signature > 7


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


def block_colour(sigs: SignatureSet | SignatureFile, signature: int) -> tuple[int, int, int]:
    """The colour a block is drawn in: its signature's (a colour code: its first member's), else white."""
    if isinstance(sigs, SignatureFile):
        return sigs.colour(signature)
    slot = int(f"{signature:o}"[0]) if is_color_code(signature) else signature
    return signature_colour(sigs, slot) if slot in sigs else (255, 255, 255)


def block_label(sigs: SignatureSet | SignatureFile, block: Block) -> str:
    """A block's name: its signature's label (or ``sigN``); a colour code as ``0o123 30deg``, octal and angle."""
    if is_color_code(block.signature):
        return f"{block.signature:#o} {block.angle}deg"
    return sigs.label(block.signature) if block.signature in sigs else f"sig{block.signature}"


def draw_blocks(rgb: np.ndarray, blocks: Sequence[Block], sigs: SignatureSet | SignatureFile) -> np.ndarray:
    """A copy of ``rgb`` with each block's box and label drawn on it.

    Boxes are in the signature's colour with a dark outline so they show on
    any background; the label (rank in ``blocks``, counting from 1, and the
    signature's label, or for a colour code its octal number and angle)
    sits above the box, or inside it at the image's top.
    """
    import cv2

    out = np.ascontiguousarray(rgb.copy())
    rows, cols = out.shape[:2]
    scale = max(1, round(min(rows, cols) / 400))
    font, font_scale = cv2.FONT_HERSHEY_SIMPLEX, 0.4 * scale
    items = list(enumerate(blocks, 1))
    for rank, b in reversed(items):  # the largest last, so it is drawn on top
        colour = block_colour(sigs, b.signature)
        p0, p1 = (b.left, b.top), (b.right, b.bottom)
        cv2.rectangle(out, p0, p1, (0, 0, 0), 4 * scale)
        cv2.rectangle(out, p0, p1, colour, 2 * scale)
        text = f"{rank} {block_label(sigs, b)}"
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
    add_color_code_options(parser)


def _block_record(rank: int, b: Block, sigs: SignatureSet | SignatureFile) -> dict[str, Any]:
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
            console.record(_block_record(rank, b, sigs))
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


# --------------------------------------------------------------------------- verbs in their own modules

# Each registers itself with @verb on import; after everything above, which they use.
from pyxy import _cli_camera, _cli_convert, _cli_export_c, _cli_studio, _cli_teach, _cli_track  # noqa: E402, F401
from pyxy.devices import _cli_emulate  # noqa: E402, F401
from pyxy.firmware import _cli as _firmware_cli  # noqa: E402, F401  (teach --firmware; after _cli_teach)
from pyxy.line import _cli as _line_cli  # noqa: E402, F401
from pyxy.protocol import _decode_cli  # noqa: E402, F401
