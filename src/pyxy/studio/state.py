"""The studio's state and what the page's messages do to it, without any I/O.

Everything the page can change lives here: the signature set, the pipeline
options, the selected slot, what each slot was taught from, the undo
stack. The server (:mod:`pyxy.studio.server`) owns one :class:`StudioState`
and calls it from one worker thread only, so nothing here locks.

Data flow::

    page message (a JSON object, already parsed) --StudioState.handle-->
        Reply: the answer for the sending page, and whether the shared state
        changed (the server then sends StudioState.snapshot() to every page)
        bad input --> MessageError (the server turns it into an error reply)
    frame (H x W x 3 uint8 RGB) --StudioState.process-->
        Pipeline (rebuilt when signatures or options changed) [--> Tracker]
        --> FrameResult: blocks as JSON records, the pipeline's time, and the
            frame to show (with the overlay on: pixels the selected slot's
            signature accepts as they are, the rest darkened)
    teach {slot, roi | point, frame} --pyxy.teach(report=True) on that frame-->
        signature in the slot, a TeachRecord (region, negatives, figures);
        tuning the slot's bounds later recomputes the figures on the same
        frame, region and negatives
    save / load {path} --resolve_path (inside the studio's folder, never outside)-->
        SignatureSet.save / write_prm (both atomic) | SignatureSet.load / read_prm

The messages (JSON objects with a ``type``; an ``id`` is echoed in the reply):

=========== ====================================================== ===========================
type        fields                                                  does
=========== ====================================================== ===========================
select      slot 1..7                                               the slot the page edits
teach       slot, roi [x, y, w, h] or point [x, y], frame (number)  teach the slot from that frame
signature   slot, any of label, color_code, enabled, range,         edit the slot (one undo step
            hue [lo, hi], saturation [lo, hi], value [lo, hi]       per run of edits)
clear       slot                                                    empty the slot
undo                                                                undo a teach, edit, clear, load
options     any of min_area, min_run, max_blocks, color_codes,      the pipeline, from the next
            rules, tracking, overlay                                frame on
save, load  path (a name in the studio's folder, .json or .prm)     write or read the set
files                                                               the folder's signature files
=========== ====================================================== ===========================

The server handles two more itself: ``ready`` (flow control) and
``source`` with ``action`` play, pause or step.
"""

from __future__ import annotations

import os
import time
from collections import deque
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from pyxy._validate import check_bool, check_choice, check_int, check_real
from pyxy.errors import PyxyError
from pyxy.signatures import MAX_RANGE, Signature, SignatureSet
from pyxy.studio import files
from pyxy.studio.files import MessageError

if TYPE_CHECKING:
    from pyxy.teach import TeachResult

__all__ = [
    "HISTOGRAM_BINS",
    "FrameResult",
    "MessageError",
    "Options",
    "Reply",
    "StudioState",
    "TeachRecord",
]

#: The hue wheel's histogram: hue bins around the circle x saturation bins from the centre.
HISTOGRAM_BINS = (64, 16)
#: Frames kept so that a teach uses the frame the page showed when the box was drawn.
_RECENT_FRAMES = 16
#: Undo steps kept.
_UNDO_DEPTH = 50
#: Brightness of the pixels the overlay leaves out.
_OVERLAY_DIM = 0.3
_COLOR_CODE_MODES = ("enabled", "disabled", "only", "mixed")
_RULES = ("pixy", "exact")


@dataclass
class Options:
    """The pipeline options the page tunes (``pyxy.Pipeline``'s, plus tracking and the overlay)."""

    min_area: int = 20
    min_run: int = 2
    max_blocks: int = 100
    color_codes: str = "enabled"
    rules: str = "pixy"
    tracking: bool = True
    overlay: bool = True

    def to_json(self) -> dict[str, Any]:
        """The options as the page sees them."""
        return {
            "min_area": self.min_area, "min_run": self.min_run, "max_blocks": self.max_blocks,
            "color_codes": self.color_codes, "rules": self.rules, "tracking": self.tracking,
            "overlay": self.overlay,
        }  # fmt: skip


