"""Tests of the ``pyxy teach`` and ``pyxy track`` verbs (:mod:`pyxy.cli.teach`, :mod:`pyxy.cli.track`).

Tests call ``main([...])`` in-process with images and a real MJPG video
written into ``tmp_path``; outputs are read back from the files and from
stdout/stderr.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

import pyxy
from conftest import DATA
from pyxy.cli import main
from pyxy.teach import teach

RED, ORANGE, BLUE = (200, 28, 36), (235, 118, 22), (36, 72, 200)


def scene(shift: int = 0) -> np.ndarray:
    """A 200x320 grey desk with a red box (columns 40+shift..99+shift, rows 50..99) and a blue box."""
    rng = np.random.default_rng(shift)
    rgb = np.clip(rng.normal(120, 3, (200, 320, 3)), 0, 255).astype(np.uint8)
    rgb[50:100, 40 + shift : 100 + shift] = RED
    rgb[120:170, 200:260] = BLUE
    return rgb


def write_png(path: Path, rgb: np.ndarray) -> Path:
    assert cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    return path


@pytest.fixture
def image(tmp_path: Path) -> Path:
    return write_png(tmp_path / "desk.png", scene())


@pytest.fixture
def sigs_file(tmp_path: Path, image: Path) -> Path:
    out = tmp_path / "sigs.json"
    assert main(["teach", str(image), "--point", "70,75", "--label", "red", "--out", str(out), "--quiet"]) == 0
    assert main(["teach", str(image), "--point", "230,145", "--signature", "2", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture
def video(tmp_path: Path) -> Path:
    """An 8-frame MJPG AVI: the red box moves 5 px right per frame."""
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 10.0, (320, 200))
    assert writer.isOpened()
    for i in range(8):
        writer.write(cv2.cvtColor(scene(5 * i), cv2.COLOR_RGB2BGR))
    writer.release()
    return path


def json_lines(text: str) -> list[dict[str, object]]:
    return [json.loads(line) for line in text.splitlines()]


def one_error_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


# --------------------------------------------------------------------------- teach


def test_teach_point_creates_the_file_and_reports(
    tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "new.json"
    assert main(["teach", str(image), "--point", "70,75", "--label", "ball", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    sigs = pyxy.SignatureSet.load(out)
    assert list(sigs) == [1]
    sig = sigs[1]
    assert sig.label == "ball"
    assert sig.wraps
    assert sig == teach(scene(), point=(70, 75), label="ball")
    assert re.search(
        r"signature 1 'ball': red, hue \d+\.\.\d+ \(wraps through 0\), saturation \d+\.\.\d+", captured.out
    )
    assert re.search(r"selects \d+% of the region and 0\.0% of the rest of the image; the largest block", captured.out)
    # 60x50 = 3000 px of 64000: 4.7 %, in one block.
    assert "selects 4.7% of the 320x200 px image (3000 px) in 1 block" in captured.out
    assert "largest block 60x50 px" in captured.out
    assert "created" in captured.err


def test_teach_adds_and_replaces_slots(tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sigs.json"
    assert main(["teach", str(image), "--roi", "50,60,40,30", "--label", "red", "--out", str(out)]) == 0
    assert main(["teach", str(image), "--roi", "210,130,40,30", "--signature", "3", "--out", str(out)]) == 0
    sigs = pyxy.SignatureSet.load(out)
    assert list(sigs) == [1, 3]
    assert sigs.label(3) == "sig3"
    assert not sigs[3].wraps
    # Replace slot 1 from the blue box, after disabling it and marking it a colour code: the
    # label and the colour-code flag stay, the slot is enabled again.
    sigs[1] = dataclasses.replace(sigs[1], color_code=True)
    sigs.disable(1)
    sigs.save(out)
    capsys.readouterr()
    assert main(["teach", str(image), "--point", "230,145", "--range", "1.5", "--out", str(out)]) == 0
    sigs = pyxy.SignatureSet.load(out)
    assert sigs.is_enabled(1)
    assert sigs[1].label == "red"
    assert sigs[1].color_code
    assert sigs[1].range == 1.5
    blue = teach(scene(), point=(230, 145))
    assert (sigs[1].hue, sigs[1].saturation) == (blue.hue, blue.saturation)
    assert "range 1.5 (tracks hue" in capsys.readouterr().out


def test_teach_json(tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sigs.json"
    assert main(["teach", str(image), "--roi", "210,130,40,30", "--signature", "4", "--out", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    (record,) = json_lines(captured.out)
    assert record["type"] == "signature"
    assert record["slot"] == 4
    assert record["action"] == "added"
    assert record["sample_px"] == 40 * 30
    assert record["selected_px"] == 60 * 50
    assert record["blocks"] == 1
    assert record["largest_block"] == [200, 120, 60, 50]
    assert record["wraps"] is False
    assert record["hue"] == list(pyxy.SignatureSet.load(out)[4].hue)


def test_teach_preview_highlights_the_selected_pixels(
    tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    preview = tmp_path / "preview.png"
    args = ["teach", str(image), "--point", "70,75", "--out", str(tmp_path / "s.json"), "--preview", str(preview)]
    assert main(args) == 0
    shown = cv2.cvtColor(cv2.imread(str(preview)), cv2.COLOR_BGR2RGB)
    original = scene()
    assert shown.shape == original.shape
    assert (shown[60:90, 50:90] == original[60:90, 50:90]).all()  # the red box, inside the outline: as it is
    assert (shown[130:160, 210:250].astype(int).sum(axis=2) < original[130:160, 210:250].astype(int).sum(axis=2)).all()
    desk = shown[5:40, 150:190]
    assert (desk[..., 0] == desk[..., 1]).all()  # grey
    assert desk.max() < 70  # and dimmed
    assert f"wrote {preview}" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--out", "{out}"], "one of the arguments --roi --point is required"),
        (["--roi", "1,2,3,4", "--point", "5,5", "--out", "{out}"], "not allowed with argument"),
        (["--roi", "1,2,3", "--out", "{out}"], "--roi: must be X,Y,W,H"),
        (["--roi", "1,2,0,3", "--out", "{out}"], "width and height must be > 0"),
        (["--point", "a,b", "--out", "{out}"], "--point: must be X,Y"),
        (["--point", "5,5", "--signature", "8", "--out", "{out}"], "--signature: must be a signature slot 1..7"),
        (["--point", "5,5", "--range", "0", "--out", "{out}"], "--range: must be a number"),
        (["--point", "5,5", "--range", "nan", "--out", "{out}"], "--range: must be a number"),
        (["--point", "70,75"], "the following arguments are required: --out"),
    ],
)
def test_teach_usage_errors(
    tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    out = tmp_path / "sigs.json"
    assert main(["teach", str(image), *(a.replace("{out}", str(out)) for a in argv)]) == 2
    captured = capsys.readouterr()
    line = one_error_line(captured.err)
    assert needle in line
    assert "hint:" in line
    assert captured.out == ""
    assert not out.exists()


@pytest.mark.parametrize(
    ("region", "needle"),
    [
        (["--point", "160,20"], "grey"),
        (["--roi", "150,10,30,30"], "grey"),
        (["--roi", "400,10,30,30"], "outside the 320x200 image"),
        (["--point", "320,0"], "outside the 320x200 image"),
        (["--roi", "60,60,3,3"], "too small"),
    ],
)
def test_teach_errors_say_why(
    tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str], region: list[str], needle: str
) -> None:
    out = tmp_path / "sigs.json"
    assert main(["teach", str(image), *region, "--out", str(out)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith(f"pyxy teach: error: {region[0]} {region[1]}: ")
    assert needle in line
    assert "320x200 px" in line  # the hint gives the image size
    assert not out.exists()


def test_teach_refuses_to_overwrite_a_broken_file(
    tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sigs.json"
    out.write_text('{"format": "pyxy-signatures", "version": 1, "signatures": [')
    before = out.read_bytes()
    assert main(["teach", str(image), "--point", "70,75", "--out", str(out)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "--out: cannot add to it" in line
    assert "truncated" in line
    assert out.read_bytes() == before


@pytest.mark.parametrize("what", ["missing image", "not an image", "out is a folder", "no such folder"])
def test_teach_unreadable_input_or_output(
    tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str], what: str
) -> None:
    source, out = str(image), str(tmp_path / "sigs.json")
    if what == "missing image":
        source = str(tmp_path / "nope.png")
    elif what == "not an image":
        (tmp_path / "text.png").write_text("hello")
        source = str(tmp_path / "text.png")
    elif what == "out is a folder":
        out = str(tmp_path)
    else:
        out = str(tmp_path / "no" / "sigs.json")
    assert main(["teach", source, "--point", "70,75", "--out", out]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert ("IMAGE" in line) == what.endswith("image")
    assert ("--out" in line) != what.endswith("image")


def test_teach_and_track_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["teach", "--help"]) == 0
    out = capsys.readouterr().out
    assert "\n  pyxy teach " in out
    for flag in ("--roi", "--point", "--signature", "--label", "--range", "--out", "--preview", "--json"):
        assert flag in out
    assert main(["track", "--help"]) == 0
    out = capsys.readouterr().out
    assert "\n  pyxy track " in out
    for flag in ("--signatures", "--out", "--frames", "--min-area", "--json"):
        assert flag in out
    assert main(["--help"]) == 0
    listing = capsys.readouterr().out
    assert "teach" in listing
    assert "track" in listing


# --------------------------------------------------------------------------- track: images


def test_track_image_table(image: Path, sigs_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["track", str(image), "--signatures", str(sigs_file)]) == 0
    captured = capsys.readouterr()
    sigs = pyxy.SignatureSet.load(sigs_file)
    blocks = pyxy.Pipeline(sigs).process(scene())
    assert blocks.table(sigs) in captured.out
    assert [b.signature for b in blocks] == [1, 2]
    assert f"{image}: 320x200 px" in captured.out
    assert re.search(
        r"1 frame, 2\.00 blocks per frame \(2 in all\); pipeline [\d.]+ (µs|ms) per frame \(median\) = "
        r"[\d.]+% of Pixy's 20 ms frame budget",
        captured.err,
    )
    assert "\r" not in captured.err  # no progress line when stderr is not a terminal


def test_track_image_json_and_out(
    tmp_path: Path, image: Path, sigs_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "boxes.png"
    assert main(["track", str(image), "--signatures", str(sigs_file), "--json", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    records = json_lines(captured.out)
    assert [r["type"] for r in records] == ["frame", "block", "block", "summary"]
    frame, red, blue, summary = records
    assert frame == {"type": "frame", "frame": 0, "blocks": 2, "time_us": frame["time_us"]}
    assert (red["label"], red["left"], red["top"], red["width"], red["height"]) == ("red", 40, 50, 60, 50)
    assert blue["signature"] == 2
    assert red["frame"] == blue["frame"] == 0
    assert summary["frames"] == 1
    assert summary["kind"] == "image"
    assert summary["blocks_per_frame"] == 2.0
    assert summary["out"] == str(out)
    drawn = cv2.imread(str(out))
    assert drawn.shape == (200, 320, 3)
    assert not np.array_equal(cv2.cvtColor(drawn, cv2.COLOR_BGR2RGB), scene())


# --------------------------------------------------------------------------- track: video


def test_track_video_json(video: Path, sigs_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["track", str(video), "--signatures", str(sigs_file), "--json"]) == 0
    records = json_lines(capsys.readouterr().out)
    frames = [r for r in records if r["type"] == "frame"]
    reds = [r for r in records if r["type"] == "block" and r["signature"] == 1]
    assert [f["frame"] for f in frames] == list(range(8))
    assert [r["frame"] for r in reds] == list(range(8))
    # MJPG blurs the edges a little; the box moves 5 px per frame.
    assert [r["x"] for r in reds] == pytest.approx([70 + 5 * i for i in range(8)], abs=1)
    summary = records[-1]
    assert summary["type"] == "summary"
    assert summary["kind"] == "video"
    assert summary["frames"] == 8
    assert summary["blocks"] == sum(f["blocks"] for f in frames)


def test_track_video_table_out_and_frames(
    tmp_path: Path, video: Path, sigs_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "boxes.avi"
    args = ["track", str(video), "--signatures", str(sigs_file), "--out", str(out), "--frames", "5"]
    assert main(args) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0].split() == ["frame", "#", "sig", "label", "x", "y", "width", "height", "angle", "area"]
    assert sorted({int(line.split()[0]) for line in lines[1:]}) == [0, 1, 2, 3, 4]
    assert re.search(r"clip\.avi: 5 frames, 2\.00 blocks per frame \(10 in all\)", captured.err)
    assert f"wrote {out}" in captured.err
    capture = cv2.VideoCapture(str(out))
    frames = 0
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        assert frame.shape == (200, 320, 3)
        frames += 1
    capture.release()
    assert frames == 5
    assert sorted(os.listdir(tmp_path)) == sorted(["boxes.avi", "clip.avi", "desk.png", "sigs.json"])


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        ("missing", "no such file"),
        ("garbage", "cannot read"),
        ("camera", "cannot open camera 57"),
        ("folder", "is a directory"),
    ],
)
def test_track_unreadable_input(
    tmp_path: Path, sigs_file: Path, capsys: pytest.CaptureFixture[str], make: str, needle: str
) -> None:
    source = {"missing": "gone.avi", "garbage": "junk.avi", "camera": "57", "folder": "."}[make]
    if make == "garbage":
        (tmp_path / source).write_bytes(b"not a video at all" * 10)
    path = source if make == "camera" else str(tmp_path / source)
    assert main(["track", path, "--signatures", str(sigs_file)]) == 2
    captured = capsys.readouterr()
    line = one_error_line(captured.err)
    assert line.startswith("pyxy track: error: INPUT: ")
    assert needle in line
    assert captured.out == ""


@pytest.mark.parametrize(
    ("out", "needle"),
    [("boxes.png", "needs a video file"), ("boxes.xyz", "needs a video file"), ("no/x.avi", "folder")],
)
def test_track_video_bad_out(
    tmp_path: Path, video: Path, sigs_file: Path, capsys: pytest.CaptureFixture[str], out: str, needle: str
) -> None:
    before = sorted(os.listdir(tmp_path))
    assert main(["track", str(video), "--signatures", str(sigs_file), "--out", str(tmp_path / out)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "--out" in line
    assert needle in line
    assert sorted(os.listdir(tmp_path)) == before


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["{image}"], "--signatures: is required (except with --mode line)"),
        (["{image}", "--signatures", "{missing}"], "no such file"),
        (["{image}", "--signatures", "{sigs}", "--frames", "0"], "--frames: must be a positive integer"),
        (["{image}", "--signatures", "{sigs}", "--out", "{tmp}/boxes"], "no file extension"),
    ],
)
def test_track_usage_errors(
    tmp_path: Path, image: Path, sigs_file: Path, capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    values = {"{image}": str(image), "{missing}": str(tmp_path / "none.json"), "{sigs}": str(sigs_file)}
    args = [values.get(a, a.replace("{tmp}", str(tmp_path))) for a in argv]
    assert main(["track", *args]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert needle in line
    assert "hint:" in line


def test_progress_line_format(capsys: pytest.CaptureFixture[str]) -> None:
    # What a terminal sees while a video is processed (main() enables it only when stderr is a TTY).
    from pyxy.cli.track import _Progress

    progress = _Progress(enabled=True, total=10)
    progress.update(5, final=True)
    progress.clear()
    err = capsys.readouterr().err
    assert re.match(r"\rframe 5/10 \(50%\), [\d.]+ fps, \d+ s left", err)
    assert err.endswith("\r")
    _Progress(enabled=False, total=10).update(5, final=True)
    assert capsys.readouterr().err == ""


def test_teach_reports_the_region_and_the_rest_and_narrows_against_the_rest(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The issue's case: a box around a red saucer on red-brown wood."""
    coffee = str(DATA / "coffee.png")
    out = tmp_path / "sigs.json"
    assert main(["teach", coffee, "--roi", "76,69,405,320", "--out", str(out)]) == 0
    narrowed = capsys.readouterr()
    assert "signature 1: red, hue 254..10" in narrowed.out
    assert re.search(
        r"selects 52% of the region and 1\.0% of the rest of the image; the largest block is 1\.0x", narrowed.out
    )
    assert "(narrowed to reject the rest of the image)" in narrowed.out
    assert "warning" not in narrowed.err
    assert main(["teach", coffee, "--roi", "76,69,405,320", "--out", str(out), "--no-negatives", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["narrowed"] is False
    assert record["rest_share"] > 0.5
    assert record["rest_is"] == "rest"
    assert record["colour"] == "red"
    assert main(["teach", coffee, "--roi", "76,69,405,320", "--out", str(out), "--no-negatives"]) == 0
    plain = capsys.readouterr()
    assert "warning: the signature also selects 78% of the rest of the image" in plain.err
    assert "teach from a box inside the object" in plain.err


def test_teach_warns_when_the_roi_is_clipped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    red = tmp_path / "red.png"
    assert cv2.imwrite(str(red), np.full((200, 320, 3), (36, 28, 200), np.uint8))  # BGR: red
    assert main(["teach", str(red), "--roi", "300,180,35,40", "--out", str(tmp_path / "s.json")]) == 0
    assert "reaches outside the 320x200 image: taught from the 400 px inside it, not 1400" in capsys.readouterr().err
