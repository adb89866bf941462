"""The firmware's colour signature, its parameters, and the box it tests at run time.

Data flow::

    FirmwareSignature (taught box: u/v min, max, mean)      one per slot 1..7
    Params ("Signature N range", "Color code multiplier", "Min brightness", ...)
        --runtime_boxes()--> int64[7, 4] (uMin, uMax, vMin, vMax), what Pixy tests
        --Params.min_brightness_level--> m_miny, the brightness floor (76 at 0.1)

Both feed :func:`pyxy.firmware.build_lut` (the M0 core's 64x64 table) and
:func:`pyxy.firmware.blobify` (the M4 core's exact check).

Colour in Pixy 2.0 is the difference pair u = R-G, v = B-G; a signature
holds the taught u and v bounds *normalised by brightness* and scaled by
2**15: ``u = ((r-g) << 15) / (r+g+b)``, C division (towards zero). The
numbers are facts from ``../shared/spec/pixy1-firmware.md`` §1 and §6
(firmware 2.0.19, ``colorlut.h``, ``conncomp.cpp``, ``blobs.h``).

Floating point: the firmware keeps ranges, the multiplier and the minimum
brightness as C ``float``; :class:`Params` stores each as the Python float
equal to that float32, and every product the firmware forms is computed in
float32 (numpy), then truncated towards zero to int32 as C does. Where a
product does not fit an int32 (absurd ranges), the ARM conversion
instruction saturates, and so does this module.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np

from pyxy._validate import check_int, check_real, describe
from pyxy.errors import ParameterError, ParameterTypeError, SignatureError

__all__ = [
    "CL_DEFAULT_TOL",
    "CL_GROW_INC",
    "CL_LUT_ENTRY_SCALE",
    "CL_MIN_RATIO",
    "CL_MIN_Y",
    "CL_MODEL_TYPE_COLORCODE",
    "CL_NUM_SIGNATURES",
    "FIRMWARE_VERSION",
    "SIGNATURE_STRUCT_SIZE",
    "ColorCodeMode",
    "FirmwareSignature",
    "Params",
    "as_signature_tuple",
    "runtime_boxes",
]

#: The firmware these rules come from (``exec.h:24-26`` at charmedlabs/pixy 6e8c33c).
FIRMWARE_VERSION = "2.0.19"
#: Signatures are numbered 1..7 (``colorlut.h`` CL_NUM_SIGNATURES).
CL_NUM_SIGNATURES = 7
#: u and v are scaled by 2**15 before the division by brightness (CL_LUT_ENTRY_SCALE).
CL_LUT_ENTRY_SCALE = 15
#: Region growing works in 4x4-pixel blocks (CL_GROW_INC).
CL_GROW_INC = 4
#: Teaching skips samples darker than this: (int32)(3*255*0.05) (CL_MIN_Y).
CL_MIN_Y = 38
#: A grown strip is kept while at least this share of its blocks is accepted (CL_MIN_RATIO).
CL_MIN_RATIO = np.float32(0.25)
#: The percentile search's share (CL_DEFAULT_TOL, 0.80 since commit 8384453).
CL_DEFAULT_TOL = np.float32(0.80)
#: ``m_type`` of a colour-code signature (CL_MODEL_TYPE_COLORCODE).
CL_MODEL_TYPE_COLORCODE = 1
#: A ColorSignature is eight little-endian 32-bit fields.
SIGNATURE_STRUCT_SIZE = 32

_STRUCT = struct.Struct("<6i2I")
_INT32 = (-(2**31), 2**31 - 1)
_UINT32 = (0, 2**32 - 1)


class ColorCodeMode(IntEnum):
    """Parameter "Color code mode" (``blobs.h`` enum ColorCodeMode)."""

    DISABLED = 0  # no colour codes; colour-code signatures are reported as normal blocks
    ENABLED = 1  # the default: colour codes and normal signatures
    CC_ONLY = 2  # every signature takes part in colour codes; only codes are reported
    MIXED = 3  # "experimental": colour-code signatures are also reported alone


def _check_field(value: Any, name: str, bounds: tuple[int, int]) -> int:
    width = f"{'u' if bounds[0] == 0 else ''}int32"
    return check_int(value, f"{name} (a {width})", minimum=bounds[0], maximum=bounds[1], error=SignatureError)


@dataclass(frozen=True, slots=True)
class FirmwareSignature:
    """Pixy 2.0's ``ColorSignature``: the taught (u, v) box of one signature, 32 bytes.

    Parameters
    ----------
    u_min, u_max, u_mean, v_min, v_max, v_mean:
        Taught bounds and midpoints of u = R-G and v = B-G, normalised by
        brightness and scaled by 2**15 (int32). The box Pixy tests is this
        one scaled about ``(u_mean, v_mean)`` by "Signature N range"
        (:func:`runtime_boxes`).
    rgb:
        ``0xRRGGBB``, the average colour of the teaching sample (LED and
        PixyMon palette only).
    type:
        1 for a colour-code signature (``CL_MODEL_TYPE_COLORCODE``), else 0.

    A signature with ``u_min == u_max == 0`` is *unset*: the LUT skips it,
    as the firmware does (``generateLUT``).

    Examples
    --------
    >>> sig = FirmwareSignature(2000, 9000, 5500, -6000, -1000, -3500)
    >>> FirmwareSignature.from_bytes(sig.to_bytes()) == sig
    True
    """

    u_min: int
    u_max: int
    u_mean: int
    v_min: int
    v_max: int
    v_mean: int
    rgb: int = 0
    type: int = 0

    def __post_init__(self) -> None:
        for name in ("u_min", "u_max", "u_mean", "v_min", "v_max", "v_mean"):
            object.__setattr__(self, name, _check_field(getattr(self, name), name, _INT32))
        object.__setattr__(self, "rgb", _check_field(self.rgb, "rgb", _UINT32))
        object.__setattr__(self, "type", _check_field(self.type, "type", _UINT32))

    @classmethod
    def unset(cls) -> FirmwareSignature:
        """The all-zero signature an empty slot holds."""
        return cls(0, 0, 0, 0, 0, 0)

    @property
    def is_set(self) -> bool:
        """False for an empty slot (``u_min == u_max == 0``), which the LUT skips."""
        return not (self.u_min == 0 and self.u_max == 0)

    @property
    def is_color_code(self) -> bool:
        """True when ``type`` is 1 (a colour-code signature)."""
        return self.type == CL_MODEL_TYPE_COLORCODE

    def to_bytes(self) -> bytes:
        """The 32-byte little-endian struct, as stored in a ``.prm`` file and in Pixy's flash."""
        return _STRUCT.pack(
            self.u_min, self.u_max, self.u_mean, self.v_min, self.v_max, self.v_mean, self.rgb, self.type
        )

    @classmethod
    def from_bytes(cls, data: bytes) -> FirmwareSignature:
        """Parse the 32-byte struct (see :meth:`to_bytes`).

        Raises
        ------
        SignatureError
            ``data`` is not 32 bytes long.
        """
        if not isinstance(data, (bytes, bytearray, memoryview)) or len(data) != SIGNATURE_STRUCT_SIZE:
            raise SignatureError(f"a ColorSignature is {SIGNATURE_STRUCT_SIZE} bytes, got {describe(data)}")
        return cls(*_STRUCT.unpack(bytes(data)))


