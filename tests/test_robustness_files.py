"""File faults (issue 15, "Files"): the atomic writer under a umask, through
symlinks and after ``kill -9``; ``.prm`` labels XML cannot hold; signature
files that used to raise builtin errors; loose checks on ranges.

Each test here failed before its fix. The longer versions (many kills, many
thousands of mutated files) are ``benchmarks/soak_files.py``.
"""

from __future__ import annotations

import json
import os
import random
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

import pyxy
from pyxy._atomic import write_atomic
from pyxy.errors import PrmError, SignatureError
from pyxy.firmware import read_prm, write_prm
from pyxy.firmware.prm import format_prm, parse_prm

posix_only = pytest.mark.skipif(os.name != "posix", reason="umask, symlinks and SIGKILL as on POSIX")


def orphans(folder: Path, name: str) -> list[str]:
    """Temporary files of the atomic writer for ``name`` in ``folder``."""
    return sorted(f for f in os.listdir(folder) if f.startswith(f".{name}.") and f.endswith(".tmp"))


@pytest.fixture
def umask_077() -> Iterator[None]:
    old = os.umask(0o077)
    try:
        yield
    finally:
        os.umask(old)


# ---------------------------------------------------------------- 9: umask


@posix_only
@pytest.mark.usefixtures("umask_077")
def test_no_moment_of_a_save_widens_the_umask(tmp_path: Path) -> None:
    # A profile hook runs after every C call the save makes: a file created
    # there sees the process umask as any other thread would at that moment.
    seen: list[int] = []

    def probe(frame: Any, event: str, arg: Any) -> None:
        if event == "c_return":
            probe_path = tmp_path / "probe"
            fd = os.open(probe_path, os.O_CREAT | os.O_WRONLY, 0o666)
            os.close(fd)
            seen.append(stat.S_IMODE(os.stat(probe_path).st_mode))
            os.unlink(probe_path)

    sys.setprofile(probe)
    try:
        write_atomic(tmp_path / "new.json", b"new file")
        write_atomic(tmp_path / "new.json", b"replacing it")
    finally:
        sys.setprofile(None)
    assert seen, "the probe never ran"
    assert {mode for mode in seen} == {0o600}
    assert stat.S_IMODE(os.stat(tmp_path / "new.json").st_mode) == 0o600


@posix_only
@pytest.mark.usefixtures("umask_077")
def test_files_other_threads_create_during_saves_keep_the_umask(tmp_path: Path) -> None:
    stop = threading.Event()
    saves = 0

    def saver() -> None:
        nonlocal saves
        while not stop.is_set():
            target = tmp_path / f"saved{saves % 8}.json"
            write_atomic(target, b"x")
            target.unlink()  # a new file each time: the path that read the umask
            saves += 1

    old_interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    thread = threading.Thread(target=saver)
    thread.start()
    try:
        wide = 0
        for i in range(3000):
            path = tmp_path / f"created{i}"
            fd = os.open(path, os.O_CREAT | os.O_WRONLY, 0o666)
            os.close(fd)
            wide += stat.S_IMODE(os.stat(path).st_mode) & 0o077 != 0
            path.unlink()
    finally:
        stop.set()
        thread.join()
        sys.setswitchinterval(old_interval)
    assert saves > 0
    assert wide == 0


