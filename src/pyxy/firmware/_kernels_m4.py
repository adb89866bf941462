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
    finished blobs, each signature's list sorted
        --block_rules: collect per signature (visited counter k), combine2
          (repeated), combine--> the box table
        --colour codes (processCC), compress
    --> out: normal blobs (model, left, right, top, bottom), colour-code blobs (+ angle)

    assembled_stage(rows, ...): the same from blobs already assembled and sorted
    hs_block_rules(raw, params): block_rules on the HS pipeline's RAW_BLOB_DTYPE
        records (Pipeline(rules="pixy"), pyxy.rules), sorted here by signature,
        area descending and raster position; merged records get their parts' sums

``block_rules`` is the one implementation of Pixy's block rules: the
firmware mode and the HS pipeline both run it (it lives here because
numba's cache checks only the file of the function it compiled, so every
callee of a kernel stays in the kernel's module). Its distances (the merge
distance per axis, the minimum span) and the box table's column length are
parameters: the firmware's are 7, 7, 2 and 128; the HS pipeline scales the
distances with its frame size and sizes the table for its blobs.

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

Why it looks like this. Figures: ``BlobStage.blocks`` (kernel and Python
wrapper), medians over the 16 benchmark frames x 30 rounds, the old and the
new code called in turn in one process with the caches stirred before each
call: astronaut 51.0 -> 33.0 us, balls 15.1 -> 9.8 us, dense 108.6 ->
67.2 us, a frame without segments 5.4 -> 1.4 us. Most of what is left is
the assembler's data-dependent branches (with the old code, the same frame run
three times in a row got ~35% faster as the branch predictor learnt it).

- One int32 ``work`` array holds the parameters, the assembler state, the
  blob buffer, the colour-code scratch, the pool and the sort's scratch, at
  fixed offsets named in one table (``WORK``, a :class:`Layout` that lays
  the regions end to end: a new field is one line), and one uint16 ``out``
  array the results: four arguments
  instead of twelve, no allocation per call (the old sort allocated five
  arrays per signature), and the caller turns ``out`` into read-only rows
  with one ``frombuffer(tobytes())`` (0.3 us; ``copy().view()`` took 0.7).
- Every index into ``work`` is cast to unsigned (``_u``): numba makes a
  signed index wrap around (a compare and select on each access). That
  alone took the assembler from 37 to 32 us on the astronaut frames, and it
  lets LLVM vectorise ``_mark_near``.
- A numba function that takes arrays increments and decrements their
  reference counts (atomic operations) on every call, which made small
  helpers cost ~90 ns per segment. The hot loops therefore call only
  helpers whose arguments are plain integers; the one piece of logic the
  firmware runs at four places (finishing the blobs that missed a row) is a
  single block the segment loop jumps back to (a phase variable). The loop
  is short of registers: reading the segments through a 1-D view (a shift,
  not a row stride kept on the stack) saved 1.5-3.5 us, widening a box
  with min/max instead of branches 1.5 us.
- The pair loops of combine2, combine and processCC (up to 100 x 100
  pairs) were mostly mispredicted branches on boxes far apart: for each
  blob, ``_mark_near`` first flags, branch-free and vectorised, the later
  blobs whose boxes meet it once grown by the rule's distance (every rule
  needs that, since boxes have left <= right and top <= bottom), and only
  those go through the firmware's exact tests. processCC loops over the
  blobs of colour-code signatures only, the only ones it can tag. The blob
  buffer is stored by field (one column per B_* field) for those loops.
- The finished-list sort merges arrays of blob indices (copied from the
  list once) rather than relinking the list: no pointer chasing (0.5-3 us).
- Sharing ``block_rules`` with the HS pipeline (the column length and the
  distances as arguments, the box table's source and parent columns, every
  signature sorted before the rules) cost 0-2 % of ``blob_stage``: the old
  and the new kernel called in turn on the 16 frames of each benchmark
  scene, medians of the per-call ratios 1.00-1.02 over several runs
  (astronaut 45.4 -> 45.3 us, balls 16.6 -> 17.1 us, dense 84.6 -> 86.6 us
  in one of them); inlining it into its two callers gained nothing.
- Tried and dropped: per-signature passes over the segments with the
  assembler state in locals (bucketing the segments costs ~4 ns each, more
  than it saves); the state in locals with a sentinel list head per
  signature (dense -1.6 us, balls +0.7 us); the segment loop without the
  phase variable (+3 to +7 us); the blob counter in ``work`` instead of a
  register (+2.7 to +4.3 us); select-based NewRow and first-segment updates,
  a branch-free merge step in the sort, an int64 pool, a 64-byte aligned
  pool (no gain).
