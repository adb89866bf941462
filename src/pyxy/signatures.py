"""Signatures: the colour ranges pyxy tracks, and the set of up to seven.

A :class:`Signature` is an inclusive box in OpenCV's HSV_FULL levels
(0..255 each). Hue is an angle: when ``hue[0] > hue[1]`` the range wraps
through 0, which red needs. Its ``range`` scales the hue and saturation box
about its centre, like Pixy's per-signature range slider (1.0 = as taught).
A :class:`SignatureSet` holds signatures in slots 1..7, as Pixy numbers
them; the lowest slot wins where two overlap.

Data flow::

    Signature (taught box, range) --effective_box()--> thresholds used
    SignatureSet --pyxy.color.class_tables--> bit-class tables --> kernels
    SignatureSet <--save()/load()--> JSON file (format below)

Signature files are JSON, written atomically (temporary file, then rename)::

    {"format": "pyxy-signatures", "version": 1,
     "signatures": [{"slot": 1, "label": "ball", "hue": [4, 18],
                     "saturation": [150, 255], "value": [0, 255],
                     "range": 1.0, "color_code": false, "enabled": true}]}

``slot``, ``hue`` and ``saturation`` are required; ``label`` (default ""),
``value`` ([0, 255]), ``range`` (1.0), ``color_code`` (false) and
``enabled`` (true) are optional. Unknown fields are refused, so a typo is
reported rather than ignored.
"""

from __future__ import annotations

import json
import math
import os
import reprlib
from collections.abc import Iterator, Mapping, MutableMapping, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pyxy._atomic import write_atomic
from pyxy._validate import check_bool, check_int, check_real, describe
from pyxy.errors import SignatureError

__all__ = [
    "MAX_SIGNATURES",
    "SIGNATURE_FORMAT",
    "SIGNATURE_FORMAT_VERSION",
    "Signature",
    "SignatureSet",
    "as_signature_set",
]

#: Pixy numbers its signatures 1..7.
MAX_SIGNATURES = 7
#: The ``"format"`` field of a pyxy signature file.
SIGNATURE_FORMAT = "pyxy-signatures"
#: The newest ``"version"`` of that format this module reads and writes.
SIGNATURE_FORMAT_VERSION = 1
#: Largest accepted ``range``: beyond it every box covers everything anyway.
MAX_RANGE = 100.0

_ENTRY_KEYS = {"slot", "label", "hue", "saturation", "value", "range", "color_code", "enabled"}


#: Longest integer a signature file may hold (levels and slots need 3 digits):
#: longer ones are refused while parsing, before Python's 4300-digit limit.
_MAX_DIGITS = 30

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxlong = 3, 40, 40, 40


def _show(value: Any) -> str:
    """``value`` for an error message: its type and a short repr, whatever it holds.

    Unlike ``repr``, never long and never raising (deep nesting, integers past
    Python's digit limit).
    """
    if isinstance(value, np.ndarray):
        return describe(value)
    try:
        text = _REPR.repr(value)
    except (ValueError, RecursionError):
        text = "..."
    return f"{type(value).__name__} {text}"


def _level_pair(value: Any, name: str) -> tuple[int, int]:
    if isinstance(value, (AbstractSet, Mapping)):
        raise SignatureError(
            f"{name} must be an ordered pair (lo, hi) such as a tuple or a list, got {_show(value)}: "
            "a set or a mapping has no order, so which end is lo is unknown"
        )
    ordered = isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes, bytearray))
    if not ordered or len(value) != 2:
        raise SignatureError(f"{name} must be a pair (lo, hi) of levels 0..255, got {_show(value)}")
    lo, hi = (
        check_int(item, f"{name} {end}", minimum=0, maximum=255, error=SignatureError)
        for item, end in zip(value, ("lo", "hi"), strict=True)
    )
    return lo, hi


