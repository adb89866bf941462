"""A plain-Python oracle of pyxy's firmware-exact mode (``pyxy.firmware``).

Obviously right rather than fast: each stage is written the way the spec
(``../shared/spec/pixy1-firmware.md``) tells it, with plain loops, Python
objects and real linked lists, and shares no code with the numba kernels.
Use it on hand-built Qval streams and on small or sparse frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

INVALID_ROW = 0x1FF


def cdiv(a: int, b: int) -> int:
    """C integer division (truncates towards zero)."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b > 0) else -q


def f32(x: float) -> np.float32:
    return np.float32(x)


# --------------------------------------------------------------------------- §1 runtime box and LUT


def runtime_box(sig, rng: float, gain: float) -> tuple[int, int, int, int]:
    scale = f32(rng)
    if sig.type == 1:
        scale = f32(scale * f32(gain))

    def one(mean: int, bound: int) -> int:
        value = f32(f32(mean) + f32(f32(bound - mean) * scale))
        return int(max(-(2.0**31), min(2.0**31 - 1, math.trunc(float(value)))))

    return (
        one(sig.u_mean, sig.u_min),
        one(sig.u_mean, sig.u_max),
        one(sig.v_mean, sig.v_min),
        one(sig.v_mean, sig.v_max),
    )


def miny_of(min_brightness: float) -> int:
    level = int(f32(765) * f32(min_brightness))
    return level or 1


def lut(signatures, params) -> np.ndarray:
    """generateLUT, the triple loop as written in the spec."""
    boxes = [runtime_box(s, params.signature_ranges[i], params.color_code_multiplier) for i, s in enumerate(signatures)]
    miny = miny_of(params.min_brightness)
    table = [0] * 4096
    for r in range(0, 256, 4):
        for g in range(0, 256, 4):
            for b in range(0, 256, 4):
                y = r + g + b
                if y < miny:
                    continue
                u = cdiv((r - g) << 15, y)
                v = cdiv((b - g) << 15, y)
                for s in range(7):
                    sig = signatures[s]
                    if sig.u_min == 0 and sig.u_max == 0:
                        continue
                    lo_u, hi_u, lo_v, hi_v = boxes[s]
                    if lo_u < u < hi_u and lo_v < v < hi_v:
                        cell = ((((r - g) >> 3) & 63) << 6) + (((b - g) >> 3) & 63)
                        if table[cell] == 0 or table[cell] > s + 1:
                            table[cell] = s + 1
    return np.array(table, np.uint8)


# --------------------------------------------------------------------------- §3 the M0 stage


def qvals(bayer: np.ndarray, table: np.ndarray) -> list[tuple[int, int, int, int]]:
    """The spec's literal emulation; entries are (col, v, u, y) with col unsigned."""
    out: list[tuple[int, int, int, int]] = []
    for k in range(200):
        out.append((0, 0, 0, 0))
        top = [int(x) for x in bayer[2 * k]]
        bottom = [int(x) for x in bayer[2 * k + 1]]
        B = top[0::2]
        Gb = top[1::2]
        Gr = [*bottom[0::2], 0, 0, 0]
        R = bottom[1::2]
        v6 = [((B[i] - Gb[i]) >> 3) & 63 for i in range(320)]
        vsum = [(B[i] - Gb[i]) + (B[i - 1] - Gb[i - 1] if i else 0) for i in range(320)]
        bgsum = [(B[i] + Gb[i]) + (B[i - 1] + Gb[i - 1] if i else 0) for i in range(320)]

        def idx(u: int, c: int, v6: list[int] = v6) -> int:
            return (((u >> 3) & 63) << 6) | v6[c]

        g = Gr[0]
        c = 0
        while c < 320:
            u1 = R[c] - g
            s1 = int(table[idx(u1, c)])
            g = Gr[c + 1]
            if s1 == 0:
                c += 1
                continue
            c += 1
            if c >= 320:
                break
            u2 = R[c] - g
            s2 = int(table[idx(u2, c)])
            g = Gr[c + 1]
            if s2 != s1:
                c += 1
                continue
            out.append(((c << 3) | s1, vsum[c], u1 + u2, R[c - 1] + R[c] + bgsum[c]))
            g = Gr[c + 2]
            c += 3
    out.append((0xFFFF, 0, 0, 0))
    return out


