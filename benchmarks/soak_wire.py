"""Soak the wire: both decoders on corrupted streams, and the device clients on hostile ptys.

The long versions of ``tests/test_robustness_wire.py`` (issue 15, "Wire and
devices"), which imports the campaigns from here and runs them briefly. Run
``python benchmarks/soak_wire.py`` (about two minutes with the defaults);
``--help`` lists the options. Each part prints one row; the script exits 1
if any invariant broke.

Data flow::

    pixy2     seeded getBlocks/version/resolution/result/error replies (--packets a round)
              --pixy2.encode--> bytes --corrupt: bit flips, dropped and inserted bytes,
              inserted sync words--> Parser --> packets; every packet whose bytes no edit
              touched must come out (intact lost: 0), every block must be in Pixy2's
              ranges (bogus blocks: 0); every 8th round is also fed in chunks of 1..64
              bytes and must give the same packets and stats. "false" counts packets
              that came out but were never sent: damage neither the checksum nor the
              ranges can see (two flips of one bit, up in one byte and down in another,
              keep a plain sum; a RESULT's int32 has no range), printed, not a failure
    pixy1     the same with Pixy 1 frames on a random link (a frame is intact when no
              edit touched it or the idle words around it)
    endless   "55 aa", then valid blocks that never end, fed 4 KiB at a time until
              --endless-mb MB: frames must come out at 100 blocks, resident memory
              before and after (must stay flat)
    commands  random bytes through the Pixy 1 CommandDecoder on each link: commands
              made from garbage
    devices   the Pixy2 client and Pixy1Reader on real ptys through pyserial: a silent
              peer, a peer sending garbage, a peer that stopped reading, a peer that
              sends noise before every reply; each call with timeout 0.2 s must end
              by then plus 0.5 s, in DeviceTimeout (or with the reply, for the last):
              the maximum overrun past the timeout is printed
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import select
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pyxy import Block
from pyxy.devices import Pixy1Reader, Pixy2, SerialLink
from pyxy.devices.emulator import Pixy2Device
from pyxy.errors import DeviceTimeout
from pyxy.protocol import pixy1, pixy2

#: The margin a device call may overrun its timeout by (scheduling, a read in progress).
MARGIN = 0.5
DEVICE_TIMEOUT = 0.2


# --------------------------------------------------------------------------- streams and corruption


def colour_code(rng: random.Random) -> int:
    """A colour code: 2 to 5 octal digits 1..7."""
    return int("".join(str(rng.randint(1, 7)) for _ in range(rng.randint(2, 5))), 8)


def pixy2_block(rng: random.Random) -> Block:
    """A block a Pixy2 could send (316x208 frame)."""
    code = rng.random() < 0.2
    return Block(
        signature=colour_code(rng) if code else rng.randint(1, 7),
        x=rng.randint(0, 315),
        y=rng.randint(0, 207),
        width=rng.randint(1, 316),
        height=rng.randint(1, 208),
        angle=rng.randint(-180, 180) if code else 0,
        index=rng.randint(0, 255),
        age=rng.randint(0, 255),
    )


def pixy2_packets(rng: random.Random, count: int) -> list[pixy2.Packet]:
    """``count`` replies as a Pixy2 sends them, most of them getBlocks answers."""
    out: list[pixy2.Packet] = []
    for _ in range(count):
        kind = rng.random()
        if kind < 0.6:
            out.append(pixy2.BlocksReply.from_blocks([pixy2_block(rng) for _ in range(rng.randint(0, 18))]))
        elif kind < 0.7:
            out.append(pixy2.VersionReply(0x2222, 3, 0, rng.randint(0, 99), "general"))
        elif kind < 0.8:
            out.append(pixy2.ResolutionReply(316, 208))
        elif kind < 0.9:
            out.append(pixy2.ResultReply(rng.randint(-10, 100)))
        else:
            out.append(pixy2.ErrorReply(rng.choice(list(pixy2.ErrorCode))))
    return out


def pixy1_block(rng: random.Random) -> Block:
    """A block a Pixy 1 could send (320x200 frame)."""
    code = rng.random() < 0.2
    return Block(
        signature=colour_code(rng) if code else rng.randint(1, 7),
        x=rng.randint(0, 319),
        y=rng.randint(0, 199),
        width=rng.randint(0, 320),
        height=rng.randint(1, 200),
        angle=rng.randint(-180, 180) if code else 0,
    )


def pixy1_frames(rng: random.Random, count: int) -> list[list[Block]]:
    """``count`` frames of 1..8 blocks each."""
    return [[pixy1_block(rng) for _ in range(rng.randint(1, 8))] for _ in range(count)]


#: Sync words the corruption inserts: Pixy2 replies' (with a random type and length after it) and Pixy 1's.
SYNCS = (b"\xaf\xc1", b"\x55\xaa", b"\xaa\x55", b"\x56\xaa", b"\xaa\x56")


def corrupt(rng: random.Random, data: bytes, edits: int) -> tuple[bytes, np.ndarray]:
    """``data`` with ``edits`` random edits, and which original bytes each edit touched.

    An edit is a bit flip, a dropped byte, an inserted random byte, or an
    inserted sync word (for Pixy2's, with a random type and length after
    it). An insertion between bytes i-1 and i counts as touching both.
    """
    touched = np.zeros(len(data) + 1, bool)
    places = sorted(rng.randrange(len(data)) for _ in range(edits))
    out = bytearray()
    last = 0
    for i in places:
        out += data[last:i]
        last = i
        how = rng.random()
        touched[i] = True
        if how < 0.3:  # flip one bit
            out.append(data[i] ^ (1 << rng.randrange(8)))
            last = i + 1
        elif how < 0.5:  # drop the byte
            last = i + 1
        else:
            touched[max(0, i - 1)] = True
            if how < 0.7:
                out.append(rng.randrange(256))
            else:
                sync = rng.choice(SYNCS)
                out += sync + (bytes((rng.randrange(256), rng.randrange(256))) if sync == b"\xaf\xc1" else b"")
    out += data[last:]
    return bytes(out), touched


def feed_chunks(make: Callable[[], Any], data: bytes, rng: random.Random, largest: int = 64) -> tuple[list[Any], Any]:
    """A new decoder fed ``data`` in random chunks of 1..``largest`` bytes, then closed."""
    decoder = make()
    out: list[Any] = []
    i = 0
    while i < len(data):
        size = rng.randint(1, largest)
        out += decoder.feed(data[i : i + size])
        i += size
    out += decoder.close()
    return out, decoder.stats


def in_order(wanted: list[Any], got: list[Any]) -> int:
    """How many of ``wanted`` are missing from ``got``, matched in order."""
    missing = 0
    it = iter(got)
    for item in wanted:
        for candidate in it:
            if candidate == item:
                break
        else:
            missing += 1
            it = iter(())
    return missing


@dataclass
class Tally:
    """What a corrupted-stream campaign found (the invariants want every "must be 0" at 0)."""

    rounds: int = 0
    bytes_fed: int = 0
    sent: int = 0
    intact: int = 0
    recovered: int = 0  # intact packets or frames that came out
    intact_lost: int = 0  # must be 0
    false_units: int = 0  # packets or frames out that were never sent (damage the checks cannot see)
    bogus_blocks: int = 0  # blocks outside the protocol's ranges: must be 0
    chunking_mismatches: int = 0  # must be 0
    implausible: int = 0  # what the range checks dropped
    checksum_errors: int = 0
    extra: dict[str, int] = field(default_factory=dict)

    def add(self, other: Tally) -> None:
        for name in ("rounds", "bytes_fed", "sent", "intact", "recovered", "intact_lost", "false_units"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        for name in ("bogus_blocks", "chunking_mismatches", "implausible", "checksum_errors"):
            setattr(self, name, getattr(self, name) + getattr(other, name))

    @property
    def ok(self) -> bool:
        return not (self.intact_lost or self.bogus_blocks or self.chunking_mismatches)


def pixy2_round(seed: int, packets: int = 300, edits_per_packet: float = 0.1, chunked: bool = False) -> Tally:
    """One Pixy2 corrupted-stream round; ``chunked`` also feeds it in random chunks and compares."""
    rng = random.Random(seed)
    sent = pixy2_packets(rng, packets)
    parts = [pixy2.encode(p) for p in sent]
    data = b"".join(parts)
    mutated, touched = corrupt(rng, data, max(1, round(packets * edits_per_packet)))
    got, stats = feed_chunks(pixy2.Parser, mutated, rng, largest=len(mutated) + 1)  # whole
    tally = Tally(rounds=1, bytes_fed=len(mutated), sent=len(sent))
    intact = []
    start = 0
    for packet, part in zip(sent, parts, strict=True):
        if not touched[start : start + len(part)].any():
            intact.append(packet)
        start += len(part)
    # Packets compared by their bytes: BlocksReply equality compares Blocks, which is slow in bulk.
    got_bytes = [pixy2.encode(p) for p in got]
    tally.intact = len(intact)
    tally.intact_lost = in_order([pixy2.encode(p) for p in intact], got_bytes)
    tally.recovered = tally.intact - tally.intact_lost
    sent_bytes = set(parts)
    tally.false_units = sum(1 for b in got_bytes if b not in sent_bytes)
    for packet in got:
        if isinstance(packet, pixy2.BlocksReply) and len(packet):
            wire = np.frombuffer(pixy2.encode(packet)[6:], pixy2.BLOCKS_WIRE_DTYPE)
            tally.bogus_blocks += int((~pixy2.block_fields_ok(wire)).sum())
    tally.implausible, tally.checksum_errors = stats.implausible, stats.checksum_errors
    if chunked:
        for largest in (1, 64):
            again, other = feed_chunks(pixy2.Parser, mutated, rng, largest)
            tally.chunking_mismatches += int(again != got or other != stats)
    return tally


def _key(block: Block) -> tuple[int, ...]:
    return (block.signature, block.x, block.y, block.width, block.height, block.angle)


def pixy1_round(seed: int, frames: int = 300, edits_per_frame: float = 0.1, chunked: bool = False) -> Tally:
    """One Pixy 1 corrupted-stream round on a random link; ``chunked`` also compares chunked feeding."""
    rng = random.Random(seed)
    link = rng.choice(pixy1.WIRES)
    sent = pixy1_frames(rng, frames)
    idle = b"\x00\x00"
    parts = [pixy1.encode_frame(blocks, link) + idle for blocks in sent]
    data = idle + b"".join(parts)
    mutated, touched = corrupt(rng, data, max(1, round(frames * edits_per_frame)))

    def make() -> pixy1.Decoder:
        return pixy1.Decoder(link)

    got, stats = feed_chunks(make, mutated, rng, largest=len(mutated) + 1)
    blocks_got = [list(frame.blocks) for frame in got]
    tally = Tally(rounds=1, bytes_fed=len(mutated), sent=len(sent))
    intact = []
    start = len(idle)
    for blocks, part in zip(sent, parts, strict=True):
        # The frame, the idle word before it and the one after it (where its end is seen).
        if not touched[start - len(idle) : start + len(part)].any():
            intact.append(blocks)
        start += len(part)
    tally.intact = len(intact)
    tally.intact_lost = in_order(intact, blocks_got)
    tally.recovered = tally.intact - tally.intact_lost
    sent_blocks = {_key(b) for blocks in sent for b in blocks}
    checker = make()
    for blocks in blocks_got:
        tally.bogus_blocks += sum(1 for b in blocks if not checker.block_ok(b))
        tally.false_units += int(not all(_key(b) in sent_blocks for b in blocks))
    tally.implausible, tally.checksum_errors = stats.implausible, stats.checksum_errors
    if chunked:
        for largest in (1, 64):
            again, other = feed_chunks(make, mutated, rng, largest)
            tally.chunking_mismatches += int(again != got or other != stats)
    return tally


# --------------------------------------------------------------------------- endless input and garbage commands


def resident_mb() -> float:
    """This process's resident memory in MB (Linux /proc; elsewhere the peak, from getrusage)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except OSError:
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3


