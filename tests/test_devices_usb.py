"""Tests for pyxy.devices.usb, .chirp and .camera: the USB link, the Chirp host and the camera, through pyusb itself.

pyusb runs unmodified on top of ``tests/usb_backend.PixyBackend``, a pyusb
backend that emulates the camera's USB device (descriptors, bulk endpoints,
the firmware's transfer rules) and answers Chirp calls. The same host also
runs over an in-memory byte stream, as over a pseudo-terminal.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("usb.core")

from pyxy import Block, Blocks
from pyxy.devices import Pixy2
from pyxy.devices.camera import ChirpCamera
from pyxy.devices.chirp import (
    ChirpHost,
    SerPacketLink,
    blocks_from_xdata,
    open_pixy2_usb,
    pixy2_over_chirp,
)
from pyxy.devices.chirp_server import ChirpDevice
from pyxy.devices.emulator import Pixy2Device
from pyxy.devices.links import Link, LoopbackLink
from pyxy.devices.usb import UDEV_RULE, UsbLink, list_cameras, udev_rule_path
from pyxy.errors import DeviceError, DeviceNotFound, DevicePermissionError, DeviceTimeout, PyxyError
from pyxy.firmware import FirmwareSignature, Params, write_prm
from pyxy.protocol import chirp, pixy2
from usb_backend import EmulatedPixy, PixyBackend

TIMEOUT = 0.3
#: Generous bound for "returned, did not hang": a call may take its timeout and the recovery's drain.
HANG = 5.0


@pytest.fixture
def camera() -> EmulatedPixy:
    return EmulatedPixy()


@pytest.fixture
def backend(camera: EmulatedPixy) -> PixyBackend:
    return PixyBackend([camera])


@pytest.fixture
def link(backend: PixyBackend) -> Iterator[UsbLink]:
    usb_link = UsbLink.find(backend=backend)
    yield usb_link
    usb_link.close()


@pytest.fixture
def host(link: UsbLink) -> Iterator[ChirpHost]:
    chirp_host = ChirpHost(link, timeout=TIMEOUT)
    yield chirp_host
    chirp_host.close()


# --------------------------------------------------------------------------- finding and opening


def test_list_and_find(camera: EmulatedPixy, backend: PixyBackend) -> None:
    dfu = EmulatedPixy(vendor=0x1FC9, product=0x000C, address=9)
    backend.cameras.append(dfu)
    (info,) = list_cameras(backend=backend)
    assert (info.bus, info.address, info.bootloader) == (1, 7, False)
    assert "bus 1 address 7" in str(info)
    assert [c.bootloader for c in list_cameras(backend=backend, bootloader=True)] == [False, True]
    with UsbLink.find(backend=backend, bus=1, address=7, reset=False) as usb_link:
        assert usb_link.device.idVendor == 0xB1AC
        assert usb_link.device.product == "Pixy"  # string descriptors through pyusb
        assert camera.configuration == 1
        assert camera.claimed == {1}
    assert camera.claimed == set()
    assert camera.opened == 0


def test_not_found_says_what_to_check() -> None:
    with pytest.raises(DeviceNotFound, match="plugged in") as info:
        UsbLink.find(backend=PixyBackend([]))
    assert isinstance(info.value, DeviceError)
    assert isinstance(info.value, PyxyError)
    dfu = EmulatedPixy(vendor=0x1FC9, product=0x000C)
    with pytest.raises(DeviceNotFound, match="firmware-update mode"):
        UsbLink.find(backend=PixyBackend([dfu]))
    with pytest.raises(DeviceNotFound, match="at bus 1 address 3"):
        UsbLink.find(backend=PixyBackend([EmulatedPixy()]), bus=1, address=3)


def test_permission_denied_says_how_to_fix_it(camera: EmulatedPixy, backend: PixyBackend) -> None:
    camera.permission_denied = True
    with pytest.raises(DevicePermissionError, match="udev") as info:
        UsbLink.find(backend=backend)
    assert isinstance(info.value, PermissionError)
    assert isinstance(info.value, DeviceError)
    assert udev_rule_path() in str(info.value)
    rule = Path(udev_rule_path()).read_text()
    assert UDEV_RULE in rule
    assert 'ATTR{idVendor}=="1fc9"' in rule


def test_busy_interface(camera: EmulatedPixy, backend: PixyBackend) -> None:
    camera.busy = True
    with pytest.raises(DeviceError, match="another program") as info:
        UsbLink.find(backend=backend)
    assert info.value.code == -6


@pytest.mark.parametrize(("reset", "expected"), [(True, 1), (False, 0)])
def test_reset_after_claim_is_a_choice(camera: EmulatedPixy, backend: PixyBackend, reset: bool, expected: int) -> None:
    with UsbLink.find(backend=backend, reset=reset):
        assert camera.resets == expected


def test_link_interface(link: UsbLink) -> None:
    assert isinstance(link, Link)
    assert link.read(64, 0.0) == b""  # nothing sent, a poll times out at once
    with pytest.raises(ValueError, match="n must be"):
        link.read(0, 0.1)


# --------------------------------------------------------------------------- Chirp over USB


def test_init_enumerate_and_call(camera: EmulatedPixy, host: ChirpHost) -> None:
    assert camera.model.connected
    assert not camera.model.hint_interest  # pyxy sends 0 to a Pixy2, as libpixyusb2
    response = host.call("version")
    assert response.values[0].to_numpy().tolist() == [3, 0, 18, 2, 3, 0]  # type: ignore[union-attr]
    assert host.session.procs["version"] == camera.model.names.index("version")
    assert host.proc_id("nothing_like_it") is None
    with pytest.raises(DeviceError, match="no procedure") as info:
        host.call("nothing_like_it")
    assert info.value.code == -7
    assert camera.violations == []


def test_close_says_goodbye(camera: EmulatedPixy, link: UsbLink) -> None:
    host = ChirpHost(link, timeout=TIMEOUT)
    host.close()
    assert not camera.model.connected  # INIT with block size 0
    with pytest.raises(DeviceError, match="closed"):
        host.call("version")


def test_raw_frame_stops_and_resumes(camera: EmulatedPixy, host: ChirpHost) -> None:
    device = ChirpCamera(host)
    assert device.is_pixy2
    frame = device.get_raw_frame()
    assert frame.pixels.shape == (208, 316)
    assert frame.pixels.dtype == np.uint8
    np.testing.assert_array_equal(frame.pixels, camera.model.raw_frame())
    assert (frame.fourcc, frame.flags) == ("BA81", 1)
    calls = camera.model.calls
    assert calls.index("stop") < calls.index("cam_getFrame") < calls.index("run")
    assert camera.model.running == 1
    window = device.get_raw_frame((0x21, 10, 4, 32, 16), stop=False)
    np.testing.assert_array_equal(window.pixels, camera.model.raw_frame()[4:20, 10:42])
    assert camera.violations == []  # every transfer had the size the firmware arms


def test_raw_frame_refused(camera: EmulatedPixy, host: ChirpHost) -> None:
    device = ChirpCamera(host)
    with pytest.raises(DeviceError, match="-1") as info:
        device.get_raw_frame((0x21, 300, 0, 100, 10))
    assert info.value.code == -1
    assert camera.model.running == 1  # resumed after the failure too


def test_parameters_read_and_written(camera: EmulatedPixy, host: ChirpHost) -> None:
    device = ChirpCamera(host)
    assert device.get_param("Min block area") == 20
    assert device.get_param("Signature 1 range") == 3.5
    assert device.get_param("Signature label 1") == ""
    assert device.get_param("signature1") == bytes(32)
    assert device.get_param("fwver") == (3, 0, 18)
    device.set_param("Min block area", 55)
    device.set_param("Signature label 1", "ball")
    signature = bytes(range(32))
    device.set_param("signature1", signature)
    assert device.get_param("Min block area") == 55
    assert device.get_param("Signature label 1") == "ball"
    assert device.get_param("signature1") == signature
    assert camera.model.params["Min block area"] == chirp.encode_blob([chirp.int32(55)])  # the type it had
    assert camera.model.reloads == 3
    with pytest.raises(DeviceError, match="prm_get") as info:
        device.get_param("No such thing")
    assert info.value.code == -1
    with pytest.raises(ValueError, match="3 values"):
        device.set_param("fwver", 1)
    with pytest.raises(ValueError, match="does not fit"):
        device.set_param("Min block area", "many")


def test_signatures_to_and_from_the_camera(camera: EmulatedPixy, host: ChirpHost, tmp_path: Path) -> None:
    device = ChirpCamera(host)
    assert device.get_signatures() == (FirmwareSignature.unset(),) * 7
    red = FirmwareSignature(2000, 9000, 5500, -6000, -1000, -3500, rgb=0xFF0000)
    device.set_signatures({1: red}, ranges=[2.5] * 7, labels=["red"])
    assert device.get_signatures()[0] == red
    assert device.get_param("Signature 1 range") == 2.5
    assert device.get_param("Signature label 1") == "red"
    reloads = camera.model.reloads
    # a .prm as `pyxy teach --firmware` writes it
    green = FirmwareSignature(-5000, -1000, -3000, -4000, 1000, -1500, rgb=0x00FF00)
    path = tmp_path / "sigs.prm"
    write_prm(path, {2: green}, Params(signature_ranges=4.0, min_block_area=33, max_blocks=50), ["", "lime"])
    device.upload_prm(path)
    assert device.get_signatures()[:2] == (FirmwareSignature.unset(), green)
    assert device.get_param("Min block area") == 33
    assert device.get_param("Max blocks") == 50
    assert device.get_param("Signature 2 range") == 4.0
    assert device.get_param("Signature label 2") == "lime"  # Pixy2 creates labels on prm_set
    assert camera.model.reloads == reloads + 1  # one reload for the whole upload


def test_pixy1_blocks_arrive_as_xdata() -> None:
    camera = EmulatedPixy(model=ChirpDevice(pixy2=False))
    with UsbLink.find(backend=PixyBackend([camera])) as usb_link:
        device = ChirpCamera(ChirpHost(usb_link, timeout=TIMEOUT, hint_interest=True))
        assert camera.model.hint_interest
        normal = [1, 10, 30, 20, 40, 2, 100, 110, 5, 9]  # signature, left, right, top, bottom
        code = [0o12, 50, 70, 60, 64, 45]  # and an angle
        message = chirp.XData(
            (
                chirp.type_hint("CCB2"),
                chirp.hinted(chirp.int8(1)),
                chirp.hinted(chirp.int16(320)),
                chirp.hinted(chirp.int16(200)),
                chirp.ints16(normal),
                chirp.ints16(code),
            )
        )
        camera.queue(chirp.encode_message(chirp.XData((chirp.type_hint("TEXT"), chirp.hinted(chirp.string("hi"))))))
        camera.queue(chirp.encode_message(message))
        blocks = device.get_pixy1_blocks()
        assert [(b.signature, b.x, b.y, b.width, b.height, b.angle) for b in blocks] == [
            (0o12, 60, 62, 20, 4, 45),
            (1, 20, 30, 20, 20, 0),
            (2, 105, 7, 10, 4, 0),
        ]
        # the same arrays without the hints, as a plain host gets them
        assert blocks_from_xdata(chirp.XData((chirp.ints16(normal),))) == Blocks.from_blocks(list(blocks)[1:])
        with pytest.raises(DeviceTimeout, match="block message"):
            device.get_pixy1_blocks(timeout=0.05)


# --------------------------------------------------------------------------- Pixy2's serial requests through ser_packet


def test_pixy2_client_over_usb(camera: EmulatedPixy, backend: PixyBackend) -> None:
    model_device: Pixy2Device = camera.model.device
    with Pixy2.open_usb(backend=backend, timeout=TIMEOUT) as pixy:
        assert isinstance(pixy.link, SerPacketLink)
        assert pixy.get_version() == model_device.version
        assert pixy.get_resolution() == (316, 208)
        pixy.set_led(1, 2, 3)
        pixy.set_lamp(True, False)
        pixy.set_servos(100, 900)
        pixy.set_camera_brightness(33)
        assert (model_device.led, model_device.lamp, model_device.servos, model_device.brightness) == (
            (1, 2, 3),
            (1, 0),
            (100, 900),
            33,
        )
        assert pixy.get_fps() == model_device.fps
        block = Block(signature=1, x=100, y=50, width=20, height=10, index=3, age=9)
        model_device.new_frame([block])
        (got,) = pixy.get_blocks()
        assert (got.signature, got.x, got.y, got.width, got.height, got.index, got.age) == (1, 100, 50, 20, 10, 3, 9)
        assert pixy.change_prog("line") == 1
        assert model_device.program.startswith("line")
        model_device.new_frame([], features=pixy2.FeaturesReply())
        assert pixy.get_main_features() == pixy2.FeaturesReply()
    assert not camera.model.connected
    assert camera.violations == []


def test_open_pixy2_usb_refuses_a_pixy1() -> None:
    with pytest.raises(DeviceError, match="Pixy 1"):
        open_pixy2_usb(backend=PixyBackend([EmulatedPixy(model=ChirpDevice(pixy2=False))]), timeout=TIMEOUT)


def test_pixy2_device_errors_are_device_errors(camera: EmulatedPixy, host: ChirpHost) -> None:
    pixy = pixy2_over_chirp(host.link, timeout=TIMEOUT)
    with pytest.raises(DeviceError) as info:
        pixy.change_prog("no_such_program")
    assert info.value.code == pixy2.ErrorCode.SER_ERROR_INVALID_REQUEST


# --------------------------------------------------------------------------- failures: nothing hangs


def test_silent_camera_times_out(camera: EmulatedPixy, host: ChirpHost) -> None:
    camera.silent = True
    start = time.monotonic()
    with pytest.raises(DeviceTimeout, match="version"):
        host.call("version")
    assert time.monotonic() - start < HANG
    assert host.stats.timeouts == 1
    camera.silent = False
    assert host.call("version").result == 0  # drained, INIT again, then the call
    assert host.stats.reinits == 1


def test_late_answer_is_not_taken_for_the_next_call(camera: EmulatedPixy, host: ChirpHost) -> None:
    device = ChirpCamera(host)
    camera.hold = True
    with pytest.raises(DeviceTimeout):
        device.get_param("Min block area")
    camera.hold = False
    camera.release()  # the answer to prm_get comes now, late
    assert device.running() == 1  # a different call gets its own answer
    assert host.stats.reinits == 1


def test_unplugged_mid_call(camera: EmulatedPixy, host: ChirpHost) -> None:
    camera.unplug_on = "cam_getFrame"
    device = ChirpCamera(host)
    start = time.monotonic()
    with pytest.raises(DeviceError, match="unplugged") as info:
        device.get_raw_frame(stop=False)
    assert info.value.code == -4
    with pytest.raises(DeviceError, match="unplugged"):
        host.call("version")
    assert time.monotonic() - start < HANG
    assert list_cameras(backend=PixyBackend([camera])) == []


def test_no_chirp_device_answers_init(camera: EmulatedPixy, backend: PixyBackend) -> None:
    camera.silent = True
    with UsbLink.find(backend=backend) as usb_link, pytest.raises(DeviceTimeout, match="INIT"):
        ChirpHost(usb_link, timeout=TIMEOUT)


# --------------------------------------------------------------------------- Pixy 1


def test_pixy1_over_usb() -> None:
    camera = EmulatedPixy(model=ChirpDevice(pixy2=False))
    with UsbLink.find(backend=PixyBackend([camera])) as usb_link:
        device = ChirpCamera(ChirpHost(usb_link, timeout=TIMEOUT))
        assert not device.is_pixy2
        assert device.version()[:3] == (2, 0, 19)
        frame = device.get_raw_frame()  # not hint-interested: Pixy 1 drops BA81 and the flags
        assert (frame.width, frame.height, frame.fourcc, frame.flags) == (320, 200, None, None)
        np.testing.assert_array_equal(frame.pixels, camera.model.raw_frame())
        assert device.get_param("Camera Brightness") == 50
        with pytest.raises(DeviceError, match="Pixy 1"):
            pixy2_over_chirp(usb_link, timeout=TIMEOUT)


# --------------------------------------------------------------------------- the same host over a byte stream


def _serve(end: LoopbackLink, model: ChirpDevice, stop: threading.Event) -> None:
    while not stop.is_set():
        data = end.read(4096, 0.02)
        for wire in model.receive_data(data) if data else []:  # sans-IO: bytes in, bytes out
            end.write(wire)


def test_chirp_host_over_a_byte_stream() -> None:
    host_end, device_end = LoopbackLink.pair()
    model = ChirpDevice()
    stop = threading.Event()
    thread = threading.Thread(target=_serve, args=(device_end, model, stop), daemon=True)
    thread.start()
    try:
        pixy = Pixy2.over_chirp(host_end, timeout=1.0)
        assert pixy.get_version() == model.device.version
        frame = ChirpCamera(pixy.link.host).get_raw_frame()  # type: ignore[attr-defined]
        np.testing.assert_array_equal(frame.pixels, model.raw_frame())
        pixy.close()
    finally:
        stop.set()
        thread.join(2)


def test_pixy1_client_over_usb() -> None:
    from pyxy import sample
    from pyxy.devices.camera import Pixy1
    from pyxy.firmware import mosaic, teach_frame, teach_region

    camera = EmulatedPixy(model=ChirpDevice(pixy2=False))
    with Pixy1.open_usb(backend=PixyBackend([camera]), timeout=TIMEOUT) as pixy:
        assert camera.model.hint_interest  # as libpixyusb: the block messages keep their FOURCC
        assert pixy.get_version() == (2, 0, 19)
        image = sample.astronaut()
        taught = teach_region(teach_frame(mosaic(image)), (10, 60, 20, 20))
        pixy.set_signatures({1: taught})
        camera.frame(image)  # older frames' messages are skipped for the newest
        camera.frame(image)
        blocks = pixy.get_blocks()
        assert [b.signature for b in blocks] == [b.signature for b in camera.model.blocks.to_blocks()]
        assert len(blocks) > 0
        pixy.set_led(0, 255, 0)
        assert camera.model.device.led == (0, 255, 0)
        pixy.set_servos(0, 1000)
        assert camera.model.device.servos == (0, 1000)
        with pytest.raises(ValueError, match="tilt"):
            pixy.set_servos(0, 1001)
    with pytest.raises(DeviceError, match="Pixy2"):
        Pixy1.open_usb(backend=PixyBackend([EmulatedPixy()]), timeout=TIMEOUT)
