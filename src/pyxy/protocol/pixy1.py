"""Pixy 1 (CMUcam5) wire protocol: the object stream Pixy sends, the commands a host sends.

Sans-IO: nothing here reads or writes a port. Data flow::

    Pixy -> host (objects, every frame, unasked)
        Iterable[pyxy.Block] --encode_frame(blocks, link)--> bytes
        bytes --Decoder(link).feed(data)--> list[Frame]   (frames completed so far)
              --Decoder.close()-----------> list[Frame]   (the last frame)
        Frame.blocks: pyxy.Blocks of Block(signature, x, y, width, height, angle),
        built on access from Frame.array (the blocks as a BLOCK_DTYPE array)

    host -> Pixy (commands)
        SetServos | SetBrightness | SetLED --encode_command(command, link)--> bytes
        bytes --CommandDecoder(link).feed(data) / close()--> list[Command]
        (implemented in pyxy.protocol._pixy1_commands; all names are here)

The wire (facts from the Pixy 1 firmware 2.0 and its Arduino library): every
field is a 16-bit word, low byte first on UART and I2C, high byte first on
SPI. A normal block is ``aa55, checksum, signature, x, y, width, height``; a
colour-code block starts ``aa56`` and adds a signed ``angle``. The checksum
is the 16-bit sum of the words after it. One extra ``aa55`` before the first
block starts a frame; the frame ends at the first word after a block that
is not a block sync. An empty frame sends nothing.

How the decoder reads a noisy line (what the reference Arduino host gets
wrong, it gets right):

- It searches bytes, not words, with ``bytes.find`` for the start word, so
  a stream that is one byte out of step is found again at once.
- A frame starts at ``aa55`` followed by ``aa55``/``aa56``. If a third sync
  follows (``aa55 aa55 aa55``...), the first word was a stray and the frame
  starts one word later.
- A block whose checksum fails is dropped, counted, and the search resumes
  at the byte after its sync, never after the length it claimed. If a good
  block then sits where the dropped one would have ended, the frame goes
  on: that was a corrupt block in a good frame.
- The checksum is a plain 16-bit sum, which a damaged block can pass, so
  every field is also checked against Pixy's ranges (:meth:`Decoder.block_ok`:
  a normal block's signature 1..7, a colour code's 2 to 5 octal digits
  1..7 and angle -180..180, the box centre inside the 320x200 frame); a
  block outside them is dropped the same way and counted in
  ``stats.implausible``.
- A frame holds at most ``max_blocks`` blocks (default 100, the most a
  Pixy 1 sends: the firmware's ``MAX_BLOBS``). A longer one (a start word,
  then valid blocks that never end) is reported at that size and its
  blocks go on in a new frame, counted in ``stats.frames_split``, so
  memory stays bounded on endless input.
- A frame is reported once its end is seen (the next word is not a block
  sync, or the next frame starts); ``close()`` reports the last one. A frame
  whose blocks all failed is not reported.
- Each decision looks at most one block ahead and the tail kept between
  calls is shorter than a block, so any chunking gives the same frames and
  stats as one whole buffer, and the work is linear in the input.

Speed: the clean path costs one ``struct`` unpack per block (nine words,
which decide what starts there); the blocks of the frames completed by one
``feed`` are copied by numpy into arrays of about ``BATCH_BLOCKS`` blocks,
and each frame holds a slice. Building one Python object per frame and none
per block is what makes 10 MB/s possible (``benchmarks/bench_protocol.py``).
"""

from __future__ import annotations

import bisect
import struct
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from pyxy._validate import check_int
from pyxy.blocks import Block
from pyxy.errors import ProtocolError
from pyxy.protocol._common import (
    SIGNATURE_KINDS,
    WIRE_FIELDS,
    WIRES,
    BlockRows,
    BytesLike,
    SignatureKind,
    Wire,
    as_bytes,
    byte_order,
    check_frame_size,
    constructor,
    count_skipped,
    new_block_array,
    paused_gc,
)
from pyxy.protocol._pixy1_commands import (
    RCS_MAX_POS,
    Command,
    CommandDecoder,
    CommandStats,
    CommandSync,
    SetBrightness,
    SetLED,
    SetServos,
    SpiHostByte,
    decode_commands,
    encode_command,
)

