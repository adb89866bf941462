"""The ``pyxy teach`` verb: teach one signature slot from a sample image.

Data flow::

    IMAGE --read_image--> RGB frame
    --roi X,Y,W,H | --point X,Y --pyxy.teach.teach(report=True)--> Signature
        (label, range; narrowed against the rest of the image unless
        --no-negatives), the shares of the region and of the rest it selects,
        the largest block against the region, advice (warnings on stderr)
    --out FILE --check_out_file (before anything else: a writable folder, not a folder)
        --SignatureSet.load (a new set if the file is missing; a PixyMon .prm, by its
          content, is refused: --firmware teaches into one, see pyxy.cli.teach_firmware)
        --slot N = the signature, enabled; --color-code / --no-color-code marks it
          a colour-code signature or not--> SignatureSet.save (atomic)
    frame --classify with the new signature--> share of the image selected,
        Pipeline --> blocks found                 --> stdout (text or --json)
    --preview PATH --> the image, dimmed to grey where the signature selects
        nothing, with the sample region outlined   --> PNG (atomic)

Re-teaching a slot keeps its label unless ``--label`` gives a new one, and
keeps its colour-code flag unless ``--color-code`` or ``--no-color-code``
says otherwise; the slot is enabled, because teaching it means it is wanted.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import replace
from typing import Any

import numpy as np

from pyxy.cli.console import Console, UsageError
from pyxy.cli.core import verb
from pyxy.cli.images import read_image, write_image
from pyxy.cli.options import add_rules_option
from pyxy.cli.outputs import check_out_file, check_out_path
from pyxy.cli.signature_files import file_signature_format
from pyxy.errors import SignatureError, TeachError
from pyxy.signatures import MAX_RANGE, MAX_SIGNATURES, Signature, SignatureSet

__all__ = ["highlight", "teach_hs", "teach_verb"]


def _int_list(text: str, n: int, form: str) -> tuple[int, ...]:
    parts = [p.strip() for p in text.split(",")]
    try:
        values = tuple(int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {form} ({n} integers, comma-separated), got {text!r}") from None
    if len(values) != n:
        raise argparse.ArgumentTypeError(f"must be {form} ({n} integers, comma-separated), got {text!r}")
    return values


def _roi(text: str) -> tuple[int, ...]:
    values = _int_list(text, 4, "X,Y,W,H")
    if values[2] <= 0 or values[3] <= 0:
        raise argparse.ArgumentTypeError(f"width and height must be > 0, got {text!r}")
    return values


def _point(text: str) -> tuple[int, ...]:
    return _int_list(text, 2, "X,Y")


def _slot(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= MAX_SIGNATURES:
        raise argparse.ArgumentTypeError(f"must be a signature slot 1..{MAX_SIGNATURES}, got {text!r}")
    return value


def _range(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value <= MAX_RANGE:  # also refuses NaN
        raise argparse.ArgumentTypeError(f"must be a number in (0, {MAX_RANGE:g}], got {text!r}")
    return value


def _teach_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("image", metavar="IMAGE", help="sample image with the object (PNG, JPEG, ...)")
    where = parser.add_argument_group("sample region (one is required)").add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--roi", type=_roi, metavar="X,Y,W,H",
        help="a box on the object, in pixels from the top-left corner (best drawn inside the object)",
    )  # fmt: skip
    where.add_argument(
        "--point", type=_point, metavar="X,Y",
        help="a pixel on the object: the region grows over similar colour up to the object's edge (button teach)",
    )  # fmt: skip
    parser.add_argument(
        "--out", metavar="FILE", required=True,
        help="signature set file to add the signature to (created if missing; other slots are kept)",
    )  # fmt: skip
    parser.add_argument(
        "--signature",
        type=_slot,
        default=1,
        metavar="N",
        help=f"slot 1..{MAX_SIGNATURES} to add or replace (default 1)",
    )
    parser.add_argument(
        "--label", metavar="NAME", default=None, help="name of the signature (default: keep the slot's)"
    )
    parser.add_argument(
        "--range", type=_range, default=1.0, metavar="R",
        help="Pixy's signature range: 1.0 as taught (default), larger finds more, smaller less",
    )  # fmt: skip
    parser.add_argument(
        "--color-code", action=argparse.BooleanOptionalAction, default=None,
        help="mark the slot as a colour-code signature (its patches next to other colour-code patches are "
        "reported as one block, numbered in octal, with an angle: 'pyxy track --color-codes'); "
        "--no-color-code unmarks it (default: keep the slot's)",
    )  # fmt: skip
    parser.add_argument(
        "--negatives", action=argparse.BooleanOptionalAction, default=True,
        help="use the pixels that are not the object to narrow the signature when the box learnt from the "
        "region selects more than 2%% of them (default); --no-negatives learns from the region alone, as PixyMon",
    )  # fmt: skip
    parser.add_argument(
        "--preview", metavar="PATH", default=None,
        help="also write the image with the selected pixels in colour and the rest dimmed to grey (.png, ...)",
    )  # fmt: skip
    add_rules_option(parser)  # for the blocks reported with the new signature
    parser.add_argument(
        "--firmware",
        action="store_true",
        help=(
            "teach as a real Pixy (firmware 2.0.19) would and write the slot into a PixyMon .prm file "
            "(--out FILE.prm, created or updated; its other parameters are kept); --range then sets "
            '"Signature N range" (default: the file\'s, else 3.0)'
        ),
    )
    parser.set_defaults(range=None)  # so that a given --range can be told from the default


def _load_or_new(path: str) -> tuple[SignatureSet, bool]:
    """The set in ``path`` and True, or an empty set and False when the file does not exist."""
    check_out_file(path, "--out", "sigs.json")
    if os.path.isfile(path) and file_signature_format(path, "--out") == "prm":
        raise UsageError(
            "--out",
            f"{path!r} is a PixyMon .prm (XML), not a pyxy JSON signature file",
            "add --firmware to teach into it as Pixy does, or give a .json file ('pyxy convert' makes one from it)",
        )
    try:
        return SignatureSet.load(path), True
    except FileNotFoundError:
        return SignatureSet(), False
    except OSError as exc:
        raise UsageError("--out", f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    except SignatureError as exc:
        raise UsageError(
            "--out", f"cannot add to it: {exc}", "fix the file, or give a new file name; pyxy never overwrites it"
        ) from None


def highlight(rgb: np.ndarray, selected: np.ndarray, region: np.ndarray | None = None) -> np.ndarray:
    """A preview: ``selected`` pixels in their colour, the rest dimmed grey, ``region`` outlined.

    Parameters
    ----------
    rgb:
        H x W x 3 ``uint8`` RGB image.
    selected:
        H x W ``bool``: the pixels a signature accepts.
    region:
        H x W ``bool``: the sample region, outlined in white on black.
    """
    import cv2

    grey = cv2.cvtColor(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), cv2.COLOR_GRAY2RGB)
    dim = (grey.astype(np.uint16) * 2 // 5).astype(np.uint8)
    out = np.where(selected[..., None], rgb, dim)
    out = np.ascontiguousarray(out)
    if region is not None and region.any():
        contours, _ = cv2.findContours(region.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, (0, 0, 0), 3)
        cv2.drawContours(out, contours, -1, (255, 255, 255), 1)
    return out


def _describe(sig: Signature) -> str:
    (h_lo, h_hi), (s_lo, s_hi), (v_lo, v_hi) = sig.hue, sig.saturation, sig.value
    wraps = " (wraps through 0)" if sig.wraps else ""
    text = f"hue {h_lo}..{h_hi}{wraps}, saturation {s_lo}..{s_hi}, value {v_lo}..{v_hi}, range {sig.range}"
    if sig.range != 1.0:
        (eh_lo, eh_hi), (es_lo, es_hi), _ = sig.effective_box()
        text += f" (tracks hue {eh_lo}..{eh_hi}, saturation {es_lo}..{es_hi})"
    return text


@verb(
    "teach",
    description=(
        "Pick hue and saturation thresholds from an object's pixels, as Pixy does when it is shown an object, "
        "and store them in slot N of a signature set file (created if missing; other slots are kept). "
        "--roi takes a box on the object; --point takes one pixel and grows the region over the object's colour "
        "up to its edge, like Pixy's button teach. Prints the signature and how much of the image it selects. "
        "Grey, black and white cannot be taught (Pixy cannot either). With --firmware, the slot is taught as a "
        "real Pixy (firmware 2.0.19) teaches it and written into a PixyMon .prm file."
    ),
    examples=(
        "pyxy teach ball.png --point 160,100 --out sigs.json",
        "pyxy teach ball.png --roi 140,80,40,40 --signature 2 --label ball --out sigs.json",
        "pyxy teach desk.jpg --point 320,240 --range 1.5 --out sigs.json --preview selected.png",
        "pyxy teach ball.png --point 160,100 --out sigs.json --json",
        "pyxy teach tag.png --roi 10,10,20,20 --signature 1 --color-code --out tags.json",
        "pyxy teach ball.png --point 160,100 --firmware --out pixy.prm --label ball",
    ),
    arguments=_teach_arguments,
)
def teach_verb(args: argparse.Namespace, console: Console) -> int:
    """The ``teach`` verb: HS signatures into pyxy JSON, or with ``--firmware`` Pixy's into a ``.prm``."""
    if args.firmware:
        from pyxy.cli.teach_firmware import teach_firmware  # the firmware pipeline, loaded only when asked for

        return teach_firmware(args, console)
    if args.out.lower().endswith(".prm"):
        raise UsageError("--out", f"{args.out!r} is a PixyMon parameter file", "add --firmware to write a .prm")
    if args.range is None:
        args.range = 1.0  # the HS teach's own default
    return teach_hs(args, console)


