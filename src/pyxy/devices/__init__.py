"""Real Pixy cameras from Python: links (serial, SPI, I2C, in memory) and host clients.

Data flow::

    Pixy2 client:  request --Pixy2Exchange (the rules: retries, errors, timeouts; no I/O)--> Send bytes
                   --link.write; link.read--> bytes --Pixy2Exchange.receive_data--> the reply or an error
    Pixy1Reader:   link.read --pixy1.Decoder--> frames; commands --encode_command--> link.write
    USB:           UsbLink (pyusb) --ChirpHost (chirp.Session)--> calls; Pixy2 through SerPacketLink (ser_packet);
                   ChirpCamera: raw frames, parameters

The optional parts (pyserial, spidev, smbus2, pyusb) load when a link is opened;
a missing one raises :class:`pyxy.errors.MissingExtraError` naming the extra.
"""

from __future__ import annotations

from pyxy.devices.camera import ChirpCamera
from pyxy.devices.chirp import ChirpHost, ChirpHostStats, SerPacketLink
from pyxy.devices.exchange import Pixy2Exchange
from pyxy.devices.links import EXTRAS, PIXY_I2C_ADDRESS, FdLink, I2cLink, Link, LoopbackLink, SerialLink, SpiLink
from pyxy.devices.pixy1 import Pixy1Reader
from pyxy.devices.pixy2 import Pixy2, Pixy2Stats
from pyxy.devices.usb import UsbCameraInfo, UsbLink, list_cameras

__all__ = [
    "EXTRAS",
    "PIXY_I2C_ADDRESS",
    "ChirpCamera",
    "ChirpHost",
    "ChirpHostStats",
    "FdLink",
    "I2cLink",
    "Link",
    "LoopbackLink",
    "Pixy1Reader",
    "Pixy2",
    "Pixy2Exchange",
    "Pixy2Stats",
    "SerPacketLink",
    "SerialLink",
    "SpiLink",
    "UsbCameraInfo",
    "UsbLink",
    "list_cameras",
]