__all__ = [
    "FRAME_SIZE",
    "MAX_ANGLE",
    "MAX_FRAME_BLOCKS",
    "MAX_NORMAL_SIGNATURE",
    "RCS_MAX_POS",
    "WIRES",
    "BlockType",
    "Command",
    "CommandDecoder",
    "CommandStats",
    "CommandSync",
    "Decoder",
    "DecoderStats",
    "Frame",
    "SetBrightness",
    "SetLED",
    "SetServos",
    "SpiHostByte",
    "Wire",
    "Word",
    "decode",
    "decode_commands",
    "encode_command",
    "encode_frame",
]


class Word(IntEnum):
    """16-bit words with a meaning on the Pixy 1 wire (names and values: the Pixy 1 Arduino library, TPixy.h)."""

    PIXY_START_WORD = 0xAA55  # a normal block's sync; one more before the first block starts a frame
    PIXY_START_WORD_CC = 0xAA56  # a colour-code block's sync
    PIXY_START_WORDX = 0x55AA  # PIXY_START_WORD read one byte out of step


class BlockType(IntEnum):
    """The two kinds of block (TPixy.h ``BlockType``)."""

    NORMAL_BLOCK = 0  # 7 words: sync, checksum, signature, x, y, width, height
    CC_BLOCK = 1  # 8 words: the same, then angle (int16, degrees)


#: Signatures 1..7 are single colours; larger numbers are colour codes whose
#: octal digits are the member signatures (0o343 = members 3, 4, 3).
MAX_NORMAL_SIGNATURE = 7
#: Pixy 1's frame, ``(width, height)``: blocks lie in x 0..319, y 0..199.
FRAME_SIZE = (320, 200)
#: Colour-code angles run -180..180 degrees.
MAX_ANGLE = 180
#: The most blocks a Pixy 1 sends in one frame (the firmware's ``MAX_BLOBS``;
#: "Max blocks" is capped at it): the bound a :class:`Decoder` puts on a frame.
MAX_FRAME_BLOCKS = 100

_NORMAL_SIZE = 14  # bytes of a normal block: 7 words
_CC_SIZE = 16  # bytes of a colour-code block: 8 words
_SYNC_HIGH = 0xAA  # high byte shared by both block syncs
_NORMAL_LOW, _CC_LOW = 0x55, 0x56  # their low bytes
_SYNC_LOWS = (_NORMAL_LOW, _CC_LOW)
_IDLE = b"\x00"  # idle links carry zero words
_FIELD_BYTES = np.arange(12)  # signature .. angle: 6 words after sync and checksum
#: Blocks gathered into one numpy array at a time (whole frames; about 0.5 MB).
BATCH_BLOCKS = 4096
_WINDOW_SIZE = 18  # nine words: enough to tell what starts at a place (see Decoder._scan)


# --------------------------------------------------------------------------- Pixy -> host: frames


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Frame(BlockRows):
    """One frame of the Pixy 1 object stream.

    Attributes
    ----------
    array:
        The frame's blocks in wire order as a read-only ``BLOCK_DTYPE``
        array (see :mod:`pyxy.blocks`); :attr:`blocks` gives them as
        :class:`pyxy.Block` objects with signature, x, y, width, height and
        angle (0 for normal blocks); the fields the wire does not carry
        (area, centroid, index, age) are ``None``. ``Frame.from_blocks(blocks)``
        makes a frame from Block objects.
    dropped_blocks:
        Blocks of this frame the decoder dropped because their checksum
        failed or their fields were outside Pixy's ranges (always 0 on a
        clean line).
    """

    array: np.ndarray
    dropped_blocks: int = 0


_make_frame = constructor(Frame)  # Frame(array, dropped_blocks), faster


