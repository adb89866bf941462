"""Write native/tests/vectors.h: what the Python pyxy computes, as tables for the C tests.

Run ``python native/tests/make_vectors.py`` (pyxy installed) after changing
the Python pipeline, the codecs or ``sigs.json``; ``tests/test_native.py``
fails while the committed file differs from what this prints, so the C
tests always check the C kernel against the current Python.

Data flow::

    sigs.json --pyxy.export_c--> pyxy_signatures.h (the tables the C tests use)
    colours --cv2.cvtColor(RGB2HSV_FULL)--> HSV_CASES
    frames (hand-drawn, random palettes, the astronaut photograph scaled down)
      --pyxy._kernels.blobs.find_blobs (numba)--> expected blob records (RAW_BLOB_DTYPE), in order
      --pyxy.pipeline.select_blocks-------------> expected blocks per (max_blocks, per-signature cap)
      --pyxy.protocol.pixy1.encode_frame / pixy2.encode(BlocksReply)--> expected wire bytes
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

import pyxy
from pyxy._kernels import blobs as kb
from pyxy.color import colour_table
from pyxy.export_c import c_header
from pyxy.pipeline import select_blocks
from pyxy.protocol import pixy1, pixy2

HERE = Path(__file__).resolve().parent
SIGS_FILE = HERE / "sigs.json"
SEED = 8

#: (max_blocks, max_blocks_per_signature); None = no limit.
SELECTIONS = [(None, None), (5, None), (None, 1), (3, 2)]
#: (sigmap, max_blocks) of the Pixy2 getBlocks replies.
PIXY2_REQUESTS = [(0xFF, 0xFF), (0x02, 3), (0x05, 0xFF)]


def palette(sigs: pyxy.SignatureSet) -> np.ndarray:
    """One colour inside each enabled signature, and some that no signature takes."""
    from pyxy.draw import signature_colour

    colours = [signature_colour(sigs, slot) for slot, _ in sigs.enabled_items()]
    colours += [(0, 0, 0), (255, 255, 255), (90, 200, 90), (128, 128, 128)]
    return np.array(colours, np.uint8)


def picture(rows: list[str], colours: dict[str, tuple[int, int, int]]) -> np.ndarray:
    return np.array([[colours[c] for c in row] for row in rows], np.uint8)


def frames(sigs: pyxy.SignatureSet) -> list[tuple[str, np.ndarray, dict[str, object]]]:
    """``(name, frame, options)``: options are channels, min_run, min_area and roi (x0, x1, y0, y1)."""
    rng = np.random.default_rng(SEED)
    pal = palette(sigs)
    col = {str(i + 1): tuple(int(v) for v in pal[i]) for i in range(len(sigs.enabled_items()))}
    col["."] = (0, 0, 0)
    out: list[tuple[str, np.ndarray, dict[str, object]]] = []
    u_shape = [
        "1...1..2.2",
        "1...1..2.2",
        "1...1..222",
        "11111....2",
        "..........",
        "3333333333",
    ]
    out.append(("u shapes merge late", picture(u_shape, col), {"min_run": 1, "min_area": 1}))
    spiral = [
        "1111111111",
        "1........1",
        "1.111111.1",
        "1.1....1.1",
        "1.1.11.1.1",
        "1.1..1.1.1",
        "1.1111.1.1",
        "1......1.1",
        "11111111.1",
    ]
    out.append(("spiral", picture(spiral, col), {"min_run": 1, "min_area": 0}))
    checker = np.zeros((12, 16, 3), np.uint8)
    checker[(np.indices((12, 16)).sum(0) % 2) == 0] = pal[0]
    checker[(np.indices((12, 16)).sum(0) % 2) == 1] = pal[1]
    out.append(("checkerboard: the most runs and blobs", checker, {"min_run": 1, "min_area": 0}))
    comb = np.zeros((6, 33, 3), np.uint8)
    comb[:5, ::2] = pal[2]
    comb[5, :] = pal[2]
    out.append(("comb merging on its last row", comb, {"min_run": 1, "min_area": 1}))
    for i in range(6):
        h, w = int(rng.integers(8, 25)), int(rng.integers(8, 33))
        base = rng.integers(0, len(pal), size=(h // 2 + 1, w // 3 + 1))
        frame = pal[np.kron(base, np.ones((2, 3), np.int64))[:h, :w]]
        opts: dict[str, object] = {"min_run": int(rng.integers(1, 4)), "min_area": int(rng.integers(0, 8))}
        if i % 2:
            opts["channels"] = "bgr"
            frame = np.ascontiguousarray(frame[..., ::-1])
        if i >= 4:
            x0, y0 = int(rng.integers(0, w // 3)), int(rng.integers(0, h // 3))
            opts["roi"] = (x0, int(rng.integers(x0 + 1, w + 1)), y0, int(rng.integers(y0 + 1, h + 1)))
        out.append((f"random palette scene {i}", np.ascontiguousarray(frame), opts))
    photo = cv2.cvtColor(cv2.imread(str(HERE.parents[1] / "src/pyxy/data/astronaut.png")), cv2.COLOR_BGR2RGB)
    for size, opts in (((48, 48), {"min_run": 1, "min_area": 0}), ((80, 50), {"min_run": 2, "min_area": 4})):
        small = np.ascontiguousarray(cv2.resize(photo, size, interpolation=cv2.INTER_AREA))
        out.append((f"astronaut {size[0]}x{size[1]}", small, dict(opts)))
    return out


def hsv_cases() -> np.ndarray:
    """``(r, g, b, h, s, v)`` rows: greys, every max-channel case and its ties, random colours, from cv2."""
    rng = np.random.default_rng(SEED)
    colours = [(v, v, v) for v in (0, 1, 2, 127, 128, 254, 255)]
    colours += [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (0, 255, 255), (255, 0, 255)]
    colours += [(255, 0, 1), (255, 1, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (200, 200, 10), (10, 200, 200)]
    colours += [tuple(int(c) for c in rng.integers(0, 256, 3)) for _ in range(400)]
    colours += [tuple(int(c) for c in rng.integers(0, 4, 3)) for _ in range(40)]  # tiny differences: d = 1..3
    rgb = np.array(colours, np.uint8).reshape(-1, 1, 3)
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)
    return np.concatenate([rgb, hsv], axis=2).reshape(-1, 6)


def c_bytes(data: bytes | np.ndarray, indent: str = "    ", per_line: int = 24) -> str:
    raw = bytes(np.asarray(data, np.uint8).ravel()) if isinstance(data, np.ndarray) else data
    if not raw:
        return indent + "0 /* empty */"
    lines = [indent + ", ".join(str(b) for b in raw[i : i + per_line]) + "," for i in range(0, len(raw), per_line)]
    return "\n".join(lines)


def c_ints(values: list[int], indent: str = "    ", per_line: int = 13) -> str:
    if not values:
        return indent + "0 /* empty */"
    return "\n".join(
        indent + ", ".join(f"{int(v)}" for v in values[i : i + per_line]) + "," for i in range(0, len(values), per_line)
    )


def numba_blobs(
    frame: np.ndarray,
    sigs: pyxy.SignatureSet,
    channels: str,
    min_run: int,
    min_area: int,
    roi: tuple[int, int, int, int],
) -> np.ndarray:
    """The numba kernel's blob records for ``frame``, in the order it finishes them."""
    x0, x1, y0, y1 = roi
    table = colour_table(sigs, channels)  # type: ignore[arg-type]
    out = np.empty(kb.output_capacity(y1 - y0, x1 - x0, min_run, min_area), kb.RAW_BLOB_DTYPE)
    work = np.empty(kb.work_size(x1 - x0, min_run), np.int64)
    row_bytes = np.empty(kb.row_bytes_size(x1 - x0), np.uint8)
    n = kb.find_blobs(frame, table.boxes, channels == "bgr", min_run, min_area, x0, x1, y0, y1, out, work, row_bytes)
    return out[:n]


