"""``pyxy track --mode line``: Pixy2's line features on an image or a video, as a table, JSON lines and a drawing."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from pyxy.cli import main
from test_line_pixy2 import y_plane


def _scene() -> np.ndarray:
    grey = y_plane()[::2, ::2]  # 52 x 318: a video frame of the Y scene, roughly
    return cv2.resize(np.repeat(grey[..., None], 3, axis=2), (316, 208), interpolation=cv2.INTER_NEAREST)


def test_image_json_and_drawing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    image = tmp_path / "y.png"
    cv2.imwrite(str(image), _scene())
    out = tmp_path / "lines.png"
    assert main(["track", str(image), "--mode", "line", "--json", "--out", str(out)]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    kinds = [r["type"] for r in records]
    assert kinds[0] == "frame"
    assert kinds.count("vector") == 3
    assert kinds.count("intersection") == 1
    assert kinds[-1] == "summary"
    (node,) = [r for r in records if r["type"] == "intersection"]
    assert [b["angle"] for b in node["branches"]] == [-47, 47, 180]
    drawn = cv2.imread(str(out))
    assert drawn.shape == (208, 316, 3)
    assert not np.array_equal(drawn, _scene())


def test_video_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    video = tmp_path / "y.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"MJPG"), 30, (316, 208))
    for _ in range(3):
        writer.write(_scene())
    writer.release()
    out = tmp_path / "lines.avi"
    assert main(["track", str(video), "--mode", "line", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    rows = captured.out.splitlines()
    assert sum(" intersection (40, 23)" in r for r in rows) == 3
    assert "3 frames" in captured.err
    assert out.stat().st_size > 0


def test_signatures_still_required_for_blocks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    image = tmp_path / "y.png"
    cv2.imwrite(str(image), _scene())
    assert main(["track", str(image)]) == 2
    assert "--signatures" in capsys.readouterr().err
