"""Colour: the HSV definition, Pixy's bit-class tables and classification.

pyxy's hue, saturation and value are exactly OpenCV's 8-bit
``COLOR_RGB2HSV_FULL`` (each 0..255; hue has 256 levels around the circle),
reproduced in integer arithmetic with OpenCV's 12-bit division tables.

Data flow::

    SignatureSet --class_tables--> HClass, SClass, VClass (uint8[256] each;
        bit s-1 set where signature s accepts that level: the definition)
    SignatureSet --colour_table--> ColourTable: the same classes as one box
        per enabled slot (hue arc, saturation and value intervals), 7 bytes
        each, in slot order (see signature_boxes for why it is the same)
    frame --classify--> H x W uint8 signature image (0 = no signature):
        per row, exact HSV_FULL in vectorised integer and float arithmetic,
        then the first box that holds the pixel (_kernels.blobs)

The classification used to be a precomposed table over all 2**24 colours
(16 MB, built in about 0.4 s); a colourful photograph sent a good share of
its pixels to a cache miss there. The boxes take at most 49 bytes, and
the measured costs of the methods tried are in ``_kernels.blobs``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from pyxy._kernels import blobs as _kb
from pyxy._kernels import color as _kc
from pyxy._validate import check_channels, check_frame

if TYPE_CHECKING:
    from pyxy.signatures import SignatureSet

__all__ = ["BOX_FIELDS", "ColourTable", "class_tables", "classify", "colour_table", "hsv_full", "signature_boxes"]

Channels = Literal["rgb", "bgr"]


def _division_tables() -> tuple[np.ndarray, np.ndarray]:
    i = np.arange(256, dtype=np.float64)
    with np.errstate(divide="ignore"):
        sdiv = np.where(i > 0, np.round(255.0 * 4096.0 / i), 0)
        hdiv = np.where(i > 0, np.round(256.0 * 4096.0 / (6.0 * i)), 0)
    return sdiv.astype(np.int32), hdiv.astype(np.int32)


#: OpenCV's fixed-point division tables: S_DIV[i] = round(255 * 4096 / i),
#: H_DIV[i] = round(256 * 4096 / (6 i)), both 0 at i = 0.
S_DIV, H_DIV = _division_tables()

#: LOWEST_BIT[m] = number (1..8) of the lowest set bit of m, 0 for m = 0;
#: signatures above 7 never occur because tables only use bits 0..6.
LOWEST_BIT = np.zeros(256, np.uint8)
for _m in range(1, 256):
    LOWEST_BIT[_m] = (_m & -_m).bit_length()
LOWEST_BIT.setflags(write=False)
S_DIV.setflags(write=False)
H_DIV.setflags(write=False)


def class_tables(signatures: SignatureSet) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixy's bit-class tables ``(HClass, SClass, VClass)`` for a signature set.

    Each is ``uint8[256]``; bit ``s - 1`` of ``HClass[h]`` is set where
    signature ``s`` accepts hue level ``h`` (cyclically), and likewise for
    saturation and value, after each signature's ``range`` is applied
    (:meth:`Signature.effective_box`). Disabled signatures set no bits.
    """
    levels = np.arange(256)
    tables = [np.zeros(256, np.uint8) for _ in range(3)]
    for slot, sig in signatures.enabled_items():
        bit = np.uint8(1 << (slot - 1))
        (h_lo, h_hi), saturation, value = sig.effective_box()
        if h_lo <= h_hi:
            accept_h = (levels >= h_lo) & (levels <= h_hi)
        else:
            accept_h = (levels >= h_lo) | (levels <= h_hi)
        for table, accept in (
            (tables[0], accept_h),
            (tables[1], (levels >= saturation[0]) & (levels <= saturation[1])),
            (tables[2], (levels >= value[0]) & (levels <= value[1])),
        ):
            table[accept] |= bit
    return tables[0], tables[1], tables[2]