"""

from __future__ import annotations

import numpy as np
from numba import njit


class Layout:
    """Regions of an int array, laid end to end in the order they are declared.

    ``at = layout.region(name, words)`` gives the region's first index and
    the next region starts where it ends, so adding a field is one line and
    nothing is laid by hand. The kernels see only the resulting integers
    (module constants, which numba compiles in); ``regions`` keeps the table,
    and ``tests/test_firmware_layout.py`` checks that no two regions overlap
    and that each layout fits the room its container gives it.
    """

    def __init__(self, name: str, start: int = 0) -> None:
        self.name = name
        self.start = start
        self.end = start
        self.regions: dict[str, tuple[int, int]] = {}  # name -> (first index, words)

    def region(self, name: str, words: int) -> int:
        """Append a region of ``words`` words; returns its first index."""
        at = self.end
        self.regions[name] = (at, words)
        self.end = at + words
        return at

    @property
    def size(self) -> int:
        return self.end - self.start


MAX_BLOBS = 100  # size of the firmware's blob buffer, in BlobA entries
BLOB_COLUMN = 128  # the firmware's column length (MAX_BLOBS, rounded up)
MAX_CLUMP = 10  # MAX_COLOR_CODE_MODELS * 2: members gathered per colour code

# Fields of a blob's row in the pool: STRIDE int32 words per blob, the ones
# the segment loop reads first at the front.
BLOB_ROW = Layout("blob row")
NEXT = BLOB_ROW.region("NEXT", 1)  # next blob in its list (active or finished), or NIL
LB_START = BLOB_ROW.region("LB_START", 1)  # lastBottom: the span of the previous row the next segments connect to
LB_END = BLOB_ROW.region("LB_END", 1)
LB_ROW = BLOB_ROW.region("LB_ROW", 1)
NB_ROW = BLOB_ROW.region("NB_ROW", 1)  # nextBottom: the span of the current row, under construction
NB_START = BLOB_ROW.region("NB_START", 1)
NB_END = BLOB_ROW.region("NB_END", 1)
LEFT = BLOB_ROW.region("LEFT", 1)  # bounding box, inclusive
RIGHT = BLOB_ROW.region("RIGHT", 1)
TOP = BLOB_ROW.region("TOP", 1)
AREA = BLOB_ROW.region("AREA", 1)  # pixel count: the sum of its segments' lengths
SHIFT = 4  # a blob's row is ``pool + (blob << SHIFT)``: room for BLOB_ROW, a power of two
STRIDE = 1 << SHIFT

# Fields of the box table (the blob buffer), stored by field: field f of slot
# i is at ``BLOBS + f * column + i``.
BOX_TABLE = Layout("box table")  # in columns
B_MODEL = BOX_TABLE.region("B_MODEL", 1)
B_LEFT = BOX_TABLE.region("B_LEFT", 1)
B_RIGHT = BOX_TABLE.region("B_RIGHT", 1)
B_TOP = BOX_TABLE.region("B_TOP", 1)
B_BOTTOM = BOX_TABLE.region("B_BOTTOM", 1)
B_NEAR = BOX_TABLE.region("B_NEAR", 1)  # _mark_near's flags
B_SOURCE = BOX_TABLE.region("B_SOURCE", 1)  # the pool row the slot was collected from
B_PARENT = BOX_TABLE.region("B_PARENT", 1)  # the slot combine2 merged this one into, or NIL
BOX_FIELDS = BOX_TABLE.size
BOX_COLUMNS = B_BOTTOM + 1  # the columns _mark_near reads (B_MODEL..B_BOTTOM)

# Indices into ``work`` are cast to unsigned: numba makes every signed index
# wrap around (a negative one counts from the end), a compare and select on
# each access, and that alone kept the pair loops from being vectorised.
_u = np.uint64

NIL = -1
INVALID_ROW = 0x1FF  # SSegment::invalid_row (a 9-bit row field)

# The ``work`` array (int32 for the firmware, int64 for hs_block_rules). The
# box table's regions have BLOB_COLUMN words a column here; hs_block_rules
# lays out the same regions up to BLOBS, then its own column length.
WORK = Layout("work")
CFG_SIZE = 16  # the parameters (the caller's params array for hs_block_rules has this length)
CFG = WORK.region("CFG", CFG_SIZE)  # parameters, set once by the caller
CURRENT = WORK.region("CURRENT", 8)  # assembler state, one word per signature: currentBlob
PREVIOUS = WORK.region("PREVIOUS", 8)  # previousBlobPtr: the blob whose next field points at currentBlob
ROW = WORK.region("ROW", 8)  # currentRow
FINISHED = WORK.region("FINISHED", 8)  # head of the finished list (blobs are pushed on its front)
ACTIVE = WORK.region("ACTIVE", 8)  # head of the active list
ORDER = WORK.region("ORDER", 8)  # per signature: where in work its blob indices (pool rows), largest area first, start
LENGTH = WORK.region("LENGTH", 8)  # ... and how many there are
BLOBS = WORK.region("BLOBS", BOX_FIELDS * BLOB_COLUMN)  # the blob buffer (the box table)
CLUMP = WORK.region("CLUMP", 64)  # processCC scratch (CLUMP_FIELDS)
CANDIDATES = WORK.region("CANDIDATES", BLOB_COLUMN)  # blobs of colour-code signatures, in order
CAND_BOXES = WORK.region("CAND_BOXES", BOX_COLUMNS * BLOB_COLUMN)  # their boxes, like BLOBS (the model column unused)
POOL = WORK.end  # blob rows, one per new blob, then the sort's scratch (work_size)
NEAR = BLOBS + B_NEAR * BLOB_COLUMN

# The parameters, inside CFG.
CFG_FIELDS = Layout("CFG", CFG)
CFG_MODE = CFG_FIELDS.region("CFG_MODE", 1)  # color code mode
CFG_MAX_BLOBS = CFG_FIELDS.region("CFG_MAX_BLOBS", 1)  # effective max blocks (<= 100)
CFG_MAX_PER_MODEL = CFG_FIELDS.region("CFG_MAX_PER_MODEL", 1)  # max blocks per signature
CFG_MIN_AREA = CFG_FIELDS.region("CFG_MIN_AREA", 1)  # min block area as the firmware's (int) cast
CFG_MERGE_X = CFG_FIELDS.region("CFG_MERGE_X", 1)  # combine2's largest gap across columns (MAX_MERGE_DIST)
CFG_MERGE_Y = CFG_FIELDS.region("CFG_MERGE_Y", 1)  # ... across rows (MAX_MERGE_DIST)
CFG_MIN_SPAN = CFG_FIELDS.region("CFG_MIN_SPAN", 1)  # a blob is collected if bottom - top >= this (2: 1-2 rows go)
CFG_CC = CFG_FIELDS.region("CFG_CC", 8)  # 8 flags: CC_SIGNATURE(s) for s = 0..7 (index 0 is "CC_ONLY mode")

# processCC's scratch, inside CLUMP: one clump's members, those kept, their areas and distances.
CLUMP_FIELDS = Layout("CLUMP", CLUMP)
CLUMP_MEMBERS = CLUMP_FIELDS.region("CLUMP_MEMBERS", 16)
CLUMP_KEPT = CLUMP_FIELDS.region("CLUMP_KEPT", 16)
CLUMP_AREA = CLUMP_FIELDS.region("CLUMP_AREA", 16)
CLUMP_DIST = CLUMP_FIELDS.region("CLUMP_DIST", 16)

# The ``out`` array (uint16): normal rows (BlobA, 5 words), then colour-code rows (BlobB, 6 words).
OUT = Layout("out")
OUT_NORMAL = OUT.region("OUT_NORMAL", 5 * MAX_BLOBS)
OUT_CODES = OUT.region("OUT_CODES", 6 * MAX_BLOBS)
OUT_SIZE = OUT.end

#: Every layout of this module, for the tests: (layout, the room it must fit in).
LAYOUTS = (
    (WORK, WORK.size),
    (CFG_FIELDS, CFG_SIZE),
    (CLUMP_FIELDS, WORK.regions["CLUMP"][1]),
    (BLOB_ROW, STRIDE),
    (BOX_TABLE, BOX_FIELDS),
    (OUT, OUT_SIZE),
)

MIN_COLOR_CODE_AREA = 10
MAX_MERGE_DIST = 7
MIN_SPAN = 2  # blobify skips a blob with bottom - top <= 1 (1 or 2 rows)
MAX_CODED_DIST = 8
MAX_CODE_DIGITS = 5  # MAX_COLOR_CODE_MODELS
CC_BUFFER_END = 988  # byte offset of the last BlobB slot in the 1000-byte blob buffer
MIXED = 3


def work_size(n_segs: int) -> int:
    """Words of ``work`` for up to ``n_segs`` segments (each makes at most one blob; 4 words each for the sort)."""
    return POOL + n_segs * (STRIDE + 4)


@njit(cache=True, nogil=True)
def hs_work_size(n_blobs):
    """Words of ``work`` (int64) :func:`hs_block_rules` needs for ``n_blobs`` blob records: the
    regions up to BLOBS, the box table with ``n_blobs`` words a column, a pool row per record and
    two words per record for the sort."""
    return BLOBS + BOX_FIELDS * n_blobs + n_blobs * (STRIDE + 2)


# --------------------------------------------------------------------------- the assembler

# What the segment loop of ``assemble`` does next.
_REWIND = 0  # a new row: check the list head, then start at the first active blob
_SCAN = 1  # test the segment against currentBlob
_MERGE = 2  # the segment joined currentBlob: swallow the next blobs it also reaches
_INSERT = 3  # it joined nothing: a new blob before currentBlob
_DONE = 4


@njit(cache=True, nogil=True)
def assemble(segs, n_segs, work):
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

    Returns
    -------
    How many blobs it made (pool rows in use).
    """
    for s in range(7):
        work[_u(ACTIVE + s)] = NIL
        work[_u(CURRENT + s)] = NIL
        work[_u(PREVIOUS + s)] = NIL
        work[_u(ROW + s)] = -1
        work[_u(FINISHED + s)] = NIL
    used = 0
    flat = segs.reshape(segs.size)  # 1-D: a shift, not the row stride, which the loop had to keep on the stack
    for i in range(n_segs):
        s = flat[_u(4 * i)] - 1
        row = flat[_u(4 * i + 1)]
        start = flat[_u(4 * i + 2)]
        end = flat[_u(4 * i + 3)]
        q = 0  # currentBlob's row in work
        # ``check`` is the "next" field to run BlobNewRow on before going on:
        # NIL for the list head, a blob index for that blob's next field,
        # or -2 for nothing to check.
        check = -2
        if row != work[_u(ROW + s)]:
            work[_u(ROW + s)] = row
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
                    b = work[_u(field)]
                    if b == NIL:
                        break
                    p = POOL + (b << SHIFT)
                    if work[_u(p + NB_ROW)] != INVALID_ROW:  # CBlob::NewRow
                        work[_u(p + LB_ROW)] = work[_u(p + NB_ROW)]
                        work[_u(p + LB_START)] = work[_u(p + NB_START)]
                        work[_u(p + LB_END)] = work[_u(p + NB_END)]
                        work[_u(p + NB_ROW)] = INVALID_ROW
                    if row - work[_u(p + LB_ROW)] <= 1:
                        break
                    work[_u(field)] = work[_u(p + NEXT)]
                    if work[_u(p + LB_ROW)] - work[_u(p + TOP)] > 1:
                        work[_u(p + NEXT)] = work[_u(FINISHED + s)]
                        work[_u(FINISHED + s)] = b
                check = -2
                if phase == _REWIND:
                    work[_u(PREVIOUS + s)] = NIL
                    work[_u(CURRENT + s)] = work[_u(ACTIVE + s)]
                    phase = _SCAN
                    if work[_u(CURRENT + s)] != NIL:
                        check = work[_u(CURRENT + s)]
                        continue
            if phase == _SCAN:
                cur = work[_u(CURRENT + s)]
                q = POOL + (cur << SHIFT)
                if cur == NIL or end < work[_u(q + LB_START)]:
                    phase = _INSERT
                elif start > work[_u(q + LB_END)]:
                    # Entirely right of this blob's span: advance to the next blob.
                    work[_u(PREVIOUS + s)] = cur
                    work[_u(CURRENT + s)] = work[_u(q + NEXT)]
                    if work[_u(CURRENT + s)] != NIL:
                        check = work[_u(CURRENT + s)]
                    continue
                else:
                    # CBlob::Add: box, the row's span (first start .. last end), area.
                    work[_u(q + LEFT)] = min(work[_u(q + LEFT)], start)  # select, not branch
                    work[_u(q + RIGHT)] = max(work[_u(q + RIGHT)], end)
                    if row < work[_u(q + TOP)]:
                        work[_u(q + TOP)] = row
                    if work[_u(q + NB_ROW)] == INVALID_ROW:
                        work[_u(q + NB_ROW)] = row
                        work[_u(q + NB_START)] = start
                    work[_u(q + NB_END)] = end
                    work[_u(q + AREA)] += end - start + 1
                    phase = _MERGE
            if phase == _MERGE:
                other = work[_u(q + NEXT)]
                o = POOL + (other << SHIFT)
                if other == NIL or end < work[_u(o + LB_START)]:
                    phase = _DONE
                    continue
                # Assimilate: the next blob's span is reached too; it joins this one.
                work[_u(q + NEXT)] = work[_u(o + NEXT)]
                work[_u(q + AREA)] += work[_u(o + AREA)]
                if work[_u(o + LEFT)] < work[_u(q + LEFT)]:
                    work[_u(q + LEFT)] = work[_u(o + LEFT)]
                if work[_u(o + TOP)] < work[_u(q + TOP)]:
                    work[_u(q + TOP)] = work[_u(o + TOP)]
                if work[_u(o + RIGHT)] > work[_u(q + RIGHT)]:
                    work[_u(q + RIGHT)] = work[_u(o + RIGHT)]
                if work[_u(o + LB_END)] > work[_u(q + LB_END)]:
                    work[_u(q + LB_END)] = work[_u(o + LB_END)]
                check = cur
                continue
            if phase == _INSERT:
                b = used
                used += 1
                p = POOL + (b << SHIFT)
                work[_u(p + LEFT)] = start
                work[_u(p + TOP)] = row
                work[_u(p + RIGHT)] = end
                work[_u(p + AREA)] = end - start + 1
                work[_u(p + LB_ROW)] = INVALID_ROW
                work[_u(p + LB_START)] = 0
                work[_u(p + LB_END)] = 0
                work[_u(p + NB_ROW)] = row
                work[_u(p + NB_START)] = start
                work[_u(p + NB_END)] = end
                work[_u(p + NEXT)] = work[_u(CURRENT + s)]
                if work[_u(PREVIOUS + s)] == NIL:
                    work[_u(ACTIVE + s)] = b
                else:
                    work[_u(POOL + (work[_u(PREVIOUS + s)] << SHIFT) + NEXT)] = b
                work[_u(PREVIOUS + s)] = b
                phase = _DONE
    # EndFrame: every active blob, left to right, is pushed on the finished list.
    for s in range(7):
        while work[_u(ACTIVE + s)] != NIL:
            b = work[_u(ACTIVE + s)]
            p = POOL + (b << SHIFT)
            if work[_u(p + NB_ROW)] != INVALID_ROW:
                work[_u(p + LB_ROW)] = work[_u(p + NB_ROW)]
                work[_u(p + LB_START)] = work[_u(p + NB_START)]
                work[_u(p + LB_END)] = work[_u(p + NB_END)]
                work[_u(p + NB_ROW)] = INVALID_ROW
            work[_u(ACTIVE + s)] = work[_u(p + NEXT)]
            work[_u(p + NEXT)] = work[_u(FINISHED + s)]
            work[_u(FINISHED + s)] = b
    return used


