"""Tests for pyxy.protocol.chirp: the spec's bytes, round trips, and streams cut, corrupted and padded.

Every stream is fed three ways (whole, one byte at a time, in uneven
chunks); hypothesis round-trips every value type and message type; the fuzz
tests check "messages or Malformed reports, never an exception, never a
message that was not sent, bounded memory".
"""

from __future__ import annotations

import doctest
import random
import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import feeding
from pyxy.errors import ParameterTypeError, ProtocolError, PyxyError
from pyxy.protocol import _chirp_values, chirp, pixy2
from pyxy.protocol.chirp import (
    Answer,
    Array,
    Call,
    Decoder,
    Float,
    Int,
    Malformed,
    MessageType,
    Response,
    Session,
    Stale,
    String,
    TypeCode,
    XData,
    decode_message,
    decode_values,
    encode_message,
    encode_values,
)

UNEVEN = [1, 5, 64, 3, 200, 2, 7]


def hexbytes(text: str) -> bytes:
    return bytes.fromhex(text.replace("..", ""))


def test_doctests() -> None:
    for module in (chirp, _chirp_values):
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert result.failed == 0, module.__name__


# --------------------------------------------------------------------------- the spec's bytes (§3.5)

INIT = hexbytes("55 55 AA AA  A1 00  00 00  06 00 00 00  02 02 40 00  01 00")
INIT_RESPONSE = hexbytes("55 55 AA AA  61 00  00 00  06 00 00 00  00 00 00 00  01 00")
ENUMERATE = hexbytes("55 55 AA AA  A0 00  00 00  10 00 00 00  A1 73 65 72 5F 70 61 63 6B 65 74 00  02 02 FF FF")
ENUMERATE_RESPONSE = hexbytes("55 55 AA AA  60 00  00 00  04 00 00 00  46 00 00 00")
CALL_VERSION = hexbytes("55 55 AA AA  80 00  46 00  08 00 00 00  01 0E  81 81  00 00 00 00")
VERSION_RESPONSE = hexbytes(
    "55 55 AA AA  40 00  FF FF  1C 00 00 00  00 00 00 00  01 0F  81 81  10 00 00 00"
    "00 23 03 00 12 00 67 65 6E 65 72 61 6C 00 00 00"
)


def padded(message: bytes) -> bytes:
    return message + bytes(max(0, 64 - len(message)))


def test_worked_example_calls_byte_for_byte() -> None:
    assert encode_message(chirp.init_call(64, False)) == padded(INIT)
    assert encode_message(chirp.enumerate_call("ser_packet")) == padded(ENUMERATE)
    args = chirp.ser_packet_args(pixy2.encode(pixy2.GetVersion(), checksum=False))
    assert encode_message(Call(70, args)) == padded(CALL_VERSION)
    assert len(encode_message(chirp.init_call())) == chirp.CHUNK_SIZE


def test_worked_example_responses_decode() -> None:
    assert decode_message(INIT_RESPONSE) == Response(0, (chirp.int8(0),), MessageType.INIT_RESPONSE, 0)
    assert decode_message(ENUMERATE_RESPONSE) == Response(70, (), MessageType.ENUMERATE_RESPONSE, 0)
    response = decode_message(VERSION_RESPONSE)
    assert isinstance(response, Response)
    assert response.result == 0
    assert response.proc == -1
    reply = pixy2.decode(chirp.ser_packet_reply(response))
    assert reply == [pixy2.VersionReply(0x2300, 3, 0, 18, "general")]
    # and the device side of it, byte for byte
    device = Response(0, (chirp.int8(0x0F), chirp.ints8(response.values[1].data)), proc=-1)  # type: ignore[union-attr]
    assert encode_message(device, pad=False) == VERSION_RESPONSE