@dataclass(frozen=True, slots=True)
class Signature:
    """An inclusive hue/saturation/value box in HSV_FULL levels 0..255.

    Parameters
    ----------
    hue:
        ``(lo, hi)``, a tuple, list or array (a set is refused: it has no
        order); ``lo > hi`` wraps through 0 (``(245, 10)`` is red).
    saturation:
        ``(lo, hi)`` with ``lo <= hi``.
    value:
        ``(lo, hi)`` with ``lo <= hi``; default ``(0, 255)``: Pixy ignores
        brightness, which makes tracking robust to lighting.
    label:
        A name for people ("ball", "line").
    range:
        Scale of the hue and saturation box about its centre, like Pixy's
        signature range slider: 1.0 (default) is the box as given, 1.5 a box
        half as wide again. Value is not scaled.
    color_code:
        Whether blobs of this signature take part in colour codes.

    Examples
    --------
    >>> Signature(hue=(245, 10), saturation=(120, 255), label="red")
    Signature(hue=(245, 10), saturation=(120, 255), value=(0, 255), label='red', range=1.0, color_code=False)
    """

    hue: tuple[int, int]
    saturation: tuple[int, int]
    value: tuple[int, int] = (0, 255)
    label: str = ""
    range: float = 1.0
    color_code: bool = False

    def __post_init__(self) -> None:
        hue = _level_pair(self.hue, "hue")
        saturation = _level_pair(self.saturation, "saturation")
        value = _level_pair(self.value, "value")
        for name, (lo, hi) in (("saturation", saturation), ("value", value)):
            if lo > hi:
                raise SignatureError(f"{name} must have lo <= hi (only hue wraps), got ({lo}, {hi})")
        if not isinstance(self.label, str):
            raise SignatureError(f"label must be a string, got {_show(self.label)}")
        scale = check_real(self.range, "range", positive=True, maximum=MAX_RANGE, error=SignatureError)
        color_code = check_bool(self.color_code, "color_code", error=SignatureError)
        object.__setattr__(self, "range", scale)
        object.__setattr__(self, "color_code", color_code)
        object.__setattr__(self, "hue", hue)
        object.__setattr__(self, "saturation", saturation)
        object.__setattr__(self, "value", value)

    @property
    def wraps(self) -> bool:
        """True when the hue range wraps through 0."""
        return self.hue[0] > self.hue[1]

    def effective_box(self) -> tuple[tuple[int, int], tuple[int, int], tuple[int, int]]:
        """``(hue, saturation, value)`` thresholds after ``range`` is applied.

        Hue is scaled on the circle about the arc's centre (a scaled arc that
        would cover 256 levels or more becomes the whole circle, ``(0, 255)``);
        saturation about its midpoint, clipped to 0..255. At ``range == 1``
        this is exactly ``(hue, saturation, value)``.
        """
        if self.range == 1.0:
            return self.hue, self.saturation, self.value
        lo, hi = self.hue
        span = (hi - lo) % 256
        half = span / 2 * self.range
        if 2 * half + 1 >= 256:
            hue = (0, 255)
        else:
            centre = lo + span / 2
            hue = (math.floor(centre - half + 0.5) % 256, math.floor(centre + half + 0.5) % 256)
        s_lo, s_hi = self.saturation
        middle, s_half = (s_lo + s_hi) / 2, (s_hi - s_lo) / 2 * self.range
        saturation = (max(0, math.floor(middle - s_half + 0.5)), min(255, math.floor(middle + s_half + 0.5)))
        return hue, saturation, self.value

    def accepts(self, h: int, s: int, v: int) -> bool:
        """Whether the HSV_FULL levels ``(h, s, v)`` lie inside this signature (range applied)."""
        (lo, hi), sat, val = self.effective_box()
        in_hue = lo <= h <= hi if lo <= hi else (h >= lo or h <= hi)
        return in_hue and sat[0] <= s <= sat[1] and val[0] <= v <= val[1]

    def to_json(self) -> dict[str, Any]:
        """This signature as a signature-file entry (without slot and enabled)."""
        return {
            "label": self.label,
            "hue": list(self.hue),
            "saturation": list(self.saturation),
            "value": list(self.value),
            "range": self.range,
            "color_code": self.color_code,
        }


def _check_slot(slot: Any) -> int:
    return check_int(slot, "signature slot", minimum=1, maximum=MAX_SIGNATURES, error=SignatureError)