@njit(cache=True, nogil=True)
def sort_finished(head, work, scratch):
    """SortFinished on the list at blob ``head``: returns (offset, n) of the sorted blob indices in ``work``.

    The list is split in two halves (the first floor(n/2) long), then runs
    of 1, 2, 4, ... blobs are merged from the two lists alternately onto two
    new lists; a blob of the second list goes first only when its area is
    strictly larger. The lists are arrays of blob indices in four regions of
    n words from ``scratch`` on (the free words after the pool rows in use:
    ``work_size`` leaves 4 a segment), which a merge reads without chasing
    pointers; the linked list itself is left as it is.
    """
    n = 0
    b = head
    while b != NIL:
        work[_u(scratch + n)] = b
        n += 1
        b = work[_u(POOL + (b << SHIFT) + NEXT)]
    if n < 2:
        return scratch, n
    n1 = n // 2
    n2 = n - n1
    o1 = scratch
    o2 = scratch + n
    p1 = scratch + 2 * n
    p2 = scratch + 3 * n
    for k in range(n2):  # the second half to its own region
        work[_u(o2 + k)] = work[_u(o1 + n1 + k)]
    block = 1
    while n2 > 0:
        i1 = 0
        i2 = 0
        m1 = 0
        m2 = 0
        to_first = True
        while i1 < n1 or i2 < n2:
            left1 = block
            left2 = block
            while True:
                if left1 > 0 and i1 < n1:
                    a = work[_u(o1 + i1)]
                    if left2 > 0 and i2 < n2:
                        c = work[_u(o2 + i2)]
                        if work[_u(POOL + (c << SHIFT) + AREA)] > work[_u(POOL + (a << SHIFT) + AREA)]:
                            item = c
                            i2 += 1
                            left2 -= 1
                        else:
                            item = a
                            i1 += 1
                            left1 -= 1
                    else:
                        item = a
                        i1 += 1
                        left1 -= 1
                elif left2 > 0 and i2 < n2:
                    item = work[_u(o2 + i2)]
                    i2 += 1
                    left2 -= 1
                else:
                    break
                if to_first:
                    work[_u(p1 + m1)] = item
                    m1 += 1
                else:
                    work[_u(p2 + m2)] = item
                    m2 += 1
            to_first = not to_first
        o1, p1 = p1, o1
        o2, p2 = p2, o2
        n1 = m1
        n2 = m2
        block <<= 1
    return o1, n1