# --------------------------------------------------------------------------- §3 segments, §4 CBlobAssembler


@dataclass
class Span:
    row: int = INVALID_ROW
    start: int = 0
    end: int = 0


@dataclass(eq=False)
class Blob:
    left: int = 0x7FFF
    top: int = 0x7FFF
    right: int = -1
    area: int = 0
    last: Span = field(default_factory=Span)
    nxt: Span = field(default_factory=Span)
    next: Blob | None = None

    def new_row(self) -> None:
        if self.nxt.row != INVALID_ROW:
            self.last = Span(self.nxt.row, self.nxt.start, self.nxt.end)
            self.nxt = Span()

    def add(self, row: int, start: int, end: int) -> None:
        self.left = min(self.left, start)
        self.top = min(self.top, row)
        self.right = max(self.right, end)
        if self.nxt.row == INVALID_ROW:
            self.nxt = Span(row, start, end)
        else:
            self.nxt.end = end
        self.area += end - start + 1

    @property
    def bottom(self) -> int:
        return self.last.row


class Ref:
    """A pointer to a 'next' field: the assembler's head, or a blob's next."""

    def __init__(self, owner) -> None:
        self.owner = owner

    def get(self):
        return self.owner.next if isinstance(self.owner, Blob) else self.owner.active

    def set(self, value) -> None:
        if isinstance(self.owner, Blob):
            self.owner.next = value
        else:
            self.owner.active = value


class Assembler:
    def __init__(self) -> None:
        self.active: Blob | None = None
        self.current: Blob | None = None
        self.previous = Ref(self)
        self.row = -1
        self.finished: Blob | None = None

    def check_rows(self, ref: Ref) -> None:
        while ref.get() is not None:
            blob = ref.get()
            blob.new_row()
            if self.row - blob.last.row > 1:
                ref.set(blob.next)
                if blob.bottom - blob.top > 1:
                    blob.next = self.finished
                    self.finished = blob
            else:
                return

    def add(self, row: int, start: int, end: int) -> None:
        if row != self.row:
            self.row = row
            self.check_rows(Ref(self))
            self.previous = Ref(self)
            self.current = self.active
            if self.current is not None:
                self.check_rows(Ref(self.current))
        while self.current is not None:
            cur = self.current
            if start > cur.last.end:
                self.previous = Ref(cur)
                self.current = cur.next
                if self.current is not None:
                    self.check_rows(Ref(self.current))
                continue
            if end < cur.last.start:
                break
            cur.add(row, start, end)
            while cur.next is not None and end >= cur.next.last.start:
                other = cur.next
                cur.next = other.next
                cur.area += other.area
                cur.left = min(cur.left, other.left)
                cur.top = min(cur.top, other.top)
                cur.right = max(cur.right, other.right)
                cur.last.end = max(cur.last.end, other.last.end)
                self.check_rows(Ref(cur))
            return
        blob = Blob()
        blob.next = self.current
        self.previous.set(blob)
        self.previous = Ref(blob)
        blob.add(row, start, end)

    def end_frame(self) -> None:
        while self.active is not None:
            blob = self.active
            blob.new_row()
            self.active = blob.next
            blob.next = self.finished
            self.finished = blob

    def sorted_finished(self) -> list[Blob]:
        items = []
        b = self.finished
        while b is not None:
            items.append(b)
            b = b.next
        if len(items) < 2:
            return items
        half = len(items) // 2
        old1, old2 = items[:half], items[half:]
        block = 1
        while old2:
            new1: list[Blob] = []
            new2: list[Blob] = []
            while old1 or old2:
                for target in (new1, new2):
                    n1 = n2 = block
                    while True:
                        if n1 and old1:
                            if n2 and old2 and old2[0].area > old1[0].area:
                                target.append(old2.pop(0))
                                n2 -= 1
                            else:
                                target.append(old1.pop(0))
                                n1 -= 1
                        elif n2 and old2:
                            target.append(old2.pop(0))
                            n2 -= 1
                        else:
                            break
            old1, old2 = new1, new2
            block *= 2
        return old1


