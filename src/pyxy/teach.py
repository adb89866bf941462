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
    taught box, and the negatives: the pixels that are not the object (the
        rest of the image; for a box drawn inside an object, the image
        outside that object, grown from the box over cells of its colour)
      --the taught box selects more than REST_OK of the negatives?
        search the hue, saturation and value box that keeps most of the
        region and rejects most of them (pyxy._discriminate)--> box
    box --Signature(hue, saturation, value, range=range)--> Signature
    (report=True: the signature --classify, Pipeline--> TeachResult: shares
        of the region and of the negatives selected, the largest block
        against the region, advice)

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
- **Negatives.** PixyMon learns from the region alone, so a red saucer on
  red-brown wood teaches a box that selects most of the wood too. Here the
  taught box is checked against the pixels that should not be selected;
  when it keeps more than :data:`REST_OK` (2 %) of them, every box of a
  grid around the dominant hue is scored by the share of the region it
  keeps minus 1.5 times the share of the negatives it keeps, and the best
  box replaces the taught one if it rejects more. Which pixels are
  negatives depends on how the region was drawn: a box of which at least
  :data:`PURE_REGION` (80 %) is the dominant colour lies *inside* its
  object, whose pixels outside the box must not count against it, so the
  object is found by growing the box over 4 x 4 cells of the dominant
  colour (as in a point teach) and only the rest is negative; a box
  drawn *around* an object holds background, and everything outside it is
  negative; a mask or a grown point is the object itself. A narrowed box
  fits this image more closely than the percentile box: it keeps less
  margin for a change of light.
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
import warnings
from dataclasses import dataclass, replace
from typing import Any, Literal, overload

import numpy as np

from pyxy import _discriminate
from pyxy._validate import MAX_INT, check_bool, check_channels, check_frame, check_int, check_real, describe
from pyxy.color import Channels, hsv_full
from pyxy.errors import ParameterError, ParameterTypeError, TeachError, TeachWarning
from pyxy.signatures import MAX_RANGE, Signature, SignatureSet