@dataclass(slots=True)
class DecoderStats:
    """What a :class:`Decoder` has seen so far (counters only grow).

    Attributes
    ----------
    frames, blocks:
        Frames reported and the blocks in them.
    checksum_errors:
        Blocks dropped because their checksum did not match.
    bytes_skipped:
        Bytes that were not part of a reported frame and not idle zeros:
        garbage, dropped blocks, a truncated frame at ``close()``.
    idle_bytes:
        Zero bytes between frames (idle SPI, I2C padding, UART's idle word).
    resyncs:
        Times the decoder rejected a sync it had found (a failed block, a
        start word that began no frame) and searched again from the next byte.
    implausible:
        Blocks dropped although their checksum matched, because a field was
        outside Pixy's ranges (see :meth:`Decoder.block_ok`): damage the
        plain-sum checksum let through, or a sender that is no Pixy.
    frames_split:
        Frames reported at ``max_blocks`` blocks whose blocks went on in a
        new frame (a real Pixy 1 never sends more than 100).
    """

    frames: int = 0
    blocks: int = 0
    checksum_errors: int = 0
    bytes_skipped: int = 0
    idle_bytes: int = 0
    resyncs: int = 0
    implausible: int = 0
    frames_split: int = 0


def encode_frame(blocks: Iterable[Block], link: Wire = "uart") -> bytes:
    """One frame exactly as Pixy 1 sends it: frame-start word, then each block with its checksum.

    Parameters
    ----------
    blocks:
        :class:`pyxy.Block` objects (a pipeline's :class:`pyxy.Blocks` as
        is), sent in the order given. Signatures 1..7 become normal blocks
        and must have angle 0; larger signatures are colour codes and carry
        their angle. Area, centroid, index and age are not on the Pixy 1
        wire and are ignored.
    link:
        ``"uart"`` or ``"i2c"`` (words low byte first) or ``"spi"`` (high
        byte first).

    Returns
    -------
    bytes
        The frame; empty for no blocks (Pixy sends nothing then).

    Raises
    ------
    ProtocolError
        A field does not fit its word (x, y, width, height, signature
        0..65535, angle -32768..32767), the signature is 0, or a normal
        block has an angle. pyxy does not rescale: Pixy's own frame is
        320x200, and only values inside it can never be mistaken for a sync
        word by a receiver.
    """
    order = byte_order(link)
    normal = struct.Struct(order + "7H")
    colour = struct.Struct(order + "7Hh")
    parts = []
    for i, block in enumerate(blocks):
        if not isinstance(block, Block):
            raise TypeError(f"blocks[{i}] must be a pyxy.Block, got {type(block).__name__}")
        signature = check_int(block.signature, f"blocks[{i}].signature", minimum=1, maximum=0xFFFF, error=ProtocolError)
        x = check_int(block.x, f"blocks[{i}].x", minimum=0, maximum=0xFFFF, error=ProtocolError)
        y = check_int(block.y, f"blocks[{i}].y", minimum=0, maximum=0xFFFF, error=ProtocolError)
        width = check_int(block.width, f"blocks[{i}].width", minimum=0, maximum=0xFFFF, error=ProtocolError)
        height = check_int(block.height, f"blocks[{i}].height", minimum=0, maximum=0xFFFF, error=ProtocolError)
        total = signature + x + y + width + height
        if signature <= MAX_NORMAL_SIGNATURE:
            if block.angle:
                raise ProtocolError(
                    f"blocks[{i}] has signature {signature} (a normal block, 1..7), which carries no angle, "
                    f"but angle={block.angle!r}; only colour codes (signature > 7) send an angle"
                )
            parts.append(normal.pack(Word.PIXY_START_WORD, total & 0xFFFF, signature, x, y, width, height))
        else:
            angle = check_int(block.angle, f"blocks[{i}].angle", minimum=-0x8000, maximum=0x7FFF, error=ProtocolError)
            checksum = (total + angle) & 0xFFFF
            parts.append(colour.pack(Word.PIXY_START_WORD_CC, checksum, signature, x, y, width, height, angle))
    if not parts:
        return b""
    return struct.pack(order + "H", Word.PIXY_START_WORD) + b"".join(parts)