def record_values(records: np.ndarray) -> list[int]:
    """The records' fields in RAW_BLOB_DTYPE order (pyxy_blob's, ``pyxy_blob_field``), 13 per blob."""
    names = records.dtype.names or ()
    return [int(record[name]) for record in records for name in names]


def max_runs_per_row(
    frame: np.ndarray, sigs: pyxy.SignatureSet, channels: str, min_run: int, roi: tuple[int, int, int, int]
) -> int:
    """The most kept runs on one row of the region (what PYXY_MAX_RUNS must hold)."""
    x0, x1, y0, y1 = roi
    classes = pyxy.classify(frame, sigs, channels=channels)  # type: ignore[arg-type]
    most = 0
    for y in range(y0, y1):
        sig = classes[y, x0:x1]
        runs, start = 0, 0
        for x in range(1, len(sig) + 1):
            if x == len(sig) or sig[x] != sig[start]:
                runs += int(sig[start] != 0 and x - start >= min_run)
                start = x
        most = max(most, runs)
    return most


def build() -> tuple[str, str]:
    """``(vectors.h, pyxy_signatures.h)`` texts."""
    sigs = pyxy.SignatureSet.load(SIGS_FILE)
    header = c_header(sigs, source="sigs.json", command="pyxy export-c sigs.json -o pyxy_signatures.h")
    parts = [
        "/*",
        " * vectors.h: what the Python pyxy computes, as tables for test_pyxy.c.",
        " * Generated by `python native/tests/make_vectors.py`; do not edit.",
        " * The frames use the signatures of sigs.json (pyxy_signatures.h).",
        " */",
        "#ifndef PYXY_TEST_VECTORS_H",
        "#define PYXY_TEST_VECTORS_H",
        "",
        "#include <stddef.h>",
        "#include <stdint.h>",
        "",
        "/* r, g, b, then cv2.cvtColor(COLOR_RGB2HSV_FULL): h, s, v */",
        "static const uint8_t HSV_CASES[][6] = {",
    ]
    parts += [f"    {{{', '.join(str(int(v)) for v in row)}}}," for row in hsv_cases()]
    parts += ["};", ""]
    cases = []
    for index, (name, frame, opts) in enumerate(frames(sigs)):
        channels = str(opts.get("channels", "rgb"))
        min_run, min_area = int(opts["min_run"]), int(opts["min_area"])  # type: ignore[call-overload]
        h, w = frame.shape[:2]
        roi = opts.get("roi", (0, w, 0, h))
        x0, x1, y0, y1 = roi  # type: ignore[misc]
        raw = numba_blobs(frame, sigs, channels, min_run, min_area, (x0, x1, y0, y1))
        n = len(raw)
        parts.append(f"/* frame {index}: {name} */")
        parts.append(f"static const uint8_t FRAME_{index}[] = {{")
        parts.append(c_bytes(frame))
        parts.append("};")
        parts.append(f"static const int64_t BLOBS_{index}[] = {{")
        parts.append(c_ints(record_values(raw)))
        parts.append("};")
        selections = []
        for k, (max_blocks, per_sig) in enumerate(SELECTIONS):
            blocks = select_blocks(raw, max_blocks, per_sig)
            flat = [v for b in blocks for v in (b.signature, b.x, b.y, b.width, b.height, b.angle, b.area)]
            parts.append(f"static const int64_t BLOCKS_{index}_{k}[] = {{")
            parts.append(c_ints(flat, per_line=14))
            parts.append("};")
            selections.append((max_blocks, per_sig, len(blocks), f"BLOCKS_{index}_{k}"))
        every = list(select_blocks(raw))
        wire = []
        for link in ("uart", "spi"):
            data = pixy1.encode_frame(every[:20], link)
            parts.append(f"static const uint8_t PIXY1_{link.upper()}_{index}[] = {{")
            parts.append(c_bytes(data))
            parts.append("};")
            wire.append((f"PIXY1_{link.upper()}_{index}", len(data)))
        for k, (sigmap, most) in enumerate(PIXY2_REQUESTS):
            chosen = [b for b in every if (sigmap & 0x80 if b.signature > 7 else (sigmap >> (b.signature - 1)) & 1)]
            data = pixy2.encode(pixy2.BlocksReply.from_blocks(chosen[: min(most, 18)]))
            parts.append(f"static const uint8_t PIXY2_{index}_{k}[] = {{")
            parts.append(c_bytes(data))
            parts.append("};")
            wire.append((f"PIXY2_{index}_{k}", len(data)))
        cases.append(
            (name, index, w, h, channels, min_run, min_area, (x0, x1, y0, y1), n,
             max_runs_per_row(frame, sigs, channels, min_run, (x0, x1, y0, y1)), selections, wire)
        )  # fmt: skip
        parts.append("")
    parts += [
        "typedef struct selection_case {",
        "    size_t max_blocks, max_per_signature; /* (size_t)-1: no limit */",
        "    size_t count;",
        "    const int64_t *blocks; /* signature, x, y, width, height, angle, area per block */",
        "} selection_case;",
        "",
        "typedef struct frame_case {",
        "    const char *name;",
        "    const uint8_t *pixels;",
        "    unsigned width, height, channels, min_run, min_area, x0, x1, y0, y1;",
        "    size_t count;              /* blobs the numba kernel finds, in its order */",
        "    const int64_t *blobs;      /* their fields in pyxy_blob order (pyxy_blob_field), 13 each */",
        "    unsigned max_runs;         /* the most kept runs on a row: PYXY_MAX_RUNS needed */",
        f"    selection_case selections[{len(SELECTIONS)}];",
        "    const uint8_t *pixy1_uart, *pixy1_spi; /* the first 20 blocks */",
        "    size_t pixy1_length;",
        f"    const uint8_t *pixy2[{len(PIXY2_REQUESTS)}];",
        f"    size_t pixy2_length[{len(PIXY2_REQUESTS)}];",
        "} frame_case;",
        "",
        "/* (sigmap, max_blocks) of the pixy2 replies of each frame case */",
        "static const uint8_t PIXY2_REQUESTS[][2] = {"
        + ", ".join(f"{{0x{a:02x}, {b}}}" for a, b in PIXY2_REQUESTS)
        + "};",
        "",
        "static const frame_case FRAME_CASES[] = {",
    ]
    no = "(size_t)-1"
    for name, index, w, h, channels, min_run, min_area, roi, n, most, selections, wire in cases:
        sel = ", ".join(
            f"{{{no if a is None else a}, {no if b is None else b}, {count}, {arr}}}" for a, b, count, arr in selections
        )
        pixy2_names = ", ".join(name for name, _ in wire[2:])
        pixy2_lengths = ", ".join(str(length) for _, length in wire[2:])
        parts += [
            f'    {{"{name}", FRAME_{index}, {w}, {h}, {int(channels == "bgr")}, {min_run}, {min_area},',
            f"     {roi[0]}, {roi[1]}, {roi[2]}, {roi[3]}, {n}, BLOBS_{index}, {most},",
            f"     {{{sel}}},",
            f"     {wire[0][0]}, {wire[1][0]}, {wire[0][1]}, {{{pixy2_names}}}, {{{pixy2_lengths}}}}},",
        ]
    parts += ["};", "", "#endif /* PYXY_TEST_VECTORS_H */", ""]
    return "\n".join(parts), header


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the committed files differ")
    args = parser.parse_args(argv)
    vectors, header = build()
    stale = []
    for path, text in ((HERE / "vectors.h", vectors), (HERE / "pyxy_signatures.h", header)):
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(path.name)
        else:
            path.write_text(text)
    if stale:
        print(f"out of date: {', '.join(stale)}; run python native/tests/make_vectors.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
