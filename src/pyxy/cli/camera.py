"""The ``pyxy camera`` verb: a real Pixy or Pixy2 on USB (or any Chirp byte stream), from the command line.

Data flow::

    --port PATH --> SerialLink (a pty from 'pyxy emulate --protocol chirp --pty', a USB-serial bridge)
    otherwise   --> UsbLink.find() (pyusb; the first Pixy on USB)
        --> ChirpHost (INIT) --> Pixy2 (has ser_packet) or Pixy 1
    list     list_cameras(): bus, address, firmware-update mode
    grab     cam_getFrame --> --out: the Bayer frame as the camera sent it (one byte a pixel, BGGR,
             a grey PNG); --rgb: the same demosaiced to RGB (OpenCV's bilinear); --sensor: the
             640x400 colour-program frame instead of the camera's raw frame
    blocks   the camera's own blocks (Pixy2 getBlocks through ser_packet; Pixy 1's block stream)
    upload   a .prm (pyxy teach --firmware, PixyMon) --> prm_set of signatures, ranges, labels and
             the colour parameters, one prm_reload; JSON signatures are converted first
    compare  get_sensor_frame + the camera's signatures and parameters --> pyxy.firmware.Pipeline
             (Pixy2: moved into 316x208, firmware_to_pixy2) versus the camera's own blocks: both
             tables and whether they match (each block paired with one of the same signature
             whose box edges are within --tolerance px); exit 1 when they do not

Each action's ``run_*`` function takes an optional ``link`` so tests (and programs) can hand it
any link, such as a UsbLink on a test backend. A camera that cannot be reached is one line on
stderr and exit 2: what was tried, the udev hint, and how to try against the emulator.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from pyxy.cli.console import Console, UsageError
from pyxy.cli.core import verb
from pyxy.cli.images import write_image
from pyxy.cli.outputs import check_out_file
from pyxy.cli.signature_files import read_signature_file
from pyxy.devices.links import Link
from pyxy.errors import DeviceError, DeviceNotFound, DeviceTimeout, MissingExtraError
from pyxy.images import demosaic

__all__ = [
    "camera_verb",
    "compare_blocks",
    "open_camera",
    "run_blocks",
    "run_compare",
    "run_grab",
    "run_list",
    "run_upload",
]

_EMULATOR_HINT = (
    "to try without a camera: 'pyxy emulate --protocol chirp --source IMAGE --pty' and then "
    "'pyxy camera ACTION --port' with the path it prints"
)


def _action_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--port", metavar="PATH", help="a Chirp byte stream (a pty from 'pyxy emulate --protocol chirp --pty') not USB"
    )
    parser.add_argument("--timeout", type=float, default=1.0, metavar="S", help="seconds per camera call (1)")
    # the output flags after the action too (pyxy camera blocks --json), as after any verb
    parser.add_argument("--json", action="store_true", default=argparse.SUPPRESS, help="results as JSON lines")
    parser.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="less on stderr")
    parser.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS, help="more on stderr")


def _camera_arguments(parser: argparse.ArgumentParser) -> None:
    actions = parser.add_subparsers(dest="action", metavar="ACTION", title="actions", parser_class=type(parser))
    sub = actions.add_parser("list", help="the Pixy cameras on USB")
    sub.add_argument("--bootloader", action="store_true", help="also cameras in firmware-update mode")
    _action_options(sub)
    sub = actions.add_parser("grab", help="a raw frame to a PNG (--out Bayer, --rgb demosaiced)")
    sub.add_argument("--out", metavar="PATH", help="the Bayer frame as sent, one grey byte a pixel (BGGR)")
    sub.add_argument("--rgb", metavar="PATH", help="the frame demosaiced to RGB")
    sub.add_argument("--sensor", action="store_true", help="the 640x400 colour-program frame (4 grabs)")
    _action_options(sub)
    sub = actions.add_parser("blocks", help="the camera's own blocks")
    _action_options(sub)
    sub = actions.add_parser("upload", help="upload signatures (a .prm from 'pyxy teach --firmware', or JSON)")
    sub.add_argument("file", metavar="FILE", help="signature file: PixyMon .prm or pyxy JSON")
    _action_options(sub)
    sub = actions.add_parser("compare", help="the camera's blocks against pyxy.firmware on its own frame")
    sub.add_argument("--tolerance", type=int, default=2, metavar="PX", help="box edges may differ by (2 px)")
    _action_options(sub)


# --------------------------------------------------------------------------- reaching the camera


class Camera:
    """An opened camera: its Chirp host, which model it is, and the client for its blocks."""

    def __init__(self, host: Any, pixy2: bool) -> None:
        from pyxy.devices.camera import ChirpCamera, Pixy1
        from pyxy.devices.chirp import SerPacketLink
        from pyxy.devices.pixy2 import Pixy2

        self.host = host
        self.pixy2 = pixy2
        self.pixy1 = None if pixy2 else Pixy1(host)
        self.chirp: ChirpCamera = self.pixy1 if self.pixy1 is not None else ChirpCamera(host)
        self.pixy2_client = Pixy2(SerPacketLink(host), timeout=host.timeout, checksum=False) if pixy2 else None
        self.name = "Pixy2" if pixy2 else "Pixy (CMUcam5)"

    def blocks(self) -> Any:
        """The camera's own blocks for one frame."""
        if self.pixy2_client is not None:
            return self.pixy2_client.get_blocks()
        assert self.pixy1 is not None
        return self.pixy1.get_blocks()

    def close(self) -> None:
        """Say goodbye and close the link."""
        self.host.close()


