"""pyxy studio's server without a browser: the guard (token, Origin, Host), files kept inside --dir,
malformed messages answered with errors, teaching and undo, sources that end, Ctrl-C.

Each test starts a real server on a free loopback port (StudioThread) and talks to it with
aiohttp's client, as the page would.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import struct
import subprocess
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

aiohttp = pytest.importorskip("aiohttp", reason="the studio tests need the pyxy[studio] extra (aiohttp)")

from pyxy.signatures import Signature, SignatureSet  # noqa: E402
from pyxy.studio import StudioState, open_source  # noqa: E402
from pyxy.studio.files import MessageError, resolve_path  # noqa: E402
from pyxy.studio.server import StudioServer, StudioThread  # noqa: E402

RED = Signature(hue=(245, 10), saturation=(120, 255), label="red")


def scene() -> np.ndarray:
    """A grey 320 x 240 image with a red box and a blue one."""
    image = np.full((240, 320, 3), 120, np.uint8)
    image[60:120, 40:140] = (210, 30, 30)
    image[150:200, 200:260] = (30, 60, 210)
    return image


def write_png(path: str, rgb: np.ndarray) -> str:
    import cv2

    assert cv2.imwrite(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    return path


@pytest.fixture
def folder(tmp_path: Any) -> str:
    path = tmp_path / "files"
    path.mkdir()
    return str(path)


@pytest.fixture
def studio(tmp_path: Any, folder: str) -> Iterator[StudioServer]:
    source = open_source(write_png(str(tmp_path / "scene.png"), scene()))
    server = StudioServer(StudioState(SignatureSet(), folder), source)
    with StudioThread(server):
        yield server


def base(server: StudioServer) -> str:
    return f"http://127.0.0.1:{server.port}"


def ws_url(server: StudioServer, token: str | None = None) -> str:
    return f"ws://127.0.0.1:{server.port}/ws?token={server.token if token is None else token}"


class Page:
    """A WebSocket client that speaks the page's protocol."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.next_id = 1
        self.frames: list[dict[str, Any]] = []
        self.notices: list[dict[str, Any]] = []
        self.state: dict[str, Any] | None = None

    async def receive(self, timeout: float = 120.0) -> dict[str, Any]:
        """The next text message (frames are recorded and acknowledged on the way)."""
        while True:
            message = await self.ws.receive(timeout=timeout)
            if message.type == aiohttp.WSMsgType.BINARY:
                (length,) = struct.unpack(">I", message.data[:4])
                header = json.loads(message.data[4 : 4 + length])
                assert message.data[4 + length : 4 + length + 2] in (b"\xff\xd8", b"")  # a JPEG, or the same picture
                self.frames.append(header)
                await self.ws.send_str('{"type": "ready"}')
                continue
            assert message.type == aiohttp.WSMsgType.TEXT, message
            data: dict[str, Any] = json.loads(message.data)
            if data["type"] == "state":
                self.state = data
            if data["type"] == "notice":
                self.notices.append(data)
            return data

    async def request(self, message: dict[str, Any] | str) -> dict[str, Any]:
        """Send a message; its reply or error."""
        if isinstance(message, dict):
            message = {**message, "id": self.next_id}
            self.next_id += 1
            await self.ws.send_str(json.dumps(message))
            ident = message["id"]
        else:
            await self.ws.send_str(message)
            ident = None
        while True:
            data = await self.receive()
            if data["type"] in ("reply", "error") and data.get("id") == ident:
                return data

    async def wait_frames(self, count: int) -> None:
        start = len(self.frames)
        while len(self.frames) < start + count:
            message = await self.ws.receive(timeout=120.0)
            if message.type == aiohttp.WSMsgType.BINARY:
                (length,) = struct.unpack(">I", message.data[:4])
                self.frames.append(json.loads(message.data[4 : 4 + length]))
                await self.ws.send_str('{"type": "ready"}')
            elif message.type == aiohttp.WSMsgType.TEXT:
                data = json.loads(message.data)
                if data["type"] == "notice":
                    self.notices.append(data)
            else:
                raise AssertionError(f"the socket closed: {message}")