def segments(stream, boxes, miny):
    """runlengthAnalysis: (sig, row, start, end) segments in the order they are handed on, and the end marker."""
    out = []
    row = -1
    prev_col, prev_sig = 0xFFFF, 0
    run = None  # [sig, first, last]
    for col, v, u, y in stream:
        col &= 0xFFFF
        if col >= 0xFFFE:
            return out, col
        if col == 0:
            prev_col, prev_sig = 0xFFFF, 0
            if run:
                out.append((run[0], row, run[1] - 1, run[2]))
                run = None
            row += 1
            continue
        sig = col & 7
        c = (y & 0xFFFF) or 1
        un = cdiv(u << 15, c)
        vn = cdiv(v << 15, c)
        lo_u, hi_u, lo_v, hi_v = boxes[sig - 1]
        if lo_u < un < hi_u and lo_v < vn < hi_v and c >= miny:
            start = col >> 3
            merge = ((start - prev_col) % 2**32) <= 5 and prev_sig == sig
            if run is None and merge:
                run = [sig, prev_col, start]
            elif run is not None and (run[0] != sig or not merge):
                out.append((run[0], row, run[1] - 1, run[2]))
                run = None
            if run is not None and merge:
                run[2] = start
            elif run is None and not merge:
                out.append((sig, row, start - 1, start + 1))
            prev_col, prev_sig = start, sig
        elif run is not None:
            out.append((run[0], row, run[1] - 1, run[2]))
            run = None
    raise AssertionError("no end marker")


# --------------------------------------------------------------------------- §4 blobify, colour codes


def _meets(lo0, hi0, lo1, hi1) -> bool:
    return (lo0 <= lo1 <= hi0) or (lo0 <= hi1 and (hi1 <= hi0 or lo1 <= lo0))


def distance(a, b) -> int:
    (_, l0, r0, t0, b0), (_, l1, r1, t1, b1) = a, b
    if l0 >= l1 and _meets(t0, b0, t1, b1):
        return l0 - r1
    if l1 >= l0 and _meets(t0, b0, t1, b1):
        return l1 - r0
    if t0 >= t1 and _meets(l0, r0, l1, r1):
        return t0 - b1
    if t1 >= t0 and _meets(l0, r0, l1, r1):
        return t1 - b0
    return 0x7FFF


def blobify(stream, signatures, params):
    """The whole M4 stage; returns (normal [(sig, l, r, t, b)], codes [(model, l, r, t, b, angle)], dropped)."""
    boxes = [runtime_box(s, params.signature_ranges[i], params.color_code_multiplier) for i, s in enumerate(signatures)]
    mode = int(params.color_code_mode)

    def cc_sig(s: int) -> bool:
        return mode == 2 or (1 <= s <= 7 and signatures[s - 1].type == 1)

    segs, end = segments([tuple(int(x) for x in e) for e in stream], boxes, miny_of(params.min_brightness))
    assemblers = [Assembler() for _ in range(7)]
    for sig, row, start, stop in segs:
        assemblers[sig - 1].add(row, start, stop)
    for a in assemblers:
        a.end_frame()
    if end == 0xFFFE:
        return [], [], True

    max_blobs = min(params.max_blocks, 100)
    area_floor = params.min_block_area if params.min_block_area < 2**31 else params.min_block_area - 2**32
    blobs: list[list[int]] = []
    for s in range(7):
        cc = cc_sig(s + 1)
        first = len(blobs)
        for k, blob in enumerate(assemblers[s].sorted_finished()):
            if not (len(blobs) < max_blobs and k < params.max_blocks_per_signature):
                break
            if blob.area < (10 if cc else area_floor):
                continue
            if blob.bottom - blob.top <= 1:
                continue
            blobs.append([s + 1, blob.left, blob.right, blob.top, blob.bottom])
        if not cc:
            while combine2(blobs, first):
                pass
    combine(blobs)
    codes = process_cc(blobs, cc_sig, mode) if mode else []
    return [tuple(b) for b in blobs if b[0] != 0], codes, False


