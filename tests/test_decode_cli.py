"""Tests for ``pyxy decode`` and the hex-dump reader behind it (pyxy.protocol._hex)."""

from __future__ import annotations

import doctest
import io
import json
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from pyxy.cli import main
from pyxy.errors import ProtocolError
from pyxy.protocol import _hex, pixy1, pixy2
from pyxy.protocol._hex import looks_like_text, parse_hex_dump, read_capture

PIXY1_CAPTURE = bytes.fromhex("55 aa 56 aa 51 03 e3 00 11 01 aa 00 19 00 08 00 92 00")
PIXY2_CAPTURE = bytes.fromhex("af c1 21 0e 8b 02 01 00 80 00 4e 00 30 00 28 00 00 00 65 ff")


# --------------------------------------------------------------------------- hex dumps


def test_docstring_examples() -> None:
    assert doctest.testmod(_hex).failed == 0


@pytest.mark.parametrize(
    "text",
    [
        "55 aa 56 aa 51 03",
        "55aa56aa5103",
        "55 AA 56 AA 51 03\n",
        "0x55 0xaa 0x56 0xaa 0x51 0x03",
        "0x55, 0xaa, 0x56, 0xaa, 0x51, 0x03",
        "[85, 170, 86, 170, 81, 3]",
        "{0x55, 0xaa, 86, 170, 0x51, 3};",
        "(85, 170,\n 86, 170,\n 81, 3)",
        "55:aa:56:aa:51:03",
        "b'U\\xaaV\\xaaQ\\x03'",
        "# a comment\n55 aa 56 aa // more\n51 03",
        "00000000: 55aa 56aa 5103                           U.V.Q.",
        "00000000  55 aa 56 aa 51 03                                 |U.V.Q.|",
        "\ufeff55 aa 56 aa 51 03",
    ],
)
def test_hex_dump_forms(text: str) -> None:
    assert parse_hex_dump(text.removeprefix("\ufeff")) == bytes.fromhex("55 aa 56 aa 51 03")
    assert read_capture(text.encode("utf-8")) == bytes.fromhex("55 aa 56 aa 51 03")


def test_hexdump_c_with_two_lines_and_a_gap() -> None:
    text = (
        "00000000  55 aa 56 aa 51 03 e3 00  11 01 aa 00 19 00 08 00  |U.V.Q...........|\n"
        "00000010  92 00                                             |..|\n"
        "00000012\n"
    )
    assert parse_hex_dump(text) == PIXY1_CAPTURE


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("55 zz", "'zz'"),
        ("55 aab", "'aab'"),
        ("[85, 300]", "0..255"),
        ("[85, aa]", "0xaa"),
        ("0x55, -1", "0..255"),
        ("b'\\x5", "bytes literal"),
        ("00000000  00 00 00 00 00 00 00 00  00 00 00 00 00 00 00 00  |................|\n*\n", "-Cv"),
    ],
)
def test_bad_hex_dumps_say_where(text: str, words: str) -> None:
    with pytest.raises(ProtocolError, match=words):
        parse_hex_dump(text)


def test_raw_or_text() -> None:
    assert looks_like_text(b"55 aa\n")
    assert not looks_like_text(PIXY1_CAPTURE)
    assert not looks_like_text(b"   \n")
    assert read_capture(PIXY2_CAPTURE) == PIXY2_CAPTURE
    assert read_capture(b"55 aa", "raw") == b"55 aa"
    assert read_capture(b"55 aa", "hex") == b"\x55\xaa"
    assert read_capture(b"[1, 2, 3]") == b"\x01\x02\x03"
    with pytest.raises(ProtocolError, match="UTF-8"):
        read_capture(b"55 \xff", "hex")