def _unreachable(what: str, exc: BaseException) -> UsageError:
    from pyxy.devices.usb import udev_rule_path

    reason = str(exc).rstrip(".")
    if isinstance(exc, DeviceNotFound):
        hint = f"on Linux without root install the udev rule {udev_rule_path()}; {_EMULATOR_HINT}"
    else:
        hint = _EMULATOR_HINT
    message = reason if isinstance(exc, DeviceNotFound) else f"cannot reach a camera {what}: {reason}"
    return UsageError(None, message, hint)


def open_camera(args: argparse.Namespace, link: Link | None = None) -> Camera:
    """The camera ``args`` names (``--port``, else the first on USB), or ``link`` when given; INIT sent.

    Raises
    ------
    UsageError
        No camera could be reached: one sentence saying what was tried and what to do.
    """
    from pyxy.devices.chirp import ChirpHost

    timeout = args.timeout
    if not timeout > 0:
        raise UsageError("--timeout", f"must be a number of seconds > 0, got {timeout}", "try --timeout 1")
    what = "on the given link"
    if link is None:
        if args.port:
            from pyxy.devices.links import SerialLink

            what = f"on {args.port}"
            try:
                link = SerialLink(args.port, 115200)
            except (OSError, DeviceError) as exc:
                raise UsageError("--port", f"cannot open {args.port!r}: {exc}", _EMULATOR_HINT) from None
        else:
            from pyxy.devices.usb import UsbLink

            what = "on USB"
            try:
                link = UsbLink.find()
            except (DeviceError, MissingExtraError) as exc:
                raise _unreachable(what, exc) from None
    try:
        host = ChirpHost(link, timeout=timeout)
        pixy2 = host.has("ser_packet")
    except (DeviceError, DeviceTimeout) as exc:
        link.close()
        raise _unreachable(what, exc) from None
    return Camera(host, pixy2)


def _with_camera(args: argparse.Namespace, link: Link | None, body: Callable[[Camera], int]) -> int:
    camera = open_camera(args, link)
    try:
        return body(camera)
    except (DeviceError, DeviceTimeout) as exc:
        raise UsageError(None, f"the {camera.name} failed: {exc}", "check the cable; rerun with --verbose") from None
    finally:
        camera.close()


# --------------------------------------------------------------------------- the actions


def run_list(args: argparse.Namespace, console: Console, backend: Any = None) -> int:
    """``pyxy camera list``: the cameras on USB (``backend``: a pyusb backend, for tests)."""
    from pyxy.devices.usb import list_cameras

    try:
        cameras = list_cameras(backend=backend, bootloader=args.bootloader)
    except (DeviceError, MissingExtraError) as exc:
        raise _unreachable("on USB", exc) from None
    if not cameras:
        console.error(f"no Pixy found on USB (vendor b1ac, product f000); {_EMULATOR_HINT}")
        return 1
    for info in cameras:
        if console.json:
            console.record({"bus": info.bus, "address": info.address, "bootloader": info.bootloader})
        else:
            console.result(str(info))
    return 0


def run_grab(args: argparse.Namespace, console: Console, link: Link | None = None) -> int:
    """``pyxy camera grab``: the raw frame (or the sensor frame) to PNG files."""
    if not args.out and not args.rgb:
        raise UsageError("--out", "grab needs --out (the Bayer frame) or --rgb (demosaiced)", "try --out raw.png")
    for path, flag in ((args.out, "--out"), (args.rgb, "--rgb")):
        if path:
            check_out_file(path, flag, "raw.png")

    def body(camera: Camera) -> int:
        start = time.perf_counter()
        bayer = camera.chirp.get_sensor_frame() if args.sensor else camera.chirp.get_raw_frame().pixels
        ms = (time.perf_counter() - start) * 1000
        if args.out:
            _write_grey(args.out, bayer, "--out")
        if args.rgb:
            write_image(args.rgb, demosaic(bayer), "--rgb")
        height, width = bayer.shape
        record = {"camera": camera.name, "width": width, "height": height, "ms": round(ms, 2)}
        record.update({k: v for k, v in (("out", args.out), ("rgb", args.rgb)) if v})
        if console.json:
            console.record(record)
        else:
            written = ", ".join(f"{p} ({kind})" for p, kind in ((args.out, "Bayer"), (args.rgb, "RGB")) if p)
            console.result(f"{camera.name}: a {width}x{height} frame in {ms:.1f} ms -> {written}")
        return 0

    return _with_camera(args, link, body)


