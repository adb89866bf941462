"""Tests for pyxy.protocol.pixy1: the Pixy 1 object stream and host commands.

Every stream is fed three ways (whole, one byte at a time, in random chunks)
and with trailing data; round trips run for every link; the fuzz tests check
"frames or nothing, never an exception, never a block that was not on the
wire, never quadratic time".
"""

from __future__ import annotations

import doctest
import itertools
import random
import struct
import time
from collections.abc import Sequence

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import feeding
from pyxy import Block, Blocks
from pyxy.errors import ParameterError, ProtocolError, PyxyError
from pyxy.protocol import _pixy1_commands, pixy1
from pyxy.protocol.pixy1 import (
    WIRES,
    CommandDecoder,
    Decoder,
    Frame,
    SetBrightness,
    SetLED,
    SetServos,
    decode,
    decode_commands,
    encode_command,
    encode_frame,
)

# The spec's real UART capture (Pixy forum): frame start, one colour-code block.
CAPTURE = bytes.fromhex("55 aa 56 aa 51 03 e3 00 11 01 aa 00 19 00 08 00 92 00")
CAPTURE_BLOCK = Block(signature=0o343, x=273, y=170, width=25, height=8, angle=146)


def three_ways(link: str, data: bytes) -> tuple[list[Frame], pixy1.DecoderStats]:
    """Decode whole, byte by byte and in uneven chunks; all three must agree, frames and stats."""
    return feeding.three_ways(lambda: Decoder(link), data, [3, 1, 7, 2, 16, 5])


def blocks_of(frames: Sequence[Frame]) -> list[list[Block]]:
    return [list(frame.blocks) for frame in frames]


# --------------------------------------------------------------------------- strategies

normal_blocks = st.builds(
    Block,
    signature=st.integers(1, 7),
    x=st.integers(0, 319),
    y=st.integers(0, 199),
    width=st.integers(1, 320),
    height=st.integers(1, 200),
)
colour_code_signatures = st.lists(st.integers(1, 7), min_size=2, max_size=5).map(
    lambda digits: int("".join(map(str, digits)), 8)
)
colour_code_blocks = st.builds(
    Block,
    signature=colour_code_signatures,
    x=st.integers(0, 319),
    y=st.integers(0, 199),
    width=st.integers(1, 320),
    height=st.integers(1, 200),
    angle=st.integers(-180, 180),
)
# Pixy's own value ranges (320x200 frame, angles -180..180): what a real Pixy sends.
wire_blocks = st.one_of(normal_blocks, colour_code_blocks)
frames_strategy = st.lists(st.lists(wire_blocks, min_size=1, max_size=8), min_size=1, max_size=6)
links = st.sampled_from(WIRES)


def stream(link: str, frames: Sequence[Sequence[Block]], idle_words: Sequence[int] = ()) -> bytes:
    """Frames back to back, with ``idle_words[i]`` zero words after frame i."""
    parts = []
    for i, blocks in enumerate(frames):
        parts.append(encode_frame(blocks, link))
        parts.append(b"\0\0" * (idle_words[i] if i < len(idle_words) else 0))
    return b"".join(parts)


# --------------------------------------------------------------------------- the real capture


def test_docstring_examples() -> None:
    assert doctest.testmod(pixy1).failed == 0
    assert doctest.testmod(_pixy1_commands).failed == 0


@pytest.mark.parametrize("trailing", [b"", b"\0\0", b"\0\0" * 5, bytes.fromhex("55 aa 55 aa 07")])
def test_real_capture_decodes_to_the_spec_values(trailing: bytes) -> None:
    frames, stats = three_ways("uart", CAPTURE + trailing)
    assert frames == [Frame.from_blocks([CAPTURE_BLOCK])]
    block = frames[0].blocks[0]
    assert oct(block.signature) == "0o343"
    assert (block.x, block.y, block.width, block.height, block.angle) == (273, 170, 25, 8, 146)
    assert block.area is None
    assert block.index is None
    assert 227 + 273 + 170 + 25 + 8 + 146 == 0x351 == struct.unpack_from("<H", CAPTURE, 4)[0]
    assert stats.checksum_errors == 0
    assert stats.bytes_skipped == (5 if trailing.startswith(b"\x55") else 0)  # a cut-off frame at the end


