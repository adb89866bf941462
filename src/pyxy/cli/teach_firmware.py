"""``pyxy teach --firmware``: teach a slot as a real Pixy would, into a PixyMon ``.prm`` file.

Not a verb of its own: ``--firmware`` is an option of the ``teach`` verb
(:mod:`pyxy.cli.teach`), which imports this module and calls
:func:`teach_firmware` only when the option is given.

Data flow with ``--firmware``::

    IMAGE --read_image--> RGB --mosaic--> 640x400 Bayer --teach_frame--> 320x200 teach frame
    --roi X,Y,W,H | --point X,Y (image pixels, scaled to 320x200)
        --teach_region | teach_point (threshold: the file's "Signature teach threshold")-->
        FirmwareSignature (type: --color-code / --no-color-code, else kept from the slot)
    --out FILE.prm --read_prm (when it exists; every other key is kept; an --out that
        names JSON (.json) or holds it is refused: the output is the format its name says)
        --slot N = the signature, "Signature label N", "Signature N range" (--range,
          else the file's, else 3.0)--> write_prm (atomic)
    frame --pyxy.firmware.Pipeline--> the blocks Pixy would report --> stdout (text or --json)
        (on a terminal a status line says the firmware kernels may be compiling meanwhile)
    --preview PATH --> the image, grey where Pixy would see no colour of the signature
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from typing import Any

from pyxy.cli.console import Console, UsageError
from pyxy.cli.images import read_image, write_image
from pyxy.cli.outputs import check_out_file, check_out_path
from pyxy.cli.signature_files import file_signature_format
from pyxy.errors import PrmError, TeachError
from pyxy.firmware.convert import firmware_accepts
from pyxy.firmware.pipeline import Pipeline, mosaic, teach_frame
from pyxy.firmware.prm import PrmFile, read_prm, write_prm
from pyxy.firmware.signature import CL_MODEL_TYPE_COLORCODE, CL_NUM_SIGNATURES, FirmwareSignature, Params
from pyxy.firmware.teach import teach_point, teach_region

__all__ = ["teach_firmware"]


def _load_prm(path: str) -> PrmFile | None:
    """The .prm at ``path`` to teach into, or None for a new file; refuses a path that names or holds JSON."""
    check_out_file(path, "--out", "pixy.prm")
    stem = os.path.splitext(path)[0]
    if path.lower().endswith(".json"):  # write the format the extension names, or refuse
        raise UsageError(
            "--out",
            f"{path!r} names a pyxy JSON file, but --firmware teaches a PixyMon .prm signature",
            f"give --out {os.path.basename(stem)}.prm (then 'pyxy convert' turns it into JSON), or teach without "
            "--firmware",
        )
    if os.path.isfile(path) and file_signature_format(path, "--out") == "json":
        raise UsageError(
            "--out",
            f"{path!r} holds pyxy JSON signatures, not a PixyMon .prm",
            "give a .prm file, or teach without --firmware to add to it",
        )
    try:
        return read_prm(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise UsageError("--out", f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    except PrmError as exc:
        raise UsageError(
            "--out", f"cannot add to it: {exc}", "fix the file, or give a new file name; pyxy never overwrites it"
        ) from None


def _scaled_roi(roi: tuple[int, ...], width: int, height: int) -> tuple[int, int, int, int]:
    # Image pixels -> the 320x200 teaching frame (the box grows to whole teach pixels).
    x, y, w, h = roi
    sx, sy = 320 / width, 200 / height
    x0, y0 = max(0, math.floor(x * sx)), max(0, math.floor(y * sy))
    x1, y1 = min(320, math.ceil((x + w) * sx)), min(200, math.ceil((y + h) * sy))
    if x0 >= 320 or y0 >= 200 or x1 <= x0 or y1 <= y0:
        raise UsageError("--roi", f"{x},{y},{w},{h} is outside the {width}x{height} px image", "draw it on the object")
    return x0, y0, x1 - x0, y1 - y0


def _scaled_point(point: tuple[int, ...], width: int, height: int) -> tuple[int, int]:
    x, y = point
    if not (0 <= x < width and 0 <= y < height):
        raise UsageError("--point", f"{x},{y} is outside the {width}x{height} px image", "give a pixel on the object")
    return min(319, int(x * 320 / width)), min(199, int(y * 200 / height))


def _describe(sig: FirmwareSignature, slot_range: float) -> str:
    kind = " (colour code)" if sig.is_color_code else ""
    return (
        f"u {sig.u_min}..{sig.u_max} (mean {sig.u_mean}), v {sig.v_min}..{sig.v_max} (mean {sig.v_mean}), "
        f"colour #{sig.rgb:06x}, range {slot_range:g}{kind}"
    )


def teach_firmware(args: argparse.Namespace, console: Console) -> int:
    """``pyxy teach --firmware``: see the module docstring."""
    template = _load_prm(args.out)
    if args.preview is not None:
        check_out_path(args.preview, "--preview")
    frame = read_image(args.image, "IMAGE")
    rows, cols = frame.shape[:2]
    slot = args.signature
    params = template.params if template is not None else Params()
    if args.range is not None:
        ranges = list(params.signature_ranges)
        ranges[slot - 1] = args.range
        params = dataclasses.replace(params, signature_ranges=tuple(ranges))
    signatures = list(template.signatures) if template is not None else [FirmwareSignature.unset()] * 7
    labels = list(template.labels) if template is not None else [""] * CL_NUM_SIGNATURES
    old = signatures[slot - 1]
    if args.color_code is not None:  # --color-code / --no-color-code
        kind = CL_MODEL_TYPE_COLORCODE if args.color_code else 0
    else:
        kind = CL_MODEL_TYPE_COLORCODE if old.is_set and old.is_color_code else 0
    raw = teach_frame(mosaic(frame))
    region: tuple[int, ...]
    try:
        if args.roi is not None:
            flag, region = "--roi", _scaled_roi(args.roi, cols, rows)
            sig = teach_region(raw, region, type=kind)
        else:
            flag, region = "--point", _scaled_point(args.point, cols, rows)
            sig = teach_point(raw, region, params.teach_threshold, type=kind)
    except TeachError as exc:
        shown = ",".join(map(str, args.roi if args.roi is not None else args.point))
        raise UsageError(f"{flag} {shown}", str(exc), "choose a region on a bright, coloured object") from None
    signatures[slot - 1] = sig
    if args.label is not None:
        labels[slot - 1] = args.label
    try:
        write_prm(args.out, signatures, params, labels, template=template)
    except OSError as exc:
        folder = os.path.dirname(os.path.abspath(args.out))
        raise UsageError(
            "--out", f"cannot write in {folder!r}: {exc.strerror or exc}", "check the folder's permissions"
        ) from None

    console.status("loading Pixy's firmware kernels (compiled on first use: about 10 s, then cached) ...")
    try:
        blocks = Pipeline({slot: sig}, params).process(frame)
    finally:
        console.end_status()
    selected = firmware_accepts(frame.reshape(-1, 3), sig, params, slot).reshape(rows, cols)
    if args.preview is not None:
        from pyxy.cli.teach import highlight

        write_image(args.preview, highlight(frame, selected), "--preview")
    slot_range = params.signature_ranges[slot - 1]
    action = "replaced" if old.is_set else "added"
    share = float(selected.mean())
    if console.json:
        record: dict[str, Any] = {
            "type": "signature",
            "format": "prm",
            "slot": slot,
            "label": labels[slot - 1],
            "u_min": sig.u_min,
            "u_max": sig.u_max,
            "u_mean": sig.u_mean,
            "v_min": sig.v_min,
            "v_max": sig.v_max,
            "v_mean": sig.v_mean,
            "rgb": f"#{sig.rgb:06x}",
            "color_code": sig.is_color_code,
            "range": slot_range,
            "taught_from": flag[2:],
            "teach_frame_region": list(region),
            "action": action,
            "image": args.image,
            "width": cols,
            "height": rows,
            "selected_share": round(share, 6),
            "blocks": len(blocks),
            "largest_block": None if not len(blocks) else [blocks[0].x, blocks[0].y, blocks[0].width, blocks[0].height],
            "out": args.out,
            "preview": args.preview,
        }
        console.record(record)
    else:
        name = f" {labels[slot - 1]!r}" if labels[slot - 1] else ""
        console.result(f"signature {slot}{name} (Pixy firmware): {_describe(sig, slot_range)}")
        largest = ""
        if len(blocks):
            b = blocks[0]
            largest = f"; largest {b.width}x{b.height} at ({b.x}, {b.y}) in Pixy's 320x200 frame"
        console.result(
            f"Pixy would report {len(blocks)} block{'s' if len(blocks) != 1 else ''}{largest}; "
            f"{share:.1%} of the image has the signature's colours"
        )
    where = "updated" if template is not None else "created"
    console.info(f"{action} slot {slot} in {args.out} ({where}; other parameters kept)")
    if args.preview is not None:
        console.info(f"wrote {args.preview} ({cols}x{rows} px; the signature's colours in colour)")
    return 0