#: Columns of :attr:`ColourTable.boxes`: the signature's slot, then each
#: channel's lowest accepted level and span (highest - lowest, mod 256 for hue).
BOX_FIELDS = ("slot", "hue_min", "hue_span", "sat_min", "sat_span", "val_min", "val_span")


def signature_boxes(signatures: SignatureSet) -> np.ndarray:
    """The classification tables of ``signatures``: ``uint8[n, 7]`` boxes, one per enabled slot, lowest slot first.

    Row ``(slot, hue_min, hue_span, sat_min, sat_span, val_min, val_span)``
    accepts a pixel whose levels satisfy ``(h - hue_min) mod 256 <= hue_span``
    (a hue arc, wrapping through 0 when ``hue_min > hue_max``),
    ``(s - sat_min) mod 256 <= sat_span`` and ``(v - val_min) mod 256 <= val_span``
    (plain intervals, as ``sat_min <= sat_max``). This is exactly bit
    ``slot - 1`` of :func:`class_tables` in all three tables, and because the
    rows are in slot order, the first row that accepts a pixel is the lowest
    set bit of ``HClass[h] & SClass[s] & VClass[v]``.
    """
    rows = []
    for slot, sig in signatures.enabled_items():
        (h_lo, h_hi), (s_lo, s_hi), (v_lo, v_hi) = sig.effective_box()
        if s_lo > s_hi or v_lo > v_hi:  # an empty box accepts nothing
            continue
        rows.append((slot, h_lo, (h_hi - h_lo) % 256, s_lo, s_hi - s_lo, v_lo, v_hi - v_lo))
    boxes = np.array(sorted(rows), np.uint8).reshape(len(rows), len(BOX_FIELDS))
    boxes.setflags(write=False)
    return boxes


@dataclass(frozen=True, eq=False)
class ColourTable:
    """What the kernels classify pixels with, for one signature set and channel order.

    ``boxes`` is :func:`signature_boxes`: at most seven rows of seven bytes.
    A pixel's exact HSV_FULL levels are computed in the kernel (vectorised,
    one row at a time) and tested against the boxes in slot order, so the
    whole working set is these bytes and a few row buffers: nothing that a
    colourful photograph could push out of the cache. Read-only.
    """

    channels: Channels
    boxes: np.ndarray

    @property
    def nbytes(self) -> int:
        """Bytes of classification tables (the boxes)."""
        return int(self.boxes.nbytes)


def colour_table(signatures: SignatureSet, channels: Channels = "rgb") -> ColourTable:
    """The :class:`ColourTable` of ``signatures`` for frames in ``channels`` order (microseconds to build)."""
    return ColourTable(check_channels(channels), signature_boxes(signatures))


def classify(frame: np.ndarray, signatures: SignatureSet, *, channels: Channels = "rgb") -> np.ndarray:
    """The signature image of ``frame``: H x W ``uint8``, 0 where no signature accepts.

    Parameters
    ----------
    frame:
        H x W x 3 ``uint8`` image in ``channels`` order (any strides).
    signatures:
        The :class:`~pyxy.SignatureSet` (or a mapping ``{slot: Signature}``).
    channels:
        ``"rgb"`` (default) or ``"bgr"`` for OpenCV frames.

    A pixel gets the lowest-numbered signature whose hue, saturation and
    value ranges all contain its HSV_FULL levels.
    """
    from pyxy.signatures import as_signature_set

    sigs = as_signature_set(signatures)
    frame = check_frame(frame)
    table = colour_table(sigs, channels)
    out = np.empty(frame.shape[:2], np.uint8)
    if out.size:
        _kb.classify_frame(frame, table.boxes, table.channels == "bgr", out)
    return out


def hsv_full(frame: np.ndarray, *, channels: Channels = "rgb") -> np.ndarray:
    """Exact OpenCV 8-bit HSV_FULL of ``frame`` (H x W x 3 ``uint8``, planes H, S, V)."""
    channels = check_channels(channels)
    frame = check_frame(frame)
    out = np.empty(frame.shape, np.uint8)
    if out.size:
        _kc.hsv_full_image(frame, channels == "bgr", S_DIV, H_DIV, out)
    return out
