"""Tests of issue 16's command-line items: what a newcomer hit, reproduced and now fixed.

Each test runs the real command (``main([...])`` in-process, or ``python -m
pyxy`` / an example script in a subprocess) on real files written to a
temporary folder: signature files in both formats (pyxy JSON and PixyMon
``.prm``), images, videos, folders that cannot be written.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest

from pyxy._atomic import AtomicTemporary
from pyxy.cli import main
from pyxy.errors import ParameterError

RED, BLUE = (200, 28, 36), (36, 72, 200)
ROOT = Path(__file__).parent.parent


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


def one_error_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


def json_lines(text: str) -> list[dict[str, object]]:
    return [json.loads(line) for line in text.splitlines()]


@pytest.fixture
def image(tmp_path: Path) -> Path:
    return write_png(tmp_path / "desk.png", scene())


@pytest.fixture
def video(tmp_path: Path) -> Path:
    """A 4-frame MJPG AVI: the red box moves 5 px right per frame."""
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 10.0, (320, 200))
    assert writer.isOpened()
    for i in range(4):
        writer.write(cv2.cvtColor(scene(5 * i), cv2.COLOR_RGB2BGR))
    writer.release()
    return path


@pytest.fixture
def sigs_json(tmp_path: Path, image: Path) -> Path:
    out = tmp_path / "sigs.json"
    assert main(["teach", str(image), "--point", "70,75", "--label", "red", "--out", str(out), "--quiet"]) == 0
    assert main(["teach", str(image), "--point", "230,145", "--signature", "2", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture
def read_only_dir(tmp_path: Path) -> Iterator[Path]:
    """A folder nobody can create files in: mode 0555, or for root (who ignores modes) immutable."""
    folder = tmp_path / "locked"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    done = subprocess.run(["chattr", "+i", str(folder)], capture_output=True, check=False)
    if done.returncode != 0 or os.access(folder, os.W_OK):  # pragma: no cover - depends on the filesystem
        pytest.skip("running as root on a filesystem without immutable folders: no folder is unwritable")
    yield folder
    subprocess.run(["chattr", "-i", str(folder)], check=True)


# --------------------------------------------------------------------------- small extras


def test_video_output_never_changes_the_umask(
    tmp_path: Path, video: Path, sigs_json: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # The video writer's commit used to set os.umask(0) for the whole process for a moment.
    previous = os.umask(0o027)
    try:

        def no_umask(mask: int) -> int:
            raise AssertionError("os.umask called")

        monkeypatch.setattr(os, "umask", no_umask)
        out = tmp_path / "boxes.avi"
        assert main(["track", str(video), "--signatures", str(sigs_json), "--out", str(out), "--quiet"]) == 0
        assert stat.S_IMODE(out.stat().st_mode) == 0o640  # 0666 & ~027, applied by the kernel
        out.chmod(0o604)  # replacing a file keeps its permissions
        assert main(["track", str(video), "--signatures", str(sigs_json), "--out", str(out), "--quiet"]) == 0
        assert stat.S_IMODE(out.stat().st_mode) == 0o604
    finally:
        monkeypatch.undo()
        os.umask(previous)
    capsys.readouterr()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_atomic_temporary_removes_what_a_killed_writer_left(tmp_path: Path) -> None:
    target = tmp_path / "out.avi"
    stale = tmp_path / ".out.avi.abcd1234.tmp.avi"  # a killed save's temporary: no live writer holds it
    stale.write_bytes(b"half a video")
    other = tmp_path / ".out.avi.notours.avi"
    other.write_bytes(b"someone else's")
    temporary = AtomicTemporary(target, suffix=".avi")
    assert not stale.exists()
    assert other.exists()
    assert temporary.path.endswith(".avi")
    Path(temporary.path).write_bytes(b"video")
    temporary.commit()
    assert target.read_bytes() == b"video"
    assert not Path(temporary.path).exists()
    temporary.discard()  # nothing left to discard
    with pytest.raises(ValueError, match="suffix"):
        AtomicTemporary(target, suffix="/../x")


def test_firmware_params_beyond_float32_are_a_parameter_error() -> None:
    # Params(min_brightness=1e39) raised numpy's RuntimeWarning (an error under -W error) in the float32 cast.
    from pyxy.firmware import Params

    for value in (1e39, -1e39, 10**400):
        with pytest.raises(ParameterError, match="min_brightness must be a finite number"):
            Params(min_brightness=value)
    with pytest.raises(ParameterError, match="color_code_multiplier"):
        Params(color_code_multiplier=3.5e38)
    assert Params(min_brightness=0.25).min_brightness == 0.25


# --------------------------------------------------------------------------- item 5: outputs checked first


def test_track_video_into_a_read_only_folder_is_a_usage_error(
    read_only_dir: Path, video: Path, sigs_json: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Was: "internal error: PermissionError ... (hint: this is a bug in pyxy)", exit 1.
    code = main(["track", str(video), "--signatures", str(sigs_json), "--out", str(read_only_dir / "out.avi")])
    captured = capsys.readouterr()
    assert code == 2
    line = one_error_line(captured.err)
    assert line.startswith("pyxy track: error: --out: cannot write in folder ")
    assert "internal error" not in line
    assert "hint:" in line
    assert captured.out == ""  # no frame was processed


def output_cases(folder: Path, image: Path, sigs: Path) -> list[tuple[list[str], Path]]:
    """Every verb's output option pointed into ``folder``: (argv, the output path)."""
    img, sig = str(image), str(sigs)
    cases = [
        (["demo", "--out"], "boxes.png"),
        (["track", img, "--signatures", sig, "--out"], "boxes.png"),
        (["teach", img, "--point", "70,75", "--out"], "sigs.json"),
        (["teach", img, "--point", "70,75", "--out", sig, "--preview"], "seen.png"),
        (["teach", img, "--point", "70,75", "--firmware", "--out"], "pixy.prm"),
        (["export-c", sig, "-o"], "sigs.h"),
        (["convert", sig], "pixy.prm"),
        (["line-demo", "--out"], "report"),
    ]
    return [([*argv, str(folder / name)], folder / name) for argv, name in cases]


