"""Sans-IO codecs for the Pixy wire protocols: bytes in, typed objects out, and back.

Data flow::

    bytes from a Pixy 1 --pixy1.Decoder(link).feed()--> pixy1.Frame (.blocks: pyxy.Blocks)
    pyxy.Block objects  --pixy1.encode_frame(blocks, link)--> bytes a Pixy 1 host reads
    host commands       <--pixy1.encode_command / pixy1.CommandDecoder--> bytes
    bytes to/from Pixy2 --pixy2.Parser().feed()--> pixy2 packets (requests and replies)
    pixy2 packets       --pixy2.encode(packet)--> bytes
    Chirp (USB) calls   --chirp.encode_message / chirp.Session--> bytes
    bytes from USB      --chirp.Decoder().feed()--> chirp responses, XDATA (and Malformed reports)

No codec does I/O: a link (serial port, SPI, I2C, a capture file) hands
bytes to a decoder in chunks of any size and writes what an encoder returns.
Decoders never raise on what the line delivered; they skip garbage and count
it in their ``stats``. :class:`pyxy.errors.ProtocolError` is only for
mistakes of the calling program (a field that does not fit the wire).
"""

from pyxy.protocol import chirp, pixy1, pixy2

__all__ = ["chirp", "pixy1", "pixy2"]