def teach_hs(args: argparse.Namespace, console: Console) -> int:
    """``pyxy teach`` without ``--firmware`` (see the module docstring)."""
    from pyxy.color import classify
    from pyxy.pipeline import Pipeline
    from pyxy.teach import teach

    sigs, existed = _load_or_new(args.out)
    if args.preview is not None:
        check_out_path(args.preview, "--preview")
    frame = read_image(args.image, "IMAGE")
    rows, cols = frame.shape[:2]
    slot = args.signature
    old = sigs.get(slot)
    label = args.label if args.label is not None else (old.label if old is not None else "")
    flag, region_arg = ("--roi", {"roi": args.roi}) if args.roi is not None else ("--point", {"point": args.point})
    try:
        taught = teach(frame, **region_arg, range=args.range, label=label, discriminate=args.negatives, report=True)
    except TeachError as exc:
        shown = ",".join(map(str, args.roi if args.roi is not None else args.point))
        raise UsageError(
            f"{flag} {shown}", str(exc), f"the image is {cols}x{rows} px; choose a region on a coloured object"
        ) from None
    sig, region = taught.signature, taught.region
    color_code = args.color_code if args.color_code is not None else (old is not None and old.color_code)
    if color_code:
        sig = replace(sig, color_code=True)
    sigs[slot] = sig
    sigs.enable(slot)
    try:
        sigs.save(args.out)
    except OSError as exc:
        folder = os.path.dirname(os.path.abspath(args.out))
        raise UsageError(
            "--out", f"cannot write in {folder!r}: {exc.strerror or exc}", "check the folder's permissions"
        ) from None

    single = SignatureSet({slot: sig})
    selected = classify(frame, single) == slot
    n_selected = int(np.count_nonzero(selected))
    n_sample = int(np.count_nonzero(region))
    # color_codes="disabled": a colour-code signature alone still shows its patches as blocks
    blocks = Pipeline(single, max_blocks=None, rules=args.rules, color_codes="disabled").process(frame)
    if args.preview is not None:
        write_image(args.preview, highlight(frame, selected, region), "--preview")

    action = "replaced" if old is not None else "added"
    share = n_selected / (rows * cols)
    if console.json:
        record: dict[str, Any] = {
            "type": "signature",
            "slot": slot,
            "label": sig.label,
            "hue": list(sig.hue),
            "saturation": list(sig.saturation),
            "value": list(sig.value),
            "range": sig.range,
            "wraps": sig.wraps,
            "color_code": sig.color_code,
            "action": action,
            "image": args.image,
            "width": cols,
            "height": rows,
            "sample_px": n_sample,
            "selected_px": n_selected,
            "selected_share": round(share, 6),
            "colour": taught.colour,
            "region_share": round(taught.region_share, 6),
            "rest_share": round(taught.rest_share, 6),
            "rest_is": taught.negatives,
            "largest_block_ratio": None if taught.largest_block_ratio is None else round(taught.largest_block_ratio, 3),
            "narrowed": taught.narrowed,
            "notes": list(taught.notes),
            "blocks": len(blocks),
            "largest_block": None if not len(blocks) else list(blocks[0].bbox),
            "out": args.out,
            "preview": args.preview,
        }
        console.record(record)
    else:
        name = f" {sig.label!r}" if sig.label else ""
        console.result(f"signature {slot}{name}: {taught.colour}, {_describe(sig)}")
        how = "narrowed to reject the rest of the image" if taught.narrowed else "taught from the region"
        console.result(f"{taught.summary()} ({how})")
        largest = ""
        if len(blocks):
            b = blocks[0]
            largest = f"; largest block {b.width}x{b.height} px at ({b.x}, {b.y}), {b.area} px"
        console.result(
            f"selects {share:.1%} of the {cols}x{rows} px image ({n_selected} px) in {len(blocks)} "
            f"block{'s' if len(blocks) != 1 else ''}{largest}; taught from {n_sample} px ({flag[2:]})"
        )
    for note in taught.notes:
        console.warn(note)
    where = "updated" if existed else "created"
    console.info(f"{action} slot {slot} in {args.out} ({where}; slots {', '.join(map(str, sigs))})")
    if args.preview is not None:
        console.info(f"wrote {args.preview} ({cols}x{rows} px; selected pixels in colour)")
    return 0