def test_a_whole_session_through_the_stream_decoder() -> None:
    host = INIT + ENUMERATE + CALL_VERSION
    device = b"".join(padded(m) for m in (INIT_RESPONSE, ENUMERATE_RESPONSE, VERSION_RESPONSE))
    messages, stats = feeding.three_ways(Decoder, b"".join(padded(m) for m in (INIT, ENUMERATE, CALL_VERSION)), UNEVEN)
    assert [m.type for m in messages] == [MessageType.INIT, MessageType.ENUMERATE, MessageType.CALL]
    assert stats.bytes_skipped == 0
    assert stats.filler_bytes == 3 * 64 - len(host)
    messages, stats = feeding.three_ways(Decoder, device, UNEVEN)
    assert [m.result for m in messages] == [0, 70, 0]
    assert (stats.messages, stats.bytes_skipped, stats.resyncs) == (3, 0, 0)


def test_long_message_is_64_bytes_then_the_rest() -> None:
    # A 316x208 frame: length 65756, the first read 64 bytes, then exactly 65704.
    pixels = bytes(range(256)) * (316 * 208 // 256) + bytes(316 * 208 % 256)
    response = Response(
        0,
        (chirp.type_hint("BA81"), chirp.hinted(chirp.int8(1)), chirp.int16(316), chirp.int16(208), chirp.ints8(pixels)),
    )
    wire = encode_message(response)
    assert len(wire) == 12 + 65756
    assert chirp.message_size(65756) - 64 == 65704
    assert wire[16:40] == hexbytes("64 64 64 64 42 41 38 31  41 01  02 02 3C 01  02 02 D0 00  81 81 C0 00 01 00")
    assert wire[40:] == pixels
    frame = chirp.parse_frame(decode_message(wire))  # type: ignore[arg-type]
    assert (frame.width, frame.height, frame.fourcc, frame.flags) == (316, 208, "BA81", 1)
    assert frame.pixels.tobytes() == pixels
    (message,), _ = feeding.three_ways(Decoder, wire, [1000, 7, 64])
    assert message == response


def test_frame_without_hints_as_pixy1_sends_a_plain_host() -> None:
    pixels = bytes(range(20))
    response = Response(0, (chirp.int16(5), chirp.int16(4), chirp.ints8(pixels)))
    frame = chirp.parse_frame(response)
    assert frame.fourcc is None
    assert frame.flags is None
    assert frame.pixels.shape == (4, 5)
    assert frame.pixels[1, 0] == 5


@pytest.mark.parametrize(
    "values",
    [
        (),
        (chirp.int16(5), chirp.int16(4), chirp.ints8(bytes(19))),  # count != w*h
        (chirp.int16(5), chirp.int16(4)),
        (chirp.int8(5), chirp.int16(4), chirp.ints8(bytes(20))),
        (chirp.int16(5), chirp.int16(4), chirp.ints16([0] * 20)),
        (chirp.int16(0), chirp.int16(4), chirp.ints8(b"")),
    ],
)
def test_bad_frames_are_protocol_errors(values: tuple[chirp.Value, ...]) -> None:
    with pytest.raises(ProtocolError, match="frame"):
        chirp.parse_frame(Response(0, values))


def test_frame_call_arguments() -> None:
    call = Call(50, chirp.frame_args(*chirp.PIXY2_FRAME))
    assert encode_message(call, pad=False)[12:] == hexbytes("01 21  02 02 00 00  02 02 00 00  02 02 3C 01  02 02 D0 00")
    with pytest.raises(ProtocolError, match="width"):
        chirp.frame_args(0x21, 0, 0, 70000, 208)


# --------------------------------------------------------------------------- value layout (§3.2, §7.2)


@pytest.mark.parametrize(
    ("value", "start", "wire"),
    [
        (chirp.int16(0x1234), 14, "02 02 34 12"),
        (chirp.int16(0x1234), 21, "02 34 12"),
        (chirp.int32(0x01020304), 16, "04 04 04 04 04 03 02 01"),
        (chirp.ints8(bytes(range(16))), 18, "81 81 10 00 00 00" + bytes(range(16)).hex()),
        (chirp.string("ab"), 13, "a1 61 62 00"),
        (chirp.hinted(chirp.string("hi")), 12, "e1 68 69 00"),
        (chirp.float32(3.5), 0, "14 14 14 14 00 00 60 40"),
        (chirp.type_hint("BA81"), 16, "64 64 64 64 42 41 38 31"),
        (chirp.ints16([1, 2]), 13, "82 82 82 02 00 00 00 01 00 02 00"),
    ],
)
def test_value_layout(value: chirp.Value, start: int, wire: str) -> None:
    assert encode_values([value], start) == bytes.fromhex(wire)
    assert decode_values(bytes.fromhex(wire), start) == (value,)


@pytest.mark.parametrize(
    ("values", "blob"),
    [
        ([chirp.int8(0x54)], "01 54"),
        ([chirp.int16(100)], "02 02 64 00"),
        ([chirp.int32(3700)], "04 ?? ?? 04 74 0E 00 00"),
        ([chirp.int32(19200)], "04 ?? ?? 04 00 4B 00 00"),
        ([chirp.float32(3.5)], "14 ?? ?? 14 00 00 60 40"),
        ([chirp.string("")], "A1 00"),
        ([chirp.ints8(bytes(range(32)))], "81 ?? ?? 81 20 00 00 00 " + bytes(range(32)).hex(" ")),
        ([chirp.int16(3), chirp.int16(0), chirp.int16(20)], "02 02 03 00 02 02 00 00 02 02 14 00"),
    ],
)
def test_parameter_blobs(values: list[chirp.Value], blob: str) -> None:
    # "??" is padding: upstream leaves old bytes there, pyxy writes the type code; a reader ignores it.
    encoded = chirp.encode_blob(values)
    expected = bytes.fromhex(blob.replace("??", "00"))
    mask = [b != "??" for b in blob.split()]
    assert len(encoded) == len(expected)
    assert all(e == x for e, x, m in zip(encoded, expected, mask, strict=True) if m)
    assert chirp.decode_blob(encoded) == tuple(values)
    junk_padding = bytes(0xEE if not m else e for e, m in zip(expected, mask, strict=True))
    assert chirp.decode_blob(junk_padding) == tuple(values)


def test_integers_are_unsigned_on_the_wire_and_signed_on_request() -> None:
    assert chirp.int8(-1) == chirp.int8(255)
    assert chirp.int8(-1).signed == -1
    assert chirp.int16(-1).value == 0xFFFF
    assert chirp.int32(-(1 << 31)).signed == -(1 << 31)
    assert chirp.ints16([-1, 2]).to_numpy(signed=True).tolist() == [-1, 2]
    assert chirp.ints16([-1, 2]).to_numpy().tolist() == [0xFFFF, 2]


def test_eight_byte_alignment_both_readings() -> None:
    # The spec (§3.2, §9) is unsure how a receiver aligns 8-byte values in a call.
    array = chirp.floats64([1.5])
    sender = encode_values([array], 12, align8="sender")  # count at 16, data at the absolute multiple of 8: 24
    receiver = encode_values([array], 12, align8="receiver")  # data at 12 + a multiple of 8: 20
    assert len(sender) == 20
    assert len(receiver) == 16
    assert struct.unpack_from("<d", sender, 12)[0] == 1.5
    assert struct.unpack_from("<d", receiver, 8)[0] == 1.5
    assert decode_values(sender, 12, align8="sender") == (array,)
    assert decode_values(receiver, 12, align8="receiver") == (array,)
    # a response's receiver counts from 8, which is a multiple of 8: the readings agree there
    response = Response(0, (chirp.int8(1), array))
    assert decode_message(encode_message(response), align8="receiver") == response
    # a FLT64 scalar is decoded, never sent
    assert decode_values(bytes([0x18] * 8) + struct.pack("<d", 2.0), 12, align8="receiver") == (
        Float(TypeCode.FLT64, 2.0),
    )
    with pytest.raises(ProtocolError, match="FLT64"):
        encode_values([Float(TypeCode.FLT64, 1.0)], 12)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: chirp.int8(256), "INT8"),
        (lambda: chirp.int16(-32769), "INT16"),
        (lambda: Int(TypeCode.STRING, 1), "code"),
        (lambda: Int(TypeCode.INT8, 1.5), "value"),
        (lambda: chirp.int8(True), "value"),
        (lambda: chirp.string("a\0b"), "NUL"),
        (lambda: chirp.string("\u20ac"), "Latin-1"),
        (lambda: String(b"x"), "text"),  # type: ignore[arg-type]
        (lambda: Array(TypeCode.INTS16, b"\x00"), "2-byte"),
        (lambda: Array(TypeCode.INT8, b""), "code"),
        (lambda: chirp.ints8([300]), "INTS8"),
        (lambda: chirp.ints16([[1, 2]]), "flat"),
        (lambda: chirp.floats32([1e300]), "float32"),
        (lambda: chirp.float32(1e300), "float32"),
        (lambda: chirp.type_hint("BA8"), "fourcc"),
        (lambda: encode_message(Call(40000)), "Call.proc"),
        (lambda: encode_message(Response(1 << 31)), "Response.result"),
        (lambda: encode_message(Call(1, tuple(chirp.ints8(b"") for _ in range(6)))), "slots"),
        (lambda: encode_message(Call(1, (b"raw",))), "Chirp values"),  # type: ignore[arg-type]
        (lambda: encode_message(b"raw"), "message"),  # type: ignore[arg-type]
        (lambda: Decoder(max_length=0), "max_length"),
        (lambda: chirp.ser_packet_args(b"\xaf\xc1\x0e\x05"), "payload"),
        (lambda: chirp.ser_packet_args(b"\x00\x00\x0e\x00"), "sync"),
        (lambda: chirp.ser_packet_reply(Response(0, (chirp.int8(1),))), "ser_packet"),
    ],
)
def test_misuse_is_a_protocol_error_naming_the_field(make: object, match: str) -> None:
    with pytest.raises(ProtocolError, match=match) as info:
        make()  # type: ignore[operator]
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, PyxyError)


