"""Benchmark pyxy's Pixy 1 and Pixy2 decoders against a plain ``struct`` loop.

Run ``python benchmarks/bench_protocol.py`` (about two minutes); ``--help``
lists the options.

Data flow::

    seeded random blocks in Pixy's ranges --pixy1.encode_frame / pixy2.encode--> one clean stream
        per row (Pixy 1: each link x three frame shapes; Pixy2: getBlocks replies of three sizes)
    per stream: one warm-up run of each contender, then --repeat rounds, each
    running every contender once, in turn:
        pyxy decode     pixy1.decode(data, link) / pixy2.decode(data): one call, every frame kept
        pyxy 4 KiB      a Decoder / Parser fed 4 KiB chunks, frames dropped as they come
                        (what a program reading a serial port does)
        + Block objects pyxy decode, then every pyxy.Block built (Blocks are lazy)
        struct          the plain loop: one struct.unpack_from per block (Pixy 1) or per
                        reply and its blocks (Pixy2) at offsets known in advance, checksum
                        checked, one tuple per block; no sync search, no resync, no objects
    -> median MB/s per contender; the ratio pyxy / struct is the median of per-round ratios
    -> a markdown table on stdout, the machine named above it

Why interleaved: the machine may be a shared VM whose speed drifts between
and within runs; running the contenders round by round and taking medians of
per-round ratios keeps the comparison fair when absolute times drift.

The targets (issue 4): a clean Pixy 1 stream at 10 MB/s or more, a Pixy2
stream at 5 MB/s or more. The fastest real Pixy link carries about 0.25 MB/s.
"""

from __future__ import annotations

import argparse
import random
import statistics
import struct
import sys
import time
from array import array
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import machine_info  # benchmarks/machine_info.py

from pyxy import Block
from pyxy.protocol import pixy1, pixy2

CHUNK = 4096
PIXY2_SHAPES = ("1 block", "1-8 blocks", "18 blocks")


@dataclass
class Stream:
    """One benchmark input: its bytes, a label, and what the struct loop needs to know."""

    label: str
    data: bytes
    frames: int
    blocks: int
    decode: Callable[[bytes], int]  # each returns the number of blocks found
    chunked: Callable[[bytes], int]
    objects: Callable[[bytes], int]
    baseline: Callable[[bytes], int]


def random_block(rng: random.Random, colour_code_share: float, frame: tuple[int, int] = (320, 200)) -> Block:
    """A block the decoders accept: inside ``frame`` (Pixy 1: 320x200; Pixy2: 316x208)."""
    width, height = frame
    x, y, w, h = rng.randint(0, width - 1), rng.randint(0, height - 1), rng.randint(1, width), rng.randint(1, height)
    if rng.random() < colour_code_share:
        digits = "".join(str(rng.randint(1, 7)) for _ in range(rng.randint(2, 4)))
        return Block(int(digits, 8), x, y, w, h, angle=rng.randint(-180, 180))
    return Block(rng.randint(1, 7), x, y, w, h)


# --------------------------------------------------------------------------- Pixy 1


def pixy1_stream(link: str, shape: str, size: int, seed: int) -> Stream:
    rng = random.Random(seed)
    parts: list[bytes] = []
    # Where each block's checksum word is, and whether it is a colour code; kept in
    # arrays, not tuples, so the baseline adds no objects for the garbage collector.
    offsets, colours = array("q"), bytearray()
    frames = blocks = total = 0
    while total < size:
        count = {"1 block": 1, "1-8 blocks": rng.randint(1, 8), "16 blocks": 16}[shape]
        frame = [random_block(rng, 0.25 if count > 1 else 0.0) for _ in range(count)]
        data = pixy1.encode_frame(frame, link)  # type: ignore[arg-type]
        offset = total + 2
        for block in frame:
            colour = block.signature > 7
            offsets.append(offset + 2)
            colours.append(colour)
            offset += 16 if colour else 14
        parts.append(data)
        total += len(data)
        frames += 1
        blocks += count
    stream = b"".join(parts)
    order = ">" if link == "spi" else "<"
    normal, colour_code = struct.Struct(order + "6H").unpack_from, struct.Struct(order + "7H").unpack_from

    def baseline(data: bytes) -> int:
        found = []
        for offset, colour in zip(offsets, colours, strict=True):
            words = (colour_code if colour else normal)(data, offset)
            if sum(words[1:]) & 0xFFFF == words[0]:
                found.append(words[1:])
        return len(found)

    def decode(data: bytes) -> int:
        return sum(len(f) for f in pixy1.decode(data, link))  # type: ignore[arg-type]

    def chunked(data: bytes) -> int:
        decoder = pixy1.Decoder(link)  # type: ignore[arg-type]
        found = 0
        for i in range(0, len(data), CHUNK):
            found += sum(len(f) for f in decoder.feed(data[i : i + CHUNK]))
        return found + sum(len(f) for f in decoder.close())

    def objects(data: bytes) -> int:
        return sum(1 for f in pixy1.decode(data, link) for _ in f.blocks)  # type: ignore[arg-type]

    label = f"Pixy 1 {link.upper()}, {shape} per frame"
    return Stream(label, stream, frames, blocks, decode, chunked, objects, baseline)


# --------------------------------------------------------------------------- Pixy2


