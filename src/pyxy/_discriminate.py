"""The signature box that keeps most of a taught region and rejects most of the rest of the image.

:func:`pyxy.teach.teach` learns a box from the region's pixels alone; when
that box also selects much of what lies outside the region (a red saucer on
red-brown wood), this module searches for a better one, using the pixels
that should not be selected (the *negatives*) as well.

Data flow::

    H, S, V levels of the region's pixels and of the negatives, the region's
    dominant hue
      --hue as an offset from the dominant hue (so no box wraps), S and V in
        bins of SATURATION_STEP and VALUE_STEP levels--> two 3-D histograms
      --cumulative sums along the three axes--> the count of any box in
        eight lookups
      --every box of the grid: hue from dominant - HUE_WINDOW to dominant +
        HUE_WINDOW in steps of HUE_STEP, saturation from HUELESS_SATURATION
        and value from HUELESS_VALUE upwards, both open to 255
      --score = share of the region kept - REST_WEIGHT * share of the
        negatives kept - SIZE_PENALTY * its hue and saturation span--> the best box
        (region share, negatives share)

The score is Youden's J with the negatives weighted: a colour cell is worth
including when it holds a larger share of the region than REST_WEIGHT
times its share of the negatives. Shares, not pixel counts, so a small
region on a large image is not drowned by the background. The grid is
25 x 25 x 27 x 15 boxes (about 250,000), scored at once with numpy in a few
milliseconds; the histograms cost one ``bincount`` over the pixels.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: Hue levels either side of the dominant hue that a searched box may reach.
HUE_WINDOW = 48
#: Step of the searched hue bounds, in levels of 256.
HUE_STEP = 2
#: Width of the saturation bins, in levels (the searched lower bounds are multiples of it).
SATURATION_STEP = 8
#: Width of the value bins, in levels (likewise).
VALUE_STEP = 16
#: Weight of the negatives' share against the region's in the score.
REST_WEIGHT = 1.5
#: Score lost per hue level a box spans (and per saturation level, a quarter of it): a
#: box widens only for region pixels, never into colours the region lacks, so a colour
#: the photograph happens not to show elsewhere is not accepted. Value costs nothing:
#: Pixy leaves brightness open, which keeps a signature working in other light.
SIZE_PENALTY = 0.0005

_S_BINS = 256 // SATURATION_STEP
_V_BINS = 256 // VALUE_STEP


@dataclass(frozen=True)
class Box:
    """A searched box, in levels, and how it scores."""

    hue: tuple[int, int]
    saturation: tuple[int, int]
    value: tuple[int, int]
    region_share: float
    negatives_share: float

    @property
    def score(self) -> float:
        return score(self.region_share, self.negatives_share, self.hue, self.saturation, self.value)


def score(
    region_share: float,
    negatives_share: float,
    hue: tuple[int, int],
    saturation: tuple[int, int],
    value: tuple[int, int],
) -> float:
    """The search's score of a box given in levels (module docstring)."""
    size = _size_penalty((hue[1] - hue[0]) % 256, saturation[1] - saturation[0])
    return region_share - REST_WEIGHT * negatives_share - float(size)


def _size_penalty(hue_span: Any, saturation_span: Any) -> Any:
    """SIZE_PENALTY times the box's size: hue levels, plus a quarter of the saturation levels."""
    return SIZE_PENALTY * (hue_span + saturation_span / 4)


def _cumulative(offset: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Counts of pixels with hue offset < a, saturation bin < b, value bin < c, as an array [a, b, c]."""
    cells = (offset.astype(np.int64) * _S_BINS + s // SATURATION_STEP) * _V_BINS + v // VALUE_STEP
    counts = np.bincount(cells, minlength=256 * _S_BINS * _V_BINS).reshape(256, _S_BINS, _V_BINS)
    out = np.zeros((257, _S_BINS + 1, _V_BINS + 1), np.int64)
    out[1:, 1:, 1:] = counts.cumsum(0).cumsum(1).cumsum(2)
    return out


def _box_counts(c: np.ndarray, u0: np.ndarray, u1: np.ndarray, s0: np.ndarray, v0: np.ndarray) -> np.ndarray:
    """Pixels with hue offset in u0..u1, saturation bin >= s0, value bin >= v0 (broadcast)."""
    s1, v1, u1 = _S_BINS, _V_BINS, u1 + 1
    counts: np.ndarray = (
        c[u1, s1, v1] - c[u0, s1, v1] - c[u1, s0, v1] - c[u1, s1, v0]
        + c[u0, s0, v1] + c[u0, s1, v0] + c[u1, s0, v0] - c[u0, s0, v0]
    )  # fmt: skip
    return counts


def best_box(
    region_hsv: np.ndarray, negatives_hsv: np.ndarray, dominant_hue: int, min_saturation: int, min_value: int
) -> Box:
    """The best box of the search grid (module docstring) for N x 3 HSV levels of the region and the negatives.

    ``min_saturation`` and ``min_value`` are the lowest lower bounds tried
    (pixels below them have no usable hue). Both arrays must be non-empty.
    """
    dom = int(dominant_hue) % 256

    def cumulative(hsv: np.ndarray) -> np.ndarray:
        h, s, v = (hsv[:, k].astype(np.int64) for k in range(3))
        return _cumulative((h - dom + 128) % 256, s, v)

    c_region, c_neg = cumulative(region_hsv), cumulative(negatives_hsv)
    u0 = np.arange(128 - HUE_WINDOW, 129, HUE_STEP)[:, None, None, None]
    u1 = np.arange(128, 129 + HUE_WINDOW, HUE_STEP)[None, :, None, None]
    s0 = np.arange(-(-min_saturation // SATURATION_STEP), _S_BINS)[None, None, :, None]
    v0 = np.arange(-(-min_value // VALUE_STEP), _V_BINS)[None, None, None, :]
    region_share = _box_counts(c_region, u0, u1, s0, v0) / len(region_hsv)
    neg_share = _box_counts(c_neg, u0, u1, s0, v0) / len(negatives_hsv)
    size = _size_penalty(u1 - u0, 255 - s0 * SATURATION_STEP)
    score = region_share - REST_WEIGHT * neg_share - size
    i, j, k, m = np.unravel_index(int(np.argmax(score)), score.shape)
    lo, hi = int(u0.flat[i]), int(u1.flat[j])
    return Box(
        hue=((lo + dom - 128) % 256, (hi + dom - 128) % 256),
        saturation=(int(s0.flat[k]) * SATURATION_STEP, 255),
        value=(int(v0.flat[m]) * VALUE_STEP, 255),
        region_share=float(region_share[i, j, k, m]),
        negatives_share=float(neg_share[i, j, k, m]),
    )


def box_shares(
    region_hsv: np.ndarray,
    negatives_hsv: np.ndarray,
    hue: tuple[int, int],
    saturation: tuple[int, int],
    value: tuple[int, int],
) -> tuple[float, float]:
    """Shares of the region's and the negatives' pixels (N x 3 HSV levels) inside a box given in levels."""

    def share(hsv: np.ndarray) -> float:
        if not len(hsv):
            return 0.0
        h, s, v = (hsv[:, k].astype(np.int64) for k in range(3))
        inside = ((h - hue[0]) % 256 <= (hue[1] - hue[0]) % 256) & (s >= saturation[0]) & (s <= saturation[1])
        inside &= (v >= value[0]) & (v <= value[1])
        return float(np.count_nonzero(inside)) / len(hsv)

    return share(region_hsv), share(negatives_hsv)