def test_real_capture_is_what_encode_frame_sends() -> None:
    assert encode_frame([CAPTURE_BLOCK], "uart") == CAPTURE
    assert encode_frame([CAPTURE_BLOCK], "i2c") == CAPTURE
    swapped = b"".join(CAPTURE[i : i + 2][::-1] for i in range(0, len(CAPTURE), 2))
    assert encode_frame([CAPTURE_BLOCK], "spi") == swapped
    assert decode(swapped, "spi") == [Frame.from_blocks([CAPTURE_BLOCK])]


def test_a_frame_is_reported_as_soon_as_its_end_is_seen() -> None:
    decoder = Decoder("uart")
    assert decoder.feed(CAPTURE) == []  # the next word could be another block
    assert decoder.feed(b"\0") == []
    assert decoder.feed(b"\0") == [Frame.from_blocks([CAPTURE_BLOCK])]  # UART's idle word ends it
    assert decoder.close() == []
    assert decoder.stats.idle_bytes == 2


# --------------------------------------------------------------------------- encoding


def test_encode_frame_words_and_checksums() -> None:
    data = encode_frame([Block(1, 100, 50, 20, 10), Block(0o12, 5, 6, 7, 8, angle=-90)], "uart")
    words = struct.unpack("<16H", data[:32])[:16]
    assert words[:2] == (0xAA55, 0xAA55)  # frame start, then the first block's sync
    assert words[2] == 1 + 100 + 50 + 20 + 10
    assert words[3:8] == (1, 100, 50, 20, 10)
    assert words[8] == 0xAA56  # a colour-code block
    assert words[9] == (0o12 + 5 + 6 + 7 + 8 - 90) & 0xFFFF
    assert struct.unpack_from("<h", data, 30)[0] == -90
    assert encode_frame([], "uart") == b""  # Pixy sends nothing for an empty frame


def test_encode_frame_takes_pipeline_blocks() -> None:
    pipeline_blocks = Blocks.from_blocks([Block(2, 10, 20, 5, 6, area=25, cx=10.0, cy=20.0)])
    frames = decode(encode_frame(pipeline_blocks, "spi"), "spi")
    assert list(frames[0].blocks) == [Block(2, 10, 20, 5, 6)]  # area and centroid are not on the wire


@pytest.mark.parametrize(
    ("block", "words"),
    [
        (Block(0, 1, 1, 1, 1), "signature"),
        (Block(1, -1, 1, 1, 1), "x"),
        (Block(1, 1, 65536, 1, 1), "y"),
        (Block(1, 1, 1, 1, 1, angle=10), "angle"),
        (Block(0o12, 1, 1, 1, 1, angle=40000), "angle"),
        (Block(1, 1, 1, 1.5, 1), "width"),  # type: ignore[arg-type]
    ],
)
def test_encode_frame_rejects_what_the_wire_cannot_carry(block: Block, words: str) -> None:
    with pytest.raises(ProtocolError, match=words) as info:
        encode_frame([block])
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, PyxyError)


def test_bad_arguments() -> None:
    with pytest.raises(ParameterError, match="link"):
        Decoder("usb")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="link"):
        encode_frame([], "can")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="blocks\\[0\\]"):
        encode_frame([(1, 2, 3, 4, 5)])  # type: ignore[list-item]
    decoder = Decoder()
    decoder.close()
    assert decoder.close() == []
    with pytest.raises(ProtocolError, match="close"):
        decoder.feed(b"\0")


def test_decoder_options_are_checked() -> None:
    for bad in (0, -1, 1.5, True, None):
        with pytest.raises(ParameterError, match="max_blocks"):
            Decoder(max_blocks=bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="frame_size"):
        Decoder(frame_size=(320, 0))


def test_feed_takes_bytes_like_objects_only() -> None:
    # Decoder.feed(5) used to feed five zero bytes; a numpy array raised AttributeError.
    for make in (Decoder, CommandDecoder):
        for bad in (5, "55aa", [0x55, 0xAA], np.zeros(2, np.uint16), None):
            with pytest.raises(TypeError, match="data") as info:
                make().feed(bad)  # type: ignore[arg-type]
            assert isinstance(info.value, PyxyError)
    for good in (np.frombuffer(CAPTURE, np.uint8), memoryview(CAPTURE), bytearray(CAPTURE), CAPTURE):
        decoder = Decoder()
        assert decoder.feed(b"\0") + decoder.feed(good) + decoder.close() == [Frame.from_blocks([CAPTURE_BLOCK])]
        assert decode_commands(np.frombuffer(encode_command(SetLED(1, 2, 3)), np.uint8)) == [SetLED(1, 2, 3)]