def test_feed_takes_bytes_like_only() -> None:
    with pytest.raises(ParameterTypeError):
        Decoder().feed(5)  # type: ignore[arg-type]
    decoder = Decoder()
    assert decoder.feed(np.frombuffer(padded(INIT_RESPONSE), np.uint8)) != []
    decoder.close()
    with pytest.raises(ProtocolError, match="close"):
        decoder.feed(b"")


# --------------------------------------------------------------------------- hypothesis round trips


def _ints(code: int) -> st.SearchStrategy[Int]:
    bits = 8 * (code & 0x0F)
    return st.integers(-(1 << (bits - 1)), (1 << bits) - 1).map(lambda v: Int(code, v))


_float32s = st.floats(width=32, allow_nan=False)
values_strategy: st.SearchStrategy[chirp.Value] = st.one_of(
    *[_ints(c) for c in (0x01, 0x02, 0x04, 0x41, 0x42, 0x44, 0x64)],
    _float32s.map(chirp.float32),
    _float32s.map(lambda v: Float(TypeCode.HFLT32, v)),
    st.text(st.characters(min_codepoint=1, max_codepoint=255), max_size=20).map(chirp.string),
    st.text(st.characters(min_codepoint=1, max_codepoint=255), max_size=5).map(lambda t: String(t, True)),
    st.binary(max_size=70).map(chirp.ints8),
    st.lists(st.integers(0, 0xFFFF), max_size=10).map(chirp.ints16),
    st.lists(st.integers(-(1 << 31), (1 << 31) - 1), max_size=10).map(chirp.ints32),
    st.lists(_float32s, max_size=5).map(chirp.floats32),
    st.lists(st.floats(allow_nan=False), max_size=3).map(chirp.floats64),
    st.binary(max_size=8).map(lambda b: Array(TypeCode.HINTS8, b)),
)


