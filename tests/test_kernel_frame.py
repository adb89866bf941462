"""One numba call per frame (``_kernels.frame``) and the cache that lets it reach into other modules.

``Pipeline.process`` takes the one-call path when a frame has no colour
codes, on one thread and the numba backend. Its blocks must be those of the
public steps it fuses, ``Pipeline.find_blobs``, then (``rules="pixy"``)
``pyxy.rules.apply_rules``, then ``pyxy.pipeline.select_blocks``: on
photographs, on a frame with more blobs than the first buffer holds, on
random scenes and on frames that change shape. ``njit_across`` is checked the way the problem showed itself: two
modules on disk, an edit of the callee's, a fresh process.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import cv2
import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pyxy
from conftest import ASTRONAUT, DATA, load_rgb
from pyxy._kernels import frame as kf
from pyxy.pipeline import first_capacity, select_blocks
from pyxy.rules import apply_rules
from strategies import scenes

ASTRONAUT_SIGS = pyxy.sample.astronaut_signatures()


def two_calls(pipeline: pyxy.Pipeline, frame: np.ndarray) -> pyxy.Blocks:
    """What process must equal: the blobs, the block rules (rules="pixy"), then select_blocks."""
    raw = pipeline.find_blobs(frame)
    if pipeline.rules == "pixy" and len(raw):
        raw = apply_rules(
            raw,
            (frame.shape[1], frame.shape[0]),
            min_area=pipeline.min_area,
            max_blocks_per_signature=pipeline.max_blocks_per_signature,
            max_blocks=pipeline.max_blocks,
            color_codes=pipeline.color_codes,
        )
    return select_blocks(raw, pipeline.max_blocks, pipeline.max_blocks_per_signature, pipeline.orientation)


def one_call_pipeline(sigs: pyxy.SignatureSet, rules: str = "exact", **options: object) -> pyxy.Pipeline:
    pipeline = pyxy.Pipeline(sigs, rules=rules, **options)  # type: ignore[arg-type]
    assert pipeline._state.one_call, "these options should take the one-call path"
    return pipeline


RULES = pytest.mark.parametrize("rules", ["exact", "pixy"])


@pytest.mark.parametrize("width", [64, 320, 640])
@pytest.mark.parametrize(
    "options",
    [
        {},
        {"min_run": 1, "min_area": 0, "max_blocks": None},
        {"max_blocks": 3, "max_blocks_per_signature": 1, "orientation": True},
        {"max_blocks": 0},
        {"roi": (10, 20, 40, 30)},
    ],
)
@RULES
def test_one_call_gives_the_blocks_of_the_steps_it_fuses(width: int, options: dict, rules: str) -> None:
    photo = load_rgb(ASTRONAUT, width)
    pipeline = one_call_pipeline(ASTRONAUT_SIGS, rules, **options)
    got = pipeline.process(photo)
    assert got == two_calls(pipeline, photo)
    assert got.array.tobytes() == two_calls(pipeline, photo).array.tobytes()
    again = pipeline.process(photo)  # the kept buffers, second time round
    assert again.array.tobytes() == got.array.tobytes()


@RULES
def test_one_call_on_bgr_frames_of_the_rocket(rules: str) -> None:
    rocket = cv2.imread(str(DATA / "rocket.jpg"))
    sigs = pyxy.SignatureSet({1: pyxy.Signature(hue=(235, 20), saturation=(90, 255))})
    pipeline = one_call_pipeline(sigs, rules, channels="bgr", min_run=1, max_blocks=None)
    got = pipeline.process(rocket)
    assert len(got) > 0
    assert got == two_calls(pipeline, rocket)


@RULES
def test_a_frame_with_more_blobs_than_the_buffer_grows_it_and_keeps_it(rules: str) -> None:
    # A one-pixel checkerboard of red: one blob per red pixel, far more than the first buffer's 4,096 + 1 per KiB;
    # and a solid red square, which Pixy's rules keep (they drop blobs 2 rows tall or less: the checkerboard's).
    frame = np.zeros((200, 320, 3), np.uint8)
    frame[(np.indices((200, 320)).sum(axis=0) % 2) == 0] = (220, 10, 10)
    frame[150:190, 250:300] = (220, 10, 10)
    sigs = pyxy.SignatureSet({1: pyxy.Signature(hue=(240, 10), saturation=(120, 255))})
    pipeline = one_call_pipeline(sigs, rules, min_run=1, min_area=0, max_blocks=None)
    got = pipeline.process(frame)
    # pixy: the square alone; exact: the square (with the checkerboard pixels it touches) and the single pixels.
    assert len(got) == 1 if rules == "pixy" else len(got) > 30_000
    assert 50 <= got[0].width <= 52
    assert got == two_calls(pipeline, frame)
    (scratch,) = pipeline._spare
    found = int(scratch.params[kf.P_COUNT])
    assert found > first_capacity(200, 320, 1, 0)  # the frame overflowed the first buffer...
    assert len(scratch.out) >= found  # ...which grew, and is kept for the next frames
    assert pipeline.process(frame) == got
    assert len(scratch.out) >= found


@RULES
def test_frames_that_change_shape_get_buffers_of_their_own_shape(rules: str) -> None:
    pipeline = one_call_pipeline(ASTRONAUT_SIGS, rules, min_run=1, max_blocks=None)
    frames = [load_rgb(ASTRONAUT, w) for w in (64, 320, 64)] + [np.zeros((0, 5, 3), np.uint8)]
    for frame in frames + frames[::-1]:
        assert pipeline.process(frame) == two_calls(pipeline, frame)
    assert len(pipeline._spare) == 1


def test_the_blocks_of_a_frame_are_read_only_and_outlive_the_next_frame() -> None:
    pipeline = one_call_pipeline(ASTRONAUT_SIGS)
    photo = load_rgb(ASTRONAUT, 320)
    first = pipeline.process(photo)
    kept = first.array.copy()
    assert not first.array.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        first.array["x"] = 0
    pipeline.process(photo[::-1].copy())
    assert first.array.tobytes() == kept.tobytes()


def test_frames_the_fast_test_refuses_take_the_checked_path() -> None:
    pipeline = one_call_pipeline(ASTRONAUT_SIGS)
    photo = load_rgb(ASTRONAUT, 160)
    expected = pipeline.process(photo)
    strided = np.zeros((photo.shape[0], photo.shape[1] * 2, 3), np.uint8)
    strided[:, ::2] = photo
    assert pipeline.process(strided[:, ::2]) == expected  # not contiguous: copied
    assert pipeline.process(np.asfortranarray(photo)) == expected
    with pytest.raises(pyxy.FrameTypeError):
        pipeline.process(photo.astype(np.uint16))
    with pytest.raises(pyxy.FrameError):
        pipeline.process(photo[..., :2])
    assert pipeline.process(photo) == expected


@settings(max_examples=80, deadline=None)
@given(
    scene=scenes(),
    rules=st.sampled_from(["exact", "pixy"]),
    min_run=st.integers(1, 3),
    min_area=st.integers(0, 4),
    max_blocks=st.sampled_from([None, 0, 1, 5]),
    cap=st.sampled_from([None, 0, 1]),
)
def test_one_call_equals_the_steps_on_random_scenes(
    scene: tuple[np.ndarray, pyxy.SignatureSet],
    rules: str,
    min_run: int,
    min_area: int,
    max_blocks: int | None,
    cap: int | None,
) -> None:
    frame, sigs = scene
    if any(sig.color_code for _, sig in sigs.enabled_items()):
        sigs = pyxy.SignatureSet({slot: sig for slot, sig in sigs.enabled_items() if not sig.color_code})
    pipeline = one_call_pipeline(
        sigs, rules, min_run=min_run, min_area=min_area, max_blocks=max_blocks, max_blocks_per_signature=cap
    )
    assert pipeline.process(frame) == two_calls(pipeline, frame)


def test_read_only_clears_the_writeable_flag_in_python_too() -> None:
    # The plain function, which NUMBA_DISABLE_JIT=1 runs (compiled, the process tests above check it).
    array = np.zeros(3, pyxy.blocks.BLOCK_DTYPE)
    assert kf.read_only(array) is array
    assert not array.flags.writeable


# --------------------------------------------------------------------------- njit_across


def module_file(name: str) -> str:
    return os.path.abspath(sys.modules[name].__file__ or "")


def reached_files(func: types.FunctionType, seen: set[str] | None = None) -> set[str]:
    """Files of the pyxy modules a kernel's code reaches: the modules it names, its callees', theirs."""
    files = {module_file(func.__module__)}
    seen = set() if seen is None else seen
    for name in func.__code__.co_names:
        value = func.__globals__.get(name)
        if isinstance(value, types.ModuleType) and value.__name__.startswith("pyxy"):
            files.add(os.path.abspath(value.__file__ or ""))
            callees = [getattr(value, attr, None) for attr in func.__code__.co_names]
        else:
            callees = [value]
        for callee in callees:
            py_func = getattr(callee, "py_func", None)
            if py_func is not None and py_func.__qualname__ not in seen:
                seen.add(py_func.__qualname__)
                files |= reached_files(py_func, seen)
    return files


NEEDS_JIT = pytest.mark.skipif(numba.config.DISABLE_JIT, reason="njit_across's cache exists only with the JIT")


@NEEDS_JIT
@pytest.mark.parametrize("kernel", ["frame.frame_blobs", "frame.frame_selection", "frame.frame_blocks",
                                    "frame_rules.frame_blocks_by_rules"])  # fmt: skip
def test_a_kernel_across_modules_lists_every_module_it_reaches(kernel: str) -> None:
    module_name, name = kernel.split(".")
    dispatcher = getattr(importlib.import_module(f"pyxy._kernels.{module_name}"), name)
    covered = set(dispatcher._cache._impl.locator._files) | {module_file(dispatcher.py_func.__module__)}
    reached = reached_files(dispatcher.py_func)
    assert module_file("pyxy._kernels.blobs") in reached or module_file("pyxy._kernels.select") in reached
    assert reached <= covered, f"not listed: {sorted(reached - covered)}"
    if "BLOCK_DTYPE" in dispatcher.py_func.__code__.co_names:  # a dtype global: the module that defines it
        assert module_file("pyxy.blocks") in covered


CALLER = """
import callee
from numba import njit
from pyxy._kernels._cache import njit_across

