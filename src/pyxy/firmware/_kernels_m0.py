# mypy: disable-error-code="no-untyped-def, assignment"
# (numba kernels take and return arrays, their numpydoc docstrings give the dtypes; scalar
# names are reused across numpy integer widths, which numba types per use)
"""numba kernels of the run-length stage: the M0 core's Qvals, and the M4's segments from them.

Data flow per line pair k (0..199), quad c (0..319)::

    row 2k   (B G B G ...):  B = bayer[2k, 2c], Gb = bayer[2k, 2c+1]
    row 2k+1 (G R G R ...):  Gr = bayer[2k+1, 2c], R = bayer[2k+1, 2c+1]
        LUT cell of quad c: ((R-Gr) >> 3 & 63) << 6 | ((B-Gb) >> 3 & 63)
        pair rule: quads c-1 and c must map to the same non-zero LUT cell;
        then one Qval (col = c << 3 | sig, v = (B-Gb)[c-1] + (B-Gb)[c],
        u = u[c-1] + u[c], y = R[c-1] + R[c] + (B+Gb)[c-1] + (B+Gb)[c]) and
        the next pair starts at c+3: the quads in between are not examined,
        and the next quad's u uses the stale red-row green of quad c+2.
    each Qval --exact check, segment rules (M4 runlengthAnalysis)--> segments

``frame_scan`` does the M0 work on a Bayer frame and, when asked, the M4's
first step on each Qval as it is made (what ``Pipeline.process_bayer``
uses: the Qvals never go through memory again). ``run_segments`` does that
first step on any Qval stream (what ``blobify`` uses). Both use
``_segment_step`` for the segment rules; ``frame_scan`` does the exact check
in a linear form of ``_passes`` (below), and ``tests/test_firmware_scan.py``
checks that the two give the same segments on any frame.

The pair rule and the skipping are those of ``../shared/spec/pixy1-firmware.md``
§3 (the spec's literal emulation is the definition; ``tests/firmware_oracle.py``
runs it as written); the segment rules are §3's "M4 exact check and segments".

Speed (measured on this project's 2-core VM; see benchmarks/bench_firmware.py):

- the frame is read as 16-bit words, one per sample pair (B|G<<8 on blue
  rows, G|R<<8 on red rows; little-endian, as x86 and ARM are), and each
  quad's LUT cell is computed in 16-bit lanes, which LLVM vectorises (5 us a
  frame, against 16 us in 32-bit);
- the table lookups are separate loops over the line (a gather does not
  vectorise, and fused with the arithmetic it stops that from vectorising:
  the stale-quad signatures cost 33 us a frame fused, 16 us split);
- the pair rule is not run as the firmware runs it (a loop whose branches
  follow the colours: ~1 mispredicted branch per examined quad, 126 us a
  frame on the astronaut scene). Every quad's next scan state is worked out
  first, for both kinds of quad (fresh, or stale after an emitted pair),
  with no branches, and the line is then walked as ``state = trans[state]``,
  one load per step with no branch that depends on the image (23 us; four
  lines' walks interleaved, so that four independent loads are in flight,
  8 us). The
  price is a fixed ~60 us a frame for the per-quad work, so a sparse frame
  (the synthetic scene: 8 k non-zero quads) went from 47 to 70 us while
  the photograph (33 k) went from 144 to 99 us;
- a Qval's sums and exact check are a branch-free loop over the emitted
  Qvals (the check with one multiplication per bound, not two), and the
  segment rules, a chain of dependent steps, run only over the Qvals that
  pass (1.7 k of 7.5 k on the photograph);
- indices are unsigned where numba would otherwise add a negative-index
  check to every access.

Output buffers are sized for the worst case by the caller (:data:`MAX_QVALS`,
:data:`MAX_SEGMENTS`), so the kernels never check bounds.
"""

from __future__ import annotations

import numpy as np
from numba import njit

