"""A plain-Python oracle of pyxy's HS pipeline (architecture.md, "Normative semantics").

Obviously right rather than fast: every stage is a plain loop over pixels and
nothing here calls pyxy's kernels, colour tables or selection code. Only the
colour conversion is borrowed, from OpenCV itself (the definition of the
colour space). Use it on small frames.
"""

from __future__ import annotations

import math
from collections import deque

import cv2
import numpy as np

import pyxy


def hsv(frame: np.ndarray, channels: str = "rgb") -> np.ndarray:
    """OpenCV's 8-bit HSV_FULL of ``frame`` given in ``channels`` order."""
    code = cv2.COLOR_RGB2HSV_FULL if channels == "rgb" else cv2.COLOR_BGR2HSV_FULL
    return cv2.cvtColor(np.ascontiguousarray(frame), code)


def in_range(level: int, lo: int, hi: int, *, cyclic: bool = False) -> bool:
    """``lo <= level <= hi``; with ``cyclic`` and ``lo > hi`` the range wraps through 0."""
    if cyclic and lo > hi:
        return level >= lo or level <= hi
    return lo <= level <= hi


def signature_of(h: int, s: int, v: int, signatures: pyxy.SignatureSet) -> int:
    """The lowest enabled slot whose signature holds ``(h, s, v)``, 0 for none."""
    for slot in sorted(signatures):
        if not signatures.is_enabled(slot):
            continue
        sig = signatures[slot]
        assert getattr(sig, "range", 1.0) == 1.0, "the oracle knows only the box as given (range 1)"
        if in_range(h, *sig.hue, cyclic=True) and in_range(s, *sig.saturation) and in_range(v, *sig.value):
            return slot
    return 0


def classify(frame: np.ndarray, signatures: pyxy.SignatureSet, channels: str = "rgb") -> list[list[int]]:
    """The signature of every pixel, as a list of rows."""
    rows, cols = frame.shape[0], frame.shape[1]
    if rows == 0 or cols == 0:
        return [[] for _ in range(rows)]
    levels = hsv(frame, channels).tolist()
    return [[signature_of(*levels[y][x], signatures) for x in range(cols)] for y in range(rows)]


def run_filter(labels: list[list[int]], min_run: int) -> list[list[int]]:
    """Zero every maximal horizontal run of one non-zero signature shorter than ``min_run``."""
    kept = []
    for row in labels:
        out = [0] * len(row)
        x = 0
        while x < len(row):
            start = x
            while x < len(row) and row[x] == row[start]:
                x += 1
            if row[start] != 0 and x - start >= min_run:
                out[start:x] = row[start:x]
        kept.append(out)
    return kept


def runs(row: list[int], min_run: int) -> list[tuple[int, int, int]]:
    """(first, last, class) of each maximal stretch of one non-zero class in ``row`` at least ``min_run`` long."""
    stretches: list[list[int]] = []
    for x, c in enumerate(row):
        if stretches and stretches[-1][2] == c:
            stretches[-1][1] = x
        else:
            stretches.append([x, x, c])
    return [(a, b, c) for a, b, c in stretches if c != 0 and b - a + 1 >= min_run]


def blobs(kept: list[list[int]]) -> list[dict]:
    """4-connected components of equal non-zero signature, by breadth-first flood fill.

    Found in raster order of their first pixel, so ``first`` (y * W + x of
    that pixel) is the pixel that started the fill.
    """
    rows = len(kept)
    cols = len(kept[0]) if rows else 0
    seen = [[False] * cols for _ in range(rows)]
    found = []
    for y0 in range(rows):
        for x0 in range(cols):
            sig = kept[y0][x0]
            if sig == 0 or seen[y0][x0]:
                continue
            seen[y0][x0] = True
            queue = deque([(y0, x0)])
            pixels = []
            while queue:
                y, x = queue.popleft()
                pixels.append((y, x))
                for ny, nx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
                    if 0 <= ny < rows and 0 <= nx < cols and not seen[ny][nx] and kept[ny][nx] == sig:
                        seen[ny][nx] = True
                        queue.append((ny, nx))
            ys = [p[0] for p in pixels]
            xs = [p[1] for p in pixels]
            found.append(
                {
                    "signature": sig,
                    "area": len(pixels),
                    "left": min(xs),
                    "top": min(ys),
                    "right": max(xs),
                    "bottom": max(ys),
                    "sum_x": sum(xs),
                    "sum_y": sum(ys),
                    "sum_xx": sum(x * x for x in xs),
                    "sum_yy": sum(y * y for y in ys),
                    "sum_xy": sum(x * y for x, y in zip(xs, ys, strict=True)),
                    "first": y0 * cols + x0,
                }
            )
    return found