def test_every_output_in_a_read_only_folder_fails_first(
    read_only_dir: Path, image: Path, sigs_json: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = sigs_json.read_bytes()
    for argv, _ in output_cases(read_only_dir, image, sigs_json):
        assert main(argv) == 2, argv
        captured = capsys.readouterr()
        line = one_error_line(captured.err)
        assert "cannot write in folder" in line, argv
        assert captured.out == "", argv  # failed before any result was printed
    assert sigs_json.read_bytes() == before
    assert list(read_only_dir.iterdir()) == []


def test_every_output_in_a_missing_folder_fails_first(
    tmp_path: Path, image: Path, sigs_json: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for argv, _ in output_cases(tmp_path / "no" / "such", image, sigs_json):
        assert main(argv) == 2, argv
        assert "does not exist" in one_error_line(capsys.readouterr().err), argv


def test_an_output_that_is_a_pipe_is_refused(
    tmp_path: Path, image: Path, sigs_json: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # pyxy replaces files by renaming a temporary onto them: never onto a FIFO or a device.
    folder = tmp_path / "pipes"
    folder.mkdir()
    for argv, path in output_cases(folder, image, sigs_json):
        if argv[0] == "line-demo":
            continue
        os.mkfifo(path)
        assert main(argv) == 2, argv
        assert "is not a regular file" in one_error_line(capsys.readouterr().err), argv
        path.unlink()


def test_line_demo_interrupted_leaves_no_folder_and_a_clean_error_line(tmp_path: Path) -> None:
    # Was: an empty folder left behind, and "error: interrupted" stuck onto the progress line.
    import pty
    import select
    import signal
    import time

    out = tmp_path / "report"
    master, slave = pty.openpty()
    process = subprocess.Popen(
        [sys.executable, "-m", "pyxy", "line-demo", "--out", str(out), "--seeds", "1"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave, cwd=tmp_path,
    )  # fmt: skip
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 120
    try:
        while b"simulating" not in seen and time.monotonic() < deadline:
            if select.select([master], [], [], 1.0)[0]:
                seen += os.read(master, 4096)
        assert b"simulating" in seen, seen
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=120) == 130
        while select.select([master], [], [], 0.5)[0]:
            try:
                chunk = os.read(master, 4096)
            except OSError:
                break
            if not chunk:
                break
            seen += chunk
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        os.close(master)
    text = seen.decode()
    assert "Traceback" not in text
    # On the terminal the error line starts at column 0: the progress line was cleared first.
    assert "\r\x1b[Kpyxy line-demo: error: interrupted" in text
    assert not out.exists()


# --------------------------------------------------------------------------- item 3: one signature format everywhere

FIXTURE_PRM = Path(__file__).parent / "data" / "firmware" / "pixy1_camera.prm"


def camera_scene() -> np.ndarray:
    """:func:`scene` with sensor-like noise on the boxes too, as a camera sees them (a flat colour teaches a
    (u, v) box a few units wide, which Pixy's strict tests then barely pass)."""
    rng = np.random.default_rng(1)
    return np.clip(scene().astype(np.int16) + rng.normal(0, 6, (200, 320, 3)), 0, 255).astype(np.uint8)


@pytest.fixture
def prm(tmp_path: Path) -> Path:
    """A .prm taught as Pixy teaches from a camera-like image: slot 1 the red box, slot 2 the blue one."""
    out = tmp_path / "pixy.prm"
    image = write_png(tmp_path / "camera.png", camera_scene())
    for slot, point, label in (("1", "70,75", "red"), ("2", "230,145", "blue")):
        argv = ["teach", str(image), "--point", point, "--firmware", "--signature", slot, "--label", label]
        assert main([*argv, "--out", str(out), "--quiet"]) == 0
    return out


def blocks_of(stdout: str) -> list[dict[str, object]]:
    return [r for r in json_lines(stdout) if r["type"] == "block"]


def test_a_prm_named_json_runs_pixys_firmware_pipeline_in_track_and_demo(
    tmp_path: Path, image: Path, prm: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Was: "not valid JSON". The content decides, not the extension.
    disguised = tmp_path / "taught.json"
    disguised.write_bytes(prm.read_bytes())
    capsys.readouterr()
    for argv in (["track", str(image)], ["demo", "--image", str(image), "--frames", "2"]):
        assert main([*argv, "--signatures", str(disguised), "--json"]) == 0, argv
        captured = capsys.readouterr()
        assert "is a PixyMon .prm" in captured.err
        assert "running Pixy's firmware pipeline" in captured.err
        assert "loading Pixy's firmware kernels" not in captured.err  # stderr is no terminal here
        blocks = blocks_of(captured.out)
        assert sorted(b["signature"] for b in blocks) == [1, 2]
        assert {b["label"] for b in blocks} == {"red", "blue"}
        summary = json_lines(captured.out)[-1]
        assert summary["engine"] == "firmware"
        assert summary["block_frame"] == [320, 200]  # Pixy's frame: the image is 320x200 too
        red = next(b for b in blocks if b["signature"] == 1)
        assert abs(int(red["x"]) - 70) <= 3
        assert abs(int(red["y"]) - 75) <= 3


def test_a_prm_is_drawn_where_its_blocks_are_in_a_larger_image(
    tmp_path: Path, prm: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    big = write_png(tmp_path / "big.png", cv2.resize(scene(), (640, 400), interpolation=cv2.INTER_NEAREST))
    out = tmp_path / "drawn.png"
    assert main(["track", str(big), "--signatures", str(prm), "--out", str(out), "--quiet"]) == 0
    drawn = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB)
    # The red box spans columns 80..199 of the larger image: its outline is drawn there, not at Pixy's 40..99.
    changed = np.any(drawn != cv2.cvtColor(cv2.imread(str(big)), cv2.COLOR_BGR2RGB), axis=2)
    columns = np.flatnonzero(changed[150])  # a row through the red box
    assert columns.min() <= 84
    assert columns.max() >= 195
    capsys.readouterr()


def test_export_c_and_emulate_convert_a_prm_and_say_so(
    tmp_path: Path, image: Path, prm: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    header = tmp_path / "sigs.h"
    assert main(["export-c", str(prm), "-o", str(header)]) == 0
    err = capsys.readouterr().err
    assert "converted to pyxy's HS signatures (slots 1, 2" in err
    assert "PYXY_SIGNATURE_TABLES" in header.read_text()
    done = subprocess.run(
        [sys.executable, "-m", "pyxy", "emulate", "--source", str(image), "--pty", "--frames", "2",
         "--signatures", str(prm)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "converted to pyxy's HS signatures" in done.stderr
    assert "Traceback" not in done.stderr


def test_a_json_file_named_prm_is_read_as_json(
    tmp_path: Path, image: Path, sigs_json: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    disguised = tmp_path / "really_json.prm"
    disguised.write_bytes(sigs_json.read_bytes())
    capsys.readouterr()
    assert main(["track", str(image), "--signatures", str(disguised), "--json"]) == 0
    captured = capsys.readouterr()
    assert "PixyMon" not in captured.err
    assert json_lines(captured.out)[-1]["engine"] == "hs"


def test_neither_format_is_one_clear_error(tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "sigs.json"
    junk.write_text("hello")
    assert main(["track", str(image), "--signatures", str(junk)]) == 2
    assert "--signatures" in one_error_line(capsys.readouterr().err)
    broken = tmp_path / "broken.json"
    broken.write_text("<Pixy_parameters><data key='signature1' type='INT8_ARRAY' value='!!'/></Pixy_parameters>")
    assert main(["track", str(image), "--signatures", str(broken)]) == 2
    assert "looks like a PixyMon .prm" in one_error_line(capsys.readouterr().err)


def test_teach_firmware_writes_the_format_its_out_names_or_refuses(
    tmp_path: Path, image: Path, sigs_json: Path, prm: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Was: teach --firmware --out x.json silently wrote XML into a .json file.
    out = tmp_path / "x.json"
    assert main(["teach", str(image), "--point", "70,75", "--firmware", "--out", str(out)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "names a pyxy JSON file, but --firmware teaches a PixyMon .prm" in line
    assert "x.prm" in line
    assert not out.exists()
    # A .prm name holding JSON, and a JSON name holding a .prm, are refused and left alone.
    disguised = tmp_path / "json_inside.prm"
    disguised.write_bytes(sigs_json.read_bytes())
    assert main(["teach", str(image), "--point", "70,75", "--firmware", "--out", str(disguised)]) == 2
    assert "holds pyxy JSON signatures" in one_error_line(capsys.readouterr().err)
    assert disguised.read_bytes() == sigs_json.read_bytes()
    prm_inside = tmp_path / "prm_inside.sigs"
    prm_inside.write_bytes(prm.read_bytes())
    assert main(["teach", str(image), "--point", "70,75", "--out", str(prm_inside)]) == 2
    assert "is a PixyMon .prm (XML)" in one_error_line(capsys.readouterr().err)
    assert prm_inside.read_bytes() == prm.read_bytes()


def test_convert_prm_to_json_and_back(
    tmp_path: Path, image: Path, prm: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pyxy.firmware import read_prm
    from pyxy.signatures import SignatureSet

    as_json = tmp_path / "converted.json"
    assert main(["convert", str(prm), str(as_json)]) == 0
    captured = capsys.readouterr()
    assert "slot 1 'red': u " in captured.out
    assert "accepts 100.0% of the colours the source accepts" in captured.out  # to_hs_signature's guarantee
    assert "wrote" in captured.err
    sigs = SignatureSet.load(as_json)
    assert [sigs.label(s) for s in sigs] == ["red", "blue"]
    # The converted JSON tracks the same boxes with pyxy's pipeline.
    assert main(["track", str(image), "--signatures", str(as_json), "--json", "--quiet"]) == 0
    blocks = blocks_of(capsys.readouterr().out)
    red = next(b for b in blocks if b["signature"] == 1)
    assert (red["x"], red["y"], red["width"], red["height"]) == (70, 75, 60, 50)

    back = tmp_path / "back.prm"
    assert main(["convert", str(as_json), str(back), "--json"]) == 0
    records = json_lines(capsys.readouterr().out)
    assert [r["slot"] for r in records if r["type"] == "signature"] == [1, 2]
    assert all(0.9 <= r["kept_share"] <= 1.0 for r in records if r["type"] == "signature")
    again = read_prm(back)
    assert again.labels[:2] == ("red", "blue")
    assert again.signatures[0].is_set
    assert again.signatures[1].is_set
    assert not again.signatures[2].is_set


def test_convert_into_an_existing_prm_keeps_its_other_parameters(
    tmp_path: Path, sigs_json: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pyxy.firmware import read_prm

    camera = tmp_path / "camera.prm"
    camera.write_bytes(FIXTURE_PRM.read_bytes())
    before = read_prm(camera)
    assert main(["convert", str(sigs_json), str(camera), "--quiet"]) == 0
    after = read_prm(camera)
    assert after.unknown == before.unknown
    assert after.params == before.params
    capsys.readouterr()


@pytest.mark.parametrize(
    ("source", "target", "needle"),
    [
        ("prm", "copy.prm", "is a PixyMon .prm already"),
        ("json", "copy.json", "is pyxy JSON already"),
        ("json", "copy.txt", "does not name a format by its extension"),
        ("json", "garbage.prm", "exists and is not a PixyMon parameter file"),
    ],
)
def test_convert_refuses_what_it_cannot_do(
    tmp_path: Path,
    sigs_json: Path,
    prm: Path,
    capsys: pytest.CaptureFixture[str],
    source: str,
    target: str,
    needle: str,
) -> None:
    (tmp_path / "garbage.prm").write_text("not xml at all")
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["convert", str(prm if source == "prm" else sigs_json), str(tmp_path / target)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert needle in line
    assert "hint:" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_convert_help_has_examples(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["convert", "--help"]) == 0
    out = capsys.readouterr().out
    assert "pyxy convert pixy.prm sigs.json" in out
    assert main(["--help"]) == 0
    assert "convert" in capsys.readouterr().out


# --------------------------------------------------------------------------- item 4: colour codes from the command line


def tag_image(path: Path, vertical: bool = False) -> Path:
    """A red patch and a blue one side by side (or red above blue): a two-colour tag."""
    rgb = np.full((200, 320, 3), 120, np.uint8)
    if vertical:
        rgb[40:80, 140:180], rgb[80:120, 140:180] = RED, BLUE
    else:
        rgb[60:100, 100:140], rgb[60:100, 140:180] = RED, BLUE
    return write_png(path, rgb)


@pytest.fixture
def tags(tmp_path: Path) -> tuple[Path, Path]:
    """A tag image and a signature file with red (slot 1) and blue (slot 2) taught with --color-code."""
    image = tag_image(tmp_path / "tag.png")
    sigs = tmp_path / "tags.json"
    assert main(["teach", str(image), "--roi", "105,65,30,30", "--color-code", "--out", str(sigs), "-q"]) == 0
    argv = ["teach", str(image), "--roi", "145,65,30,30", "--signature", "2", "--color-code", "--out", str(sigs)]
    assert main([*argv, "-q"]) == 0
    return image, sigs


def test_teach_color_code_flag(tags: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from pyxy.firmware import read_prm
    from pyxy.signatures import SignatureSet

    image, sigs = tags
    assert all(s.color_code for s in SignatureSet.load(sigs).values())
    # Re-teaching keeps the flag; --no-color-code clears it.
    assert main(["teach", str(image), "--roi", "105,65,30,30", "--out", str(sigs), "-q"]) == 0
    assert "in 1 block" in capsys.readouterr().out  # a colour-code patch alone is still shown while teaching
    assert SignatureSet.load(sigs)[1].color_code
    assert main(["teach", str(image), "--roi", "105,65,30,30", "--no-color-code", "--out", str(sigs), "-q"]) == 0
    assert not SignatureSet.load(sigs)[1].color_code
    capsys.readouterr()
    # The same with --firmware: the slot's type.
    out = tmp_path / "tags.prm"
    argv = ["teach", str(image), "--roi", "105,65,30,30", "--firmware", "--out", str(out), "--json"]
    assert main([*argv, "--color-code"]) == 0
    assert json.loads(capsys.readouterr().out)["color_code"] is True
    assert read_prm(out).signatures[0].is_color_code
    assert main([*argv, "--no-color-code"]) == 0
    assert not read_prm(out).signatures[0].is_color_code
    capsys.readouterr()


def test_track_shows_colour_codes_in_octal_with_their_angle(
    tags: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    image, sigs = tags
    capsys.readouterr()
    assert main(["track", str(image), "--signatures", str(sigs)]) == 0
    out = capsys.readouterr().out
    head = next(line for line in out.splitlines() if line.split()[:2] == ["#", "sig"])
    assert "angle" in head.split()
    row = out.splitlines()[out.splitlines().index(head) + 1].split()
    assert row[1:3] == ["10", "(0o12)"]  # members 1 and 2: octal 12, as decode shows it
    vertical = tag_image(tmp_path / "vertical.png", vertical=True)
    assert main(["track", str(vertical), "--signatures", str(sigs), "--json"]) == 0
    (block,) = blocks_of(capsys.readouterr().out)
    assert block["signature"] == 0o12
    assert block["code"] == "0o12"
    assert block["angle"] in (90, -90)  # a tag turned upright


def test_track_color_code_modes(tags: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    image, sigs = tags
    capsys.readouterr()

    def signatures(*extra: str) -> list[object]:
        assert main(["track", str(image), "--signatures", str(sigs), "--json", "--quiet", *extra]) == 0
        return sorted(b["signature"] for b in blocks_of(capsys.readouterr().out))  # type: ignore[type-var]

    assert signatures() == [0o12]  # enabled, the default
    assert signatures("--color-codes", "disabled") == [1, 2]
    assert signatures("--color-codes", "mixed") == [1, 2, 0o12]
    assert signatures("--color-codes", "only") == [0o12]
    # Touching patches are 1 px apart: at distance 0 no code forms, and patches of colour-code signatures are
    # not reported alone in the "enabled" mode.
    assert signatures("--color-code-distance", "0") == []
    assert main(["track", str(image), "--signatures", str(sigs), "--color-codes", "sometimes"]) == 2
    assert "--color-codes" in one_error_line(capsys.readouterr().err)


def test_drawn_labels_show_the_octal_code_and_the_angle() -> None:
    from pyxy import Block
    from pyxy.draw import block_label
    from pyxy.signatures import Signature, SignatureSet

    sigs = SignatureSet({1: Signature(hue=(0, 10), saturation=(100, 255), label="ball", color_code=True)})
    assert block_label(sigs, Block(signature=0o123, x=5, y=5, width=4, height=4, angle=-45)) == "0o123 -45deg"
    assert block_label(sigs, Block(signature=1, x=5, y=5, width=4, height=4)) == "ball"
    assert block_label(sigs, Block(signature=3, x=5, y=5, width=4, height=4)) == "sig3"


# --------------------------------------------------------------------------- item 9: shadowed slots, compile note


def write_sigs(path: Path, entries: list[dict[str, object]]) -> Path:
    path.write_text(json.dumps({"format": "pyxy-signatures", "version": 1, "signatures": entries}))
    return path


@pytest.mark.parametrize(
    ("slot2", "needle"),
    [
        ({"hue": [248, 4], "saturation": [197, 241]}, "slot 2 is identical to slot 1 ('red')"),
        ({"hue": [250, 2], "saturation": [200, 240], "value": [50, 255]}, "slot 2 lies inside slot 1 ('red')"),
        ({"hue": [156, 167], "saturation": [177, 239]}, None),
        ({"hue": [240, 10], "saturation": [150, 255]}, None),  # contains slot 1: slot 2 still gets the rest
    ],
)
def test_a_shadowed_slot_is_warned_about(
    tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str], slot2: dict[str, object], needle: str | None
) -> None:
    # Was: a duplicate in slot 2 was silently shadowed by slot 1.
    red = {"slot": 1, "label": "red", "hue": [248, 4], "saturation": [197, 241]}
    sigs = write_sigs(tmp_path / "dup.json", [red, {"slot": 2, **slot2}])
    for argv in (["track", str(image)], ["demo", "--image", str(image), "--frames", "1"], ["export-c"]):
        args = [*argv, str(sigs)] if argv == ["export-c"] else [*argv, "--signatures", str(sigs)]
        assert main(args) == 0
        err = capsys.readouterr().err
        if needle is None:
            assert "warning" not in err
        else:
            assert f"warning: {sigs}: {needle}" in err
            assert "slot 2 will never be reported" in err


def test_a_disabled_duplicate_is_not_warned_about(
    tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    red = {"slot": 1, "hue": [248, 4], "saturation": [197, 241]}
    sigs = write_sigs(tmp_path / "dup.json", [red, {**red, "slot": 2, "enabled": False}])
    assert main(["track", str(image), "--signatures", str(sigs)]) == 0
    assert "warning" not in capsys.readouterr().err


def test_a_shadowed_firmware_slot_is_warned_about(
    tmp_path: Path, image: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "twice.prm"
    for slot in ("1", "3"):
        argv = ["teach", str(image), "--point", "70,75", "--firmware", "--signature", slot, "--out", str(out), "-q"]
        assert main(argv) == 0
    capsys.readouterr()
    assert main(["track", str(image), "--signatures", str(out)]) == 0
    assert "slot 3 is identical to slot 1, and the lower slot wins" in capsys.readouterr().err


def test_firmware_compile_note_on_a_terminal(tmp_path: Path, image: Path) -> None:
    # Was: a first firmware.Pipeline.process compiled silently for about 10 s.
    import pty
    import select

    out = tmp_path / "pixy.prm"
    master, slave = pty.openpty()
    process = subprocess.Popen(
        [sys.executable, "-m", "pyxy", "teach", str(image), "--point", "70,75", "--firmware", "--out", str(out)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave,
    )  # fmt: skip
    os.close(slave)
    seen = b""
    try:
        while True:
            if select.select([master], [], [], 1.0)[0]:
                try:
                    chunk = os.read(master, 4096)
                except OSError:
                    break
                if not chunk:
                    break
                seen += chunk
            elif process.poll() is not None:
                break
        assert process.wait(timeout=300) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        os.close(master)
    text = seen.decode()
    note = "\r\x1b[Kloading Pixy's firmware kernels (compiled on first use: about 10 s, then cached) ...\r\x1b[K"
    assert note in text  # shown, then cleared before the next message
    assert "added slot 1" in text.split(note)[1]


# --------------------------------------------------------------------------- item 8: hardware examples without hardware

EXAMPLES = ROOT / "examples"


def run_example(name: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=300, check=False
    )


def assert_one_clear_sentence(done: subprocess.CompletedProcess[str], tried: str) -> None:
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    sentence = lines[0]
    assert sentence.startswith(f"Could not read {tried}")  # what it tried
    assert "check the" in sentence or "install the" in sentence  # what to check
    assert "pyxy emulate" in sentence  # how to try it without a camera
    assert "--pty" in sentence
    assert sentence.endswith(".")
    assert sentence.count(". ") == 0  # one sentence


@pytest.mark.parametrize(
    ("name", "args", "tried"),
    [
        ("pixy2_serial.py", ["{missing}"], "blocks from a Pixy2 on "),
        ("pixy1_serial.py", ["{missing}"], "frames from a Pixy 1 on "),
        ("pixy2_spi.py", ["99", "99"], "blocks from a Pixy2 on /dev/spidev99.99"),
        ("pixy2_i2c.py", ["99"], "blocks from a Pixy2 at I2C address 0x54 on /dev/i2c-99"),
    ],
)
def test_hardware_examples_without_hardware_end_in_one_sentence(
    tmp_path: Path, name: str, args: list[str], tried: str
) -> None:
    # Was: "OSError: cannot open serial port '/dev/serial0'" with a full traceback.
    done = run_example(name, *[a.replace("{missing}", str(tmp_path / "no-such-port")) for a in args])
    assert_one_clear_sentence(done, tried)


@pytest.mark.parametrize(("name", "tried"), [("pixy2_serial.py", "blocks"), ("pixy1_serial.py", "frames")])
def test_serial_examples_on_a_port_nobody_answers(name: str, tried: str) -> None:
    # Was: an uncaught DeviceTimeout.
    import pty
    import tty

    master, slave = pty.openpty()
    try:
        tty.setraw(slave)
        done = run_example(name, os.ttyname(slave))
    finally:
        os.close(master)
        os.close(slave)
    assert_one_clear_sentence(done, tried)
    assert "no reply" in done.stderr or "no frame" in done.stderr


@pytest.mark.parametrize(("name", "protocol"), [("pixy2_serial.py", "pixy2"), ("pixy1_serial.py", "pixy1-uart")])
def test_serial_examples_against_the_emulator_as_their_sentence_says(
    image: Path, sigs_json: Path, name: str, protocol: str
) -> None:
    import signal

    emulator = subprocess.Popen(
        [sys.executable, "-m", "pyxy", "emulate", "--protocol", protocol, "--source", str(image), "--pty", "-q",
         "--signatures", str(sigs_json)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert emulator.stdout is not None
        path = emulator.stdout.readline().strip()
        assert path.startswith("/dev/"), emulator.stderr.read() if emulator.stderr else path
        done = run_example(name, path)
    finally:
        emulator.send_signal(signal.SIGINT)
        try:
            emulator.communicate(timeout=60)
        except subprocess.TimeoutExpired:  # pragma: no cover - a hung emulator
            emulator.kill()
            emulator.communicate()
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert "[(1, " in done.stdout  # blocks of the red box, signature 1
