"""Time Pipeline.process on the native (C) and the numba backend: the README's "native vs numba" figures.

    python native/tools/bench_backends.py [--repeats N] [--sizes 320x200,640x400] [--kernel]

Data flow::

    pyxy.sample.astronaut() --cv2.resize INTER_AREA--> one RGB frame per size
    per size: Pipeline(astronaut_signatures(), min_run=2), warmed up on each backend,
        checked to give identical Blocks on both
      --calls alternate numba, native, numba, ... (which goes first alternates too)-->
      medians per backend and the median of the per-pair ratios native / numba
    --kernel: the same for the kernels alone (pyxy._kernels.blobs.find_blobs against
        pyxy.native.find_blobs, the same blob records), without the Python selection

The machine drifts (a shared VM), so the ratios of calls interleaved in one
process are the figures to compare; absolute times move between runs.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections.abc import Callable

import cv2
import numpy as np

import pyxy
from pyxy import _backend, native
from pyxy._kernels import blobs as kb
from pyxy.color import colour_table


def interleaved(a: Callable[[], object], b: Callable[[], object], repeats: int) -> tuple[list[float], list[float]]:
    """Seconds per call of ``a`` and ``b``, called alternately (and in alternating order)."""
    for _ in range(20):
        a()
        b()
    ta: list[float] = []
    tb: list[float] = []
    clock = time.perf_counter
    gc.disable()
    try:
        for i in range(repeats):
            first, second, t_first, t_second = (a, b, ta, tb) if i % 2 == 0 else (b, a, tb, ta)
            s = clock()
            first()
            m = clock()
            second()
            e = clock()
            t_first.append(m - s)
            t_second.append(e - m)
    finally:
        gc.enable()
    return ta, tb


def report(what: str, numba_s: list[float], native_s: list[float]) -> None:
    ratio = statistics.median(c / n for c, n in zip(native_s, numba_s, strict=True))
    print(
        f"| {what} | {statistics.median(numba_s) * 1e6:.0f} µs | {statistics.median(native_s) * 1e6:.0f} µs "
        f"| {ratio:.2f}x |"
    )


def bench_size(image: np.ndarray, sigs: pyxy.SignatureSet, w: int, h: int, repeats: int, kernel: bool) -> None:
    frame = np.ascontiguousarray(cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA))
    pipeline = pyxy.Pipeline(sigs, min_run=2)

    def on(name: _backend.Backend) -> Callable[[], pyxy.Blocks]:
        def call() -> pyxy.Blocks:
            with _backend.using(name):
                return pipeline.process(frame)

        return call

    numba_call, native_call = on("numba"), on("native")
    if numba_call() != native_call():
        raise SystemExit(f"{w}x{h}: the backends found different blocks")
    report(f"{w}x{h} Pipeline.process", *interleaved(numba_call, native_call, repeats))
    if not kernel:
        return
    table = colour_table(sigs)
    tables = native.tables_for(table, sigs)
    capacity = kb.output_capacity(h, w, 2, 20)
    a, b = np.empty(capacity, kb.RAW_BLOB_DTYPE), np.empty(capacity, kb.RAW_BLOB_DTYPE)
    work, row_bytes = np.empty(kb.work_size(w, 2), np.int64), np.empty(kb.row_bytes_size(w), np.uint8)

    def numba_kernel() -> int:
        return int(kb.find_blobs(frame, table.boxes, False, 2, 20, 0, w, 0, h, a, work, row_bytes))

    def native_kernel() -> int:
        return native.find_blobs(frame, tables, 2, 20, 0, w, 0, h, b)

    n, m = numba_kernel(), native_kernel()
    if n != m or not np.array_equal(a[:n], b[:m]):
        raise SystemExit(f"{w}x{h}: the kernels wrote different blob records")
    report(f"{w}x{h} kernel alone", *interleaved(numba_kernel, native_kernel, repeats))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1000)
    parser.add_argument("--sizes", default="320x200,640x400")
    parser.add_argument("--kernel", action="store_true", help="also time the kernels alone")
    args = parser.parse_args()
    sigs = pyxy.sample.astronaut_signatures()
    image = pyxy.sample.astronaut()
    print(f"native library: {native.library_path()} (PYXY_MAX_WIDTH {native.max_width()})")
    print("| frame | numba | native | native / numba |")
    print("| --- | ---: | ---: | ---: |")
    for size in args.sizes.split(","):
        w, h = (int(v) for v in size.split("x"))
        bench_size(image, sigs, w, h, args.repeats, args.kernel)


if __name__ == "__main__":
    main()
