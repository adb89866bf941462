"""Pixy (CMUcam5) and Pixy2 on USB: a pyusb link with the interface of every pyxy link.

Data flow::

    UsbLink.find() --pyusb: VID b1ac / PID f000, configuration 1, interface 1--> bulk 0x02 out, 0x82 in
    link.write(message) --> one 64-byte bulk transfer, then the rest as a second
    link.read(n, timeout) --> one bulk transfer of max(n, 64) bytes (the excess kept for the next read)
    pyxy.devices.chirp.ChirpHost(link) --> Chirp calls; Pixy2 serial requests through ser_packet

:class:`UsbLink` has the interface of every pyxy link (``write``, ``read``,
``close``, see :mod:`pyxy.devices.links`), so the Chirp host in
:mod:`pyxy.devices.chirp` also runs over a pseudo-terminal or an in-memory
pair carrying the same bytes. What is USB-specific lives here:

- each ``write`` is one Chirp message: its first 64 bytes go as one bulk
  transfer and the rest, if any, as a second (the device arms its first read
  for exactly 64 bytes, spec §1.6);
- each ``read`` is one bulk transfer of at least 64 bytes (a smaller request
  could overflow on a 64-byte packet); bytes beyond ``n`` are kept for the
  next read. :class:`ChirpHost` asks for what completes the message
  (``Decoder.next_read_size``), so a read never waits for the next message;
- pyusb's timeouts are milliseconds and 0 means "forever" to libusb: a
  timeout of 0 s is sent as 1 ms, ``None`` as 0;
- libusb errors become pyxy errors: a timeout is ``b""`` from ``read`` and
  :class:`~pyxy.errors.DeviceTimeout` from ``write``; a camera that is
  gone (``ENODEV``), a stalled endpoint (``EPIPE``, cleared first) or any
  other failure is a :class:`~pyxy.errors.DeviceError` with the libusb code;
  ``EACCES`` when opening is a :class:`~pyxy.errors.DevicePermissionError`
  saying how to install the udev rule (``pyxy/data/60-pixy.rules``).

The spec leaves open whether the Linux reset after claiming (as every
upstream host does) is needed: ``UsbLink(reset=None)`` follows upstream
(reset on Linux, and on macOS right after opening), ``reset=False`` skips it.

pyusb is the extra ``usb`` (``pip install ".[usb]"``), which also brings
``libusb-package``, a libusb build for Windows and macOS; when it is there
its libusb is used, else pyusb finds the system's.
"""

from __future__ import annotations

import errno
import importlib
import math
import sys
import time
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from pyxy._validate import check_int, check_seconds
from pyxy.errors import (
    DeviceError,
    DeviceNotFound,
    DevicePermissionError,
    DeviceTimeout,
    MissingExtraError,
)
from pyxy.protocol import chirp

__all__ = [
    "CONFIGURATION",
    "DEFAULT_WRITE_TIMEOUT",
    "DFU_PRODUCT_ID",
    "DFU_VENDOR_ID",
    "ENDPOINT_IN",
    "ENDPOINT_OUT",
    "INTERFACE",
    "PRODUCT_ID",
    "UDEV_RULE",
    "VENDOR_ID",
    "UsbCameraInfo",
    "UsbLink",
    "list_cameras",
    "udev_rule_path",
]

#: Pixy 1 and Pixy2 with their normal firmware (pixydefs.h); the two cannot be told apart by USB.
VENDOR_ID = 0xB1AC
PRODUCT_ID = 0xF000
#: The NXP LPC43xx ROM bootloader a camera shows in firmware-update mode (not a Chirp device).
DFU_VENDOR_ID = 0x1FC9
DFU_PRODUCT_ID = 0x000C
CONFIGURATION = 1
#: The interface with the Chirp bulk endpoints (interface 0's interrupt endpoint is unused).
INTERFACE = 1
ENDPOINT_OUT = 0x02
ENDPOINT_IN = 0x82
#: What a Linux user installs to reach the camera without root (shipped as pyxy/data/60-pixy.rules).
UDEV_RULE = 'SUBSYSTEM=="usb", ATTR{idVendor}=="b1ac", ATTR{idProduct}=="f000", MODE="0666", TAG+="uaccess"'
#: Seconds a write may take when no timeout is given (upstream's CRP_SEND_TIMEOUT).
DEFAULT_WRITE_TIMEOUT = 1.0

_PERMISSION_HINT = (
    "the operating system refused access to the Pixy on USB ({detail}). "
    "On Linux install the udev rule and plug the camera in again: "
    "sudo cp {rule} /etc/udev/rules.d/ && sudo udevadm control --reload-rules"
)


def udev_rule_path() -> str:
    """Where the installed pyxy keeps its udev rule file (``60-pixy.rules``)."""
    from importlib import resources

    return str(resources.files("pyxy") / "data" / "60-pixy.rules")