class Decoder:
    """Frames from Pixy 1 bytes, fed in chunks of any size.

    Parameters
    ----------
    link:
        ``"uart"``, ``"i2c"`` or ``"spi"``; sets the byte order.
    max_blocks:
        The most blocks a frame may hold (default 100, :data:`MAX_FRAME_BLOCKS`,
        the most a Pixy 1 sends); a longer frame is reported at this size
        and its blocks go on in a new frame (``stats.frames_split``).
    frame_size:
        ``(width, height)`` the blocks must lie in (default 320x200,
        :data:`FRAME_SIZE`, Pixy 1's frame); give a larger one to read an
        emulator that serves larger frames.

    Attributes
    ----------
    stats:
        :class:`DecoderStats`: frames, blocks, checksum errors, bytes
        skipped, idle bytes, resyncs, implausible blocks, split frames.

    Examples
    --------
    >>> data = bytes.fromhex("55aa56aa5103e3001101aa001900080092000000")
    >>> decoder = Decoder("uart")
    >>> [frame.blocks[0].signature for frame in decoder.feed(data)]
    [227]
    >>> decoder.close()
    []
    """

    __slots__ = (
        "_buf", "_carried", "_carry", "_closed", "_dropped", "_frame_size", "_high", "_int16", "_max_blocks",
        "_next", "_open", "_pos", "_start", "_uint16", "_window", "stats",
    )  # fmt: skip

    def __init__(
        self, link: Wire = "uart", *, max_blocks: int = MAX_FRAME_BLOCKS, frame_size: tuple[int, int] = FRAME_SIZE
    ) -> None:
        order = byte_order(link)
        self._max_blocks = check_int(max_blocks, "max_blocks", minimum=1)
        self._frame_size = check_frame_size(frame_size)
        self._start = struct.pack(order + "H", Word.PIXY_START_WORD)
        self._high = 0 if order == ">" else 1  # where in a word its high byte sits
        self._window = struct.Struct(order + "9H").unpack_from  # what Decoder._scan looks at
        self._uint16 = np.dtype(order + "u2")
        self._int16 = np.dtype(order + "i2")
        self._buf = bytearray()  # bytes not decided yet (shorter than a block)
        self._pos = 0  # scan offset in _buf
        self._open = False  # a frame has started and its end is not seen yet
        self._next = 0  # where the open frame's next block would start
        self._dropped = 0  # checksum failures in the open frame
        self._carry: list[np.ndarray] = []  # the open frame's blocks from earlier calls, one array per call
        self._carried = 0  # how many blocks _carry holds
        self._closed = False
        self.stats = DecoderStats()

    def feed(self, data: BytesLike) -> list[Frame]:
        """Add bytes; return the frames completed so far, in order.

        Never raises on what the bytes contain: garbage is skipped and counted
        in :attr:`stats`.

        Raises
        ------
        ParameterTypeError
            ``data`` is not bytes-like (a TypeError).
        ProtocolError
            The decoder was closed.
        """
        data = as_bytes(data)
        if self._closed:
            raise ProtocolError("feed() after close(): make a new Decoder for a new stream")
        return self._run(data, final=False)

    def block_ok(self, block: Block) -> bool:
        """Whether ``block`` has every field in the ranges this decoder accepts.

        A normal block (sync ``aa55``) has signature 1..7; a colour-code
        block (``aa56``, signature above 7) has 2 to 5 octal digits 1..7 and
        an angle in -180..180. x and y lie inside the frame (0..319,
        0..199 by default); width is 0..320 and height 1..200. Width 0 is
        real: the firmware sends ``right - left`` (its edges inclusive), so a
        blob one column wide has width 0 (``pyxy.firmware`` sends the same);
        the height of a blob is at least 2 there, since blobs of 1 or 2 rows
        are dropped, and pyxy's own pipeline never sends height 0.
        """
        width, height = self._frame_size
        signature, angle = int(block.signature), int(block.angle)
        if SIGNATURE_KINDS[signature & 0xFFFF] == SignatureKind.NORMAL:
            plausible = angle == 0 and 0 < signature
        else:
            plausible = (
                SIGNATURE_KINDS[signature & 0xFFFF] == SignatureKind.COLOR_CODE and -MAX_ANGLE <= angle <= MAX_ANGLE
            )
        return (
            plausible
            and 0 <= signature <= 0xFFFF
            and 0 <= block.x < width
            and 0 <= block.y < height
            and 0 <= block.width <= width
            and 0 < block.height <= height
        )

    def close(self) -> list[Frame]:
        """End of the stream: return the last frame, if it was complete.

        A trailing partial block is counted in ``stats.bytes_skipped``.
        Calling ``close()`` again returns ``[]``.
        """
        if self._closed:
            return []
        frames = self._run(b"", final=True)
        self._closed = True
        return frames

    def _run(self, data: bytes | bytearray, final: bool) -> list[Frame]:
        if self._buf:
            self._buf += data
            buf: bytes | bytearray = self._buf
        else:  # nothing pending: scan the caller's bytes without copying them
            buf = data
        found: list[int] = []  # offsets of good blocks in buf: p for a normal block, ~p for a colour code
        ends: list[int] = []  # finished frames, three ints each: their blocks are found[a:b]; dropped
        carried_before = bool(self._open and self._carry)  # the first frame to finish starts with _carry
        first, carried = self._scan(buf, final, found, ends)
        frames = self._frames(buf, found, ends, carried_before, first, carried)
        # Keep only the undecided tail; positions become relative to it.
        cut = self._pos
        if buf is self._buf:
            del self._buf[:cut]
        else:
            self._buf = bytearray(buf[cut:])
        self._next -= cut
        self._pos = 0
        return frames

    def _scan(self, buf: bytes | bytearray, final: bool, found: list[int], ends: list[int]) -> tuple[int, bool]:
        # One pass of the state machine in the module docstring. Each turn
        # looks at one place c (the open frame's next block, or the next start
        # word the search finds) and either consumes at least one byte or
        # stops for more data, so the loop is linear in len(buf).
        #
        # The nine words from c decide what is there (a block, a frame start,
        # a stray or lone start word, or the end of a frame), so a decision
        # waits until 18 bytes are there, except "the frame ended", which one
        # word decides (an idle UART sends one zero word per frame). close()
        # pads the tail with zeros, which are never a sync, and checks blocks
        # against the real length.
        n = len(buf)
        if final:
            buf = bytes(buf) + bytes(_WINDOW_SIZE)
        pos, is_open, nxt, dropped = self._pos, self._open, self._next, self._dropped
        first = 0  # found[first:] belong to the open frame
        carried = bool(is_open and self._carry)  # the open frame has blocks from earlier calls
        room = self._max_blocks - (self._carried if carried else 0)  # blocks the open frame may still take
        frame_width, frame_height = self._frame_size
        kinds = SIGNATURE_KINDS
        low_angle = 0x10000 - MAX_ANGLE  # the wire word of angle -180
        start, hi = self._start, self._high
        lo = 1 - hi
        window = self._window
        normal, colour = int(Word.PIXY_START_WORD), int(Word.PIXY_START_WORD_CC)
        last = n - _WINDOW_SIZE if not final else n  # the window fits at c <= last
        need, end_of_frame, block, lone, frame_start, stray, finish = range(7)
        normal_size, colour_size = _NORMAL_SIZE, _CC_SIZE
        append = found.append
        checksum_errors = resyncs = skipped = idle = implausible = splits = 0
        sum_ok, signature, x, y, width, height, angle = False, 0, 0, 0, 0, 0, 0

        while True:
            if is_open and pos >= nxt:
                c, searched = nxt, False
            elif is_open:  # after a dropped block: a start word before nxt comes first
                c = buf.find(start, pos, nxt + 1)
                searched = c >= 0
                if not searched:
                    c = nxt
            else:
                c = buf.find(start, pos)
                if c < 0 or c >= n:
                    end = n if final else max(pos, n - 1)  # the last byte may begin a start word
                    s, q = count_skipped(buf, pos, end, _IDLE)
                    skipped, idle, pos = skipped + s, idle + q, end
                    break
                searched = True

            p = size = 0
            if c <= last:
                w0, w1, w2, w3, w4, w5, w6, w7, w8 = window(buf, c)
                if w0 == normal:
                    if w1 == colour:
                        action, p, size = frame_start, c + 2, colour_size
                        sum_ok = (w3 + w4 + w5 + w6 + w7 + w8) & 0xFFFF == w2
                        signature, x, y, width, height, angle = w3, w4, w5, w6, w7, w8
                    elif w1 == normal:
                        if w2 == normal or w2 == colour:
                            action = stray  # aa55 aa55 aa5x: the frame starts one word later
                        else:
                            action, p, size = frame_start, c + 2, normal_size
                            sum_ok = (w3 + w4 + w5 + w6 + w7) & 0xFFFF == w2
                            signature, x, y, width, height = w3, w4, w5, w6, w7
                    elif searched:
                        action = lone  # a start word followed by no sync starts nothing
                    else:
                        action, p, size = block, c, normal_size
                        sum_ok = (w2 + w3 + w4 + w5 + w6) & 0xFFFF == w1
                        signature, x, y, width, height = w2, w3, w4, w5, w6
                elif w0 == colour:  # only at nxt: the search finds PIXY_START_WORD only
                    action, p, size = block, c, colour_size
                    sum_ok = (w2 + w3 + w4 + w5 + w6 + w7) & 0xFFFF == w1
                    signature, x, y, width, height, angle = w2, w3, w4, w5, w6, w7
                else:
                    action = end_of_frame  # after a block, a word that is no sync ends the frame
            elif not searched and c + 2 <= n and not (buf[c + hi] == _SYNC_HIGH and buf[c + lo] in _SYNC_LOWS):
                action = end_of_frame
            else:
                action = need
            if size and p + size > n:  # only at close(): the stream ends inside this block
                action = finish

            if action == block or action == frame_start:
                if action == frame_start:
                    if is_open and (carried or len(found) > first):
                        ends += (first, len(found), dropped)
                    is_open, carried, dropped, first, room = True, False, 0, len(found), self._max_blocks
                # Pixy's ranges (Decoder.block_ok), inline: this runs once per block.
                if (
                    sum_ok
                    and x < frame_width
                    and y < frame_height
                    and width <= frame_width
                    and 0 < height <= frame_height
                    and (
                        kinds[signature] == 1  # SignatureKind.NORMAL
                        if size == normal_size
                        else kinds[signature] == 2 and (angle <= MAX_ANGLE or angle >= low_angle)
                    )
                ):
                    if c > pos:
                        s, q = count_skipped(buf, pos, c, _IDLE)
                        skipped, idle = skipped + s, idle + q
                    append(p if size == normal_size else ~p)
                    pos = nxt = p + size
                    room -= 1
                    if not room:  # the most blocks a Pixy sends: report the frame, go on in a new one
                        ends += (first, len(found), dropped)
                        carried, dropped, first, room = False, 0, len(found), self._max_blocks
                        splits += 1
                else:
                    if sum_ok:
                        implausible += 1
                    else:
                        checksum_errors += 1
                    dropped += 1
                    resyncs += 1
                    s, q = count_skipped(buf, pos, c + 1, _IDLE)
                    skipped, idle = skipped + s, idle + q
                    pos, nxt = c + 1, p + size  # search on from the next byte; the frame may go on at nxt
                continue
            if action == need:
                if searched and c > pos:  # nothing before c can start a frame any more
                    s, q = count_skipped(buf, pos, c, _IDLE)
                    skipped, idle, pos = skipped + s, idle + q, c
                break
            if is_open and action != lone:
                # The open frame ends here; report it if any block survived.
                if carried or len(found) > first:
                    ends += (first, len(found), dropped)
                is_open = carried = False
            if action == finish:
                s, q = count_skipped(buf, pos, n, _IDLE)
                skipped, idle, pos = skipped + s, idle + q, n
                break
            if action == end_of_frame:
                continue  # the search resumes from pos
            resyncs += 1  # a lone or stray start word
            end = c + (1 if action == lone else 2)
            s, q = count_skipped(buf, pos, end, _IDLE)
            skipped, idle, pos = skipped + s, idle + q, end

        self._pos, self._open, self._next, self._dropped = pos, is_open, nxt, dropped
        stats = self.stats
        stats.checksum_errors += checksum_errors
        stats.resyncs += resyncs
        stats.bytes_skipped += skipped
        stats.idle_bytes += idle
        stats.implausible += implausible
        stats.frames_split += splits
        return first, carried

    def _frames(
        self,
        buf: bytes | bytearray,
        found: list[int],
        ends: list[int],
        carried_before: bool,
        first: int,
        carried: bool,
    ) -> list[Frame]:
        # Turn the block offsets of one call into Frames and keep the open
        # frame's blocks for the next call. Blocks are gathered by numpy in
        # batches of whole frames, about BATCH_BLOCKS each, so each array stays
        # in cache while its fields are filled; each Frame holds a slice.
        make = _make_frame
        frames: list[Frame] = []
        limits = ends[1::3]  # where each finished frame's blocks end in found (ascending)
        done = 0
        while done < len(limits):
            a = ends[3 * done]
            stop = max(bisect.bisect_right(limits, a + BATCH_BLOCKS, done), done + 1)
            array = self._gather(buf, found[a : limits[stop - 1]])
            frames += [make(array[ends[i] - a : ends[i + 1] - a], ends[i + 2]) for i in range(3 * done, 3 * stop, 3)]
            done = stop
        blocks = limits[-1] - ends[0] if ends else 0  # the frames' blocks are consecutive in found
        if ends and carried_before:
            rows = np.concatenate([*self._carry, frames[0].array])  # once per frame: linear in its size
            rows.setflags(write=False)
            blocks += len(rows) - len(frames[0])
            frames[0] = make(rows, frames[0].dropped_blocks)
        if not (self._open and carried):  # the carried frame is over
            self._carry = []
            self._carried = 0
        if self._open and len(found) > first:
            self._carry.append(self._gather(buf, found[first:]))
            self._carried += len(found) - first
        self.stats.frames += len(frames)
        self.stats.blocks += blocks
        return frames

    def _gather(self, buf: bytes | bytearray, found: list[int]) -> np.ndarray:
        # found holds p (normal block) or ~p (colour code) for each good
        # block at buf[p]; its six field words follow the sync and checksum.
        offsets = np.array(found, np.int64)
        colour = offsets < 0
        index = np.where(colour, ~offsets, offsets)[:, None] + (4 + _FIELD_BYTES)
        data = np.frombuffer(buf, np.uint8)
        np.minimum(index, len(data) - 1, out=index)  # a normal block at the very end has no 6th word
        raw = data[index]
        del data  # release buf before the caller resizes it
        words = raw.view(self._uint16)
        array = new_block_array(len(found))
        for k, name in enumerate(WIRE_FIELDS[:5]):
            array[name] = words[:, k]
        array["angle"] = np.where(colour, raw.view(self._int16)[:, 5], 0)
        array.setflags(write=False)
        return array