def select(
    found: list[dict], min_area: int, max_blocks: int | None, max_blocks_per_signature: int | None
) -> list[dict]:
    """min_area, order, max_blocks_per_signature, max_blocks."""
    big = [b for b in found if b["area"] >= min_area]
    big.sort(key=lambda b: (-b["area"], b["signature"], b["top"], b["left"], b["first"]))
    if max_blocks_per_signature is not None:
        per_sig: dict[int, int] = {}
        chosen = []
        for b in big:
            if per_sig.get(b["signature"], 0) < max_blocks_per_signature:
                per_sig[b["signature"]] = per_sig.get(b["signature"], 0) + 1
                chosen.append(b)
        big = chosen
    if max_blocks is not None:
        big = big[:max_blocks]
    return big


def _scaled(value: int, size: int, pixy_size: int) -> int:
    """value * size / pixy_size rounded to the nearest integer, halves up."""
    return math.floor(value * size / pixy_size + 0.5)


def pixy_rules(
    found: list[dict],
    width: int,
    height: int,
    *,
    min_area: int = 20,
    max_blocks_per_signature: int | None = None,
    max_blocks: int | None = None,
    cc_signatures: frozenset[int] = frozenset(),
) -> list[dict]:
    """Pixy's block rules (pyxy.rules) on blobs, as the firmware's Blobs::blobify writes them.

    Per signature 1..7, largest first (equal areas: first pixel first), every
    visited blob counts towards max_blocks_per_signature, and collecting
    stops once max_blocks blobs are collected; blobs with
    ``bottom - top`` below the scaled 2 and areas below the minimum (10 for
    colour-code signatures) are skipped. Then combine2 on each normal
    signature's blobs until nothing merges (a later box j within the merge
    distance of one side of box i, as read at the start of i's loop, grows
    that side and joins i: its pixel sums are added), then combine (a box
    inside another is deleted, the later of two equal ones).
    """
    merge_x, merge_y = _scaled(7, width, 320), _scaled(7, height, 200)
    min_span = _scaled(2, height, 200)
    per_sig = len(found) if max_blocks_per_signature is None else max_blocks_per_signature
    blobs: list[dict] = []
    for sig in range(1, 8):
        first = len(blobs)
        mine = sorted((b for b in found if b["signature"] == sig), key=lambda b: (-b["area"], b["first"]))
        for b in mine[:per_sig]:
            if max_blocks is not None and len(blobs) >= max_blocks:
                break
            limit = 10 if sig in cc_signatures else min_area
            if b["area"] >= limit and b["bottom"] - b["top"] >= min_span:
                blobs.append(dict(b, parts=[b]))
        if sig in cc_signatures:
            continue
        merged = True
        while merged:
            merged = False
            for i in range(first, len(blobs)):
                a = blobs[i]
                if a is None:
                    continue
                l0, r0, t0, b0 = a["left"], a["right"], a["top"], a["bottom"]
                for j in range(i + 1, len(blobs)):
                    c = blobs[j]
                    if c is None:
                        continue
                    rows_touch = t0 <= c["top"] <= b0 or t0 <= c["bottom"] <= b0
                    cols_touch = l0 <= c["left"] <= r0 or l0 <= c["right"] <= r0
                    if c["left"] <= l0 and l0 - c["right"] <= merge_x and rows_touch:
                        a["left"] = c["left"]
                    elif c["right"] >= r0 and c["left"] - r0 <= merge_x and rows_touch:
                        a["right"] = c["right"]
                    elif c["top"] <= t0 and t0 - c["bottom"] <= merge_y and cols_touch:
                        a["top"] = c["top"]
                    elif c["bottom"] >= b0 and c["top"] - b0 <= merge_y and cols_touch:
                        a["bottom"] = c["bottom"]
                    else:
                        continue
                    a["parts"] += c["parts"]
                    blobs[j] = None  # the slot stays taken: max_blocks counts it, as the firmware's buffer does
                    merged = True

    def inside(c: dict, a: dict) -> bool:
        across = a["left"] <= c["left"] and c["right"] <= a["right"]
        return across and a["top"] <= c["top"] and c["bottom"] <= a["bottom"]

    deleted = [b is None for b in blobs]
    for i, a in enumerate(blobs):
        if deleted[i]:
            continue
        for j in range(i + 1, len(blobs)):  # i's loop goes on after i is deleted, as the firmware's does
            if deleted[j]:
                continue
            if inside(blobs[j], a):
                deleted[j] = True
            elif inside(a, blobs[j]):
                deleted[i] = True
    out = []
    for b, gone in zip(blobs, deleted, strict=True):
        if gone:
            continue
        parts = b.pop("parts")
        for name in ("area", "sum_x", "sum_y", "sum_xx", "sum_yy", "sum_xy"):
            b[name] = sum(part[name] for part in parts)
        b["first"] = min(part["first"] for part in parts)
        out.append(b)
    return out