def _bounded(values: list[chirp.Value], limit: int) -> tuple[chirp.Value, ...]:
    out: list[chirp.Value] = []
    for v in values:
        if chirp.slots([*out, v]) > limit:
            break
        out.append(v)
    return tuple(out)


messages_strategy: st.SearchStrategy[chirp.Message] = st.one_of(
    st.builds(
        lambda proc, vals, kind: Call(proc, _bounded(vals, 10), kind),
        st.integers(-0x8000, 0x7FFF),
        st.lists(values_strategy, max_size=6),
        st.sampled_from([MessageType.CALL, MessageType.INIT, MessageType.ENUMERATE, MessageType.ENUMERATE_INFO]),
    ),
    st.builds(
        lambda result, vals, kind, proc: Response(result, _bounded(vals, 9), kind, proc),
        st.integers(-(1 << 31), (1 << 31) - 1),
        st.lists(values_strategy, max_size=6),
        st.sampled_from([0x40, 0x60, 0x61, 0x62]).map(MessageType),
        st.integers(-0x8000, 0x7FFF),
    ),
    st.builds(lambda vals: XData(_bounded(vals, 10)), st.lists(values_strategy, max_size=6)),
)


@given(st.lists(values_strategy, max_size=8), st.integers(0, 40), st.sampled_from(["sender", "receiver"]))
def test_values_round_trip(values: list[chirp.Value], start: int, align8: chirp.Align8) -> None:
    wire = encode_values(values, start, align8=align8)
    assert decode_values(wire, start, align8=align8) == tuple(values)