@njit(cache=True, nogil=True)
def _mark_near(work, boxes, column, near, j0, j1, left, right, top, bottom):
    # work[near + j] = whether valid blob j of the box table at ``boxes``
    # (fields B_MODEL..B_BOTTOM, ``column`` words apart) meets the box
    # (left, right, top, bottom), for j0 <= j < j1; returns how many do.
    # Branch-free and vectorised (see the module docstring).
    hits = 0
    for j in range(j0, j1):
        hit = (
            (work[_u(boxes + B_RIGHT * column + j)] >= left)
            & (work[_u(boxes + B_LEFT * column + j)] <= right)
            & (work[_u(boxes + B_BOTTOM * column + j)] >= top)
            & (work[_u(boxes + B_TOP * column + j)] <= bottom)
            & (work[_u(boxes + B_MODEL * column + j)] != 0)
        )
        work[_u(near + j)] = hit
        hits += hit
    return hits


@njit(cache=True, nogil=True)
def _combine2(work, column, first, count, merge_x, merge_y):
    # Each later blob j close to one side of blob i extends that one side of
    # i and is dropped (B_PARENT says into which i). i's own box is read once
    # per i (stale afterwards). Any of the four cases needs the boxes to meet
    # once i's is grown by the merge distance on each side (boxes have
    # left <= right, top <= bottom): _mark_near finds those j first.
    invalid = 0
    model = BLOBS + B_MODEL * column
    lefts = BLOBS + B_LEFT * column
    rights = BLOBS + B_RIGHT * column
    tops = BLOBS + B_TOP * column
    bottoms = BLOBS + B_BOTTOM * column
    near = BLOBS + B_NEAR * column
    parents = BLOBS + B_PARENT * column
    end = first + count
    for i in range(first, end):
        if work[_u(model + i)] == 0:
            continue
        left0 = work[_u(lefts + i)]
        right0 = work[_u(rights + i)]
        top0 = work[_u(tops + i)]
        bottom0 = work[_u(bottoms + i)]
        grown = _mark_near(
            work, BLOBS, column, near, i + 1, end, left0 - merge_x, right0 + merge_x, top0 - merge_y, bottom0 + merge_y
        )
        if grown == 0:
            continue
        for j in range(i + 1, end):
            if work[_u(near + j)] == 0:
                continue
            left = work[_u(lefts + j)]
            right = work[_u(rights + j)]
            top = work[_u(tops + j)]
            bottom = work[_u(bottoms + j)]
            rows_touch = (top0 <= top and top <= bottom0) or (top0 <= bottom and bottom <= bottom0)
            cols_touch = (left0 <= left and left <= right0) or (left0 <= right and right <= right0)
            if left <= left0 and left0 - right <= merge_x and rows_touch:
                work[_u(lefts + i)] = left
            elif right >= right0 and left - right0 <= merge_x and rows_touch:
                work[_u(rights + i)] = right
            elif top <= top0 and top0 - bottom <= merge_y and cols_touch:
                work[_u(tops + i)] = top
            elif bottom >= bottom0 and top - bottom0 <= merge_y and cols_touch:
                work[_u(bottoms + i)] = bottom
            else:
                continue
            work[_u(model + j)] = 0
            work[_u(parents + j)] = i
            invalid += 1
    return invalid