def pixy2_stream(shape: str, size: int, seed: int) -> Stream:
    rng = random.Random(seed)
    parts: list[bytes] = []
    offsets = array("q")  # where each reply starts
    frames = blocks = total = 0
    while total < size:
        count = {"1 block": 1, "1-8 blocks": rng.randint(1, 8), "18 blocks": 18}[shape]
        reply = [
            Block(b.signature, b.x, b.y, b.width, b.height, b.angle, index=rng.randint(0, 255), age=rng.randint(0, 255))
            for b in (random_block(rng, 0.25, (316, 208)) for _ in range(count))
        ]
        data = pixy2.encode(pixy2.BlocksReply.from_blocks(reply))
        offsets.append(total)
        parts.append(data)
        total += len(data)
        frames += 1
        blocks += count
    stream = b"".join(parts)
    header = struct.Struct("<HBBH").unpack_from
    block = struct.Struct("<5HhBB")

    def baseline(data: bytes) -> int:
        found = []
        for offset in offsets:
            _, _, length, checksum = header(data, offset)
            payload = data[offset + 6 : offset + 6 + length]
            if sum(payload) & 0xFFFF == checksum:
                found += block.iter_unpack(payload)
        return len(found)

    def decode(data: bytes) -> int:
        return sum(len(p) for p in pixy2.decode(data) if isinstance(p, pixy2.BlocksReply))

    def chunked(data: bytes) -> int:
        parser = pixy2.Parser()
        found = 0
        for i in range(0, len(data), CHUNK):
            found += sum(len(p) for p in parser.feed(data[i : i + CHUNK]) if isinstance(p, pixy2.BlocksReply))
        return found + sum(len(p) for p in parser.close() if isinstance(p, pixy2.BlocksReply))

    def objects(data: bytes) -> int:
        return sum(1 for p in pixy2.decode(data) if isinstance(p, pixy2.BlocksReply) for _ in p.blocks)

    label = f"Pixy2 getBlocks replies, {shape} each"
    return Stream(label, stream, frames, blocks, decode, chunked, objects, baseline)


# --------------------------------------------------------------------------- timing


def measure(stream: Stream, repeat: int) -> dict[str, float]:
    contenders = {
        "decode": stream.decode,
        "chunked": stream.chunked,
        "objects": stream.objects,
        "struct": stream.baseline,
    }
    for name, run in contenders.items():  # warm-up, and every contender must find every block
        found = run(stream.data)
        if found != stream.blocks:
            raise SystemExit(f"{stream.label}: {name} found {found} blocks, expected {stream.blocks}")
    times: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(repeat):
        for name, run in contenders.items():
            t0 = time.perf_counter()
            run(stream.data)
            times[name].append(time.perf_counter() - t0)
    megabytes = len(stream.data) / 1e6
    result = {name: megabytes / statistics.median(t) for name, t in times.items()}
    result["ratio"] = statistics.median(s / d for d, s in zip(times["decode"], times["struct"], strict=True))
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size", type=float, default=2.0, help="megabytes per stream (default 2)")
    parser.add_argument("--repeat", type=int, default=5, help="timed rounds per stream after warm-up (default 5)")
    args = parser.parse_args(argv)
    size = int(args.size * 1e6)

    pixy1_shapes = [(link, shape) for link in pixy1.WIRES for shape in ("1 block", "1-8 blocks", "16 blocks")]
    makers: list[Callable[[], Stream]] = [
        partial(pixy1_stream, link, shape, size, seed) for seed, (link, shape) in enumerate(pixy1_shapes)
    ]
    makers += [partial(pixy2_stream, shape, size, seed) for seed, shape in enumerate(PIXY2_SHAPES, 100)]

    print(f"Machine: {machine_info.summary(machine_info.describe('bench_protocol.py'))}")
    print(f"Streams of {args.size:g} MB, medians of {args.repeat} rounds after one warm-up; MB = 10^6 bytes.")
    print()
    columns = "pyxy decode | pyxy, fed 4 KiB chunks | pyxy + every Block built | struct loop | pyxy / struct"
    print(f"| stream | frames | blocks | {columns} | target |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    slowest = {"Pixy 1": float("inf"), "Pixy2": float("inf")}
    for make in makers:
        stream = make()  # one at a time: only this stream's data is alive while it is timed
        r = measure(stream, args.repeat)
        family = "Pixy 1" if stream.label.startswith("Pixy 1") else "Pixy2"
        target = 10.0 if family == "Pixy 1" else 5.0
        slowest[family] = min(slowest[family], r["decode"], r["chunked"])
        print(
            f"| {stream.label} | {stream.frames:,} | {stream.blocks:,} | {r['decode']:.1f} MB/s | "
            f"{r['chunked']:.1f} MB/s | {r['objects']:.1f} MB/s | {r['struct']:.1f} MB/s | {r['ratio']:.2f}x | "
            f"{target:g} MB/s |"
        )
        sys.stdout.flush()
    print()
    print(f"At the end: load average {machine_info.load_average()}.")
    minute = 0.25e6 * 60
    print(
        f"Slowest pyxy rate: Pixy 1 {slowest['Pixy 1']:.1f} MB/s (target 10), Pixy2 {slowest['Pixy2']:.1f} MB/s "
        f"(target 5). A minute of the fastest real link (0.25 MB/s, {minute / 1e6:g} MB) decodes in "
        f"{minute / (slowest['Pixy 1'] * 1e6):.1f} s or less."
    )
    print(
        "pyxy decode includes the sync search, checksums, resync logic and one numpy array per call; "
        "Blocks are lazy, so the '+ every Block built' column adds making one pyxy.Block per block."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
