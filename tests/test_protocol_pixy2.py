"""Tests for pyxy.protocol.pixy2: every request and reply, the parser on clean and noisy lines.

Every stream is fed three ways (whole, one byte at a time, in uneven chunks)
and with trailing data; hypothesis round-trips every packet type with and
without checksums; the fuzz tests check "packets or nothing, never an
exception, never an invalid packet, never quadratic time".
"""

from __future__ import annotations

import doctest
import itertools
import random
import struct
import time
from collections.abc import Callable, Sequence

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import feeding
from pyxy import Block, Blocks
from pyxy.errors import ProtocolError, PyxyError
from pyxy.protocol import pixy2
from pyxy.protocol.pixy2 import (
    PACKETS,
    Barcode,
    BlocksReply,
    Branch,
    ChangeProg,
    ErrorCode,
    ErrorReply,
    FeaturesReply,
    GetBlocks,
    GetFeatures,
    GetRGB,
    Intersection,
    Packet,
    PacketType,
    Parser,
    ResultReply,
    SetServos,
    Vector,
    VersionReply,
    decode,
    encode,
)

# The spec's real capture: an I2C getBlocks reply from a public robot project.
CAPTURE = bytes.fromhex("af c1 21 0e 8b 02 01 00 80 00 4e 00 30 00 28 00 00 00 65 ff")
CAPTURE_BLOCK = Block(signature=1, x=128, y=78, width=48, height=40, angle=0, index=101, age=255)


def feed(data: bytes, sizes: Sequence[int] | None = None) -> tuple[list[Packet], Parser]:
    """Packets from a new parser fed ``data`` whole or in chunks of ``sizes`` (cycled), then closed."""
    return feeding.feed(Parser, data, sizes)


def three_ways(data: bytes) -> tuple[list[Packet], pixy2.ParserStats]:
    """Parse whole, byte by byte and in uneven chunks; all three must agree, packets and stats."""
    return feeding.three_ways(Parser, data, [5, 1, 2, 17, 3])


# --------------------------------------------------------------------------- strategies

u8, u16 = st.integers(0, 0xFF), st.integers(0, 0xFFFF)
i16 = st.integers(-0x8000, 0x7FFF)


def ascii_text(size: int) -> st.SearchStrategy[str]:
    return st.text(st.characters(min_codepoint=1, max_codepoint=127), max_size=size)


colour_codes = st.lists(st.integers(1, 7), min_size=2, max_size=5).map(lambda d: int("".join(map(str, d)), 8))
# Pixy2's ranges (316x208 frame, angles -180..180 on colour codes only): what a real Pixy2 sends.
plain_blocks = st.builds(
    Block, signature=st.integers(1, 7), x=st.integers(0, 315), y=st.integers(0, 207),
    width=st.integers(1, 316), height=st.integers(1, 208), index=u8, age=u8,
)  # fmt: skip
code_blocks = st.builds(
    Block, signature=colour_codes, x=st.integers(0, 315), y=st.integers(0, 207),
    width=st.integers(1, 316), height=st.integers(1, 208), angle=st.integers(-180, 180), index=u8, age=u8,
)  # fmt: skip
wire_blocks = st.one_of(plain_blocks, code_blocks)
features = st.builds(
    FeaturesReply,
    st.lists(st.builds(Vector, u8, u8, u8, u8, u8, u8), max_size=5).map(tuple),
    st.lists(
        st.builds(Intersection, u8, u8, st.lists(st.builds(Branch, u8, i16), max_size=6).map(tuple)), max_size=3
    ).map(tuple),
    st.lists(st.builds(Barcode, u8, u8, u8, u8), max_size=5).map(tuple),
)
packets = st.one_of(
    st.builds(ResultReply, st.integers(-(1 << 31), (1 << 31) - 1)),
    st.builds(ErrorReply, st.integers(-128, 127)),
    st.builds(ChangeProg, ascii_text(33)),
    st.just(pixy2.GetResolution()),
    st.builds(pixy2.ResolutionReply, u16, u16),
    st.just(pixy2.GetVersion()),
    st.builds(VersionReply, u16, u8, u8, u16, ascii_text(10)),
    st.builds(pixy2.SetCameraBrightness, u8),
    st.builds(SetServos, st.integers(0, 1000), st.integers(0, 1000)),
    st.builds(pixy2.SetLED, u8, u8, u8),
    st.builds(pixy2.SetLamp, u8, u8),
    st.just(pixy2.GetFPS()),
    st.builds(GetBlocks, u8, u8),
    st.lists(wire_blocks, max_size=18).map(BlocksReply.from_blocks),
    st.builds(GetFeatures, st.integers(0, 1), u8),
    features,
    st.builds(pixy2.SetMode, u8),
    st.builds(pixy2.SetVector, u8),
    st.builds(pixy2.SetNextTurn, i16),
    st.builds(pixy2.SetDefaultTurn, i16),
    st.just(pixy2.ReverseVector()),
    st.builds(GetRGB, u16, u16, st.booleans()),
)
filler = st.sampled_from([b"", b"\x00", b"\x01" * 3, b"\x01" * 8, b"\x00\x00"])


