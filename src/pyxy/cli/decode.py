"""The ``pyxy decode`` verb: what a captured Pixy byte stream holds.

Data flow::

    FILE | - (stdin) --read--> bytes --read_capture(--format)--> raw bytes
        --pixy1.Decoder(link) or pixy2.Parser(), fed whole, then closed--> frames or packets
        --> stdout: a table for people, or one JSON object per frame / packet (--json),
            then a {"type": "summary"} object
        --> stderr: one summary line (frames, blocks, checksum errors, bytes skipped)
    exit 0 if anything was decoded, 1 if nothing was (only garbage or checksum
    errors), 2 for an unreadable file or a malformed hex dump

Imported only when ``pyxy decode`` runs (:data:`pyxy.cli.core.COMMANDS`); the
codecs it drives are :mod:`pyxy.protocol.pixy1` and :mod:`pyxy.protocol.pixy2`.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import TYPE_CHECKING, Any

from pyxy.cli.console import Console, UsageError
from pyxy.cli.core import verb
from pyxy.errors import ProtocolError
from pyxy.protocol import pixy1, pixy2
from pyxy.protocol._hex import read_capture

if TYPE_CHECKING:
    from pyxy.blocks import Block

__all__ = ["PROTOCOLS", "decode_verb"]

#: ``--protocol`` choices: the Pixy 1 stream per link (the byte order differs), or Pixy2 packets.
PROTOCOLS = ("pixy1-uart", "pixy1-i2c", "pixy1-spi", "pixy2")

_DESCRIPTION = (
    "Decode a capture of a Pixy 1 object stream (UART, I2C or SPI byte order) or of Pixy2 packets "
    "(requests and replies) and print the frames or packets, with a summary on stderr: frames, blocks, "
    "checksum errors, bytes skipped. FILE holds raw bytes or a hex dump as people paste them: "
    "'55 aa 56 aa ...', '0x55, 0xaa', a Python list like '[175, 193, 33, ...]', xxd or hexdump -C output. "
    "Garbage and bad checksums are skipped and counted. Exits 1 when nothing could be decoded."
)
_EXAMPLES = (
    "pyxy decode capture.bin --protocol pixy1-uart",
    "echo '55 aa 56 aa 51 03 e3 00 11 01 aa 00 19 00 08 00 92 00' | pyxy decode - --protocol pixy1-uart",
    "pyxy decode reply.txt --protocol pixy2 --json",
)


def _arguments(parser: argparse.ArgumentParser) -> None:
    # The verb's own options; --json, --quiet and --verbose come from pyxy.cli.
    parser.add_argument("input", metavar="FILE", help="the capture: raw bytes or a hex dump; '-' reads stdin")
    parser.add_argument(
        "--protocol",
        required=True,
        choices=PROTOCOLS,
        help="what sent the bytes: a Pixy 1 over UART, I2C or SPI (SPI sends words high byte first), or a Pixy2",
    )
    parser.add_argument(
        "--format",
        choices=("auto", "raw", "hex"),
        default="auto",
        help="how FILE is written: 'hex' a text dump, 'raw' bytes, 'auto' (default) text if it is printable ASCII",
    )


@verb(
    "decode",
    description=_DESCRIPTION,
    examples=_EXAMPLES,
    arguments=_arguments,
)
def decode_verb(args: argparse.Namespace, console: Console) -> int:
    """The ``decode`` verb: decode ``args.input`` as ``args.protocol`` and print what it holds."""
    data = _read(args.input)
    try:
        raw = read_capture(data, args.format)
    except ProtocolError as exc:
        raise UsageError("FILE", f"{_name(args.input)}: {exc}", "--format raw reads it as raw bytes") from None
    console.detail(f"{_name(args.input)}: {len(data)} bytes read, {len(raw)} bytes of capture")

    if args.protocol == "pixy2":
        parser = pixy2.Parser()
        packets = parser.feed(raw) + parser.close()
        _print_packets(packets, console)
        stats: Any = parser.stats
        found, unit = stats.packets, "packet"
    else:
        decoder = pixy1.Decoder(args.protocol.removeprefix("pixy1-"))
        frames = decoder.feed(raw) + decoder.close()
        _print_frames(frames, console)
        stats = decoder.stats
        found, unit = stats.frames, "frame"

    counts = {field.name: getattr(stats, field.name) for field in dataclasses.fields(stats)}
    if console.json:
        console.record({"type": "summary", "verb": "decode", "protocol": args.protocol, "bytes": len(raw), **counts})
    console.info(
        f"{_plural(found, unit)}, {_plural(stats.blocks, 'block')}; "
        f"{_plural(stats.checksum_errors, 'checksum error')}, {_plural(stats.bytes_skipped, 'byte')} skipped, "
        f"{stats.idle_bytes} idle, {_plural(stats.resyncs, 'resync')} (in {_plural(len(raw), 'byte')})"
        + (f"; {stats.implausible} dropped as implausible (a field outside Pixy's ranges)" if stats.implausible else "")
        + (f"; {_plural(stats.frames_split, 'frame')} split at 100 blocks" if getattr(stats, "frames_split", 0) else "")
    )
    if found:
        return 0
    what = "the input is empty" if not raw else f"is --protocol {args.protocol} right for {_name(args.input)}?"
    console.warn(f"no {unit} decoded: {what}")
    return 1


def _read(path: str) -> bytes:
    if path == "-":
        return sys.stdin.buffer.read()
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except FileNotFoundError:
        raise UsageError("FILE", f"no such file: {path!r}", "check the path, or give '-' to read stdin") from None
    except IsADirectoryError:
        raise UsageError("FILE", f"{path!r} is a directory", "give the path of a capture file") from None
    except PermissionError:
        raise UsageError("FILE", f"permission denied reading {path!r}", "check the file's permissions") from None
    except OSError as exc:
        raise UsageError("FILE", f"cannot read {path!r}: {exc.strerror or exc}") from None


def _name(path: str) -> str:
    return "stdin" if path == "-" else repr(path)


def _plural(count: int, word: str) -> str:
    return f"{count} {word}" if count == 1 else f"{count} {word}s"


def _signature(signature: int) -> str:
    # Colour codes are written in octal, one digit per member signature.
    return str(signature) if signature <= pixy1.MAX_NORMAL_SIGNATURE else f"{signature} ({signature:#o})"


def block_record(block: Block, tracked: bool) -> dict[str, Any]:
    record: dict[str, Any] = {
        "signature": block.signature,
        "x": block.x,
        "y": block.y,
        "width": block.width,
        "height": block.height,
        "angle": block.angle,
    }
    if tracked:
        record |= {"index": block.index, "age": block.age}
    return record


# --------------------------------------------------------------------------- Pixy 1


def _print_frames(frames: list[pixy1.Frame], console: Console) -> None:
    if console.json:
        for number, frame in enumerate(frames, 1):
            console.record({
                "type": "frame",
                "frame": number,
                "dropped_blocks": frame.dropped_blocks,
                "blocks": [block_record(b, tracked=False) for b in frame.blocks],
            })  # fmt: skip
        return
    if not frames:
        return
    console.result(
        f"{'frame':>6} {'block':>5}  {'signature':<13} {'x':>5} {'y':>5} {'width':>6} {'height':>6} {'angle':>6}"
    )
    for number, frame in enumerate(frames, 1):
        for rank, b in enumerate(frame.blocks, 1):
            console.result(
                f"{number:>6} {rank:>5}  {_signature(b.signature):<13} {b.x:>5} {b.y:>5} {b.width:>6} "
                f"{b.height:>6} {b.angle:>6}"
            )
        if frame.dropped_blocks:
            console.result(f"{'':>6} {'':>5}  ({_plural(frame.dropped_blocks, 'block')} dropped: bad checksum)")


# --------------------------------------------------------------------------- Pixy2


def _packet_fields(packet: pixy2.Packet) -> dict[str, Any]:
    if isinstance(packet, pixy2.BlocksReply):
        return {"blocks": [block_record(b, tracked=True) for b in packet.blocks]}
    fields = {f.name: getattr(packet, f.name) for f in dataclasses.fields(packet)}  # type: ignore[arg-type]
    for name, value in fields.items():
        if isinstance(value, tuple):  # line features: tuples of small dataclasses
            fields[name] = [dataclasses.asdict(item) for item in value]
    if isinstance(packet, pixy2.ErrorReply):
        fields["code_name"] = packet.code.name if isinstance(packet.code, pixy2.ErrorCode) else None
    return fields


def _describe(packet: pixy2.Packet) -> str:
    if isinstance(packet, pixy2.ErrorReply):
        name = packet.code.name if isinstance(packet.code, pixy2.ErrorCode) else "unknown code"
        return f"ERROR {int(packet.code)} ({name})"
    if isinstance(packet, pixy2.ResultReply):
        return f"RESULT {packet.value}"
    if isinstance(packet, pixy2.BlocksReply):
        return f"getBlocks reply: {_plural(len(packet), 'block')}"
    if isinstance(packet, pixy2.FeaturesReply):
        parts = [
            _plural(len(packet.vectors), "vector"),
            _plural(len(packet.intersections), "intersection"),
            _plural(len(packet.barcodes), "barcode"),
        ]
        return f"getFeatures reply: {', '.join(parts)}"
    fields = ", ".join(f"{name}={value!r}" for name, value in _packet_fields(packet).items())
    return f"{type(packet).__name__}({fields})"


def _print_packets(packets: list[pixy2.Packet], console: Console) -> None:
    for number, packet in enumerate(packets, 1):
        if console.json:
            console.record({
                "type": "packet",
                "packet": number,
                "kind": type(packet).__name__,
                "packet_type": int(packet.TYPE),
                **_packet_fields(packet),
            })  # fmt: skip
            continue
        console.result(f"{number:>6}  0x{packet.TYPE:02x}  {_describe(packet)}")
        if isinstance(packet, pixy2.BlocksReply):
            for b in packet.blocks:
                console.result(
                    f"{'':>14}signature {_signature(b.signature)}  x {b.x}  y {b.y}  width {b.width}  "
                    f"height {b.height}  angle {b.angle}  index {b.index}  age {b.age}"
                )
        elif isinstance(packet, pixy2.FeaturesReply):
            for item in (*packet.vectors, *packet.intersections, *packet.barcodes):
                console.result(f"{'':>14}{item!r}")
