"""``--signatures`` files in both formats: pyxy JSON (HS signatures) and PixyMon ``.prm`` (firmware signatures).

Data flow::

    PATH --file_signature_format (the content decides, never the extension)--> "json" | "prm"
        --SignatureSet.load | pyxy.firmware.prm.read_prm--> SignatureFile
        --shadowed_slots--> a warning on stderr for each slot a lower one hides
    SignatureFile --load_signatures (a .prm: hs_from_prm)--> SignatureSet, for verbs that need HS signatures
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from typing import TYPE_CHECKING, Literal

import numpy as np

from pyxy.cli.console import Console, UsageError
from pyxy.draw import signature_colour

if TYPE_CHECKING:
    from pyxy.firmware.prm import PrmFile
    from pyxy.signatures import Signature, SignatureSet

__all__ = [
    "SignatureFile",
    "SignatureFormat",
    "file_signature_format",
    "hs_from_prm",
    "load_signatures",
    "read_signature_file",
    "shadowed_slots",
    "signature_format",
]

#: The two signature file formats: pyxy's JSON (HS signatures) and PixyMon's ``.prm`` (firmware (u, v) signatures).
SignatureFormat = Literal["json", "prm"]
_SNIFF_BYTES = 65536


def signature_format(data: bytes) -> SignatureFormat | None:
    """The format of a signature file from its first bytes: ``"prm"`` for XML, ``"json"`` for JSON, else None.

    The content decides, never the extension: a PixyMon file saved as
    ``x.json`` is still a ``.prm``. A byte-order mark and leading white
    space are skipped.

    >>> signature_format(b'<?xml version="1.0"?><Pixy_parameters/>'), signature_format(b' {"format": 1}')
    ('prm', 'json')
    """
    text = data[:_SNIFF_BYTES].removeprefix(b"\xef\xbb\xbf").lstrip(b" \t\r\n")
    if text.startswith(b"<"):
        return "prm"
    if text.startswith((b"{", b"[")):
        return "json"
    return None


def file_signature_format(
    path: str, argument: str = "--signatures", kind: str = "a signature file (.json or .prm)"
) -> SignatureFormat | None:
    """The format of the file at ``path`` by its content (see :func:`signature_format`).

    Raises
    ------
    UsageError
        The file is missing, a folder or unreadable (``kind`` names what to give in the hint).
    """
    try:
        with open(path, "rb") as fh:
            head = fh.read(_SNIFF_BYTES)
    except FileNotFoundError:
        raise UsageError(argument, f"no such file: {path!r}", "check the path and the current directory") from None
    except IsADirectoryError:
        raise UsageError(argument, f"{path!r} is a directory", f"give the path of {kind}") from None
    except PermissionError:
        raise UsageError(argument, f"permission denied reading {path!r}", "check the file's permissions") from None
    except OSError as exc:
        raise UsageError(argument, f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    return signature_format(head)


@dataclass(frozen=True)
class SignatureFile:
    """What a ``--signatures`` file held: pyxy HS signatures (JSON) or a PixyMon ``.prm``'s firmware signatures.

    Attributes
    ----------
    path:
        The file, or ``None`` for the bundled astronaut set.
    format:
        ``"json"`` or ``"prm"``, from the content (:func:`signature_format`).
    hs:
        The :class:`~pyxy.SignatureSet` of a JSON file, else ``None``.
    prm:
        The :class:`~pyxy.firmware.PrmFile` of a ``.prm``, else ``None``.
    """

    path: str | None
    format: SignatureFormat
    hs: SignatureSet | None = None
    prm: PrmFile | None = None

    @property
    def name(self) -> str:
        """The file's name for messages."""
        return self.path if self.path is not None else "astronaut.json (bundled)"

    def slots(self) -> list[int]:
        """The slots in use: enabled HS signatures, or set firmware signatures."""
        if self.hs is not None:
            return [slot for slot, _ in self.hs.enabled_items()]
        assert self.prm is not None
        return [i + 1 for i, sig in enumerate(self.prm.signatures) if sig.is_set]

    def __contains__(self, slot: object) -> bool:
        return slot in self.slots()

    def label(self, slot: int) -> str:
        """The slot's label, ``"sig<slot>"`` when it has none (as :meth:`SignatureSet.label`); "" for a colour code."""
        if not 1 <= slot <= 7:
            return ""
        if self.hs is not None:
            return self.hs.label(slot)
        assert self.prm is not None
        return self.prm.labels[slot - 1] or f"sig{slot}"

    def colour(self, slot: int) -> tuple[int, int, int]:
        """An RGB colour to draw the slot's blocks in (a colour code: its first member's)."""
        if slot > 7:  # a colour code: its first octal digit is its first member's signature
            slot = int(f"{slot:o}"[0])
        if self.hs is not None:
            return signature_colour(self.hs, slot) if slot in self.hs else (255, 255, 255)
        assert self.prm is not None
        sig = self.prm.signatures[slot - 1] if 1 <= slot <= 7 else None
        if sig is None or not sig.is_set or sig.rgb == 0:
            return (255, 255, 255)
        return (sig.rgb >> 16 & 255, sig.rgb >> 8 & 255, sig.rgb & 255)

    def summary(self) -> str:
        """``"1 suit, 2 flag red"``: the slots in use and their labels."""
        return ", ".join(f"{slot} {self.label(slot)}".rstrip() for slot in self.slots())


