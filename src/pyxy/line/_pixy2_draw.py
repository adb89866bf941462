"""Drawing Pixy2's line features on an image, as PixyMon's line view shows them.

Data flow::

    LineFeatures (grid cells, 79 x 52) --scale to the image (cell centres)-->
        every vector: a line tail -> head with an arrow head (green when VALID,
                      grey while LEADING or TRAILING); the primary vector thicker, in red
        every intersection: a circle, its branches' angles beside it
        every barcode: a box with its code

Everything is drawn with OpenCV on a copy of the frame; the frame's own
size and channel order are kept (colours are given as RGB and swapped for
``channels="bgr"``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pyxy._validate import check_channels, check_frame

if TYPE_CHECKING:
    from pyxy.line.pixy2 import LineFeatures

__all__ = ["draw_features"]

_VALID = (40, 200, 40)
_OTHER = (150, 150, 150)
_PRIMARY = (230, 30, 30)
_NODE = (250, 200, 0)
_CODE = (40, 90, 250)


def draw_features(frame: np.ndarray, features: LineFeatures, channels: str = "rgb") -> np.ndarray:
    """``frame`` (H x W x 3 ``uint8``, any size) with ``features`` drawn on it, as PixyMon's line view.

    Grid cell (x, y) is drawn at the image point ``((x + 0.5) * W / 79, (y + 0.5) * H / 52)``.
    """
    import cv2

    image = np.ascontiguousarray(check_frame(frame, "frame").copy())
    order = check_channels(channels)
    h, w = image.shape[:2]
    sx, sy = w / 79, h / 52
    scale = max(1, round(min(h, w) / 200))

    def colour(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
        return rgb if order == "rgb" else (rgb[2], rgb[1], rgb[0])

    def point(x: int, y: int) -> tuple[int, int]:
        return (round((x + 0.5) * sx), round((y + 0.5) * sy))

    font = cv2.FONT_HERSHEY_SIMPLEX
    for v in features.vectors:
        c = _VALID if v.flags == 0 else _OTHER
        cv2.arrowedLine(image, point(v.x0, v.y0), point(v.x1, v.y1), colour(c), scale, cv2.LINE_AA, tipLength=0.08)
    p = features.primary.vector
    if p is not None:
        cv2.arrowedLine(
            image, point(p.x0, p.y0), point(p.x1, p.y1), colour(_PRIMARY), 2 * scale, cv2.LINE_AA, tipLength=0.1
        )
    for node in features.intersections:
        centre = point(node.x, node.y)
        cv2.circle(image, centre, 4 * scale, colour(_NODE), scale, cv2.LINE_AA)
        text = " ".join(str(b.angle) for b in node.branches)
        cv2.putText(image, text, (centre[0] + 6 * scale, centre[1]), font, 0.35 * scale, colour(_NODE), 1, cv2.LINE_AA)
    for code in features.barcodes:
        x, y = point(code.x, code.y)
        half = 5 * scale
        cv2.rectangle(image, (x - half, y - half), (x + half, y + half), colour(_CODE), scale)
        cv2.putText(image, str(code.code), (x + half + 2, y + half), font, 0.45 * scale, colour(_CODE), 1, cv2.LINE_AA)
    return image
