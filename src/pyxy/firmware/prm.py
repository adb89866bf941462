"""PixyMon parameter files (``.prm``): the signatures and settings of a Pixy, as XML.

Data flow::

    .prm file --read_prm--> PrmFile(signatures x 7, Params, labels x 7, entries)
        every <data key=... type=... value=.../> element is kept in ``entries``,
        in file order; the keys pyxy knows are parsed and checked
    write_prm(path, signatures, params, labels, template=PrmFile)
        --> the known keys with the new values, every other entry of the
            template unchanged and in its place --> XML --> atomic write

The format (PixyMon ``paramfile.cpp``, ``../shared/spec/pixy1-firmware.md`` §6)::

    <Pixy_parameters>
     <data key="signature1" type="INT8_ARRAY" value="gQAAgSAAAAA...=="/>
     <data key="Signature 1 range" type="FLOAT32" value="3"/>
     ...
    </Pixy_parameters>

``signatureN`` is base64 of the chirp-serialised 32-byte ColorSignature:
``81 xx xx 81`` (bytes 1-2 are padding with any content; pyxy writes 0),
the length 32 as a little-endian uint32, then the struct
(:meth:`FirmwareSignature.to_bytes`). Floats are written as the shortest
decimal that reads back as the same float32 (``3``, ``0.1``, ``1.8``), as
PixyMon does.

Keys pyxy does not interpret (camera, servo, interface and line-tracking
parameters, colour-code labels "Signature label 83", ...) are kept and
written back as they were. A key pyxy knows that is missing from a file
takes its firmware default. Anything malformed raises :class:`~pyxy.errors.PrmError`
naming the key: so does a label (or a hand-built template entry) holding text
XML cannot hold, at write time, so that every file :func:`write_prm` writes
reads back with :func:`read_prm`.
"""

from __future__ import annotations

import base64
import binascii
import math
import os
import re
import struct
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pyxy._atomic import write_atomic
from pyxy._validate import check_int, describe
from pyxy.errors import ParameterError, PrmError, SignatureError
from pyxy.firmware.signature import (
    CL_NUM_SIGNATURES,
    SIGNATURE_STRUCT_SIZE,
    FirmwareSignature,
    Params,
    as_signature_tuple,
)

__all__ = ["PRM_ROOT", "PrmEntry", "PrmFile", "format_prm", "parse_prm", "read_prm", "write_prm"]

#: Root element of a PixyMon parameter file (``mainwindow.h``: PIXYMON_PARAMS tag).
PRM_ROOT = "Pixy_parameters"
_CHIRP_ARRAY = 0x81  # the chirp type byte around an INT8 array
_HEADER = struct.Struct("<4sI")
_BLOB_SIZE = _HEADER.size + SIGNATURE_STRUCT_SIZE  # 40 bytes
_INT_TYPES = ("INT8", "INT16", "INT32")
_FLOAT32_MAX = float(np.finfo(np.float32).max)
# What XML 1.0 cannot hold (its Char production): most C0 controls, lone
# surrogates, U+FFFE and U+FFFF. Tab, newline and carriage return are fine.
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


@dataclass(frozen=True, slots=True)
class PrmEntry:
    """One ``<data>`` element, as text: what a key's value looked like in the file."""

    key: str
    type: str
    value: str


def _signature_key(slot: int) -> str:
    return f"signature{slot}"


def _range_key(slot: int) -> str:
    return f"Signature {slot} range"


def _label_key(slot: int) -> str:
    return f"Signature label {slot}"


# Scalar parameters: key -> (Params field, PixyMon type, (low, high) for integers).
_SCALARS: dict[str, tuple[str, str, tuple[int, int] | None]] = {
    "Min brightness": ("min_brightness", "FLOAT32", None),
    "Color code multiplier": ("color_code_multiplier", "FLOAT32", None),
    "Color code mode": ("color_code_mode", "INT8", (0, 3)),
    "Signature teach threshold": ("teach_threshold", "INT32", (0, 2**32 - 1)),
    "Max blocks": ("max_blocks", "INT16", (0, 0xFFFF)),
    "Max blocks per signature": ("max_blocks_per_signature", "INT16", (0, 0xFFFF)),
    "Min block area": ("min_block_area", "INT32", (0, 2**32 - 1)),
}


def _known_keys() -> list[str]:
    # The order the firmware adds them (cc_loadParams): per slot, then the rest.
    keys = []
    for slot in range(1, CL_NUM_SIGNATURES + 1):
        keys += [_signature_key(slot), _range_key(slot), _label_key(slot)]
    return keys + list(_SCALARS)


