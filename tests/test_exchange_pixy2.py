"""The Pixy2 host exchange's rules, driven without a link, threads or a clock.

Each test plays a camera with a script: every request sent gets the next
answer, a list of ``(delay, bytes)`` that arrive that many seconds after the
request went out. A small driver (``drive``) does what ``pyxy.devices.Pixy2``
does with the events, on a clock that moves only when an event says to wait,
so a 1 s timeout costs nothing and every instant is exact.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pyxy import Block
from pyxy.devices.exchange import (
    INTER_BYTE_TIMEOUT,
    RETRY_PAUSE,
    Done,
    Event,
    Failed,
    Pause,
    Pixy2Exchange,
    Receive,
    Send,
    expected_reply,
)
from pyxy.errors import DeviceError, DeviceTimeout, ParameterError, ProtocolError, PyxyError
from pyxy.protocol import pixy2 as p2

Answer = Sequence[tuple[float, bytes]]

VERSION = p2.encode(p2.VersionReply(0x2222, 3, 0, 18, "general"))
RESOLUTION = p2.encode(p2.ResolutionReply(316, 208))
BUSY = p2.encode(p2.ErrorReply(p2.ErrorCode.SER_ERROR_BUSY))
CHANGING = p2.encode(p2.ErrorReply(p2.ErrorCode.SER_ERROR_PROG_CHANGING))
BLOCKS = [Block(signature=1, x=100, y=50, width=40, height=30, index=3, age=12)]


def result(value: int) -> bytes:
    return p2.encode(p2.ResultReply(value))


def now(data: bytes) -> Answer:
    """An answer that arrives with the request."""
    return [(0.0, data)]


def corrupt(data: bytes) -> bytes:
    damaged = bytearray(data)
    damaged[-1] ^= 0xFF
    return bytes(damaged)


@dataclass
class Run:
    """What one call did: its outcome, every event in order, the requests sent and when."""

    outcome: Done | Failed
    events: list[Event] = field(default_factory=list)
    sent: list[tuple[float, bytes]] = field(default_factory=list)
    end: float = 0.0

    @property
    def reply(self) -> p2.Reply:
        assert isinstance(self.outcome, Done), self.outcome
        return self.outcome.reply

    @property
    def error(self) -> DeviceError | DeviceTimeout:
        assert isinstance(self.outcome, Failed), self.outcome
        return self.outcome.error


def drive(
    exchange: Pixy2Exchange,
    request: p2.Request,
    answers: Sequence[Answer],
    *,
    timeout: float = 1.0,
    start: float = 100.0,
    chunk: int | None = None,
    refuse_writes: bool = False,
) -> Run:
    """Run one call against scripted answers (each request takes the next; none left: silence)."""
    script = list(answers)
    incoming: list[tuple[float, bytes]] = []  # (arrival time, bytes), in order
    t = start
    exchange.start(request, now=t, timeout=timeout)
    run = Run(Done(p2.ResultReply(0)))
    for _ in range(100_000):
        event = exchange.next_event(t)
        run.events.append(event)
        if isinstance(event, Send):
            assert t < event.deadline
            if refuse_writes:
                t = event.deadline
                exchange.send_failed("the other side stopped reading")
                continue
            run.sent.append((t, event.data))
            exchange.sent()
            for delay, data in script.pop(0) if script else []:
                pieces = [data[i : i + chunk] for i in range(0, len(data), chunk)] if chunk else [data]
                incoming += [(t + delay, piece) for piece in pieces]
        elif isinstance(event, Receive):
            assert event.until >= t
            if incoming and incoming[0][0] <= event.until:
                arrival, data = incoming.pop(0)
                t = max(t, arrival)
                exchange.receive_data(data)
            else:
                t = event.until
        elif isinstance(event, Pause):
            assert event.until > t
            t = event.until
        else:
            run.outcome, run.end = event, t
            assert not exchange.in_call
            return run
    raise AssertionError("the exchange did not end the call")


@pytest.fixture
def exchange() -> Pixy2Exchange:
    return Pixy2Exchange()


# --------------------------------------------------------------------------- replies


@pytest.mark.parametrize(
    ("request_", "reply"),
    [
        (p2.GetVersion(), p2.VersionReply(0x2222, 3, 0, 18, "general")),
        (p2.GetResolution(), p2.ResolutionReply(316, 208)),
        (p2.GetFPS(), p2.ResultReply(60)),
        (p2.GetBlocks(), p2.BlocksReply.from_blocks(BLOCKS)),
        (p2.GetFeatures(), p2.FeaturesReply(vectors=(p2.Vector(1, 2, 3, 4, 5),))),
        (p2.SetLED(1, 2, 3), p2.ResultReply(0)),
        (p2.ChangeProg("line"), p2.ResultReply(1)),
        (p2.GetRGB(5, 6), p2.ResultReply(0x102030)),
    ],
)
def test_the_expected_reply_ends_the_call(exchange: Pixy2Exchange, request_: p2.Request, reply: p2.Reply) -> None:
    assert expected_reply(request_) is type(reply)
    run = drive(exchange, request_, [now(p2.encode(reply))])
    assert run.reply == reply
    assert run.sent == [(100.0, p2.encode(request_))]
    assert [type(e) for e in run.events] == [Send, Receive, Done]
    assert run.events[1] == Receive(until=101.0)  # the whole timeout, nothing held back
    assert exchange.stats.requests == 1


def test_a_reply_in_any_chunks_gives_the_same_call(exchange: Pixy2Exchange) -> None:
    reply = p2.encode(p2.BlocksReply.from_blocks(BLOCKS))
    for chunk in (1, 3, 7):
        run = drive(exchange, p2.GetBlocks(), [[(0.01, reply)]], chunk=chunk)
        assert run.reply == p2.BlocksReply.from_blocks(BLOCKS)
    assert exchange.stats.flushes == exchange.stats.checksum_retries == 0


def test_requests_go_without_a_checksum_when_asked() -> None:
    run = drive(Pixy2Exchange(checksum=False), p2.GetBlocks(1, 2), [now(BUSY), now(result(0))])
    assert run.sent[0][1].hex(" ") == "ae c1 20 02 01 02"


# --------------------------------------------------------------------------- busy and program changing


@pytest.mark.parametrize("request_", [p2.GetBlocks(), p2.GetFeatures()])
def test_busy_is_polled_after_a_pause_until_new_data(exchange: Pixy2Exchange, request_: p2.Request) -> None:
    reply = p2.encode(p2.BlocksReply.from_blocks(BLOCKS) if isinstance(request_, p2.GetBlocks) else p2.FeaturesReply())
    run = drive(exchange, request_, [now(BUSY), now(BUSY), now(reply)])
    assert isinstance(run.outcome, Done)
    assert [t for t, _ in run.sent] == [100.0, 100.0 + RETRY_PAUSE, 100.0 + 2 * RETRY_PAUSE]
    assert run.events[2] == Pause(until=100.0 + RETRY_PAUSE)
    assert (exchange.stats.busy, exchange.stats.requests) == (2, 3)


def test_busy_on_a_setter_is_an_error(exchange: Pixy2Exchange) -> None:
    error = drive(exchange, p2.SetLED(1, 2, 3), [now(BUSY)]).error
    assert isinstance(error, DeviceError)
    assert error.code is p2.ErrorCode.SER_ERROR_BUSY
    assert exchange.stats.busy == 0


def test_endless_busy_is_a_timeout(exchange: Pixy2Exchange) -> None:
    run = drive(exchange, p2.GetBlocks(), [now(BUSY)] * 10_000, timeout=0.1)
    assert isinstance(run.error, DeviceTimeout)
    assert run.end == pytest.approx(100.1)
    assert exchange.stats.busy == len(run.sent) > 100
    assert exchange.stats.timeouts == 1


@pytest.mark.parametrize("request_", [p2.GetResolution(), p2.GetBlocks(), p2.SetMode(1), p2.GetFeatures()])
def test_program_changing_is_asked_again_for_any_request(exchange: Pixy2Exchange, request_: p2.Request) -> None:
    reply = p2.encode(
        {
            p2.ResolutionReply: p2.ResolutionReply(79, 52),
            p2.BlocksReply: p2.BlocksReply.from_blocks([]),
            p2.ResultReply: p2.ResultReply(0),
            p2.FeaturesReply: p2.FeaturesReply(),
        }[expected_reply(request_)]
    )
    run = drive(exchange, request_, [now(CHANGING), now(CHANGING), now(reply)])
    assert isinstance(run.outcome, Done)
    assert exchange.stats.prog_changing == 2
    assert len(run.sent) == 3


def test_change_prog_polls_until_the_program_runs(exchange: Pixy2Exchange) -> None:
    run = drive(exchange, p2.ChangeProg("line"), [now(result(0)), now(CHANGING), now(result(0)), now(result(1))])
    assert run.reply == p2.ResultReply(1)
    assert exchange.stats.prog_changing == 3
    assert len(run.sent) == 4


def test_a_program_that_never_starts_is_a_timeout_that_says_so(exchange: Pixy2Exchange) -> None:
    run = drive(exchange, p2.ChangeProg("line"), [now(result(0))] * 10_000, timeout=0.2)
    assert isinstance(run.error, DeviceTimeout)
    assert "changeProg('line'): the program did not start within 0.2 s" in str(run.error)
    assert exchange.stats.timeouts == 1
    assert exchange.stats.prog_changing > 1


def test_a_change_prog_nobody_answers_is_a_plain_timeout(exchange: Pixy2Exchange) -> None:
    error = drive(exchange, p2.ChangeProg("line"), []).error
    assert isinstance(error, DeviceTimeout)
    assert "ChangeProg: no reply within 1 s" in str(error)


def test_a_program_change_gets_a_checksum_retry_per_poll(exchange: Pixy2Exchange) -> None:
    bad = [(0.0, corrupt(result(0)))]
    run = drive(exchange, p2.ChangeProg("video"), [bad, now(result(0)), bad, now(result(1))])
    assert run.reply == p2.ResultReply(1)
    assert exchange.stats.checksum_retries == 2


# --------------------------------------------------------------------------- error codes


@pytest.mark.parametrize(
    "code",
    [c for c in p2.ErrorCode if c not in (p2.ErrorCode.SER_ERROR_BUSY, p2.ErrorCode.SER_ERROR_PROG_CHANGING)],
)
def test_every_other_error_code_is_a_device_error_naming_it(exchange: Pixy2Exchange, code: p2.ErrorCode) -> None:
    for request_ in (p2.GetBlocks(), p2.GetVersion(), p2.SetServos(1, 2)):
        error = drive(exchange, request_, [now(p2.encode(p2.ErrorReply(code)))]).error
        assert isinstance(error, DeviceError)
        assert not isinstance(error, DeviceTimeout)
        assert error.code is code
        assert f"{type(request_).__name__} failed: {code.name}" in str(error)


def test_an_unknown_error_code_is_kept(exchange: Pixy2Exchange) -> None:
    error = drive(exchange, p2.GetVersion(), [now(p2.encode(p2.ErrorReply(-100)))]).error
    assert isinstance(error, DeviceError)
    assert error.code == -100
    assert "failed: -100" in str(error)


@pytest.mark.parametrize(
    ("request_", "value", "words"),
    [
        (p2.SetLamp(1, 0), -1, "setLamp failed: result SER_ERROR_GENERAL"),
        (p2.GetRGB(400, 10), -3, "getRGB(400, 10) failed: result SER_ERROR_INVALID_REQUEST"),
        (p2.ChangeProg("nonesuch"), -3, "changeProg('nonesuch') failed: result SER_ERROR_INVALID_REQUEST"),
        (p2.GetFPS(), -77, "getFPS failed: result -77"),
    ],
)
def test_a_negative_result_is_a_device_error(
    exchange: Pixy2Exchange, request_: p2.Request, value: int, words: str
) -> None:
    error = drive(exchange, request_, [now(result(value))]).error
    assert isinstance(error, DeviceError)
    assert error.code == value
    assert words in str(error)


# --------------------------------------------------------------------------- checksums, noise, stale replies


def test_a_damaged_reply_is_asked_for_again_once_the_line_is_quiet(exchange: Pixy2Exchange) -> None:
    run = drive(exchange, p2.GetResolution(), [[(0.01, corrupt(RESOLUTION))], now(RESOLUTION)])
    assert run.reply == p2.ResolutionReply(316, 208)
    assert exchange.stats.checksum_retries == 1
    # The damaged reply came at +0.01; the request went again after inter_byte_timeout of quiet.
    assert [t for t, _ in run.sent] == [100.0, pytest.approx(100.01 + INTER_BYTE_TIMEOUT)]
    assert Receive(until=pytest.approx(100.01 + INTER_BYTE_TIMEOUT)) in run.events


def test_a_reply_damaged_twice_is_a_device_error(exchange: Pixy2Exchange) -> None:
    bad = now(corrupt(RESOLUTION))
    error = drive(exchange, p2.GetResolution(), [bad, bad, now(RESOLUTION)]).error
    assert isinstance(error, DeviceError)
    assert error.code is None
    assert "checksum failed twice" in str(error)


def test_a_damaged_error_reply_counts_as_a_damaged_reply(exchange: Pixy2Exchange) -> None:
    run = drive(exchange, p2.GetVersion(), [now(corrupt(BUSY)), now(VERSION)])
    assert isinstance(run.reply, p2.VersionReply)
    assert exchange.stats.checksum_retries == 1


def test_a_damaged_packet_of_another_type_is_noise(exchange: Pixy2Exchange) -> None:
    error = drive(exchange, p2.GetVersion(), [now(corrupt(RESOLUTION))], timeout=0.3).error
    assert isinstance(error, DeviceTimeout)
    assert exchange.stats.checksum_retries == 0
    assert exchange.stats.requests == 1


def test_a_good_reply_after_a_damaged_one_is_taken_without_asking_again(exchange: Pixy2Exchange) -> None:
    run = drive(exchange, p2.GetResolution(), [[(0.0, corrupt(RESOLUTION)), (0.02, RESOLUTION)]])
    assert run.reply == p2.ResolutionReply(316, 208)
    assert exchange.stats.checksum_retries == 0


def test_a_false_header_swallowing_the_reply_is_searched_past_at_once(exchange: Pixy2Exchange) -> None:
    # "af c1 0f 10": a version header taking the reply's first 16 bytes, which fail its checksum.
    run = drive(exchange, p2.GetVersion(), [now(bytes.fromhex("af c1 0f 10 00 00") + VERSION)])
    assert isinstance(run.reply, p2.VersionReply)
    assert exchange.stats.requests == 1
    assert exchange.stats.checksum_retries == 0


def test_a_false_header_split_from_the_rest_of_the_reply_is_not_a_damaged_reply(exchange: Pixy2Exchange) -> None:
    first = bytes.fromhex("af c1 0f 10 00 00") + VERSION[:16]
    run = drive(exchange, p2.GetVersion(), [[(0.0, first), (0.02, VERSION[16:])]])
    assert isinstance(run.reply, p2.VersionReply)
    assert exchange.stats.requests == 1


@pytest.mark.parametrize("noise", ["af c1 31 ff", "ae c1 31 ff", "af c1 03 01 00 00"])
def test_a_false_header_is_flushed_when_the_line_goes_quiet(exchange: Pixy2Exchange, noise: str) -> None:
    # A header claiming more payload than comes holds the reply back until the line is quiet.
    run = drive(exchange, p2.GetVersion(), [[(0.01, bytes.fromhex(noise) + VERSION)]])
    assert isinstance(run.reply, p2.VersionReply)
    assert exchange.stats.requests == 1
    if noise.endswith("31 ff"):
        assert exchange.stats.flushes == 1
        assert run.end == pytest.approx(100.01 + INTER_BYTE_TIMEOUT)


def test_a_false_header_at_the_deadline_is_a_timeout_not_a_flush(exchange: Pixy2Exchange) -> None:
    error = drive(exchange, p2.GetVersion(), [[(0.99, bytes.fromhex("af c1 31 ff"))]]).error
    assert isinstance(error, DeviceTimeout)
    assert exchange.stats.flushes == 0


def test_stale_replies_and_garbage_are_skipped(exchange: Pixy2Exchange) -> None:
    garbage = bytes(range(256)) + b"\xaf\xc1\x21\x0e"  # ends with a false header
    run = drive(exchange, p2.GetResolution(), [now(garbage + result(0) + VERSION + RESOLUTION)])
    assert run.reply == p2.ResolutionReply(316, 208)
    assert exchange.stats.stale_replies == 2


def test_bytes_after_the_reply_are_not_taken_for_the_next_call(exchange: Pixy2Exchange) -> None:
    drive(exchange, p2.GetFPS(), [now(result(60) + result(61))])
    assert drive(exchange, p2.GetFPS(), [now(result(62))]).reply == p2.ResultReply(62)


# --------------------------------------------------------------------------- timeouts


def test_silence_is_a_timeout_at_the_deadline(exchange: Pixy2Exchange) -> None:
    run = drive(exchange, p2.GetVersion(), [], timeout=0.5)
    assert isinstance(run.error, DeviceTimeout)
    assert isinstance(run.error, TimeoutError)
    assert isinstance(run.error, PyxyError)
    assert "GetVersion: no reply within 0.5 s" in str(run.error)
    assert run.end == 100.5
    assert exchange.stats.timeouts == 1


def test_a_write_not_taken_is_a_timeout(exchange: Pixy2Exchange) -> None:
    error = drive(exchange, p2.GetVersion(), [], refuse_writes=True).error
    assert isinstance(error, DeviceTimeout)
    assert "not sent within 1 s (the other side stopped reading)" in str(error)
    assert exchange.stats.requests == 0
    assert exchange.stats.timeouts == 1


def test_no_time_left_to_send_again_is_a_timeout(exchange: Pixy2Exchange) -> None:
    # A "busy" at the very end: the pause reaches the deadline and the request cannot go again.
    error = drive(exchange, p2.GetBlocks(), [[(0.9999, BUSY)]]).error
    assert isinstance(error, DeviceTimeout)
    assert "no time left to send" in str(error)


# --------------------------------------------------------------------------- a packet transport, the driver's mistakes


def test_a_packet_transport_hands_replies_over_whole(exchange: Pixy2Exchange) -> None:
    exchange.start(p2.GetBlocks(), now=0.0, timeout=1.0)
    replies = [p2.ErrorReply(p2.ErrorCode.SER_ERROR_BUSY), p2.BlocksReply.from_blocks(BLOCKS)]
    t = 0.0
    while True:
        event = exchange.next_event(t)
        if isinstance(event, Send):
            assert event.request == p2.GetBlocks()  # what ser_packet carries: its type and payload
            exchange.sent()
            exchange.receive_packet(replies.pop(0))
        elif isinstance(event, Pause):
            t = event.until
        else:
            break
    assert event == Done(p2.BlocksReply.from_blocks(BLOCKS))
    assert exchange.stats.busy == 1


def test_the_driver_s_mistakes_are_local_errors(exchange: Pixy2Exchange) -> None:
    with pytest.raises(ProtocolError, match="start"):
        exchange.next_event(0.0)
    with pytest.raises(ProtocolError, match="Send"):
        exchange.sent()
    exchange.start(p2.GetFPS(), now=0.0, timeout=1.0)
    assert isinstance(exchange.next_event(0.0), Send)
    with pytest.raises(ProtocolError, match="sent"):
        exchange.next_event(0.0)
    exchange.receive_data(result(60))  # not awaited yet: ignored
    exchange.send_failed("unplugged")
    assert isinstance(exchange.next_event(0.0), Failed)
    with pytest.raises(TypeError):
        exchange.start(p2.ResultReply(0), now=0.0, timeout=1.0)  # type: ignore[arg-type]
    for bad in (0, -1, True, "1"):
        with pytest.raises(ParameterError, match="timeout"):
            exchange.start(p2.GetFPS(), now=0.0, timeout=bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="inter_byte_timeout"):
        Pixy2Exchange(inter_byte_timeout=0)
    with pytest.raises(ParameterError, match="frame_size"):
        Pixy2Exchange(frame_size=(0, 0))


def test_a_new_call_abandons_the_last(exchange: Pixy2Exchange) -> None:
    exchange.start(p2.GetFPS(), now=0.0, timeout=1.0)
    exchange.next_event(0.0)
    exchange.sent()
    assert drive(exchange, p2.GetVersion(), [now(result(60) + VERSION)]).reply.TYPE == p2.PacketType(0x0F)


@settings(max_examples=60)
@given(answers=st.lists(st.lists(st.tuples(st.floats(0, 0.3), st.binary(max_size=80)), max_size=3), max_size=6))
def test_any_bytes_end_in_a_reply_or_a_documented_error(answers: list[list[tuple[float, bytes]]]) -> None:
    run = drive(Pixy2Exchange(), p2.GetBlocks(), answers, timeout=0.5)
    if isinstance(run.outcome, Failed):
        assert isinstance(run.outcome.error, (DeviceError, DeviceTimeout))
    else:
        assert isinstance(run.outcome.reply, p2.BlocksReply)
    assert run.end <= 100.5 + INTER_BYTE_TIMEOUT
