"""The wire under noise and faults (issue 15, "Wire and devices"): both decoders, the device clients.

Corrupted streams (bit flips, dropped and inserted bytes, inserted sync
words) through the Pixy2 parser and the Pixy 1 decoder: no intact packet or
frame lost, no block outside the protocol's ranges, nothing reported that
was not sent, the same result fed whole or byte by byte. Then memory on
endless input, host commands from garbage, and the clients on real
pseudo-terminals through pyserial: a silent peer, a garbage peer, a peer
that stopped reading, a peer that sends noise before every reply; every
call ends within its timeout plus a margin, in DeviceTimeout.

The campaigns are ``benchmarks/soak_wire.py``'s, imported from there and
run small here; the script runs them for minutes (``--seconds``).
"""

from __future__ import annotations

import importlib.util
import os
import random
import sys
import time
import tracemalloc
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import feeding
from pyxy import Block
from pyxy.devices import Pixy1Reader, Pixy2, SerialLink
from pyxy.errors import DeviceTimeout
from pyxy.protocol import pixy1, pixy2


def _load_soak() -> ModuleType:
    path = Path(__file__).parent.parent / "benchmarks" / "soak_wire.py"
    spec = importlib.util.spec_from_file_location("soak_wire", path)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["soak_wire"] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


soak = _load_soak()
MARGIN = soak.MARGIN  # seconds a call may overrun its timeout by


# --------------------------------------------------------------------------- corrupted streams


# (seed, packets or frames, also fed byte by byte and in chunks of 1..64). "False" packets
# (out, never sent) are damage no check can see, such as two flips of one bit that keep
# the plain-sum checksum and leave every field in range; the long soak meets about one in
# 20,000 packets at this edit rate, these seeds none.
ROUNDS = [(0, 3000, False), (1, 3000, False), (2, 400, True)]


@pytest.mark.parametrize(("seed", "packets", "chunked"), ROUNDS)
def test_pixy2_corrupted_stream_campaign(seed: int, packets: int, chunked: bool) -> None:
    # 3,000 replies, 300 edits: issue 15 saw 1 to 18 bogus blocks per such run.
    tally = soak.pixy2_round(seed, packets=packets, edits_per_packet=0.1, chunked=chunked)
    assert tally.intact > 0.8 * packets
    assert (tally.intact_lost, tally.false_units, tally.bogus_blocks, tally.chunking_mismatches) == (0, 0, 0, 0)