_KNOWN = _known_keys()


@dataclass(frozen=True)
class PrmFile:
    """What :func:`read_prm` found in a parameter file.

    Attributes
    ----------
    signatures:
        Seven :class:`FirmwareSignature`, slots 1..7 (unset ones all zero).
    params:
        The firmware parameters (defaults for keys the file lacks).
    labels:
        Seven strings, "Signature label 1" .. "Signature label 7".
    entries:
        Every ``<data>`` element of the file, in order, as text.
    """

    signatures: tuple[FirmwareSignature, ...]
    params: Params
    labels: tuple[str, ...] = ("",) * CL_NUM_SIGNATURES
    entries: tuple[PrmEntry, ...] = field(default=())

    @property
    def unknown(self) -> tuple[PrmEntry, ...]:
        """The entries pyxy does not interpret, which :func:`write_prm` keeps as they are."""
        return tuple(e for e in self.entries if e.key not in _KNOWN)

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write this file back (see :func:`write_prm`)."""
        write_prm(path, self.signatures, self.params, self.labels, template=self)


def _signature_value(sig: FirmwareSignature) -> str:
    blob = _HEADER.pack(bytes([_CHIRP_ARRAY, 0, 0, _CHIRP_ARRAY]), SIGNATURE_STRUCT_SIZE) + sig.to_bytes()
    return base64.b64encode(blob).decode("ascii")


def _parse_signature(entry: PrmEntry) -> FirmwareSignature:
    try:
        blob = base64.b64decode(entry.value.strip(), validate=True)
    except (binascii.Error, ValueError):
        raise PrmError(f"{entry.key}: value is not valid base64: {entry.value[:40]!r}", entry.key) from None
    if len(blob) != _BLOB_SIZE:
        raise PrmError(
            f"{entry.key}: expected {_BLOB_SIZE} bytes (a 4-byte chirp header, the length, a 32-byte "
            f"ColorSignature), got {len(blob)}",
            entry.key,
        )
    header, length = _HEADER.unpack_from(blob)
    if header[0] != _CHIRP_ARRAY or header[3] != _CHIRP_ARRAY:
        raise PrmError(
            f"{entry.key}: chirp header must start and end with 0x81, got {header.hex(' ')}",
            entry.key,
        )
    if length != SIGNATURE_STRUCT_SIZE:
        raise PrmError(f"{entry.key}: array length must be 32 (a ColorSignature), got {length}", entry.key)
    return FirmwareSignature.from_bytes(blob[_HEADER.size :])


def _format_float(value: float) -> str:
    return np.format_float_positional(np.float32(value), unique=True, trim="-")


def _parse_float(entry: PrmEntry) -> float:
    try:
        value = float(entry.value)
    except ValueError:
        raise PrmError(f"{entry.key}: value must be a number, got {entry.value[:40]!r}", entry.key) from None
    if math.isfinite(value) and abs(value) > _FLOAT32_MAX:
        # Refused here: numpy would warn on the cast to float32 before Params refused the infinity.
        raise PrmError(f"{entry.key}: value must fit a float32 (FLOAT32), got {entry.value[:40]!r}", entry.key)
    return value


def _parse_int(entry: PrmEntry, bounds: tuple[int, int]) -> int:
    try:
        value = int(entry.value.strip(), 10)
    except ValueError:
        raise PrmError(f"{entry.key}: value must be an integer, got {entry.value[:40]!r}", entry.key) from None
    if not bounds[0] <= value <= bounds[1]:
        raise PrmError(f"{entry.key}: value must be in {bounds[0]}..{bounds[1]}, got {value}", entry.key)
    return value


def _check_type(entry: PrmEntry, expected: str) -> None:
    allowed = _INT_TYPES if expected in _INT_TYPES else (expected,)
    if entry.type not in allowed:
        raise PrmError(f"{entry.key}: type must be {' or '.join(allowed)}, got {entry.type!r}", entry.key)


def parse_prm(text: str | bytes, source: str = "prm") -> PrmFile:
    """Parse the XML of a parameter file (see :func:`read_prm`); ``source`` names it in errors."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise PrmError(f"{source}: not a PixyMon parameter file (XML error: {exc})") from None
    if root.tag != PRM_ROOT:
        raise PrmError(f"{source}: the root element must be <{PRM_ROOT}>, got <{root.tag}>")
    entries: list[PrmEntry] = []
    seen: set[str] = set()
    for n, element in enumerate(root):
        key = element.get("key")
        if key is None:
            raise PrmError(f"{source}: element {n + 1} (<{element.tag}>) has no key attribute")
        if element.tag != "data":
            raise PrmError(f"{key}: parameters are <data> elements, got <{element.tag}>", key)
        type_, value = element.get("type"), element.get("value")
        if type_ is None or value is None:
            missing = "type" if type_ is None else "value"
            raise PrmError(f"{key}: the <data> element has no {missing} attribute", key)
        if key in seen:
            raise PrmError(f"{key}: appears more than once", key)
        seen.add(key)
        entries.append(PrmEntry(key, type_, value))
    by_key = {e.key: e for e in entries}

    signatures = []
    ranges = []
    labels = []
    defaults = Params()
    for slot in range(1, CL_NUM_SIGNATURES + 1):
        entry = by_key.get(_signature_key(slot))
        if entry is None:
            signatures.append(FirmwareSignature.unset())
        else:
            _check_type(entry, "INT8_ARRAY")
            signatures.append(_parse_signature(entry))
        entry = by_key.get(_range_key(slot))
        if entry is None:
            ranges.append(defaults.signature_ranges[slot - 1])
        else:
            _check_type(entry, "FLOAT32")
            ranges.append(_parse_float(entry))
        entry = by_key.get(_label_key(slot))
        if entry is None:
            labels.append("")
        else:
            _check_type(entry, "STRING")
            labels.append(entry.value)
    values: dict[str, Any] = {}
    for key, (name, type_, bounds) in _SCALARS.items():
        entry = by_key.get(key)
        if entry is None:
            continue
        _check_type(entry, type_)
        values[name] = _parse_float(entry) if bounds is None else _parse_int(entry, bounds)
    try:
        params = Params(signature_ranges=tuple(ranges), **values)
    except ParameterError as exc:
        key = _key_of(exc, ranges, values)
        raise PrmError(f"{key}: {exc}", key) from None
    return PrmFile(tuple(signatures), params, tuple(labels), tuple(entries))