def _float32(value: Any, name: str, low: float, high: float) -> float:
    # Checked before the cast (the bounds lie well inside float32): a value beyond
    # float32 would overflow to inf with numpy's RuntimeWarning.
    wide = check_real(value, name, minimum=low, maximum=high)
    stored = float(np.float32(wide))
    if not (math.isfinite(stored) and low <= stored <= high):
        raise ParameterError(f"{name} must be a finite number in [{low:g}, {high:g}], got {value!r}")
    return stored


def _integer(value: Any, name: str, low: int, high: int) -> int:
    return check_int(value, name, minimum=low, maximum=high)


#: Largest "Signature N range" accepted: well past the slider's 11, small
#: enough that every scaled box still fits the firmware's arithmetic.
MAX_SIGNATURE_RANGE = 1000.0


@dataclass(frozen=True, slots=True)
class Params:
    """The firmware parameters the colour pipeline reads, under their firmware defaults.

    Parameters
    ----------
    signature_ranges:
        "Signature 1 range" .. "Signature 7 range" (float32, default 3.0,
        PixyMon slider 0..11): the taught box is scaled about its midpoint
        by this factor. A single number sets all seven.
    min_brightness:
        "Min brightness" (float32, default 0.1, slider 0..0.5): colours and
        Qvals darker than ``3*255*min_brightness`` are ignored.
    color_code_multiplier:
        "Color code multiplier" (float32, default 1.8): extra range factor
        for colour-code signatures.
    max_blocks:
        "Max blocks" (uint16, default 1000); the firmware caps it at 100.
    max_blocks_per_signature:
        "Max blocks per signature" (uint16, default 1000): blobs *visited*
        per signature, skipped ones included (a firmware quirk).
    min_block_area:
        "Min block area" (uint32, default 20): in the firmware's doubled
        area (see :func:`pyxy.firmware.blobify`).
    color_code_mode:
        "Color code mode" (0 disabled, 1 enabled (default), 2 colour codes
        only, 3 mixed), a :class:`ColorCodeMode`.
    teach_threshold:
        "Signature teach threshold" (uint32, default 2000, slider 0..10000):
        how far a 4x4 block's mean may be from the region's to be grown into.
    """

    signature_ranges: tuple[float, ...] = field(default=(3.0,) * CL_NUM_SIGNATURES)
    min_brightness: float = 0.1
    color_code_multiplier: float = 1.8
    max_blocks: int = 1000
    max_blocks_per_signature: int = 1000
    min_block_area: int = 20
    color_code_mode: ColorCodeMode = ColorCodeMode.ENABLED
    teach_threshold: int = 2000

    def __post_init__(self) -> None:
        ranges = self.signature_ranges
        if isinstance(ranges, (int, float, np.integer, np.floating)) and not isinstance(ranges, bool):
            ranges = (ranges,) * CL_NUM_SIGNATURES
        if isinstance(ranges, (str, bytes)) or not isinstance(ranges, Sequence) or len(ranges) != CL_NUM_SIGNATURES:
            raise ParameterError(f"signature_ranges must be 7 numbers (or one for all), got {describe(ranges)}")
        stored = tuple(
            _float32(r, f"signature_ranges[{i}] (Signature {i + 1} range)", 0.0, MAX_SIGNATURE_RANGE)
            for i, r in enumerate(ranges)
        )
        object.__setattr__(self, "signature_ranges", stored)
        object.__setattr__(self, "min_brightness", _float32(self.min_brightness, "min_brightness", 0.0, 1.0))
        object.__setattr__(
            self,
            "color_code_multiplier",
            _float32(self.color_code_multiplier, "color_code_multiplier", 0.0, MAX_SIGNATURE_RANGE),
        )
        object.__setattr__(self, "max_blocks", _integer(self.max_blocks, "max_blocks", 0, 0xFFFF))
        object.__setattr__(
            self,
            "max_blocks_per_signature",
            _integer(self.max_blocks_per_signature, "max_blocks_per_signature", 0, 0xFFFF),
        )
        object.__setattr__(self, "min_block_area", _integer(self.min_block_area, "min_block_area", 0, 2**32 - 1))
        mode = _integer(self.color_code_mode, "color_code_mode", 0, 3)
        object.__setattr__(self, "color_code_mode", ColorCodeMode(mode))
        object.__setattr__(self, "teach_threshold", _integer(self.teach_threshold, "teach_threshold", 0, 2**32 - 1))

    @property
    def min_brightness_level(self) -> int:
        """``m_miny``: ``3*255*min_brightness`` in float32, truncated, 0 made 1 (76 at 0.1)."""
        level = int(np.float32(765) * np.float32(self.min_brightness))
        return level if level != 0 else 1

    @property
    def effective_max_blocks(self) -> int:
        """``min(max_blocks, 100)``, the firmware's MAX_BLOBS cap (``Blobs::setParams``)."""
        return min(self.max_blocks, 100)

    def is_color_code_signature(self, signature: FirmwareSignature) -> bool:
        """The firmware's ``CC_SIGNATURE``: colour-code type, or every signature in CC_ONLY mode."""
        return self.color_code_mode == ColorCodeMode.CC_ONLY or signature.is_color_code