def run_page(server: StudioServer, script: Any) -> Any:
    """Run ``await script(page)`` on a fresh page connected to ``server``."""

    async def main() -> Any:
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(ws_url(server), headers={"Origin": base(server)}) as ws:
                page = Page(ws)
                first = await page.receive()
                assert first["type"] == "state"
                return await script(page)

    return asyncio.run(main())


def get(url: str, headers: dict[str, str] | None = None) -> tuple[int, str]:
    async def main() -> tuple[int, str]:
        async with aiohttp.ClientSession() as session, session.get(url, headers=headers or {}) as response:
            return response.status, await response.text()

    return asyncio.run(main())


def ws_status(url: str, headers: dict[str, str]) -> int:
    """The HTTP status of a WebSocket handshake (101 when it was accepted)."""

    async def main() -> int:
        async with aiohttp.ClientSession() as session:
            try:
                async with session.ws_connect(url, headers=headers):
                    return 101
            except aiohttp.WSServerHandshakeError as exc:
                return exc.status

    return asyncio.run(main())


# --------------------------------------------------------------------------- the guard


def test_the_page_needs_the_token(studio: StudioServer) -> None:
    status, text = get(f"{base(studio)}/")
    assert status == 403
    assert "token" in text
    assert get(f"{base(studio)}/?token=wrong")[0] == 403
    assert get(f"{base(studio)}/static/studio.js")[0] == 403
    assert get(f"{base(studio)}/download?format=json")[0] == 403
    status, text = get(studio.url)
    assert status == 200
    assert f"static/studio.js?token={studio.token}" in text
    assert get(f"{base(studio)}/static/studio.js?token={studio.token}")[0] == 200
    assert get(f"{base(studio)}/static/other.js?token={studio.token}")[0] == 404


def test_the_websocket_needs_the_token(studio: StudioServer) -> None:
    origin = {"Origin": base(studio)}
    assert ws_status(ws_url(studio, ""), origin) == 403
    assert ws_status(ws_url(studio, "x" * len(studio.token)), origin) == 403
    assert ws_status(ws_url(studio), origin) == 101


def test_a_foreign_origin_is_refused(studio: StudioServer) -> None:
    for origin in ("http://evil.example", f"http://127.0.0.1:{studio.port + 1}", "null"):
        assert get(studio.url, {"Origin": origin})[0] == 403
        assert ws_status(ws_url(studio), {"Origin": origin}) == 403
    assert get(studio.url, {"Origin": base(studio)})[0] == 200


def test_a_foreign_host_is_refused(studio: StudioServer) -> None:
    # DNS rebinding: a name the attacker controls, pointing at 127.0.0.1.
    assert get(studio.url, {"Host": f"evil.example:{studio.port}"})[0] == 403
    assert get(studio.url, {"Host": f"localhost:{studio.port}"})[0] == 200


def test_responses_carry_a_strict_content_security_policy(studio: StudioServer) -> None:
    async def main() -> dict[str, str]:
        async with aiohttp.ClientSession() as session, session.get(studio.url) as response:
            return dict(response.headers)

    headers = asyncio.run(main())
    assert "default-src 'none'" in headers["Content-Security-Policy"]
    assert headers["X-Frame-Options"] == "DENY"
    assert headers["Referrer-Policy"] == "no-referrer"


# --------------------------------------------------------------------------- files


def test_paths_that_escape_the_folder_are_refused(studio: StudioServer, folder: str, tmp_path: Any) -> None:
    outside = tmp_path / "outside"
    outside.mkdir()
    os.symlink(str(outside), os.path.join(folder, "link"))

    async def script(page: Page) -> list[dict[str, Any]]:
        await page.wait_frames(1)
        taught = await page.request({"type": "teach", "slot": 1, "roi": [50, 70, 80, 40]})
        assert taught["type"] == "reply", taught
        replies = []
        for path in ("../escaped.json", str(outside / "abs.json"), "link/through.json", "/etc/passwd.json", "", 7):
            replies.append(await page.request({"type": "save", "path": path}))
            replies.append(await page.request({"type": "load", "path": path}))
        replies.append(await page.request({"type": "save", "path": "notes.txt"}))
        return replies

    replies = run_page(studio, script)
    assert all(r["type"] == "error" for r in replies), replies
    assert any("outside the studio's folder" in r["message"] for r in replies)
    assert any(".json (pyxy) or .prm" in r["message"] for r in replies)
    assert list(outside.iterdir()) == []
    assert not (tmp_path / "escaped.json").exists()


