"""The core of the ``pyxy`` command line: the verb table, the registry, the parser and :func:`main`.

Data flow::

    argv --_verb_named(argv): the first word that is not an option--> NAME
         --load_verb(NAME): import COMMANDS[NAME].module, whose @verb registers VERBS[NAME]
         --build_parser(load=[NAME])--> argparse.Namespace (every verb listed with its summary
                                         from COMMANDS; options only for NAME)
         --main()--> Console --VERBS[NAME].run(args, console)--> exit code
    UsageError / PyxyError --main()--> one line on stderr, exit 2

``pyxy --help`` imports no verb module: the summaries come from
:data:`COMMANDS`. ``pyxy VERB ...`` imports that verb's module only.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, NoReturn

from pyxy.cli.console import Console, UsageError
from pyxy.errors import PyxyError

__all__ = ["COMMANDS", "VERBS", "Command", "RunFunction", "Verb", "build_parser", "load_verb", "main", "verb"]


class Command(NamedTuple):
    """Where a verb lives and what ``pyxy --help`` says about it, known without importing it."""

    module: str
    summary: str


#: Every verb: name -> (module that registers it, one line for ``pyxy --help``), in the order the help lists them.
#: A new verb is one module (with a function decorated by :func:`verb`) and one line here.
COMMANDS: dict[str, Command] = {
    "demo": Command("pyxy.cli.demo", "track the orange suit, red stripes and blue canton in a bundled photograph"),
    "camera": Command("pyxy.cli.camera", "a real Pixy or Pixy2 on USB: list, grab, blocks, upload, compare"),
    "convert": Command("pyxy.cli.convert", "convert signatures between pyxy JSON and PixyMon .prm files"),
    "export-c": Command(
        "pyxy.cli.export_c", "write a signature set as a C header for firmware built on the pyxy C kernel"
    ),
    "studio": Command("pyxy.cli.studio", "PixyMon in the browser: live view, teach by dragging a box, tune, save"),
    "teach": Command("pyxy.cli.teach", "teach a signature from a sample image (a box or a point on the object)"),
    "track": Command(
        "pyxy.cli.track", "track signatures in an image, a video file or a camera; print or draw the blocks"
    ),
    "emulate": Command("pyxy.cli.emulate", "act as a Pixy on a serial port or a pseudo-terminal"),
    "line-demo": Command(
        "pyxy.cli.line_demo", "simulate the paper's four-legged line follower and write a reproduction report"
    ),
    "decode": Command("pyxy.cli.decode", "decode bytes a Pixy or Pixy2 sent (a capture file or a pasted hex dump)"),
}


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


#: The verbs whose modules are imported, by name (each module's :func:`verb` adds its own).
VERBS: dict[str, Verb] = {}

RunFunction = Callable[[argparse.Namespace, Console], int]


def verb(
    name: str,
    *,
    description: str,
    examples: Sequence[str],
    arguments: Callable[[argparse.ArgumentParser], None],
) -> Callable[[RunFunction], RunFunction]:
    """Register the decorated function as the verb ``name`` (see :class:`Verb`); its summary is in :data:`COMMANDS`."""
    if name not in COMMANDS:
        raise ValueError(f"verb {name!r} is not in pyxy.cli.core.COMMANDS: add a line there")
    if not examples:
        raise ValueError(f"verb {name!r} needs at least one example for its --help")

    def register(run: RunFunction) -> RunFunction:
        VERBS[name] = Verb(name, COMMANDS[name].summary, description, tuple(examples), arguments, run)
        return run

    return register


def load_verb(name: str) -> Verb:
    """The verb ``name``, importing its module (:data:`COMMANDS`) the first time it is asked for."""
    if name not in VERBS:
        importlib.import_module(COMMANDS[name].module)
        if name not in VERBS:
            raise RuntimeError(f"{COMMANDS[name].module} does not register the verb {name!r}")
    return VERBS[name]


def _verb_named(argv: Sequence[str]) -> str | None:
    """The verb in ``argv``: the first word that is not an option (the options before a verb take no value)."""
    for word in argv:
        if word == "--":
            return None
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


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
    import numpy as np

    import pyxy

    python = ".".join(map(str, sys.version_info[:3]))
    return f"pyxy {pyxy.__version__} (Python {python}, numpy {np.__version__}, numba {numba.__version__})"


class _VersionAction(argparse.Action):
    """``--version``: the versions are looked up when asked for (numba's import is slow), not for every run."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS, help: str | None = None) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=help)

    def __call__(self, parser: argparse.ArgumentParser, *_: Any) -> NoReturn:
        sys.stdout.write(_version_text() + "\n")
        parser.exit()


def build_parser(load: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """The ``pyxy`` parser: a sub-parser for every verb in :data:`COMMANDS`.

    Parameters
    ----------
    load:
        The verbs whose options are added, which imports their modules
        (:func:`load_verb`); ``None`` loads every verb. The others get a
        sub-parser with just their summary: enough for ``pyxy --help``.
    """
    loaded = set(COMMANDS if load is None else load)
    parser = _Parser(
        prog="pyxy",
        description="pyxy: the Pixy (CMUcam5) colour-tracking camera, reimplemented in Python.",
        epilog="examples:\n  pyxy demo\n  pyxy VERB --help",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action=_VersionAction, help="show program's version number and exit")
    _add_common_options(parser, top_level=True)
    subparsers = parser.add_subparsers(dest="verb", metavar="VERB", title="verbs", parser_class=_Parser)
    for name, command in COMMANDS.items():
        if name not in loaded:
            subparsers.add_parser(name, help=command.summary)
            continue
        v = load_verb(name)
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
        name = _verb_named(args_list)
        parser = build_parser(load=[] if name is None else [name])
        try:
            args = parser.parse_args(args_list)
        except SystemExit as exc:  # --help and --version print and "exit"
            return exc.code if isinstance(exc.code, int) else 0
        if args.verb is None:
            raise UsageError(
                None, "no verb given", f"the verbs are {', '.join(COMMANDS)}; try 'pyxy demo' or 'pyxy --help'"
            )
        console = Console(f"pyxy {args.verb}", quiet=args.quiet, verbose=args.verbose, json=args.json)
        if args.quiet and args.verbose:
            raise UsageError("--quiet", "cannot be combined with --verbose", "choose one", prog=console.prog)
        code = load_verb(args.verb).run(args, console)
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