def as_signature_tuple(signatures: Any, name: str = "signatures") -> tuple[FirmwareSignature, ...]:
    """Seven :class:`FirmwareSignature` (slots 1..7, unset ones all zero) from what callers pass.

    Accepted: a mapping ``{slot: FirmwareSignature}`` with slots 1..7, or a
    sequence of up to seven entries for slots 1, 2, ... (``None`` for an
    empty slot).
    """
    slots: list[FirmwareSignature] = [FirmwareSignature.unset()] * CL_NUM_SIGNATURES
    if isinstance(signatures, Mapping):
        items = list(signatures.items())
    elif isinstance(signatures, Sequence) and not isinstance(signatures, (str, bytes)):
        if len(signatures) > CL_NUM_SIGNATURES:
            raise SignatureError(f"{name} holds at most 7 signatures (slots 1..7), got {len(signatures)}")
        items = [(i + 1, s) for i, s in enumerate(signatures)]
    else:
        raise SignatureError(
            f"{name} must be a mapping {{slot: FirmwareSignature}} or a sequence of them, got {describe(signatures)}"
        )
    for slot, sig in items:
        slot = check_int(slot, f"{name}: slot", minimum=1, maximum=CL_NUM_SIGNATURES, error=SignatureError)
        if sig is None:
            continue
        if not isinstance(sig, FirmwareSignature):
            raise SignatureError(f"{name}[{slot}] must be a pyxy.firmware.FirmwareSignature, got {describe(sig)}")
        slots[int(slot) - 1] = sig
    return tuple(slots)


