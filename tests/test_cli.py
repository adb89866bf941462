"""Tests of the ``pyxy`` command line (:mod:`pyxy.cli`).

Most tests call ``main([...])`` in-process and read stdout/stderr with
capsys; one runs ``python -m pyxy`` in a subprocess to check the module
entry point end to end. The bundled astronaut photograph is the input unless
a test writes its own image.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

import pyxy
from pyxy import cli
from pyxy.cli import main


def table_rows(stdout: str) -> list[dict[str, object]]:
    """The rows of a ``Blocks.table`` in ``stdout`` (labels may contain spaces)."""
    lines = stdout.splitlines()
    start = next(i for i, line in enumerate(lines) if line.split()[:2] == ["#", "sig"])
    rows = []
    for line in lines[start + 1 :]:
        if not line.strip():
            break
        parts = line.split()
        rank, sig, *label, x, y, width, height, angle, area = parts
        rows.append({
            "rank": int(rank), "signature": int(sig), "label": " ".join(label),
            "x": int(x), "y": int(y), "width": int(width), "height": int(height), "angle": int(angle),
            "area": int(area),
        })  # fmt: skip
    return rows


def json_lines(stdout: str) -> list[dict[str, object]]:
    return [json.loads(line) for line in stdout.splitlines()]


def one_error_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


@pytest.fixture
def orange_box_image(tmp_path: Path) -> Path:
    """A 160x100 grey PNG with one orange rectangle at columns 40..89, rows 30..59."""
    rgb = np.full((100, 160, 3), 128, np.uint8)
    rgb[30:60, 40:90] = (230, 100, 20)  # HSV_FULL hue 16, saturation 233
    path = tmp_path / "box.png"
    assert cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    return path


@pytest.fixture
def box_signatures(tmp_path: Path) -> Path:
    path = tmp_path / "box.json"
    path.write_text(
        json.dumps(
            {
                "format": "pyxy-signatures",
                "version": 1,
                "signatures": [{"slot": 2, "label": "box", "hue": [4, 18], "saturation": [150, 255]}],
            }
        )
    )
    return path


# --------------------------------------------------------------------------- version, help, usage


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"pyxy {pyxy.__version__}")


def test_demo_help_has_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--help"]) == 0
    out = capsys.readouterr().out
    assert "examples:" in out
    assert "\n  pyxy demo" in out
    for flag in ("--image", "--signatures", "--out", "--json", "--quiet", "--verbose"):
        assert flag in out


def test_top_level_help_lists_demo(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    assert "demo" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        ([], "no verb"),
        (["dmeo"], "dmeo"),
        (["demo", "--frames", "0"], "--frames"),
        (["demo", "--max-blocks", "many"], "--max-blocks"),
        (["demo", "--no-such-flag"], "--no-such-flag"),
        (["demo", "--quiet", "--verbose"], "--quiet"),
    ],
)
def test_usage_errors_are_one_line_and_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], needle: str) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    line = one_error_line(captured.err)
    assert line.startswith("pyxy")
    assert needle in line
    assert "hint:" in line
    assert captured.out == ""


@pytest.mark.parametrize(
    ("error", "code", "needle"),
    [
        (pyxy.ParameterError("min_run must be >= 1, got 0"), 2, "min_run must be >= 1"),
        (RuntimeError("boom"), 1, "internal error: RuntimeError: boom"),
    ],
)
def test_errors_from_a_verb(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], error: Exception, code: int, needle: str
) -> None:
    def run(args: object, console: object) -> int:
        raise error

    monkeypatch.setitem(cli.VERBS, "demo", dataclasses.replace(cli.load_verb("demo"), run=run))
    assert main(["demo"]) == code
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith("pyxy demo: error: ")
    assert needle in line
    assert "hint:" in line
    assert main(["demo", "--verbose"]) == code
    assert "Traceback" in capsys.readouterr().err


# --------------------------------------------------------------------------- demo: table


def test_demo_table_finds_the_suit_as_largest_block(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--frames", "3"]) == 0
    captured = capsys.readouterr()
    rows = table_rows(captured.out)
    assert len(rows) == 20  # the demo's default --max-blocks
    assert rows[0]["signature"] == 1
    assert rows[0]["label"] == "suit"
    assert rows[0]["area"] == max(r["area"] for r in rows)
    assert rows[0]["area"] > 20_000  # the suit covers a sixth of the photograph
    areas = [r["area"] for r in rows]
    assert areas == sorted(areas, reverse=True)
    labels = {r["label"] for r in rows}
    assert {"suit", "flag red", "canton"} <= labels
    assert "512x512 px" in captured.out
    assert re.search(
        r"frame time: [\d.]+ (µs|ms) median of 3 frames at 512x512 px = [\d.]+% of Pixy's 20 ms", captured.out
    )
    assert re.search(r"20 of \d+ blocks shown", captured.out)
    assert captured.err == ""


def test_demo_table_matches_the_library(capsys: pytest.CaptureFixture[str]) -> None:
    from pyxy import sample

    assert main(["demo", "--frames", "1", "--max-blocks", "all"]) == 0
    rows = table_rows(capsys.readouterr().out)
    sigs = sample.astronaut_signatures()
    blocks = pyxy.Pipeline(sigs, max_blocks=None).process(sample.astronaut())
    assert [(r["signature"], r["x"], r["y"], r["width"], r["height"], r["area"]) for r in rows] == [
        (b.signature, b.x, b.y, b.width, b.height, b.area) for b in blocks
    ]


@pytest.mark.parametrize("rules", ["pixy", "exact"])
def test_demo_rules_flag(capsys: pytest.CaptureFixture[str], rules: str) -> None:
    from pyxy import sample

    argv = ["demo", "--frames", "1", "--max-blocks", "all", "--json"]
    assert main([*argv, "--rules", rules] if rules == "exact" else argv) == 0  # pixy is the default
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    blocks = pyxy.Pipeline(sample.astronaut_signatures(), max_blocks=None, rules=rules).process(sample.astronaut())
    got = [(r["signature"], r["x"], r["y"], r["width"], r["height"]) for r in records if r["type"] == "block"]
    assert got == [(b.signature, b.x, b.y, b.width, b.height) for b in blocks]
    assert records[-1]["rules"] == rules


def test_rules_flag_is_checked_and_documented(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--rules", "firmware"]) == 2
    assert "--rules" in capsys.readouterr().err
    for verb in ("demo", "track", "emulate", "teach"):
        assert main([verb, "--help"]) == 0
        assert "--rules {pixy,exact}" in capsys.readouterr().out


def test_bundled_signatures() -> None:
    from pyxy import sample

    sigs = sample.astronaut_signatures()
    assert [(slot, s.label) for slot, s in sigs.items()] == [(1, "suit"), (2, "flag red"), (3, "canton")]
    assert sigs[2].wraps
    assert sample.astronaut().shape == (512, 512, 3)


# --------------------------------------------------------------------------- demo: JSON


@pytest.mark.parametrize("before_verb", [False, True])
def test_demo_json_lines(capsys: pytest.CaptureFixture[str], before_verb: bool) -> None:
    argv = ["--json", "demo", "--frames", "2"] if before_verb else ["demo", "--frames", "2", "--json"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    records = json_lines(captured.out)
    blocks = [r for r in records if r["type"] == "block"]
    summary = records[-1]
    assert summary["type"] == "summary"
    assert [r["type"] for r in records[:-1]] == ["block"] * len(blocks)
    assert blocks[0]["label"] == "suit"
    assert blocks[0]["signature"] == 1
    assert [b["rank"] for b in blocks] == list(range(1, len(blocks) + 1))
    assert summary["blocks_reported"] == len(blocks) == 20
    assert summary["blocks_found"] >= len(blocks)
    assert (summary["width"], summary["height"]) == (512, 512)
    assert summary["frame_us_median"] > 0
    assert summary["budget_share"] == pytest.approx(summary["frame_us_median"] / 20_000, rel=1e-3)
    assert summary["out"] is None
    assert captured.err == ""


def test_demo_json_all_blocks(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--frames", "1", "--json", "--max-blocks", "all"]) == 0
    summary = json_lines(capsys.readouterr().out)[-1]
    assert summary["blocks_reported"] == summary["blocks_found"]


# --------------------------------------------------------------------------- demo: --out


def test_demo_out_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "boxes.png"
    assert main(["demo", "--frames", "1", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bgr = cv2.imread(str(out))
    assert bgr is not None
    assert bgr.shape == (512, 512, 3)
    from pyxy import sample

    assert not np.array_equal(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), sample.astronaut())  # boxes were drawn
    assert sorted(os.listdir(tmp_path)) == ["boxes.png"]  # no temporary file left behind
    assert str(out) in captured.err
    assert table_rows(captured.out)[0]["label"] == "suit"  # stdout still has the results


def test_demo_out_quiet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "boxes.png"
    assert main(["demo", "--frames", "1", "--out", str(out), "--quiet"]) == 0
    assert out.exists()
    assert capsys.readouterr().err == ""


def test_demo_out_replaces_an_existing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "boxes.png"
    out.write_bytes(b"old")
    assert main(["demo", "--frames", "1", "--out", str(out), "-q"]) == 0
    assert cv2.imread(str(out)) is not None


@pytest.mark.parametrize(
    ("name", "needle"),
    [("missing/boxes.png", "does not exist"), ("boxes.notaformat", "cannot write"), ("boxes", "extension")],
)
def test_demo_out_bad_path(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, needle: str) -> None:
    assert main(["demo", "--frames", "1", "--out", str(tmp_path / name)]) == 2
    captured = capsys.readouterr()
    line = one_error_line(captured.err)
    assert "--out" in line
    assert needle in line
    assert captured.out == ""  # checked before any work is done
    assert os.listdir(tmp_path) == []


# --------------------------------------------------------------------------- demo: --image, --signatures


def test_demo_missing_image_is_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--image", "no/such/nope.png"]) == 2
    captured = capsys.readouterr()
    line = one_error_line(captured.err)
    assert line.startswith("pyxy demo: error: --image:")
    assert "no/such/nope.png" in line
    assert "hint:" in line
    assert captured.out == ""


def test_demo_missing_image_with_verbose_shows_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--image", "nope.png", "--verbose"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err
    assert err.strip().splitlines()[-1].startswith("pyxy demo: error: --image:")


@pytest.mark.parametrize("content", [b"", b"this is not an image"])
def test_demo_unreadable_image_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes) -> None:
    path = tmp_path / "fake.png"
    path.write_bytes(content)
    assert main(["demo", "--image", str(path)]) == 2
    assert "--image" in one_error_line(capsys.readouterr().err)


def test_demo_image_is_a_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--image", str(tmp_path)]) == 2
    assert "directory" in one_error_line(capsys.readouterr().err)


def test_demo_own_image_and_signatures(
    orange_box_image: Path, box_signatures: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["demo", "--frames", "1", "--json", "--image", str(orange_box_image), "--signatures", str(box_signatures)]
    assert main(argv) == 0
    records = json_lines(capsys.readouterr().out)
    assert len(records) == 2
    block, summary = records
    assert (block["signature"], block["label"]) == (2, "box")
    assert (block["left"], block["top"], block["width"], block["height"], block["area"]) == (40, 30, 50, 30, 1500)
    assert (summary["width"], summary["height"]) == (160, 100)
    assert summary["image"] == str(orange_box_image)
    assert summary["signatures"] == {"2": "box"}


def test_demo_own_image_table_and_out(
    orange_box_image: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "drawn.png"
    assert main(["demo", "--frames", "1", "--image", str(orange_box_image), "--out", str(out)]) == 0
    rows = table_rows(capsys.readouterr().out)
    assert [(r["label"], r["x"], r["y"], r["width"], r["height"]) for r in rows] == [("suit", 65, 45, 50, 30)]
    assert cv2.imread(str(out)).shape == (100, 160, 3)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("{", "not valid JSON"),
        ('{"format": "something-else", "version": 1, "signatures": []}', "format"),
        ('{"format": "pyxy-signatures", "version": 9, "signatures": []}', "newer"),
        ('{"format": "pyxy-signatures", "version": 1, "signatures": []}', "no enabled signature"),
        ('{"format": "pyxy-signatures", "version": 1, "signatures": [{"slot": 1, "hue": [4, 18]}]}', "saturation"),
        (
            '{"format": "pyxy-signatures", "version": 1, "signatures": '
            '[{"slot": 1, "hue": [4, 18], "saturation": [1, 2], "satuation": [1, 2]}]}',
            "satuation",
        ),
        (
            '{"format": "pyxy-signatures", "version": 1, "signatures": '
            '[{"slot": 8, "hue": [4, 18], "saturation": [1, 2]}]}',
            "slot",
        ),
        (
            '{"format": "pyxy-signatures", "version": 1, "signatures": '
            '[{"slot": 1, "hue": [4, 300], "saturation": [1, 2]}]}',
            "hue",
        ),
    ],
)
def test_demo_bad_signature_file(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, needle: str) -> None:
    path = tmp_path / "sigs.json"
    path.write_text(text)
    assert main(["demo", "--signatures", str(path)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "--signatures" in line
    assert needle in line


def test_demo_missing_signature_file(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--signatures", "nope.json"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "--signatures" in line
    assert "nope.json" in line


def test_disabled_signature_is_not_tracked(
    orange_box_image: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "sigs.json"
    path.write_text(
        json.dumps(
            {
                "format": "pyxy-signatures",
                "version": 1,
                "signatures": [
                    {"slot": 1, "label": "box", "hue": [4, 18], "saturation": [150, 255], "enabled": False},
                    {"slot": 2, "label": "blue", "hue": [150, 190], "saturation": [150, 255]},
                ],
            }
        )
    )
    assert main(["demo", "--frames", "1", "--json", "--image", str(orange_box_image), "--signatures", str(path)]) == 0
    records = json_lines(capsys.readouterr().out)
    assert [r["type"] for r in records] == ["summary"]
    assert records[0]["signatures"] == {"2": "blue"}


# --------------------------------------------------------------------------- python -m pyxy


def test_python_m_pyxy_demo_json() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "pyxy", "demo", "--json", "--frames", "2", "--max-blocks", "3"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    records = json_lines(proc.stdout)
    assert [r["type"] for r in records] == ["block", "block", "block", "summary"]
    assert records[0]["label"] == "suit"
    assert proc.stderr == ""
