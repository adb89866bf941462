"""Hand-built Bayer frames for the M0 tests: quad colours in, a 400x640 sensor frame out."""

from __future__ import annotations

import numpy as np


def frame_of(quads: np.ndarray) -> np.ndarray:
    """A Bayer frame from quad colours: ``quads[k, c] = (B, Gb, Gr, R)``, shape (200, 320, 4)."""
    bayer = np.empty((400, 640), np.uint8)
    bayer[0::2, 0::2] = quads[..., 0]
    bayer[0::2, 1::2] = quads[..., 1]
    bayer[1::2, 0::2] = quads[..., 2]
    bayer[1::2, 1::2] = quads[..., 3]
    return bayer


def quads_of(colours: dict[int, tuple[int, int, int]], row: int = 0, background=(90, 90, 90)) -> np.ndarray:
    """Quads of a grey frame (``background`` B, G, R) whose line ``row`` has ``colours`` (column -> (B, G, R))."""
    q = np.empty((200, 320, 4), np.uint8)
    b, g, r = background
    q[...] = (b, g, g, r)
    for c, (b, g, r) in colours.items():
        q[row, c] = (b, g, g, r)
    return q