__all__ = [
    "CELL",
    "GROW_HUE",
    "GROW_SATURATION",
    "HUELESS_SATURATION",
    "HUELESS_VALUE",
    "HUE_MARGIN",
    "MIN_SAMPLE_PIXELS",
    "PURE_REGION",
    "REST_OK",
    "REST_WARN",
    "SATURATION_MARGIN",
    "TeachResult",
    "hue_name",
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

#: A box region is taken to lie inside its object when at least this share of its
#: pixels have the dominant colour (a hue within PURE_HUE levels, a like saturation).
PURE_REGION = 0.8
PURE_HUE = 8
#: The taught box is kept when it selects at most this share of the negatives...
REST_OK = 0.02
#: ... and a taught signature that selects more than this share of them comes with advice.
REST_WARN = 0.05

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
    parts = form.strip("()").split(", ")
    return tuple(
        check_int(item, f"{name} {part}", minimum=-MAX_INT, maximum=MAX_INT)
        for item, part in zip(value, parts, strict=True)
    )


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
    out: np.ndarray = np.clip(np.floor(levels + 0.5), 0, 255).astype(np.uint8)
    return out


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


def _cell_colours(
    image: np.ndarray, row_edges: np.ndarray, col_edges: np.ndarray, channels: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """HSV of each cell's mean RGB, and the cells' heights and widths."""
    rows, cols = image.shape[:2]
    sums = np.add.reduceat(np.add.reduceat(image.astype(np.int64), row_edges, axis=0), col_edges, axis=1)
    heights = np.diff(np.append(row_edges, rows))
    widths = np.diff(np.append(col_edges, cols))
    counts = heights[:, None] * widths[None, :]
    means = np.ascontiguousarray(np.floor(sums / counts[:, :, None] + 0.5).astype(np.uint8))
    return hsv_full(means, channels=channels), heights, widths  # type: ignore[arg-type]


def _similar_cells(cell_hsv: np.ndarray, hue: float, saturation: float) -> np.ndarray:
    """Cells with a hue within GROW_HUE levels of ``hue`` and a saturation within a factor GROW_SATURATION."""
    ch, cs, cv = cell_hsv[..., 0], cell_hsv[..., 1], cell_hsv[..., 2]
    hue_step = np.abs((ch.astype(np.int64) - round(hue) + 128) % 256 - 128)
    ratio = cs.astype(np.float64) / max(float(saturation), 1.0)
    similar: np.ndarray = ~_hueless(cs, cv) & (hue_step <= GROW_HUE)
    similar &= (ratio >= GROW_SATURATION) & (ratio <= 1 / GROW_SATURATION)
    return similar


def _connected_to(similar: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The 4-connected components of ``similar`` that hold a seed cell."""
    import cv2

    _, labels = cv2.connectedComponents(similar.astype(np.uint8), connectivity=4)
    found = np.unique(labels[seeds & similar])
    return np.isin(labels, found[found > 0])


def _grow(image: np.ndarray, hsv: np.ndarray, point: tuple[int, int], channels: str) -> np.ndarray:
    x, y = point
    rows, cols = hsv.shape[:2]
    row_edges, col_edges = _cell_edges(y, rows), _cell_edges(x, cols)
    cell_hsv, heights, widths = _cell_colours(image, row_edges, col_edges, channels)
    i = int(np.searchsorted(row_edges, y, side="right") - 1)
    j = int(np.searchsorted(col_edges, x, side="right") - 1)
    if _hueless(cell_hsv[i, j, 1], cell_hsv[i, j, 2]):
        sy, sx = slice(row_edges[i], row_edges[i] + heights[i]), slice(col_edges[j], col_edges[j] + widths[j])
        raise TeachError(
            _hueless_reason(hsv[sy, sx, 1], hsv[sy, sx, 2], f"the {CELL}x{CELL} cell around point (x, y) = {(x, y)}")
        )
    seed = np.zeros(cell_hsv.shape[:2], bool)
    seed[i, j] = True
    cells = _connected_to(_similar_cells(cell_hsv, float(cell_hsv[i, j, 0]), float(cell_hsv[i, j, 1])), seed)
    return np.repeat(np.repeat(cells, heights, axis=0), widths, axis=1)


def _grow_from(image: np.ndarray, region: np.ndarray, hue: float, saturation: float, channels: str) -> np.ndarray:
    """The cells of the dominant colour (``hue``, ``saturation``) connected to ``region``: the object it lies on."""
    rows, cols = region.shape
    row_edges, col_edges = np.arange(0, rows, CELL), np.arange(0, cols, CELL)
    cell_hsv, heights, widths = _cell_colours(image, row_edges, col_edges, channels)
    seeds = np.logical_or.reduceat(np.logical_or.reduceat(region, row_edges, axis=0), col_edges, axis=1)
    cells = _connected_to(_similar_cells(cell_hsv, hue, saturation), seeds)
    return np.repeat(np.repeat(cells, heights, axis=0), widths, axis=1)


# --------------------------------------------------------------------------- public API

#: Centres of the hue names of :func:`hue_name`, in HSV_FULL levels (0..255, red at 0).
HUE_NAMES = (
    (0, "red"), (17, "orange"), (38, "yellow"), (60, "yellow-green"), (85, "green"), (128, "cyan"),
    (160, "blue"), (188, "violet"), (213, "magenta"), (236, "pink-red"), (256, "red"),
)  # fmt: skip


def hue_name(hue: tuple[int, int]) -> str:
    """The name of the colour at the middle of a hue range (``(lo, hi)``, wrapping through 0 when ``lo > hi``).

    >>> hue_name((4, 18)), hue_name((240, 10)), hue_name((153, 170))
    ('orange', 'red', 'blue')
    """
    lo, hi = hue
    middle = (lo + ((hi - lo) % 256) / 2) % 256
    return min(HUE_NAMES, key=lambda item: abs(item[0] - middle))[1]


#: Which pixels a :class:`TeachResult`'s ``rest_share`` counts.
Negatives = Literal["rest", "outside object", "none"]


@dataclass(frozen=True, eq=False)
class TeachResult:
    """A taught signature with what it selects in the image it was taught from: ``teach(..., report=True)``.

    ``negatives`` says which pixels ``rest_share`` counts: ``"rest"`` (every
    pixel outside the region: for a mask, a grown point, or a box drawn
    around the object), ``"outside object"`` (a box drawn inside an object:
    the object's pixels outside the box are not counted against it; the
    object is the box grown over cells of its colour) or ``"none"`` (the
    region is the whole image).
    """

    #: The signature, as :func:`teach` returns it without ``report``.
    signature: Signature
    #: H x W bool: the pixels taught from.
    region: np.ndarray
    #: H x W bool: the pixels the signature selects in the image.
    selected: np.ndarray
    #: Share of the region's pixels the signature selects, 0..1.
    region_share: float
    #: Share of the negatives (see the class docstring) it selects, 0..1.
    rest_share: float
    #: Area of the largest block's box over the area of the region's bounding box (None: no block).
    largest_block_ratio: float | None
    negatives: Negatives
    #: True when the box was narrowed to reject the negatives (module docstring).
    narrowed: bool
    #: Hue of the region's dominant colour (0..256, fractional; the median of its chroma vectors).
    dominant_hue: float = 0.0
    #: Warnings: a region clipped to the image, a signature that selects much of the rest.
    notes: tuple[str, ...] = ()

    @property
    def colour(self) -> str:
        """The everyday name of the region's dominant hue (``"orange"``; see :func:`hue_name`).

        A frame in BGR order taught as RGB shows here: an orange ball comes out blue.
        """
        hue = round(self.dominant_hue) % 256
        return hue_name((hue, hue))

    def summary(self) -> str:
        """One sentence: ``selects 92 % of the region and 1.3 % of the rest of the image; ...``."""
        rest = {"rest": "the rest of the image", "outside object": "the image outside the object"}.get(
            self.negatives, "the rest of the image"
        )
        text = f"selects {self.region_share:.0%} of the region and {self.rest_share:.1%} of {rest}"
        if self.largest_block_ratio is None:
            return text + "; no block"
        return text + f"; the largest block is {self.largest_block_ratio:.1f}x the region"

    def advice(self) -> str:
        """What to change when the signature selects much of the rest of the image."""
        what = f"the signature also selects {self.rest_share:.0%} of the " + (
            "image outside the object" if self.negatives == "outside object" else "rest of the image"
        )
        if self.negatives == "rest" and not self.narrowed:
            return what + ": its colour is common there; teach from a box inside the object, or give a mask"
        return (
            what + ": the background has the object's colour; a smaller range (0.8) narrows the signature, "
            "a region on the object's most saturated part helps, and a colour code tells such objects apart"
        )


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


@overload
def teach(
    image: np.ndarray,
    *,
    roi: tuple[int, int, int, int] | None = ...,
    mask: np.ndarray | None = ...,
    point: tuple[int, int] | None = ...,
    channels: Channels = ...,
    range: float = ...,
    label: str = ...,
    discriminate: bool = ...,
    report: Literal[False] = ...,
) -> Signature: ...


@overload
def teach(
    image: np.ndarray,
    *,
    roi: tuple[int, int, int, int] | None = ...,
    mask: np.ndarray | None = ...,
    point: tuple[int, int] | None = ...,
    channels: Channels = ...,
    range: float = ...,
    label: str = ...,
    discriminate: bool = ...,
    report: Literal[True],
) -> TeachResult: ...


def teach(
    image: np.ndarray,
    *,
    roi: tuple[int, int, int, int] | None = None,
    mask: np.ndarray | None = None,
    point: tuple[int, int] | None = None,
    channels: Channels = "rgb",
    range: float = 1.0,
    label: str = "",
    discriminate: bool = True,
    report: bool = False,
) -> Signature | TeachResult:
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
    discriminate:
        Use the pixels that are not the object (see :class:`TeachResult`)
        as negatives: when the box learnt from the region selects more than
        :data:`REST_OK` of them, search for the box that keeps most of the
        region and rejects most of them (module docstring). True by default.
    report:
        Return a :class:`TeachResult` (the signature, the share of the region
        and of the rest of the image it selects, the largest block against
        the region, advice) instead of the signature alone.

    Exactly one of ``roi``, ``mask`` and ``point`` must be given.

    Returns
    -------
    Signature
        Hue and saturation from the sample (hue wraps through 0 for red),
        value ``(30, 255)``: brightness is ignored except near black. A
        narrowed box (``discriminate``) may also bound value from below.
    TeachResult
        With ``report=True``.

    Warns
    -----
    TeachWarning
        Without ``report``, when the roi reaches outside the image (the part
        inside is used); with ``report`` this is in ``notes`` instead.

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
    range = check_real(range, "range", positive=True, maximum=MAX_RANGE)
    if not isinstance(label, str):
        raise ParameterTypeError(f"label must be a string, got {describe(label)}")
    discriminate = check_bool(discriminate, "discriminate")
    report = check_bool(report, "report")
    region = sample_region(image, roi=roi, mask=mask, point=point, channels=channels)
    frame = check_frame(image, "image")
    rgb = frame[region] if channels == "rgb" else frame[region][:, ::-1]
    how = "roi" if roi is not None else "mask" if mask is not None else "point"
    hue, saturation, dom_h, dom_s = _taught_box(np.ascontiguousarray(rgb), how)
    value = (HUELESS_VALUE, 255)
    notes: list[str] = []
    if roi is not None:
        x, y, w, h = _int_tuple(roi, 4, "roi", "(x, y, width, height)")
        used = int(np.count_nonzero(region))
        if used < w * h:
            rows, cols = region.shape
            notes.append(
                f"roi (x, y, width, height) = {(x, y, w, h)} reaches outside the {cols}x{rows} image: "
                f"taught from the {used} px inside it, not {w * h}"
            )
    narrowed = False
    if discriminate or report:  # the negatives: what the search rejects and the report counts
        hsv = hsv_full(frame, channels=channels)
        negatives, negatives_are = _negatives(frame, hsv, region, how, dom_h, dom_s, channels)
        if negatives_are != "none" and discriminate:
            found = _narrowed_box(hsv, region, negatives, (hue, saturation, value), dom_h)
            if found is not None:
                (hue, saturation, value), narrowed = found, True
    sig = Signature(hue=hue, saturation=saturation, value=value, label=label, range=float(range))
    if not report:
        for note in notes:
            warnings.warn(note, TeachWarning, stacklevel=2)
        return sig
    return _report(frame, sig, region, negatives, negatives_are, narrowed, tuple(notes), dom_h)


def _negatives(
    frame: np.ndarray, hsv: np.ndarray, region: np.ndarray, how: str, dom_h: float, dom_s: float, channels: str
) -> tuple[np.ndarray, Negatives]:
    """The pixels the signature should not select, and which they are (see :class:`TeachResult`).

    A mask or a grown point region is the object: the rest of the image is
    not. A box drawn *inside* an object (most of its pixels of the dominant
    colour) says nothing about the object's pixels outside it, so those are
    left out of the negatives: the object is the region grown over similar
    cells. A box drawn *around* an object holds background too, and its
    outside is background.
    """
    if how != "roi" or _purity(hsv[region], dom_h, dom_s) < PURE_REGION:
        negatives = ~region
        kind: Negatives = "rest"
    else:
        negatives = ~(region | _grow_from(frame, region, dom_h, dom_s, channels))
        kind = "outside object"
    if int(np.count_nonzero(negatives)) < MIN_SAMPLE_PIXELS:
        return negatives, "none"
    return negatives, kind


def _purity(region_hsv: np.ndarray, dom_h: float, dom_s: float) -> float:
    """Share of the region's pixels of the dominant colour: hue within PURE_HUE levels, a like saturation."""
    h, s, v = (region_hsv[:, k].astype(np.int64) for k in range(3))
    near = np.abs((h - round(dom_h) + 128) % 256 - 128) <= PURE_HUE
    near &= (s >= GROW_SATURATION * dom_s) & (v >= HUELESS_VALUE)
    return float(np.count_nonzero(near)) / max(1, len(h))


def _narrowed_box(
    hsv: np.ndarray,
    region: np.ndarray,
    negatives: np.ndarray,
    taught: tuple[tuple[int, int], tuple[int, int], tuple[int, int]],
    dom_h: float,
) -> tuple[tuple[int, int], tuple[int, int], tuple[int, int]] | None:
    """A box that rejects more of the negatives than the taught one, when the taught one keeps too many."""
    region_hsv, negatives_hsv = hsv[region], hsv[negatives]
    kept, rest = _discriminate.box_shares(region_hsv, negatives_hsv, *taught)
    if rest <= REST_OK:
        return None
    found = _discriminate.best_box(region_hsv, negatives_hsv, round(dom_h), HUELESS_SATURATION, HUELESS_VALUE)
    if found.negatives_share >= rest or found.score <= _discriminate.score(kept, rest, *taught):
        return None
    return found.hue, found.saturation, found.value


def _report(
    frame: np.ndarray,
    sig: Signature,
    region: np.ndarray,
    negatives: np.ndarray,
    negatives_are: Negatives,
    narrowed: bool,
    notes: tuple[str, ...],
    dominant_hue: float,
) -> TeachResult:
    from pyxy.color import classify
    from pyxy.pipeline import Pipeline

    selected = classify(frame, SignatureSet({1: sig})) == 1
    n_region = int(np.count_nonzero(region))
    n_neg = int(np.count_nonzero(negatives))
    region_share = float(np.count_nonzero(selected & region)) / n_region
    rest_share = float(np.count_nonzero(selected & negatives)) / n_neg if n_neg else 0.0
    rows, cols = np.nonzero(region)
    region_box = (int(rows.max()) - int(rows.min()) + 1) * (int(cols.max()) - int(cols.min()) + 1)
    blocks = Pipeline({1: sig}, max_blocks=1).process(frame)
    largest = None if not len(blocks) else blocks[0].width * blocks[0].height / region_box
    result = TeachResult(
        signature=sig,
        region=region,
        selected=selected,
        region_share=region_share,
        rest_share=rest_share,
        largest_block_ratio=largest,
        negatives=negatives_are,
        narrowed=narrowed,
        dominant_hue=dominant_hue,
        notes=notes,
    )
    if rest_share > REST_WARN:
        result = replace(result, notes=(*notes, result.advice()))
    return result


def _hsv_rows(rgb: np.ndarray) -> np.ndarray:
    return hsv_full(np.ascontiguousarray(rgb.reshape(-1, 1, 3))).reshape(-1, 3)


def _taught_box(rgb: np.ndarray, how: str) -> tuple[tuple[int, int], tuple[int, int], float, float]:
    """``(hue, saturation)`` boxes from the sample's N x 3 RGB levels (module docstring), and the
    dominant colour's hue (0..256, fractional) and saturation."""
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
    return hue, saturation, dom_h % 256.0, dom_s
