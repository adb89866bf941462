"""The studio's signature files: names the page gives, kept inside one folder; pyxy JSON and PixyMon ``.prm``.

Data flow::

    a name from the page --resolve_path(folder, name)--> (absolute path, "json" | "prm")
        refused (MessageError): not a string, empty, another extension, or a path that
        leads outside the folder ("..", an absolute path elsewhere, a symbolic link out)
    save:  SignatureSet --"json": SignatureSet.save (atomic)
                       --"prm":  pyxy.firmware.from_hs_signature per enabled slot
                                 --write_prm (atomic; an existing .prm keeps its other keys)
    load:  "json": SignatureSet.load; "prm": read_prm --to_hs_signature per set slot
    download: file_bytes(signatures, kind) --> the same content, for the page to save
"""

from __future__ import annotations

import json
import os
from typing import Any

from pyxy.errors import PyxyError
from pyxy.signatures import SignatureSet

__all__ = ["FILE_FORMATS", "MessageError", "file_bytes", "list_files", "load", "resolve_path", "save"]

#: Signature files the studio reads and writes, by extension.
FILE_FORMATS = {".json": "json", ".prm": "prm"}
_PRM_NOTE = "a .prm holds Pixy's (u, v) signatures: the conversion from hue and saturation boxes is approximate"


class MessageError(PyxyError, ValueError):
    """A message from the page that cannot be carried out; the text says why, for the page to show."""


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def resolve_path(folder: str, name: Any) -> tuple[str, str]:
    """``(absolute path, format)`` of the file ``name`` inside ``folder`` (an absolute, resolved path).

    Raises
    ------
    MessageError
        ``name`` is not a non-empty string, does not end in ``.json`` or
        ``.prm``, or leads outside ``folder`` (``..``, an absolute path
        elsewhere, a symbolic link pointing out).
    """
    if not isinstance(name, str) or not name.strip() or "\x00" in name or len(name) > 1000:
        raise MessageError(f"path must be a file name such as signatures.json, got {_show(name)}")
    target = os.path.realpath(os.path.join(folder, name))
    if os.path.commonpath([folder, target]) != folder or target == folder:
        raise MessageError(f"{name!r} is outside the studio's folder {folder}: give a file name inside it")
    kind = FILE_FORMATS.get(os.path.splitext(target)[1].lower())
    if kind is None:
        raise MessageError(f"{name!r}: end the name in .json (pyxy) or .prm (PixyMon)")
    return target, kind


def list_files(folder: str) -> list[str]:
    """The signature files directly in ``folder`` (names, sorted; at most 200)."""
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    found = [
        n for n in names
        if os.path.splitext(n)[1].lower() in FILE_FORMATS and os.path.isfile(os.path.join(folder, n))
    ]  # fmt: skip
    return sorted(found)[:200]


def _firmware(signatures: SignatureSet, template: Any) -> tuple[list[Any], list[str], list[str]]:
    """Seven firmware signatures and labels for ``signatures`` under the template's parameters, and notes."""
    from pyxy.firmware.convert import from_hs_signature
    from pyxy.firmware.signature import CL_NUM_SIGNATURES, FirmwareSignature, Params

    params = template.params if template is not None else Params()
    firmware = [FirmwareSignature.unset()] * CL_NUM_SIGNATURES
    labels = [""] * CL_NUM_SIGNATURES
    notes = []
    for slot, sig in signatures.enabled_items():
        try:
            firmware[slot - 1] = from_hs_signature(sig, params, slot=slot)
        except PyxyError as exc:
            notes.append(f"slot {slot} not written: {exc}")
            continue
        labels[slot - 1] = sig.label
    return firmware, labels, notes


def file_bytes(signatures: SignatureSet, kind: str) -> bytes:
    """``signatures`` as the content of a pyxy JSON file (``"json"``) or a PixyMon ``.prm`` (``"prm"``)."""
    if kind == "json":
        return (json.dumps(signatures.to_json(), indent=2) + "\n").encode()
    if kind != "prm":
        raise MessageError(f"format must be json or prm, got {_show(kind)}")
    from pyxy.firmware.prm import format_prm

    firmware, labels, _ = _firmware(signatures, None)
    return format_prm(firmware, None, labels).encode()


def save(signatures: SignatureSet, path: str, kind: str, name: str) -> list[str]:
    """Write ``signatures`` to ``path`` atomically as ``kind``; the notes for the page. ``name`` is the page's.

    Raises
    ------
    MessageError
        Nothing to save, an existing file in the way that is not a ``.prm``, or the write failed.
    """
    if not signatures:
        raise MessageError("there is no signature to save: teach one first")
    try:
        if kind == "json":
            signatures.save(path)
            return []
        from pyxy.firmware.prm import read_prm, write_prm

        template = None
        if os.path.exists(path):
            try:
                template = read_prm(path)
            except PyxyError as exc:
                raise MessageError(f"{name!r} exists and is not a PixyMon .prm ({exc}): give another name") from None
        firmware, labels, notes = _firmware(signatures, template)
        write_prm(path, firmware, None, labels, template=template)
    except OSError as exc:
        raise MessageError(f"cannot write {name!r}: {exc.strerror or exc}") from None
    return [*notes, _PRM_NOTE]


def load(path: str, kind: str, name: str) -> tuple[SignatureSet, list[str]]:
    """The signature set in ``path`` (a ``.prm`` converted to hue and saturation boxes), and notes for the page.

    Raises
    ------
    MessageError
        The file is missing, unreadable or malformed, or a ``.prm`` has no signature that converts.
    """
    try:
        if kind == "json":
            return SignatureSet.load(path), []
        return _from_prm(path)
    except FileNotFoundError:
        raise MessageError(f"no such file in the studio's folder: {name!r}") from None
    except IsADirectoryError:
        raise MessageError(f"{name!r} is a folder, not a signature file") from None
    except OSError as exc:
        raise MessageError(f"cannot read {name!r}: {exc.strerror or exc}") from None
    except MessageError:
        raise
    except PyxyError as exc:
        raise MessageError(f"{name!r}: {exc}") from None


def _from_prm(path: str) -> tuple[SignatureSet, list[str]]:
    from pyxy.firmware.convert import to_hs_signature
    from pyxy.firmware.prm import read_prm

    prm = read_prm(path)
    sigs = SignatureSet()
    notes = ["a .prm holds Pixy's (u, v) signatures: converted to hue and saturation boxes (approximate)"]
    for i, fw in enumerate(prm.signatures):
        if not fw.is_set:
            continue
        try:
            sigs[i + 1] = to_hs_signature(fw, prm.params, slot=i + 1, label=prm.labels[i])
        except PyxyError as exc:
            notes.append(f"slot {i + 1} skipped: {exc}")
    if not sigs:
        raise MessageError(f"{os.path.basename(path)!r} has no signature that converts to an HS signature")
    return sigs, notes
