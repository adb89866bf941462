"""The ``pyxy export-c`` verb: a signature set file as a C header for the pyxy C kernel.

Data flow::

    -o/--out PATH --check_out_file--> refused before anything is read (unwritable, a folder, ...)
    SIGNATURES (pyxy JSON, or a PixyMon .prm: the content decides) --load_signatures-->
        SignatureSet (a .prm converted by pyxy.firmware.to_hs_signature, a note on stderr:
        the C kernel is pyxy's HS pipeline)
        --pyxy.export_c.c_header--> header text
        --> -o/--out PATH: written atomically (temporary file, then rename)
            or stdout when no path is given
        --> stderr: one line saying what was written (stdout stays the header's
            alone); with --json, a "summary" record on stdout instead
"""

from __future__ import annotations

import argparse
import os

from pyxy._atomic import write_atomic
from pyxy.cli.console import Console, UsageError
from pyxy.cli.core import verb
from pyxy.cli.outputs import check_out_file
from pyxy.cli.signature_files import load_signatures
from pyxy.export_c import c_header

__all__ = ["export_c_verb"]


def _export_c_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "signatures", metavar="SIGNATURES",
        help="signature set file: pyxy JSON, or a PixyMon .prm (converted to pyxy's HS signatures, with a note)",
    )  # fmt: skip
    parser.add_argument(
        "-o", "--out", metavar="PATH", default=None,
        help="where to write the header (default: stdout); e.g. pyxy_signatures.h",
    )  # fmt: skip


@verb(
    "export-c",
    description=(
        "Write the signatures of a pyxy signature file as a C header: their thresholds (range applied) and "
        "Pixy's bit-class tables, ready for the C kernel in native/ (pyxy_config_default(&config, "
        "&PYXY_SIGNATURE_TABLES, width)). Teach or edit the signatures in Python, export, rebuild the firmware."
    ),
    examples=(
        "pyxy export-c sigs.json -o pyxy_signatures.h",
        "pyxy export-c sigs.json > pyxy_signatures.h",
    ),
    arguments=_export_c_arguments,
)
def export_c_verb(args: argparse.Namespace, console: Console) -> int:
    """The ``export-c`` verb."""
    out = args.out
    if out is not None:
        check_out_file(out, "--out", "pyxy_signatures.h")
    sigs = load_signatures(args.signatures, argument="SIGNATURES", console=console)
    source = os.path.basename(args.signatures)
    command = f"pyxy export-c {source}" + (f" -o {os.path.basename(out)}" if out else "")
    text = c_header(sigs, source=source, command=command)
    slots = [slot for slot, _ in sigs.enabled_items()]
    if out is None:
        if console.json:
            raise UsageError("--json", "needs -o/--out: without it stdout carries the header", "add -o FILE.h")
        console.result(text.rstrip("\n"))  # result() ends the line
        return 0
    try:
        write_atomic(out, text.encode("ascii"))
    except OSError as exc:
        reason = exc.strerror or exc
        raise UsageError("--out", f"cannot write {out!r}: {reason}", "check the folder's permissions") from None
    if console.json:
        console.record({
            "type": "summary", "verb": "export-c", "signatures": args.signatures, "out": out,
            "slots": slots, "bytes": len(text),
        })  # fmt: skip
    else:
        console.info(f"wrote {out}: {len(slots)} signature(s) (slots {', '.join(map(str, slots))}), {len(text)} bytes")
    return 0
