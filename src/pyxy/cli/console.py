"""Where a verb's output goes: :class:`Console` (results on stdout, messages on stderr) and :class:`UsageError`.

Data flow::

    verb --console.result(text) | console.record(dict)--> stdout (a table, or one JSON object per line)
         --console.info / detail / warn / error / status--> stderr (quieter with --quiet, chattier with --verbose)
    verb --raise UsageError(argument, message, hint)--> pyxy.cli.core.main --> one line on stderr, exit 2

Nothing here imports numpy: ``pyxy --help`` loads this module and no verb.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

__all__ = ["Console", "UsageError", "format_time_us"]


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
    numpy = sys.modules.get("numpy")  # a numpy scalar can only exist once numpy is imported
    if numpy is not None and isinstance(value, numpy.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def format_time_us(us: float) -> str:
    """``"612 µs"``, ``"4.2 ms"``, ``"1.25 s"``."""
    if us < 10_000:
        return f"{us:.0f} µs"
    if us < 1_000_000:
        return f"{us / 1000:.1f} ms"
    return f"{us / 1e6:.2f} s"
