"""Options meaning the same thing in every verb: the same name, type and help wherever they appear.

Data flow::

    verb's arguments(parser) --add_*_option(parser, ...)--> argparse options
    argv --argparse, with the converters below (positive_int, count, count_or_all)--> args.<option>

Library names these options map onto are imported only when a verb's parser is built.
"""

from __future__ import annotations

import argparse

__all__ = [
    "add_color_code_options",
    "add_image_option",
    "add_out_option",
    "add_pipeline_options",
    "add_rules_option",
    "add_signatures_option",
    "count",
    "count_or_all",
    "positive_int",
]


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


def count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}")
    return value


def count_or_all(text: str) -> int | None:
    if text.strip().lower() == "all":
        return None
    try:
        return count(text)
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
        "--min-run", type=positive_int, default=2, metavar="PX",
        help="runs of one signature shorter than this many pixels are noise (default 2)",
    )  # fmt: skip
    group.add_argument(
        "--min-area", type=count, default=20, metavar="PX",
        help="blocks with fewer pixels are dropped (Pixy's 'Min block area', default 20)",
    )  # fmt: skip
    shown = "all" if max_blocks is None else str(max_blocks)
    group.add_argument(
        "--max-blocks", type=count_or_all, default=max_blocks, metavar="N",
        help=f"report at most N blocks, largest first, or 'all' (default {shown})",
    )  # fmt: skip
    _add_rules(group)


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
        "--color-code-distance", type=count, default=8, metavar="PX",
        help="largest gap in pixels between two patches of one colour code (default 8; JSON signatures)",
    )  # fmt: skip