# --------------------------------------------------------------------------- the verb


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["decode", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_pixy1_capture_as_a_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "capture.txt"
    path.write_text("55 aa 56 aa 51 03 e3 00 11 01 aa 00 19 00 08 00 92 00\n")
    code, out, err = run(capsys, str(path), "--protocol", "pixy1-uart")
    assert code == 0
    lines = out.splitlines()
    assert lines[0].split() == ["frame", "block", "signature", "x", "y", "width", "height", "angle"]
    assert lines[1].split() == ["1", "1", "227", "(0o343)", "273", "170", "25", "8", "146"]
    assert "1 frame, 1 block; 0 checksum errors, 0 bytes skipped" in err


@pytest.mark.parametrize("link", pixy1.WIRES)
def test_pixy1_links_and_json(link: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocks = [pixy1.Block(1, 10, 20, 30, 40), pixy1.Block(0o12, 5, 6, 7, 8, angle=-30)]
    path = tmp_path / "capture.bin"
    path.write_bytes(b"\x13" + pixy1.encode_frame(blocks, link) + b"\0\0")  # type: ignore[arg-type]
    code, out, err = run(capsys, str(path), "--protocol", f"pixy1-{link}", "--json")
    assert code == 0
    records = [json.loads(line) for line in out.splitlines()]
    assert records[0] == {
        "type": "frame",
        "frame": 1,
        "dropped_blocks": 0,
        "blocks": [
            {"signature": 1, "x": 10, "y": 20, "width": 30, "height": 40, "angle": 0},
            {"signature": 10, "x": 5, "y": 6, "width": 7, "height": 8, "angle": -30},
        ],
    }
    summary = records[-1]
    assert summary["type"] == "summary"
    assert (summary["frames"], summary["blocks"], summary["bytes_skipped"], summary["idle_bytes"]) == (1, 2, 1, 2)
    assert "1 frame, 2 blocks" in err


def test_pixy2_stdin_every_kind_of_packet(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    packets = [
        pixy2.GetBlocks(sigmap=1, max_blocks=4),
        pixy2.ErrorReply(pixy2.ErrorCode.SER_ERROR_BUSY),
        pixy2.ResultReply(61),
        pixy2.FeaturesReply(vectors=(pixy2.Vector(1, 2, 3, 4, 5),), barcodes=(pixy2.Barcode(9, 9, 0, 7),)),
    ]
    data = b"\x01\x01" + b"".join(map(pixy2.encode, packets)) + PIXY2_CAPTURE
    text = ", ".join(f"0x{b:02x}" for b in data)
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text.encode("ascii"))))
    code, out, err = run(capsys, "-", "--protocol", "pixy2")
    assert code == 0
    assert "GetBlocks(sigmap=1, max_blocks=4)" in out
    assert "ERROR -2 (SER_ERROR_BUSY)" in out
    assert "RESULT 61" in out
    assert "getFeatures reply: 1 vector, 0 intersections, 1 barcode" in out
    assert "signature 1  x 128  y 78  width 48  height 40  angle 0  index 101  age 255" in out
    assert "5 packets, 1 block" in err


def test_pixy2_json_fields(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "reply.txt"
    path.write_text(str(list(pixy2.encode(pixy2.ErrorReply(-6)) + PIXY2_CAPTURE)))  # a Python list of ints
    code, out, _ = run(capsys, str(path), "--protocol", "pixy2", "--json")
    assert code == 0
    error, blocks, summary = (json.loads(line) for line in out.splitlines())
    assert error == {
        "type": "packet", "packet": 1, "kind": "ErrorReply", "packet_type": 3,
        "code": -6, "code_name": "SER_ERROR_PROG_CHANGING",
    }  # fmt: skip
    assert blocks["blocks"] == [
        {"signature": 1, "x": 128, "y": 78, "width": 48, "height": 40, "angle": 0, "index": 101, "age": 255}
    ]
    assert summary["packets"] == 2


def test_nothing_decoded_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = bytearray(PIXY2_CAPTURE)
    bad[-1] ^= 1
    path = tmp_path / "bad.bin"
    path.write_bytes(bytes(bad))
    code, out, err = run(capsys, str(path), "--protocol", "pixy2")
    assert code == 1
    assert out == ""
    assert "1 checksum error" in err
    assert "no packet decoded" in err
    path.write_bytes(b"")
    code, _, err = run(capsys, str(path), "--protocol", "pixy1-spi")
    assert code == 1
    assert "empty" in err


def test_wrong_protocol_hints_at_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "capture.bin"
    path.write_bytes(PIXY1_CAPTURE)
    code, _, err = run(capsys, str(path), "--protocol", "pixy1-spi")  # the bytes are UART order
    assert code == 1
    assert "--protocol pixy1-spi right" in err


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda tmp: str(tmp / "missing.bin"), "no such file"),
        (lambda tmp: str(tmp), "is a directory"),
        (lambda tmp: _write(tmp / "dump.txt", b"55 aa zz"), "'zz' is not a hex byte"),
    ],
)
def test_unreadable_input_exits_2(
    make: Callable[[Path], str], words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(capsys, make(tmp_path), "--protocol", "pixy1-uart")
    assert code == 2
    assert out == ""
    assert words in err
    assert err.startswith("pyxy decode: error: FILE:")
    assert "Traceback" not in err


def _write(path: Path, data: bytes) -> str:
    path.write_bytes(data)
    return str(path)


def test_format_raw_reads_text_as_bytes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "ascii.bin"
    path.write_bytes(b"55 aa 56 aa")
    code, _, err = run(capsys, str(path), "--protocol", "pixy1-uart", "--format", "raw")
    assert code == 1
    assert "in 11 bytes" in err


def test_protocol_is_required(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "-")
    assert code == 2
    assert "--protocol" in err


def test_quiet_keeps_stderr_clean(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "capture.bin"
    path.write_bytes(PIXY1_CAPTURE)
    code, out, err = run(capsys, str(path), "--protocol", "pixy1-i2c", "--quiet")
    assert code == 0
    assert "273" in out
    assert err == ""
