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
