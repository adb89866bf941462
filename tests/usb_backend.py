"""A pyusb backend that presents an emulated Pixy (CMUcam5) or Pixy2 as a USB device, for the tests.

pyusb's own extension point: ``usb.core.find(backend=PixyBackend([...]))``.
Nothing of pyusb is mocked; pyusb's ``Device``, descriptors, claiming and
transfers run as they do on libusb, and this backend answers below them.
The camera behind the endpoints is pyxy's own emulated one,
:class:`pyxy.devices.chirp_server.ChirpDevice` (the same that ``pyxy
emulate --protocol chirp`` serves on a pseudo-terminal); this file adds only
the USB device: descriptors, the firmware's transfer sizes and USB failures.

Data flow::

    host bulk OUT 0x02 --> EmulatedPixy.out_transfer: the device's reads (first exactly 64 bytes, then the rest
        in one transfer, as the firmware arms them) --> ChirpDevice.handle(message) --> response bytes
    response --> packets of wMaxPacketSize (512), no zero-length packet --> host bulk IN 0x82:
        a transfer ends at a short packet or a full buffer; a packet larger than the room left overflows

USB failures are raised as libusb1's backend raises them (``USBError`` with
libusb's code and the errno): permission denied at open, interface busy,
device unplugged, timeouts (after really waiting the timeout, as libusb does).
"""

from __future__ import annotations

import errno
import struct
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import usb.backend
import usb.core

from pyxy.devices.chirp_server import ChirpDevice
from pyxy.errors import ProtocolError
from pyxy.protocol import chirp

PACKET = 512  # bulk wMaxPacketSize at high speed


def usb_error(message: str, code: int, number: int) -> usb.core.USBError:
    return usb.core.USBError(message, code, number)


# --------------------------------------------------------------------------- the USB device


@dataclass
class EmulatedPixy:
    """One emulated camera on the bus: its descriptors' variable parts, its USB state and its Chirp model."""

    model: ChirpDevice = field(default_factory=ChirpDevice)
    bus: int = 1
    address: int = 7
    vendor: int = 0xB1AC
    product: int = 0xF000
    permission_denied: bool = False
    busy: bool = False
    unplugged: bool = False
    silent: bool = False  # the firmware answers nothing
    hold: bool = False  # answers are kept back until release()
    unplug_on: str | None = None  # unplug when this procedure is called
    violations: list[str] = field(default_factory=list)
    resets: int = 0
    opened: int = 0
    claimed: set[int] = field(default_factory=set)
    configuration: int = 0
    _partial: bytearray = field(default_factory=bytearray)
    _remaining: int = 0
    _packets: deque[bytes] = field(default_factory=deque)
    _held: list[bytes] = field(default_factory=list)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def out_transfer(self, data: bytes) -> None:
        if not self._remaining:
            if len(data) != chirp.CHUNK_SIZE:
                self.violations.append(f"first transfer of {len(data)} bytes, not 64")
                return
            start, _, _, _, length = struct.unpack_from("<IBBhI", data)
            if start != chirp.START_CODE:
                return  # the firmware drops it and reads again
            self._partial = bytearray(data)
            self._remaining = max(0, chirp.HEADER_SIZE + length - chirp.CHUNK_SIZE)
            if self._remaining:
                return
        else:
            if len(data) != self._remaining:
                self.violations.append(f"remainder of {len(data)} bytes, {self._remaining} expected")
                self._remaining = 0
                return
            self._partial += data
            self._remaining = 0
        try:
            call = chirp.decode_message(bytes(self._partial))
        except ProtocolError:
            return  # the firmware cannot parse it and says nothing
        if self.unplug_on is not None and isinstance(call, chirp.Call) and call.type == chirp.MessageType.CALL:
            names = self.model.names
            if 0 <= call.proc < len(names) and names[call.proc] == self.unplug_on:
                self.unplugged = True
                return
        response = None if self.silent else self.model.handle(call)
        if response is not None:
            wire = chirp.encode_message(response)
            if self.hold:
                self._held.append(wire)
            else:
                self.queue(wire)

    def queue(self, wire: bytes) -> None:
        """Send a message as the device does: 64 bytes, then the rest as 512-byte packets, a short last one."""
        with self._lock:
            self._packets.append(wire[: chirp.CHUNK_SIZE])
            rest = wire[chirp.CHUNK_SIZE :]
            for i in range(0, len(rest), PACKET):
                self._packets.append(rest[i : i + PACKET])

    def frame(self, image: Any) -> None:
        """The camera sees a new frame; a Pixy 1 streams its blocks to a connected host."""
        wire = self.model.new_frame(image)
        if wire is not None:
            self.queue(wire)

    def release(self) -> None:
        """Send the answers held back (late answers)."""
        for wire in self._held:
            self.queue(wire)
        self._held.clear()

    def in_transfer(self, size: int, timeout_ms: int) -> bytes:
        if timeout_ms == 0:
            raise AssertionError("the host asked for a read without a timeout")
        deadline = time.monotonic() + timeout_ms / 1000
        got = bytearray()
        while True:
            if self.unplugged:
                raise usb_error("No such device (it may have been disconnected)", -4, errno.ENODEV)
            with self._lock:
                packet = self._packets.popleft() if self._packets else None
            if packet is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise usb.core.USBTimeoutError("Operation timed out", -7, errno.ETIMEDOUT)
                time.sleep(min(left, 0.002))
                continue
            if len(got) + len(packet) > size:
                raise usb_error("Overflow", -8, errno.EOVERFLOW)
            got += packet
            if len(packet) < PACKET or len(got) == size:
                return bytes(got)