# --------------------------------------------------------------------------- the real capture


def test_docstring_examples() -> None:
    assert doctest.testmod(pixy2).failed == 0


@pytest.mark.parametrize("trailing", [b"", b"\x01\x01", b"\xaf", bytes.fromhex("af c1 21 0e 8b 02 01 00")])
def test_real_capture_decodes_to_the_spec_values(trailing: bytes) -> None:
    packets, stats = three_ways(CAPTURE + trailing)
    assert packets == [BlocksReply.from_blocks([CAPTURE_BLOCK])]
    reply = packets[0]
    assert isinstance(reply, BlocksReply)
    assert reply.TYPE == PacketType.CCC_RESPONSE_BLOCKS == 0x21
    block = reply.blocks[0]
    assert (block.signature, block.x, block.y, block.width, block.height) == (1, 128, 78, 48, 40)
    assert (block.angle, block.index, block.age) == (0, 101, 255)
    assert sum(CAPTURE[6:]) == 0x028B == struct.unpack_from("<H", CAPTURE, 4)[0]
    assert (stats.packets, stats.blocks, stats.checksum_errors) == (1, 1, 0)
    assert stats.bytes_skipped + stats.idle_bytes == len(trailing)


def test_real_capture_is_what_encode_sends() -> None:
    assert encode(BlocksReply.from_blocks([CAPTURE_BLOCK])) == CAPTURE


def test_capture_split_like_an_i2c_read() -> None:
    parser = Parser()
    assert parser.feed(CAPTURE[:6]) == []  # header first ...
    assert parser.feed(CAPTURE[6:]) == [BlocksReply.from_blocks([CAPTURE_BLOCK])]  # ... payload later


def test_spi_filler_and_doubled_sync_byte() -> None:
    reply = encode(ResultReply(60))
    data = b"\x01" * 8 + reply[:1] + reply + b"\x01" * 5 + CAPTURE[:1] + CAPTURE + b"\x01"
    packets, stats = three_ways(data)
    assert packets == [ResultReply(60), BlocksReply.from_blocks([CAPTURE_BLOCK])]
    assert stats.bytes_skipped == 0
    assert stats.idle_bytes == 8 + 1 + 5 + 1 + 1


# --------------------------------------------------------------------------- encoding