def _require_usb() -> tuple[ModuleType, ModuleType]:
    try:
        core = importlib.import_module("usb.core")
        util = importlib.import_module("usb.util")
    except ImportError:
        raise MissingExtraError(
            "USB needs the optional package 'pyusb', which is not installed; install it with: pip install \".[usb]\"",
            "usb",
        ) from None
    return core, util


def _default_backend() -> Any:
    # libusb-package ships a libusb for Windows and macOS; else pyusb looks for the system's.
    try:
        libusb_package = importlib.import_module("libusb_package")
    except ImportError:
        return None
    try:
        return libusb_package.get_libusb1_backend()
    except Exception:  # a broken bundled library: fall back on pyusb's own search
        return None


def _error_code(exc: BaseException) -> int | None:
    code = getattr(exc, "backend_error_code", None)
    return int(code) if isinstance(code, int) else None


def _is(exc: BaseException, number: int, libusb_code: int) -> bool:
    return getattr(exc, "errno", None) == number or _error_code(exc) == libusb_code


@dataclass(frozen=True, slots=True)
class UsbCameraInfo:
    """A Pixy seen on USB (both cameras look the same here; :class:`ChirpCamera` tells them apart)."""

    bus: int | None
    address: int | None
    port_numbers: tuple[int, ...] | None
    bootloader: bool = False

    def __str__(self) -> str:
        where = f"bus {self.bus} address {self.address}" if self.bus is not None else "on USB"
        return f"Pixy {where}" + (" (firmware-update mode)" if self.bootloader else "")


def _find(backend: Any, find_all: bool, **match: Any) -> Any:
    core, _ = _require_usb()
    try:
        return core.find(find_all=find_all, backend=backend if backend is not None else _default_backend(), **match)
    except core.NoBackendError:
        raise MissingExtraError(
            "no libusb library was found for pyusb; install it (Debian/Ubuntu: sudo apt install libusb-1.0-0) "
            'or pip install ".[usb]", which brings one for Windows and macOS',
            "usb",
        ) from None


def list_cameras(*, backend: Any = None, bootloader: bool = False) -> list[UsbCameraInfo]:
    """The Pixy cameras on USB (with ``bootloader``, also those in firmware-update mode)."""
    ids = [(VENDOR_ID, PRODUCT_ID)] + ([(DFU_VENDOR_ID, DFU_PRODUCT_ID)] if bootloader else [])
    found = []
    for vendor, product in ids:
        for device in _find(backend, True, idVendor=vendor, idProduct=product):
            ports = getattr(device, "port_numbers", None)
            found.append(
                UsbCameraInfo(device.bus, device.address, tuple(ports) if ports else None, vendor == DFU_VENDOR_ID)
            )
    return found


def _ms(timeout: float | None) -> int:
    if timeout is None:
        return 0  # libusb: no timeout
    return max(1, math.ceil(timeout * 1000))


