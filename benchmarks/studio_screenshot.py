"""The README's picture of pyxy studio: teaching the bundled photograph in a real browser.

Run ``python benchmarks/studio_screenshot.py`` (about 15 s; needs the
``pyxy[studio]`` extra, selenium, and Debian's ``chromium`` and
``chromium-driver``). It writes ``docs/studio.png`` and prints the frames per
second the page showed meanwhile.

Data flow::

    pyxy.studio: StudioState (empty set) + the bundled astronaut photograph
        --StudioThread--> a server on a free loopback port
    headless Chromium (selenium, chromedriver) opens the page
        --drag a box on the orange suit--> slot 1 taught ("suit")
        --select slot 2, drag a box on the flag's blue canton--> slot 2 taught ("canton")
        --select slot 1--> its selected pixels shown, the rest darkened; its figures and hue wheel
    --screenshot--> scaled to --width px --> docs/studio.png (PNG, OpenCV)
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from typing import Any

#: Boxes dragged on the 512 x 512 photograph, (x, y, width, height).
SUIT = (70, 380, 80, 80)
CANTON = (4, 30, 56, 90)


def _wait(driver: Any, script: str, what: str, timeout: float = 60.0) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        value = driver.execute_script(f"return {script}")
        if value:
            return value
        if time.monotonic() > deadline:
            raise SystemExit(f"studio_screenshot: timed out waiting for {what}")
        time.sleep(0.05)


def _drag(driver: Any, box: tuple[int, int, int, int]) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    canvas = driver.find_element("id", "frame")
    width, height, frame_w, frame_h = driver.execute_script(
        "const c = arguments[0], r = c.getBoundingClientRect(); return [r.width, r.height, c.width, c.height]", canvas
    )
    sx, sy = width / frame_w, height / frame_h
    x, y, w, h = box
    ActionChains(driver).move_to_element_with_offset(
        canvas, round(x * sx - width / 2), round(y * sy - height / 2)
    ).click_and_hold().move_by_offset(round(w * sx), round(h * sy)).release().perform()


def _teach(driver: Any, slot: int, box: tuple[int, int, int, int], label: str) -> None:
    from selenium.webdriver.common.keys import Keys

    driver.find_element("id", f"slot-{slot}").click()
    _wait(driver, f"studio.state.selected === {slot}", f"slot {slot} selected")
    _drag(driver, box)
    _wait(driver, f"studio.state.slots[{slot - 1}].set", f"slot {slot} taught")
    field = driver.find_element("id", "label")
    field.clear()
    field.send_keys(label, Keys.TAB)
    _wait(driver, f"studio.state.slots[{slot - 1}].label === {label!r}", f"slot {slot}'s label")


def main(argv: list[str] | None = None) -> int:
    """Take the screenshot; 0 on success."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.abspath(__file__))
    parser.add_argument("--out", default=os.path.join(here, "..", "docs", "studio.png"), help="PNG to write")
    parser.add_argument("--width", type=int, default=1100, help="width of the PNG in pixels (default 1100)")
    args = parser.parse_args(argv)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    if chromium is None or driver_path is None:
        print("studio_screenshot: needs chromium and chromedriver (apt-get install chromium chromium-driver)")
        return 2

    import cv2
    import numpy as np
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    from pyxy.signatures import SignatureSet
    from pyxy.studio import StudioState, open_source
    from pyxy.studio.server import StudioServer, StudioThread

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    flags = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,1240")
    for flag in flags:
        options.add_argument(flag)
    with tempfile.TemporaryDirectory() as folder:
        server = StudioServer(StudioState(SignatureSet(), folder), open_source(None))
        with StudioThread(server) as url:
            driver = webdriver.Chrome(service=Service(driver_path), options=options)
            try:
                driver.get(url)
                _wait(driver, "window.studio && studio.state && studio.framesShown >= 1", "the first frame")
                _teach(driver, 2, CANTON, "canton")
                _teach(driver, 1, SUIT, "suit")
                _wait(driver, "studio.drawn.some(b => b.signature === 1) && studio.drawn.some(b => b.signature === 2)",
                      "both slots' blocks")  # fmt: skip
                start, t0 = driver.execute_script("return studio.framesShown"), time.monotonic()
                time.sleep(2.0)
                fps = (driver.execute_script("return studio.framesShown") - start) / (time.monotonic() - t0)
                png = driver.get_screenshot_as_png()
            finally:
                driver.quit()
    image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    rows, cols = image.shape[:2]
    image = cv2.resize(image, (args.width, round(rows * args.width / cols)), interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:
        print("studio_screenshot: PNG encoding failed")
        return 1
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    from pyxy._atomic import write_atomic

    write_atomic(args.out, bytes(data))
    print(f"wrote {os.path.relpath(args.out)} ({image.shape[1]}x{image.shape[0]}, {len(data) // 1024} KB); "
          f"the page showed {fps:.1f} frames per second of the still photograph meanwhile")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
