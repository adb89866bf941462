"""The studio's web server: one page, one WebSocket per open page, on aiohttp.

Data flow::

    browser --GET /?token=T-------------------> index.html (the token written into its asset links)
            --GET /static/NAME?token=T--------> studio.js, studio.css (shipped in pyxy/studio/static)
            --GET /download?token=T&format=F--> the signature set as pyxy JSON or a PixyMon .prm
            --GET /ws?token=T (WebSocket)-----> frames and state out, messages in
    every request --_guard--> refused with 403 unless the token matches, the Origin (when sent)
        is the server's own, and (bound to a loopback address) the Host is a loopback name:
        a page on another site, or one reached by DNS rebinding, gets nothing
    frame loop (one task, paced at the source's rate):
        worker thread: FrameSource.next_frame --StudioState.process--> blocks, display frame
                       --JPEG (downscaled past MAX_WIDTH px)--> one binary message:
                       4-byte big-endian header length, the JSON header, the JPEG
                       (left out when the page has that very picture already: a still
                       image with an unchanged overlay costs the page no decoding)
        --> the newest frame, to each page as soon as it has credit (it sends {"type": "ready"}
            after drawing a frame; at most CREDITS frames in flight per page, so a slow page
            skips frames instead of queueing them, and a fast one never waits a tick)
    page text message (JSON) --worker thread: StudioState.handle--> {"type": "reply"} to that page,
        {"type": "state"} to every page when something changed; anything malformed or
        refused --> {"type": "error", "message": ...} to that page, and the server goes on
    FrameSource notices (a video restarting, a camera lost or back) --> {"type": "notice"} to every page

All StudioState and FrameSource calls run on one worker thread, one at a
time, so the state needs no locks and the event loop never waits on numba,
OpenCV or the disk.
"""

from __future__ import annotations

import asyncio
import collections
import concurrent.futures
import hmac
import json
import secrets
import struct
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from pyxy.errors import MissingExtraError, PyxyError
from pyxy.studio.files import MessageError
from pyxy.studio.source import FrameSource
from pyxy.studio.state import StudioState

try:
    from aiohttp import WSMsgType, web
except ImportError:  # pragma: no cover - the studio extra is missing
    raise MissingExtraError(
        "pyxy studio needs the optional package 'aiohttp', which is not installed; "
        'install it with: pip install "pyxy[studio]"',
        "studio",
    ) from None

__all__ = ["CREDITS", "JPEG_QUALITY", "MAX_WIDTH", "StudioServer", "StudioThread", "run_studio"]

