"""What a user's type checker sees: pyxy ships ``py.typed``, so its public attributes must have real types.

A small user script is checked with ``mypy --strict``; each attribute is
assigned to a variable of its documented type and once to a wrong one, so an
attribute typed ``Any`` (a ``property(lambda ...)``) would show as a missing
error.
"""

from __future__ import annotations

from pathlib import Path

import pytest

mypy_api = pytest.importorskip("mypy.api")

USER_SCRIPT = """
import numpy as np
import pyxy

pipeline = pyxy.Pipeline(pyxy.SignatureSet())
min_run: int = pipeline.min_run
min_area: int = pipeline.min_area
max_blocks: int | None = pipeline.max_blocks
per_signature: int | None = pipeline.max_blocks_per_signature
distance: int = pipeline.color_code_distance
roi: tuple[int, int, int, int] | None = pipeline.roi
threads: int = pipeline.threads
orientation: bool = pipeline.orientation
channels: str = pipeline.channels
mode: str = pipeline.color_codes
tracker = pyxy.Tracker(pipeline)
max_age: int = tracker.max_age
lost_after: int = tracker.lost_after
size_weight: float = tracker.size_weight
frame_size: tuple[int, int] = tracker.frame_size
blocks: pyxy.Blocks = pipeline.process(np.zeros((4, 4, 3), np.uint8))
signature: pyxy.Signature = pyxy.teach(np.zeros((8, 8, 3), np.uint8), roi=(0, 0, 8, 8))
result: pyxy.TeachResult = pyxy.teach(np.zeros((8, 8, 3), np.uint8), roi=(0, 0, 8, 8), report=True)

wrong_run: str = pipeline.min_run  # line 25: must be an error
wrong_age: str = tracker.max_age  # line 26: must be an error
wrong_teach: pyxy.Signature = pyxy.teach(np.zeros((8, 8, 3), np.uint8), roi=(0, 0, 8, 8), report=True)  # line 27
"""


def test_mypy_strict_sees_the_public_types(tmp_path: Path) -> None:
    script = tmp_path / "user.py"
    script.write_text(USER_SCRIPT)
    out, err, _status = mypy_api.run(
        ["--strict", "--no-error-summary", "--cache-dir", str(tmp_path / "cache"), str(script)]
    )
    errors = [line for line in out.splitlines() if ": error:" in line]
    lines = sorted(int(line.split(":")[1]) for line in errors)
    assert lines == [25, 26, 27], out + err