def read_signature_file(
    path: str | None, argument: str = "--signatures", *, console: Console | None = None
) -> SignatureFile:
    """Read a signature file in either format, decided by its content; the bundled set when ``path`` is None.

    Warns on ``console`` (stderr) about a slot another one shadows
    (:func:`shadowed_slots`).

    Raises
    ------
    UsageError
        The file is missing, unreadable, neither format, malformed, or has
        no signature in use.
    """
    from pyxy import sample

    console = console if console is not None else Console()
    if path is None:
        loaded = SignatureFile(None, "json", hs=sample.astronaut_signatures())
    else:
        kind = file_signature_format(path, argument)
        loaded = _read_prm(path, argument) if kind == "prm" else _read_json(path, argument)
    if not loaded.slots():
        if loaded.format == "json":
            raise UsageError(argument, f"{path!r} has no enabled signature", 'add one, or set "enabled": true')
        raise UsageError(argument, f"{path!r} has no signature set", "teach one with 'pyxy teach --firmware'")
    for hidden, by in shadowed_slots(loaded):
        console.warn(_shadow_message(loaded, hidden, by))
    return loaded


def _read_json(path: str, argument: str) -> SignatureFile:
    from pyxy.errors import SignatureError
    from pyxy.signatures import SignatureSet

    try:
        sigs = SignatureSet.load(path)
    except OSError as exc:
        raise UsageError(argument, f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    except SignatureError as exc:
        example = resources.files("pyxy") / "data" / "astronaut.json"
        raise UsageError(argument, str(exc), f"the bundled {example} shows the format") from None
    return SignatureFile(path, "json", hs=sigs)


def _read_prm(path: str, argument: str) -> SignatureFile:
    from pyxy.errors import PrmError
    from pyxy.firmware.prm import read_prm

    try:
        prm = read_prm(path)
    except OSError as exc:
        raise UsageError(argument, f"cannot read {path!r}: {exc.strerror or exc}", None) from None
    except PrmError as exc:
        raise UsageError(
            argument, f"{path!r} looks like a PixyMon .prm (XML) but {exc}", "export it again from PixyMon"
        ) from None
    return SignatureFile(path, "prm", prm=prm)


def shadowed_slots(signatures: SignatureFile) -> list[tuple[int, int]]:
    """Slots that can never be reported, as ``(hidden slot, lower slot hiding it)`` pairs.

    Where signatures overlap the lowest slot wins (pyxy's lookup and Pixy's
    colour table alike), so a slot whose every colour a lower slot accepts
    too is never reported: a duplicate taught twice, or one taught inside
    another. HS signatures compare their boxes (range applied; hue as an
    arc of the circle); firmware signatures their run-time (u, v) boxes.
    Only slots in use count. The library does not warn about this (a
    program may mean it); the verbs that load signatures do.
    """
    pairs: list[tuple[int, int]] = []
    slots = signatures.slots()
    if signatures.hs is not None:
        masks = {slot: _level_masks(signatures.hs[slot]) for slot in slots}
        for i, hidden in enumerate(slots):
            by = next((low for low in slots[:i] if (masks[hidden] <= masks[low]).all()), None)
            if by is not None:
                pairs.append((hidden, by))
        return pairs
    from pyxy.firmware.signature import runtime_boxes

    assert signatures.prm is not None
    boxes = runtime_boxes(signatures.prm.signatures, signatures.prm.params)
    for i, hidden in enumerate(slots):
        u_min, u_max, v_min, v_max = boxes[hidden - 1]
        for low in slots[:i]:
            lu_min, lu_max, lv_min, lv_max = boxes[low - 1]
            if lu_min <= u_min and u_max <= lu_max and lv_min <= v_min and v_max <= lv_max:
                pairs.append((hidden, low))
                break
    return pairs


def _level_masks(sig: Signature) -> np.ndarray:
    """``bool[3, 256]``: the hue, saturation and value levels ``sig`` accepts (range applied)."""
    levels = np.arange(256)
    masks = np.zeros((3, 256), bool)
    for row, (lo, hi) in enumerate(sig.effective_box()):
        masks[row] = (levels >= lo) & (levels <= hi) if lo <= hi else (levels >= lo) | (levels <= hi)
    return masks


def _shadow_message(signatures: SignatureFile, hidden: int, by: int) -> str:
    def name(slot: int) -> str:
        label = signatures.label(slot)
        return f"slot {slot} ({label!r})" if label != f"sig{slot}" else f"slot {slot}"

    if signatures.hs is not None:
        same = signatures.hs[hidden].effective_box() == signatures.hs[by].effective_box()
    else:
        from pyxy.firmware.signature import runtime_boxes

        assert signatures.prm is not None
        boxes = runtime_boxes(signatures.prm.signatures, signatures.prm.params)
        same = bool((boxes[hidden - 1] == boxes[by - 1]).all())
    how = "is identical to" if same else "lies inside"
    return (
        f"{signatures.name}: {name(hidden)} {how} {name(by)}, and the lower slot wins where they overlap: "
        f"{name(hidden)} will never be reported (re-teach one of them, or disable one)"
    )


def hs_from_prm(prm: PrmFile, console: Console, source: str = "the .prm") -> SignatureSet:
    """The firmware signatures of a ``.prm`` as HS signatures (:func:`pyxy.firmware.to_hs_signature`).

    Each result accepts every colour Pixy reports for its signature, with
    the slot's "Signature N range" applied, and usually more: the two
    colour spaces' boxes do not map onto each other. Labels and colour-code
    flags are kept. A slot with no HS equivalent is skipped with a warning.
    """
    from pyxy.errors import SignatureError
    from pyxy.firmware.convert import to_hs_signature
    from pyxy.signatures import SignatureSet

    sigs = SignatureSet()
    for i, fw in enumerate(prm.signatures):
        if not fw.is_set:
            continue
        try:
            try:
                sigs[i + 1] = to_hs_signature(fw, prm.params, slot=i + 1, label=prm.labels[i])
            except SignatureError:  # a box too narrow for the 64**3 grid: try the 128**3 one
                sigs[i + 1] = to_hs_signature(fw, prm.params, slot=i + 1, label=prm.labels[i], step=2)
        except SignatureError as exc:
            console.warn(f"{source}: slot {i + 1} skipped: {exc}")
    if not sigs:
        raise UsageError(None, f"{source} has no signature that converts to an HS signature", "re-teach it")
    return sigs


def load_signatures(
    path: str | None, argument: str = "--signatures", *, console: Console | None = None
) -> SignatureSet:
    """The HS signature set in ``path`` (JSON, or a ``.prm`` converted), or the bundled astronaut set for None.

    For verbs that need pyxy's own signatures (``export-c``, ``emulate``): a
    PixyMon ``.prm`` is converted with :func:`hs_from_prm`, and a note on
    ``console`` (stderr) says so. Verbs that can run Pixy's firmware
    pipeline use :func:`read_signature_file` instead.
    """
    console = console if console is not None else Console()
    loaded = read_signature_file(path, argument, console=console)
    if loaded.hs is not None:
        return loaded.hs
    assert loaded.prm is not None
    sigs = hs_from_prm(loaded.prm, console, loaded.name)
    console.info(
        f"{loaded.name} is a PixyMon .prm (firmware (u, v) signatures): converted to pyxy's "
        f"HS signatures (slots {', '.join(map(str, sigs))}; approximate: each accepts every colour Pixy reports "
        "for its slot, and usually more; 'pyxy convert' writes them to a JSON file)"
    )
    return sigs