def test_resolve_path_keeps_names_inside_the_folder(tmp_path: Any) -> None:
    folder = os.path.realpath(str(tmp_path))
    assert resolve_path(folder, "a.json") == (os.path.join(folder, "a.json"), "json")
    assert resolve_path(folder, "sub/../b.PRM") == (os.path.join(folder, "b.PRM"), "prm")
    for bad in ("../a.json", "/a.json", ".", "a\x00.json", None, ["a.json"], "a.png"):
        with pytest.raises(MessageError):
            resolve_path(folder, bad)


def test_save_and_load_both_formats(studio: StudioServer, folder: str) -> None:
    from pyxy.firmware.prm import read_prm

    async def script(page: Page) -> tuple[dict[str, Any], ...]:
        await page.wait_frames(1)
        await page.request({"type": "teach", "slot": 1, "roi": [50, 70, 80, 40]})
        await page.request({"type": "signature", "slot": 1, "label": "red box"})
        saved = await page.request({"type": "save", "path": "set.json"})
        prm = await page.request({"type": "save", "path": "set.prm"})
        await page.request({"type": "clear", "slot": 1})
        loaded = await page.request({"type": "load", "path": "set.json"})
        loaded_prm = await page.request({"type": "load", "path": "set.prm"})
        return saved, prm, loaded, loaded_prm

    saved, prm, loaded, loaded_prm = run_page(studio, script)
    assert saved["type"] == prm["type"] == loaded["type"] == loaded_prm["type"] == "reply"
    sigs = SignatureSet.load(os.path.join(folder, "set.json"))
    assert list(sigs) == [1]
    assert sigs[1].label == "red box"
    assert sigs[1].accepts(0, 220, 210)  # the red of the box, in HSV_FULL levels
    assert read_prm(os.path.join(folder, "set.prm")).labels[0] == "red box"
    assert loaded["slots"] == [1]
    assert loaded_prm["notes"]  # the conversion is approximate, and says so
    assert not [n for n in os.listdir(folder) if n not in ("set.json", "set.prm")]  # no temporaries left


def test_download_gives_the_set_as_a_file(studio: StudioServer) -> None:
    async def script(page: Page) -> None:
        await page.wait_frames(1)
        await page.request({"type": "teach", "slot": 2, "roi": [200, 150, 60, 50]})

    run_page(studio, script)
    status, text = get(f"{base(studio)}/download?token={studio.token}&format=json")
    assert status == 200
    assert list(SignatureSet.from_json(json.loads(text))) == [2]
    status, text = get(f"{base(studio)}/download?token={studio.token}&format=prm")
    assert status == 200
    assert text.lstrip().startswith("<")
    assert get(f"{base(studio)}/download?token={studio.token}&format=exe")[0] == 400


# --------------------------------------------------------------------------- messages