def _scaled(mean: int, bound: int, scale: np.float32) -> int:
    # mean + (bound - mean) * range, all in float32 (C: int + int*float -> float),
    # then the float -> int32 conversion, which truncates and (on ARM) saturates.
    value = np.float32(mean) + np.float32(bound - mean) * scale
    if value != value:  # pragma: no cover - finite inputs give finite results
        return 0
    return int(max(-(2.0**31), min(2.0**31 - 1, math.trunc(float(value)))))


def runtime_boxes(signatures: Any, params: Params) -> np.ndarray:
    """The boxes Pixy tests at run time: ``int64[7, 4]`` of (uMin, uMax, vMin, vMax) per slot.

    ``RuntimeSignature`` of ``updateSignature``: each taught bound is moved
    away from the mean by the slot's "Signature N range" (times "Color code
    multiplier" for a colour-code signature), in float32, truncated to int32.
    Empty slots give the box (0, 0, 0, 0), which nothing passes (the tests
    are strict).
    """
    sigs = as_signature_tuple(signatures)
    if not isinstance(params, Params):
        raise ParameterTypeError(f"params must be a pyxy.firmware.Params, got {describe(params)}")
    boxes = np.zeros((CL_NUM_SIGNATURES, 4), np.int64)
    gain = np.float32(params.color_code_multiplier)
    for i, sig in enumerate(sigs):
        scale = np.float32(params.signature_ranges[i])
        if sig.type == CL_MODEL_TYPE_COLORCODE:
            scale = np.float32(scale * gain)
        boxes[i] = (
            _scaled(sig.u_mean, sig.u_min, scale),
            _scaled(sig.u_mean, sig.u_max, scale),
            _scaled(sig.v_mean, sig.v_min, scale),
            _scaled(sig.v_mean, sig.v_max, scale),
        )
    return boxes