def test_exact_bytes() -> None:
    assert encode(GetBlocks(sigmap=1, max_blocks=2), checksum=False).hex(" ") == "ae c1 20 02 01 02"
    assert encode(GetBlocks()).hex(" ") == "af c1 20 02 fe 01 ff ff"
    assert encode(ErrorReply(ErrorCode.SER_ERROR_BUSY)).hex(" ") == "af c1 03 01 fe 00 fe"
    assert encode(SetServos(500, 1000), checksum=False).hex(" ") == "ae c1 12 04 f4 01 e8 03"
    assert encode(pixy2.SetNextTurn(-90), checksum=False).hex(" ") == "ae c1 3a 02 a6 ff"
    assert encode(GetRGB(10, 20, saturate=True), checksum=False).hex(" ") == "ae c1 70 05 0a 00 14 00 01"
    assert encode(pixy2.GetResolution(), checksum=False).hex(" ") == "ae c1 0c 01 00"
    assert encode(pixy2.GetVersion(), checksum=False).hex(" ") == "ae c1 0e 00"
    prog = encode(ChangeProg("line"), checksum=False)
    assert prog[:4] == bytes.fromhex("ae c1 02 21")
    assert prog[4:] == b"line".ljust(33, b"\0")
    version = encode(VersionReply(0x2222, 3, 0, 14, "general"))
    assert version[2:4] == bytes((0x0F, 16))
    assert version[-10:] == b"general\0\0\0"
    assert encode(FeaturesReply()) == bytes.fromhex("af c1 31 00 00 00")  # nothing tracked


def test_features_layout() -> None:
    reply = FeaturesReply(
        vectors=(Vector(1, 2, 3, 4, 5, 6),),
        intersections=(Intersection(7, 8, (Branch(9, -90), Branch(10, 45))),),
        barcodes=(Barcode(11, 12, 13, 14),),
    )
    payload = encode(reply)[6:]
    assert payload[:8] == bytes((1, 6, 1, 2, 3, 4, 5, 6))
    assert payload[8:10] == bytes((2, 28))
    assert payload[10:14] == bytes((7, 8, 2, 0))
    assert struct.unpack_from("<BBh", payload, 14) == (9, 0, -90)
    assert payload[38:] == bytes((4, 4, 11, 12, 13, 14))
    assert decode(encode(reply)) == [reply]


def test_every_request_and_reply_of_the_spec_table() -> None:
    spec = {0x01, 0x03, 0x02, 0x0C, 0x0D, 0x0E, 0x0F, 0x10, 0x12, 0x14, 0x16, 0x18, 0x20, 0x21, 0x30, 0x31}
    spec |= {0x36, 0x38, 0x3A, 0x3C, 0x3E, 0x70}
    assert set(PACKETS) == spec == {int(t) for t in PacketType}
    assert all(issubclass(cls, pixy2.Request) != issubclass(cls, pixy2.Reply) for cls in PACKETS.values())


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: SetServos(1001, 0), "pan"),
        (lambda: pixy2.SetLED(0, 256, 0), "green"),
        (lambda: ChangeProg("x" * 34), "33"),
        (lambda: ChangeProg("café"), "ASCII"),
        (lambda: VersionReply(1, 2, 3, 4, "x" * 11), "firmware_type"),
        (lambda: BlocksReply.from_blocks([Block(1, 1, 1, 1, 1)] * 19), "18"),
        (lambda: BlocksReply.from_blocks([Block(1, 1, 1, 1, 1, index=256)]), "index"),
        (lambda: BlocksReply.from_blocks([Block(3, 1, 1, 1, 1, angle=5)]), "angle 0"),
        (lambda: FeaturesReply(intersections=(Intersection(1, 1, tuple(Branch(0, 0) for _ in range(7))),)), "branches"),
        (lambda: FeaturesReply(vectors=tuple(Vector(0, 0, 0, 0, 0) for _ in range(43))), "253"),
        (lambda: GetFeatures(request=2), "request"),
        (lambda: GetRGB(1, 1, saturate=2), "saturate"),  # type: ignore[arg-type]
        (lambda: ResultReply(1 << 31), "value"),
        (lambda: GetBlocks(max_blocks=1000), "GetBlocks.max_blocks"),  # issue 17, item 4
        (lambda: GetBlocks(sigmap=-1), "sigmap"),
        (lambda: Vector(0, 0, 0, 300, 0), "Vector.y1"),
        (lambda: pixy2.Barcode(1, 2, 3, 256), "Barcode.code"),
        (lambda: Branch(1, 1 << 15), "Branch.angle"),
        (lambda: ErrorReply(-129), "code"),
        (lambda: SetServos(True, 0), "pan"),  # a bool is no position
    ],
)
def test_packets_that_the_wire_cannot_carry_are_refused_when_made(make: Callable[[], Packet], words: str) -> None:
    # As h11's events: a packet is checked when it is made, not later inside encode().
    with pytest.raises(ProtocolError, match=words) as info:
        make()
    assert isinstance(info.value, ValueError)