def _key_of(exc: ParameterError, ranges: list[float], values: dict[str, Any]) -> str:
    # Which key a Params validation error came from (its message names the field).
    text = str(exc)
    for slot in range(1, CL_NUM_SIGNATURES + 1):
        if f"signature_ranges[{slot - 1}]" in text:
            return _range_key(slot)
    for key, (name, _, _) in _SCALARS.items():
        if text.startswith(name):
            return key
    return "parameters"  # pragma: no cover - every Params message names its field


def read_prm(path: str | os.PathLike[str]) -> PrmFile:
    """Read a PixyMon ``.prm`` parameter file.

    Returns
    -------
    PrmFile
        The seven signatures, the parameters, the labels, and every entry as
        text (so that :func:`write_prm` can keep the ones pyxy does not use).

    Raises
    ------
    PrmError
        The file is not a parameter file, or a key is malformed (the
        message and ``exc.key`` name it).
    OSError
        The file cannot be read.
    """
    with open(path, "rb") as fh:
        data = fh.read()
    return parse_prm(data, os.fspath(path))


def _labels_tuple(labels: Any) -> tuple[str, ...]:
    out = [""] * CL_NUM_SIGNATURES
    if labels is None:
        return tuple(out)
    if isinstance(labels, Mapping):
        items = list(labels.items())
    elif isinstance(labels, Sequence) and not isinstance(labels, (str, bytes)):
        if len(labels) > CL_NUM_SIGNATURES:
            raise SignatureError(f"labels holds at most 7 entries (slots 1..7), got {len(labels)}")
        items = [(i + 1, label) for i, label in enumerate(labels)]
    else:
        raise SignatureError(f"labels must be a mapping {{slot: str}} or a sequence of str, got {describe(labels)}")
    for slot, label in items:
        slot = check_int(slot, "labels: slot", minimum=1, maximum=CL_NUM_SIGNATURES, error=SignatureError)
        if label is None:
            continue
        if not isinstance(label, str):
            raise SignatureError(f"labels[{slot}] must be a string, got {describe(label)}")
        bad = _NOT_XML.search(label)
        if bad is not None:
            key = _label_key(int(slot))
            raise PrmError(
                f"{key}: labels[{slot}] holds {bad.group()!r} at index {bad.start()}, which an XML file cannot "
                "hold (control characters other than tab, newline and carriage return; surrogates; U+FFFE; U+FFFF)",
                key,
            )
        out[int(slot) - 1] = label
    return tuple(out)