@dataclass(frozen=True, eq=False)
class TeachRecord:
    """What a slot was taught from: kept to recompute the figures as the slot is tuned, and for undo."""

    frame: np.ndarray
    region: np.ndarray
    negatives: np.ndarray
    negatives_are: str
    how: Literal["box", "point"]
    where: tuple[int, ...]
    region_histogram: list[list[int]]
    #: The signature as taught, and teach's own figures for it: shown until the slot is tuned.
    taught: Signature
    figures: tuple[float, float, float | None]
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class FrameResult:
    """One processed frame: what the page draws and shows."""

    #: The frame to encode for the page (RGB, the overlay applied when on).
    display: np.ndarray
    #: One JSON record per block, largest first.
    blocks: list[dict[str, Any]]
    #: Time of the pipeline on this frame, µs (Pixy's budget is 20 ms).
    pipeline_us: float
    #: Time of the tracker on this frame's blocks, µs (0 with tracking off).
    tracking_us: float
    #: Share of the frame's pixels the selected slot's signature accepts (None: no overlay).
    selected_share: float | None


@dataclass(frozen=True)
class Reply:
    """What :meth:`StudioState.handle` answers: fields for the sender, and whether every page needs the new state."""

    fields: dict[str, Any] = field(default_factory=dict)
    changed: bool = False


@dataclass(frozen=True)
class _Undo:
    what: str
    signatures: SignatureSet
    records: dict[int, TeachRecord]
    key: tuple[str, int] | None = None


# --------------------------------------------------------------------------- reading message fields


def _get(message: dict[str, Any], name: str) -> Any:
    if name not in message:
        raise MessageError(f"{message.get('type', 'message')!r} needs a field {name!r}")
    return message[name]


# A message's fields are checked as arguments are, raising MessageError.
def _int(value: Any, name: str, lo: int, hi: int) -> int:
    return check_int(value, name, minimum=lo, maximum=hi, error=MessageError)


def _number(value: Any, name: str, lo: float, hi: float) -> float:
    return check_real(value, name, minimum=lo, maximum=hi, error=MessageError)


def _bool(value: Any, name: str) -> bool:
    return check_bool(value, name, error=MessageError)


def _choice(value: Any, name: str, choices: tuple[str, ...]) -> str:
    return check_choice(value, name, choices, error=MessageError)


def _pair(value: Any, name: str) -> tuple[int, int]:
    if not isinstance(value, list) or len(value) != 2:
        raise MessageError(f"{name} must be [lo, hi], two levels 0..255, got {_show(value)}")
    return _int(value[0], f"{name}[0]", 0, 255), _int(value[1], f"{name}[1]", 0, 255)


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _slot(message: dict[str, Any]) -> int:
    return _int(_get(message, "slot"), "slot", 1, 7)


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


# --------------------------------------------------------------------------- the state