@posix_only
def test_a_private_file_stays_private_and_a_new_file_follows_the_umask(tmp_path: Path) -> None:
    path = tmp_path / "private.json"
    path.write_bytes(b"old")
    os.chmod(path, 0o600)
    write_atomic(path, b"new")
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    os.chmod(path, 0o664)
    write_atomic(path, b"newer")
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o664
    old = os.umask(0o027)
    try:
        write_atomic(tmp_path / "fresh.json", b"x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "fresh.json").st_mode) == 0o640


# ---------------------------------------------------------------- 10: symlinks


@posix_only
def test_saving_through_a_symlink_writes_its_target(tmp_path: Path) -> None:
    real = tmp_path / "real" / "sigs.json"
    real.parent.mkdir()
    real.write_bytes(b"old")
    os.chmod(real, 0o640)
    link = tmp_path / "link.json"
    link.symlink_to(os.path.relpath(real, tmp_path))  # a relative link
    pyxy.SignatureSet({1: pyxy.Signature(hue=(1, 2), saturation=(3, 4))}).save(link)
    assert link.is_symlink()
    assert os.readlink(link) == os.path.join("real", "sigs.json")
    assert pyxy.SignatureSet.load(real)[1].hue == (1, 2)
    assert stat.S_IMODE(os.stat(real).st_mode) == 0o640
    assert sorted(os.listdir(tmp_path)) == ["link.json", "real"]
    assert sorted(os.listdir(real.parent)) == ["sigs.json"]  # the temporary file was beside the target


@posix_only
def test_saving_through_a_chain_of_links_and_a_dangling_link(tmp_path: Path) -> None:
    real = tmp_path / "real.prm"
    first = tmp_path / "first.prm"
    second = tmp_path / "second.prm"
    first.symlink_to(second)
    second.symlink_to(real)  # dangling until the save creates real.prm
    write_prm(first, {}, labels={1: "ball"})
    assert first.is_symlink()
    assert second.is_symlink()
    assert read_prm(real).labels[0] == "ball"
    write_prm(first, {}, labels={1: "cube"})
    assert read_prm(real).labels[0] == "cube"
    assert sorted(os.listdir(tmp_path)) == ["first.prm", "real.prm", "second.prm"]


@posix_only
def test_a_symlink_loop_is_an_oserror_and_stays(tmp_path: Path) -> None:
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.symlink_to(b)
    b.symlink_to(a)
    with pytest.raises(OSError, match="symbolic links"):
        write_atomic(a, b"x")
    assert a.is_symlink()
    assert b.is_symlink()
    assert sorted(os.listdir(tmp_path)) == ["a.json", "b.json"]


# ---------------------------------------------------------------- 11: kill -9 during a save

_SAVER = textwrap.dedent(
    """
    import sys
    from pyxy._atomic import write_atomic
    data = bytes(2 * 1024 * 1024)
    print("ready", flush=True)
    while True:
        write_atomic(sys.argv[1], data)
    """
)


def _kill_mid_save(target: Path, rng: random.Random) -> bool:
    """Start a process that saves ``target`` in a loop, SIGKILL it while a temporary exists; True if one is left."""
    child = subprocess.Popen([sys.executable, "-c", _SAVER, str(target)], stdout=subprocess.PIPE)
    try:
        assert child.stdout is not None
        assert child.stdout.readline() == b"ready\n"
        time.sleep(rng.uniform(0.0, 0.05))
        deadline = time.monotonic() + 5.0
        while not orphans(target.parent, target.name) and time.monotonic() < deadline:
            pass
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
        if child.stdout is not None:
            child.stdout.close()
    return bool(orphans(target.parent, target.name))


@posix_only
def test_the_next_save_removes_what_a_killed_save_left(tmp_path: Path) -> None:
    target = tmp_path / "big.bin"
    rng = random.Random(15)
    left = 0
    for _ in range(4):
        left += _kill_mid_save(target, rng)
        write_atomic(target, b"after the kill")
        assert orphans(tmp_path, target.name) == []
        assert target.read_bytes() == b"after the kill"
    assert left > 0, "no kill landed mid-save: the test proved nothing"


@posix_only
def test_cleaning_leaves_other_names_and_live_writers_alone(tmp_path: Path) -> None:
    target = tmp_path / "sigs.json"
    others = [".sigs.json.bak", ".other.json.abcd1234.tmp", ".sigs.json.x.abcd1234.tmp", "sigs.json.abcd1234.tmp"]
    for name in others:
        (tmp_path / name).write_bytes(b"keep")
    # Two threads save the same file many times: neither may delete the other's temporary.
    errors: list[BaseException] = []
    payloads = [bytes([n]) * 100_000 for n in (1, 2)]

    def save(data: bytes) -> None:
        try:
            for _ in range(40):
                write_atomic(target, data)
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=save, args=(data,)) for data in payloads]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert target.read_bytes() in payloads
    assert sorted(os.listdir(tmp_path)) == sorted([*others, "sigs.json"])


# ---------------------------------------------------------------- 12: .prm labels and ranges


@pytest.mark.parametrize(
    "label",
    ["a\x01b", "\x00", "tab\x0bvertical", "\x1f", "\ufffe", "\uffff", "lone \ud800 surrogate", "\udfff"],
)
def test_labels_xml_cannot_hold_are_refused_at_write_time(tmp_path: Path, label: str) -> None:
    path = tmp_path / "bad.prm"
    with pytest.raises(PrmError, match="Signature label 3") as info:
        write_prm(path, {}, labels={3: label})
    assert info.value.key == "Signature label 3"
    assert "labels[3]" in str(info.value)
    assert not path.exists()
    assert os.listdir(tmp_path) == []


_ANY_TEXT = st.text(st.characters(codec=None, categories=None), max_size=12)


@given(label=_ANY_TEXT)
def test_every_label_write_prm_accepts_reads_back_the_same(label: str) -> None:
    try:
        text = format_prm({}, labels={1: label})
    except PrmError as exc:
        key = exc.key
    else:
        key = None
        assert parse_prm(text.encode("utf-8")).labels[0] == label
    assert key in (None, "Signature label 1")


def test_hand_built_template_entries_are_checked_too(tmp_path: Path) -> None:
    template = parse_prm(format_prm({}))
    bad = pyxy.firmware.PrmFile(
        template.signatures,
        template.params,
        template.labels,
        (*template.entries, pyxy.firmware.prm.PrmEntry("Camera\x02 mode", "INT8", "1")),
    )
    with pytest.raises(PrmError, match="key") as info:
        write_prm(tmp_path / "x.prm", {}, template=bad)
    assert info.value.key == "Camera\x02 mode"