@pytest.mark.parametrize(("seed", "frames", "chunked"), ROUNDS)
def test_pixy1_corrupted_stream_campaign(seed: int, frames: int, chunked: bool) -> None:
    tally = soak.pixy1_round(seed, frames=frames // 2, edits_per_frame=0.1, chunked=chunked)
    assert tally.intact > 0.4 * frames
    assert (tally.intact_lost, tally.false_units, tally.bogus_blocks, tally.chunking_mismatches) == (0, 0, 0, 0)


edits = st.lists(
    st.tuples(st.integers(0, 10**6), st.sampled_from(["flip", "drop", "insert", "sync"]), st.integers(0, 255)),
    max_size=6,
)


def _apply(data: bytes, changes: list[tuple[int, str, int]]) -> bytes:
    out = bytearray(data)
    for where, how, value in changes:
        i = where % (len(out) + 1)
        if how == "flip" and i < len(out):
            out[i] ^= 1 << (value % 8)
        elif how == "drop" and i < len(out):
            del out[i]
        elif how == "insert":
            out.insert(i, value)
        elif how == "sync":
            out[i:i] = soak.SYNCS[value % len(soak.SYNCS)] + bytes((value, 255 - value))
    return bytes(out)


@settings(max_examples=40)
@given(seed=st.integers(0, 2**32), changes=edits)
def test_pixy2_every_reported_block_is_in_range_and_chunking_agrees(
    seed: int, changes: list[tuple[int, str, int]]
) -> None:
    rng = random.Random(seed)
    sent = soak.pixy2_packets(rng, 6)
    data = _apply(b"".join(pixy2.encode(p) for p in sent), changes)
    got, _ = feeding.three_ways(pixy2.Parser, data, [1, 5, 2, 64])
    for packet in got:
        if isinstance(packet, pixy2.BlocksReply) and len(packet):
            wire = np.frombuffer(pixy2.encode(packet)[6:], pixy2.BLOCKS_WIRE_DTYPE)
            assert pixy2.block_fields_ok(wire).all()
    if not changes:
        assert got == sent


@settings(max_examples=40)
@given(seed=st.integers(0, 2**32), changes=edits, link=st.sampled_from(pixy1.WIRES))
def test_pixy1_every_reported_block_is_in_range_and_chunking_agrees(
    seed: int, changes: list[tuple[int, str, int]], link: pixy1.Wire
) -> None:
    rng = random.Random(seed)
    sent = soak.pixy1_frames(rng, 6)
    data = _apply(b"".join(pixy1.encode_frame(f, link) + b"\0\0" for f in sent), changes)
    got, _ = feeding.three_ways(lambda: pixy1.Decoder(link), data, [1, 5, 2, 64])
    decoder = pixy1.Decoder(link)
    assert all(decoder.block_ok(b) for frame in got for b in frame.blocks)
    if not changes:
        assert [list(frame.blocks) for frame in got] == sent


# --------------------------------------------------------------------------- endless input


def test_an_endless_pixy1_frame_keeps_memory_flat() -> None:
    # Issue 15, item 3: 60 MB of one frame took resident memory from 96 to 615 MB.
    block = pixy1.encode_frame([Block(3, 10, 20, 5, 6)])[2:]
    piece = block * 292  # 4 KiB
    decoder = pixy1.Decoder()
    decoder.feed(b"\x55\xaa")
    tracemalloc.start()
    try:
        for _ in range(50):  # warm up: the first arrays, the carry
            decoder.feed(piece)
        start, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for _ in range(250):  # 1 MB more: 10 MB of block arrays without the bound
            assert all(len(frame) == pixy1.MAX_FRAME_BLOCKS for frame in decoder.feed(piece))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak - start < 1_000_000
    assert decoder.stats.frames_split == decoder.stats.frames >= 300 * 292 // pixy1.MAX_FRAME_BLOCKS - 1


def test_endless_pixy2_garbage_keeps_the_parser_small() -> None:
    parser = pixy2.Parser()
    for chunk in (bytes.fromhex("af c1 31 ff") * 1024, random.Random(1).randbytes(4096), b"\xaf" * 4096):
        for _ in range(50):
            parser.feed(chunk)
            assert parser.buffered <= 6 + 255  # at most one header and its payload
    assert parser.stats.packets == 0


def test_garbage_makes_no_host_commands() -> None:
    made, rejected = soak.garbage_commands(0, 300_000)
    assert made == 0
    assert rejected > 0


# --------------------------------------------------------------------------- devices on real ptys


@pytest.mark.parametrize("mode", ["silent", "garbage", "stopped"])
def test_every_call_on_a_hostile_pty_ends_in_time(mode: str) -> None:
    # Silent: nothing comes. Garbage: random bursts, about 20 KB/s. Stopped: the
    # peer reads nothing, the line's buffer is full (issue 15, item 4). Each
    # call has 0.2 s; every one ends in DeviceTimeout within 0.2 + 0.5 s,
    # never DeviceError("checksum failed twice") nor pyserial's exceptions.
    tally = soak.device_scenario(mode, calls=6, seed=1)
    assert tally.other == {}
    assert tally.replies == 0
    assert tally.timeouts == tally.calls
    assert tally.max_overrun < MARGIN


def test_noise_before_every_reply_on_a_pty_loses_no_call() -> None:
    # Issue 15, item 1 on a real pty: "af c1 31 ff" (and other noise) before every reply.
    tally = soak.device_scenario("noisy", calls=30, seed=2, timeout=2.0)
    assert (tally.replies, tally.timeouts, tally.other) == (30, 0, {})


def test_garbage_between_requests_does_not_cost_the_next_reply() -> None:
    # A false header written just before the request, as in the issue.
    with soak.pty() as (master, path):
        peer = soak.Peer(master, "noisy", 3)
        peer.start()
        try:
            with Pixy2(SerialLink(path, 115200), timeout=1.0) as pixy:
                for _ in range(20):
                    os.write(master, bytes.fromhex("af c1 31 ff"))
                    time.sleep(0.002)
                    t0 = time.monotonic()
                    assert pixy.get_version().firmware_type == "general"
                    assert time.monotonic() - t0 < 1.0
        finally:
            peer.stop.set()
            peer.join(5)


def test_pixy1_reader_on_a_garbage_pty_times_out_in_time() -> None:
    with soak.pty() as (master, path):
        peer = soak.Peer(master, "garbage", 4)
        peer.start()
        try:
            with Pixy1Reader(SerialLink(path, 115200), timeout=0.2) as reader:
                for _ in range(3):
                    t0 = time.monotonic()
                    with pytest.raises(DeviceTimeout):
                        reader.read_frame()
                    assert time.monotonic() - t0 < 0.2 + MARGIN
                assert reader.stats.bytes_skipped > 0
        finally:
            peer.stop.set()
            peer.join(5)
