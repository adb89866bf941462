"""Blocks drawn on an image, in their signatures' colours: for the command line and the studio alike.

Data flow::

    SignatureSet | SignatureNames (anything with label / colour / in, e.g. a loaded .prm)
        --signature_colour | block_colour--> RGB of a signature (the centre of its hue range, fully saturated)
        --block_label--> "suit", "sig3", or for a colour code "0o123 30deg"
    RGB image + Blocks --draw_blocks (cv2.rectangle, cv2.putText on a copy)--> RGB image

A library module: it imports nothing from the command line; the verbs and
:mod:`pyxy.studio` both import it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np

from pyxy.signatures import SignatureSet

if TYPE_CHECKING:
    from pyxy.blocks import Block

__all__ = ["SignatureNames", "block_colour", "block_label", "draw_blocks", "is_color_code", "signature_colour"]


class SignatureNames(Protocol):
    """Signatures that are not a :class:`~pyxy.SignatureSet` but can name and colour their slots (a ``.prm``'s)."""

    def __contains__(self, slot: object) -> bool: ...

    def label(self, slot: int) -> str:
        """The slot's label, ``"sig<slot>"`` when it has none."""
        ...

    def colour(self, slot: int) -> tuple[int, int, int]:
        """An RGB colour to draw the slot's blocks in (a colour code: its first member's)."""
        ...


def is_color_code(signature: int) -> bool:
    """Whether a block's signature is a colour-code number (two or more octal digits) rather than a slot 1..7."""
    return signature > 7


def signature_colour(sigs: SignatureSet, slot: int) -> tuple[int, int, int]:
    """A fully saturated RGB colour at the centre of the signature's hue range."""
    import cv2

    lo, hi = sigs[slot].hue
    span = (hi - lo) % 256
    centre = (lo + span // 2) % 256
    hsv = np.array([[[centre, 255, 255]]], np.uint8)
    r, g, b = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB_FULL)[0, 0]
    return int(r), int(g), int(b)


def block_colour(sigs: SignatureSet | SignatureNames, signature: int) -> tuple[int, int, int]:
    """The colour a block is drawn in: its signature's (a colour code: its first member's), else white."""
    if not isinstance(sigs, SignatureSet):
        return sigs.colour(signature)
    slot = int(f"{signature:o}"[0]) if is_color_code(signature) else signature
    return signature_colour(sigs, slot) if slot in sigs else (255, 255, 255)


def block_label(sigs: SignatureSet | SignatureNames, block: Block) -> str:
    """A block's name: its signature's label (or ``sigN``); a colour code as ``0o123 30deg``, octal and angle."""
    if is_color_code(block.signature):
        return f"{block.signature:#o} {block.angle}deg"
    return sigs.label(block.signature) if block.signature in sigs else f"sig{block.signature}"


def draw_blocks(rgb: np.ndarray, blocks: Sequence[Block], sigs: SignatureSet | SignatureNames) -> np.ndarray:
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