def combine(blobs) -> None:
    """combine: a box enclosed by another is dropped (model set to 0), in blob order."""
    for i in range(len(blobs)):
        if blobs[i][0] == 0:
            continue
        l0, r0, t0, b0 = blobs[i][1:]
        for j in range(i + 1, len(blobs)):
            if blobs[j][0] == 0:
                continue
            lj, r, t, b = blobs[j][1:]
            if l0 <= lj and r0 >= r and t0 <= t and b0 >= b:
                blobs[j][0] = 0
            elif lj <= l0 and r >= r0 and t <= t0 and b >= b0:
                blobs[i][0] = 0


def combine2(blobs, first) -> int:
    dropped = 0
    for i in range(first, len(blobs)):
        if blobs[i][0] == 0:
            continue
        l0, r0, t0, b0 = blobs[i][1:]
        for j in range(i + 1, len(blobs)):
            if blobs[j][0] == 0:
                continue
            lj, r, t, b = blobs[j][1:]
            vert = t0 <= t <= b0 or t0 <= b <= b0
            horiz = l0 <= lj <= r0 or l0 <= r <= r0
            if lj <= l0 and l0 - r <= 7 and vert:
                blobs[i][1] = lj
            elif r >= r0 and lj - r0 <= 7 and vert:
                blobs[i][2] = r
            elif t <= t0 and t0 - b <= 7 and horiz:
                blobs[i][3] = t
            elif b >= b0 and t - b0 <= 7 and horiz:
                blobs[i][4] = b
            else:
                continue
            blobs[j][0] = 0
            dropped += 1
    return dropped