def _raw_block(link: str, signature: int, x: int, y: int, width: int, height: int, angle: int | None = None) -> bytes:
    # A block with a matching checksum, whatever its fields (encode_frame checks only that they fit a word).
    order = "<" if link != "spi" else ">"
    fields = [signature, x, y, width, height] + ([] if angle is None else [angle & 0xFFFF])
    sync = pixy1.Word.PIXY_START_WORD if angle is None else pixy1.Word.PIXY_START_WORD_CC
    return struct.pack(f"{order}{2 + len(fields)}H", sync, sum(fields) & 0xFFFF, *fields)


@pytest.mark.parametrize(
    ("fields", "why"),
    [
        ((1, 12900, 40, 7680, 3), "x: damage the checksum let through"),
        ((0, 1, 1, 1, 1), "signature 0"),
        ((8, 1, 1, 1, 1), "signature 8 in a normal block"),
        ((1, 1, 1, 1, 1, 0), "a normal signature in a colour-code block"),
        ((0o10, 1, 1, 1, 1, 0), "0o10 is no colour code"),
        ((0o123456, 1, 1, 1, 1, 0), "six members"),
        ((0o12, 1, 1, 1, 1, 181), "angle"),
        ((0o12, 1, 1, 1, 1, -181), "angle"),
        ((1, 320, 1, 1, 1), "x"),
        ((1, 1, 200, 1, 1), "y"),
        ((1, 1, 1, 321, 1), "width"),
        ((1, 1, 1, 1, 0), "height 0"),
        ((1, 1, 1, 1, 201), "height"),
    ],
)
@pytest.mark.parametrize("link", ["uart", "spi"])
def test_implausible_blocks_are_dropped_and_counted(link: str, fields: tuple[int, ...], why: str) -> None:
    # Issue 15, item 2: the checksum is a plain sum; every field is checked against Pixy's ranges.
    good = [Block(1, 319, 199, 0, 200), Block(0o77777, 0, 0, 320, 1, angle=-180)]  # every field at its limit
    start = encode_frame([Block(1, 1, 1, 1, 1)], link)[:2]  # the frame-start word
    data = start + encode_frame(good, link)[2:16] + _raw_block(link, *fields) + encode_frame(good, link)[16:]
    decoded, stats = three_ways(link, data + b"\0\0")
    assert blocks_of(decoded) == [good], why
    assert decoded[0].dropped_blocks == 1
    assert (stats.implausible, stats.checksum_errors, stats.blocks) == (1, 0, 2)
    if "colour-code block" not in why:  # a Block does not say which sync it came with
        assert not Decoder(link).block_ok(Block(*fields))  # type: ignore[arg-type]
    assert all(Decoder(link).block_ok(block) for block in good)
    if why in ("x", "y", "width", "height"):  # a decoder told of a larger frame takes them
        (frame,) = decode(data + b"\0\0", link, frame_size=(1000, 1000))  # type: ignore[arg-type]
        assert len(frame) == 3


