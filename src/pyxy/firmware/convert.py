"""Approximate conversions between pyxy's HS signatures and the firmware's (u, v) signatures.

The two describe colour differently: a :class:`pyxy.Signature` is a box in
OpenCV's hue, saturation and value; a :class:`FirmwareSignature` is a box in
brightness-normalised chroma ``u = (R-G)/(R+G+B)``, ``v = (B-G)/(R+G+B)``
(scaled by 2**15), widened by "Signature N range" and cut off below "Min
brightness". Neither box maps onto the other exactly, so both conversions
go through colours:

Data flow::

    every colour of a grid (r, g, b in 2, 6, ..., 254: 64**3 colours)
    to_hs_signature(fw):   colours Pixy reports for fw (uniform patches: the
                           LUT cell and the exact check, :func:`firmware_accepts`)
                           --> HSV_FULL --> the smallest hue arc holding all
                           their hues, their saturation and value ranges
                           --> Signature
    from_hs_signature(hs): colours hs accepts and Pixy can see (bright enough)
                           --> normalised (u, v) --> the smallest box holding
                           them, shrunk about its middle by "Signature N range"
                           so that Pixy's runtime box is that box --> FirmwareSignature

What is guaranteed (and tested): every grid colour the source accepts is
accepted by the result (to_hs_signature), or all but the few the firmware's
LUT cells or brightness floor cannot represent (from_hs_signature). What is
not: the result usually accepts more colours than the source, since one
space's box is a curved region in the other.
"""

from __future__ import annotations

import numpy as np

from pyxy._validate import check_int, describe
from pyxy.errors import ParameterTypeError, SignatureError
from pyxy.firmware._cmath import c_div
from pyxy.firmware.lut import build_lut, lut_index
from pyxy.firmware.signature import (
    CL_LUT_ENTRY_SCALE,
    CL_MODEL_TYPE_COLORCODE,
    CL_NUM_SIGNATURES,
    FirmwareSignature,
    Params,
    runtime_boxes,
)
from pyxy.signatures import Signature

__all__ = ["colour_grid", "firmware_accepts", "from_hs_signature", "hs_accepts", "to_hs_signature"]