class StudioState:
    """The studio's signatures, options and teaching, driven by the page's messages.

    Parameters
    ----------
    signatures:
        The set to start from (copied); empty for none.
    directory:
        The folder files are saved to and loaded from; paths outside it are
        refused (:meth:`resolve_path`).
    signatures_name:
        The file the set came from, shown in the page and proposed for saving.
    """

    def __init__(self, signatures: SignatureSet, directory: str, signatures_name: str = "signatures.json") -> None:
        self.signatures = signatures.copy()
        self.directory = os.path.realpath(directory)
        self.file_name = signatures_name
        self.options = Options()
        self.selected = next(iter(self.signatures), 1)
        self.records: dict[int, TeachRecord] = {}
        self._undo: list[_Undo] = []
        self._recent: deque[tuple[int, np.ndarray]] = deque(maxlen=_RECENT_FRAMES)
        self._pipeline: Any = None
        self._tracker: Any = None
        self._tracker_size = (0, 0)
        self._figures_cache: dict[int, tuple[Signature, TeachRecord, dict[str, Any]]] = {}
        self._frame_histogram: list[list[int]] | None = None
        self._histogram_frame: np.ndarray | None = None

    # ----------------------------------------------------------------------- frames

    def process(self, number: int, frame: np.ndarray) -> FrameResult:
        """Run the pipeline on ``frame`` (number ``number``) and make what the page shows."""
        from pyxy.draw import block_colour, block_label

        self._recent.append((number, frame))
        if self._pipeline is None:
            self._build()
        start = time.perf_counter()
        blocks = self._pipeline.process(frame)
        tracked = time.perf_counter()
        if self.options.tracking:
            blocks = self._track(blocks, frame)
        pipeline_us = (tracked - start) * 1e6
        tracking_us = (time.perf_counter() - tracked) * 1e6
        records = []
        for b in blocks:
            records.append({
                "signature": b.signature, "label": block_label(self.signatures, b),
                "colour": _hex(block_colour(self.signatures, b.signature)), "color_code": b.signature > 7,
                "octal": f"{b.signature:#o}" if b.signature > 7 else None,
                "x": b.x, "y": b.y, "width": b.width, "height": b.height, "left": b.left, "top": b.top,
                "angle": b.angle, "area": b.area, "index": b.index, "age": b.age,
            })  # fmt: skip
        display, share = frame, None
        if self.options.overlay and self.selected in self.signatures:
            mask = self._accepts(frame, self.signatures[self.selected])
            share = float(np.count_nonzero(mask)) / max(1, mask.size)
            display = _dim_except(frame, mask)
        return FrameResult(display, records, pipeline_us, tracking_us, share)

    def overlay_key(self) -> Any:
        """What the overlay of the next frame depends on (equal keys: the same overlay on the same frame)."""
        if not self.options.overlay or self.selected not in self.signatures:
            return None
        return self.selected, self.signatures[self.selected].effective_box()

    def frame(self, number: int | None) -> np.ndarray:
        """The recent frame ``number`` (the page's), or the latest when it is gone or None."""
        if not self._recent:
            raise MessageError("no frame has arrived yet: wait for the view to show one")
        found: np.ndarray = self._recent[-1][1]
        for n, frame in reversed(self._recent):
            if n == number:
                found = frame
                break
        return found

    def _build(self) -> None:
        from pyxy.pipeline import Pipeline

        o = self.options
        self._pipeline = Pipeline(
            self.signatures, min_run=o.min_run, min_area=o.min_area, max_blocks=o.max_blocks,
            rules=o.rules, color_codes=o.color_codes,  # type: ignore[arg-type]
        )  # fmt: skip

    def _track(self, blocks: Any, frame: np.ndarray) -> Any:
        """Tracking index and age for ``blocks``: one tracker per frame size, kept while the pipeline is rebuilt."""
        from pyxy.tracker import Tracker

        size = (int(frame.shape[1]), int(frame.shape[0]))
        if self._tracker is None or self._tracker_size != size:
            self._tracker, self._tracker_size = Tracker(None, frame_size=size), size
        return self._tracker.update(blocks)

    def _changed(self) -> None:
        """The signatures or options changed: the next frame rebuilds the pipeline (tracks are kept)."""
        self._pipeline = None

    @staticmethod
    def _accepts(frame: np.ndarray, signature: Signature) -> np.ndarray:
        from pyxy.color import classify

        mask: np.ndarray = classify(frame, SignatureSet({1: signature})) == 1
        return mask

    # ----------------------------------------------------------------------- the page's view of it

    def snapshot(self) -> dict[str, Any]:
        """Everything the page shows apart from frames, as JSON (sent to every page after a change)."""
        from pyxy.draw import signature_colour

        slots = []
        for slot in range(1, 8):
            entry: dict[str, Any] = {"slot": slot, "set": slot in self.signatures}
            if slot in self.signatures:
                sig = self.signatures[slot]
                hue, sat, val = sig.effective_box()
                entry.update(sig.to_json())
                entry.update({
                    "enabled": self.signatures.is_enabled(slot),
                    "colour": _hex(signature_colour(self.signatures, slot)),
                    "effective": {"hue": list(hue), "saturation": list(sat), "value": list(val)},
                    "taught": self._figures(slot),
                })  # fmt: skip
            slots.append(entry)
        record = self.records.get(self.selected)
        return {
            "type": "state",
            "slots": slots,
            "selected": self.selected,
            "options": self.options.to_json(),
            "undo": [u.what for u in self._undo[-5:]][::-1],
            "undo_depth": len(self._undo),
            "file": self.file_name,
            "files": self.list_files(),
            "wheel": {
                "bins": list(HISTOGRAM_BINS),
                "frame": self._frame_wheel(),
                "region": record.region_histogram if record is not None else None,
            },
        }

    def _frame_wheel(self) -> list[list[int]] | None:
        if not self._recent:
            return None
        frame = self._recent[-1][1]
        if self._histogram_frame is not frame:
            self._frame_histogram = _wheel_histogram(frame, np.ones(frame.shape[:2], bool))
            self._histogram_frame = frame
        return self._frame_histogram

    def _figures(self, slot: int) -> dict[str, Any] | None:
        """The teach figures of ``slot`` for its current signature (None: not taught in this studio).

        As taught: ``teach(report=True)``'s own figures. Once tuned, the same
        computation on the frame, region and negatives the slot was taught
        from, so each slider shows its effect (for a box drawn inside an
        object the negatives leave out the object as the taught signature
        found it, see :func:`_negatives`, close to but not exactly teach's).
        """
        record = self.records.get(slot)
        if record is None or slot not in self.signatures:
            return None
        sig = self.signatures[slot]
        cached = self._figures_cache.get(slot)
        if cached is not None and cached[0] == sig and cached[1] is record:
            return cached[2]
        figures = self._compute_figures(sig, record)
        self._figures_cache[slot] = (sig, record, figures)
        return figures

    def _compute_figures(self, sig: Signature, record: TeachRecord) -> dict[str, Any]:
        from pyxy.pipeline import Pipeline

        tuned = replace(sig, label="", color_code=False) != replace(record.taught, label="", color_code=False)
        if not tuned:
            region_share, rest_share, largest = record.figures
        else:
            selected = self._accepts(record.frame, sig)
            n_region = int(np.count_nonzero(record.region))
            n_neg = int(np.count_nonzero(record.negatives))
            region_share = float(np.count_nonzero(selected & record.region)) / max(1, n_region)
            rest_share = float(np.count_nonzero(selected & record.negatives)) / n_neg if n_neg else 0.0
            rows, cols = np.nonzero(record.region)
            region_box = (int(rows.max()) - int(rows.min()) + 1) * (int(cols.max()) - int(cols.min()) + 1)
            blocks = Pipeline({1: replace(sig, color_code=False)}, max_blocks=1).process(record.frame)
            largest = None if not len(blocks) else blocks[0].width * blocks[0].height / region_box
        rest = "the image outside the object" if record.negatives_are == "outside object" else "the rest of the image"
        summary = f"selects {region_share:.0%} of the region and {rest_share:.1%} of {rest}"
        summary += "; no block" if largest is None else f"; the largest block is {largest:.1f}x the region"
        return {
            "region_share": region_share, "rest_share": rest_share, "largest_block_ratio": largest,
            "negatives": record.negatives_are, "summary": summary, "how": record.how, "where": list(record.where),
            "notes": list(record.notes), "tuned": tuned,
        }  # fmt: skip

    # ----------------------------------------------------------------------- messages

    def handle(self, message: Any) -> Reply:
        """Carry out one message from the page (see the module docstring for the types).

        Raises
        ------
        MessageError
            The message is malformed or cannot be carried out; nothing was changed.
        """
        if not isinstance(message, dict):
            raise MessageError(f"a message must be a JSON object, got {_show(message)}")
        kind = message.get("type")
        handler = _HANDLERS.get(kind) if isinstance(kind, str) else None
        if handler is None:
            raise MessageError(f"unknown message type {_show(kind)}; the types are {', '.join(sorted(_HANDLERS))}")
        return handler(self, message)

    def _push_undo(self, what: str, key: tuple[str, int] | None = None) -> None:
        if key is not None and self._undo and self._undo[-1].key == key:
            return  # one undo step for a run of edits of one slot
        self._undo.append(_Undo(what, self.signatures.copy(), dict(self.records), key))
        del self._undo[:-_UNDO_DEPTH]

    def _select(self, message: dict[str, Any]) -> Reply:
        self.selected = _slot(message)
        return Reply(changed=True)

    def _teach(self, message: dict[str, Any]) -> Reply:
        from pyxy.teach import teach

        slot = _slot(message)
        number = message.get("frame")
        if number is not None:
            number = _int(number, "frame", 0, 2**53)
        frame = self.frame(number)
        rows, cols = frame.shape[:2]
        how: Literal["box", "point"]
        if "roi" in message:
            roi = message["roi"]
            if not isinstance(roi, list) or len(roi) != 4:
                raise MessageError(f"roi must be [x, y, width, height], got {_show(roi)}")
            x, y = _int(roi[0], "roi x", 0, cols - 1), _int(roi[1], "roi y", 0, rows - 1)
            w, h = _int(roi[2], "roi width", 1, cols), _int(roi[3], "roi height", 1, rows)
            where: tuple[int, ...] = (x, y, w, h)
            how = "box"
            kwargs: dict[str, Any] = {"roi": where}
        elif "point" in message:
            point = message["point"]
            if not isinstance(point, list) or len(point) != 2:
                raise MessageError(f"point must be [x, y], got {_show(point)}")
            where = (_int(point[0], "point x", 0, cols - 1), _int(point[1], "point y", 0, rows - 1))
            how = "point"
            kwargs = {"point": where}
        else:
            raise MessageError("teach needs a box, roi: [x, y, width, height], or a point: [x, y]")
        old = self.signatures.get(slot)
        label = old.label if old is not None and old.label else ""
        try:
            result = teach(frame, label=label, report=True, **kwargs)
        except PyxyError as exc:
            raise MessageError(f"cannot teach slot {slot} from that {how}: {exc}") from None
        signature = result.signature
        if old is not None:
            signature = replace(signature, color_code=old.color_code)
        self._push_undo(f"teach slot {slot}")
        self.signatures[slot] = signature
        self.selected = slot
        self.records[slot] = TeachRecord(
            frame=frame, region=result.region, negatives=_negatives(result), negatives_are=result.negatives,
            how=how, where=where, region_histogram=_wheel_histogram(frame, result.region), taught=signature,
            figures=(result.region_share, result.rest_share, result.largest_block_ratio), notes=result.notes,
        )  # fmt: skip
        self._changed()
        return Reply({"summary": result.summary(), "colour": result.colour, "notes": list(result.notes)}, True)

    def _signature(self, message: dict[str, Any]) -> Reply:
        slot = _slot(message)
        if slot not in self.signatures:
            raise MessageError(f"slot {slot} has no signature: teach it first (drag a box on the view)")
        sig = self.signatures[slot]
        changes: dict[str, Any] = {}
        if "label" in message:
            label = message["label"]
            if not isinstance(label, str) or len(label) > 100:
                raise MessageError(f"label must be a string of at most 100 characters, got {_show(label)}")
            changes["label"] = label
        if "color_code" in message:
            changes["color_code"] = _bool(message["color_code"], "color_code")
        if "range" in message:
            changes["range"] = _number(message["range"], "range", 0.01, MAX_RANGE)
        for name in ("hue", "saturation", "value"):
            if name in message:
                changes[name] = _pair(message[name], name)
        enabled = _bool(message["enabled"], "enabled") if "enabled" in message else None
        try:
            new = replace(sig, **changes)
        except PyxyError as exc:
            raise MessageError(str(exc)) from None
        self._push_undo(f"edit slot {slot}", ("edit", slot))
        self.signatures[slot] = new
        if enabled is not None:
            self.signatures.enable(slot, enabled)
        self._changed()
        return Reply(changed=True)

    def _clear(self, message: dict[str, Any]) -> Reply:
        slot = _slot(message)
        if slot not in self.signatures:
            raise MessageError(f"slot {slot} is empty already")
        self._push_undo(f"clear slot {slot}")
        del self.signatures[slot]
        self.records.pop(slot, None)
        self._changed()
        return Reply(changed=True)

    def _undo_message(self, message: dict[str, Any]) -> Reply:
        if not self._undo:
            raise MessageError("nothing to undo")
        step = self._undo.pop()
        self.signatures = step.signatures
        self.records = step.records
        self._changed()
        return Reply({"undone": step.what}, True)

    def _options(self, message: dict[str, Any]) -> Reply:
        o = self.options
        new = Options(
            min_area=_int(message.get("min_area", o.min_area), "min_area", 0, 2**31 - 1),
            min_run=_int(message.get("min_run", o.min_run), "min_run", 1, 65535),
            max_blocks=_int(message.get("max_blocks", o.max_blocks), "max_blocks", 1, 1000),
            color_codes=_choice(message.get("color_codes", o.color_codes), "color_codes", _COLOR_CODE_MODES),
            rules=_choice(message.get("rules", o.rules), "rules", _RULES),
            tracking=_bool(message.get("tracking", o.tracking), "tracking"),
            overlay=_bool(message.get("overlay", o.overlay), "overlay"),
        )
        unknown = set(message) - {"type", "id", *Options().to_json()}
        if unknown:
            raise MessageError(f"unknown option(s) {', '.join(sorted(map(str, unknown)))}")
        if new.tracking != o.tracking:
            self._tracker = None  # tracking turned on starts with no tracks
        self.options = new
        self._changed()
        return Reply(changed=True)

    # ----------------------------------------------------------------------- files

    def resolve_path(self, text: Any) -> tuple[str, str]:
        """``(absolute path, format)`` of a file name the page gave: see :func:`pyxy.studio.files.resolve_path`."""
        return files.resolve_path(self.directory, text)

    def list_files(self) -> list[str]:
        """The signature files in the studio's folder (names, sorted)."""
        return files.list_files(self.directory)

    def file_bytes(self, kind: str) -> bytes:
        """The signature set as a file's content: ``"json"`` (pyxy) or ``"prm"`` (PixyMon)."""
        return files.file_bytes(self.signatures, kind)

    def _save(self, message: dict[str, Any]) -> Reply:
        path, kind = self.resolve_path(_get(message, "path"))
        notes = files.save(self.signatures, path, kind, message["path"])
        self.file_name = os.path.relpath(path, self.directory)
        return Reply({"saved": self.file_name, "format": kind, "notes": notes}, True)

    def _load(self, message: dict[str, Any]) -> Reply:
        path, kind = self.resolve_path(_get(message, "path"))
        sigs, notes = files.load(path, kind, message["path"])
        self._push_undo(f"load {os.path.basename(path)}")
        self.signatures = sigs
        self.records = {}
        self.file_name = os.path.relpath(path, self.directory)
        self.selected = next(iter(sigs), 1)
        self._changed()
        return Reply({"loaded": self.file_name, "slots": list(sigs), "notes": notes}, True)

    def _files(self, message: dict[str, Any]) -> Reply:
        return Reply({"files": self.list_files(), "directory": self.directory})


