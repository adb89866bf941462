# mypy: disable-error-code="no-untyped-def"
# (numba kernels take and return arrays; their numpydoc docstrings give the dtypes)
"""numba kernel of the M4 core's blob stage: a frame's segments -> the blocks Pixy reports.

Data flow (one call per frame, ``blob_stage(segs, n_segs, work, out)``)::

    segments (``_kernels_m0.run_segments`` or ``frame_scan``: the first
    Qval of a run as [c-1, c+1] at once, a run of merged Qvals as
    [first-1, last] when it ends)
          --7 assemblers (one per signature), each a left-to-right list of
            active blobs connected through their previous row's *span*;
            finished blobs 1-2 rows tall are deleted; at the end of the
            frame all active blobs are finished; finished blobs sorted by
            area, descending (the firmware's list merge sort, ties included)
    finished blobs --collect per signature (visited counter k), combine2
                     (repeated), combine, colour codes (processCC), compress
    --> out: normal blobs (model, left, right, top, bottom), colour-code blobs (+ angle)

The rules are those of ``../shared/spec/pixy1-firmware.md`` §3-§4. This
module emulates the firmware's data structures rather than its code: blobs
live in a pool (a row of ints per blob, linked by index), and "a pointer to
a next field" is a blob index, or -1 for the list head. The order in which
the assembler looks at blobs, finishes and deletes them is kept exactly,
because it decides the order of equal-area blobs and which blobs a
per-signature limit reaches.

Contract (architecture.md): arguments only (no globals but the integer
constants below), no allocation at all, never raises; the caller validates
the stream, sets the parameters in ``work`` once (CFG_*) and sizes
``work`` with ``work_size`` (one pool row per segment is enough: each
segment makes at most one blob).

Why it looks like this (medians over the 16 benchmark frames x 20 rounds,
caches stirred between calls; blob stage incl. its Python wrapper, before ->
after this layout: astronaut 47 -> 43 us, balls 13.2 -> 10.2 us, dense
105 -> 96 us; a frame without segments 4.1 -> 1.9 us):

- One int32 ``work`` array holds the parameters, the assembler state, the
  blob buffer, the colour-code scratch and the pool, at fixed offsets, and
  one uint16 ``out`` array the results: four arguments instead of twelve,
  and no allocation per call (the finished-list sort relinks the lists in
  place instead of allocating five arrays per signature).
- A numba function that takes arrays increments and decrements their
  reference counts (atomic operations) on every call, which made small
  helpers cost ~90 ns per segment. The hot loops therefore call only
  helpers whose arguments are plain integers; the one piece of logic the
  firmware runs at four places (finishing the blobs that missed a row) is a
  single block the segment loop jumps back to.
- The pair loops of combine2, combine and processCC (up to 100 x 100
  pairs) are mostly mispredicted branches on boxes far apart: each pair
  first gets a branch-free test that the boxes meet once grown by the
  rule's distance (every rule needs that), and only those go through the
  firmware's exact tests. processCC loops over the blobs of colour-code
  signatures only, the only ones it can tag.
- The blob buffer is stored by field (one column per B_* field), so those
  tests read consecutive words.
- Tried and dropped: per-signature passes over the segments with the
  assembler state in locals (bucketing the segments costs ~4 ns each, more
  than it saves); min/max instead of branches when a segment joins a blob
  (no gain); an int64 pool (no gain).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Fields of a blob's row in the pool: STRIDE int32 words per blob, the ones
# the segment loop reads first at the front.
NEXT = 0  # next blob in its list (active or finished), or NIL
LB_START = 1  # lastBottom: the span of the previous row the next segments connect to
LB_END = 2
LB_ROW = 3
NB_ROW = 4  # nextBottom: the span of the current row, under construction
NB_START = 5
NB_END = 6
LEFT = 7  # bounding box, inclusive
RIGHT = 8
TOP = 9
AREA = 10  # pixel count: the sum of its segments' lengths
SHIFT = 4
STRIDE = 1 << SHIFT

NIL = -1
INVALID_ROW = 0x1FF  # SSegment::invalid_row (a 9-bit row field)

# The ``work`` array (int32), at fixed offsets:
CFG = 0  # parameters, set once by the caller
CFG_MODE = CFG + 0  # color code mode
CFG_MAX_BLOBS = CFG + 1  # effective max blocks (<= 100)
CFG_MAX_PER_MODEL = CFG + 2  # max blocks per signature
CFG_MIN_AREA = CFG + 3  # min block area as the firmware's (int) cast
CFG_CC = CFG + 8  # 8 flags: CC_SIGNATURE(s) for s = 0..7 (index 0 is "CC_ONLY mode")
CURRENT = 16  # assembler state, one word per signature: currentBlob
PREVIOUS = 24  # previousBlobPtr: the blob whose next field points at currentBlob
ROW = 32  # currentRow
FINISHED = 40  # head of the finished list (blobs are pushed on its front)
ACTIVE = 48  # head of the active list
MAX_BLOBS = 100  # size of the firmware's blob buffer, in BlobA entries
BLOB_COLUMN = 128
BLOBS = 64  # the blob buffer, one column of BLOB_COLUMN words per field (B_*)
B_MODEL = 0
B_LEFT = 1
B_RIGHT = 2
B_TOP = 3
B_BOTTOM = 4
CLUMP = BLOBS + 5 * BLOB_COLUMN  # processCC scratch: members, kept, area, dist (16 words each)
CANDIDATES = CLUMP + 64  # blobs of colour-code signatures, in order
POOL = CANDIDATES + BLOB_COLUMN  # blob rows, one per new blob

# The ``out`` array (uint16): normal rows (BlobA, 5 words), then colour-code rows (BlobB, 6 words).
OUT_CODES = 5 * MAX_BLOBS
OUT_SIZE = OUT_CODES + 6 * MAX_BLOBS

MIN_COLOR_CODE_AREA = 10
MAX_MERGE_DIST = 7
MAX_CODED_DIST = 8
MAX_CLUMP = 10  # MAX_COLOR_CODE_MODELS * 2: members gathered per colour code
MAX_CODE_DIGITS = 5  # MAX_COLOR_CODE_MODELS
CC_BUFFER_END = 988  # byte offset of the last BlobB slot in the 1000-byte blob buffer
MIXED = 3


def work_size(n_segs: int) -> int:
    """Words of ``work`` for up to ``n_segs`` segments (each makes at most one blob)."""
    return POOL + n_segs * STRIDE


# --------------------------------------------------------------------------- the assembler

# What the segment loop of ``assemble`` does next.
_REWIND = 0  # a new row: check the list head, then start at the first active blob
_SCAN = 1  # test the segment against currentBlob
_MERGE = 2  # the segment joined currentBlob: swallow the next blobs it also reaches
_INSERT = 3  # it joined nothing: a new blob before currentBlob
_DONE = 4


@njit(cache=True, nogil=True)
def assemble(segs, n_segs, work):  # pragma: no cover - compiled by numba
    """CBlobAssembler: feed segments to the seven assemblers and end the frame.

    Parameters
    ----------
    segs:
        int64[n, 4] segments (signature 1..7, row, start, end), in order.
    n_segs:
        How many rows of ``segs`` to use.
    work:
        int32[>= work_size(n_segs)]; after the call ``work[FINISHED + s]``
        heads signature s + 1's finished list, linked by the blobs' NEXT
        words (blob b's row starts at ``POOL + (b << SHIFT)``).
    """
    for s in range(7):
        work[ACTIVE + s] = NIL
        work[CURRENT + s] = NIL
        work[PREVIOUS + s] = NIL
        work[ROW + s] = -1
        work[FINISHED + s] = NIL
    used = 0
    for i in range(n_segs):
        s = segs[i, 0] - 1
        row = segs[i, 1]
        start = segs[i, 2]
        end = segs[i, 3]
        q = 0  # currentBlob's row in work
        # ``check`` is the "next" field to run BlobNewRow on before going on:
        # NIL for the list head, a blob index for that blob's next field,
        # or -2 for nothing to check.
        check = -2
        if row != work[ROW + s]:
            work[ROW + s] = row
            check = NIL
            phase = _REWIND
        else:
            phase = _SCAN
        while phase != _DONE:
            if check != -2:
                # BlobNewRow(check): blobs there that missed a row are finished
                # (pushed on the finished list if 3 or more rows tall, else deleted).
                field = ACTIVE + s if check == NIL else POOL + (check << SHIFT) + NEXT
                while True:
                    b = work[field]
                    if b == NIL:
                        break
                    p = POOL + (b << SHIFT)
                    if work[p + NB_ROW] != INVALID_ROW:  # CBlob::NewRow
                        work[p + LB_ROW] = work[p + NB_ROW]
                        work[p + LB_START] = work[p + NB_START]
                        work[p + LB_END] = work[p + NB_END]
                        work[p + NB_ROW] = INVALID_ROW
                    if row - work[p + LB_ROW] <= 1:
                        break
                    work[field] = work[p + NEXT]
                    if work[p + LB_ROW] - work[p + TOP] > 1:
                        work[p + NEXT] = work[FINISHED + s]
                        work[FINISHED + s] = b
                check = -2
                if phase == _REWIND:
                    work[PREVIOUS + s] = NIL
                    work[CURRENT + s] = work[ACTIVE + s]
                    phase = _SCAN
                    if work[CURRENT + s] != NIL:
                        check = work[CURRENT + s]
                        continue
            if phase == _SCAN:
                cur = work[CURRENT + s]
                q = POOL + (cur << SHIFT)
                if cur == NIL or end < work[q + LB_START]:
                    phase = _INSERT
                elif start > work[q + LB_END]:
                    # Entirely right of this blob's span: advance to the next blob.
                    work[PREVIOUS + s] = cur
                    work[CURRENT + s] = work[q + NEXT]
                    if work[CURRENT + s] != NIL:
                        check = work[CURRENT + s]
                    continue
                else:
                    # CBlob::Add: box, the row's span (first start .. last end), area.
                    if start < work[q + LEFT]:
                        work[q + LEFT] = start
                    if row < work[q + TOP]:
                        work[q + TOP] = row
                    if end > work[q + RIGHT]:
                        work[q + RIGHT] = end
                    if work[q + NB_ROW] == INVALID_ROW:
                        work[q + NB_ROW] = row
                        work[q + NB_START] = start
                    work[q + NB_END] = end
                    work[q + AREA] += end - start + 1
                    phase = _MERGE
            if phase == _MERGE:
                other = work[q + NEXT]
                o = POOL + (other << SHIFT)
                if other == NIL or end < work[o + LB_START]:
                    phase = _DONE
                    continue
                # Assimilate: the next blob's span is reached too; it joins this one.
                work[q + NEXT] = work[o + NEXT]
                work[q + AREA] += work[o + AREA]
                if work[o + LEFT] < work[q + LEFT]:
                    work[q + LEFT] = work[o + LEFT]
                if work[o + TOP] < work[q + TOP]:
                    work[q + TOP] = work[o + TOP]
                if work[o + RIGHT] > work[q + RIGHT]:
                    work[q + RIGHT] = work[o + RIGHT]
                if work[o + LB_END] > work[q + LB_END]:
                    work[q + LB_END] = work[o + LB_END]
                check = cur
                continue
            if phase == _INSERT:
                b = used
                used += 1
                p = POOL + (b << SHIFT)
                work[p + LEFT] = start
                work[p + TOP] = row
                work[p + RIGHT] = end
                work[p + AREA] = end - start + 1
                work[p + LB_ROW] = INVALID_ROW
                work[p + LB_START] = 0
                work[p + LB_END] = 0
                work[p + NB_ROW] = row
                work[p + NB_START] = start
                work[p + NB_END] = end
                work[p + NEXT] = work[CURRENT + s]
                if work[PREVIOUS + s] == NIL:
                    work[ACTIVE + s] = b
                else:
                    work[POOL + (work[PREVIOUS + s] << SHIFT) + NEXT] = b
                work[PREVIOUS + s] = b
                phase = _DONE
    # EndFrame: every active blob, left to right, is pushed on the finished list.
    for s in range(7):
        while work[ACTIVE + s] != NIL:
            b = work[ACTIVE + s]
            p = POOL + (b << SHIFT)
            if work[p + NB_ROW] != INVALID_ROW:
                work[p + LB_ROW] = work[p + NB_ROW]
                work[p + LB_START] = work[p + NB_START]
                work[p + LB_END] = work[p + NB_END]
                work[p + NB_ROW] = INVALID_ROW
            work[ACTIVE + s] = work[p + NEXT]
            work[p + NEXT] = work[FINISHED + s]
            work[FINISHED + s] = b


@njit(cache=True, nogil=True)
def sort_finished(head, work):  # pragma: no cover - compiled by numba
    """SortFinished on the list at blob ``head``, relinking it in place: returns (new head, length).

    The list is split in two halves (the first floor(n/2) long), then runs
    of 1, 2, 4, ... blobs are merged from the two lists alternately onto two
    new lists; a blob of the second list goes first only when its area is
    strictly larger. The sorted list is linked by NEXT (its last NEXT is
    not touched: walk it by its length).
    """
    n = 0
    b = head
    while b != NIL:
        n += 1
        b = work[POOL + (b << SHIFT) + NEXT]
    if n < 2:
        return head, n
    n1 = n // 2
    n2 = n - n1
    h1 = head
    h2 = head
    for _ in range(n1):
        h2 = work[POOL + (h2 << SHIFT) + NEXT]
    block = 1
    while n2 > 0:
        i1 = 0
        i2 = 0
        m1 = 0
        m2 = 0
        new1 = NIL
        new2 = NIL
        tail1 = NIL
        tail2 = NIL
        to_first = True
        while i1 < n1 or i2 < n2:
            # MergeLists: up to ``block`` blobs from each old list onto one new list.
            left1 = block
            left2 = block
            while True:
                if left1 > 0 and i1 < n1:
                    if left2 > 0 and i2 < n2 and work[POOL + (h2 << SHIFT) + AREA] > work[POOL + (h1 << SHIFT) + AREA]:
                        item = h2
                        h2 = work[POOL + (h2 << SHIFT) + NEXT]
                        i2 += 1
                        left2 -= 1
                    else:
                        item = h1
                        h1 = work[POOL + (h1 << SHIFT) + NEXT]
                        i1 += 1
                        left1 -= 1
                elif left2 > 0 and i2 < n2:
                    item = h2
                    h2 = work[POOL + (h2 << SHIFT) + NEXT]
                    i2 += 1
                    left2 -= 1
                else:
                    break
                if to_first:
                    if m1 == 0:
                        new1 = item
                    else:
                        work[POOL + (tail1 << SHIFT) + NEXT] = item
                    tail1 = item
                    m1 += 1
                else:
                    if m2 == 0:
                        new2 = item
                    else:
                        work[POOL + (tail2 << SHIFT) + NEXT] = item
                    tail2 = item
                    m2 += 1
            to_first = not to_first
        h1 = new1
        h2 = new2
        n1 = m1
        n2 = m2
        block <<= 1
    return h1, n1


# --------------------------------------------------------------------------- blobify: box rules


@njit(cache=True, nogil=True)
def _combine2(work, first, count):  # pragma: no cover - compiled by numba
    # Each later blob j close to one side of blob i extends that one side of
    # i and is dropped. i's own box is read once per i (stale afterwards).
    # Any of the four cases needs the boxes to meet once i's is grown by
    # MAX_MERGE_DIST on each side (boxes have left <= right, top <= bottom):
    # that branch-free test turns away almost every pair.
    invalid = 0
    model = BLOBS + B_MODEL * BLOB_COLUMN
    lefts = BLOBS + B_LEFT * BLOB_COLUMN
    rights = BLOBS + B_RIGHT * BLOB_COLUMN
    tops = BLOBS + B_TOP * BLOB_COLUMN
    bottoms = BLOBS + B_BOTTOM * BLOB_COLUMN
    for i in range(first, first + count):
        if work[model + i] == 0:
            continue
        left0 = work[lefts + i]
        right0 = work[rights + i]
        top0 = work[tops + i]
        bottom0 = work[bottoms + i]
        for j in range(i + 1, first + count):
            left = work[lefts + j]
            right = work[rights + j]
            top = work[tops + j]
            bottom = work[bottoms + j]
            near = (
                (right >= left0 - MAX_MERGE_DIST)
                & (left <= right0 + MAX_MERGE_DIST)
                & (bottom >= top0 - MAX_MERGE_DIST)
                & (top <= bottom0 + MAX_MERGE_DIST)
                & (work[model + j] != 0)
            )
            if not near:
                continue
            rows_touch = (top0 <= top and top <= bottom0) or (top0 <= bottom and bottom <= bottom0)
            cols_touch = (left0 <= left and left <= right0) or (left0 <= right and right <= right0)
            if left <= left0 and left0 - right <= MAX_MERGE_DIST and rows_touch:
                work[lefts + i] = left
            elif right >= right0 and left - right0 <= MAX_MERGE_DIST and rows_touch:
                work[rights + i] = right
            elif top <= top0 and top0 - bottom <= MAX_MERGE_DIST and cols_touch:
                work[tops + i] = top
            elif bottom >= bottom0 and top - bottom0 <= MAX_MERGE_DIST and cols_touch:
                work[bottoms + i] = bottom
            else:
                continue
            work[model + j] = 0
            invalid += 1
    return invalid


@njit(cache=True, nogil=True)
def _combine(work, count):  # pragma: no cover - compiled by numba
    # A box inside another one is dropped (of two equal boxes, the later one).
    # Either containment needs the boxes to overlap: a branch-free test first.
    invalid = 0
    model = BLOBS + B_MODEL * BLOB_COLUMN
    lefts = BLOBS + B_LEFT * BLOB_COLUMN
    rights = BLOBS + B_RIGHT * BLOB_COLUMN
    tops = BLOBS + B_TOP * BLOB_COLUMN
    bottoms = BLOBS + B_BOTTOM * BLOB_COLUMN
    for i in range(count):
        if work[model + i] == 0:
            continue
        left0 = work[lefts + i]
        right0 = work[rights + i]
        top0 = work[tops + i]
        bottom0 = work[bottoms + i]
        for j in range(i + 1, count):
            left = work[lefts + j]
            right = work[rights + j]
            top = work[tops + j]
            bottom = work[bottoms + j]
            overlap = (right >= left0) & (left <= right0) & (bottom >= top0) & (top <= bottom0) & (work[model + j] != 0)
            if not overlap:
                continue
            if left0 <= left and right0 >= right and top0 <= top and bottom0 >= bottom:
                work[model + j] = 0
                invalid += 1
            elif left <= left0 and right >= right0 and top <= top0 and bottom >= bottom0:
                work[model + i] = 0
                invalid += 1
    return invalid


# --------------------------------------------------------------------------- colour codes


@njit(cache=True, nogil=True)
def _spans_meet(lo0, hi0, lo1, hi1):  # pragma: no cover - compiled by numba
    # The firmware's overlap test of two inclusive spans (also true when one contains the other).
    return (lo0 <= lo1 and lo1 <= hi0) or (lo0 <= hi1 and (hi1 <= hi0 or lo1 <= lo0))


@njit(cache=True, nogil=True)
def _gap(left0, right0, top0, bottom0, left1, right1, top1, bottom1):  # pragma: no cover - compiled by numba
    # Edge distance along the axis where the boxes meet in the other axis; 0x7fff if they do not.
    rows = _spans_meet(top0, bottom0, top1, bottom1)
    cols = _spans_meet(left0, right0, left1, right1)
    if left0 >= left1 and rows:
        return left0 - right1
    if left1 >= left0 and rows:
        return left1 - right0
    if top0 >= top1 and cols:
        return top0 - bottom1
    if top1 >= top0 and cols:
        return top1 - bottom0
    return 0x7FFF


@njit(cache=True, nogil=True)
def _close(ma, la, ra, ta, ba, mb, lb, rb, tb, bb, cc_a, cc_b):  # pragma: no cover - compiled by numba
    # closeby: two valid blobs with different models, both of colour-code
    # signatures (cc_a, cc_b), at most MAX_CODED_DIST apart. Meeting spans
    # overlap, so a gap that small needs the boxes to meet once grown by
    # MAX_CODED_DIST: a branch-free test of that first.
    near = (
        (rb >= la - MAX_CODED_DIST)
        & (lb <= ra + MAX_CODED_DIST)
        & (bb >= ta - MAX_CODED_DIST)
        & (tb <= ba + MAX_CODED_DIST)
    )
    if not near:
        return False
    if ma == 0 or mb == 0 or ma == mb or not cc_a or not cc_b:
        return False
    return _gap(la, ra, ta, ba, lb, rb, tb, bb) <= MAX_CODED_DIST


@njit(cache=True, nogil=True)
def _angle(acx, acy, bcx, bcy):  # pragma: no cover - compiled by numba
    # Degrees from centre a to centre b, counter-clockwise with y up, in float32, truncated.
    radians = np.arctan2(np.float32(acy - bcy), np.float32(bcx - acx))
    degrees = np.float32(np.float32(radians * np.float32(180.0)) / np.float32(3.1415))
    return int(degrees)


@njit(cache=True, nogil=True)
def _colour_codes(work, count, out):  # pragma: no cover - compiled by numba
    """processCC over the ``count`` blobs; colour-code rows go to ``out[OUT_CODES:]``; returns how many.

    Only blobs of colour-code signatures can be close, get tags or join a
    clump, and a blob keeps its signature bits and stays valid until pass 3:
    the passes loop over those candidates (in order) instead of all blobs.
    """
    model = BLOBS + B_MODEL * BLOB_COLUMN
    lefts = BLOBS + B_LEFT * BLOB_COLUMN
    rights = BLOBS + B_RIGHT * BLOB_COLUMN
    tops = BLOBS + B_TOP * BLOB_COLUMN
    bottoms = BLOBS + B_BOTTOM * BLOB_COLUMN
    n_cand = 0
    for k in range(count):
        m = work[model + k]
        work[CANDIDATES + n_cand] = k
        n_cand += (m != 0) & (work[CFG_CC + (m & 7)] != 0)
    tags = 0
    # Pass 1: tag close pairs; a tagged blob passes its tag to an untagged neighbour.
    # Closeness depends on the models, which tagging changes: read afresh per pair.
    for ci in range(n_cand):
        i = work[CANDIDATES + ci]
        li = work[lefts + i]
        ri = work[rights + i]
        ti = work[tops + i]
        bi = work[bottoms + i]
        for cj in range(ci + 1, n_cand):
            j = work[CANDIDATES + cj]
            mi = work[model + i]
            mj = work[model + j]
            if not _close(
                mi, li, ri, ti, bi,
                mj, work[lefts + j], work[rights + j], work[tops + j], work[bottoms + j],
                work[CFG_CC + (mi & 7)], work[CFG_CC + (mj & 7)],
            ):  # fmt: skip
                continue
            if mi <= 7 and mj <= 7:
                tags += 1
                work[model + i] = mi | (tags << 3)
                work[model + j] = mj | (tags << 3)
            elif mi > 7 and mj <= 7:
                work[model + j] = mj | (mi & 0xFFF8)
            elif mj > 7 and mi <= 7:
                work[model + i] = mi | (mj & 0xFFF8)
    # Pass 2: clumps with a close pair across them become one clump.
    for ci in range(n_cand):
        i = work[CANDIDATES + ci]
        if work[model + i] <= 7:
            continue
        tag = work[model + i] & 0xFFF8
        for cj in range(ci + 1, n_cand):
            j = work[CANDIDATES + cj]
            mi = work[model + i]
            mj = work[model + j]
            if mj <= 7:
                continue
            other = mj & 0xFFF8
            if tag != other and _close(
                mi, work[lefts + i], work[rights + i], work[tops + i], work[bottoms + i],
                mj, work[lefts + j], work[rights + j], work[tops + j], work[bottoms + j],
                work[CFG_CC + (mi & 7)], work[CFG_CC + (mj & 7)],
            ):  # fmt: skip
                for ck in range(n_cand):
                    k = work[CANDIDATES + ck]
                    if work[model + k] & 0xFFF8 == other:
                        work[model + k] = (work[model + k] & 7) | tag
    # Pass 3: each clump becomes at most one colour-code block, while the
    # blob buffer has room for it after the normal blobs.
    n_codes = 0
    members = CLUMP
    kept = CLUMP + 16
    area = CLUMP + 32
    dist = CLUMP + 48
    for t in range(1, tags + 1):
        if not 10 * count + 12 * n_codes < CC_BUFFER_END:
            break
        j = 0
        for ck in range(n_cand):
            if j >= MAX_CLUMP:
                break
            k = work[CANDIDATES + ck]
            if work[model + k] & 0xFFF8 == t << 3:
                work[members + j] = k
                j += 1
        # cleanup: the area with the most peers within [a/5, 5a] wins; keep the
        # members whose own range holds it. No peers at all: nothing is kept.
        for k in range(j):
            m = work[members + k]
            work[area + k] = (work[rights + m] - work[lefts + m]) * (work[bottoms + m] - work[tops + m])
        most = 0
        chosen = -1
        for k in range(j):
            ak = work[area + k]
            lower = ak * 100 // 500
            upper = ak + ak * 400 // 100
            peers = 0
            for other in range(j):
                if other != k and lower <= work[area + other] and work[area + other] <= upper:
                    peers += 1
            if peers > most:
                most = peers
                chosen = ak
        if chosen < 0:
            continue
        n_kept = 0
        for k in range(j):
            ak = work[area + k]
            if ak * 100 // 500 <= chosen and chosen <= ak + ak * 400 // 100:
                work[kept + n_kept] = work[members + k]
                n_kept += 1
        j = n_kept
        if j < 2:
            continue
        il = 0
        it = 0
        ir = 0
        ib = 0
        width_sum = 0
        height_sum = 0
        for k in range(j):
            m = work[kept + k]
            if work[lefts + work[kept + il]] > work[lefts + m]:
                il = k
            if work[tops + work[kept + it]] > work[tops + m]:
                it = k
            if work[rights + work[kept + ir]] < work[rights + m]:
                ir = k
            if work[bottoms + work[kept + ib]] < work[bottoms + m]:
                ib = k
            width_sum += work[rights + m] - work[lefts + m]
            height_sum += work[bottoms + m] - work[tops + m]
        avg_width = max(width_sum // j, 1)  # members are >= 2 wide and tall, so never 0
        avg_height = max(height_sum // j, 1)
        left = work[lefts + work[kept + il]]
        right = work[rights + work[kept + ir]]
        top = work[tops + work[kept + it]]
        bottom = work[bottoms + work[kept + ib]]
        # Sort (stable bubble sort) by centre distance from the leftmost
        # member along x if the code is wider than tall (in member widths),
        # else from the topmost along y.
        if (right - left) * 100 // avg_width > (bottom - top) * 100 // avg_height:
            lo, hi, first = lefts, rights, work[kept + il]
        else:
            lo, hi, first = tops, bottoms, work[kept + it]
        origin = (work[hi + first] + work[lo + first]) // 2
        for k in range(j):
            m = work[kept + k]
            work[dist + k] = abs(origin - (work[hi + m] + work[lo + m]) // 2)
        swapped = True
        while swapped:
            swapped = False
            for k in range(1, j):
                if work[dist + k - 1] > work[dist + k]:
                    d = work[dist + k - 1]
                    work[dist + k - 1] = work[dist + k]
                    work[dist + k] = d
                    m = work[kept + k - 1]
                    work[kept + k - 1] = work[kept + k]
                    work[kept + k] = m
                    swapped = True
        # cleanup2: of neighbours with the same signature keep the first.
        n_kept = 0
        k = 0
        while k < j:
            work[kept + n_kept] = work[kept + k]
            n_kept += 1
            sig = work[model + work[kept + k]] & 7
            k += 1
            while k < j and work[model + work[kept + k]] & 7 == sig:
                k += 1
        j = n_kept
        if j < 2:
            continue
        if j > MAX_CODE_DIGITS:
            j = MAX_CODE_DIGITS
        forward = 0
        backward = 0
        for k in range(j):
            forward = (forward << 3) | (work[model + work[kept + k]] & 7)
            backward = (backward << 3) | (work[model + work[kept + j - 1 - k]] & 7)
        for k in range(j):
            work[model + work[kept + k]] = 0
        a = work[kept]
        z = work[kept + j - 1]
        acx = (work[rights + a] + work[lefts + a]) // 2
        acy = (work[bottoms + a] + work[tops + a]) // 2
        zcx = (work[rights + z] + work[lefts + z]) // 2
        zcy = (work[bottoms + z] + work[tops + z]) // 2
        row = OUT_CODES + 6 * n_codes
        if forward < backward:
            out[row] = forward
            out[row + 5] = _angle(acx, acy, zcx, zcy)
        else:
            out[row] = backward
            out[row + 5] = _angle(zcx, zcy, acx, acy)
        out[row + 1] = left
        out[row + 2] = right
        out[row + 3] = top
        out[row + 4] = bottom
        n_codes += 1
    # Final pass: tagged blobs left over go; outside MIXED mode so do
    # colour-code-signature blobs that are in no code.
    mixed = work[CFG_MODE] == MIXED
    for k in range(count):
        m = work[model + k]
        if mixed:
            if m > 7:
                work[model + k] = 0
        elif m > 7 or work[CFG_CC + m]:
            work[model + k] = 0
    return n_codes


# --------------------------------------------------------------------------- the frame


@njit(cache=True, nogil=True)
def blob_stage(segs, n_segs, work, out):  # pragma: no cover - compiled by numba
    """Run the M4 blob stage on a frame's segments (``_kernels_m0.run_segments`` or ``frame_scan``).

    Parameters
    ----------
    segs, n_segs:
        int64[n, 4] segments (signature, row, start, end) and how many.
    work:
        int32[>= work_size(n_segs)] with the parameters at CFG_* (the
        caller's, set once); the rest is scratch.
    out:
        uint16[OUT_SIZE] result: the normal blobs' BlobA words (model,
        left, right, top, bottom) from 0, the colour-code blobs' BlobB words
        (every field fits int16; the angle is signed) from OUT_CODES.

    Returns
    -------
    (n_blobs, n_codes)
    """
    assemble(segs, n_segs, work)
    cc_mode = work[CFG_MODE]
    max_blobs = work[CFG_MAX_BLOBS]
    max_per_model = work[CFG_MAX_PER_MODEL]
    min_area = work[CFG_MIN_AREA]
    model = BLOBS + B_MODEL * BLOB_COLUMN
    lefts = BLOBS + B_LEFT * BLOB_COLUMN
    rights = BLOBS + B_RIGHT * BLOB_COLUMN
    tops = BLOBS + B_TOP * BLOB_COLUMN
    bottoms = BLOBS + B_BOTTOM * BLOB_COLUMN
    n = 0
    invalid = 0
    for s in range(7):
        cc = work[CFG_CC + s + 1] != 0
        first = n
        head = work[FINISHED + s]
        if head != NIL and n < max_blobs and max_per_model > 0:
            b, length = sort_finished(head, work)
            limit = MIN_COLOR_CODE_AREA if cc else min_area
            k = 0
            while k < length and n < max_blobs and k < max_per_model:
                # Every visited blob is written; n moves on only for those kept.
                p = POOL + (b << SHIFT)
                b = work[p + NEXT]
                k += 1
                top = work[p + TOP]
                bottom = work[p + LB_ROW]
                work[model + n] = s + 1
                work[lefts + n] = work[p + LEFT]
                work[rights + n] = work[p + RIGHT]
                work[tops + n] = top
                work[bottoms + n] = bottom
                n += (work[p + AREA] >= limit) & (bottom - top > 1)
        if not cc and n - first > 1:
            while True:
                dropped = _combine2(work, first, n - first)
                if dropped == 0:
                    break
                invalid += dropped
    if n > 1:
        invalid += _combine(work, n)
    n_codes = 0
    if cc_mode != 0:
        n_codes = _colour_codes(work, n, out)
    # compress (when something was dropped or colour codes ran): keep order.
    kept = 0
    squeeze = invalid != 0 or cc_mode != 0
    for i in range(n):
        m = work[model + i]
        out[5 * kept] = m
        out[5 * kept + 1] = work[lefts + i]
        out[5 * kept + 2] = work[rights + i]
        out[5 * kept + 3] = work[tops + i]
        out[5 * kept + 4] = work[bottoms + i]
        kept += (m != 0) | (not squeeze)
    return kept, n_codes