def test_blocks_reply_takes_blocks_as_its_repr_shows() -> None:
    # Issue 16, item 9: the repr said blocks=..., the constructor took only array=; encode failed late.
    blocks = Blocks.from_blocks([Block(1, 10, 20, 5, 6, index=3, age=4)])
    reply = BlocksReply.from_blocks(blocks)
    for made in (
        BlocksReply(blocks),
        BlocksReply(blocks=blocks),
        BlocksReply(list(blocks)),
        BlocksReply(array=blocks.array),
    ):
        assert made == reply
        assert decode(encode(made)) == [reply]
    assert repr(reply).startswith("BlocksReply(blocks=Blocks([")
    assert BlocksReply() == BlocksReply([])
    with pytest.raises(ProtocolError, match="18"):
        BlocksReply([Block(1, 1, 1, 1, 1)] * 19)


def test_parsed_packets_are_the_ones_made_from_their_fields() -> None:
    made = [
        GetBlocks(3, 4), ResultReply(-1), ErrorReply(ErrorCode.SER_ERROR_BUSY), ChangeProg("video"),
        VersionReply(1, 2, 3, 4, "general"), GetRGB(5, 6, saturate=False), pixy2.GetVersion(),
        FeaturesReply(vectors=(Vector(1, 2, 3, 4, 5, 6),), barcodes=(pixy2.Barcode(1, 2, 3, 4),)),
    ]  # fmt: skip
    parsed = decode(b"".join(encode(p) for p in made))
    assert parsed == made
    assert [type(p) for p in parsed] == [type(p) for p in made]


def test_encode_needs_a_packet() -> None:
    with pytest.raises(TypeError):
        encode(Block(1, 1, 1, 1, 1))  # type: ignore[arg-type]


def test_unknown_index_and_age_are_sent_as_zero() -> None:
    [reply] = decode(encode(BlocksReply.from_blocks([Block(0o34, 4, 5, 6, 7, angle=-45)])))
    assert isinstance(reply, BlocksReply)
    assert reply.blocks[0] == Block(0o34, 4, 5, 6, 7, angle=-45, index=0, age=0)


def test_error_codes_are_named_and_unknown_ones_kept() -> None:
    [busy, odd] = decode(encode(ErrorReply(-2)) + encode(ErrorReply(-7)))
    assert isinstance(busy, ErrorReply)
    assert busy.code is ErrorCode.SER_ERROR_BUSY
    assert isinstance(odd, ErrorReply)
    assert odd.code == -7
    assert not isinstance(odd.code, ErrorCode)


def test_blocks_reply_api() -> None:
    reply = BlocksReply.from_blocks([CAPTURE_BLOCK])
    assert len(reply) == 1
    assert isinstance(reply.blocks, Blocks)
    assert reply != BlocksReply.from_blocks([])
    assert "index=101" in repr(reply)


# --------------------------------------------------------------------------- round trips and chunking


@given(packet=packets, checksum=st.booleans())
def test_round_trip_every_packet(packet: Packet, checksum: bool) -> None:
    data = encode(packet, checksum=checksum)
    assert decode(data) == [packet]
    assert decode(encode(packet, checksum=checksum)) == decode(data)