def test_an_endless_frame_is_split_at_the_most_blocks_a_pixy_sends() -> None:
    # Issue 15, item 3: "55 aa" then valid blocks that never end grew memory without bound.
    block = encode_frame([Block(3, 10, 20, 5, 6)])[2:]
    decoder = Decoder()
    assert decoder.feed(b"\x55\xaa") == []
    sizes = []
    for _ in range(50):  # 50 chunks of 60 blocks: frames come out while the frame "goes on"
        sizes += [len(frame) for frame in decoder.feed(block * 60)]
    assert sizes == [pixy1.MAX_FRAME_BLOCKS] * (50 * 60 // pixy1.MAX_FRAME_BLOCKS - 1)
    assert decoder.stats.frames_split == len(sizes)
    assert sum(len(array) for array in decoder._carry) < pixy1.MAX_FRAME_BLOCKS  # what is held back
    assert [len(frame) for frame in decoder.close()] == [pixy1.MAX_FRAME_BLOCKS]
    # Any chunking splits at the same places; a smaller bound is an option.
    frames, stats = feeding.three_ways(lambda: Decoder(max_blocks=7), b"\x55\xaa" + block * 30, [3, 1, 40])
    assert [len(frame) for frame in frames] == [7, 7, 7, 7, 2]
    assert stats.frames_split == 4


def test_frame_api() -> None:
    frame = Frame.from_blocks([Block(3, 1, 2, 3, 4)], 2)
    assert len(frame) == 1
    assert frame.dropped_blocks == 2
    assert isinstance(frame.blocks, Blocks)
    assert frame.blocks[0] == Block(3, 1, 2, 3, 4)
    assert frame.array.flags.writeable is False
    assert frame == Frame.from_blocks([Block(3, 1, 2, 3, 4)], 2)
    assert frame != Frame.from_blocks([Block(3, 1, 2, 3, 4)])
    assert frame != "frame"
    assert "Block(signature=3" in repr(frame)
    assert "dropped_blocks=2" in repr(frame)


# --------------------------------------------------------------------------- round trips and chunking


@given(link=links, frames=frames_strategy, idle=st.lists(st.integers(0, 3), max_size=6))
def test_round_trip_every_link(link: str, frames: list[list[Block]], idle: list[int]) -> None:
    data = stream(link, frames, idle)
    decoded, stats = three_ways(link, data)
    assert blocks_of(decoded) == frames
    assert all(frame.dropped_blocks == 0 for frame in decoded)
    assert (stats.frames, stats.blocks) == (len(frames), sum(map(len, frames)))
    assert (stats.checksum_errors, stats.bytes_skipped, stats.resyncs) == (0, 0, 0)
    assert stats.idle_bytes == 2 * sum(idle[: len(frames)])


@given(link=links, frames=frames_strategy, cuts=st.lists(st.integers(0, 400), max_size=12))
def test_any_chunking_gives_the_same_frames_and_stats(link: str, frames: list[list[Block]], cuts: list[int]) -> None:
    data = stream(link, frames) + b"\x13\x57\xaa"  # some garbage too
    whole, decoder = feeding.feed(lambda: Decoder(link), data)
    points = sorted({min(c, len(data)) for c in cuts} | {0, len(data)})
    other = Decoder(link)
    chunked = []
    for a, b in itertools.pairwise(points):
        chunked += other.feed(data[a:b])
    chunked += other.close()
    assert chunked == whole
    assert other.stats == decoder.stats


@pytest.mark.parametrize("batch", [1, 2, 5])
def test_blocks_are_gathered_in_batches_of_whole_frames(batch: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(pixy1, "BATCH_BLOCKS", batch)
    rng = random.Random(batch)
    frames = [
        [Block(rng.randint(1, 7), rng.randint(0, 319), 5, 6, 7) for _ in range(rng.randint(1, 9))] for _ in range(40)
    ]
    decoded, stats = three_ways("spi", stream("spi", frames))
    assert blocks_of(decoded) == frames
    assert stats.blocks == sum(map(len, frames))


@pytest.mark.parametrize("link", WIRES)
def test_trailing_partial_frame_is_counted_not_reported(link: str) -> None:
    frames = [[Block(1, 10, 20, 30, 40)], [Block(0o21, 1, 2, 3, 4, angle=45), Block(5, 6, 7, 8, 9)]]
    data = stream(link, frames)
    partial = encode_frame([Block(2, 3, 4, 5, 6)], link)[:-3]
    decoded, stats = three_ways(link, data + partial)
    assert blocks_of(decoded) == frames
    assert stats.bytes_skipped + stats.idle_bytes == len(partial)  # zero bytes in it count as idle


# --------------------------------------------------------------------------- noise


garbage = st.binary(max_size=40).map(lambda b: b.replace(b"\xaa", b"\xab"))  # no byte that can form a sync


@given(link=links, frames=frames_strategy, before=garbage, between=st.lists(garbage, max_size=6), after=garbage)
def test_garbage_around_frames_loses_no_frame(
    link: str, frames: list[list[Block]], before: bytes, between: list[bytes], after: bytes
) -> None:
    parts = [before]
    for i, blocks in enumerate(frames):
        parts += [encode_frame(blocks, link), between[i] if i < len(between) else b""]
    data = b"".join(parts) + after
    decoded, stats = three_ways(link, data)
    assert blocks_of(decoded) == frames
    noise = before + b"".join(between[: len(frames)]) + after
    assert stats.bytes_skipped + stats.idle_bytes == len(noise)
    assert stats.idle_bytes == noise.count(0)


@pytest.mark.parametrize("link", WIRES)
def test_one_byte_out_of_step(link: str) -> None:
    frames = [[Block(1, 10, 20, 30, 40), Block(2, 1, 2, 3, 4)], [Block(7, 300, 190, 2, 2)]]
    for junk in (b"\x00", b"\xaa", b"\x55", b"\x56"):
        decoded, stats = three_ways(link, junk + stream(link, frames))
        assert blocks_of(decoded) == frames
        assert stats.bytes_skipped + stats.idle_bytes == 1


@pytest.mark.parametrize("link", WIRES)
def test_stray_start_word_before_a_frame(link: str) -> None:
    start = encode_frame([Block(1, 1, 1, 1, 1)], link)[:2]
    frames = [[Block(0o33, 1, 2, 3, 4, angle=-7)], [Block(3, 3, 3, 3, 3)]]
    decoded, stats = three_ways(link, start + stream(link, frames) + start)
    assert blocks_of(decoded) == frames
    assert stats.resyncs == 1
    assert stats.checksum_errors == 0


@pytest.mark.parametrize("link", WIRES)
def test_false_frame_start_resumes_at_the_next_byte(link: str) -> None:
    # A false frame start whose "block" would swallow the real frame that starts 4 bytes later.
    start = encode_frame([Block(1, 1, 1, 1, 1)], link)[:2]
    false = start + start + b"\x01\x02"
    real = [[Block(4, 100, 100, 10, 10), Block(5, 50, 50, 5, 5)]]
    decoded, stats = three_ways(link, false + stream(link, real))
    assert blocks_of(decoded) == real
    assert stats.checksum_errors == 1


@pytest.mark.parametrize("link", WIRES)
def test_corrupt_block_is_dropped_and_its_frame_goes_on(link: str) -> None:
    blocks = [Block(1, 10, 20, 30, 40), Block(2, 11, 21, 31, 41), Block(3, 12, 22, 32, 42)]
    data = bytearray(stream(link, [blocks, [Block(6, 1, 1, 1, 1)]]))
    data[2 + 14 + 6] ^= 0x10  # a field byte of the second block
    decoded, stats = three_ways(link, bytes(data))
    assert blocks_of(decoded) == [[blocks[0], blocks[2]], [Block(6, 1, 1, 1, 1)]]
    assert [frame.dropped_blocks for frame in decoded] == [1, 0]
    assert stats.checksum_errors == 1
    assert stats.bytes_skipped + stats.idle_bytes == 14


@pytest.mark.parametrize("link", WIRES)
def test_frame_whose_only_block_fails_is_not_reported(link: str) -> None:
    data = bytearray(stream(link, [[Block(1, 10, 20, 30, 40)], [Block(2, 2, 2, 2, 2)]]))
    data[5] ^= 0x01  # the first frame's checksum
    decoded, stats = three_ways(link, bytes(data))
    assert blocks_of(decoded) == [[Block(2, 2, 2, 2, 2)]]
    assert stats.checksum_errors == 1


@pytest.mark.parametrize("link", WIRES)
def test_a_new_frame_replaces_a_cut_off_one(link: str) -> None:
    # Pixy drops the rest of a frame when the next begins: a block cut short, then a frame start.
    first = stream(link, [[Block(1, 10, 20, 30, 40), Block(2, 1, 2, 3, 4)]])[:-6]
    second = [[Block(3, 5, 5, 5, 5)]]
    decoded, stats = three_ways(link, first + stream(link, second))
    assert blocks_of(decoded) == [[Block(1, 10, 20, 30, 40)], *second]
    assert stats.checksum_errors == 1


def test_signature_zero_is_not_a_block() -> None:
    zero = bytes.fromhex("55 aa 55 aa") + bytes(12)  # sums to its checksum, but Pixy never sends signature 0
    decoded, stats = three_ways("uart", zero + CAPTURE)
    assert decoded == [Frame.from_blocks([CAPTURE_BLOCK])]
    assert stats.checksum_errors == 0
    assert stats.resyncs >= 1


# --------------------------------------------------------------------------- fuzz


def encoded_blocks(frames: Sequence[Frame], link: str) -> list[bytes]:
    """Each reported block as it is on the wire: sync word, checksum, fields."""
    return [encode_frame([block], link)[2:] for frame in frames for block in frame.blocks]


def check_invariants(link: str, data: bytes) -> None:
    """Frames or nothing: no exception, every reported block was on the wire with a good checksum."""
    frames, stats = three_ways(link, data)
    wire = encoded_blocks(frames, link)
    assert all(block in data for block in wire)
    assert all(len(frame) > 0 for frame in frames)
    block_bytes = sum(map(len, wire))
    consumed = len(data) - stats.bytes_skipped - stats.idle_bytes - block_bytes
    assert 0 <= consumed <= 2 * len(frames)  # only frame-start words are left over
    assert (stats.frames, stats.blocks) == (len(frames), len(wire))


@given(link=links, data=st.binary(max_size=300))
def test_fuzz_random_bytes(link: str, data: bytes) -> None:
    check_invariants(link, data)


@given(link=links, data=st.lists(st.sampled_from(b"\x55\xaa\x56\x00\x01\x02"), max_size=300).map(bytes))
def test_fuzz_bytes_full_of_syncs(link: str, data: bytes) -> None:
    check_invariants(link, data)


@given(
    link=links,
    frames=frames_strategy,
    edits=st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255), st.sampled_from("xid")), max_size=8),
)
def test_fuzz_mutated_streams(link: str, frames: list[list[Block]], edits: list[tuple[int, int, str]]) -> None:
    data = bytearray(stream(link, frames))
    for where, value, how in edits:
        i = where % (len(data) + 1)
        if how == "x" and i < len(data):
            data[i] ^= value or 1
        elif how == "i":
            data.insert(i, value)
        elif i < len(data):
            del data[i]
    check_invariants(link, bytes(data))