@njit_across(callee)
def following(x):
    return callee.step(x) * 10

@njit(cache=True)
def plain(x):
    return callee.step(x) * 10

print(following(1), plain(1))
"""


@NEEDS_JIT
def test_njit_across_recompiles_when_a_listed_module_changes_where_plain_njit_does_not(tmp_path: Path) -> None:
    (tmp_path / "caller.py").write_text(CALLER)
    callee = tmp_path / "callee.py"
    callee.write_text("from numba import njit\n\n@njit(cache=True)\ndef step(x):\n    return x + 1\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": os.pathsep.join(sys.path)}

    def run() -> str:
        done = subprocess.run(
            [sys.executable, "-c", "import caller"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, done.stderr
        return done.stdout.strip()

    assert run() == "20 20"
    assert run() == "20 20"  # from the cache
    callee.write_text(textwrap.dedent(callee.read_text()).replace("x + 1", "x + 22"))
    stat = callee.stat()
    os.utime(callee, (stat.st_atime + 10, stat.st_mtime + 10))  # a new stamp even on a coarse clock
    # numba's own cache keeps the caller's stale copy of the callee; njit_across's does not.
    assert run() == "230 20"


@pytest.mark.parametrize("color_codes", ["enabled", "disabled", "only", "mixed"])
@RULES
@pytest.mark.parametrize("with_codes", [False, True])
def test_every_colour_code_mode_gives_the_blocks_of_the_step_by_step_path(
    color_codes: str, rules: str, with_codes: bool
) -> None:
    # Two red patches 4 px apart and a red-green tag: merged or not, coded or not, depending on the options
    # (Pixy's 320x200, where the rules merge boxes up to 7 px apart).
    frame = np.zeros((200, 320, 3), np.uint8)
    frame[10:30, 10:30] = frame[10:30, 33:53] = frame[60:80, 100:120] = (220, 10, 10)
    frame[60:80, 122:142] = (20, 200, 30)
    sigs = pyxy.SignatureSet(
        {
            1: pyxy.Signature(hue=(240, 10), saturation=(120, 255), color_code=with_codes),
            2: pyxy.Signature(hue=(60, 100), saturation=(100, 255), color_code=with_codes),
        }
    )
    pipeline = pyxy.Pipeline(sigs, rules=rules, color_codes=color_codes)  # type: ignore[arg-type]
    stepwise = pyxy.Pipeline(sigs, rules=rules, color_codes=color_codes)  # type: ignore[arg-type]
    stepwise._state = stepwise._state._replace(one_call=False)
    got = pipeline.process(frame)
    assert len(got) > 0
    assert got.array.tobytes() == stepwise.process(frame).array.tobytes()


def test_njit_across_refuses_a_cache_option() -> None:
    from pyxy._kernels._cache import njit_across

    with pytest.raises(TypeError, match="always caches"):
        njit_across(cache=False)