def _write_grey(path: str, grey: np.ndarray, argument: str) -> None:
    import cv2

    from pyxy._atomic import write_atomic

    ok, data = cv2.imencode(".png" if not path.lower().endswith((".tif", ".tiff")) else ".tiff", grey)
    if not ok:
        raise UsageError(argument, f"cannot encode {path!r}", "use a .png name")
    try:
        write_atomic(path, data.tobytes())
    except OSError as exc:
        raise UsageError(argument, f"cannot write {path!r}: {exc.strerror or exc}", "check the folder") from None


def _block_rows(blocks: Any) -> list[dict[str, Any]]:
    rows = []
    for b in blocks:
        row = {"signature": b.signature, "x": b.x, "y": b.y, "width": b.width, "height": b.height, "angle": b.angle}
        if b.index is not None:
            row.update(index=b.index, age=b.age)
        rows.append(row)
    return rows


def _print_blocks(console: Console, title: str, blocks: Any, source: str) -> None:
    rows = _block_rows(blocks)
    if console.json:
        for row in rows:
            console.record({"source": source, **row})
        return
    console.result(f"{title}: {len(rows)} block{'s' if len(rows) != 1 else ''}")
    if rows:
        console.result("  sig     x     y  width height angle")
        for r in rows:
            console.result(
                f"  {r['signature']:>3} {r['x']:>5} {r['y']:>5} {r['width']:>6} {r['height']:>6} {r['angle']:>5}"
            )


def run_blocks(args: argparse.Namespace, console: Console, link: Link | None = None) -> int:
    """``pyxy camera blocks``: the camera's own blocks for one frame."""

    def body(camera: Camera) -> int:
        _print_blocks(console, f"{camera.name}'s blocks", camera.blocks(), "camera")
        return 0

    return _with_camera(args, link, body)


def run_upload(args: argparse.Namespace, console: Console, link: Link | None = None) -> int:
    """``pyxy camera upload FILE``: signatures (and a .prm's colour parameters) to the camera's flash."""
    loaded = read_signature_file(args.file, "FILE", console=console)

    def body(camera: Camera) -> int:
        if loaded.prm is not None:
            camera.chirp.upload_prm(loaded.prm)
            slots = [i for i, s in enumerate(loaded.prm.signatures, 1) if s.is_set]
        else:
            from pyxy.firmware import from_hs_signature

            assert loaded.hs is not None
            params = camera_params(camera)
            sigs = {slot: from_hs_signature(loaded.hs[slot], params, slot=slot) for slot in loaded.hs}
            console.info(f"{loaded.name}: pyxy HS signatures, converted to the camera's (u, v) signatures")
            camera.chirp.set_signatures(sigs, labels=[loaded.label(s) if s in loaded.hs else "" for s in range(1, 8)])
            slots = sorted(sigs)
        if console.json:
            console.record({"camera": camera.name, "file": args.file, "slots": slots})
        else:
            console.result(
                f"uploaded signature{'s' if len(slots) != 1 else ''} {', '.join(map(str, slots))} "
                f"from {args.file} to the {camera.name} (saved in its flash)"
            )
        return 0

    return _with_camera(args, link, body)


def camera_params(camera: Camera) -> Any:
    """The camera's colour parameters as a :class:`pyxy.firmware.Params` (a missing one keeps its default)."""
    from pyxy.firmware import Params

    def get(name: str) -> Any:
        try:
            return camera.chirp.get_param(name)
        except DeviceError as exc:
            if exc.code != -1:
                raise
            return None

    fields: dict[str, Any] = {}
    ranges = [get(f"Signature {s} range") for s in range(1, 8)]
    if all(isinstance(r, float) for r in ranges):
        fields["signature_ranges"] = tuple(ranges)
    for name, attribute in (
        ("Min brightness", "min_brightness"),
        ("Color code multiplier", "color_code_multiplier"),
        ("Max blocks", "max_blocks"),
        ("Max blocks per signature", "max_blocks_per_signature"),
        ("Min block area", "min_block_area"),
        ("Color code mode", "color_code_mode"),
        ("Signature teach threshold", "teach_threshold"),
    ):
        value = get(name)
        if value is not None and not isinstance(value, (bytes, str, tuple)):
            fields[attribute] = value
    return Params(**fields)


