"""Tests of the reproduction report (:mod:`pyxy.line.report`) and the ``pyxy line-demo`` verb.

The report is written once per module at a small resolution (96 x 60) and a
handful of timing frames, to keep the suite fast; what is checked is its
content and files, never the timings' values.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from pyxy.cli import main
from pyxy.line.report import PAPER_TABLE1, frame_costs, table1

TINY = ["--resolution", "96x60", "--timing-frames", "3", "--seeds", "2"]
FIGURES = {
    "fig3_otsu.png",
    "fig4_rgb_rule.png",
    "fig5_line_centre.png",
    "fig6_pixy_hs.png",
    "lighting.png",
    "trajectories_straight.png",
    "trajectories_smooth.png",
    "trajectories_sharp.png",
    "frame_cost.png",
}


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    folder = tmp_path_factory.mktemp("line") / "report"  # created by the verb
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["line-demo", "--out", str(folder), "--json", *TINY])
    assert code == 0
    return folder, out.getvalue()


def test_line_demo_writes_the_report_and_its_figures(report_dir: tuple[Path, str]) -> None:
    folder, _ = report_dir
    names = set(os.listdir(folder))
    assert names == FIGURES | {"report.md"}  # and no temporary files left behind
    for name in FIGURES:
        image = cv2.imread(str(folder / name))
        assert image is not None, name
        assert image.shape[0] > 20
        assert image.shape[1] > 60


def test_report_has_every_section_and_states_its_differences(report_dir: tuple[Path, str]) -> None:
    text = (report_dir[0] / "report.md").read_text()
    for heading in (
        "## What is simulated",
        "## Results",
        "## Table 1: black/white classification per lighting scenario",
        "## Figures 3-5: Otsu and the RGB rule on one frame",
        "## Per-frame cost against Pixy's 20 ms frame",
        "## Over 2 seeds",
        "## Pixy2's line program, and a Y junction",
        "## Sensitivity: why the legs point sideways",
        "## Where this differs from the paper, and why",
    ):
        assert heading in text
    for name in FIGURES:
        assert f"({name})" in text  # every figure is shown
    for name in ("straight", "smooth", "sharp"):
        assert text.count(f"| {name} |") == 9 + 3 + 3  # the results table, the table over seeds, pixy2's table
    assert "0..399" in text  # the paper's x range, and why the limits are for 320
    assert "300 samples" in text  # the paper's Table 1 does not add up, and the report says so
    assert "resolution 96x60" in text


def test_line_demo_json_records(report_dir: tuple[Path, str]) -> None:
    _, stdout = report_dir
    records = [json.loads(line) for line in stdout.splitlines()]
    every = [r for r in records if r["type"] == "run"]
    runs = [r for r in every if r["method"] != "pixy2" and r["track"] != "y-junction"]  # the paper's 27
    costs = [r for r in records if r["type"] == "cost"]
    (summary,) = [r for r in records if r["type"] == "summary"]
    assert len(runs) == 27
    assert {(r["track"], r["method"], r["lighting"]) for r in runs} == {
        (t, m, n) for t in ("straight", "smooth", "sharp") for m in ("otsu", "rgb", "hs") for n in (1, 2, 3)
    }
    assert all(r["reason"] in ("completed", "lost", "stalled", "timeout") for r in runs)
    assert all(r["completed"] == (r["reason"] == "completed") for r in runs)
    assert {c["what"].split(":")[0] for c in costs} >= {"otsu", "rgb", "hs"}
    assert all(c["median_us"] > 0 and c["pixy_budget_us"] == 20000.0 for c in costs)
    assert len(every) == 27 + 12 + 9  # and Pixy2's line program on 4 tracks, the paper's methods on the Y
    assert summary["completed"] == sum(r["completed"] for r in every)
    assert summary["resolution"] == [96, 60]
    assert summary["runs_over_seeds"] == 54
    assert {Path(f).name for f in summary["files"]} == FIGURES | {"report.md"}


def test_line_demo_prints_a_table_for_people(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["line-demo", "--out", str(tmp_path), "--resolution", "64x40", "--timing-frames", "2", "--seeds", "1"]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0].split() == ["track", "method", "lighting", "completed", "mean", "speed", "max", "offset"]
    assert len([line for line in lines if line.endswith(" mm")]) == 27 + 21  # the paper's runs, then pixy2's
    assert "of Pixy's 20 ms frame" in out or "against Pixy's 20 ms frame" in out
    assert "wrote" in err
    assert "runs completed" in err


def test_line_demo_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    def error(argv: list[str]) -> str:
        assert main(argv) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1
        return lines[0]

    assert "--out: is required" in error(["line-demo"])
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    assert "is not a folder" in error(["line-demo", "--out", str(a_file)])
    assert "does not exist" in error(["line-demo", "--out", str(tmp_path / "no" / "such")])
    assert "--resolution" in error(["line-demo", "--out", str(tmp_path), "--resolution", "320"])
    assert "--resolution" in error(["line-demo", "--out", str(tmp_path), "--resolution", "8x8"])
    assert "--seed" in error(["line-demo", "--out", str(tmp_path), "--seed", "-1"])
    assert "--timing-frames" in error(["line-demo", "--out", str(tmp_path), "--timing-frames", "0"])
    assert "--seeds" in error(["line-demo", "--out", str(tmp_path), "--seeds", "0"])


def test_line_demo_help_has_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["line-demo", "--help"]) == 0
    out = capsys.readouterr().out
    assert "pyxy line-demo --out line-report" in out


def test_table1_samples_as_the_paper_did() -> None:
    cells = table1(seed=0, resolution=(96, 60), samples=50)
    assert len(cells) == 3 * 3 * 2  # methods x scenarios x (line, floor)
    assert all(c.collected == 50 and 0 <= c.proper <= 50 for c in cells)
    assert all(0.0 <= c.all_pixels <= 1.0 for c in cells)
    assert table1(seed=0, resolution=(96, 60)) == cells  # a function of the seed
    hs_red = [c for c in cells if c.method == "hs" and c.kind == "line"]
    assert all(c.rate == 1.0 for c in hs_red)  # hue and saturation ignore brightness
    assert set(PAPER_TABLE1.values()) <= set(range(51))


def test_frame_costs_are_measured_for_each_method() -> None:
    costs = frame_costs(frames=3)
    assert {"otsu", "rgb", "hs"} <= {name.split(":")[0] for name in costs}
    assert all(np.isfinite(us) and us > 0 for us in costs.values())