@njit(cache=True, nogil=True)
def _combine(work, column, count):
    # A box inside another one is dropped (of two equal boxes, the later one).
    # Either containment needs the boxes to meet: _mark_near finds those j first.
    invalid = 0
    model = BLOBS + B_MODEL * column
    lefts = BLOBS + B_LEFT * column
    rights = BLOBS + B_RIGHT * column
    tops = BLOBS + B_TOP * column
    bottoms = BLOBS + B_BOTTOM * column
    near = BLOBS + B_NEAR * column
    for i in range(count):
        if work[_u(model + i)] == 0:
            continue
        left0 = work[_u(lefts + i)]
        right0 = work[_u(rights + i)]
        top0 = work[_u(tops + i)]
        bottom0 = work[_u(bottoms + i)]
        if _mark_near(work, BLOBS, column, near, i + 1, count, left0, right0, top0, bottom0) == 0:
            continue
        for j in range(i + 1, count):
            if work[_u(near + j)] == 0:
                continue
            left = work[_u(lefts + j)]
            right = work[_u(rights + j)]
            top = work[_u(tops + j)]
            bottom = work[_u(bottoms + j)]
            if left0 <= left and right0 >= right and top0 <= top and bottom0 >= bottom:
                work[_u(model + j)] = 0
                invalid += 1
            elif left <= left0 and right >= right0 and top <= top0 and bottom >= bottom0:
                work[_u(model + i)] = 0
                invalid += 1
    return invalid


@njit(cache=True, nogil=True)
def block_rules(work, column, pool):
    """Blobify's steps 1-3, Pixy's block rules: collect, combine2 (repeated), combine.

    The one implementation of the rules: the firmware's blob stage and the
    HS pipeline's ``rules="pixy"`` (:func:`hs_block_rules`) both call it.

    Parameters
    ----------
    work:
        int32 or int64 array. Read: the parameters at CFG_* (max blobs,
        max per signature, min area, merge distances, min span, the
        colour-code flags), per signature s the ``LENGTH + s`` blob indices
        at ``work[ORDER + s]`` (largest area first), and each blob's pool row
        (LEFT, RIGHT, TOP, LB_ROW as its bottom, AREA) at
        ``pool + (index << SHIFT)``. Written: the box table at BLOBS.
    column:
        Words per field of the box table (at least the blobs collected).
    pool:
        Where the pool rows start.

    Returns
    -------
    (n, invalid): slots of the box table in use (signature by signature,
    largest first within each; a slot whose B_MODEL is 0 was merged into
    slot B_PARENT, or deleted when B_PARENT is NIL), and how many are 0.

    For each signature 1..7 in turn, its blobs are visited largest first
    while fewer than max blobs are collected and fewer than max per
    signature are visited (skipped ones count); a blob is collected if its
    area reaches the minimum (MIN_COLOR_CODE_AREA for a colour-code
    signature) and bottom - top >= the min span. A normal signature's
    blobs then go through combine2 until nothing merges. Last, combine
    deletes every box inside another, across signatures.
    """
    max_blobs = work[_u(CFG_MAX_BLOBS)]
    max_per_model = work[_u(CFG_MAX_PER_MODEL)]
    min_area = work[_u(CFG_MIN_AREA)]
    merge_x = work[_u(CFG_MERGE_X)]
    merge_y = work[_u(CFG_MERGE_Y)]
    min_span = work[_u(CFG_MIN_SPAN)]
    model = BLOBS + B_MODEL * column
    lefts = BLOBS + B_LEFT * column
    rights = BLOBS + B_RIGHT * column
    tops = BLOBS + B_TOP * column
    bottoms = BLOBS + B_BOTTOM * column
    sources = BLOBS + B_SOURCE * column
    parents = BLOBS + B_PARENT * column
    n = 0
    invalid = 0
    for s in range(7):
        cc = work[_u(CFG_CC + s + 1)] != 0
        first = n
        length = work[_u(LENGTH + s)]
        if length > 0 and n < max_blobs and max_per_model > 0:
            order = work[_u(ORDER + s)]
            limit = MIN_COLOR_CODE_AREA if cc else min_area
            k = 0
            while k < length and n < max_blobs and k < max_per_model:
                # Every visited blob is written; n moves on only for those kept.
                b = work[_u(order + k)]
                p = pool + (b << SHIFT)
                k += 1
                top = work[_u(p + TOP)]
                bottom = work[_u(p + LB_ROW)]
                work[_u(model + n)] = s + 1
                work[_u(lefts + n)] = work[_u(p + LEFT)]
                work[_u(rights + n)] = work[_u(p + RIGHT)]
                work[_u(tops + n)] = top
                work[_u(bottoms + n)] = bottom
                work[_u(sources + n)] = b
                work[_u(parents + n)] = NIL
                n += (work[_u(p + AREA)] >= limit) & (bottom - top >= min_span)
        if not cc and n - first > 1:
            while True:
                dropped = _combine2(work, column, first, n - first, merge_x, merge_y)
                if dropped == 0:
                    break
                invalid += dropped
    if n > 1:
        invalid += _combine(work, column, n)
    return n, invalid


# --------------------------------------------------------------------------- colour codes


@njit(cache=True, nogil=True)
def _spans_meet(lo0, hi0, lo1, hi1):
    # The firmware's overlap test of two inclusive spans (also true when one contains the other).
    return (lo0 <= lo1 and lo1 <= hi0) or (lo0 <= hi1 and (hi1 <= hi0 or lo1 <= lo0))


@njit(cache=True, nogil=True)
def _gap(left0, right0, top0, bottom0, left1, right1, top1, bottom1):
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
def _close(ma, la, ra, ta, ba, mb, lb, rb, tb, bb, cc_a, cc_b):
    # closeby: two valid blobs with different models, both of colour-code
    # signatures (cc_a, cc_b), at most MAX_CODED_DIST apart.
    if ma == 0 or mb == 0 or ma == mb or not cc_a or not cc_b:
        return False
    return _gap(la, ra, ta, ba, lb, rb, tb, bb) <= MAX_CODED_DIST


@njit(cache=True, nogil=True)
def _angle(acx, acy, bcx, bcy):
    # Degrees from centre a to centre b, counter-clockwise with y up, in float32, truncated.
    radians = np.arctan2(np.float32(acy - bcy), np.float32(bcx - acx))
    degrees = np.float32(np.float32(radians * np.float32(180.0)) / np.float32(3.1415))
    return np.int64(degrees)  # stored into a uint16 word: a numpy integer wraps there, as in numba