@given(st.lists(messages_strategy, min_size=1, max_size=4), st.lists(st.integers(1, 90), min_size=1, max_size=4))
def test_messages_round_trip_through_the_stream(messages: list[chirp.Message], sizes: list[int]) -> None:
    wire = b"".join(encode_message(m) for m in messages)
    for message in messages:
        assert decode_message(encode_message(message)) == message
        assert decode_message(encode_message(message, pad=False)) == message
    whole, stats = feeding.three_ways(Decoder, wire, sizes)
    assert whole == messages
    assert stats.bytes_skipped == 0
    assert stats.resyncs == 0


# --------------------------------------------------------------------------- damaged streams


def test_garbage_before_between_and_after_is_skipped() -> None:
    one = encode_message(Response(5, (chirp.string("ok"),)))
    two = encode_message(XData((chirp.type_hint("CCB2"), chirp.ints16([1, 2, 3, 4, 5]))))
    wire = b"\x00\xff\x55\x55\xaa" + one + b"garbage" + two + b"\x55\x55\xaa"
    messages, stats = feeding.three_ways(Decoder, wire, UNEVEN)
    assert messages == [decode_message(one), decode_message(two)]
    assert stats.bytes_skipped == 5 + 7 + 3
    assert messages[1].fourcc == "CCB2"  # type: ignore[union-attr]


def test_filler_is_not_searched_even_if_it_holds_an_old_start_code() -> None:
    # Upstream leaves old buffer contents in the filler: here a whole old message.
    short = encode_message(Response(0), pad=False)
    old = encode_message(Response(99, (chirp.int8(1),)), pad=False)
    wire = short + old + bytes(64 - len(short) - len(old)) + padded(ENUMERATE_RESPONSE)
    messages, stats = feeding.three_ways(Decoder, wire, UNEVEN)
    assert [m.result for m in messages] == [0, 70]
    assert stats.filler_bytes == 64 - len(short) + 64 - len(ENUMERATE_RESPONSE)


def test_flush_forgets_filler_a_peer_did_not_send() -> None:
    decoder = Decoder()
    assert len(decoder.feed(ENUMERATE_RESPONSE)) == 1  # no filler came
    assert decoder.flush() == []
    assert len(decoder.feed(ENUMERATE_RESPONSE)) == 1


def test_unknown_type_and_absurd_length_are_searched_past() -> None:
    real = padded(ENUMERATE_RESPONSE)
    bad_type = b"\x55\x55\xaa\xaa\x33\x00\x00\x00\x04\x00\x00\x00"
    too_long = b"\x55\x55\xaa\xaa\x40\x00\x00\x00\xff\xff\xff\x7f"
    too_short = b"\x55\x55\xaa\xaa\x40\x00\x00\x00\x02\x00\x00\x00"
    messages, stats = feeding.three_ways(Decoder, bad_type + too_long + too_short + real, UNEVEN)
    assert [m.result for m in messages] == [70]
    assert stats.resyncs == 3
    assert stats.bytes_skipped == 36


