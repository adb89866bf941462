"""Where a frame's time goes after the caches are evicted: the kernel, numba's call, the Python around it.

Run ``taskset -c 1 python benchmarks/bench_call_overhead.py`` (about a
minute); ``--help`` lists the options.

Data flow::

    astronaut.png (pyxy.sample) with its three demo signatures, resized to --size
    contenders, each a no-argument call:
        Pipeline.process, rules="exact" and rules="pixy": the one numba call a
            frame (pyxy._kernels.frame) and, for comparison, the step-by-step
            path it replaced (the same Pipeline with the one call switched off)
        the one-call kernel alone, called straight with its buffers
        pieces of the path: a numba call that does nothing (six array
            arguments), one that returns a new array, a lock taken and given
            back, a list's pop and append, numpy's WRITEABLE flag set from
            Python, check_frame, an empty function
    bench_pipeline.conditions: rounds, each contender in turn (order alternating):
        a write of 32 MB, one timed call ("after eviction"), one untimed call,
        five timed calls ("back to back")
    -> per contender: medians of both, their difference (what eviction adds)
       and ratio; the one-call and step-by-step blocks are checked identical

Why: the issue "Faster than CMVision" asks that a frame after an eviction
take at most 1.3x its back-to-back time. At 320x200 the kernel is about
150 µs, so that leaves about 45 µs for everything that comes back from
memory: the frame, the kernel's code, numba's dispatcher and Python's own
code and objects. This script measures each of them in the same process.
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_pipeline import BURST, WARMUP, Evictor, conditions, fmt_ns, machine, parse_sizes, print_machine, resize

import pyxy
from pyxy import sample
from pyxy._kernels import frame as _kf
from pyxy._validate import check_frame


@numba.njit(cache=True)
def _nothing(a: Any, b: Any, c: Any, d: Any, e: Any, f: Any) -> int:
    return 0


@numba.njit(cache=True)
def _new_array(a: Any, b: Any, c: Any, d: Any, e: Any, f: Any) -> Any:
    return np.empty(31, np.int64)


def _empty() -> None:
    pass


def contenders(frame: np.ndarray, rounds: int) -> tuple[dict[str, Callable[[], Any]], list[str]]:
    """The calls to time, by name, and the names of pairs that must give the same blocks."""
    sigs = sample.astronaut_signatures()
    calls: dict[str, Callable[[], Any]] = {}
    same = []
    for rules in ("exact", "pixy"):
        one = pyxy.Pipeline(sigs, rules=rules, max_blocks=None)
        stepwise = pyxy.Pipeline(sigs, rules=rules, max_blocks=None)
        stepwise._state = stepwise._state._replace(one_call=False)
        if not one._state.one_call:
            raise RuntimeError(f"rules={rules!r}: the pipeline does not take the one-call path")
        calls[f'process, rules="{rules}", one numba call'] = functools.partial(one.process, frame)
        calls[f'process, rules="{rules}", step by step'] = functools.partial(stepwise.process, frame)
        same.append(rules)
    kernel_pipeline = pyxy.Pipeline(sigs, rules="exact", max_blocks=None)
    kernel_pipeline.process(frame)
    (scratch,) = kernel_pipeline._spare
    boxes = kernel_pipeline._state.table.boxes
    args = (frame, boxes, scratch.params, scratch.words, scratch.work, scratch.row_bytes, scratch.rules)
    calls["the one-call kernel alone (frame_blocks)"] = lambda: _kf.frame_blocks(*args)
    six = args[:6]
    calls["a numba call that does nothing (6 arrays)"] = lambda: _nothing(*six)
    calls["a numba call that returns a new array"] = lambda: _new_array(*six)
    lock = threading.Lock()

    def lock_cycle() -> None:
        if lock.acquire(blocking=False):
            lock.release()

    spare = [object()]

    def list_cycle() -> None:
        spare.append(spare.pop())

    # A fresh array for every call (a cleared flag stays cleared): conditions() makes WARMUP + rounds * (BURST + 2).
    blocks = iter([np.zeros(31, pyxy.blocks.BLOCK_DTYPE) for _ in range(WARMUP + rounds * (BURST + 2) + 8)])

    def clear_flag() -> None:
        next(blocks).flags.writeable = False

    calls["a lock taken and given back"] = lock_cycle
    calls["a list's pop and append"] = list_cycle
    calls["WRITEABLE cleared from Python"] = clear_flag
    calls["check_frame(frame)"] = lambda: check_frame(frame)
    calls["an empty function"] = _empty
    return calls, same


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=parse_sizes, default=parse_sizes("320x200"), help="frame size (default 320x200)")
    parser.add_argument("--rounds", type=int, default=200, help="rounds (default 200)")
    parser.add_argument("--json", action="store_true", help="one JSON object instead of markdown")
    args = parser.parse_args(argv)
    (width, height) = args.size[0]
    frame = resize(sample.astronaut(), width, height)
    calls, same = contenders(frame, args.rounds)
    for rules in same:
        a = calls[f'process, rules="{rules}", one numba call']()
        b = calls[f'process, rules="{rules}", step by step']()
        if a.array.tobytes() != b.array.tobytes():
            raise RuntimeError(f'rules="{rules}": the one-call and step-by-step blocks differ')
    names = list(calls)
    cold, warm, rounds, burst = conditions([calls[n] for n in names], Evictor(), args.rounds)
    rows = []
    for name, c, w in zip(names, cold, warm, strict=True):
        b2b, evicted = statistics.median(w), statistics.median(c)
        rows.append({"call": name, "back_to_back_ns": b2b, "after_eviction_ns": evicted})
    m = machine()
    if args.json:
        print(json.dumps({"machine": m, "size": [width, height], "rounds": rounds, "burst": burst, "calls": rows}))
        return 0
    print_machine(m)
    print(f"\n## After a 32 MB write and back to back: astronaut, {width}x{height}, {rounds} rounds x {burst}\n")
    print("| call | back to back | after eviction | eviction adds | ratio |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for row in rows:
        b2b, evicted = row["back_to_back_ns"], row["after_eviction_ns"]
        print(f"| {row['call']} | {fmt_ns(b2b)} | {fmt_ns(evicted)} | {fmt_ns(evicted - b2b)} | {evicted / b2b:.2f}x |")
    print(
        "\nThe one-call and step-by-step blocks are identical (checked). Each call's time includes the timing "
        "loop's own (the empty function's row)."
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