def _known_entries(sigs: Sequence[FirmwareSignature], params: Params, labels: Sequence[str]) -> dict[str, PrmEntry]:
    entries: dict[str, PrmEntry] = {}
    for slot in range(1, CL_NUM_SIGNATURES + 1):
        key = _signature_key(slot)
        entries[key] = PrmEntry(key, "INT8_ARRAY", _signature_value(sigs[slot - 1]))
        key = _range_key(slot)
        entries[key] = PrmEntry(key, "FLOAT32", _format_float(params.signature_ranges[slot - 1]))
        key = _label_key(slot)
        entries[key] = PrmEntry(key, "STRING", labels[slot - 1])
    for key, (name, type_, bounds) in _SCALARS.items():
        value = getattr(params, name)
        text = _format_float(value) if bounds is None else str(int(value))
        entries[key] = PrmEntry(key, type_, text)
    return entries


def _check_xml(entry: PrmEntry) -> None:
    # A hand-built template can carry anything; what XML cannot hold would make a file read_prm refuses.
    for field_name in ("key", "type", "value"):
        text = getattr(entry, field_name)
        if not isinstance(text, str):
            raise PrmError(f"{entry.key!r}: the entry's {field_name} must be a string, got {describe(text)}", None)
        bad = _NOT_XML.search(text)
        if bad is not None:
            raise PrmError(
                f"{entry.key!r}: the entry's {field_name} holds {bad.group()!r} at index {bad.start()}, "
                "which an XML file cannot hold",
                entry.key,
            )


def format_prm(
    signatures: Any, params: Params | None = None, labels: Any = None, *, template: PrmFile | None = None
) -> str:
    """The XML text :func:`write_prm` writes."""
    sigs = as_signature_tuple(signatures)
    if template is not None and not isinstance(template, PrmFile):
        raise ParameterError(f"template must be a PrmFile from read_prm(), got {describe(template)}")
    if params is None:
        params = template.params if template is not None else Params()
    elif not isinstance(params, Params):
        raise ParameterError(f"params must be a pyxy.firmware.Params, got {describe(params)}")
    names = _labels_tuple(labels)
    known = _known_entries(sigs, params, names)
    order: list[PrmEntry] = []
    placed: set[str] = set()
    for entry in template.entries if template is not None else ():
        if entry.key in known:
            order.append(known[entry.key])
            placed.add(entry.key)
        else:
            order.append(entry)
    order += [known[key] for key in _KNOWN if key not in placed]
    root = ET.Element(PRM_ROOT)
    for entry in order:
        _check_xml(entry)
        ET.SubElement(root, "data", {"key": entry.key, "type": entry.type, "value": entry.value})
    ET.indent(root, space=" ")
    return ET.tostring(root, encoding="unicode") + "\n"


def write_prm(
    path: str | os.PathLike[str],
    signatures: Any,
    params: Params | None = None,
    labels: Any = None,
    *,
    template: PrmFile | None = None,
) -> None:
    """Write a PixyMon ``.prm`` parameter file, atomically.

    Parameters
    ----------
    path:
        Where to write (replaced atomically: a crash leaves the old file or
        the new one, never a mix).
    signatures:
        ``{slot: FirmwareSignature}`` or a sequence for slots 1, 2, ...;
        missing slots are written as unset (all zero).
    params:
        Parameters to write; default: the template's, else ``Params()``.
    labels:
        ``{slot: str}`` or a sequence of strings for "Signature label N".
        Any text XML 1.0 can hold: not the control characters other than
        tab, newline and carriage return, nor lone surrogates, U+FFFE or
        U+FFFF.
    template:
        A :class:`PrmFile` from :func:`read_prm`: its other entries (camera,
        servo, line parameters, ...) are written back unchanged and every
        entry keeps its place.

    Raises
    ------
    PrmError
        A label (``exc.key`` is ``"Signature label N"``) or a template
        entry holds text XML cannot hold: what is written always reads back
        with :func:`read_prm`. Nothing is written.
    SignatureError, ParameterError
        ``signatures``, ``labels``, ``params`` or ``template`` are of the
        wrong kind.
    OSError
        The file cannot be written (see :func:`pyxy._atomic.write_atomic`;
        a symlink at ``path`` is followed).
    """
    text = format_prm(signatures, params, labels, template=template)
    write_atomic(path, text.encode("utf-8"))