def decode(
    data: BytesLike,
    link: Wire = "uart",
    *,
    max_blocks: int = MAX_FRAME_BLOCKS,
    frame_size: tuple[int, int] = FRAME_SIZE,
) -> list[Frame]:
    """All frames in ``data``, as ``Decoder(link, max_blocks=..., frame_size=...)`` fed ``data`` and closed.

    Examples
    --------
    >>> capture = bytes.fromhex("55aa56aa5103e3001101aa00190008009200")
    >>> block = decode(capture, "uart")[0].blocks[0]
    >>> (oct(block.signature), block.x, block.y, block.width, block.height, block.angle)
    ('0o343', 273, 170, 25, 8, 146)
    """
    decoder = Decoder(link, max_blocks=max_blocks, frame_size=frame_size)
    with paused_gc():
        return decoder.feed(data) + decoder.close()


_RENAMED = {"Link": ("Wire", Wire), "LINKS": ("WIRES", WIRES)}


def __getattr__(name: str) -> object:
    # The old names of Wire and WIRES, which read as if they were pyxy.devices.Link (the byte pipe).
    if name in _RENAMED:
        new, value = _RENAMED[name]
        warnings.warn(
            f"pyxy.protocol.pixy1.{name} is deprecated; use pyxy.protocol.pixy1.{new}",
            DeprecationWarning,
            stacklevel=2,
        )
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