@njit(cache=True, nogil=True)
def _colour_codes(work, count, out):
    """processCC over the ``count`` blobs; colour-code rows go to ``out[OUT_CODES:]``; returns how many.

    Only blobs of colour-code signatures can be close, get tags or join a
    clump, and a blob keeps its signature bits and stays valid until pass 3:
    the passes loop over those candidates (in order) instead of all blobs.
    Two blobs at most MAX_CODED_DIST apart (the spans the gap is measured
    across overlap) meet once one is grown by that much: passes 1 and 2 find
    those pairs with _mark_near on a copy of the candidates' boxes first.
    """
    model = BLOBS + B_MODEL * BLOB_COLUMN
    lefts = BLOBS + B_LEFT * BLOB_COLUMN
    rights = BLOBS + B_RIGHT * BLOB_COLUMN
    tops = BLOBS + B_TOP * BLOB_COLUMN
    bottoms = BLOBS + B_BOTTOM * BLOB_COLUMN
    n_cand = 0
    for k in range(count):
        m = work[_u(model + k)]
        work[_u(CANDIDATES + n_cand)] = k
        work[_u(CAND_BOXES + B_MODEL * BLOB_COLUMN + n_cand)] = 1
        work[_u(CAND_BOXES + B_LEFT * BLOB_COLUMN + n_cand)] = work[_u(lefts + k)]
        work[_u(CAND_BOXES + B_RIGHT * BLOB_COLUMN + n_cand)] = work[_u(rights + k)]
        work[_u(CAND_BOXES + B_TOP * BLOB_COLUMN + n_cand)] = work[_u(tops + k)]
        work[_u(CAND_BOXES + B_BOTTOM * BLOB_COLUMN + n_cand)] = work[_u(bottoms + k)]
        n_cand += (m != 0) & (work[_u(CFG_CC + (m & 7))] != 0)
    tags = 0
    d = MAX_CODED_DIST
    # Pass 1: tag close pairs; a tagged blob passes its tag to an untagged neighbour.
    # Closeness depends on the models, which tagging changes: read afresh per pair.
    for ci in range(n_cand):
        i = work[_u(CANDIDATES + ci)]
        li = work[_u(lefts + i)]
        ri = work[_u(rights + i)]
        ti = work[_u(tops + i)]
        bi = work[_u(bottoms + i)]
        if _mark_near(work, CAND_BOXES, BLOB_COLUMN, NEAR, ci + 1, n_cand, li - d, ri + d, ti - d, bi + d) == 0:
            continue
        for cj in range(ci + 1, n_cand):
            if work[_u(NEAR + cj)] == 0:
                continue
            j = work[_u(CANDIDATES + cj)]
            mi = work[_u(model + i)]
            mj = work[_u(model + j)]
            if not _close(
                mi, li, ri, ti, bi,
                mj, work[_u(lefts + j)], work[_u(rights + j)], work[_u(tops + j)], work[_u(bottoms + j)],
                work[_u(CFG_CC + (mi & 7))], work[_u(CFG_CC + (mj & 7))],
            ):  # fmt: skip
                continue
            if mi <= 7 and mj <= 7:
                tags += 1
                work[_u(model + i)] = mi | (tags << 3)
                work[_u(model + j)] = mj | (tags << 3)
            elif mi > 7 and mj <= 7:
                work[_u(model + j)] = mj | (mi & 0xFFF8)
            elif mj > 7 and mi <= 7:
                work[_u(model + i)] = mi | (mj & 0xFFF8)
    # Pass 2: clumps with a close pair across them become one clump.
    for ci in range(n_cand):
        i = work[_u(CANDIDATES + ci)]
        if work[_u(model + i)] <= 7:
            continue
        tag = work[_u(model + i)] & 0xFFF8
        li = work[_u(lefts + i)]
        ri = work[_u(rights + i)]
        ti = work[_u(tops + i)]
        bi = work[_u(bottoms + i)]
        if _mark_near(work, CAND_BOXES, BLOB_COLUMN, NEAR, ci + 1, n_cand, li - d, ri + d, ti - d, bi + d) == 0:
            continue
        for cj in range(ci + 1, n_cand):
            if work[_u(NEAR + cj)] == 0:
                continue
            j = work[_u(CANDIDATES + cj)]
            mi = work[_u(model + i)]
            mj = work[_u(model + j)]
            if mj <= 7:
                continue
            other = mj & 0xFFF8
            if tag != other and _close(
                mi, li, ri, ti, bi,
                mj, work[_u(lefts + j)], work[_u(rights + j)], work[_u(tops + j)], work[_u(bottoms + j)],
                work[_u(CFG_CC + (mi & 7))], work[_u(CFG_CC + (mj & 7))],
            ):  # fmt: skip
                for ck in range(n_cand):
                    k = work[_u(CANDIDATES + ck)]
                    if work[_u(model + k)] & 0xFFF8 == other:
                        work[_u(model + k)] = (work[_u(model + k)] & 7) | tag
    # Pass 3: each clump becomes at most one colour-code block, while the
    # blob buffer has room for it after the normal blobs.
    n_codes = 0
    members = CLUMP_MEMBERS
    kept = CLUMP_KEPT
    area = CLUMP_AREA
    dist = CLUMP_DIST
    for t in range(1, tags + 1):
        if not 10 * count + 12 * n_codes < CC_BUFFER_END:
            break
        j = 0
        for ck in range(n_cand):
            if j >= MAX_CLUMP:
                break
            k = work[_u(CANDIDATES + ck)]
            if work[_u(model + k)] & 0xFFF8 == t << 3:
                work[_u(members + j)] = k
                j += 1
        # cleanup: the area with the most peers within [a/5, 5a] wins; keep the
        # members whose own range holds it. No peers at all: nothing is kept.
        for k in range(j):
            m = work[_u(members + k)]
            work[_u(area + k)] = (work[_u(rights + m)] - work[_u(lefts + m)]) * (
                work[_u(bottoms + m)] - work[_u(tops + m)]
            )
        most = 0
        chosen = -1
        for k in range(j):
            ak = work[_u(area + k)]
            lower = ak * 100 // 500
            upper = ak + ak * 400 // 100
            peers = 0
            for other in range(j):
                if other != k and lower <= work[_u(area + other)] and work[_u(area + other)] <= upper:
                    peers += 1
            if peers > most:
                most = peers
                chosen = ak
        if chosen < 0:
            continue
        n_kept = 0
        for k in range(j):
            ak = work[_u(area + k)]
            if ak * 100 // 500 <= chosen and chosen <= ak + ak * 400 // 100:
                work[_u(kept + n_kept)] = work[_u(members + k)]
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
            m = work[_u(kept + k)]
            if work[_u(lefts + work[_u(kept + il)])] > work[_u(lefts + m)]:
                il = k
            if work[_u(tops + work[_u(kept + it)])] > work[_u(tops + m)]:
                it = k
            if work[_u(rights + work[_u(kept + ir)])] < work[_u(rights + m)]:
                ir = k
            if work[_u(bottoms + work[_u(kept + ib)])] < work[_u(bottoms + m)]:
                ib = k
            width_sum += work[_u(rights + m)] - work[_u(lefts + m)]
            height_sum += work[_u(bottoms + m)] - work[_u(tops + m)]
        avg_width = max(width_sum // j, 1)  # members are >= 2 wide and tall, so never 0
        avg_height = max(height_sum // j, 1)
        left = work[_u(lefts + work[_u(kept + il)])]
        right = work[_u(rights + work[_u(kept + ir)])]
        top = work[_u(tops + work[_u(kept + it)])]
        bottom = work[_u(bottoms + work[_u(kept + ib)])]
        # Sort (stable bubble sort) by centre distance from the leftmost
        # member along x if the code is wider than tall (in member widths),
        # else from the topmost along y.
        if (right - left) * 100 // avg_width > (bottom - top) * 100 // avg_height:
            lo, hi, first = lefts, rights, work[_u(kept + il)]
        else:
            lo, hi, first = tops, bottoms, work[_u(kept + it)]
        origin = (work[_u(hi + first)] + work[_u(lo + first)]) // 2
        for k in range(j):
            m = work[_u(kept + k)]
            work[_u(dist + k)] = abs(origin - (work[_u(hi + m)] + work[_u(lo + m)]) // 2)
        swapped = True
        while swapped:
            swapped = False
            for k in range(1, j):
                if work[_u(dist + k - 1)] > work[_u(dist + k)]:
                    d = work[_u(dist + k - 1)]
                    work[_u(dist + k - 1)] = work[_u(dist + k)]
                    work[_u(dist + k)] = d
                    m = work[_u(kept + k - 1)]
                    work[_u(kept + k - 1)] = work[_u(kept + k)]
                    work[_u(kept + k)] = m
                    swapped = True
        # cleanup2: of neighbours with the same signature keep the first.
        n_kept = 0
        k = 0
        while k < j:
            work[_u(kept + n_kept)] = work[_u(kept + k)]
            n_kept += 1
            sig = work[_u(model + work[_u(kept + k)])] & 7
            k += 1
            while k < j and work[_u(model + work[_u(kept + k)])] & 7 == sig:
                k += 1
        j = n_kept
        if j < 2:
            continue
        if j > MAX_CODE_DIGITS:
            j = MAX_CODE_DIGITS
        forward = 0
        backward = 0
        for k in range(j):
            forward = (forward << 3) | (work[_u(model + work[_u(kept + k)])] & 7)
            backward = (backward << 3) | (work[_u(model + work[_u(kept + j - 1 - k)])] & 7)
        for k in range(j):
            work[_u(model + work[_u(kept + k)])] = 0
        a = work[_u(kept)]
        z = work[_u(kept + j - 1)]
        acx = (work[_u(rights + a)] + work[_u(lefts + a)]) // 2
        acy = (work[_u(bottoms + a)] + work[_u(tops + a)]) // 2
        zcx = (work[_u(rights + z)] + work[_u(lefts + z)]) // 2
        zcy = (work[_u(bottoms + z)] + work[_u(tops + z)]) // 2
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
    mixed = work[_u(CFG_MODE)] == MIXED
    for k in range(count):
        m = work[_u(model + k)]
        if mixed:
            if m > 7:
                work[_u(model + k)] = 0
        elif m > 7 or work[_u(CFG_CC + m)]:
            work[_u(model + k)] = 0
    return n_codes


# --------------------------------------------------------------------------- the frame


@njit(cache=True, nogil=True)
def _finish(work, out):
    # Blobify after the sort: the block rules, colour codes, compress
    # (when something was dropped or colour codes ran: keep order).
    n, invalid = block_rules(work, BLOB_COLUMN, POOL)
    cc_mode = work[_u(CFG_MODE)]
    n_codes = 0
    if cc_mode != 0:
        n_codes = _colour_codes(work, n, out)
    model = BLOBS + B_MODEL * BLOB_COLUMN
    lefts = BLOBS + B_LEFT * BLOB_COLUMN
    rights = BLOBS + B_RIGHT * BLOB_COLUMN
    tops = BLOBS + B_TOP * BLOB_COLUMN
    bottoms = BLOBS + B_BOTTOM * BLOB_COLUMN
    kept = 0
    squeeze = invalid != 0 or cc_mode != 0
    for i in range(n):
        m = work[_u(model + i)]
        out[5 * kept] = m
        out[5 * kept + 1] = work[_u(lefts + i)]
        out[5 * kept + 2] = work[_u(rights + i)]
        out[5 * kept + 3] = work[_u(tops + i)]
        out[5 * kept + 4] = work[_u(bottoms + i)]
        kept += (m != 0) | (not squeeze)
    return kept, n_codes


@njit(cache=True, nogil=True)
def blob_stage(segs, n_segs, work, out):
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
    used = assemble(segs, n_segs, work)
    # Each signature's finished list sorted into its own stretch of the
    # scratch after the pool rows (4 words a blob: work_size leaves 4 a segment).
    scratch = POOL + (used << SHIFT)
    for s in range(7):
        order, length = sort_finished(work[_u(FINISHED + s)], work, scratch)
        work[_u(ORDER + s)] = order
        work[_u(LENGTH + s)] = length
        scratch += 4 * length
    return _finish(work, out)


@njit(cache=True, nogil=True)
def assembled_stage(rows, n_rows, work, out):
    """The M4 blob stage from blobs already assembled and sorted (``assembled_blobs``'s rows).

    Parameters
    ----------
    rows, n_rows:
        int64[n, 6] (signature, area, left, right, top, bottom), grouped by
        signature 1..7 in order, each group in the order blobify visits it
        (largest first), and how many.
    work:
        int32[>= work_size(n_rows)] with the parameters at CFG_*.
    out:
        As for :func:`blob_stage`.

    Returns
    -------
    (n_blobs, n_codes)
    """
    scratch = POOL + (n_rows << SHIFT)
    for s in range(7):
        work[_u(LENGTH + s)] = 0
        work[_u(ORDER + s)] = scratch
    for i in range(n_rows):
        p = POOL + (i << SHIFT)
        s = rows[i, 0] - 1
        work[_u(p + AREA)] = rows[i, 1]
        work[_u(p + LEFT)] = rows[i, 2]
        work[_u(p + RIGHT)] = rows[i, 3]
        work[_u(p + TOP)] = rows[i, 4]
        work[_u(p + LB_ROW)] = rows[i, 5]
        if work[_u(LENGTH + s)] == 0:
            work[_u(ORDER + s)] = scratch + i
        work[_u(LENGTH + s)] += 1
        work[_u(scratch + i)] = i
    return _finish(work, out)


# --------------------------------------------------------------------------- the HS pipeline's blobs


@njit(cache=True, nogil=True, inline="always")
def _hs_before(raw, a, b):
    # Whether record a is visited before record b: signature, then area descending, then raster position.
    p = raw[a]
    q = raw[b]
    if p["signature"] != q["signature"]:
        return p["signature"] < q["signature"]
    if p["area"] != q["area"]:
        return p["area"] > q["area"]
    return p["first"] < q["first"]


@njit(cache=True, nogil=True)
def _hs_sort(raw, n, work, order, spare):
    # work[order : order + n] = 0..n-1 sorted by _hs_before: insertion sort of
    # runs of 16, then bottom-up merges through work[spare : spare + n].
    for i in range(n):
        work[_u(order + i)] = i
    width = 16
    for lo in range(0, n, width):
        hi = min(lo + width, n)
        for i in range(lo + 1, hi):
            item = work[_u(order + i)]
            j = i - 1
            while j >= lo and _hs_before(raw, item, work[_u(order + j)]):
                work[_u(order + j + 1)] = work[_u(order + j)]
                j -= 1
            work[_u(order + j + 1)] = item
    src = order
    dst = spare
    while width < n:
        for lo in range(0, n, 2 * width):
            mid = min(lo + width, n)
            hi = min(lo + 2 * width, n)
            i = lo
            j = mid
            for k in range(lo, hi):
                if j >= hi or (i < mid and not _hs_before(raw, work[_u(src + j)], work[_u(src + i)])):
                    work[_u(dst + k)] = work[_u(src + i)]
                    i += 1
                else:
                    work[_u(dst + k)] = work[_u(src + j)]
                    j += 1
        src, dst = dst, src
        width *= 2
    return src


@njit(cache=True, nogil=True)
def hs_block_rules(raw, params):
    """Pixy's block rules (:func:`block_rules`) on the HS pipeline's blob records.

    Parameters
    ----------
    raw:
        ``RAW_BLOB_DTYPE`` records (plain blobs, signatures 1..7, any order).
    params:
        int64[CFG_SIZE]: the CFG_* words; a max blobs or max per signature
        below 0 means no limit.

    Returns
    -------
    (out, status): ``out`` the ``RAW_BLOB_DTYPE`` records the rules keep, by
    signature and largest first within each (the firmware's order). A
    merged blob has the box combine2 grew and the sums (area, pixel sums
    and second moments) of all its parts, and the first raster position of
    any of them. ``status`` is 0, or -1 for a record whose signature is not
    1..7, -2 for one with left > right or top > bottom (``out`` is then empty).

    Each signature's records are visited largest first; of equal areas, the
    one whose first pixel comes first in raster order. ``out`` and the
    scratch (``hs_work_size`` words) are allocated here: in numba that
    costs less than a numpy allocation passed in.
    """
    n_raw = len(raw)
    out = np.empty_like(raw)
    for i in range(n_raw):
        r = raw[i]
        if r["signature"] < 1 or r["signature"] > 7:
            return out[:0], -1
        if r["left"] > r["right"] or r["top"] > r["bottom"]:
            return out[:0], -2
    if n_raw == 0:
        return out, 0
    work = np.empty(hs_work_size(n_raw), np.int64)
    column = n_raw
    pool = BLOBS + BOX_FIELDS * column
    for i in range(CFG_SIZE):
        work[_u(i)] = params[i]
    if work[_u(CFG_MAX_BLOBS)] < 0:
        work[_u(CFG_MAX_BLOBS)] = n_raw
    if work[_u(CFG_MAX_PER_MODEL)] < 0:
        work[_u(CFG_MAX_PER_MODEL)] = n_raw
    for i in range(n_raw):
        p = pool + (i << SHIFT)
        r = raw[i]
        work[_u(p + LEFT)] = r["left"]
        work[_u(p + RIGHT)] = r["right"]
        work[_u(p + TOP)] = r["top"]
        work[_u(p + LB_ROW)] = r["bottom"]
        work[_u(p + AREA)] = r["area"]
    scratch = pool + (n_raw << SHIFT)
    order = _hs_sort(raw, n_raw, work, scratch, scratch + n_raw)
    for s in range(7):
        work[_u(LENGTH + s)] = 0
        work[_u(ORDER + s)] = order
    for i in range(n_raw):
        s = raw[work[_u(order + i)]]["signature"] - 1
        if work[_u(LENGTH + s)] == 0:
            work[_u(ORDER + s)] = order + i
        work[_u(LENGTH + s)] += 1
    n, _ = block_rules(work, column, pool)
    model = BLOBS + B_MODEL * column
    lefts = BLOBS + B_LEFT * column
    rights = BLOBS + B_RIGHT * column
    tops = BLOBS + B_TOP * column
    bottoms = BLOBS + B_BOTTOM * column
    slots = BLOBS + B_NEAR * column  # scratch now: a kept slot's record in out
    sources = BLOBS + B_SOURCE * column
    parents = BLOBS + B_PARENT * column
    kept = 0
    for i in range(n):
        if work[_u(model + i)] == 0:
            continue
        out[kept] = raw[work[_u(sources + i)]]
        o = out[kept]
        o["left"] = work[_u(lefts + i)]
        o["right"] = work[_u(rights + i)]
        o["top"] = work[_u(tops + i)]
        o["bottom"] = work[_u(bottoms + i)]
        work[_u(slots + i)] = kept
        kept += 1
    for j in range(n):
        if work[_u(model + j)] != 0 or work[_u(parents + j)] == NIL:
            continue  # kept, or deleted by combine
        root = work[_u(parents + j)]
        while work[_u(parents + root)] != NIL:
            root = work[_u(parents + root)]
        if work[_u(model + root)] == 0:
            continue  # the blob it joined was deleted by combine
        o = out[work[_u(slots + root)]]
        r = raw[work[_u(sources + j)]]
        o["area"] += r["area"]
        o["sum_x"] += r["sum_x"]
        o["sum_y"] += r["sum_y"]
        o["sum_xx"] += r["sum_xx"]
        o["sum_yy"] += r["sum_yy"]
        o["sum_xy"] += r["sum_xy"]
        o["first"] = min(o["first"], r["first"])
    return out[:kept], 0
