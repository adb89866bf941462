"""Hand-drawn objects on real photographs whose background shares the object's hue: teaching's hard cases.

Data flow::

    tests/data/coffee.png, chelsea.png (scikit-image's sample data, CC0)
      --the shapes below, drawn with OpenCV--> per object: an H x W bool mask
        of the object, a mask of pixels to ignore (another object of the
        same colour, e.g. the cat's other eye), a box *around* the object
        (its bounding box, as a user drags one) and a box *inside* it
    --judge(selected, case)--> share of the object kept (the mask eroded by
        GUARD px, so a hand-drawn edge off by a few pixels does not count)
        and share of the background selected (outside the mask dilated by
        GUARD px, minus the ignored pixels)

The shapes were drawn by eye on enlarged crops with a pixel grid; they are
accurate to a few pixels, which the guard band absorbs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

DATA = Path(__file__).resolve().parent / "data"
#: Pixels either side of a drawn edge that count as neither object nor background.
GUARD = 5

Box = tuple[int, int, int, int]  # x, y, width, height


@dataclass(frozen=True)
class PhotoObject:
    """One object on one photograph."""

    image: str
    name: str
    about: str
    around: Box
    inside: Box

    def rgb(self) -> np.ndarray:
        return load(self.image)

    def masks(self) -> tuple[np.ndarray, np.ndarray]:
        """``(object, ignore)``: H x W bool masks."""
        shape = self.rgb().shape[:2]
        obj = np.zeros(shape, np.uint8)
        ignore = np.zeros(shape, np.uint8)
        _SHAPES[(self.image, self.name)](obj, ignore)
        return obj > 0, ignore > 0


def load(name: str) -> np.ndarray:
    bgr = cv2.imread(str(DATA / name), cv2.IMREAD_COLOR)
    if bgr is None:
        raise FileNotFoundError(DATA / name)
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def _saucer(obj: np.ndarray, ignore: np.ndarray) -> None:
    cv2.ellipse(obj, (278, 229), (202, 160), 0, 0, 360, 1, -1)
    cv2.ellipse(obj, (291, 112), (118, 96), 0, 0, 360, 0, -1)  # the cup's white rim and the coffee
    spoon = [(402, 68), (420, 72), (392, 215), (405, 250), (408, 290), (390, 318), (355, 326), (330, 305), (330, 265),
             (355, 238), (378, 212)]  # fmt: skip
    cv2.fillPoly(obj, [np.array(spoon, np.int32)], 0)


def _crema(obj: np.ndarray, ignore: np.ndarray) -> None:
    cv2.ellipse(obj, (288, 143), (82, 47), 0, 0, 360, 1, -1)


def _nose(obj: np.ndarray, ignore: np.ndarray) -> None:
    nose = [(236, 231), (252, 227), (270, 226), (291, 228), (289, 236), (280, 247), (268, 257), (260, 262),
            (254, 252), (246, 244), (238, 238)]  # fmt: skip
    cv2.fillPoly(obj, [np.array(nose, np.int32)], 1)


def _eye(obj: np.ndarray, ignore: np.ndarray) -> None:
    cv2.ellipse(obj, (168, 115), (33, 26), 0, 0, 360, 1, -1)
    cv2.ellipse(obj, (176, 113), (11, 21), 0, 0, 360, 0, -1)  # the pupil
    cv2.ellipse(ignore, (318, 137), (28, 25), 0, 0, 360, 1, -1)  # the other eye


_SHAPES = {
    ("coffee.png", "saucer"): _saucer,
    ("coffee.png", "crema"): _crema,
    ("chelsea.png", "nose"): _nose,
    ("chelsea.png", "eye"): _eye,
}

OBJECTS = (
    PhotoObject("coffee.png", "saucer", "red saucer on red-brown wood", around=(76, 69, 405, 320),
                inside=(100, 300, 150, 40)),
    PhotoObject("coffee.png", "crema", "coffee crema in a red cup, on brown wood", around=(206, 96, 165, 95),
                inside=(250, 130, 80, 30)),
    PhotoObject("chelsea.png", "nose", "a cat's pink nose in orange-brown fur", around=(236, 226, 56, 37),
                inside=(262, 232, 20, 12)),
    PhotoObject("chelsea.png", "eye", "a cat's yellow-green eye in brown fur", around=(135, 89, 67, 53),
                inside=(142, 100, 20, 30)),
)  # fmt: skip


def judge(selected: np.ndarray, obj: PhotoObject) -> tuple[float, float]:
    """``(share of the object kept, share of the background selected)`` for an H x W bool selection."""
    mask, ignore = obj.masks()
    kernel = np.ones((2 * GUARD + 1, 2 * GUARD + 1), np.uint8)
    core = cv2.erode(mask.astype(np.uint8), kernel) > 0
    background = (cv2.dilate(mask.astype(np.uint8), kernel) == 0) & ~ignore
    return float(selected[core].mean()), float(selected[background].mean())