def compare_blocks(
    camera_blocks: Sequence[Any], predicted: Sequence[Any], tolerance: int
) -> tuple[list[int], list[int]]:
    """Pair each camera block with a predicted one of the same signature whose box edges differ by <= ``tolerance``.

    Returns the indexes of the unpaired camera blocks and of the unpaired
    predicted ones (both empty: they match).
    """

    def edges(b: Any) -> tuple[int, int, int, int]:
        left, top = b.x - b.width // 2, b.y - b.height // 2
        return left, top, left + b.width, top + b.height

    free = list(range(len(predicted)))
    lonely = []
    for i, block in enumerate(camera_blocks):
        mine = edges(block)
        for j in free:
            other = predicted[j]
            if other.signature == block.signature and all(
                abs(a - b) <= tolerance for a, b in zip(mine, edges(other), strict=True)
            ):
                free.remove(j)
                break
        else:
            lonely.append(i)
    return lonely, free


def run_compare(args: argparse.Namespace, console: Console, link: Link | None = None) -> int:
    """``pyxy camera compare``: the camera's blocks against pyxy.firmware's on the camera's own frame."""
    if args.tolerance < 0:
        raise UsageError("--tolerance", f"must be >= 0 px, got {args.tolerance}", "try --tolerance 2")

    def body(camera: Camera) -> int:
        from pyxy.devices.chirp_server import firmware_to_pixy2
        from pyxy.firmware import Pipeline

        sensor = camera.chirp.get_sensor_frame()
        signatures = camera.chirp.get_signatures()
        found = Pipeline(signatures, camera_params(camera)).process_bayer(sensor)
        predicted = list(firmware_to_pixy2(found) if camera.pixy2 else found.to_blocks())
        own = list(camera.blocks())
        if camera.pixy2:
            predicted = predicted[:18]  # a Pixy2 getBlocks reply holds at most 18
        lonely, unmatched = compare_blocks(own, predicted, args.tolerance)
        match = not lonely and not unmatched
        _print_blocks(console, f"{camera.name}'s own blocks", own, "camera")
        _print_blocks(console, "pyxy.firmware on the same camera's frame", predicted, "pyxy")
        summary = {
            "match": match,
            "camera_blocks": len(own),
            "pyxy_blocks": len(predicted),
            "camera_only": len(lonely),
            "pyxy_only": len(unmatched),
            "tolerance_px": args.tolerance,
            "signatures": [i for i, s in enumerate(signatures, 1) if s.is_set],
        }
        if console.json:
            console.record(summary)
        else:
            verdict = "they match" if match else "they differ"
            console.result(
                f"{verdict}: {len(own)} camera blocks, {len(predicted)} from pyxy, {len(lonely)} only on the camera, "
                f"{len(unmatched)} only in pyxy (box edges within {args.tolerance} px)"
            )
        if camera.pixy2:
            console.detail("pyxy.firmware follows Pixy 1's firmware; a Pixy2's own pipeline may differ in detail")
        return 0 if match else 1

    return _with_camera(args, link, body)


_ACTIONS: dict[str, Callable[[argparse.Namespace, Console], int]] = {
    "list": run_list,
    "grab": run_grab,
    "blocks": run_blocks,
    "upload": run_upload,
    "compare": run_compare,
}


@verb(
    "camera",
    description=(
        "Talk to a Pixy (CMUcam5) or Pixy2 over USB with its own protocol (Chirp, through pyusb: "
        'pip install ".[usb]"), or over --port PATH to a Chirp byte stream such as '
        "'pyxy emulate --protocol chirp --pty'. grab writes the raw Bayer frame (--out, one grey byte a "
        "pixel, blue at even row and column) and/or the frame demosaiced to RGB (--rgb); compare runs "
        "pyxy.firmware's pipeline on the camera's own frame with the camera's own signatures and checks its "
        "blocks against the camera's (exit 1 when they differ)."
    ),
    examples=(
        "pyxy camera list",
        "pyxy camera grab --out raw.png --rgb view.png",
        "pyxy camera blocks --json",
        "pyxy camera upload sigs.prm",
        "pyxy camera compare",
        "pyxy camera blocks --port /dev/pts/3",
    ),
    arguments=_camera_arguments,
)
def camera_verb(args: argparse.Namespace, console: Console) -> int:
    """Run one camera action."""
    if args.action is None:
        raise UsageError(None, "camera needs an action", f"one of {', '.join(_ACTIONS)}, e.g. 'pyxy camera list'")
    return _ACTIONS[args.action](args, console)