WIDTH = 320  # quads per line (CAM_RES2_WIDTH)
HEIGHT = 200  # line pairs per frame (CAM_RES2_HEIGHT)
#: At most 107 Qvals per line (one per 3 quads), a marker per line, the end marker.
MAX_QVALS = HEIGHT * (WIDTH // 3 + 2) + HEIGHT + 1
#: Each Qval ends at most one run and starts at most one single segment, each
#: line marker ends at most one run; two spare rows for the branch-free writes.
MAX_SEGMENTS = 2 * MAX_QVALS + 2
FRAME_END = 0xFFFF
OVERRUN = 0xFFFE


# --------------------------------------------------------------------------- the M4's exact check and segment rules


@njit(cache=True, nogil=True)
def exact_check_table(boxes):
    """Coefficients that test ``lo < trunc(a / y) < hi`` for y > 0 with multiplications only.

    ``lo < trunc(a / y)`` holds exactly when ``a > lo*y + (y - 1)`` for lo >= 0,
    and when ``a > lo*y`` for lo < 0; ``trunc(a / y) < hi`` exactly when
    ``a < hi*y`` for hi > 0, and when ``a < hi*y - (y - 1)`` for hi <= 0.
    ``boxes`` is int64[7, 4] (uMin, uMax, vMin, vMax per signature). Returns
    int64[8, 8]: per signature (uMin, u_lo_adj, uMax, u_hi_adj, vMin,
    v_lo_adj, vMax, v_hi_adj), the adjustments 0 or 1; row 7 (all zero) is
    one that nothing passes.
    """
    table = np.zeros((8, 8), np.int64)
    for s in range(7):
        for axis in range(2):
            lo = boxes[s, 2 * axis]
            hi = boxes[s, 2 * axis + 1]
            table[s, 4 * axis] = lo
            table[s, 4 * axis + 1] = 1 if lo >= 0 else 0
            table[s, 4 * axis + 2] = hi
            table[s, 4 * axis + 3] = 1 if hi <= 0 else 0
    return table


@njit(cache=True, nogil=True)
def _passes(m_u, m_v, m_y, miny, lo_u, au, hi_u, bu, lo_v, av, hi_v, bv):
    # The exact check of one Qval against its signature's runtime box (one
    # row of exact_check_table): u = (m_u << 15) / y and v likewise, C
    # division, strictly inside; y (0 made 1) at least m_miny. 0 or 1.
    y = m_y + (m_y == 0)
    y1 = y - 1
    u = m_u << 15
    v = m_v << 15
    return np.int64(
        (y >= miny)
        & (u > lo_u * y + au * y1)
        & (u < hi_u * y - bu * y1)
        & (v > lo_v * y + av * y1)
        & (v < hi_v * y - bv * y1)
    )


@njit(cache=True, nogil=True)
def _segment_step(passes, marker, c, sig, prev_col, prev_sig, run_sig, run_first, run_last):
    # runlengthAnalysis for one Qval (passes 0/1) or line marker (marker 1), branch-free:
    # flags are 0/1 integers and choices are mask selects, x ^ ((x ^ y) & -flag).
    # Returns (close_run, single, prev_col, prev_sig, run_sig, run_first, run_last):
    # close_run says the open run (the state *before* the call) is a segment now,
    # [run_first - 1, run_last]; single that this Qval is one, [c - 1, c + 1].
    merge = passes & np.int64(((c - prev_col) & 0xFFFFFFFF) <= 5) & np.int64(prev_sig == sig)
    has_run = np.int64(run_sig != 0)
    # A failing Qval, a line marker and a passing Qval that does not merge end the run.
    close_run = has_run & (merge ^ 1)
    single = passes & (merge ^ 1)  # merges with nothing: a segment at once
    opening = merge & (has_run ^ 1)  # the previous Qval starts a run
    run_first ^= (run_first ^ prev_col) & -opening
    run_last ^= (run_last ^ c) & -merge
    run_sig &= ~(-close_run)
    run_sig ^= (run_sig ^ sig) & -opening
    # A passing Qval becomes "previous"; a marker resets it; a failing Qval leaves it.
    prev_sig &= ~(-marker)
    prev_col ^= (prev_col ^ 0xFFFF) & -marker
    prev_sig ^= (prev_sig ^ sig) & -passes
    prev_col ^= (prev_col ^ c) & -passes
    return close_run, single, prev_col, prev_sig, run_sig, run_first, run_last


@njit(cache=True, nogil=True)
def run_segments(q, table, miny, segs):
    """runlengthAnalysis: the segments a validated Qval stream hands to the assemblers.

    Parameters
    ----------
    q:
        int16[n, 4] (col, v, u, y as stored; col and y are read as uint16),
        starting with a line marker and ending with a 0xffff/0xfffe marker.
    table:
        int64[8, 8] from :func:`exact_check_table`.
    miny:
        m_miny, the brightness floor of the exact check.
    segs:
        int64[>= 2 * Qvals + lines + 2, 4] output rows (signature, row,
        start, end), in the order the firmware calls handleSegment; both ends
        inclusive.

    Returns
    -------
    (count, end)
        Segments written, and the end marker met (0xffff, or 0xfffe for an overrun).
    """
    n = np.int64(0)
    row = np.int64(-1)
    prev_col = np.int64(0xFFFF)
    prev_sig = np.int64(0)
    run_sig = np.int64(0)  # the open run: signature (0 = none), first and last Qval column
    run_first = np.int64(0)
    run_last = np.int64(0)
    for i in range(q.shape[0]):
        col = np.int64(q[i, 0]) & 0xFFFF
        if col >= OVERRUN:
            # A run still open here is dropped: the firmware leaves its loop first.
            return n, col
        marker = np.int64(col == 0)
        c = col >> 3
        sig = col & 7
        t = (sig - 1) & 7  # a marker (sig 0) reads row 7, which nothing passes
        passes = _passes(
            np.int64(q[i, 2]), np.int64(q[i, 1]), np.int64(q[i, 3]) & 0xFFFF, miny,
            table[t, 0], table[t, 1], table[t, 2], table[t, 3],
            table[t, 4], table[t, 5], table[t, 6], table[t, 7],
        )  # fmt: skip
        # Both candidate segments are written; the count moves on only past the ones that exist.
        segs[n, 0] = run_sig
        segs[n, 1] = row
        segs[n, 2] = run_first - 1
        segs[n, 3] = run_last
        close_run, single, prev_col, prev_sig, run_sig, run_first, run_last = _segment_step(
            passes, marker, c, sig, prev_col, prev_sig, run_sig, run_first, run_last
        )
        n += close_run
        segs[n, 0] = sig
        segs[n, 1] = row
        segs[n, 2] = c - 1
        segs[n, 3] = c + 1
        n += single
        row += marker
    return n, FRAME_END  # a stream without an end marker (the Python layer refuses those)


# --------------------------------------------------------------------------- the M0 core


STRIDE = 512  # a scan state is quad | stale << 9 (quads < 512)
_EMIT = 0x8000  # flag of a transition that emits a Qval


@njit(cache=True, nogil=True)
def frame_scan(words, lut, out, table, miny, segs, with_segments):
    """The M0 core on one frame, and with ``with_segments`` the M4's segments as well.

    Parameters
    ----------
    words:
        The C-contiguous uint8[400, 640] Bayer frame viewed as uint16[400, 320]
        (little-endian: the low byte is the even column).
    lut:
        uint8[4096], the colour table.
    out:
        int16[MAX_QVALS, 4] output: col, v, u, y per entry; line markers are
        (0, 0, 0, 0), the last entry is the end marker (col 0xffff, stored as -1).
        Written only without ``with_segments`` (the segments are all
        ``Pipeline.process_bayer`` needs); the count is returned either way.
    table, miny, segs:
        As for :func:`run_segments` (``segs`` int64[MAX_SEGMENTS, 4]); used
        only when ``with_segments`` is true.

    Returns
    -------
    (entries, segments)
        Entries of the Qval stream (markers included) and segments written to ``segs``.

    How a line is scanned (see the module docstring for why):

    1. per quad, vectorised: its LUT cell and signature ``sig[p]``, and the
       signature it has when it is the stale quad after an emitted pair
       (u from the previous quad's red-row green), ``sig[STRIDE + p]``;
    2. ``nxt[p]``, the first quad at or after p with a non-zero signature;
    3. per scan state (quad p, fresh or stale), vectorised: the state the
       pair rule goes to next and whether it emits a Qval, in ``trans``;
    4. the walk: ``state = trans[state]`` from the first non-zero quad,
       recording the states that emit (no branch depends on the image);
       lines are taken four at a time and their four walks interleaved;
    5. per emitted Qval: its sums and the exact check; the passing ones
       are kept;
    6. the segment rules over the passing Qvals only. A failing Qval ends
       the open run and changes nothing else, and the next passing Qval is
       at least 8 columns further (Qvals are at least 4 apart), too far to
       merge, so it ends the run anyway, with the same segment in the same
       place. Only the line's last Qval needs it: if that one failed, the
       open run is closed at the end of the line (elsewhere the next line
       marker would close it just the same; on the frame's last line this
       is what makes it a segment, where a run still open is dropped).
    """
    low = np.uint16(0xFF)
    eight = np.uint16(8)
    bits = np.uint16(0x1F8)  # bits 8..3 of a 9-bit two's-complement difference
    three = np.uint16(3)
    v_bits = np.uint16(63)
    one = np.uint64(1)
    cells = np.empty(WIDTH, np.uint16)
    stale_cells = np.zeros(WIDTH, np.uint16)
    # Four lines at a time (their walks are interleaved): per line,
    # fresh signatures then stale ones (0 past the line), transitions (past the
    # line: the end state, which goes to itself) and the states that emit.
    sigs = np.zeros((4, 2 * STRIDE), np.uint16)
    nxt = np.full(WIDTH + 8, WIDTH, np.uint16)
    transitions = np.full((4, 2 * STRIDE), WIDTH, np.uint16)
    emits = np.empty((4, WIDTH), np.uint16)
    n_emits = np.zeros(4, np.int64)
    starts = np.zeros(4, np.int64)
    pass_col = np.empty(WIDTH, np.int64)
    pass_sig = np.empty(WIDTH, np.int64)
    # The exact check's bounds as linear functions of y: lo*y + adj*(y-1) = (lo+adj)*y - adj
    # and hi*y - adj*(y-1) = (hi-adj)*y + adj, per signature and axis (one multiplication each).
    lin = np.zeros(8 * 8, np.int64)
    for t in range(7):
        for axis in range(2):
            lo, lo_adj = table[t, 4 * axis], table[t, 4 * axis + 1]
            hi, hi_adj = table[t, 4 * axis + 2], table[t, 4 * axis + 3]
            lin[8 * t + 4 * axis] = lo + lo_adj
            lin[8 * t + 4 * axis + 1] = -lo_adj
            lin[8 * t + 4 * axis + 2] = hi - hi_adj
            lin[8 * t + 4 * axis + 3] = hi_adj
    n = 0
    ns = 0
    prev_col = np.int64(0xFFFF)
    prev_sig = np.int64(0)
    run_sig = np.int64(0)
    run_first = np.int64(0)
    run_last = np.int64(0)
    for k2 in range(0, HEIGHT, 4):
        for r in range(4):
            k = k2 + r
            sig = sigs[r]
            trans = transitions[r]
            blue = words[2 * k]  # B | Gb << 8
            red = words[2 * k + 1]  # Gr | R << 8
            # 1. Cells and signatures, fresh and stale.
            for c in range(WIDTH):
                v9 = np.uint16((blue[c] & low) - (blue[c] >> eight))  # B - Gb, wrapped
                u9 = np.uint16((red[c] >> eight) - (red[c] & low))  # R - Gr, wrapped
                cells[c] = np.uint16(np.uint16((u9 & bits) << three) | np.uint16((v9 & bits) >> three))
            for c in range(1, WIDTH):
                u9 = np.uint16((red[c] >> eight) - (red[c - 1] & low))  # R - the previous quad's Gr
                stale_cells[c] = np.uint16(np.uint16((u9 & bits) << three) | np.uint16(cells[c] & v_bits))
            for c in range(WIDTH):
                sig[c] = lut[cells[c]]
            for c in range(WIDTH):
                sig[STRIDE + c] = lut[stale_cells[c]]
            # 2. The next non-zero quad.
            q = np.uint16(WIDTH)
            for i in range(WIDTH):
                p = np.uint64(WIDTH - 1 - i)
                q = np.uint16(p) if sig[p] != 0 else q
                nxt[p] = q
            # 3. Transitions. Fresh quad p (non-zero: the walk lands only on those): a pair
            # with quad p+1 emits and goes to stale p+4, else the scan moves on to p+2.
            # Stale quad p: signature 0 moves on to p+1, else as a fresh one.
            for p in range(WIDTH):
                s = sig[p]
                s_next = sig[p + 1]
                s_stale = sig[STRIDE + p]
                skip1 = nxt[p + 1]
                skip2 = nxt[p + 2]
                pair_state = np.uint16((p + 4) | STRIDE | _EMIT)
                trans[p] = pair_state if (s != 0) & (s_next == s) else skip2
                stale_on = skip2 if s_stale != 0 else skip1
                trans[STRIDE + p] = pair_state if (s_stale != 0) & (s_next == s_stale) else stale_on
            starts[r] = nxt[0]
        # 4. The walks of the four lines, interleaved: four independent chains of
        # loads keep the core busy where one would wait on each load in turn.
        state0 = np.uint64(starts[0])
        state1 = np.uint64(starts[1])
        state2 = np.uint64(starts[2])
        state3 = np.uint64(starts[3])
        trans0 = transitions[0]
        trans1 = transitions[1]
        trans2 = transitions[2]
        trans3 = transitions[3]
        emit0 = emits[0]
        emit1 = emits[1]
        emit2 = emits[2]
        emit3 = emits[3]
        n0 = 0
        n1 = 0
        n2 = 0
        n3 = 0
        line_end = np.uint64(STRIDE - 1)
        mask = np.uint64(2 * STRIDE - 1)
        fifteen = np.uint64(15)
        while (
            ((state0 & line_end) < WIDTH)
            | ((state1 & line_end) < WIDTH)
            | ((state2 & line_end) < WIDTH)
            | ((state3 & line_end) < WIDTH)
        ):
            e0 = np.uint64(trans0[state0])
            e1 = np.uint64(trans1[state1])
            e2 = np.uint64(trans2[state2])
            e3 = np.uint64(trans3[state3])
            emit0[n0] = np.uint16(state0)
            emit1[n1] = np.uint16(state1)
            emit2[n2] = np.uint16(state2)
            emit3[n3] = np.uint16(state3)
            n0 += np.int64(e0 >> fifteen)
            n1 += np.int64(e1 >> fifteen)
            n2 += np.int64(e2 >> fifteen)
            n3 += np.int64(e3 >> fifteen)
            state0 = e0 & mask
            state1 = e1 & mask
            state2 = e2 & mask
            state3 = e3 & mask
        n_emits[0] = n0
        n_emits[1] = n1
        n_emits[2] = n2
        n_emits[3] = n3
        for r in range(4):
            k = k2 + r
            sig = sigs[r]
            emitted = emits[r]
            n_emit = n_emits[r]
            blue = words[2 * k]
            red = words[2 * k + 1]
            out[n, 0] = 0
            out[n, 1] = 0
            out[n, 2] = 0
            out[n, 3] = 0
            n += 1
            if with_segments and run_sig != 0:  # the line marker ends the open run of line k-1
                segs[ns, 0] = run_sig
                segs[ns, 1] = k - 1
                segs[ns, 2] = run_first - 1
                segs[ns, 3] = run_last
                ns += 1
                run_sig = np.int64(0)
            prev_col = np.int64(0xFFFF)
            prev_sig = np.int64(0)
            if not with_segments:
                for i in range(n_emit):
                    st = np.uint64(emitted[i])
                    c = (st & np.uint64(STRIDE - 1)) + one  # the pair's second quad
                    stale = st >> np.uint64(9)
                    b0 = np.int32(blue[c - one] & low)
                    g0 = np.int32(blue[c - one] >> eight)
                    b1 = np.int32(blue[c] & low)
                    g1 = np.int32(blue[c] >> eight)
                    r0 = np.int32(red[c - one] >> eight)
                    r1 = np.int32(red[c] >> eight)
                    out[n, 0] = (np.int32(c) << 3) | np.int32(sig[st])
                    out[n, 1] = b0 - g0 + b1 - g1
                    out[n, 2] = r0 - np.int32(red[c - one - stale] & low) + r1 - np.int32(red[c] & low)
                    out[n, 3] = r0 + r1 + b0 + g0 + b1 + g1
                    n += 1
                continue
            n += n_emit
            # 5. Sums and the exact check of each emitted Qval.
            n_pass = 0
            failed = np.int64(0)
            for i in range(n_emit):
                st = np.uint64(emitted[i])
                c = (st & np.uint64(STRIDE - 1)) + one
                stale = st >> np.uint64(9)
                s1 = np.int64(sig[st])
                blue0 = np.int64(blue[c - one])
                blue1 = np.int64(blue[c])
                red0 = np.int64(red[c - one])
                red1 = np.int64(red[c])
                b0 = blue0 & 255
                g0 = blue0 >> 8
                b1 = blue1 & 255
                g1 = blue1 >> 8
                r0 = red0 >> 8
                r1 = red1 >> 8
                m_v = b0 - g0 + b1 - g1
                m_u = r0 - (np.int64(red[c - one - stale]) & 255) + r1 - (red1 & 255)
                m_y = r0 + r1 + b0 + g0 + b1 + g1
                # _passes, with the bounds from ``lin``.
                y = m_y + (m_y == 0)
                u = m_u << 15
                v = m_v << 15
                t = np.uint64(s1 - 1) * np.uint64(8)
                passes = np.int64(
                    (y >= miny)
                    & (u > lin[t] * y + lin[t + one])
                    & (u < lin[t + np.uint64(2)] * y + lin[t + np.uint64(3)])
                    & (v > lin[t + np.uint64(4)] * y + lin[t + np.uint64(5)])
                    & (v < lin[t + np.uint64(6)] * y + lin[t + np.uint64(7)])
                )
                pass_col[n_pass] = np.int64(c)
                pass_sig[n_pass] = s1
                n_pass += passes
                failed = passes ^ 1
            # 6. The segment rules, over the passing Qvals.
            for j in range(n_pass):
                c = pass_col[j]
                s1 = pass_sig[j]
                segs[ns, 0] = run_sig
                segs[ns, 1] = k
                segs[ns, 2] = run_first - 1
                segs[ns, 3] = run_last
                close_run, single, prev_col, prev_sig, run_sig, run_first, run_last = _segment_step(
                    np.int64(1), np.int64(0), c, s1, prev_col, prev_sig, run_sig, run_first, run_last
                )
                ns += close_run
                segs[ns, 0] = s1
                segs[ns, 1] = k
                segs[ns, 2] = c - 1
                segs[ns, 3] = c + 1
                ns += single
            close = np.int64(run_sig != 0) & failed  # the line's last Qval failed (see 6.)
            segs[ns, 0] = run_sig
            segs[ns, 1] = k
            segs[ns, 2] = run_first - 1
            segs[ns, 3] = run_last
            ns += close
            run_sig &= ~(-close)
    out[n, 0] = -1
    out[n, 1] = 0
    out[n, 2] = 0
    out[n, 3] = 0
    # A run still open at the end of the frame is dropped.
    return n + 1, ns
