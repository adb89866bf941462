"""pyxy studio in a real browser: Chromium (Debian's package) driven by selenium through chromedriver.

The page is loaded from a real server (StudioThread) and used as a person would: the frame
updates, a box dragged over a coloured object teaches slot 1 and its blocks are drawn, a range
slider moved by the keyboard changes the share the signature selects, save writes a file that
SignatureSet.load reads, and a reload finds the state kept. The frames per second reaching the
page for a 640x480 video are measured and reported, not asserted.

Skipped, with the reason, when Chromium or chromedriver is not installed
(``apt-get install chromium chromium-driver``; .ci/run installs them).
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

pytest.importorskip("aiohttp", reason="the studio tests need the pyxy[studio] extra (aiohttp)")
pytest.importorskip("selenium", reason="the browser tests need selenium (in pyxy's test extra)")

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.keys import Keys

from pyxy.signatures import SignatureSet
from pyxy.studio import StudioState, open_source
from pyxy.studio.server import StudioServer, StudioThread

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None or CHROMEDRIVER is None,
    reason="Chromium and chromedriver are not installed (apt-get install chromium chromium-driver)",
)

#: The red box of the test scene, (x, y, width, height) in the 320 x 240 frame.
RED_BOX = (40, 60, 100, 60)


def scene() -> np.ndarray:
    """A grey 320 x 240 image with a red box (of varied red, as a real object) and a blue one."""
    image = np.full((240, 320, 3), 120, np.uint8)
    x, y, w, h = RED_BOX
    noise = np.random.default_rng(18).integers(-25, 26, (h, w, 3))
    image[y : y + h, x : x + w] = np.clip(np.array([205, 35, 35]) + noise, 0, 255)
    image[150:200, 200:260] = (30, 60, 210)
    return image


def write_png(path: str, rgb: np.ndarray) -> str:
    import cv2

    assert cv2.imwrite(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    return path


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--window-size=1300,1000",
    ):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    try:
        yield driver
    finally:
        driver.quit()


@pytest.fixture
def folder(tmp_path: Any) -> str:
    path = tmp_path / "files"
    path.mkdir()
    return str(path)


@pytest.fixture
def studio(tmp_path: Any, folder: str) -> Iterator[StudioServer]:
    server = StudioServer(
        StudioState(SignatureSet(), folder), open_source(write_png(str(tmp_path / "scene.png"), scene()))
    )
    with StudioThread(server):
        yield server


def wait_for(browser: Any, script: str, what: str, timeout: float = 30.0) -> Any:
    """Poll ``return <script>`` in the page until it is truthy; its value."""
    deadline = time.monotonic() + timeout
    while True:
        value = browser.execute_script(f"return {script}")
        if value:
            return value
        if time.monotonic() > deadline:
            errors = browser.execute_script("return window.studio && window.studio.errors")
            raise AssertionError(f"timed out waiting for {what} ({script}); page errors: {errors}")
        time.sleep(0.05)


def open_page(browser: Any, server: StudioServer) -> None:
    browser.get(server.url)
    wait_for(browser, "window.studio && window.studio.state && window.studio.framesShown >= 1", "the first frame", 120)


def drag(browser: Any, box: tuple[int, int, int, int]) -> None:
    """Drag the mouse over ``box`` (x, y, width, height in frame pixels) on the view."""
    canvas = browser.find_element("id", "frame")
    width, height, frame_w, frame_h = browser.execute_script(
        "const c = arguments[0], r = c.getBoundingClientRect(); return [r.width, r.height, c.width, c.height]", canvas
    )
    sx, sy = width / frame_w, height / frame_h
    x, y, w, h = box
    start = (round(x * sx - width / 2), round(y * sy - height / 2))  # offsets from the canvas's centre
    ActionChains(browser).move_to_element_with_offset(canvas, *start).click_and_hold().move_by_offset(
        round(w * sx), round(h * sy)
    ).release().perform()


def teach_red_box(browser: Any) -> dict[str, Any]:
    x, y, w, h = RED_BOX
    drag(browser, (x + 10, y + 10, w - 20, h - 20))
    slot: dict[str, Any] = wait_for(
        browser, "window.studio.state.slots[0].set && window.studio.state.slots[0]", "slot 1 to be taught"
    )
    return slot


def test_the_page_loads_and_the_frame_updates(browser: Any, studio: StudioServer) -> None:
    open_page(browser, studio)
    first = browser.execute_script("return window.studio.lastFrame.n")
    wait_for(browser, f"window.studio.lastFrame.n >= {first + 5}", "five more frames")
    assert browser.find_element("id", "connection").text == "connected"
    assert "fps" in browser.find_element("id", "fps").text
    assert "of Pixy's 20 ms" in browser.find_element("id", "pipeline-time").text
    assert browser.execute_script("return window.studio.errors") == []


def test_dragging_a_box_teaches_slot_1_and_its_blocks_are_drawn(browser: Any, studio: StudioServer) -> None:
    open_page(browser, studio)
    slot = teach_red_box(browser)
    assert slot["slot"] == 1
    assert slot["hue"][0] > slot["hue"][1] or slot["hue"][1] < 20  # red: around hue 0
    drawn = wait_for(
        browser, "window.studio.drawn.filter(b => b.signature === 1).length && window.studio.drawn", "a drawn block"
    )
    block = next(b for b in drawn if b["signature"] == 1)
    x, y, w, h = RED_BOX
    assert abs(block["left"] - x) <= 2
    assert abs(block["top"] - y) <= 2
    assert abs(block["width"] - w) <= 3
    assert abs(block["height"] - h) <= 3
    # The box is on the canvas, in the signature's colour: read the pixel on its left edge.
    pixel = browser.execute_script(
        "const c = document.getElementById('frame'); return Array.from(c.getContext('2d')"
        ".getImageData(arguments[0], arguments[1], 1, 1).data)",
        block["left"],
        block["top"] + block["height"] // 2,
    )
    colour = block["colour"]
    expected = [int(colour[i : i + 2], 16) for i in (1, 3, 5)]
    assert max(abs(a - b) for a, b in zip(pixel[:3], expected, strict=True)) <= 40, (pixel, colour)
    first_row = browser.execute_script(  # the table is rebuilt as ages change: read it in one go
        "return Array.from(document.querySelectorAll('#blocks tbody tr:first-child td'), td => td.textContent)"
    )
    assert first_row[:3] == ["1", "1", "sig1"]
    region = browser.find_element("id", "region-share").text
    assert region.endswith("%")
    assert float(region.rstrip(" %")) >= 90


def test_moving_the_range_slider_changes_the_selected_share(browser: Any, studio: StudioServer) -> None:
    open_page(browser, studio)
    teach_red_box(browser)
    wait_for(browser, "window.studio.state.slots[0].taught", "the teach figures")
    before = browser.execute_script("return window.studio.state.slots[0].taught.region_share")
    text_before = browser.find_element("id", "region-share").text
    slider = browser.find_element("id", "range")
    slider.send_keys(*([Keys.ARROW_LEFT] * 16))  # range 1.0 -> 0.2: a much narrower box
    after = wait_for(
        browser,
        f"studio.state.slots[0].taught.region_share < {before} && studio.state.slots[0].taught.region_share",
        "the share to fall",
    )
    assert after < before
    assert browser.execute_script("return window.studio.state.slots[0].range") < 1.0
    wait_for(browser, f"document.getElementById('region-share').textContent !== {text_before!r}", "the figure shown")


def test_save_writes_a_file_signature_set_load_reads(browser: Any, studio: StudioServer, folder: str) -> None:
    open_page(browser, studio)
    teach_red_box(browser)
    label = browser.find_element("id", "label")
    label.send_keys("red box", Keys.ENTER)
    label.send_keys(Keys.TAB)  # the change event
    wait_for(browser, "window.studio.state.slots[0].label === 'red box'", "the label")
    path = browser.find_element("id", "path")
    path.clear()
    path.send_keys("from_the_browser.json")
    browser.find_element("id", "save").click()
    wait_for(browser, "window.studio.replies.some(r => r.request === 'save')", "the save reply")
    sigs = SignatureSet.load(os.path.join(folder, "from_the_browser.json"))
    assert list(sigs) == [1]
    assert sigs[1].label == "red box"
    assert sigs[1].accepts(0, 210, 205)  # the box's red


def test_a_reload_finds_the_state_kept(browser: Any, studio: StudioServer) -> None:
    open_page(browser, studio)
    teach_red_box(browser)
    browser.execute_script("document.getElementById('min-area').value = 300; document.getElementById('min-area')"
                           ".dispatchEvent(new Event('input'))")  # fmt: skip
    wait_for(browser, "window.studio.state.options.min_area === 300", "the option")
    before = browser.execute_script("return window.studio.state.slots[0]")
    browser.refresh()
    open_page(browser, studio)
    after = browser.execute_script("return window.studio.state.slots[0]")
    assert after["hue"] == before["hue"]
    assert after["saturation"] == before["saturation"]
    assert after["taught"]["region_share"] == before["taught"]["region_share"]
    assert browser.find_element("id", "min-area").get_attribute("value") == "300"
    assert browser.find_element("id", "hue-lo").get_attribute("value") == str(before["hue"][0])
    assert "sig1" in browser.find_element("id", "slot-1").text
    wait_for(browser, "window.studio.drawn.some(b => b.signature === 1)", "the block drawn after the reload")


def make_video(path: str, frames: int = 60) -> str:
    import cv2

    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
    yy, xx = np.mgrid[0:480, 0:640]
    shade = 90 + (xx // 8 + yy // 12) % 40  # a grey room with soft shading and noise, two moving objects
    noise = np.random.default_rng(30).integers(-6, 7, (480, 640, 3))
    background = np.clip(shade[..., None] + noise, 0, 255).astype(np.uint8)
    for i in range(frames):
        frame = background.copy()
        cv2.rectangle(frame, (40 + 8 * i, 100), (120 + 8 * i, 180), (40, 40, 220), -1)
        cv2.circle(frame, (580 - 6 * i, 340), 45, (220, 120, 30), -1)
        writer.write(frame)
    writer.release()
    return path


def test_frames_per_second_reaching_the_page_for_a_640x480_video(
    browser: Any, tmp_path: Any, folder: str, capsys: Any, record_property: Callable[[str, Any], None]
) -> None:
    from pyxy.signatures import Signature

    sigs = SignatureSet({1: Signature(hue=(245, 10), saturation=(120, 255), label="red")})
    video = make_video(str(tmp_path / "clip.avi"))
    server = StudioServer(StudioState(sigs, folder), open_source(video))
    with StudioThread(server):
        open_page(browser, server)
        wait_for(browser, "window.studio.framesShown >= 10", "ten frames")
        start_frames, start = browser.execute_script("return window.studio.framesShown"), time.monotonic()
        time.sleep(4.0)
        end_frames, end = browser.execute_script("return window.studio.framesShown"), time.monotonic()
        header = browser.execute_script("return window.studio.lastFrame")
    fps = (end_frames - start_frames) / (end - start)
    record_property("studio_fps_640x480", round(fps, 1))
    line = (
        f"pyxy studio: {fps:.1f} frames per second reached the page for a 640x480 30 fps video "
        f"(pipeline {header['pipeline_us'] / 1000:.2f} ms, tracking {header['tracking_us'] / 1000:.2f} ms per frame; "
        "the selected pixels' overlay on)"
    )
    with capsys.disabled():
        print(f"\n{line}")
    assert header["width"] == 640
    assert header["height"] == 480
    assert any(b["signature"] == 1 for b in header["blocks"])
    assert end_frames > start_frames  # frames kept coming; the figure is reported, not asserted
