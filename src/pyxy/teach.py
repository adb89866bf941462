"""Teaching signatures from sample images, as a Pixy is taught by pointing it at an object.

A Pixy user holds an object in front of the camera and presses the button
(or drags a box in PixyMon); the camera picks hue and saturation thresholds
from the object's pixels. :func:`teach` does the same on an image, from a
box (``roi``), a mask, or a seed point that grows over the object like the
button teach. :func:`sample_region` returns the pixels a teach learns from.

Data flow::

    image (H x W x 3 uint8, channels) and exactly one of
        roi=(x, y, w, h)  --clipped to the image----------------> sample region
        mask=H x W bool   --------------------------------------> sample region
        point=(x, y)      --grown over 4 x 4 cells (see below)--> sample region
    sample region's RGB --hsv_full--> H, S, V of each pixel
      --drop hueless pixels (S < 40 or V < 30)----------------> chromatic pixels
      --dominant chroma: median of (S cos H, S sin H)---------> the object's colour
      --keep pixels whose chroma is near it-------------------> core pixels
      --add the core as seen with a white balance 10 % warmer
        and 10 % cooler-------------------------------------> pool
      --hue unwrapped about the dominant hue; 10th..90th
        percentile of the pool plus a margin; saturation
        likewise--------------------------------------------> taught box
    taught box --Signature(hue, saturation, value=(30, 255), range=range)--> Signature

The rules, with the reasons:

- **Hueless pixels.** A pixel with saturation below
  :data:`HUELESS_SATURATION` (40 of 255) is grey or white, and one darker
  than :data:`HUELESS_VALUE` (30 of 255) is near black: its 8-bit hue is
  noise (``(12, 4, 4)`` has a "saturated red" hue). Such pixels never shape
  the box, and a sample where fewer than half the pixels have a hue raises
  :class:`~pyxy.errors.TeachError` (Pixy cannot teach grey, black or white
  either).
- **Dominant colour and core.** The object's colour is the component-wise
  median of the chroma vectors ``S (cos H, sin H)``: a median, so up to half
  the sample may be something else, and a vector, so red on both sides of
  hue 0 is one colour. Pixels whose chroma lies farther than
  ``max(24, 0.5 S_dominant)`` from it (another colour, or the same hue much
  paler, like a beige desk around an orange ball) are left out; if that
  leaves fewer than half, the sample has no dominant colour (TeachError).
- **Hue on the circle.** Hues are unwrapped about the dominant hue
  (differences in -128..127), so a red object straddling hue 0 gives a
  wrapping box such as ``(243, 8)``.
- **White-balance drift.** A camera's colour balance moves with the light:
  under a warmer lamp red rises and blue falls. Some colours' hue barely
  moves (red, orange), others' moves a lot (violet and cyan, whose hue is
  set by two channels of similar size). The core is therefore also taken
  as it would look with the red and blue gains
  :data:`WHITE_BALANCE_DRIFT` (10 %) higher and lower, and the box covers
  all three, so each colour gets the tolerance it needs and no more.
- **Percentiles, then a margin.** The box spans the 10th to 90th percentile
  of that pool (robust to stray edge pixels, unlike min/max), widened on
  each side by :data:`HUE_MARGIN` hue levels (or :data:`SATURATION_MARGIN`
  saturation levels) plus a quarter of the spread, for sensor noise and the
  darker parts of shaded objects. ``range`` then scales the box about its
  centre, like Pixy's signature range slider: the taught box is stored and
  ``range`` passed to the :class:`~pyxy.Signature`.
- **Value.** Pixy ignores brightness, which is what makes it robust to
  lighting: a darker or brighter scene keeps its colours' hue and
  saturation. pyxy keeps value open, ``(30, 255)``, leaving out only the
  near-black pixels whose hue is meaningless (see above).
- **Point teach.** The image is cut into 4 x 4 pixel cells, aligned so that
  one cell is centred on the seed. A cell's colour is the HSV of its mean
  RGB (averaging takes out sensor noise). Starting from the seed's cell, the
  region takes in every 4-connected neighbour cell that has a hue (as
  above), a hue within :data:`GROW_HUE` (6) levels of the seed cell's, and
  a saturation within a factor :data:`GROW_SATURATION` (0.6) of the seed
  cell's, either way. Shading leaves hue and saturation alone, so the region
  spreads over a shaded object; it stops where the colour changes, at the
  object's edge (red and orange, Pixy's closest recommended colours, are
  about 20 hue levels apart). The region is one connected component of the
  cell grid, so it is bounded by the image and costs one pass over it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pyxy._validate import MAX_INT, check_channels, check_frame, describe
from pyxy.color import Channels, hsv_full
from pyxy.errors import ParameterError, ParameterTypeError, TeachError
from pyxy.signatures import MAX_RANGE, Signature

__all__ = [
    "CELL",
    "GROW_HUE",
    "GROW_SATURATION",
    "HUELESS_SATURATION",
    "HUELESS_VALUE",
    "HUE_MARGIN",
    "MIN_SAMPLE_PIXELS",
    "SATURATION_MARGIN",
    "sample_region",
    "teach",
]

#: Pixels with a saturation below this (of 255) are grey or white: no usable hue.
HUELESS_SATURATION = 40
#: Pixels with a value below this (of 255) are near black: no usable hue.
HUELESS_VALUE = 30
#: A sample needs at least this many pixels with a hue.
MIN_SAMPLE_PIXELS = 16
#: Lower and upper percentiles of the core pixels that span the taught box.
PERCENTILES = (10.0, 90.0)
#: Hue levels (of 256) added on each side of the percentile span.
HUE_MARGIN = 4
#: Saturation levels (of 255) added on each side of the percentile span.
SATURATION_MARGIN = 16
#: Side of the square cells a point teach grows over, in pixels.
CELL = 4
#: A point teach grows into cells whose hue is at most this many levels (of 256) from the seed cell's...
GROW_HUE = 6
#: ... and whose saturation is within this factor of the seed cell's (either way).
GROW_SATURATION = 0.6

#: The sample is also taken as it would look with red and blue gains this much
#: higher and lower (a warmer or a cooler white balance).
WHITE_BALANCE_DRIFT = 0.10

_DRIFT_GAINS = (
    (1 + WHITE_BALANCE_DRIFT, 1.0, 1 - WHITE_BALANCE_DRIFT),
    (1 - WHITE_BALANCE_DRIFT, 1.0, 1 + WHITE_BALANCE_DRIFT),
)
_SPREAD_MARGIN = 0.25
_MIN_CHROMATIC_SHARE = 0.5
_CORE_RADIUS = 0.5
_CORE_RADIUS_MIN = 24.0
_TWO_PI_OVER_256 = 2.0 * math.pi / 256.0


# --------------------------------------------------------------------------- arguments


def _int_tuple(value: Any, n: int, name: str, form: str) -> tuple[int, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ParameterTypeError(f"{name} must be {form} ({n} integers), got {describe(value)}")
    if len(value) != n:
        raise ParameterError(f"{name} must be {form} ({n} integers), got {describe(value)}")
    items = []
    for item in value:
        if isinstance(item, (bool, np.bool_)) or not isinstance(item, (int, np.integer)):
            raise ParameterTypeError(f"{name} must be {form} of integers, got {describe(value)}")
        if not -MAX_INT <= int(item) <= MAX_INT:
            raise ParameterError(f"{name} must be {form} of integers in -{MAX_INT}..{MAX_INT}, got {describe(value)}")
        items.append(int(item))
    return tuple(items)


def _roi_region(shape: tuple[int, int], roi: Any) -> np.ndarray:
    x, y, w, h = _int_tuple(roi, 4, "roi", "(x, y, width, height)")
    if w <= 0 or h <= 0:
        raise ParameterError(f"roi width and height must be > 0, got (x, y, width, height) = {(x, y, w, h)}")
    rows, cols = shape
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, cols), min(y + h, rows)
    if x0 >= x1 or y0 >= y1:
        raise TeachError(
            f"roi (x, y, width, height) = {(x, y, w, h)} lies outside the {cols}x{rows} image; "
            f"x must be in 0..{cols - 1} and y in 0..{rows - 1}"
        )
    region = np.zeros(shape, bool)
    region[y0:y1, x0:x1] = True
    return region


def _mask_region(shape: tuple[int, int], mask: Any) -> np.ndarray:
    if not isinstance(mask, np.ndarray):
        raise ParameterTypeError(f"mask must be a numpy array of shape {shape} and dtype bool, got {describe(mask)}")
    if mask.shape != shape:
        raise ParameterError(f"mask must have the image's shape {shape} (rows, columns), got shape {mask.shape}")
    if mask.dtype != np.bool_:
        raise ParameterTypeError(f"mask must have dtype bool, got dtype {mask.dtype}; use mask != 0")
    if not mask.any():
        raise TeachError("mask is empty: it selects no pixel of the image")
    return mask.copy()


def _check_point(shape: tuple[int, int], point: Any) -> tuple[int, int]:
    x, y = _int_tuple(point, 2, "point", "(x, y)")
    rows, cols = shape
    if not (0 <= x < cols and 0 <= y < rows):
        raise TeachError(
            f"point (x, y) = {(x, y)} lies outside the {cols}x{rows} image; "
            f"x must be in 0..{cols - 1} and y in 0..{rows - 1}"
        )
    return x, y


# --------------------------------------------------------------------------- colour helpers


def _to_u8(levels: np.ndarray) -> np.ndarray:
    return np.clip(np.floor(levels + 0.5), 0, 255).astype(np.uint8)


def _hueless(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    return (s < HUELESS_SATURATION) | (v < HUELESS_VALUE)


def _chroma(h: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    angle = h.astype(np.float64) * _TWO_PI_OVER_256
    sat = s.astype(np.float64)
    return sat * np.cos(angle), sat * np.sin(angle)


def _hueless_reason(s: np.ndarray, v: np.ndarray, where: str) -> str:
    """Why a sample has no hue: black, white or grey, from its median levels."""
    med_s, med_v = float(np.median(s)), float(np.median(v))
    if med_v < HUELESS_VALUE:
        kind = "black (too dark for a hue)"
    elif med_s < HUELESS_SATURATION and med_v >= 200:
        kind = "white"
    else:
        kind = "grey (too little saturation for a hue)"
    return (
        f"{where} is {kind}: median saturation {med_s:.0f}, median value {med_v:.0f} of 255; a signature needs "
        f"colour (saturation >= {HUELESS_SATURATION} and value >= {HUELESS_VALUE}) in at least half its pixels, "
        "as Pixy cannot teach grey, black or white either"
    )


# --------------------------------------------------------------------------- point teach


def _cell_edges(seed: int, size: int) -> np.ndarray:
    """Start indices of cells of side CELL along one axis, one cell centred on ``seed``."""
    first = (seed - CELL // 2) % CELL
    starts = list(range(first, size, CELL))
    if first > 0:
        starts.insert(0, 0)
    return np.asarray(starts, np.intp)


def _grow(image: np.ndarray, hsv: np.ndarray, point: tuple[int, int], channels: str) -> np.ndarray:
    import cv2

    x, y = point
    rows, cols = hsv.shape[:2]
    row_edges, col_edges = _cell_edges(y, rows), _cell_edges(x, cols)
    sums = np.add.reduceat(np.add.reduceat(image.astype(np.int64), row_edges, axis=0), col_edges, axis=1)
    heights = np.diff(np.append(row_edges, rows))
    widths = np.diff(np.append(col_edges, cols))
    counts = heights[:, None] * widths[None, :]
    means = np.ascontiguousarray(np.floor(sums / counts[:, :, None] + 0.5).astype(np.uint8))
    cell_hsv = hsv_full(means, channels=channels)  # type: ignore[arg-type]
    ch, cs, cv = cell_hsv[..., 0], cell_hsv[..., 1], cell_hsv[..., 2]
    i = int(np.searchsorted(row_edges, y, side="right") - 1)
    j = int(np.searchsorted(col_edges, x, side="right") - 1)
    if _hueless(cs[i, j], cv[i, j]):
        sy, sx = slice(row_edges[i], row_edges[i] + heights[i]), slice(col_edges[j], col_edges[j] + widths[j])
        raise TeachError(
            _hueless_reason(hsv[sy, sx, 1], hsv[sy, sx, 2], f"the {CELL}x{CELL} cell around point (x, y) = {(x, y)}")
        )
    # Hue within GROW_HUE levels of the seed cell's, saturation within a factor GROW_SATURATION.
    hue_step = np.abs((ch.astype(np.int64) - int(ch[i, j]) + 128) % 256 - 128)
    ratio = cs.astype(np.float64) / float(cs[i, j])
    similar = ~_hueless(cs, cv) & (hue_step <= GROW_HUE) & (ratio >= GROW_SATURATION) & (ratio <= 1 / GROW_SATURATION)
    _, labels = cv2.connectedComponents(similar.astype(np.uint8), connectivity=4)
    cells = labels == labels[i, j]
    return np.repeat(np.repeat(cells, heights, axis=0), widths, axis=1)


# --------------------------------------------------------------------------- public API


def sample_region(
    image: np.ndarray,
    *,
    roi: tuple[int, int, int, int] | None = None,
    mask: np.ndarray | None = None,
    point: tuple[int, int] | None = None,
    channels: Channels = "rgb",
) -> np.ndarray:
    """The pixels :func:`teach` learns from, as an H x W ``bool`` mask.

    Parameters are those of :func:`teach`. A ``roi`` is clipped to the
    image; a ``point`` grows over the object (module docstring).

    Raises
    ------
    ParameterError
        Not exactly one of ``roi``, ``mask``, ``point``, or one of them malformed.
    TeachError
        The region lies outside the image, the mask is empty, or the seed
        point has no hue.
    """
    given = [name for name, value in (("roi", roi), ("mask", mask), ("point", point)) if value is not None]
    if len(given) != 1:
        got = "none of them" if not given else " and ".join(given)
        raise ParameterError(f"give exactly one of roi=(x, y, w, h), mask=HxW bool or point=(x, y); got {got}")
    channels = check_channels(channels)
    image = check_frame(image, "image")
    shape = (int(image.shape[0]), int(image.shape[1]))
    if roi is not None:
        return _roi_region(shape, roi)
    if mask is not None:
        return _mask_region(shape, mask)
    seed = _check_point(shape, point)
    return _grow(image, hsv_full(image, channels=channels), seed, channels)


def teach(
    image: np.ndarray,
    *,
    roi: tuple[int, int, int, int] | None = None,
    mask: np.ndarray | None = None,
    point: tuple[int, int] | None = None,
    channels: Channels = "rgb",
    range: float = 1.0,
    label: str = "",
) -> Signature:
    """Teach a signature from the pixels of an object in ``image``.

    Parameters
    ----------
    image:
        H x W x 3 ``uint8`` image in ``channels`` order.
    roi:
        ``(x, y, width, height)`` of a box on the object (clipped to the
        image), as dragged in PixyMon. Best drawn inside the object.
    mask:
        H x W ``bool``: exactly the object's pixels.
    point:
        ``(x, y)`` of a pixel on the object: the region grows from it over
        neighbouring 4 x 4 cells of similar colour and stops at the object's
        edge, like Pixy's button teach.
    channels:
        ``"rgb"`` (default) or ``"bgr"`` (OpenCV frames).
    range:
        Pixy's signature range (> 0): 1.0 tracks the box as taught, larger
        values widen it about its centre, smaller ones narrow it.
    label:
        The signature's name.

    Exactly one of ``roi``, ``mask`` and ``point`` must be given.

    Returns
    -------
    Signature
        Hue and saturation from the sample (hue wraps through 0 for red),
        value ``(30, 255)``: brightness is ignored except near black.

    Raises
    ------
    ParameterError
        Not exactly one of ``roi``, ``mask``, ``point``; a malformed one; a
        bad ``channels`` or ``range`` (:class:`~pyxy.errors.ParameterTypeError`,
        also a ``TypeError``, when one has the wrong type).
    TeachError
        The sample cannot make a usable signature; the message says why:
        grey, black or white (no hue), too few pixels, outside the image, an
        empty mask, or no dominant colour.
    FrameError
        ``image`` is not an H x W x 3 ``uint8`` array.

    Examples
    --------
    >>> import numpy as np
    >>> from pyxy.teach import teach
    >>> image = np.full((60, 80, 3), 128, np.uint8); image[20:40, 30:60] = (220, 30, 40)
    >>> sig = teach(image, roi=(32, 22, 26, 16), label="red")
    >>> sig.wraps, sig.value
    (True, (30, 255))
    """
    if isinstance(range, (bool, np.bool_)) or not isinstance(range, (int, float, np.integer, np.floating)):
        raise ParameterTypeError(f"range must be a number > 0, got {describe(range)}")
    if not (math.isfinite(range) and 0 < range <= MAX_RANGE):
        raise ParameterError(f"range must be a finite number in (0, {MAX_RANGE:g}], got {range!r}")
    if not isinstance(label, str):
        raise ParameterTypeError(f"label must be a string, got {describe(label)}")
    region = sample_region(image, roi=roi, mask=mask, point=point, channels=channels)
    frame = check_frame(image, "image")
    rgb = frame[region] if channels == "rgb" else frame[region][:, ::-1]
    how = "roi" if roi is not None else "mask" if mask is not None else "point"
    hue, saturation = _taught_box(np.ascontiguousarray(rgb), how)
    return Signature(hue=hue, saturation=saturation, value=(HUELESS_VALUE, 255), label=label, range=float(range))


def _hsv_rows(rgb: np.ndarray) -> np.ndarray:
    return hsv_full(np.ascontiguousarray(rgb.reshape(-1, 1, 3))).reshape(-1, 3)


def _taught_box(rgb: np.ndarray, how: str) -> tuple[tuple[int, int], tuple[int, int]]:
    """``(hue, saturation)`` boxes from the sample's N x 3 RGB levels (module docstring)."""
    where = f"the sample ({how}, {len(rgb)} px)"
    if len(rgb) < MIN_SAMPLE_PIXELS:
        raise TeachError(
            f"{where} is too small: a signature needs at least {MIN_SAMPLE_PIXELS} pixels; "
            "use a larger region on the object"
        )
    pixels = _hsv_rows(rgb)
    h, s, v = pixels[:, 0], pixels[:, 1], pixels[:, 2]
    chromatic = ~_hueless(s, v)
    n_chromatic = int(np.count_nonzero(chromatic))
    if n_chromatic < max(MIN_SAMPLE_PIXELS, _MIN_CHROMATIC_SHARE * len(pixels)):
        raise TeachError(_hueless_reason(s, v, where))
    h, s = h[chromatic], s[chromatic]
    a, b = _chroma(h, s)
    dom_a, dom_b = float(np.median(a)), float(np.median(b))
    dom_s = math.hypot(dom_a, dom_b)
    core = np.hypot(a - dom_a, b - dom_b) <= max(_CORE_RADIUS_MIN, _CORE_RADIUS * dom_s)
    if int(np.count_nonzero(core)) < max(MIN_SAMPLE_PIXELS, 0.5 * n_chromatic):
        raise TeachError(
            f"{where} has no dominant colour: fewer than half its coloured pixels are close to their median "
            "colour; draw the region on one object of one colour"
        )
    # The core as it would look under a white-balance drift either way.
    core_rgb = rgb[chromatic][core].astype(np.float64)
    drifted = [core_rgb * np.array(gains) for gains in _DRIFT_GAINS]
    pool = np.concatenate([pixels[chromatic][core], *(_hsv_rows(_to_u8(d)) for d in drifted)])
    pool = pool[~_hueless(pool[:, 1], pool[:, 2])]  # a drift can push a pale pixel below the hue threshold
    h, s = pool[:, 0], pool[:, 1]
    dom_h = math.atan2(dom_b, dom_a) / _TWO_PI_OVER_256
    # Hue differences from the dominant hue, in -128..127: the circle cut opposite the object.
    offset = (h.astype(np.float64) - dom_h + 128.0) % 256.0 - 128.0
    lo, hi = np.percentile(offset, PERCENTILES)
    spread = hi - lo
    lo, hi = lo - HUE_MARGIN - _SPREAD_MARGIN * spread, hi + HUE_MARGIN + _SPREAD_MARGIN * spread
    if hi - lo >= 255:
        hue = (0, 255)
    else:
        hue = (math.floor(dom_h + lo) % 256, math.ceil(dom_h + hi) % 256)
    s_lo, s_hi = np.percentile(s.astype(np.float64), PERCENTILES)
    s_spread = s_hi - s_lo
    saturation = (
        max(HUELESS_SATURATION, math.floor(s_lo - SATURATION_MARGIN - _SPREAD_MARGIN * s_spread)),
        min(255, math.ceil(s_hi + SATURATION_MARGIN + _SPREAD_MARGIN * s_spread)),
    )
    return hue, saturation