@pytest.mark.parametrize(
    "value", ["1e39", "-1e39", "3.5e38", "1e400", "1" * 400], ids=["1e39", "-1e39", "3.5e38", "1e400", "400-digits"]
)
@pytest.mark.parametrize("key", ["Signature 2 range", "Min brightness", "Color code multiplier"])
def test_a_float_beyond_float32_is_a_clean_prm_error(value: str, key: str) -> None:
    text = f'<Pixy_parameters><data key="{key}" type="FLOAT32" value="{value}"/></Pixy_parameters>'
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(PrmError, match=key) as info:
            parse_prm(text)
    assert info.value.key == key


# ---------------------------------------------------------------- loose: hue as a set


@pytest.mark.parametrize("name", ["hue", "saturation", "value"])
@pytest.mark.parametrize("pair", [{10, 200}, frozenset({10, 200}), {10: 1, 200: 2}, {10: 1, 200: 2}.keys()])
def test_an_unordered_pair_is_refused(name: str, pair: Any) -> None:
    kwargs: dict[str, Any] = {"hue": (10, 200), "saturation": (10, 200)}
    kwargs[name] = pair
    with pytest.raises(SignatureError, match=f"{name} must be") as info:
        pyxy.Signature(**kwargs)
    assert "order" in str(info.value)


# ---------------------------------------------------------------- 13: hostile signature files


def _load_bytes(data: bytes) -> pyxy.SignatureSet:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sigs.json"
        path.write_bytes(data)
        return pyxy.SignatureSet.load(path)


_VALID = (
    b'{"format": "pyxy-signatures", "version": 1, "signatures": [\n'
    b'  {"slot": 1, "label": "ball", "hue": [4, 18], "saturation": [150, 255], "value": [0, 255], '
    b'"range": 1.5, "color_code": false, "enabled": true},\n'
    b'  {"slot": 3, "hue": [240, 3], "saturation": [170, 255]}\n]}\n'
)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"1" * 5000, "digits"),
        (b"[" * 100_000, "nested"),
        (b"[" * 100_000 + b"]" * 100_000, "nested"),
        (b'{"format": "pyxy-signatures", "version": ' + b"9" * 5000 + b"}", "digits"),
        (_VALID.replace(b"[4, 18]", b"[4, " + b"1" * 5000 + b"]"), "digits"),
        (_VALID.replace(b'"ball"', b"[" * 900 + b"]" * 900), "label"),
        (_VALID.replace(b'"pyxy-signatures"', b"[" * 900 + b"]" * 900), "format"),
    ],
    ids=["5000-digits", "deep-open", "deep-closed", "long-version", "long-hue", "deep-label", "deep-format"],
)
def test_hostile_json_is_a_signature_error(content: bytes, match: str) -> None:
    with pytest.raises(SignatureError, match=match) as info:
        _load_bytes(content)
    assert len(str(info.value)) < 400


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
_FIELDS = sorted({"slot", "label", "hue", "saturation", "value", "range", "color_code", "enabled"})


@given(
    entries=st.lists(st.dictionaries(st.sampled_from(_FIELDS), _JSON, max_size=8), max_size=8),
    top=st.dictionaries(st.sampled_from(["format", "version", "other"]), _JSON, max_size=2),
)
def test_random_signature_objects_give_sets_or_signature_errors(entries: list[Any], top: dict[str, Any]) -> None:
    obj = {"format": "pyxy-signatures", "version": 1, "signatures": entries, **top}
    try:
        data = json.dumps(obj).encode()
    except ValueError:  # pragma: no cover - json.dumps takes every strategy value
        return
    try:
        _load_bytes(data)
    except SignatureError:
        pass


def _edits(size: int) -> st.SearchStrategy[list[tuple[str, int, bytes]]]:
    """One to four byte flips, insertions or deletions in a file of ``size`` bytes."""
    edit = st.tuples(
        st.sampled_from(["flip", "insert", "delete"]), st.integers(0, size - 1), st.binary(min_size=1, max_size=3)
    )
    return st.lists(edit, min_size=1, max_size=4)


def _mutate(data: bytes, edits: list[tuple[str, int, bytes]]) -> bytes:
    out = bytearray(data)
    for kind, at, chunk in edits:
        at = min(at, len(out))
        if kind == "flip" and at < len(out):
            out[at] ^= chunk[0]
        elif kind == "insert":
            out[at:at] = chunk
        else:
            del out[at : at + len(chunk)]
    return bytes(out)


@given(edits=_edits(len(_VALID)))
def test_mutated_signature_files_give_sets_or_signature_errors(edits: list[tuple[str, int, bytes]]) -> None:
    try:
        _load_bytes(_mutate(_VALID, edits))
    except SignatureError:
        pass


_PRM = format_prm(
    {1: pyxy.firmware.FirmwareSignature(10351, 12371, 11360, -3883, -2867, -3374, rgb=0xDC5D37)},
    labels={1: "suit & <red>"},
).encode()


@given(edits=_edits(len(_PRM)))
def test_mutated_prm_files_give_files_or_prm_errors(edits: list[tuple[str, int, bytes]]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            parse_prm(_mutate(_PRM, edits))
        except PrmError:
            pass