def sync_floods(link: str, size: int) -> dict[str, bytes]:
    """Inputs that make the decoder reject a sync at nearly every position."""
    start, colour = encode_frame([Block(1, 1, 1, 1, 1)], link)[:2], encode_frame([Block(8, 1, 1, 1, 1)], link)[2:4]
    rng = random.Random(size)
    return {
        "random": rng.randbytes(size),
        "start words": start * (size // 2),
        "false frames": (start + start + b"\x01\x02") * (size // 6),
        "colour syncs": (start + start + colour) * (size // 6),
        "zeros": bytes(size),
    }


@pytest.mark.parametrize("link", ["uart", "spi"])
def test_time_is_linear_in_the_input(link: str) -> None:
    # Decoding 10x more garbage must take well under 30x as long (quadratic
    # would be 100x); best of three runs, sizes large enough to time.
    def best(data: bytes) -> float:
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            decode(data, link)  # type: ignore[arg-type]
            times.append(time.perf_counter() - t0)
        return min(times)

    small, large = sync_floods(link, 20_000), sync_floods(link, 200_000)
    for kind in small:
        assert best(large[kind]) < 30 * best(small[kind]) + 0.02, kind


def test_a_long_frame_fed_in_chunks_is_linear() -> None:
    # The blocks of a frame still open are kept per call and joined once, at its end.
    def seconds(count: int) -> float:
        data = encode_frame([Block(1 + i % 7, i % 320, i % 200, 3, 4) for i in range(count)]) + b"\0\0"
        t0 = time.perf_counter()
        frames, _ = feeding.feed(lambda: Decoder(max_blocks=count), data, [64])
        elapsed = time.perf_counter() - t0
        assert [len(frame) for frame in frames] == [count]
        return elapsed

    assert seconds(20_000) < 30 * seconds(2_000) + 0.02


def test_byte_by_byte_feeding_is_linear() -> None:
    small, large = sync_floods("uart", 3_000), sync_floods("uart", 30_000)
    for kind in ("false frames", "random"):
        t = []
        for data in (small[kind], large[kind]):
            t0 = time.perf_counter()
            feeding.feed(Decoder, data, [1])
            t.append(time.perf_counter() - t0)
        assert t[1] < 30 * t[0] + 0.02, kind


# --------------------------------------------------------------------------- host commands

commands = st.one_of(
    st.builds(SetServos, st.integers(0, 1000), st.integers(0, 1000)),
    st.builds(SetBrightness, st.integers(0, 255)),
    st.builds(SetLED, st.integers(0, 255), st.integers(0, 255), st.integers(0, 255)),
)


def test_encode_command_bytes() -> None:
    assert encode_command(SetServos(500, 1000)).hex(" ") == "00 ff f4 01 e8 03"
    assert encode_command(SetBrightness(7), "i2c").hex(" ") == "00 fe 07"
    assert encode_command(SetLED(1, 2, 3), "spi").hex(" ") == "5b 00 5b fd 5b 01 5b 02 5b 03"
    for bad in (lambda: SetServos(1001, 0), lambda: SetBrightness(256), lambda: SetLED(0, -1, 0)):
        with pytest.raises(ProtocolError):
            bad()  # refused when made, as every packet is
    with pytest.raises(TypeError):
        encode_command("led")  # type: ignore[arg-type]


@given(link=links, sent=st.lists(commands, max_size=8), idle=st.lists(st.integers(0, 3), max_size=8))
def test_commands_round_trip(link: str, sent: list[pixy1.Command], idle: list[int]) -> None:
    pad = b"\x5a\x00" if link == "spi" else b"\x00"
    data = b"".join(encode_command(c, link) + pad * (idle[i] if i < len(idle) else 0) for i, c in enumerate(sent))
    assert decode_commands(data, link) == sent  # type: ignore[arg-type]
    for size in (1, 3):
        decoder = CommandDecoder(link)  # type: ignore[arg-type]
        got = [c for i in range(0, len(data), size) for c in decoder.feed(data[i : i + size])] + decoder.close()
        assert got == sent
        assert decoder.stats.bytes_skipped == 0
        assert decoder.stats.commands == len(sent)


def test_commands_in_garbage() -> None:
    data = b"\x13\x00\xff\xff\xff\x00\x00" + encode_command(SetBrightness(9)) + b"\x00\xfd\x01"  # bad servo, cut LED
    decoder = CommandDecoder()
    assert decoder.feed(data) + decoder.close() == [SetBrightness(9)]
    assert decoder.stats.resyncs == 1
    assert decode_commands(b"\x00\xff\x00\x00\xfe\x05") == [SetBrightness(5)]  # a cut-off servo hid it
    assert decode_commands(b"\x00\xff\x00\xfe\x05") == []  # ... and without an idle byte, it is noise
    spi = b"\x5a\x00\x42" + encode_command(SetLED(9, 8, 7), "spi") + b"\x5b"
    decoder = CommandDecoder("spi")
    assert decoder.feed(spi) + decoder.close() == [SetLED(9, 8, 7)]
    assert decoder.stats.idle_bytes == 2
    assert decoder.stats.bytes_skipped == 2
    with pytest.raises(ProtocolError):
        decoder.feed(b"")


@given(link=links, data=st.binary(max_size=200))
def test_fuzz_commands(link: str, data: bytes) -> None:
    found = decode_commands(data, link)  # type: ignore[arg-type]
    assert all(encode_command(c, link) in data for c in found)  # type: ignore[arg-type]


@pytest.mark.parametrize("link", WIRES)
def test_garbage_makes_no_commands(link: str) -> None:
    # Issue 15, item 5: 100 KB of garbage used to decode as commands (2 in the
    # issue's run, 1 to 6 per seed here): they carry no checksum.
    for seed in range(3):
        data = random.Random(seed).randbytes(100_000)
        decoder = CommandDecoder(link)  # type: ignore[arg-type]
        assert decoder.feed(data) + decoder.close() == []
        assert decoder.stats.rejected == decoder.stats.resyncs
        assert decoder.stats.rejected > 0 or link == "spi"  # SPI garbage rarely holds even one 5b word pair


@given(
    link=links,
    sent=st.lists(commands, min_size=1, max_size=6),
    noise=st.lists(st.binary(max_size=12), min_size=6, max_size=6),
)
def test_commands_after_garbage_and_an_idle_byte_survive(
    link: str, sent: list[pixy1.Command], noise: list[bytes]
) -> None:
    # The framing rule costs nothing on a host line that idles between commands.
    idle = b"\x5a\x00" if link == "spi" else b"\x00"
    data = b"".join(n + idle + encode_command(c, link) for n, c in zip(noise, sent, strict=False))  # type: ignore[arg-type]
    got = decode_commands(data, link)  # type: ignore[arg-type]
    assert [c for c in got if c in sent] == sent


def test_the_old_names_of_wire_still_work_with_a_warning() -> None:
    with pytest.warns(DeprecationWarning, match="pixy1.Wire"):
        assert pixy1.Link is pixy1.Wire  # type: ignore[attr-defined]
    with pytest.warns(DeprecationWarning, match="WIRES"):
        assert pixy1.LINKS == ("uart", "i2c", "spi")  # type: ignore[attr-defined]
    with pytest.raises(AttributeError):
        pixy1.Nonesuch  # type: ignore[attr-defined]  # noqa: B018