@given(sent=st.lists(st.tuples(packets, st.booleans(), filler), max_size=8))
def test_round_trip_streams_any_chunking(sent: list[tuple[Packet, bool, bytes]]) -> None:
    data = b"".join(pad + encode(packet, checksum=checksum) for packet, checksum, pad in sent)
    decoded, stats = three_ways(data)
    assert decoded == [packet for packet, _, _ in sent]
    assert (stats.checksum_errors, stats.bytes_skipped, stats.resyncs) == (0, 0, 0)
    assert stats.idle_bytes == sum(len(pad) for _, _, pad in sent)
    assert stats.blocks == sum(len(p) for p, _, _ in sent if isinstance(p, BlocksReply))


@given(sent=st.lists(packets, min_size=1, max_size=5), cuts=st.lists(st.integers(0, 2000), max_size=10))
def test_any_split_points(sent: list[Packet], cuts: list[int]) -> None:
    data = b"".join(map(encode, sent)) + b"\xaf\xc1\x21"
    whole, parser = feed(data)
    points = sorted({min(c, len(data)) for c in cuts} | {0, len(data)})
    other = Parser()
    chunked = [p for a, b in itertools.pairwise(points) for p in other.feed(data[a:b])] + other.close()
    assert chunked == whole == sent
    assert other.stats == parser.stats


# --------------------------------------------------------------------------- noise

garbage = st.binary(max_size=40).map(lambda b: b.replace(b"\xc1", b"\xc2"))  # no byte that can complete a sync


@given(sent=st.lists(packets, min_size=1, max_size=6), noise=st.lists(garbage, min_size=7, max_size=7))
def test_garbage_around_packets_loses_no_packet(sent: list[Packet], noise: list[bytes]) -> None:
    data = b"".join(noise[i] + encode(p) for i, p in enumerate(sent)) + noise[-1]
    decoded, stats = three_ways(data)
    assert decoded == sent
    assert stats.resyncs == 0
    assert stats.bytes_skipped + stats.idle_bytes == sum(len(n) for n in noise[: len(sent)]) + len(noise[-1])


def test_bad_checksum_is_counted_and_the_next_packet_survives() -> None:
    bad = bytearray(CAPTURE)
    bad[10] ^= 0x04
    packets, stats = three_ways(bytes(bad) + encode(ResultReply(3)))
    assert packets == [ResultReply(3)]
    assert stats.checksum_errors == 1
    assert stats.resyncs == 1
    assert stats.bytes_skipped + stats.idle_bytes == len(CAPTURE)  # its 0x00 and 0x01 bytes count as idle


def test_false_header_resumes_at_the_next_byte() -> None:
    # A header claiming 252 bytes whose "payload" holds two real packets.
    real = encode(ResultReply(7)) + CAPTURE
    for tail in (b"", bytes(300)):
        packets, stats = three_ways(bytes.fromhex("af c1 21 fc 00 00") + real + tail)
        assert packets == [ResultReply(7), BlocksReply.from_blocks([CAPTURE_BLOCK])]
        assert stats.resyncs == 1
        assert stats.checksum_errors == (1 if tail else 0)  # at close(), a cut-off header is just dropped


@pytest.mark.parametrize(
    "header",
    [
        "af c1 99 00 00 00",  # unknown type
        "af c1 21 0d 00 00",  # blocks not a multiple of 14
        "ae c1 01 03",  # RESULT of 3 bytes
        "ae c1 12 04 e9 03 00 00",  # servo 1001: Pixy2 would not send this, nor a host
        "af c1 31 03 02 01 00 03 00 00",  # features: a TLV longer than the payload
        "af c1 31 02 08 00 08 00",  # features: unknown kind
        "af c1 31 07 02 01 02 03 04 07 00 13 00",  # intersections of 7 bytes
    ],
)
def test_rejected_headers(header: str) -> None:
    packets, stats = three_ways(bytes.fromhex(header) + CAPTURE)
    assert packets == [BlocksReply.from_blocks([CAPTURE_BLOCK])]
    assert stats.resyncs >= 1


