"""pyxy studio's state and sources without a server: a camera that disappears and comes back,
colour codes labelled with their angle, the overlay, and messages checked before anything changes."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from pyxy.errors import SourceError
from pyxy.signatures import Signature, SignatureSet
from pyxy.studio import FrameSource, MessageError, StudioState
from pyxy.studio import source as source_module


class FakeCamera:
    """What pyxy.frames gives for a camera: frames until it is unplugged."""

    def __init__(self, frames: list[np.ndarray]) -> None:
        self._frames = iter(frames)
        self.closed = False

    def __iter__(self) -> Iterator[np.ndarray]:
        return self

    def __next__(self) -> np.ndarray:
        return next(self._frames)

    def close(self) -> None:
        self.closed = True


def frame(level: int) -> np.ndarray:
    return np.full((48, 64, 3), level, np.uint8)


def test_a_camera_that_disappears_is_reported_held_and_retried(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = [100.0]
    monkeypatch.setattr(source_module.time, "monotonic", lambda: clock[0])
    camera = FakeCamera([frame(1), frame(2)])
    src = FrameSource("camera", "camera 0", 0, frame(0), camera)
    shown = [src.next_frame() for _ in range(3)]
    assert [int(f[0, 0, 0]) for f, _ in shown] == [0, 1, 2]
    lost, notices = src.next_frame()  # unplugged
    assert int(lost[0, 0, 0]) == 2
    assert "stopped sending frames" in notices[0]
    assert camera.closed
    assert src.info()["lost"]

    opened: list[Any] = []

    def reopen(spec: Any) -> FakeCamera:
        if not opened:
            opened.append(spec)
            raise SourceError("cannot open camera 0")
        return FakeCamera([frame(9)])

    monkeypatch.setattr("pyxy.frames", reopen)
    assert src.next_frame() == (lost, [])  # too soon to retry
    clock[0] += source_module.RETRY_SECONDS
    held, notices = src.next_frame()  # the retry fails: still held, nothing new to say
    assert held is lost
    assert notices == []
    clock[0] += source_module.RETRY_SECONDS
    back, notices = src.next_frame()
    assert int(back[0, 0, 0]) == 9
    assert notices == ["camera 0 is back"]
    assert not src.info()["lost"]


def test_a_still_image_ignores_play_and_gives_the_same_frame() -> None:
    image = frame(5)
    src = FrameSource("image", "x.png", "x.png", image)
    assert src.next_frame()[0] is image
    assert src.next_frame()[0] is image
    with pytest.raises(ValueError, match="still image"):
        src.control("play")


def colour_code_scene() -> np.ndarray:
    """Two colour-code patches side by side: red on the left, blue on the right, on grey."""
    image = np.full((120, 160, 3), 128, np.uint8)
    image[40:80, 30:60] = (220, 30, 30)
    image[40:80, 62:92] = (30, 50, 220)
    return image


def test_colour_code_blocks_carry_their_number_and_angle() -> None:
    sigs = SignatureSet({
        1: Signature(hue=(245, 10), saturation=(120, 255), label="red", color_code=True),
        2: Signature(hue=(150, 180), saturation=(120, 255), label="blue", color_code=True),
    })  # fmt: skip
    state = StudioState(sigs, ".")
    result = state.process(1, colour_code_scene())
    codes = [b for b in result.blocks if b["color_code"]]
    assert len(codes) == 1
    assert codes[0]["octal"] == "0o12"
    assert codes[0]["label"] == f"0o12 {codes[0]['angle']}deg"
    assert codes[0]["colour"] == "#ff0000"  # its first member's colour


def test_the_overlay_darkens_what_the_selected_slot_rejects() -> None:
    state = StudioState(SignatureSet({1: Signature(hue=(245, 10), saturation=(120, 255))}), ".")
    image = colour_code_scene()
    shown = state.process(1, image)
    assert shown.selected_share == pytest.approx(30 * 40 / (120 * 160))
    assert (shown.display[50, 40] == image[50, 40]).all()  # red: kept
    assert (shown.display[5, 5] < image[5, 5]).all()  # grey: darkened
    state.handle({"type": "options", "overlay": False})
    plain = state.process(2, image)
    assert plain.display is image
    assert plain.selected_share is None


@pytest.mark.parametrize(
    "message",
    [
        {"type": "options", "min_run": 0},
        {"type": "options", "max_blocks": 1.5},
        {"type": "options", "color_codes": "always"},
        {"type": "signature", "slot": 1, "hue": [0, 300]},
        {"type": "signature", "slot": 1, "range": 0},
        {"type": "signature", "slot": 1, "label": 5},
        {"type": "signature", "slot": 1, "label": "x" * 101},
        {"type": "signature", "slot": 1, "value": [200, 100]},
        {"type": "teach", "slot": 1, "roi": [0, 0, 10, 10]},  # no frame yet
    ],
)
def test_refused_messages_change_nothing(message: dict[str, Any]) -> None:
    sigs = SignatureSet({1: Signature(hue=(245, 10), saturation=(120, 255), label="red")})
    state = StudioState(sigs, ".")
    before = state.snapshot()
    with pytest.raises(MessageError):
        state.handle(message)
    assert state.snapshot() == before


def test_a_click_teaches_from_a_grown_region_and_undo_restores(tmp_path: Any) -> None:
    state = StudioState(SignatureSet(), str(tmp_path))
    image = colour_code_scene()
    state.process(1, image)
    reply = state.handle({"type": "teach", "slot": 3, "point": [45, 60], "frame": 1})
    assert reply.changed
    assert "of the region" in reply.fields["summary"]
    slot = state.snapshot()["slots"][2]
    assert slot["set"]
    assert slot["taught"]["how"] == "point"
    assert slot["taught"]["region_share"] > 0.9
    blocks = state.process(2, image).blocks
    assert [(b["signature"], b["left"], b["top"], b["width"], b["height"]) for b in blocks] == [(3, 30, 40, 30, 40)]
    assert state.handle({"type": "undo"}).fields == {"undone": "teach slot 3"}
    assert not state.snapshot()["slots"][2]["set"]