def process_cc(blobs, cc_sig, mode):
    n = len(blobs)

    def close(i, j) -> bool:
        mi, mj = blobs[i][0], blobs[j][0]
        if mi == 0 or mj == 0 or mi == mj:
            return False
        if not cc_sig(mi & 7) or not cc_sig(mj & 7):
            return False
        return distance(blobs[i], blobs[j]) <= 8

    count = 0
    for i in range(n):
        for j in range(i + 1, n):
            if close(i, j):
                if blobs[i][0] <= 7 and blobs[j][0] <= 7:
                    count += 1
                    blobs[i][0] |= count << 3
                    blobs[j][0] |= count << 3
                elif blobs[i][0] > 7 and blobs[j][0] <= 7:
                    blobs[j][0] |= blobs[i][0] & ~7
                elif blobs[j][0] > 7 and blobs[i][0] <= 7:
                    blobs[i][0] |= blobs[j][0] & ~7
    for i in range(n):
        if blobs[i][0] <= 7:
            continue
        tag = blobs[i][0] & ~7
        for j in range(i + 1, n):
            if blobs[j][0] <= 7:
                continue
            other = blobs[j][0] & ~7
            if tag != other and close(i, j):
                for b in blobs:
                    if b[0] & ~7 == other:
                        b[0] = (b[0] & 7) | tag

    def area(b) -> int:
        return (b[2] - b[1]) * (b[4] - b[3])

    codes = []
    for t in range(1, count + 1):
        if not 10 * n + 12 * len(codes) < 988:
            break
        members = [b for b in blobs if b[0] & ~7 == t << 3][:10]
        best, chosen = 0, None
        for a in members:
            lo, hi = area(a) * 100 // 500, area(a) * 5
            peers = sum(1 for b in members if b is not a and lo <= area(b) <= hi)
            if peers > best:
                best, chosen = peers, area(a)
        if chosen is None:
            continue
        members = [a for a in members if area(a) * 100 // 500 <= chosen <= area(a) * 5]
        if len(members) < 2:
            continue
        leftmost = min(members, key=lambda b: b[1])  # min() keeps the first of equals
        topmost = min(members, key=lambda b: b[3])
        box = (
            leftmost[1],
            max(members, key=lambda b: b[2])[2],
            topmost[3],
            max(members, key=lambda b: b[4])[4],
        )
        avg_w = sum(b[2] - b[1] for b in members) // len(members)
        avg_h = sum(b[4] - b[3] for b in members) // len(members)
        if (box[1] - box[0]) * 100 // avg_w > (box[3] - box[2]) * 100 // avg_h:
            origin = (leftmost[2] + leftmost[1]) // 2
            members.sort(key=lambda b: abs(origin - (b[2] + b[1]) // 2))  # stable, as bubble sort
        else:
            origin = (topmost[4] + topmost[3]) // 2
            members.sort(key=lambda b: abs(origin - (b[4] + b[3]) // 2))
        deduped = []
        for b in members:
            if not deduped or deduped[-1][0] & 7 != b[0] & 7:
                deduped.append(b)
        if len(deduped) < 2:
            continue
        deduped = deduped[:5]
        digits = [b[0] & 7 for b in deduped]
        forward = int("".join(map(str, digits)), 8)
        backward = int("".join(map(str, digits[::-1])), 8)
        geometry = [tuple(b[1:]) for b in deduped]
        for b in deduped:
            b[0] = 0
        if forward < backward:
            model, angle = forward, angle_of(geometry[0], geometry[-1])
        else:
            model, angle = backward, angle_of(geometry[-1], geometry[0])
        codes.append((model, *box, angle))
    for b in blobs:
        if mode == 3:
            if b[0] > 7:
                b[0] = 0
        elif b[0] > 7 or cc_sig(b[0]):
            b[0] = 0
    return codes


def angle_of(a, b) -> int:
    acx, acy = (a[1] + a[0]) // 2, (a[3] + a[2]) // 2
    bcx, bcy = (b[1] + b[0]) // 2, (b[3] + b[2]) // 2
    radians = np.arctan2(np.float32(acy - bcy), np.float32(bcx - acx))
    degrees = np.float32(np.float32(radians * np.float32(180)) / np.float32(3.1415))
    return math.trunc(float(degrees))


# --------------------------------------------------------------------------- §2 teaching


def region_samples(raw: np.ndarray, x: int, y: int, w: int, h: int):
    """IterPixel over a box: (u, v) of the bright samples, and (r, g, b) of all of them."""
    flat = [int(p) for p in raw.ravel()] + [0] * 640
    width = 320
    uv, rgb = [], []
    base = (y | 1) * width + (x | 1)
    my = 0
    while my < h:
        mx = 0
        while mx < w:
            i = base + my * width + mx
            r, g1, g2, b = flat[i], flat[i - 1], flat[i - width], flat[i - width - 1]
            rgb.append((r, (g1 + g2) // 2, b))
            c1, c2 = r + g1 + b, r + g2 + b
            if c1 >= 38 and c2 >= 38:
                uv.append((cdiv((r - g1) << 15, c1), cdiv((b - g2) << 15, c2)))
            mx += 2
        my += 2
    return uv, rgb


def iterate(uv):
    """ColorLUT::iterate: 31 passes of the four-bound binary search."""
    n = len(uv)
    lo_u = hi_u = lo_v = hi_v = 0
    mean_u = mean_v = 0
    scale = 1 << 30
    tol = np.float32(0.8)
    while scale:
        shares = [
            np.float32(sum(1 for u, _ in uv if u > lo_u)) / np.float32(n),
            np.float32(sum(1 for u, _ in uv if u < hi_u)) / np.float32(n),
            np.float32(sum(1 for _, v in uv if v > lo_v)) / np.float32(n),
            np.float32(sum(1 for _, v in uv if v < hi_v)) / np.float32(n),
        ]
        mean_u = cdiv(lo_u + hi_u, 2)
        mean_v = cdiv(lo_v + hi_v, 2)
        lo_u = lo_u + scale if shares[0] > tol else lo_u - scale
        hi_u = hi_u - scale if shares[1] > tol else hi_u + scale
        lo_v = lo_v + scale if shares[2] > tol else lo_v - scale
        hi_v = hi_v - scale if shares[3] > tol else hi_v + scale
        scale >>= 1
    return lo_u, hi_u, mean_u, lo_v, hi_v, mean_v


def teach_region(raw: np.ndarray, x: int, y: int, w: int, h: int) -> tuple[int, ...]:
    """(u_min, u_max, u_mean, v_min, v_max, v_mean, rgb) as cc_setSigRegion stores them."""
    uv, rgb = region_samples(raw, x, y, w, h)
    n = len(rgb)
    r = sum(p[0] for p in rgb) // n
    g = sum(p[1] for p in rgb) // n
    b = sum(p[2] for p in rgb) // n
    return (*iterate(uv), (r << 16) | (g << 8) | b)