def test_a_false_header_waiting_for_its_payload_gives_up_at_flush() -> None:
    decoder = Decoder()
    false = b"\x55\x55\xaa\xaa\x18\x00\x00\x00\x00\x01\x00\x00"  # XDATA claiming 256 bytes
    assert decoder.feed(false + padded(ENUMERATE_RESPONSE)) == []
    assert decoder.buffered == len(false) + 64
    (message,) = decoder.flush()
    assert message.result == 70  # type: ignore[union-attr]
    assert decoder.stats.resyncs == 1


def test_malformed_values_are_reported_and_what_they_cover_is_found() -> None:
    inner = padded(ENUMERATE_RESPONSE)
    # an XDATA whose first value has an unknown type, covering a real response
    header = struct.pack("<IBBhI", chirp.START_CODE, 0x18, 0, 0, 1 + len(inner))
    wire = header + b"\x07" + inner
    messages, stats = feeding.three_ways(Decoder, wire, UNEVEN)
    assert isinstance(messages[0], Malformed)
    assert "unknown value type" in messages[0].reason
    assert messages[1] == decode_message(inner)
    assert stats.malformed == 1
    with pytest.raises(ProtocolError, match="unknown value type"):
        decode_message(wire)


@pytest.mark.parametrize(
    ("payload", "reason"),
    [
        ("a1 61 62", "NUL"),
        ("04 04 04", "past the end"),
        ("81 81 81 81 ff 00 00 00", "more than the message holds"),
        ("81", "count"),
        ("00", "unknown"),
        ("88 88 00 00 00 00", "unknown"),  # the array bit with no real size
        ("01 00" * 11, "slots"),
    ],
)
def test_malformed_payloads(payload: str, reason: str) -> None:
    body = bytes.fromhex(payload)
    wire = struct.pack("<IBBhI", chirp.START_CODE, 0x80, 0, 3, len(body)) + body
    with pytest.raises(ProtocolError, match=reason):
        decode_message(wire)
    (report,) = Decoder().feed(padded(wire))
    assert isinstance(report, Malformed)
    assert reason in report.reason or reason == "unknown"


def test_truncated_messages_give_nothing_bogus() -> None:
    wire = encode_message(Response(0, (chirp.int8(0x0F), chirp.ints8(bytes(100)))))
    for cut in range(len(wire)):
        decoder = Decoder()
        out = decoder.feed(wire[:cut]) + decoder.close()
        if cut >= 12 + 4 + 2 + 6 + 100:
            assert out == [decode_message(wire)]
        else:
            assert out == []
        with pytest.raises(ProtocolError, match="bytes"):
            decode_message(wire[:cut])


def test_bytes_of_every_value_flipped_never_raise() -> None:
    rng = random.Random(19)
    message = encode_message(
        Response(0, (chirp.type_hint("BA81"), chirp.int16(4), chirp.int16(2), chirp.ints8(bytes(8)), chirp.string("x")))
    )
    for _ in range(400):
        damaged = bytearray(message)
        for _ in range(rng.randint(1, 4)):
            damaged[rng.randrange(len(damaged))] = rng.randrange(256)
        decoder = Decoder()
        out = decoder.feed(bytes(damaged)) + decoder.close()
        for item in out:
            assert isinstance(item, (Response, Call, XData, Malformed))