class SignatureSet(MutableMapping[int, Signature]):
    """Up to seven signatures in slots 1..7, iterated in slot order.

    Parameters
    ----------
    signatures:
        A mapping ``{slot: Signature}`` (another SignatureSet included).

    Examples
    --------
    >>> sigs = SignatureSet({1: Signature(hue=(5, 20), saturation=(150, 255), label="orange")})
    >>> sigs[2] = Signature(hue=(245, 10), saturation=(120, 255), label="red")
    >>> list(sigs)
    [1, 2]
    """

    __slots__ = ("_disabled", "_slots")

    def __init__(self, signatures: Mapping[int, Signature] | None = None) -> None:
        self._slots: dict[int, Signature] = {}
        self._disabled: set[int] = set()
        if signatures is not None:
            if not isinstance(signatures, Mapping):
                raise SignatureError(f"signatures must be a mapping {{slot: Signature}}, got {describe(signatures)}")
            for slot, sig in signatures.items():
                self[slot] = sig

    def __getitem__(self, slot: int) -> Signature:
        return self._slots[slot]

    def __setitem__(self, slot: int, signature: Signature) -> None:
        slot = _check_slot(slot)
        if not isinstance(signature, Signature):
            raise SignatureError(f"signature for slot {slot} must be a pyxy.Signature, got {describe(signature)}")
        self._slots[slot] = signature

    def __delitem__(self, slot: int) -> None:
        del self._slots[slot]
        self._disabled.discard(slot)

    def __iter__(self) -> Iterator[int]:
        return iter(sorted(self._slots))

    def __len__(self) -> int:
        return len(self._slots)

    def __repr__(self) -> str:
        inner = ", ".join(f"{slot}: {self._slots[slot]!r}" for slot in self)
        return f"SignatureSet({{{inner}}})"

    def __eq__(self, other: object) -> bool:
        if isinstance(other, SignatureSet):
            return self._slots == other._slots and self._disabled == other._disabled
        if isinstance(other, Mapping):
            # A plain mapping has no disabled slots.
            return not self._disabled and self._slots == dict(other.items())
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def enable(self, slot: int, enabled: bool = True) -> None:
        """Enable (or, with ``enabled=False``, disable) the signature in ``slot``."""
        if _check_slot(slot) not in self._slots:
            raise SignatureError(f"signature slot {slot} is empty")
        if enabled:
            self._disabled.discard(slot)
        else:
            self._disabled.add(slot)

    def disable(self, slot: int) -> None:
        """Keep the signature in ``slot`` but stop tracking it."""
        self.enable(slot, False)

    def is_enabled(self, slot: int) -> bool:
        """Whether ``slot`` holds a signature that is tracked."""
        return slot in self._slots and slot not in self._disabled

    def enabled_items(self) -> list[tuple[int, Signature]]:
        """``(slot, signature)`` of the tracked signatures, in slot order."""
        return [(slot, self._slots[slot]) for slot in self if slot not in self._disabled]

    def label(self, slot: int) -> str:
        """The label of ``slot``, or ``"sig<slot>"`` when it has none."""
        sig = self._slots.get(slot)
        return sig.label if sig is not None and sig.label else f"sig{slot}"

    def set_range(self, slot: int, range: float) -> None:
        """Change the range of the signature in ``slot`` (see :class:`Signature`)."""
        if _check_slot(slot) not in self._slots:
            raise SignatureError(f"signature slot {slot} is empty")
        self._slots[slot] = replace(self._slots[slot], range=range)

    def copy(self) -> SignatureSet:
        """An independent copy (signatures are immutable, so this is cheap)."""
        other = SignatureSet(self._slots)
        other._disabled = set(self._disabled)
        return other

    # ------------------------------------------------------------------ files

    def to_json(self) -> dict[str, Any]:
        """The signature-file object of this set (see the module docstring)."""
        entries = []
        for slot in self:
            entry: dict[str, Any] = {"slot": slot}
            entry.update(self._slots[slot].to_json())
            entry["enabled"] = slot not in self._disabled
            entries.append(entry)
        return {"format": SIGNATURE_FORMAT, "version": SIGNATURE_FORMAT_VERSION, "signatures": entries}

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write this set to ``path`` as a signature file, atomically."""
        obj = self.to_json()
        # One signature per line: readable, and diffs stay small.
        lines = ",\n".join("    " + json.dumps(entry) for entry in obj["signatures"])
        body = f"\n{lines}\n  " if lines else ""
        head = f'{{\n  "format": {json.dumps(obj["format"])},\n  "version": {obj["version"]},\n'
        text = f'{head}  "signatures": [{body}]\n}}\n'
        write_atomic(path, text.encode("utf-8"))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SignatureSet:
        """Read a signature file.

        Raises
        ------
        FileNotFoundError
            ``path`` does not exist (other :class:`OSError` for unreadable files).
        SignatureError
            The file is truncated, not JSON, of another format or version, or
            holds an invalid signature; the message names the file and field.
            This is the only error a file's content can cause: integers of more
            than 30 digits and nesting too deep for the JSON parser are
            refused as such, not with Python's ValueError or RecursionError.
        """
        source = os.fspath(path)
        with open(source, "rb") as fh:
            raw = fh.read()
        try:
            obj = json.loads(raw.decode("utf-8"), parse_int=_parse_int)
        except UnicodeDecodeError as exc:
            raise SignatureError(f"{source}: not a text (UTF-8) file: {exc.reason} at byte {exc.start}") from None
        except json.JSONDecodeError as exc:
            what = "truncated or not valid JSON" if exc.pos >= len(raw.rstrip()) else "not valid JSON"
            raise SignatureError(f"{source}: {what}: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
        except _LongInteger as exc:
            raise SignatureError(
                f"{source}: not a signature file: a number of {exc.digits} digits (at most {_MAX_DIGITS} are accepted)"
            ) from None
        except RecursionError:
            raise SignatureError(f"{source}: not a signature file: JSON lists or objects nested too deeply") from None
        try:
            return cls.from_json(obj, source)
        except RecursionError:  # pragma: no cover - from_json's messages use _show, which cannot recurse
            raise SignatureError(f"{source}: not a signature file: JSON nested too deeply") from None

    @classmethod
    def from_json(cls, obj: Any, source: str = "signatures") -> SignatureSet:
        """Build a set from a decoded signature-file object; ``source`` names it in errors."""
        if not isinstance(obj, dict):
            raise SignatureError(
                f'{source}: expected a JSON object with "format": "{SIGNATURE_FORMAT}", got {type(obj).__name__}'
            )
        if obj.get("format") != SIGNATURE_FORMAT:
            raise SignatureError(f'{source}: "format" must be "{SIGNATURE_FORMAT}", got {_show(obj.get("format"))}')
        version = check_int(obj.get("version"), f'{source}: "version"', minimum=1, error=SignatureError)
        if version > SIGNATURE_FORMAT_VERSION:
            raise SignatureError(
                f"{source}: signature file version {version} is newer than this pyxy reads "
                f"(up to {SIGNATURE_FORMAT_VERSION}); upgrade pyxy"
            )
        entries = obj.get("signatures")
        if not isinstance(entries, list):
            raise SignatureError(f'{source}: "signatures" must be a list, got {type(entries).__name__}')
        if len(entries) > MAX_SIGNATURES:
            raise SignatureError(f"{source}: at most {MAX_SIGNATURES} signatures, got {len(entries)}")
        sigs = cls()
        for i, entry in enumerate(entries):
            where = f"{source}: signatures[{i}]"
            if not isinstance(entry, dict):
                raise SignatureError(f"{where} must be a JSON object, got {type(entry).__name__}")
            unknown = sorted(set(entry) - _ENTRY_KEYS)
            if unknown:
                shown = ", ".join(_REPR.repr(key) for key in unknown[:5]) + (", ..." if len(unknown) > 5 else "")
                raise SignatureError(f"{where}: unknown field(s) {shown}; known: {', '.join(sorted(_ENTRY_KEYS))}")
            for key in ("slot", "hue", "saturation"):
                if key not in entry:
                    raise SignatureError(f"{where}: missing field {key!r}")
            slot = check_int(entry["slot"], f'{where}: "slot"', minimum=1, maximum=MAX_SIGNATURES, error=SignatureError)
            if slot in sigs:
                raise SignatureError(f"{where}: slot {slot} appears twice")
            enabled = check_bool(entry.get("enabled", True), f'{where}: "enabled"', error=SignatureError)
            try:
                sigs[slot] = Signature(
                    hue=entry["hue"],
                    saturation=entry["saturation"],
                    value=entry.get("value", (0, 255)),
                    label=entry.get("label", ""),
                    range=entry.get("range", 1.0),
                    color_code=entry.get("color_code", False),
                )
            except SignatureError as exc:
                raise SignatureError(f"{where} (slot {slot}): {exc}") from None
            if not enabled:
                sigs.disable(slot)
        return sigs


class _LongInteger(Exception):
    """Raised by :func:`_parse_int` inside ``json.loads``; turned into a SignatureError by the caller."""

    def __init__(self, digits: int) -> None:
        super().__init__(digits)
        self.digits = digits


def _parse_int(text: str) -> int:
    # json.loads calls int() on every integer literal, which refuses (ValueError) past
    # 4300 digits and is quadratic below that: check the length first.
    digits = len(text.lstrip("-"))
    if digits > _MAX_DIGITS:
        raise _LongInteger(digits)
    return int(text)


def as_signature_set(signatures: Any, name: str = "signatures") -> SignatureSet:
    """Accept a SignatureSet, a single Signature (slot 1) or a mapping of slots."""
    if isinstance(signatures, SignatureSet):
        return signatures
    if isinstance(signatures, Signature):
        return SignatureSet({1: signatures})
    if isinstance(signatures, Mapping):
        return SignatureSet(signatures)
    raise SignatureError(
        f"{name} must be a pyxy.SignatureSet, a Signature or a mapping {{slot: Signature}}, got {describe(signatures)}"
    )
