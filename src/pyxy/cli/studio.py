"""The ``pyxy studio`` verb: PixyMon in the browser (live view, teaching by drag, tuning, files).

Data flow::

    --dir DIR (default: the working directory) --must be a folder--> where files are saved and loaded
    --signatures FILE --load_signatures (JSON, or a .prm converted, with a note)--> the starting set
        (none given: an empty set, to teach from scratch)
    --source IMAGE|VIDEO|CAMERA_INDEX --pyxy.studio.open_source--> frames (default: the bundled photograph)
    --> pyxy.studio.server.StudioServer on --host (default 127.0.0.1) --port (default 8642; busy: a free one)
        --> stdout: the page's URL with its random token (--json: a "studio" record)
        --> the browser opened on it, when this machine has a display and not --no-browser
    Ctrl-C or SIGTERM --> the server stops cleanly, exit 0

The server needs the optional extra ``pyxy[studio]`` (aiohttp); without it
the verb says how to install it (exit 2).
"""

from __future__ import annotations

import argparse
import errno
import os
import sys

from pyxy.cli.console import Console, UsageError
from pyxy.cli.core import verb
from pyxy.cli.signature_files import load_signatures

__all__ = ["DEFAULT_PORT", "studio_verb"]

#: The port ``pyxy studio`` listens on unless told otherwise (when it is taken, a free one is used).
DEFAULT_PORT = 8642


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a port number 0..65535, got {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be a port number 0..65535, got {value}")
    return value


def _studio_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--source", metavar="IMAGE|VIDEO|CAMERA_INDEX|pixy", default=None,
        help="frames to show: an image (held still), a video (looping, with play, pause and step), a camera "
        "index such as 0, or 'pixy' (a Pixy on USB, its raw frames; 'pixy:PORT' for a Chirp stream such as "
        "'pyxy emulate --protocol chirp --pty' prints) (default: the bundled astronaut photograph)",
    )  # fmt: skip
    parser.add_argument(
        "--signatures", metavar="FILE", default=None,
        help="signature set to start from, told apart by content: pyxy JSON, or a PixyMon .prm (converted to "
        "pyxy's hue and saturation boxes, with a note; default: none, teach from scratch)",
    )  # fmt: skip
    parser.add_argument(
        "--dir", metavar="DIR", default=None,
        help="folder the page saves and loads signature files in; paths outside it are refused "
        "(default: the working directory)",
    )  # fmt: skip
    parser.add_argument(
        "--host", default="127.0.0.1",
        help="address to listen on (default 127.0.0.1: this machine only; 0.0.0.0 exposes the studio to the "
        "network, still behind the URL's token)",
    )  # fmt: skip
    parser.add_argument(
        "--port", type=_port, default=None, metavar="N",
        help=f"port to listen on (default {DEFAULT_PORT}, or a free one when that is taken; 0: any free port)",
    )  # fmt: skip
    parser.add_argument(
        "--no-browser", action="store_true", help="do not open a browser (a Raspberry Pi without a screen)"
    )


def _has_display() -> bool:
    """Whether opening a browser can show a window (a console browser would take over the terminal)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


@verb(
    "studio",
    description=(
        "Start a local web server and open its page: the source's frames with the blocks drawn on them (tracking "
        "index, age and trails), frames per second and the pipeline's time against Pixy's 20 ms; teach a slot by "
        "dragging a box over an object (or clicking a point), with the pixels it selects shown and the figures "
        "'pyxy teach' reports; undo; sliders for each signature's range and bounds and for the pipeline; save and "
        "load pyxy JSON or PixyMon .prm files in --dir. Only this machine can connect unless --host says "
        'otherwise, and every request needs the token in the printed URL. Needs pip install "pyxy[studio]".'
    ),
    examples=(
        "pyxy studio",
        "pyxy studio --source photo.png --signatures sigs.json",
        "pyxy studio --source 0 --no-browser --host 0.0.0.0 --port 8642",
    ),
    arguments=_studio_arguments,
)
def studio_verb(args: argparse.Namespace, console: Console) -> int:
    """The ``studio`` verb (see the module docstring)."""
    from pyxy.errors import SourceError
    from pyxy.signatures import SignatureSet
    from pyxy.studio import StudioState, open_source
    from pyxy.studio.server import StudioServer, run_studio  # MissingExtraError without pyxy[studio]

    directory = args.dir if args.dir is not None else os.getcwd()
    if not os.path.isdir(directory):
        raise UsageError("--dir", f"{directory!r} is not a folder", "give an existing folder for the signature files")
    if args.signatures is not None:
        sigs = load_signatures(args.signatures, console=console)
        name = os.path.basename(args.signatures)
        if os.path.splitext(name)[1].lower() != ".json":
            name = os.path.splitext(name)[0] + ".json"
    else:
        sigs, name = SignatureSet(), "signatures.json"
    try:
        source = open_source(args.source)
    except SourceError as exc:
        raise UsageError(
            "--source", str(exc), "give an image, a video file, a camera index such as 0, or pixy"
        ) from None
    state = StudioState(sigs, directory, name)
    port = DEFAULT_PORT if args.port is None else args.port
    server = StudioServer(state, source, host=args.host, port=port)

    def ready(url: str) -> None:
        if console.json:
            console.record({"type": "studio", "url": url, "host": args.host, "port": server.port, "dir": directory})
        else:
            console.result(url)
        sys.stdout.flush()
        console.info(
            f"pyxy studio: {source.name} ({source.kind}), files in {state.directory}; open the address above "
            "(its token is required); Ctrl-C stops"
        )
        if args.host not in ("127.0.0.1", "localhost", "::1"):
            console.info(
                f"listening on {args.host}: from another machine, open the address above with this machine's "
                "name or IP address in place of 127.0.0.1 (the token stays required)"
            )
        if not args.no_browser and _has_display():
            import webbrowser

            webbrowser.open(url)

    try:
        try:
            run_studio(server, ready)
        except OSError as exc:
            if exc.errno != errno.EADDRINUSE or args.port is not None:
                raise
            console.info(f"port {port} is in use: listening on a free one instead")
            server = StudioServer(state, source, host=args.host, port=0)
            run_studio(server, ready)
    except OSError as exc:
        source.close()
        reason = exc.strerror or exc
        raise UsageError(
            "--port", f"cannot listen on {args.host}:{port}: {reason}", "try --port 0 for any free port"
        ) from None
    console.info("pyxy studio stopped")
    return 0
