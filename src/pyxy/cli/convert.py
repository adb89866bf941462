"""The ``pyxy convert`` verb: signatures between pyxy JSON and PixyMon ``.prm`` files, both ways.

Data flow::

    OUTPUT --check_out_file--> refused first (unwritable, a folder, ...); its extension
        names the format to write: .json (pyxy) or .prm (PixyMon); anything else is refused
    INPUT --read_signature_file (the content decides: XML is a .prm, JSON is pyxy's)-->
        the same format as OUTPUT's: refused (nothing to convert)
        .prm --hs_from_prm (pyxy.firmware.to_hs_signature, per set slot, with the
               slot's "Signature N range"; labels and colour-code flags kept)-->
             SignatureSet --save (atomic)--> OUTPUT.json
        JSON --pyxy.firmware.from_hs_signature (per enabled slot, under the parameters
               of OUTPUT when it is a .prm already, else the firmware defaults)-->
             FirmwareSignature x 7 --write_prm (atomic; OUTPUT's other keys kept)--> OUTPUT.prm
    per slot, both signatures checked on a grid of 64**3 colours:
        share of the source's colours the result accepts, and how many more it accepts
        --> stdout (a line per slot, or --json records); stderr: what was written

The two formats describe colour differently (a hue, saturation and value box;
a brightness-normalised (u, v) box), so a conversion is approximate: to JSON
the result accepts every colour Pixy reports for the slot, and usually more;
to ``.prm`` all but the few colours the firmware's table cells or brightness
floor cannot represent. The figures printed say how close each slot came.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

import numpy as np

from pyxy.cli.console import Console, UsageError
from pyxy.cli.core import verb
from pyxy.cli.outputs import check_out_file
from pyxy.cli.signature_files import SignatureFile, hs_from_prm, read_signature_file

__all__ = ["convert_verb"]

_FORMATS = {".json": "json", ".prm": "prm"}
_NAMES = {"json": "pyxy JSON", "prm": "a PixyMon .prm"}


def _convert_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "input", metavar="INPUT", help="signature file to read: pyxy JSON or a PixyMon .prm (told apart by content)"
    )
    parser.add_argument(
        "output", metavar="OUTPUT",
        help="file to write; its extension names the format: .json (pyxy) or .prm (PixyMon; an existing .prm "
        "keeps its other parameters, and its signature ranges apply)",
    )  # fmt: skip


def _output_format(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in _FORMATS:
        stem = os.path.splitext(os.path.basename(path))[0] or "sigs"
        raise UsageError(
            "OUTPUT",
            f"{path!r} does not name a format by its extension",
            f"end it in .json for pyxy JSON or .prm for PixyMon, e.g. {stem}.json",
        )
    return _FORMATS[ext]


def _coverage(source: np.ndarray, result: np.ndarray) -> tuple[float, float]:
    """(share of the source's colours the result accepts, result's colours / source's colours)."""
    n = max(int(source.sum()), 1)
    return float((source & result).sum()) / n, float(result.sum()) / n


def _describe_hs(sig: Any) -> str:
    (h0, h1), (s0, s1), (v0, v1) = sig.effective_box()
    code = ", colour code" if sig.color_code else ""
    return f"hue {h0}..{h1}, saturation {s0}..{s1}, value {v0}..{v1}{code}"


def _describe_fw(sig: Any, slot_range: float) -> str:
    code = ", colour code" if sig.is_color_code else ""
    return f"u {sig.u_min}..{sig.u_max}, v {sig.v_min}..{sig.v_max}, range {slot_range:g}{code}"


def _to_json(loaded: SignatureFile, out: str, console: Console) -> list[dict[str, Any]]:
    from pyxy.firmware.convert import colour_grid, firmware_accepts, hs_accepts

    assert loaded.prm is not None
    prm = loaded.prm
    sigs = hs_from_prm(prm, console, loaded.name)
    grid = colour_grid()
    rows = []
    for slot, sig in sigs.items():
        fw = prm.signatures[slot - 1]
        kept, ratio = _coverage(firmware_accepts(grid, fw, prm.params, slot), hs_accepts(grid, sig))
        rows.append({
            "slot": slot, "label": sig.label,
            "from": _describe_fw(fw, prm.params.signature_ranges[slot - 1]), "to": _describe_hs(sig),
            "kept": kept, "ratio": ratio,
        })  # fmt: skip
    try:
        sigs.save(out)
    except OSError as exc:
        raise UsageError("OUTPUT", f"cannot write {out!r}: {exc.strerror or exc}", "check the folder") from None
    return rows


def _template(out: str) -> Any:
    """The .prm already at ``out`` (its other keys and ranges are kept), or None."""
    from pyxy.errors import PrmError
    from pyxy.firmware.prm import read_prm

    if not os.path.exists(out):
        return None
    try:
        return read_prm(out)
    except OSError as exc:
        raise UsageError("OUTPUT", f"cannot read {out!r}: {exc.strerror or exc}", None) from None
    except PrmError as exc:
        raise UsageError(
            "OUTPUT",
            f"{out!r} exists and is not a PixyMon parameter file ({exc})",
            "give a new file name; pyxy never overwrites it",
        ) from None


def _to_prm(loaded: SignatureFile, out: str, console: Console) -> list[dict[str, Any]]:
    from pyxy.errors import SignatureError
    from pyxy.firmware.convert import colour_grid, firmware_accepts, from_hs_signature, hs_accepts
    from pyxy.firmware.prm import write_prm
    from pyxy.firmware.signature import CL_NUM_SIGNATURES, FirmwareSignature, Params

    assert loaded.hs is not None
    template = _template(out)
    params = template.params if template is not None else Params()
    signatures = [FirmwareSignature.unset()] * CL_NUM_SIGNATURES
    labels = [""] * CL_NUM_SIGNATURES
    grid = colour_grid()
    rows = []
    skipped = [slot for slot in loaded.hs if not loaded.hs.is_enabled(slot)]
    if skipped:
        console.info(f"disabled slots not written (a .prm has no 'enabled'): {', '.join(map(str, skipped))}")
    for slot, sig in loaded.hs.enabled_items():
        try:
            fw = from_hs_signature(sig, params, slot=slot)
        except SignatureError as exc:
            console.warn(f"{loaded.name}: slot {slot} skipped: {exc}")
            continue
        signatures[slot - 1], labels[slot - 1] = fw, sig.label
        kept, ratio = _coverage(hs_accepts(grid, sig), firmware_accepts(grid, fw, params, slot))
        rows.append({
            "slot": slot, "label": sig.label,
            "from": _describe_hs(sig), "to": _describe_fw(fw, params.signature_ranges[slot - 1]),
            "kept": kept, "ratio": ratio,
        })  # fmt: skip
    if not rows:
        raise UsageError("INPUT", f"no signature of {loaded.name!r} converts to a firmware signature", "re-teach it")
    try:
        write_prm(out, signatures, params, labels, template=template)
    except OSError as exc:
        raise UsageError("OUTPUT", f"cannot write {out!r}: {exc.strerror or exc}", "check the folder") from None
    return rows


@verb(
    "convert",
    description=(
        "Convert a signature file between pyxy's JSON (hue, saturation and value boxes, what 'pyxy teach' "
        "writes) and PixyMon's .prm (the firmware's (u, v) boxes, what a real Pixy and 'pyxy teach --firmware' "
        "use). The input's format is read from its content, the output's from its extension. The two describe "
        "colour differently, so the result is approximate: for each slot the share of the source's colours it "
        "keeps, and how many more it accepts, are printed. Converting into an existing .prm keeps its other "
        "parameters (camera, servo, ranges)."
    ),
    examples=(
        "pyxy convert pixy.prm sigs.json",
        "pyxy convert sigs.json pixy.prm",
        "pyxy convert sigs.json exported_from_pixymon.prm --json",
    ),
    arguments=_convert_arguments,
)
def convert_verb(args: argparse.Namespace, console: Console) -> int:
    """The ``convert`` verb (see the module docstring)."""
    out: str = args.output
    check_out_file(out, "OUTPUT", "sigs.json")
    target = _output_format(out)
    if os.path.exists(out) and os.path.exists(args.input) and os.path.samefile(args.input, out):
        raise UsageError("OUTPUT", "is the input file itself", "give another file name")
    loaded = read_signature_file(args.input, "INPUT", console=console)
    if loaded.format == target:
        other = "prm" if target == "json" else "json"
        raise UsageError(
            "INPUT",
            f"{args.input!r} is {_NAMES[target]} already, and so is {out!r}: nothing to convert",
            f"give OUTPUT a .{other} name to convert it to {_NAMES[other]}",
        )
    rows = _to_json(loaded, out, console) if target == "json" else _to_prm(loaded, out, console)
    if console.json:
        for row in rows:
            console.record({
                "type": "signature", "slot": row["slot"], "label": row["label"], "from": row["from"],
                "to": row["to"], "kept_share": round(row["kept"], 4), "accepts_ratio": round(row["ratio"], 3),
            })  # fmt: skip
        console.record({
            "type": "summary", "verb": "convert", "input": args.input, "input_format": loaded.format,
            "output": out, "output_format": target, "slots": [row["slot"] for row in rows],
        })  # fmt: skip
    else:
        for row in rows:
            name = f" {row['label']!r}" if row["label"] else ""
            console.result(f"slot {row['slot']}{name}: {row['from']} -> {row['to']}")
            console.result(
                f"  accepts {row['kept']:.1%} of the colours the source accepts, and {row['ratio']:.2f}x as many "
                "colours in all (on a grid of 64**3 colours)"
            )
    console.info(
        f"wrote {out} ({_NAMES[target]}, {len(rows)} signature{'s' if len(rows) != 1 else ''}, slots "
        f"{', '.join(str(row['slot']) for row in rows)}); the conversion is approximate, see the figures above"
    )
    return 0