def test_closed_parser() -> None:
    parser = Parser()
    assert parser.close() == []
    assert parser.close() == []
    with pytest.raises(ProtocolError, match="close"):
        parser.feed(CAPTURE)
    with pytest.raises(ProtocolError, match="close"):
        parser.flush()


ONE_BLOCK = encode(BlocksReply.from_blocks([Block(signature=1, x=100, y=50, width=40, height=30, index=3, age=12)]))


def test_a_damaged_reply_that_passes_the_checksum_is_dropped() -> None:
    # Issue 15, item 2: drop byte 9 and append an idle 0x00; the plain-sum
    # checksum still matches, and the parser used to report
    # signature=1, x=12900, height=0, angle=768.
    damaged = bytearray(ONE_BLOCK)
    del damaged[9]
    damaged += b"\x00"
    assert sum(damaged[6:]) & 0xFFFF == damaged[4] | damaged[5] << 8  # the checksum does not see it
    packets, stats = three_ways(bytes(damaged) + encode(ResultReply(5)))
    assert packets == [ResultReply(5)]
    assert (stats.implausible, stats.checksum_errors, stats.blocks) == (1, 0, 0)
    assert stats.resyncs == 1


@pytest.mark.parametrize(
    ("block", "why"),
    [
        (Block(0, 1, 1, 1, 1), "signature 0"),
        (Block(8, 1, 1, 1, 1, angle=0), "0o10 is no colour code"),
        (Block(0o123456, 1, 1, 1, 1), "six members"),
        (Block(0o12, 1, 1, 1, 1, angle=181), "angle"),
        (Block(0o12, 1, 1, 1, 1, angle=-181), "angle"),
        (Block(1, 316, 1, 1, 1), "x"),
        (Block(1, 1, 208, 1, 1), "y"),
        (Block(1, 1, 1, 0, 1), "width 0"),
        (Block(1, 1, 1, 317, 1), "width"),
        (Block(1, 1, 1, 1, 0), "height 0"),
        (Block(1, 1, 1, 1, 209), "height"),
    ],
)
def test_implausible_blocks_drop_their_reply(block: Block, why: str) -> None:
    good = Block(0o12, 315, 207, 316, 208, angle=-180, index=255, age=255)  # every field at its limit
    packets, stats = three_ways(encode(BlocksReply.from_blocks([good, block])) + CAPTURE)
    assert packets == [BlocksReply.from_blocks([CAPTURE_BLOCK])], why
    assert stats.implausible == 1
    # A parser told of a larger frame takes what lies inside it.
    if why in ("x", "y", "width", "height"):
        big = Parser(frame_size=(1000, 1000))
        assert len(big.feed(encode(BlocksReply.from_blocks([good, block])))) == 1


def test_frame_size_is_checked() -> None:
    for bad in ((0, 10), (10,), [316, 208], (316.0, 208), (True, 1)):
        with pytest.raises(PyxyError, match="frame_size"):
            Parser(frame_size=bad)  # type: ignore[arg-type]


def test_flush_searches_past_a_header_whose_payload_never_came() -> None:
    # Issue 15, item 1, the parser's half: "af c1 31 ff" claims 255 bytes of
    # line features, which would swallow the reply that follows; when the
    # line goes quiet, flush() takes the header for noise.
    parser = Parser()
    assert parser.feed(bytes.fromhex("af c1 31 ff") + ONE_BLOCK) == []
    assert parser.buffered == 4 + len(ONE_BLOCK)
    [reply] = parser.flush()
    assert isinstance(reply, BlocksReply)
    assert parser.buffered == 0
    assert parser.stats.resyncs == 1
    assert parser.flush() == []
    assert parser.feed(encode(ResultReply(1))) == [ResultReply(1)]  # feeding goes on


def test_damaged_types_name_what_failed_its_checksum() -> None:
    bad = bytearray(encode(ResultReply(1)))
    bad[-1] ^= 1
    parser = Parser()
    parser.feed(bytes(bad) + bytes.fromhex("af c1 99 01 00 00 00"))  # an unknown type is no damaged packet
    assert parser.damaged_types == {PacketType.PIXY_TYPE_RESPONSE_RESULT}