def _endpoint(address: int, attributes: int, size: int) -> SimpleNamespace:
    return SimpleNamespace(
        bLength=7,
        bDescriptorType=5,
        bEndpointAddress=address,
        bmAttributes=attributes,
        wMaxPacketSize=size,
        bInterval=2 if attributes == 3 else 0,
        bRefresh=0,
        bSynchAddress=0,
        extra_descriptors=[],
    )


# Interface 0: interrupt IN 0x81 (unused); interface 1: bulk OUT 0x02, bulk IN 0x82 (spec §1.2).
_ENDPOINTS = {0: [_endpoint(0x81, 3, 16)], 1: [_endpoint(0x02, 2, PACKET), _endpoint(0x82, 2, PACKET)]}
_STRINGS = {1: "Charmed Labs", 2: "Pixy", 3: "DEMO 0.0"}


class PixyBackend(usb.backend.IBackend):  # type: ignore[misc]
    """A pyusb backend whose bus holds the given emulated cameras."""

    def __init__(self, cameras: list[EmulatedPixy] | None = None) -> None:
        super().__init__()
        self.cameras = list(cameras or [])

    def enumerate_devices(self) -> Iterator[EmulatedPixy]:
        return iter([c for c in self.cameras if not c.unplugged])

    def get_parent(self, dev: EmulatedPixy) -> None:
        return None

    def get_device_descriptor(self, dev: EmulatedPixy) -> SimpleNamespace:
        return SimpleNamespace(
            bLength=18,
            bDescriptorType=1,
            bcdUSB=0x0200,
            bDeviceClass=0xFF,
            bDeviceSubClass=0x01,
            bDeviceProtocol=0,
            bMaxPacketSize0=64,
            idVendor=dev.vendor,
            idProduct=dev.product,
            bcdDevice=0x0100,
            iManufacturer=1,
            iProduct=2,
            iSerialNumber=3,
            bNumConfigurations=1,
            address=dev.address,
            bus=dev.bus,
            port_number=1,
            port_numbers=(1,),
            speed=3,  # high speed
        )

    def get_configuration_descriptor(self, dev: EmulatedPixy, config: int) -> SimpleNamespace:
        if config != 0:
            raise IndexError(config)
        return SimpleNamespace(
            bLength=9,
            bDescriptorType=2,
            wTotalLength=9 + 2 * 9 + 3 * 7,
            bNumInterfaces=2,
            bConfigurationValue=1,
            iConfiguration=0,
            bmAttributes=0x80,
            bMaxPower=250,
            extra_descriptors=[],
        )

    def get_interface_descriptor(self, dev: EmulatedPixy, intf: int, alt: int, config: int) -> SimpleNamespace:
        if config != 0 or intf not in _ENDPOINTS or alt != 0:
            raise IndexError((intf, alt))
        return SimpleNamespace(
            bLength=9,
            bDescriptorType=4,
            bInterfaceNumber=intf,
            bAlternateSetting=0,
            bNumEndpoints=len(_ENDPOINTS[intf]),
            bInterfaceClass=0xFF,
            bInterfaceSubClass=0x01,
            bInterfaceProtocol=0,
            iInterface=0,
            extra_descriptors=[],
        )

    def get_endpoint_descriptor(self, dev: EmulatedPixy, ep: int, intf: int, alt: int, config: int) -> SimpleNamespace:
        return _ENDPOINTS[intf][ep]

    def _alive(self, dev: EmulatedPixy) -> None:
        if dev.unplugged:
            raise usb_error("No such device (it may have been disconnected)", -4, errno.ENODEV)

    def open_device(self, dev: EmulatedPixy) -> EmulatedPixy:
        self._alive(dev)
        if dev.permission_denied:
            raise usb_error("Access denied (insufficient permissions)", -3, errno.EACCES)
        dev.opened += 1
        return dev

    def close_device(self, dev_handle: EmulatedPixy) -> None:
        dev_handle.opened -= 1

    def set_configuration(self, dev_handle: EmulatedPixy, config_value: int) -> None:
        self._alive(dev_handle)
        dev_handle.configuration = config_value

    def get_configuration(self, dev_handle: EmulatedPixy) -> int:
        self._alive(dev_handle)
        return dev_handle.configuration

    def claim_interface(self, dev_handle: EmulatedPixy, intf: int) -> None:
        self._alive(dev_handle)
        if dev_handle.busy:
            raise usb_error("Resource busy", -6, errno.EBUSY)
        dev_handle.claimed.add(intf)

    def release_interface(self, dev_handle: EmulatedPixy, intf: int) -> None:
        self._alive(dev_handle)
        dev_handle.claimed.discard(intf)

    def reset_device(self, dev_handle: EmulatedPixy) -> None:
        self._alive(dev_handle)
        dev_handle.resets += 1

    def clear_halt(self, dev_handle: EmulatedPixy, ep: int) -> None:
        self._alive(dev_handle)

    def bulk_write(self, dev_handle: EmulatedPixy, ep: int, intf: int, data: Any, timeout: int) -> int:
        self._alive(dev_handle)
        assert ep == 0x02, f"bulk write to endpoint {ep:#x}"
        assert intf in dev_handle.claimed, "bulk write on an interface that is not claimed"
        assert timeout > 0, "a write without a timeout"
        dev_handle.out_transfer(bytes(data))
        return len(data)

    def bulk_read(self, dev_handle: EmulatedPixy, ep: int, intf: int, buff: Any, timeout: int) -> int:
        self._alive(dev_handle)
        assert ep == 0x82, f"bulk read from endpoint {ep:#x}"
        assert intf in dev_handle.claimed, "bulk read on an interface that is not claimed"
        data = dev_handle.in_transfer(len(buff), timeout)
        buff[: len(data)] = type(buff)(buff.typecode, data)
        return len(data)

    def ctrl_transfer(
        self,
        dev_handle: EmulatedPixy,
        bmRequestType: int,
        bRequest: int,
        wValue: int,
        wIndex: int,
        data: Any,
        timeout: int,
    ) -> int:
        self._alive(dev_handle)
        if bmRequestType == 0x80 and bRequest == 6 and wValue >> 8 == 3:  # GET_DESCRIPTOR(STRING)
            index = wValue & 0xFF
            body = struct.pack("<H", 0x0409) if index == 0 else _STRINGS[index].encode("utf-16-le")
            raw = bytes((2 + len(body), 3)) + body
            raw = raw[: len(data)]
            data[: len(raw)] = type(data)(data.typecode, raw)
            return len(raw)
        raise usb_error("Pipe error", -9, errno.EPIPE)
