"""Signature files and the signature manager: save/load round trips, atomic
writes, every kind of bad file, per-signature range and colour-code flags."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import pyxy
from pyxy._atomic import write_atomic


def example_set() -> pyxy.SignatureSet:
    sigs = pyxy.SignatureSet(
        {
            1: pyxy.Signature(hue=(4, 18), saturation=(150, 255), label="suit"),
            3: pyxy.Signature(hue=(240, 3), saturation=(170, 255), value=(64, 255), label="red", range=1.5),
            7: pyxy.Signature(hue=(170, 195), saturation=(120, 255), label="tag", color_code=True),
        }
    )
    sigs.disable(7)
    return sigs


def test_save_load_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "sigs.json"
    sigs = example_set()
    sigs.save(path)
    loaded = pyxy.SignatureSet.load(path)
    assert loaded == sigs
    assert not loaded.is_enabled(7)
    assert loaded[3].range == 1.5
    assert loaded[7].color_code
    obj = json.loads(path.read_text())
    assert obj["format"] == "pyxy-signatures"
    assert obj["version"] == 1
    assert [entry["slot"] for entry in obj["signatures"]] == [1, 3, 7]


levels = st.integers(0, 255)


@st.composite
def signatures(draw: st.DrawFn) -> pyxy.Signature:
    s_lo, s_hi = sorted(draw(st.tuples(levels, levels)))
    v_lo, v_hi = sorted(draw(st.tuples(levels, levels)))
    return pyxy.Signature(
        hue=draw(st.tuples(levels, levels)),
        saturation=(s_lo, s_hi),
        value=(v_lo, v_hi),
        label=draw(st.text(max_size=12)),
        range=draw(st.floats(0.1, 10, allow_nan=False)),
        color_code=draw(st.booleans()),
    )


@given(
    slots=st.dictionaries(st.integers(1, 7), signatures(), max_size=7),
    disabled=st.sets(st.integers(1, 7)),
)
def test_round_trip_property(tmp_path_factory: pytest.TempPathFactory, slots: dict, disabled: set) -> None:
    sigs = pyxy.SignatureSet(slots)
    for slot in disabled & set(slots):
        sigs.disable(slot)
    path = tmp_path_factory.mktemp("sigs") / "s.json"
    sigs.save(path)
    assert pyxy.SignatureSet.load(path) == sigs


def test_missing_file_is_file_not_found(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        pyxy.SignatureSet.load(tmp_path / "nope.json")


def test_truncated_file(tmp_path: Path) -> None:
    path = tmp_path / "sigs.json"
    example_set().save(path)
    data = path.read_bytes()
    for cut in (1, len(data) // 2, len(data) - 3):
        path.write_bytes(data[:cut])
        with pytest.raises(pyxy.SignatureError, match=r"sigs\.json: truncated"):
            pyxy.SignatureSet.load(path)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"\xff\xfe\x00garbage", "not a text"),
        (b"hello", "not valid JSON"),
        (b"[]", "expected a JSON object"),
        (b'{"format": "other", "version": 1, "signatures": []}', '"format"'),
        (b'{"format": "pyxy-signatures", "version": 2, "signatures": []}', "version 2 is newer"),
        (b'{"format": "pyxy-signatures", "version": "1", "signatures": []}', '"version" must be'),
        (b'{"format": "pyxy-signatures", "version": 1, "signatures": {}}', '"signatures" must be a list'),
        (b'{"format": "pyxy-signatures", "version": 1, "signatures": [{"slot": 8, "hue": [1, 2], '
         b'"saturation": [1, 2]}]}', r'signatures\[0\]: "slot" must be in 1..7'),
        (b'{"format": "pyxy-signatures", "version": 1, "signatures": [{"slot": 1, "hue": [1, 300], '
         b'"saturation": [1, 2]}]}', r"signatures\[0\] \(slot 1\): hue hi must be in 0..255"),
        (b'{"format": "pyxy-signatures", "version": 1, "signatures": [{"slot": 1, "hue": [1, 2]}]}',
         "missing field 'saturation'"),
        (b'{"format": "pyxy-signatures", "version": 1, "signatures": [{"slot": 1, "hue": [1, 2], '
         b'"saturation": [1, 2], "colour": 1}]}', "unknown field"),
        (b'{"format": "pyxy-signatures", "version": 1, "signatures": [{"slot": 1, "hue": [1, 2], '
         b'"saturation": [1, 2], "range": -1}]}', "range must be"),
        (b'{"format": "pyxy-signatures", "version": 1, "signatures": [{"slot": 1, "hue": [1, 2], '
         b'"saturation": [1, 2]}, {"slot": 1, "hue": [1, 2], "saturation": [1, 2]}]}', "appears twice"),
    ],
)  # fmt: skip
def test_bad_files_name_what_is_wrong(tmp_path: Path, content: bytes, match: str) -> None:
    path = tmp_path / "bad.json"
    path.write_bytes(content)
    with pytest.raises(pyxy.SignatureError, match=match) as info:
        pyxy.SignatureSet.load(path)
    assert isinstance(info.value, ValueError)
    assert "bad.json" in str(info.value)


def test_save_is_atomic_and_keeps_permissions(tmp_path: Path) -> None:
    path = tmp_path / "sigs.json"
    example_set().save(path)
    mode = stat.S_IMODE(os.stat(path).st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask
    os.chmod(path, 0o640)
    pyxy.SignatureSet({1: pyxy.Signature(hue=(1, 2), saturation=(3, 4))}).save(path)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o640
    assert sorted(os.listdir(tmp_path)) == ["sigs.json"]  # no temporary file left


def test_failed_write_leaves_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "sigs.json"
    example_set().save(path)
    before = path.read_bytes()

    # The write itself fails (not bytes): the temporary file goes, the old file stays.
    with pytest.raises(TypeError):
        write_atomic(path, "not bytes")  # type: ignore[arg-type]
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["sigs.json"]


def test_unwritable_folder_raises_oserror(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        example_set().save(tmp_path / "missing-folder" / "sigs.json")
    target = tmp_path / "a-folder"
    target.mkdir()
    with pytest.raises(IsADirectoryError):
        example_set().save(target)
    assert sorted(os.listdir(tmp_path)) == ["a-folder"]


def test_manager_add_replace_remove_and_order() -> None:
    sigs = pyxy.SignatureSet()
    sigs[5] = pyxy.Signature(hue=(1, 2), saturation=(3, 4), label="five")
    sigs[2] = pyxy.Signature(hue=(1, 2), saturation=(3, 4), label="two")
    assert list(sigs) == [2, 5]
    sigs[2] = pyxy.Signature(hue=(9, 9), saturation=(3, 4), label="two again")
    assert sigs[2].label == "two again"
    del sigs[5]
    assert list(sigs) == [2]
    sigs.set_range(2, 2.0)
    assert sigs[2].range == 2.0
    with pytest.raises(pyxy.SignatureError, match="slot 4 is empty"):
        sigs.set_range(4, 2.0)


def test_range_scales_hue_and_saturation_about_the_centre() -> None:
    sig = pyxy.Signature(hue=(250, 6), saturation=(100, 200), value=(10, 20))
    assert sig.effective_box() == ((250, 6), (100, 200), (10, 20))
    wide = pyxy.Signature(hue=(250, 6), saturation=(100, 200), value=(10, 20), range=2.0)
    assert wide.effective_box() == ((244, 12), (50, 250), (10, 20))  # value is not scaled
    narrow = pyxy.Signature(hue=(10, 20), saturation=(100, 200), range=0.5)
    assert narrow.effective_box()[:2] == ((13, 18), (125, 175))
    everything = pyxy.Signature(hue=(0, 200), saturation=(0, 255), range=1.5)
    assert everything.effective_box()[:2] == ((0, 255), (0, 255))


def test_range_changes_what_is_classified() -> None:
    # Hue of (255, 60, 0) is 10 in HSV_FULL levels: outside (0, 6), inside at range 3.
    frame = np.array([[[255, 60, 0]]], np.uint8)
    hue = int(pyxy.hsv_full(frame)[0, 0, 0])
    assert hue == 10
    narrow = pyxy.Signature(hue=(0, 6), saturation=(100, 255))
    assert pyxy.classify(frame, narrow)[0, 0] == 0
    assert pyxy.classify(frame, pyxy.Signature(hue=(0, 6), saturation=(100, 255), range=3.0))[0, 0] == 1