class UsbLink:
    """A Pixy's Chirp endpoints through pyusb (extra ``usb``), with the interface of every pyxy link.

    Parameters
    ----------
    device:
        A ``usb.core.Device``; use :meth:`find` to look one up.
    reset:
        Reset the device after claiming its interface as upstream hosts do
        on Linux (and right after opening on macOS); ``None`` (the default)
        follows upstream for this platform, ``False`` never resets.
    """

    def __init__(self, device: Any, *, reset: bool | None = None) -> None:
        self._core, self._util = _require_usb()
        self.device = device
        self._buffer = bytearray()
        self._closed = False
        self._gone = False
        platform = sys.platform
        try:
            if reset is not False and platform == "darwin":
                device.reset()
            device.set_configuration(CONFIGURATION)
            self._util.claim_interface(device, INTERFACE)
            if reset is True or (reset is None and platform.startswith("linux")):
                device.reset()  # pyusb claims the interface again on the next transfer
        except self._core.USBError as exc:
            self._dispose()
            raise self._open_error(exc) from None

    @classmethod
    def find(
        cls,
        *,
        bus: int | None = None,
        address: int | None = None,
        backend: Any = None,
        reset: bool | None = None,
    ) -> UsbLink:
        """The first Pixy on USB (or the one at ``bus``/``address``), opened.

        ``backend`` is a pyusb backend (default: libusb, from
        ``libusb-package`` when it is installed).

        Raises
        ------
        DeviceNotFound
            No Pixy is plugged in (or none at that bus and address).
        DevicePermissionError
            One is there but the OS refused access (the message says how to fix it).
        DeviceError
            Another program (PixyMon?) holds it, or USB failed otherwise.
        MissingExtraError
            pyusb or libusb is missing.
        """
        match: dict[str, Any] = {"idVendor": VENDOR_ID, "idProduct": PRODUCT_ID}
        if bus is not None:
            match["bus"] = bus
        if address is not None:
            match["address"] = address
        device = _find(backend, False, **match)
        if device is None:
            where = "" if bus is None and address is None else f" at bus {bus} address {address}"
            dfu = _find(backend, False, idVendor=DFU_VENDOR_ID, idProduct=DFU_PRODUCT_ID)
            hint = (
                "; one is in firmware-update mode (1fc9:000c): unplug it and plug it in without holding the button"
                if dfu is not None
                else "; is it plugged in (and powered: a Pixy2 needs a data cable, not a charging cable)?"
            )
            raise DeviceNotFound(f"no Pixy found on USB (vendor b1ac, product f000){where}{hint}")
        return cls(device, reset=reset)

    def _open_error(self, exc: BaseException) -> DeviceError:
        if _is(exc, errno.EACCES, -3):
            return DevicePermissionError(_PERMISSION_HINT.format(detail=exc, rule=udev_rule_path()), _error_code(exc))
        if _is(exc, errno.EBUSY, -6):
            return DeviceError(f"the Pixy on USB is in use by another program (PixyMon?): {exc}", _error_code(exc))
        if _is(exc, errno.ENODEV, -4):
            return DeviceNotFound(f"the Pixy went away while it was being opened: {exc}", _error_code(exc))
        return DeviceError(f"cannot open the Pixy on USB: {exc}", _error_code(exc))

    def _failed(self, exc: BaseException, what: str, endpoint: int) -> DeviceError:
        code = _error_code(exc)
        if _is(exc, errno.ENODEV, -4) or _is(exc, errno.ENOENT, -5):
            self._gone = True
            return DeviceError(f"USB {what}: the Pixy was unplugged ({exc})", code)
        if _is(exc, errno.EPIPE, -9):
            try:
                self.device.clear_halt(endpoint)
            except self._core.USBError:
                pass
            return DeviceError(f"USB {what}: the endpoint stalled and was cleared ({exc})", code)
        if _is(exc, errno.EACCES, -3):
            return DevicePermissionError(_PERMISSION_HINT.format(detail=exc, rule=udev_rule_path()), code)
        return DeviceError(f"USB {what} failed: {exc}", code)

    def _check_open(self) -> None:
        if self._closed:
            raise DeviceError("the USB link is closed")
        if self._gone:
            raise DeviceError("the Pixy was unplugged: open it again with UsbLink.find()", -4)

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """Send ``data`` (one Chirp message) as a 64-byte transfer and the rest, within ``timeout`` seconds.

        Raises
        ------
        DeviceTimeout
            The camera did not take it in time (default 1 s).
        DeviceError
            It was unplugged, or the transfer failed.
        """
        self._check_open()
        deadline = time.monotonic() + (DEFAULT_WRITE_TIMEOUT if timeout is None else max(0.0, timeout))
        view = memoryview(bytes(data))
        pieces = [view[: chirp.CHUNK_SIZE], view[chirp.CHUNK_SIZE :]] if len(view) > chirp.CHUNK_SIZE else [view]
        for piece in pieces:
            left = deadline - time.monotonic()
            try:
                if left <= 0:
                    raise DeviceTimeout("no time left")
                sent = self.device.write(ENDPOINT_OUT, piece, _ms(left))
            except self._core.USBTimeoutError:
                raise DeviceTimeout(f"USB write: the Pixy did not take {len(piece)} bytes within the timeout") from None
            except DeviceTimeout:
                raise DeviceTimeout(f"USB write: {len(view)} bytes not sent within the timeout") from None
            except self._core.USBError as exc:
                raise self._failed(exc, "write", ENDPOINT_OUT) from None
            if sent != len(piece):
                raise DeviceError(f"USB write: {sent} of {len(piece)} bytes went out")

    def read(self, n: int, timeout: float | None) -> bytes:
        """Up to ``n`` bytes: those kept from the last transfer, else one bulk transfer; ``b""`` on a timeout.

        Raises
        ------
        DeviceError
            The camera was unplugged, or the transfer failed.
        """
        n = check_int(n, "n", minimum=1)
        if timeout is not None:
            timeout = check_seconds(timeout, "timeout", allow_zero=True)
        if self._buffer:
            data = bytes(self._buffer[:n])
            del self._buffer[:n]
            return data
        self._check_open()
        try:
            got = self.device.read(ENDPOINT_IN, max(n, chirp.CHUNK_SIZE), _ms(timeout))
        except self._core.USBTimeoutError:
            return b""
        except self._core.USBError as exc:
            raise self._failed(exc, "read", ENDPOINT_IN) from None
        data = bytes(got)
        if len(data) > n:
            self._buffer += data[n:]
            data = data[:n]
        return data

    def _dispose(self) -> None:
        try:
            self._util.dispose_resources(self.device)
        except Exception:  # a device already gone: nothing left to release
            pass

    def close(self) -> None:
        """Release the interface and the device (idempotent)."""
        if not self._closed:
            self._closed = True
            self._dispose()

    def __enter__(self) -> UsbLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
