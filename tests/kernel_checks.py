"""pyxy's kernels called the way their callers call them, for the tests that hold them to the oracles.

Shared by the tests with the JIT (``test_kernel_rows``, ``test_firmware_blobs``)
and without it (``test_kernels_nojit``), so both call each kernel the same way.
"""

from __future__ import annotations

import numpy as np

import firmware_oracle as oracle
from pyxy._kernels import blobs as kb
from pyxy.firmware import _kernels_m4 as m4


def row_runs(classes: list[int], min_run: int, x0: int = 0) -> list[tuple[int, int, int]]:
    """``_kernels.blobs._row_runs`` on one row laid out as ``find_band`` lays it out, as (first, last, class)."""
    n = len(classes)
    buf = np.full(kb.class_room(n), 255, np.uint8)  # junk around the row: the run finder must overwrite it
    buf[kb.CLASS_LEAD : kb.CLASS_LEAD + n] = classes
    room = n // min_run + 2
    starts, ends, sigs = (np.full(room, -9, np.int64) for _ in range(3))
    count = kb._row_runs(buf, n, x0, min_run, starts, ends, sigs)
    return [
        (int(a) - x0, int(b) - x0, int(c)) for a, b, c in zip(starts[:count], ends[:count], sigs[:count], strict=True)
    ]


def check_box_rules(boxes: list[list[int]], mode: int, cc: frozenset[int] = frozenset({2, 3})) -> list[tuple[int, ...]]:
    """combine2, combine and processCC straight on a blob buffer, as the kernel and as the oracle.

    Their pair loops skip far-apart pairs with a quick test first, which
    must never skip a pair the firmware's rules would act on. ``boxes`` are
    (signature, left, right, top, bottom), grouped by signature; ``cc`` the
    colour-code signatures (all of them in mode 2). Returns the colour-code
    rows.
    """

    def cc_sig(s: int) -> bool:
        return mode == 2 or s in cc

    work = np.zeros(m4.work_size(0), np.int32)
    work[m4.CFG_MODE] = mode
    work[m4.CFG_CC : m4.CFG_CC + 8] = [cc_sig(s) for s in range(8)]
    n = len(boxes)
    for f in range(5):
        work[m4.BLOBS + f * m4.BLOB_COLUMN : m4.BLOBS + f * m4.BLOB_COLUMN + n] = [b[f] for b in boxes]
    want: list[list[int]] = []
    for sig in sorted({b[0] for b in boxes}):
        first = len(want)
        want += [list(b) for b in boxes if b[0] == sig]
        if not cc_sig(sig):
            while oracle.combine2(want, first):
                pass
            while m4._combine2(work, m4.BLOB_COLUMN, first, len(want) - first, 7, 7):
                pass
    oracle.combine(want)
    m4._combine(work, m4.BLOB_COLUMN, n)

    def got() -> list[list[int]]:
        return [[int(work[m4.BLOBS + f * m4.BLOB_COLUMN + i]) for f in range(5)] for i in range(n)]

    assert got() == want
    if not mode:
        return []
    want_codes = oracle.process_cc(want, cc_sig, mode)
    out = np.zeros(m4.OUT_SIZE, np.uint16)
    n_codes = m4._colour_codes(work, n, out)
    rows = out[m4.OUT_CODES : m4.OUT_CODES + 6 * n_codes].view(np.int16).reshape(n_codes, 6)
    got_codes = [tuple(int(v) for v in row) for row in rows]
    assert got_codes == want_codes
    assert got() == want
    return got_codes