def colour_grid(step: int = 4) -> np.ndarray:
    """``uint8[n, 3]`` RGB colours: every channel at ``step/2, 3*step/2, ...`` (64**3 colours for step 4)."""
    levels = np.arange(step // 2, 256, step, dtype=np.uint8)
    r, g, b = np.meshgrid(levels, levels, levels, indexing="ij")
    return np.stack([r.ravel(), g.ravel(), b.ravel()], axis=1)


def _check_params(params: Params | None) -> Params:
    if params is None:
        return Params()
    if not isinstance(params, Params):
        raise ParameterTypeError(f"params must be a pyxy.firmware.Params, got {describe(params)}")
    return params


def _check_slot(slot: int) -> int:
    return check_int(slot, "slot", minimum=1, maximum=CL_NUM_SIGNATURES, error=SignatureError)


def firmware_accepts(
    colours: np.ndarray, signature: FirmwareSignature, params: Params | None = None, slot: int = 1
) -> np.ndarray:
    """Whether Pixy reports a uniform patch of each colour as ``signature`` (alone in ``slot``).

    A patch of one colour gives every quad R = r, both greens g, B = b, so a
    Qval carries u = 2(r-g), v = 2(b-g), y = 2(r+g+b): the colour is
    reported when its LUT cell belongs to the slot and that Qval passes the
    exact check (normalised u, v strictly inside the runtime box, y at
    least the brightness floor).

    Parameters
    ----------
    colours:
        ``uint8[n, 3]`` RGB.
    """
    params = _check_params(params)
    slot = _check_slot(slot)
    sigs = {slot: signature}
    lut = build_lut(sigs, params)
    u_min, u_max, v_min, v_max = runtime_boxes(sigs, params)[slot - 1]
    rgb = np.asarray(colours, dtype=np.int64)
    r, g, b = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    y = 2 * (r + g + b)
    safe = np.maximum(y, 1)
    u = c_div((2 * (r - g)) << CL_LUT_ENTRY_SCALE, safe)
    v = c_div((2 * (b - g)) << CL_LUT_ENTRY_SCALE, safe)
    in_cell = lut[lut_index(r - g, b - g)] == slot
    exact = (u_min < u) & (u < u_max) & (v_min < v) & (v < v_max) & (safe >= params.min_brightness_level)
    return np.asarray(in_cell & exact)


def _hsv(colours: np.ndarray) -> np.ndarray:
    import cv2

    image = np.ascontiguousarray(colours, dtype=np.uint8).reshape(1, -1, 3)
    return cv2.cvtColor(image, cv2.COLOR_RGB2HSV_FULL).reshape(-1, 3)


def hs_accepts(colours: np.ndarray, signature: Signature) -> np.ndarray:
    """Whether the HS ``signature`` accepts each ``uint8[n, 3]`` RGB colour (its range applied)."""
    if not isinstance(signature, Signature):
        raise SignatureError(f"signature must be a pyxy.Signature, got {describe(signature)}")
    hsv = _hsv(colours).astype(np.int64)
    (h_lo, h_hi), (s_lo, s_hi), (v_lo, v_hi) = signature.effective_box()
    h = hsv[:, 0]
    hue = (h >= h_lo) & (h <= h_hi) if h_lo <= h_hi else (h >= h_lo) | (h <= h_hi)
    return np.asarray(hue & (hsv[:, 1] >= s_lo) & (hsv[:, 1] <= s_hi) & (hsv[:, 2] >= v_lo) & (hsv[:, 2] <= v_hi))


def _hue_arc(hues: np.ndarray) -> tuple[int, int]:
    # The smallest arc of the 256-level hue circle holding every hue: the
    # complement of the widest gap between neighbouring hues.
    levels = np.unique(np.asarray(hues, dtype=np.int64))
    if len(levels) == 1:
        return int(levels[0]), int(levels[0])
    gaps = np.diff(np.concatenate([levels, levels[:1] + 256]))
    widest = int(np.argmax(gaps))
    if gaps[widest] <= 1:
        return 0, 255
    return int(levels[(widest + 1) % len(levels)]), int(levels[widest])


def to_hs_signature(
    signature: FirmwareSignature,
    params: Params | None = None,
    *,
    slot: int = 1,
    label: str = "",
    step: int = 4,
) -> Signature:
    """An HS :class:`pyxy.Signature` accepting every colour Pixy reports for ``signature``.

    Parameters
    ----------
    signature:
        The firmware signature.
    params:
        Its range, multiplier and brightness floor (``Params()`` by default);
        the result has range 1.0 and the box those produce.
    slot:
        Which "Signature N range" of ``params`` applies.
    label:
        The result's label.
    step:
        Spacing of the colour grid sampled (4: 64**3 colours).

    Raises
    ------
    SignatureError
        Pixy reports no colour of the grid for ``signature`` (an unset or
        empty signature).
    """
    params = _check_params(params)
    slot = _check_slot(slot)
    colours = colour_grid(step)
    accepted = colours[firmware_accepts(colours, signature, params, slot)]
    if not len(accepted):
        raise SignatureError(f"the firmware signature accepts no colour, so it has no HS equivalent: {signature}")
    hsv = _hsv(accepted)
    hue = _hue_arc(hsv[:, 0])
    saturation = (int(hsv[:, 1].min()), int(hsv[:, 1].max()))
    value = (int(hsv[:, 2].min()), int(hsv[:, 2].max()))
    return Signature(
        hue=hue,
        saturation=saturation,
        value=value,
        label=label,
        color_code=signature.type == CL_MODEL_TYPE_COLORCODE,
    )


def from_hs_signature(
    signature: Signature,
    params: Params | None = None,
    *,
    slot: int = 1,
    rgb: int | None = None,
    step: int = 4,
) -> FirmwareSignature:
    """A :class:`FirmwareSignature` whose runtime box holds every colour ``signature`` accepts.

    Parameters
    ----------
    signature:
        The HS signature (its range applied).
    params:
        The firmware parameters the result will run under: the taught box
        is the wanted box shrunk by slot ``slot``'s "Signature N range"
        (times "Color code multiplier" for a colour code), so that Pixy
        widens it back. Default ``Params()`` (range 3.0).
    slot:
        Which "Signature N range" applies.
    rgb:
        The ``0xRRGGBB`` to store (LED and PixyMon colour); default the mean
        of the accepted colours.
    step:
        Spacing of the colour grid sampled (4: 64**3 colours).

    Raises
    ------
    SignatureError
        ``signature`` accepts no colour bright enough for Pixy to see.
    """
    params = _check_params(params)
    slot = _check_slot(slot)
    colours = colour_grid(step)
    rgb_int = colours.astype(np.int64)
    bright = 2 * rgb_int.sum(axis=1) >= params.min_brightness_level
    chosen = rgb_int[hs_accepts(colours, signature) & bright]
    if not len(chosen):
        raise SignatureError(f"{signature!r} accepts no colour bright enough for Pixy (Min brightness)")
    total = chosen.sum(axis=1)
    u = c_div((chosen[:, 0] - chosen[:, 1]) << CL_LUT_ENTRY_SCALE, total)
    v = c_div((chosen[:, 2] - chosen[:, 1]) << CL_LUT_ENTRY_SCALE, total)
    kind = CL_MODEL_TYPE_COLORCODE if signature.color_code else 0
    if rgb is None:
        mean = chosen.mean(axis=0).astype(np.int64)
        rgb = int(mean[0]) << 16 | int(mean[1]) << 8 | int(mean[2])
    # The runtime tests are strict: the wanted runtime box is one past the extremes.
    want = (int(u.min()) - 1, int(u.max()) + 1, int(v.min()) - 1, int(v.max()) + 1)
    scale = float(np.float32(params.signature_ranges[slot - 1]))
    if kind == CL_MODEL_TYPE_COLORCODE:
        scale = float(np.float32(np.float32(scale) * np.float32(params.color_code_multiplier)))
    scale = max(scale, 1e-6)
    u_mean = (want[0] + want[1]) // 2
    v_mean = (want[2] + want[3]) // 2
    u_lo = u_mean - int(np.ceil((u_mean - want[0]) / scale))
    u_hi = u_mean + int(np.ceil((want[1] - u_mean) / scale))
    v_lo = v_mean - int(np.ceil((v_mean - want[2]) / scale))
    v_hi = v_mean + int(np.ceil((want[3] - v_mean) / scale))
    for _ in range(8):  # float32 rounding can leave the scaled box a unit short: widen until it holds
        sig = FirmwareSignature(u_lo, u_hi, u_mean, v_lo, v_hi, v_mean, rgb=rgb, type=kind)
        box = runtime_boxes({slot: sig}, params)[slot - 1]
        if box[0] <= want[0] and box[1] >= want[1] and box[2] <= want[2] and box[3] >= want[3]:
            break
        u_lo -= int(box[0] > want[0])
        u_hi += int(box[1] < want[1])
        v_lo -= int(box[2] > want[2])
        v_hi += int(box[3] < want[3])
    if not sig.is_set:  # u_min == u_max == 0 would read as an empty slot
        sig = FirmwareSignature(-1, 1, u_mean, v_lo, v_hi, v_mean, rgb=rgb, type=kind)
    return sig
