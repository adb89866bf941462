"""The line program's parameters (``../shared/spec/pixy2-line.md`` §7) and their PixyMon ``.prm`` entries.

Data flow::

    LineParams(edge_threshold=..., ...)      checked once, frozen
    LineParams.from_prm(path | PrmFile)      the "Edge distance", "Edge threshold", ... entries of a
                                             PixyMon file (missing keys take the firmware defaults)
    params.write_prm(path, template=None)    those entries, with every other entry of the template
                                             (colour signatures, camera, ...) kept in its place

Each field is named after its PixyMon key ("Edge threshold" -> ``edge_threshold``)
and has the firmware's type, range and default.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, fields, replace
from typing import Any

from pyxy._atomic import write_atomic
from pyxy._validate import check_bool, check_int, describe
from pyxy.errors import ParameterError, ParameterTypeError, PrmError
from pyxy.firmware.prm import PRM_ROOT, PrmEntry, PrmFile, parse_prm

__all__ = ["BARCODE_LABELS", "LineParams"]

#: How many barcode labels PixyMon keeps ("Barcode label 0" .. "Barcode label 15").
BARCODE_LABELS = 16

# field name -> (PixyMon key, type, low, high); the order line_loadParams adds them.
_KEYS: dict[str, tuple[str, str, int, int]] = {
    "edge_distance": ("Edge distance", "INT16", 1, 15),
    "edge_threshold": ("Edge threshold", "INT16", 1, 150),
    "min_line_width": ("Minimum line width", "INT16", 0, 100),
    "max_line_width": ("Maximum line width", "INT16", 1, 250),
    "line_extraction_distance": ("Line extraction distance", "INT16", 1, 25),
    "max_merge_distance": ("Maximum merge distance", "INT16", 0, 25),
    "min_line_length": ("Minimum line length", "INT16", 1, 50),
    "max_line_compare": ("Maximum line compare", "INT32", 1, 10000),
    "white_line": ("White line", "INT8", 0, 1),
    "line_filtering": ("Line filtering", "INT8", 0, 30),
    "intersection_filtering": ("Intersection filtering", "INT8", 0, 30),
    "barcode_filtering": ("Barcode filtering", "INT8", 0, 30),
    "default_turn_angle": ("Default turn angle", "INT16", -0x8000, 0x7FFF),
    "delayed_turn": ("Delayed turn", "INT8", 0, 1),
    "manual_vector_select": ("Manual vector select", "INT8", 0, 1),
    "go": ("Go", "INT8", 0, 1),
    "repeat": ("Repeat", "INT8", 0, 1),
}
_BOOLS = {"white_line", "delayed_turn", "manual_vector_select", "go", "repeat"}
_INT_TYPES = ("INT8", "INT16", "INT32")
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def _label_key(code: int) -> str:
    return f"Barcode label {code}"


@dataclass(frozen=True, slots=True)
class LineParams:
    """Pixy2's line-tracking parameters, under their PixyMon names, with the firmware's defaults.

    Parameters
    ----------
    edge_distance:
        "Edge distance" (1..15, default 4): columns between the two samples
        of an edge test; also the V scan's row offset ``(dist + 5) >> 2``.
    edge_threshold:
        "Edge threshold" (1..150, default 35): an edge is a difference of at
        least this; an edge holds while the difference stays at 3/5 of it.
    min_line_width, max_line_width:
        "Minimum line width" (0..100, default 0) and "Maximum line width"
        (1..250, default 100): strict bounds on a line's width in G columns
        (and 4 x rows across).
    line_extraction_distance:
        "Line extraction distance" (1..25, default 13): kept, unused (as in the firmware).
    max_merge_distance:
        "Maximum merge distance" (0..25, default 6): how far apart line ends
        may be to meet at an intersection, in grid cells.
    min_line_length:
        "Minimum line length" (1..50, default 10): shorter lines are dropped
        where they end freely; also the border band of intersections.
    max_line_compare:
        "Maximum line compare" (1..10000, default 5000): how far (squared
        grid distance of the ends) a tracked line may move in one frame.
    white_line:
        "White line" (default False): follow a light line on a dark floor.
    line_filtering, intersection_filtering, barcode_filtering:
        "Line filtering", "Intersection filtering", "Barcode filtering"
        (0..30, default 1): a new line, intersection or barcode becomes valid
        after ``16 x value`` clock units (1.024 ms each).
    default_turn_angle:
        "Default turn angle" (int16 degrees, default 0): the turn taken at
        intersections after the first one, unless ``set_next_turn`` says otherwise.
    delayed_turn:
        "Delayed turn" (default False): turn only when the host asks.
    manual_vector_select:
        "Manual vector select" (default False): the host picks the primary vector.
    go, repeat:
        Internal debug switches ("Go", "Repeat"), kept and unused.
    barcode_labels:
        "Barcode label 0" .. "Barcode label 15": names PixyMon shows for the codes.
    """

    edge_distance: int = 4
    edge_threshold: int = 35
    min_line_width: int = 0
    max_line_width: int = 100
    line_extraction_distance: int = 13
    max_merge_distance: int = 6
    min_line_length: int = 10
    max_line_compare: int = 5000
    white_line: bool = False
    line_filtering: int = 1
    intersection_filtering: int = 1
    barcode_filtering: int = 1
    default_turn_angle: int = 0
    delayed_turn: bool = False
    manual_vector_select: bool = False
    go: bool = False
    repeat: bool = False
    barcode_labels: tuple[str, ...] = field(default=("",) * BARCODE_LABELS)

    def __post_init__(self) -> None:
        for name, (key, _, low, high) in _KEYS.items():
            value = getattr(self, name)
            if name in _BOOLS:
                object.__setattr__(self, name, check_bool(value, f"{name} ({key})", numeric=True))
            else:
                object.__setattr__(self, name, check_int(value, f"{name} ({key})", minimum=low, maximum=high))
        labels = self.barcode_labels
        if isinstance(labels, (str, bytes)) or not isinstance(labels, (tuple, list)):
            raise ParameterTypeError(f"barcode_labels must be 16 strings, got {describe(labels)}")
        if len(labels) != BARCODE_LABELS:
            raise ParameterError(f"barcode_labels must be 16 strings (codes 0..15), got {len(labels)}")
        for code, label in enumerate(labels):
            if not isinstance(label, str):
                raise ParameterTypeError(f"barcode_labels[{code}] must be a string, got {describe(label)}")
            bad = _NOT_XML.search(label)
            if bad is not None:
                raise ParameterError(
                    f"barcode_labels[{code}] holds {bad.group()!r} at index {bad.start()}, which a .prm file "
                    "cannot hold"
                )
        object.__setattr__(self, "barcode_labels", tuple(labels))

    def replace(self, **changes: Any) -> LineParams:
        """A copy with some fields changed (checked as at construction)."""
        names = {f.name for f in fields(self)}
        for name in changes:
            if name not in names:
                raise ParameterError(f"LineParams has no parameter {name!r}")
        return replace(self, **changes)

    @classmethod
    def from_prm(cls, source: str | os.PathLike[str] | PrmFile) -> LineParams:
        """The line parameters of a PixyMon ``.prm`` file (a path or a :class:`~pyxy.firmware.PrmFile`).

        Keys the file lacks take the firmware defaults; a line key with the
        wrong type or a value out of range raises :class:`~pyxy.errors.PrmError`
        naming the key.
        """
        if isinstance(source, PrmFile):
            entries = source.entries
        else:
            with open(source, "rb") as fh:
                entries = parse_prm(fh.read(), os.fspath(source)).entries
        by_key = {e.key: e for e in entries}
        values: dict[str, Any] = {}
        for name, (key, type_, low, high) in _KEYS.items():
            entry = by_key.get(key)
            if entry is None:
                continue
            if entry.type not in _INT_TYPES:
                raise PrmError(f"{key}: type must be {type_}, got {entry.type!r}", key)
            try:
                number = int(entry.value.strip(), 10)
            except ValueError:
                raise PrmError(f"{key}: value must be an integer, got {entry.value[:40]!r}", key) from None
            if not low <= number <= high:
                raise PrmError(f"{key}: value must be in {low}..{high}, got {number}", key)
            values[name] = bool(number) if name in _BOOLS else number
        labels = []
        for code in range(BARCODE_LABELS):
            entry = by_key.get(_label_key(code))
            if entry is not None and entry.type != "STRING":
                raise PrmError(f"{entry.key}: type must be STRING, got {entry.type!r}", entry.key)
            labels.append("" if entry is None else entry.value)
        return cls(barcode_labels=tuple(labels), **values)

    def entries(self) -> tuple[PrmEntry, ...]:
        """This set's ``<data>`` entries, in the firmware's order."""
        out = []
        for name, (key, type_, _, _) in _KEYS.items():
            out.append(PrmEntry(key, type_, str(int(getattr(self, name)))))
        out += [PrmEntry(_label_key(c), "STRING", label) for c, label in enumerate(self.barcode_labels)]
        return tuple(out)

    def format_prm(self, template: PrmFile | None = None) -> str:
        """The XML text :meth:`write_prm` writes."""
        if template is not None and not isinstance(template, PrmFile):
            raise ParameterTypeError(f"template must be a PrmFile from read_prm(), got {describe(template)}")
        mine = {e.key: e for e in self.entries()}
        order: list[PrmEntry] = []
        placed: set[str] = set()
        for entry in template.entries if template is not None else ():
            if entry.key in mine:
                order.append(mine[entry.key])
                placed.add(entry.key)
            else:
                order.append(entry)
        order += [e for key, e in mine.items() if key not in placed]
        root = ET.Element(PRM_ROOT)
        for entry in order:
            ET.SubElement(root, "data", {"key": entry.key, "type": entry.type, "value": entry.value})
        ET.indent(root, space=" ")
        return ET.tostring(root, encoding="unicode") + "\n"

    def write_prm(self, path: str | os.PathLike[str], template: PrmFile | None = None) -> None:
        """Write these parameters to a PixyMon ``.prm`` file, atomically.

        With a ``template`` (from :func:`pyxy.firmware.read_prm`), its other
        entries are written back unchanged and every entry keeps its place.
        """
        write_atomic(path, self.format_prm(template).encode("utf-8"))