def test_fuzz_random_bytes_bounded_and_chunk_independent() -> None:
    rng = random.Random(7)
    good = encode_message(Response(1, (chirp.int8(2),)))
    for trial in range(30):
        parts = []
        for _ in range(40):
            r = rng.random()
            if r < 0.2:
                parts.append(good)
            elif r < 0.3:
                parts.append(chirp._START + bytes(rng.randrange(256) for _ in range(rng.randint(0, 20))))
            else:
                parts.append(bytes(rng.randrange(256) for _ in range(rng.randint(1, 50))))
        wire = b"".join(parts)
        decoder = Decoder(max_length=4096)
        peak = 0
        for i in range(0, len(wire), 13):
            decoder.feed(wire[i : i + 13])
            peak = max(peak, decoder.buffered)
        decoder.close()
        assert peak <= 12 + 4096 + 13
        whole, stats = feeding.three_ways(lambda: Decoder(max_length=4096), wire, [trial + 1, 3])
        # nothing lost, nothing bogus (a false header needs a known type and a length <= 4096)
        assert whole == [decode_message(good)] * parts.count(good)
        assert stats.bytes_skipped + stats.filler_bytes + (12 + 6) * stats.messages == len(wire)


def test_endless_garbage_keeps_the_buffer_small() -> None:
    decoder = Decoder()
    chunk = bytes(range(256)) * 64
    for _ in range(20):
        assert decoder.feed(chunk) == []
        assert decoder.buffered <= 3
    assert decoder.stats.bytes_skipped >= 20 * len(chunk) - 3


# --------------------------------------------------------------------------- the session


def test_session_caches_procedure_ids_and_matches_answers() -> None:
    session = Session()
    assert session.init() == padded(INIT)
    (event,) = session.receive_data(padded(INIT_RESPONSE))
    assert isinstance(event, Answer)
    assert event.call.type == MessageType.INIT
    assert session.pending is None
    assert session.enumerate("ser_packet") == padded(ENUMERATE)
    session.receive_data(padded(ENUMERATE_RESPONSE))
    assert session.procs == {"ser_packet": 70}
    wire = session.call("ser_packet", *chirp.ser_packet_args(b"\xae\xc1\x0e\x00"))
    assert wire == padded(CALL_VERSION)
    (event,) = session.receive_data(padded(VERSION_RESPONSE))
    assert isinstance(event, Answer)
    assert event.call.proc == 70
    assert chirp.ser_packet_reply(event.response)[:4] == b"\xae\xc1\x0f\x10"


def test_session_unknown_names_stale_answers_and_misuse() -> None:
    session = Session(hint_interest=True)
    assert session.init()[16:18] == b"\x01\x01"
    session.abandon()
    # the late INIT answer, then a response with nothing outstanding
    (event,) = session.receive_data(padded(INIT_RESPONSE))
    assert isinstance(event, Stale)
    session.enumerate("nope")
    with pytest.raises(ProtocolError, match="outstanding"):
        session.enumerate("other")
    # a response of another type (a late CALL answer) is not ENUMERATE's answer
    events = session.receive_data(padded(VERSION_RESPONSE) + encode_message(Response(-1, (), MessageType(0x60), 0)))
    assert [type(e) for e in events] == [Stale, Answer]
    assert session.procs == {"nope": -1}
    with pytest.raises(ProtocolError, match="no procedure 'nope'"):
        session.call("nope")
    with pytest.raises(ProtocolError, match="not enumerated"):
        session.call("cam_getFrame")
    with pytest.raises(ProtocolError, match="name"):
        session.enumerate("")
    xdata = encode_message(XData((chirp.type_hint("CCB2"),)))
    assert session.receive_data(xdata) == [decode_message(xdata)]
    session.call(5)
    assert session.pending == Call(5)


def test_next_read_size_follows_the_transfers() -> None:
    decoder = Decoder()
    assert decoder.next_read_size == 64
    wire = encode_message(Response(0, (chirp.ints8(bytes(1000)),)))
    decoder.feed(wire[:64])
    assert decoder.next_read_size == len(wire) - 64
    decoder.feed(wire[64:100])
    assert decoder.next_read_size == len(wire) - 100
    assert len(decoder.feed(wire[100:])) == 1
    assert decoder.next_read_size == 64
    short = encode_message(Response(0))
    decoder.feed(short[:20])  # a byte stream split inside the filler
    assert decoder.next_read_size == 44