def test_feed_takes_bytes_like_objects_only() -> None:
    # feed(5) used to feed five zero bytes; a numpy array raised a broadcast error.
    for bad in (5, "af c1", [0xAF, 0xC1], np.zeros(3, np.uint16)):
        with pytest.raises(TypeError, match="data") as info:
            Parser().feed(bad)  # type: ignore[arg-type]
        assert isinstance(info.value, PyxyError)
    for good in (np.frombuffer(CAPTURE, np.uint8), memoryview(CAPTURE), bytearray(CAPTURE)):
        parser = Parser()
        assert parser.feed(b"\x01") + parser.feed(good) == [BlocksReply.from_blocks([CAPTURE_BLOCK])]


# --------------------------------------------------------------------------- fuzz


def check_invariants(data: bytes) -> None:
    """Packets or nothing: no exception; every packet is valid (encodes, and decodes back to itself)."""
    packets, stats = three_ways(data)
    for packet in packets:
        assert decode(encode(packet)) == [packet]
        assert decode(encode(packet, checksum=False)) == [packet]
        if isinstance(packet, BlocksReply):
            assert encode(packet)[6:] in data
            assert pixy2.block_fields_ok(np.frombuffer(encode(packet)[6:], pixy2.BLOCKS_WIRE_DTYPE)).all()
    assert stats.packets == len(packets)
    assert stats.bytes_skipped + stats.idle_bytes <= len(data)


@given(data=st.binary(max_size=300))
def test_fuzz_random_bytes(data: bytes) -> None:
    check_invariants(data)


@given(data=st.lists(st.sampled_from(b"\xae\xaf\xc1\x21\x01\x03\x00\x0e"), max_size=300).map(bytes))
def test_fuzz_bytes_full_of_syncs(data: bytes) -> None:
    check_invariants(data)


@given(
    sent=st.lists(packets, min_size=1, max_size=5),
    edits=st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255), st.sampled_from("xid")), max_size=6),
)
def test_fuzz_mutated_streams(sent: list[Packet], edits: list[tuple[int, int, str]]) -> None:
    data = bytearray(b"".join(encode(p, checksum=i % 2 == 0) for i, p in enumerate(sent)))
    for where, value, how in edits:
        i = where % (len(data) + 1)
        if how == "x" and i < len(data):
            data[i] ^= value or 1
        elif how == "i":
            data.insert(i, value)
        elif i < len(data):
            del data[i]
    check_invariants(bytes(data))


def floods(size: int) -> dict[str, bytes]:
    """Inputs that make the parser reject a sync at nearly every position."""
    rng = random.Random(size)
    return {
        "random": rng.randbytes(size),
        "sync bytes": b"\xc1" * size,
        "syncs": b"\xaf\xc1" * (size // 2),
        "long false headers": bytes.fromhex("af c1 21 fc") * (size // 4),
        "short false headers": bytes.fromhex("ae c1 01 04 00") * (size // 5),
        "filler": b"\x01" * size,
    }


def test_time_is_linear_in_the_input() -> None:
    # 10x more garbage must take well under 30x as long (quadratic: 100x); best of three.
    def best(data: bytes) -> float:
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            decode(data)
            times.append(time.perf_counter() - t0)
        return min(times)

    small, large = floods(10_000), floods(100_000)
    for kind in small:
        assert best(large[kind]) < 30 * best(small[kind]) + 0.02, kind


def test_byte_by_byte_feeding_is_linear() -> None:
    small, large = floods(2_000), floods(20_000)
    for kind in ("long false headers", "random"):
        t = []
        for data in (small[kind], large[kind]):
            t0 = time.perf_counter()
            feed(data, [1])
            t.append(time.perf_counter() - t0)
        assert t[1] < 30 * t[0] + 0.02, kind