def to_block(b: dict) -> pyxy.Block:
    """A blob as the Block the pipeline reports (Pixy's field formulas).

    The shape figures use the documented closed form on the pixel sums, in
    the same float operations as the kernel so the results are equal bit for
    bit; tests/test_pipeline_extras.py checks that closed form against
    cv2.moments independently.
    """
    width = b["right"] - b["left"] + 1
    height = b["bottom"] - b["top"] + 1
    area = b["area"]
    cx, cy = b["sum_x"] / area, b["sum_y"] / area
    mu20 = max(b["sum_xx"] / area - cx * cx, 0.0)
    mu02 = max(b["sum_yy"] / area - cy * cy, 0.0)
    mu11 = b["sum_xy"] / area - cx * cy
    half_diff = (mu20 - mu02) / 2
    spread = math.sqrt(half_diff * half_diff + mu11 * mu11)
    mean = (mu20 + mu02) / 2
    major = 4.0 * math.sqrt(mean + spread)
    minor = 4.0 * math.sqrt(max(mean - spread, 0.0))
    return pyxy.Block(
        signature=b["signature"],
        x=b["left"] + width // 2,
        y=b["top"] + height // 2,
        width=width,
        height=height,
        angle=0,
        area=b["area"],
        cx=cx,
        cy=cy,
        major=major,
        minor=minor,
        density=area / (width * height),
        elongation=1.0 - minor / major if major > 0 else 0.0,
    )


def process(
    frame: np.ndarray,
    signatures: pyxy.SignatureSet,
    *,
    channels: str = "rgb",
    min_run: int = 2,
    min_area: int = 20,
    max_blocks: int | None = 100,
    max_blocks_per_signature: int | None = None,
    rules: str = "pixy",
) -> list[pyxy.Block]:
    """What ``pyxy.Pipeline(signatures, ...).process(frame)`` must return (no colour codes)."""
    kept = run_filter(classify(frame, signatures, channels), min_run)
    found = [b for b in blobs(kept) if b["area"] >= min_area]
    if rules == "pixy":
        cc = frozenset(slot for slot, sig in signatures.enabled_items() if sig.color_code)
        found = pixy_rules(
            found,
            frame.shape[1],
            frame.shape[0],
            min_area=min_area,
            max_blocks_per_signature=max_blocks_per_signature,
            max_blocks=max_blocks,
            cc_signatures=cc,
        )
    chosen = select(found, min_area, max_blocks, max_blocks_per_signature)
    return [to_block(b) for b in chosen]


def close_pairs(boxes: list[tuple[int, int, int, int]], distance: int) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, ``i < j``, of close boxes ``(left, top, right, bottom)``, every pair tested (pyxy.colorcodes).

    Close: the columns overlap and the rows are at most ``distance`` apart,
    or the rows overlap and the columns are; the gap is the later box's
    first coordinate minus the earlier box's last (touching boxes: 1).
    """
    pairs = []
    for i, (l0, t0, r0, b0) in enumerate(boxes):
        for j in range(i + 1, len(boxes)):
            l1, t1, r1, b1 = boxes[j]
            overlap_x = l0 <= r1 and l1 <= r0
            overlap_y = t0 <= b1 and t1 <= b0
            gap_x = max(l1 - r0, l0 - r1)
            gap_y = max(t1 - b0, t0 - b1)
            if (overlap_x and gap_y <= distance) or (overlap_y and gap_x <= distance):
                pairs.append((i, j))
    return pairs


def groups(n: int, pairs: list[tuple[int, int]]) -> list[list[int]]:
    """Connected components with two members or more, each ascending, in the order of their smallest member."""
    neighbours: list[list[int]] = [[] for _ in range(n)]
    for i, j in pairs:
        neighbours[i].append(j)
        neighbours[j].append(i)
    seen = [False] * n
    found = []
    for start in range(n):
        if seen[start]:
            continue
        seen[start] = True
        members, todo = [start], [start]
        while todo:
            for k in neighbours[todo.pop()]:
                if not seen[k]:
                    seen[k] = True
                    members.append(k)
                    todo.append(k)
        if len(members) >= 2:
            found.append(sorted(members))
    return found