_HANDLERS = {
    "select": StudioState._select,
    "teach": StudioState._teach,
    "signature": StudioState._signature,
    "clear": StudioState._clear,
    "undo": StudioState._undo_message,
    "options": StudioState._options,
    "save": StudioState._save,
    "load": StudioState._load,
    "files": StudioState._files,
}


# --------------------------------------------------------------------------- helpers


def _dim_except(frame: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``frame`` with the pixels outside ``mask`` darkened: what the overlay shows."""
    import cv2

    out: np.ndarray = cv2.convertScaleAbs(frame, alpha=_OVERLAY_DIM)
    cv2.copyTo(frame, mask.view(np.uint8), out)  # numpy's copyto(where=) takes ten times as long
    return out


def _negatives(result: TeachResult) -> np.ndarray:
    """The pixels a teach's ``rest_share`` counts, to recompute it as the slot is tuned.

    For ``"rest"`` that is everything outside the region, for ``"none"``
    nothing. For ``"outside object"`` (a box drawn inside an object) the
    object is left out too; teach grows it over cells of its colour, and
    here it is the taught signature's selected pixels connected to the
    region, which is the same object as far as the figures go.
    """
    region, selected = result.region, result.selected
    if result.negatives == "none":
        return np.zeros(region.shape, bool)
    if result.negatives == "rest":
        rest: np.ndarray = np.logical_not(region)
        return rest
    import cv2

    _, labels = cv2.connectedComponents((selected | region).astype(np.uint8), connectivity=4)
    touching = np.unique(labels[region])
    obj = np.isin(labels, touching[touching > 0])
    outside: np.ndarray = np.logical_not(region | obj)
    return outside


def _wheel_histogram(frame: np.ndarray, where: np.ndarray) -> list[list[int]]:
    """Counts of the pixels under ``where`` by hue (HISTOGRAM_BINS[0] bins) and saturation (HISTOGRAM_BINS[1])."""
    from pyxy.color import hsv_full

    hsv = hsv_full(frame)
    h, s = hsv[..., 0][where], hsv[..., 1][where]
    hb, sb = HISTOGRAM_BINS
    index = (h.astype(np.int64) * hb // 256) * sb + s.astype(np.int64) * sb // 256
    counts = np.bincount(index, minlength=hb * sb).reshape(hb, sb)
    return [[int(c) for c in row] for row in counts]