def test_malformed_messages_get_errors_and_the_server_goes_on(studio: StudioServer) -> None:
    bad: list[Any] = [
        "not json",
        "[1, 2]",
        "null",
        '"teach"',
        {"type": "nonsense"},
        {"no": "type"},
        {"type": "teach"},
        {"type": "teach", "slot": "1", "roi": [0, 0, 10, 10]},
        {"type": "teach", "slot": 8, "roi": [0, 0, 10, 10]},
        {"type": "teach", "slot": 1, "roi": [0, 0, -5, 10]},
        {"type": "teach", "slot": 1, "roi": [0, 0, 10]},
        {"type": "teach", "slot": 1, "point": [1e9, 0]},
        {"type": "teach", "slot": 1, "point": [5, 5]},  # grey: no hue to teach
        {"type": "signature", "slot": 3, "label": "empty slot"},
        {"type": "options", "min_area": -1},
        {"type": "options", "rules": "fast"},
        {"type": "options", "tracking": "yes"},
        {"type": "options", "speed": 3},
        {"type": "undo"},
        {"type": "clear", "slot": 1},
        {"type": "source", "action": "play"},  # a still image
        {"type": "source"},
        {"type": "select", "slot": True},
    ]

    async def script(page: Page) -> tuple[list[dict[str, Any]], dict[str, Any], dict[str, Any]]:
        await page.wait_frames(1)
        replies = [await page.request(message) for message in bad]
        await page.ws.send_bytes(b"\x00\x01")
        binary = await page.receive()
        replies.append(binary)
        good = await page.request({"type": "teach", "slot": 1, "roi": [50, 70, 80, 40]})
        await page.wait_frames(3)
        return replies, good, page.frames[-1]

    replies, good, frame = run_page(studio, script)
    assert [r["type"] for r in replies] == ["error"] * (len(bad) + 1), replies
    assert all(r["message"] for r in replies)
    assert "internal error" not in " ".join(r["message"] for r in replies)
    assert good["type"] == "reply"
    assert "of the region" in good["summary"]
    assert [b["signature"] for b in frame["blocks"]] == [1]


def test_a_bad_signature_edit_changes_nothing(studio: StudioServer) -> None:
    async def script(page: Page) -> tuple[dict[str, Any], dict[str, Any]]:
        await page.wait_frames(1)
        await page.request({"type": "teach", "slot": 1, "roi": [50, 70, 80, 40]})
        assert page.state is not None
        before = page.state["slots"][0]
        error = await page.request({"type": "signature", "slot": 1, "label": "x", "saturation": [200, 100]})
        assert error["type"] == "error"
        assert "saturation" in error["message"]
        after = await page.request({"type": "files"})
        assert after["type"] == "reply"
        return before, page.state["slots"][0]

    before, after = run_page(studio, script)
    assert before == after


def test_teach_tune_and_undo(studio: StudioServer) -> None:
    async def script(page: Page) -> dict[str, Any]:
        await page.wait_frames(1)
        out: dict[str, Any] = {}
        reply = await page.request({"type": "teach", "slot": 1, "roi": [50, 70, 80, 40], "frame": page.frames[-1]["n"]})
        out["teach"] = reply
        assert page.state is not None
        out["taught"] = page.state["slots"][0]
        await page.request({"type": "signature", "slot": 1, "range": 0.2, "saturation": [250, 255]})
        out["tuned"] = page.state["slots"][0]
        await page.request({"type": "undo"})
        out["undone_edit"] = page.state["slots"][0]
        await page.request({"type": "undo"})
        out["undone_teach"] = page.state["slots"][0]
        out["depth"] = page.state["undo_depth"]
        return out

    out = run_page(studio, script)
    assert out["taught"]["set"]
    assert out["taught"]["taught"]["region_share"] > 0.9
    assert out["taught"]["taught"]["tuned"] is False
    assert out["tuned"]["taught"]["tuned"] is True
    assert out["tuned"]["taught"]["region_share"] < out["taught"]["taught"]["region_share"]
    assert out["undone_edit"]["hue"] == out["taught"]["hue"]
    assert out["undone_edit"]["saturation"] == out["taught"]["saturation"]
    assert not out["undone_teach"]["set"]
    assert out["depth"] == 0


def test_options_apply_to_the_next_frame(studio: StudioServer) -> None:
    async def script(page: Page) -> tuple[list[Any], list[Any]]:
        await page.wait_frames(1)
        await page.request({"type": "teach", "slot": 1, "roi": [50, 70, 80, 40]})
        await page.wait_frames(2)
        before = page.frames[-1]["blocks"]
        await page.request({"type": "options", "min_area": 100000, "tracking": False})
        await page.wait_frames(2)
        return before, page.frames[-1]["blocks"]

    before, after = run_page(studio, script)
    assert len(before) == 1
    assert before[0]["index"] is not None  # tracking is on by default
    assert after == []