def endless_frame(megabytes: float, chunk: int = 4096) -> tuple[int, int, int, int, float, float]:
    """Feed "55 aa" and then valid blocks for ``megabytes`` MB without a frame end.

    Returns bytes fed, frames out, the largest frame, frames split, and
    resident memory (MB) before and after.
    """
    block = pixy1.encode_frame([Block(3, 10, 20, 5, 6)])[2:]
    piece = block * (chunk // len(block))
    decoder = pixy1.Decoder()
    before = resident_mb()
    fed, frames, largest = 2, 0, 0
    decoder.feed(b"\x55\xaa")
    while fed < megabytes * 1e6:
        for frame in decoder.feed(piece):
            frames += 1
            largest = max(largest, len(frame))
        fed += len(piece)
    after = resident_mb()
    return fed, frames, largest, decoder.stats.frames_split, before, after


def garbage_commands(seed: int, size: int) -> tuple[int, int]:
    """Random bytes through a CommandDecoder on each link: (commands made, syncs rejected)."""
    made = rejected = 0
    for k, link in enumerate(pixy1.WIRES):
        data = random.Random(seed * 3 + k).randbytes(size)
        decoder = pixy1.CommandDecoder(link)
        made += len(decoder.feed(data) + decoder.close())
        rejected += decoder.stats.rejected
    return made, rejected


# --------------------------------------------------------------------------- devices on ptys


@contextmanager
def pty() -> Iterator[tuple[int, str]]:
    """A pseudo-terminal: the master fd (the device side) and the slave's path (for pyserial)."""
    master, slave = os.openpty()
    try:
        yield master, os.ttyname(slave)
    finally:
        os.close(master)
        os.close(slave)


class Peer(threading.Thread):
    """The device side of a pty, in a thread: sends garbage, or answers a Pixy2Device with noise first."""

    def __init__(self, fd: int, mode: str, seed: int = 0) -> None:
        super().__init__(daemon=True)
        self.fd, self.mode = fd, mode
        self.rng = random.Random(seed)
        self.stop = threading.Event()
        self.device = Pixy2Device()
        self.parser = pixy2.Parser()

    def run(self) -> None:
        while not self.stop.is_set():
            ready, _, _ = select.select([self.fd], [], [], 0.005)
            data = os.read(self.fd, 4096) if ready else b""
            if self.mode == "garbage":
                self._write(self.rng.randbytes(self.rng.randint(1, 200)))  # about 20 KB/s, in bursts
            elif self.mode == "noisy":
                for packet in self.parser.feed(data) if data else []:
                    reply = self.device.handle(packet)
                    if reply is not None:
                        noise = self.rng.choice(
                            [b"\xaf\xc1\x31\xff", b"\xaf\xc1\x0f\x10\x00\x00", self.rng.randbytes(7)]
                        )
                        self._write(noise + pixy2.encode(reply))

    def _write(self, data: bytes) -> None:
        try:
            os.write(self.fd, data)
        except (BlockingIOError, OSError):
            pass


def fill(fd: int) -> int:
    """Write to ``fd`` until not one more byte fits (the other side does not read); the bytes written.

    The kernel moves a pty's bytes between its buffers in the background,
    so room can open up just after a write failed: the filling goes on
    until a pass after a short pause takes nothing.
    """
    blocking = os.get_blocking(fd)
    os.set_blocking(fd, False)
    total = 0
    try:
        while True:
            before = total
            for size in (4096, 64, 1):
                try:
                    while True:
                        total += os.write(fd, bytes(size))
                except BlockingIOError:
                    pass
            if total == before:
                return total
            time.sleep(0.02)
    finally:
        os.set_blocking(fd, blocking)


@dataclass
class CallTally:
    """Device calls in one scenario: how many, how they ended, the worst overrun past the timeout."""

    calls: int = 0
    timeouts: int = 0
    replies: int = 0
    other: dict[str, int] = field(default_factory=dict)
    max_overrun: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.other and self.max_overrun <= MARGIN


def _timed(tally: CallTally, call: Callable[[], Any], timeout: float) -> None:
    t0 = time.monotonic()
    try:
        call()
        tally.replies += 1
    except DeviceTimeout:
        tally.timeouts += 1
    except Exception as exc:  # counted: the invariant is "DeviceTimeout or a reply"
        name = type(exc).__name__
        tally.other[name] = tally.other.get(name, 0) + 1
    tally.calls += 1
    tally.max_overrun = max(tally.max_overrun, time.monotonic() - t0 - timeout)


def device_scenario(mode: str, calls: int, seed: int = 0, timeout: float = DEVICE_TIMEOUT) -> CallTally:
    """``calls`` client calls against a pty peer that is ``mode``: silent, garbage, stopped, noisy."""
    tally = CallTally()
    with pty() as (master, path):
        peer = Peer(master, mode, seed)
        if mode in ("garbage", "noisy"):
            peer.start()
        try:
            with Pixy2(SerialLink(path, 115200), timeout=timeout) as pixy:
                reader = Pixy1Reader(pixy.link, timeout=timeout)
                if mode == "stopped":
                    fill(pixy.link.serial.fd)  # type: ignore[attr-defined]
                # A Pixy 1 command has no answer: it can only time out where writes block.
                pixy1_calls = (
                    (reader.read_frame, lambda: reader.set_led(1, 2, 3)) if mode == "stopped" else (reader.read_frame,)
                )
                pixy2_calls: tuple[Callable[[], Any], ...] = (
                    pixy.get_version,
                    pixy.get_resolution,
                    lambda: pixy.get_blocks(),
                    lambda: pixy.set_led(4, 5, 6),
                )
                for i in range(calls):
                    if mode == "noisy":
                        peer.device.new_frame([Block(1, i % 316, 1, 2, 2)])
                        _timed(tally, pixy2_calls[i % len(pixy2_calls)], timeout)
                    else:
                        choices = pixy2_calls + pixy1_calls
                        _timed(tally, choices[i % len(choices)], timeout)
        finally:
            peer.stop.set()
            if peer.is_alive():
                peer.join(5)
    return tally


# --------------------------------------------------------------------------- the script


def _machine() -> str:
    return f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, {platform.system()}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=120.0, help="time for the whole soak (default 120)")
    parser.add_argument("--packets", type=int, default=3000, help="packets (frames) per corrupted round (3000)")
    parser.add_argument("--edits", type=float, default=0.1, help="edits per packet (frame) in a round (0.1)")
    parser.add_argument("--endless-mb", type=float, default=60.0, help="MB of one endless Pixy 1 frame (60)")
    parser.add_argument("--seed", type=int, default=0, help="first seed (0)")
    args = parser.parse_args(argv)
    budget = args.seconds
    print(f"# soak_wire: {_machine()}; --seconds {budget:g} --packets {args.packets} --edits {args.edits:g}")
    failed = False

    def campaign(name: str, run: Callable[..., Tally], share: float) -> None:
        nonlocal failed
        total, seed, t0 = Tally(), args.seed, time.monotonic()
        while time.monotonic() - t0 < share * budget or not total.rounds:
            total.add(run(seed, args.packets, args.edits, chunked=seed % 8 == 0))
            seed += 1
        failed |= not total.ok
        print(
            f"{name:8} {total.rounds} rounds, {total.bytes_fed / 1e6:.1f} MB fed, {total.sent} sent, "
            f"{total.intact} intact, {total.recovered} recovered, intact lost {total.intact_lost}, "
            f"false (undetectable) {total.false_units}, bogus blocks {total.bogus_blocks}, chunking mismatches "
            f"{total.chunking_mismatches}; {total.implausible} implausible dropped, "
            f"{total.checksum_errors} checksum errors ({time.monotonic() - t0:.0f} s)"
            + ("" if total.ok else "  FAILED")
        )

    campaign("pixy2", pixy2_round, 0.3)
    campaign("pixy1", pixy1_round, 0.3)

    t0 = time.monotonic()
    fed, frames, largest, split, before, after = endless_frame(args.endless_mb)
    bad = largest > pixy1.MAX_FRAME_BLOCKS or after - before > 20
    failed |= bad
    print(
        f"endless  {fed / 1e6:.1f} MB fed, {frames} frames out, largest {largest} blocks, {split} split; "
        f"resident memory {before:.0f} MB before, {after:.0f} MB after ({time.monotonic() - t0:.0f} s)"
        + ("  FAILED" if bad else "")
    )

    t0 = time.monotonic()
    made = rejected = size = 0
    seed = args.seed
    while time.monotonic() - t0 < 0.05 * budget or not size:
        m, r = garbage_commands(seed, 1_000_000)
        made, rejected, size, seed = made + m, rejected + r, size + 3_000_000, seed + 1
    print(
        f"commands {size / 1e6:.0f} MB of garbage over the three links: {made} commands made, "
        f"{rejected} syncs rejected ({time.monotonic() - t0:.0f} s)"
    )

    t0 = time.monotonic()
    worst = 0.0
    for mode in ("silent", "garbage", "stopped", "noisy"):
        tally, t1 = CallTally(), time.monotonic()
        seed = args.seed
        while time.monotonic() - t1 < 0.08 * budget or not tally.calls:
            part = device_scenario(mode, 20, seed)
            tally.calls, tally.timeouts, tally.replies = (
                tally.calls + part.calls,
                tally.timeouts + part.timeouts,
                tally.replies + part.replies,
            )
            for name, count in part.other.items():
                tally.other[name] = tally.other.get(name, 0) + count
            tally.max_overrun = max(tally.max_overrun, part.max_overrun)
            seed += 1
        bad = not tally.ok or (mode == "noisy" and tally.timeouts > 0) or (mode != "noisy" and tally.replies > 0)
        failed |= bad
        worst = max(worst, tally.max_overrun)
        print(
            f"devices  {mode:8} {tally.calls} calls (timeout {DEVICE_TIMEOUT:g} s): {tally.replies} replies, "
            f"{tally.timeouts} DeviceTimeout, other {tally.other or 0}; max overrun {tally.max_overrun * 1000:.0f} ms"
            + ("  FAILED" if bad else "")
        )
    print(f"# done in {time.monotonic() - t0:.0f} s of device calls; worst overrun {worst * 1000:.0f} ms")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