#: Frames in flight to one page before it must say it drew one.
CREDITS = 2
#: JPEG quality of the frames sent to the page.
JPEG_QUALITY = 80
#: Frames wider than this are scaled down for the page (blocks stay in frame coordinates).
MAX_WIDTH = 960
#: Largest message a page may send, in bytes.
MAX_MESSAGE = 64 * 1024
_LOOPBACK = ("127.0.0.1", "localhost", "[::1]", "::1")
_STATIC = {"studio.js": "text/javascript", "studio.css": "text/css"}
_HEADERS = {
    "Content-Security-Policy": (
        "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
        "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
    ),
    "X-Frame-Options": "DENY",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


@dataclass(eq=False)
class _Page:
    """One open page: its socket, its credit, and the newest frame number it was sent."""

    ws: web.WebSocketResponse
    credits: int = CREDITS
    last_sent: int = 0
    last_image: int = 0
    wake: asyncio.Event = field(default_factory=asyncio.Event)


@dataclass(frozen=True)
class _Frame:
    """The newest frame's message: its header (length and JSON), and its picture, numbered when it changes."""

    number: int
    header: bytes
    image: int
    jpeg: bytes


def _asset(name: str) -> bytes:
    return (resources.files("pyxy.studio") / "static" / name).read_bytes()


class StudioServer:
    """The studio's server for one :class:`StudioState` and one :class:`FrameSource`.

    Parameters
    ----------
    state, source:
        What the pages see and change (the server closes ``source`` when it stops).
    host, port:
        Where to listen; port 0 picks a free one. Default 127.0.0.1: only
        this machine can connect.
    token:
        The secret every request must carry (``?token=``); default a fresh random one.

    Use :meth:`start` and :meth:`stop` inside an event loop, or
    :func:`run_studio` / :class:`StudioThread`.
    """

    def __init__(
        self,
        state: StudioState,
        source: FrameSource,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        token: str | None = None,
    ) -> None:
        self.state = state
        self.source = source
        self.host = host
        self.port = port
        self.token = token if token is not None else secrets.token_urlsafe(18)
        self._pages: set[_Page] = set()
        self._executor = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="pyxy-studio")
        self._runner: web.AppRunner | None = None
        self._loop_task: asyncio.Task[None] | None = None
        self._number = 0
        self._sent_times: collections.deque[float] = collections.deque(maxlen=120)
        self._jpeg_cache: tuple[Any, Any, bytes] | None = None
        self._image_number = 0
        self._latest = _Frame(0, b"", 0, b"")

    # ----------------------------------------------------------------------- lifecycle

    @property
    def url(self) -> str:
        """The page's address with the token (what ``pyxy studio`` prints)."""
        host = self.host
        if host in ("0.0.0.0", "::", ""):
            host = "127.0.0.1"
        if ":" in host and not host.startswith("["):
            host = f"[{host}]"
        return f"http://{host}:{self.port}/?token={self.token}"

    def app(self) -> web.Application:
        """The aiohttp application (routes and the guard)."""
        app = web.Application(middlewares=[self._guard], client_max_size=MAX_MESSAGE)
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/download", self._download)
        app.router.add_get("/ws", self._websocket)
        return app

    async def start(self) -> str:
        """Listen, start the frame loop, and return :attr:`url`.

        Raises
        ------
        OSError
            The address is in use or cannot be bound.
        """
        self._runner = web.AppRunner(self.app(), access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        try:
            await site.start()
        except OSError:
            await self._runner.cleanup()
            raise
        for address in self._runner.addresses:
            if isinstance(address, tuple):
                self.port = int(address[1])
                break
        self._loop_task = asyncio.get_running_loop().create_task(self._frame_loop())
        return self.url

    async def stop(self) -> None:
        """Close every page, stop listening, release the source."""
        if self._loop_task is not None:
            self._loop_task.cancel()
            try:
                await self._loop_task
            except asyncio.CancelledError:
                pass
            self._loop_task = None
        for page in list(self._pages):
            await page.ws.close(code=1001, message=b"pyxy studio stopped")
        if self._runner is not None:
            await self._runner.cleanup()
            self._runner = None
        self._executor.shutdown(wait=True)
        self.source.close()

    async def _work(self, fn: Any, *args: Any) -> Any:
        return await asyncio.get_running_loop().run_in_executor(self._executor, fn, *args)

    # ----------------------------------------------------------------------- the guard

    def _refusal(self, request: web.Request) -> str | None:
        """Why ``request`` is refused, or None."""
        loopback = self.host in _LOOPBACK
        host = request.headers.get("Host", "")
        if loopback and host not in {f"{name}:{self.port}" for name in _LOOPBACK if name != "::1"}:
            return f"unexpected Host {host!r}: open the address pyxy studio printed"
        origin = request.headers.get("Origin")
        if origin is not None and origin != f"http://{host}":
            return f"requests from another site ({origin!r}) are refused"
        given = request.query.get("token", "")
        if not hmac.compare_digest(given.encode(), self.token.encode()):
            return "missing or wrong token: open the full address pyxy studio printed, with its ?token="
        return None

    @web.middleware
    async def _guard(self, request: web.Request, handler: Any) -> web.StreamResponse:
        reason = self._refusal(request)
        if reason is not None:
            return web.Response(status=403, text=f"pyxy studio: {reason}\n", headers=_HEADERS)
        response: web.StreamResponse = await handler(request)
        if not isinstance(response, web.WebSocketResponse):
            response.headers.update(_HEADERS)
        return response

    # ----------------------------------------------------------------------- HTTP

    async def _index(self, request: web.Request) -> web.Response:
        html = _asset("index.html").decode().replace("__TOKEN__", self.token)
        return web.Response(text=html, content_type="text/html")

    async def _static(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in _STATIC:
            raise web.HTTPNotFound(text="pyxy studio: no such file\n")
        return web.Response(body=_asset(name), content_type=_STATIC[name])

    async def _download(self, request: web.Request) -> web.Response:
        kind = request.query.get("format", "json")
        if kind not in ("json", "prm"):
            raise web.HTTPBadRequest(text="pyxy studio: format must be json or prm\n")
        try:
            body = await self._work(self.state.file_bytes, kind)
        except PyxyError as exc:
            raise web.HTTPBadRequest(text=f"pyxy studio: {exc}\n") from None
        stem = self.state.file_name.rsplit("/", 1)[-1].rsplit(".", 1)[0] or "signatures"
        stem = "".join(c for c in stem if c.isalnum() or c in "-_") or "signatures"
        return web.Response(
            body=body,
            content_type="application/json" if kind == "json" else "application/xml",
            headers={"Content-Disposition": f'attachment; filename="{stem}.{kind}"'},
        )

    # ----------------------------------------------------------------------- WebSocket

    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(max_msg_size=MAX_MESSAGE, heartbeat=30.0)
        await ws.prepare(request)
        page = _Page(ws)
        self._pages.add(page)
        sender = asyncio.get_running_loop().create_task(self._sender(page))
        try:
            await self._send(page, await self._work(self._snapshot))
            if len(self._pages) > 1:
                await self._notice(f"{len(self._pages)} pages are open: they share one studio", "info")
            async for message in ws:
                if message.type == WSMsgType.TEXT:
                    await self._on_text(page, message.data)
                elif message.type == WSMsgType.BINARY:
                    await self._send(page, _error(None, None, "binary messages are not understood: send JSON text"))
                elif message.type == WSMsgType.ERROR:
                    break
        finally:
            self._pages.discard(page)
            sender.cancel()
        return ws

    async def _sender(self, page: _Page) -> None:
        """Send ``page`` the newest frame whenever it has credit and has not had that frame yet."""
        while not page.ws.closed:
            await page.wake.wait()
            page.wake.clear()
            while page.credits > 0 and self._latest.number > page.last_sent and not page.ws.closed:
                latest = self._latest
                page.credits -= 1
                page.last_sent = latest.number
                # A still image (same picture, same overlay) goes once; then its header alone.
                image = latest.jpeg if latest.image != page.last_image else b""
                page.last_image = latest.image
                try:
                    await page.ws.send_bytes(latest.header + image)
                except (ConnectionError, RuntimeError):
                    self._pages.discard(page)
                    return

    async def _on_text(self, page: _Page, text: str) -> None:
        try:
            message = json.loads(text)
        except ValueError as exc:
            await self._send(page, _error(None, None, f"not JSON: {exc}"))
            return
        ident = message.get("id") if isinstance(message, dict) else None
        if not isinstance(ident, (int, str)) or isinstance(ident, bool):
            ident = None
        kind = message.get("type") if isinstance(message, dict) else None
        if kind == "ready":
            page.credits = min(CREDITS, page.credits + 1)
            page.wake.set()
            return
        try:
            if kind == "source":
                action = message.get("action")
                await self._work(self._control, action)
                fields: dict[str, Any] = {}
                changed = True
            else:
                reply = await self._work(self.state.handle, message)
                fields, changed = reply.fields, reply.changed
        except (MessageError, PyxyError, ValueError) as exc:
            await self._send(page, _error(ident, kind, str(exc)))
            return
        except Exception as exc:  # a bug must not stop the studio: say so in the page and on stderr
            traceback.print_exc(file=sys.stderr)
            await self._send(page, _error(ident, kind, f"internal error ({type(exc).__name__}: {exc})"))
            return
        if changed:  # the new state first: a page that has the reply has the state it led to
            snapshot = await self._work(self._snapshot)
            for other in list(self._pages):
                await self._send(other, snapshot)
        await self._send(page, {"type": "reply", "id": ident, "request": kind, "ok": True, **fields})

    def _control(self, action: Any) -> None:
        if not isinstance(action, str):
            raise MessageError(f"'source' needs an action: play, pause or step; got {action!r}")
        self.source.control(action)

    def _snapshot(self) -> dict[str, Any]:
        snapshot = self.state.snapshot()
        snapshot["source"] = self.source.info()
        snapshot["pages"] = len(self._pages)
        return snapshot

    async def _send(self, page: _Page, message: dict[str, Any]) -> None:
        if page.ws.closed:
            return
        try:
            await page.ws.send_str(json.dumps(message))
        except (ConnectionError, RuntimeError):
            self._pages.discard(page)

    async def _notice(self, text: str, level: str = "warning") -> None:
        for page in list(self._pages):
            await self._send(page, {"type": "notice", "level": level, "message": text})

    # ----------------------------------------------------------------------- frames

    async def _frame_loop(self) -> None:
        loop = asyncio.get_running_loop()
        deadline = loop.time()
        while True:
            # A camera paces itself (a read waits for its next frame), but not once it is lost.
            period = 1.0 / 120.0 if self.source.kind == "camera" else 1.0 / self.source.fps
            try:
                if not self._pages:
                    await asyncio.sleep(0.05)
                    deadline = loop.time()
                    continue
                frame, notices = await self._work(self._next_message)
                for text in notices:
                    await self._notice(text)
                    await self._broadcast_state()
                self._deliver(frame)
            except asyncio.CancelledError:
                raise
            except Exception as exc:  # the loop must survive anything a frame does
                traceback.print_exc(file=sys.stderr)
                await self._notice(f"a frame failed ({type(exc).__name__}: {exc}); going on", "error")
                await asyncio.sleep(1.0)
                deadline = loop.time()
            deadline += period
            delay = deadline - loop.time()
            if delay < -period:  # fell behind (a teach, a busy machine): do not rush to catch up
                deadline, delay = loop.time(), 0.0
            await asyncio.sleep(max(0.0, delay))

    async def _broadcast_state(self) -> None:
        snapshot = await self._work(self._snapshot)
        for page in list(self._pages):
            await self._send(page, snapshot)

    def _deliver(self, frame: _Frame) -> None:
        self._latest = frame
        self._sent_times.append(time.monotonic())
        for page in self._pages:
            page.wake.set()

    def _fps(self) -> float:
        times = self._sent_times
        if len(times) < 2:
            return 0.0
        recent = [t for t in times if t >= times[-1] - 2.0]
        if len(recent) < 2:
            return 0.0
        return (len(recent) - 1) / max(recent[-1] - recent[0], 1e-6)

    def _next_message(self) -> tuple[_Frame, list[str]]:
        """One frame through the pipeline, as the binary message the page reads (worker thread)."""
        frame, notices = self.source.next_frame()
        self._number += 1
        result = self.state.process(self._number, frame)
        overlay = self.state.overlay_key()
        cache = self._jpeg_cache
        if cache is not None and cache[0] is frame and cache[1] == overlay:
            jpeg = cache[2]
        else:
            jpeg = _jpeg(result.display)
            self._jpeg_cache = (frame, overlay, jpeg)
            self._image_number += 1
        rows, cols = frame.shape[:2]
        header = {
            "type": "frame", "n": self._number, "width": int(cols), "height": int(rows),
            "blocks": result.blocks, "pipeline_us": round(result.pipeline_us, 1),
            "tracking_us": round(result.tracking_us, 1), "fps": round(self._fps(), 1),
            "selected_share": result.selected_share, "selected": self.state.selected,
            "source": self.source.info(),
        }  # fmt: skip
        head = json.dumps(header).encode()
        return _Frame(self._number, struct.pack(">I", len(head)) + head, self._image_number, jpeg), notices


def _error(ident: Any, request: Any, text: str) -> dict[str, Any]:
    return {"type": "error", "id": ident, "request": request if isinstance(request, str) else None, "message": text}


def _jpeg(rgb: np.ndarray) -> bytes:
    import cv2

    rows, cols = rgb.shape[:2]
    if cols > MAX_WIDTH:
        rgb = cv2.resize(rgb, (MAX_WIDTH, max(1, round(rows * MAX_WIDTH / cols))), interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
        raise RuntimeError("JPEG encoding failed")
    return bytes(data)


# --------------------------------------------------------------------------- running it


def run_studio(server: StudioServer, on_ready: Any = None) -> None:
    """Serve until Ctrl-C (SIGINT) or SIGTERM, then stop cleanly; ``on_ready(url)`` once listening.

    Raises
    ------
    OSError
        The address cannot be bound.
    """
    import signal

    async def serve() -> None:
        loop = asyncio.get_running_loop()
        stopping = asyncio.Event()
        await server.start()
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.add_signal_handler(sig, stopping.set)
            except (NotImplementedError, RuntimeError):  # pragma: no cover - not the main thread, or Windows
                pass
        try:
            if on_ready is not None:
                on_ready(server.url)
            await stopping.wait()
        finally:
            await server.stop()

    asyncio.run(serve())


class StudioThread:
    """A :class:`StudioServer` running in a background thread (tests, the screenshot script).

    >>> with StudioThread(server) as url:  # doctest: +SKIP
    ...     ...  # open url in a browser
    """

    def __init__(self, server: StudioServer) -> None:
        self.server = server
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._started = threading.Event()
        self._error: BaseException | None = None

    def start(self) -> str:
        """Start serving; return the page's URL."""
        self._thread = threading.Thread(target=self._run, name="pyxy-studio-server", daemon=True)
        self._thread.start()
        self._started.wait(30)
        if self._error is not None:
            raise self._error
        return self.server.url

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self.server.start())
        except BaseException as exc:
            self._error = exc
            self._started.set()
            loop.close()
            return
        self._started.set()
        loop.run_forever()
        loop.run_until_complete(self.server.stop())
        loop.run_until_complete(loop.shutdown_asyncgens())
        loop.close()

    def stop(self) -> None:
        """Stop the server and wait for its thread."""
        if self._loop is not None and self._thread is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(30)

    def __enter__(self) -> str:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