def test_two_pages_share_the_studio_and_one_closing_leaves_the_other(studio: StudioServer) -> None:
    async def main() -> tuple[dict[str, Any], int]:
        async with aiohttp.ClientSession() as session:
            headers = {"Origin": base(studio)}
            async with session.ws_connect(ws_url(studio), headers=headers) as first_ws:
                first = Page(first_ws)
                await first.receive()
                async with session.ws_connect(ws_url(studio), headers=headers) as second_ws:
                    second = Page(second_ws)
                    await second.receive()
                    await second.wait_frames(1)
                    await second.request({"type": "teach", "slot": 4, "roi": [200, 150, 60, 50]})
                while first.state is None or not first.state["slots"][3]["set"]:
                    await first.receive()
                await first.wait_frames(3)
                return first.state, len(first.frames)

    state, frames = asyncio.run(main())
    assert state["slots"][3]["set"]
    assert frames >= 3


def test_a_video_that_ends_plays_again(tmp_path: Any, folder: str) -> None:
    import cv2

    path = str(tmp_path / "short.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 30, (64, 48))
    for i in range(5):
        frame = np.full((48, 64, 3), 40 * i, np.uint8)
        writer.write(frame)
    writer.release()
    server = StudioServer(StudioState(SignatureSet({1: RED}), folder), open_source(path))
    with StudioThread(server):

        async def script(page: Page) -> tuple[list[dict[str, Any]], list[int]]:
            await page.wait_frames(12)
            paused = await page.request({"type": "source", "action": "pause"})
            assert paused["type"] == "reply"
            await page.wait_frames(3)
            positions = [f["source"]["position"] for f in page.frames[-2:]]
            await page.request({"type": "source", "action": "step"})
            await page.wait_frames(2)
            positions.append(page.frames[-1]["source"]["position"])
            return page.notices, positions

        notices, positions = run_page(server, script)
    assert any("playing it again from the start" in n["message"] for n in notices)
    assert positions[0] == positions[1]  # paused
    assert positions[2] == positions[1] % 5 + 1 or positions[2] == 1  # one frame on


# --------------------------------------------------------------------------- the verb


def test_the_verb_refuses_bad_arguments(tmp_path: Any, capsys: Any) -> None:
    from pyxy.cli import main

    assert main(["studio", "--no-browser", "--dir", str(tmp_path / "missing")]) == 2
    assert "--dir" in capsys.readouterr().err
    assert main(["studio", "--no-browser", "--source", str(tmp_path / "missing.png")]) == 2
    assert "--source" in capsys.readouterr().err


def test_the_verb_prints_its_url_and_stops_cleanly_on_ctrl_c(tmp_path: Any) -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "pyxy", "studio", "--no-browser", "--port", "0", "--dir", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        url = process.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:")
        assert "?token=" in url
        status, _ = get(url)
        assert status == 200
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 0, err
    assert "pyxy studio stopped" in err
    assert "Traceback" not in err


def test_an_oversized_message_closes_that_page_only(studio: StudioServer) -> None:
    async def oversized() -> Any:
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(ws_url(studio), headers={"Origin": base(studio)}) as ws:
                page = Page(ws)
                await page.receive()
                await ws.send_str(json.dumps({"type": "files", "padding": "x" * 200_000}))
                while True:
                    message = await ws.receive(timeout=120.0)
                    if message.type in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED, aiohttp.WSMsgType.CLOSING):
                        return ws.close_code

    assert asyncio.run(oversized()) == 1009  # "message too big"

    async def script(page: Page) -> dict[str, Any]:
        return await page.request({"type": "files"})

    assert run_page(studio, script)["type"] == "reply"  # the server goes on
    assert get(f"{base(studio)}/ws?token={studio.token}")[0] in (400, 426)  # not a WebSocket handshake
