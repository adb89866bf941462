"""Tests of :mod:`pyxy.teach`: the quality bar, the teach rules and every TeachError.

The quality bar (issue 3, section 2): a signature taught on the ``base``
image of the synthetic palette scene (``tests/scenes.py``) must find the same
object under darker, brighter and warm light: the largest block's IoU with
the object's true box is at least 0.85, and the other blocks together cover
at most 5 % of the object's area. Real photographs (the astronaut, the
retina) check separation from similar hues and growth to a real edge.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import pyxy
from conftest import DATA, load_rgb
from pyxy import sample
from pyxy.errors import TeachError
from pyxy.teach import CELL, HUELESS_VALUE, sample_region, teach
from scenes import COLOURS, LIGHTINGS, Scene, build_scene, iou

IOU_BAR = 0.85
OTHER_AREA_BAR = 0.05
METHODS = ("roi", "point")


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene(0)


@pytest.fixture(scope="module")
def images(scene: Scene) -> dict[str, np.ndarray]:
    return {lighting: scene.render(lighting) for lighting in LIGHTINGS}


@pytest.fixture(scope="module")
def taught(scene: Scene, images: dict[str, np.ndarray]) -> dict[tuple[str, str], pyxy.Signature]:
    base = images["base"]
    sigs = {}
    for name in COLOURS:
        obj = scene.object(name)
        sigs[name, "roi"] = teach(base, roi=obj.inner_roi, label=name)
        sigs[name, "point"] = teach(base, point=obj.centre, label=name)
    return sigs


def box_of(block: pyxy.Block) -> tuple[int, int, int, int]:
    return (block.left, block.top, block.right, block.bottom)


def hsv_to_rgb(h: int, s: int, v: int) -> tuple[int, int, int]:
    r, g, b = cv2.cvtColor(np.array([[[h, s, v]]], np.uint8), cv2.COLOR_HSV2RGB_FULL)[0, 0]
    return int(r), int(g), int(b)


def in_hue(sig: pyxy.Signature, h: int) -> bool:
    lo, hi = sig.effective_box()[0]
    return lo <= h <= hi if lo <= hi else (h >= lo or h <= hi)


# --------------------------------------------------------------------------- the quality bar


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("lighting", list(LIGHTINGS))
@pytest.mark.parametrize("colour", list(COLOURS))
def test_quality_bar(
    scene: Scene,
    images: dict[str, np.ndarray],
    taught: dict[tuple[str, str], pyxy.Signature],
    colour: str,
    lighting: str,
    method: str,
) -> None:
    obj = scene.object(colour)
    blocks = pyxy.Pipeline({1: taught[colour, method]}, max_blocks=None, rules="exact").process(images[lighting])
    assert len(blocks) >= 1
    assert iou(box_of(blocks[0]), obj.box) >= IOU_BAR
    object_area = int(np.count_nonzero(obj.alpha >= 0.5))
    others = sum(b.area or 0 for b in blocks[1:])
    assert others <= OTHER_AREA_BAR * object_area


def test_taught_signatures_do_not_find_each_others_objects(
    scene: Scene, images: dict[str, np.ndarray], taught: dict[tuple[str, str], pyxy.Signature]
) -> None:
    # All seven together, as a user would track them: each object's largest
    # block is of its own signature, and there are no other sizeable blocks.
    sigs = pyxy.SignatureSet({slot: taught[name, "roi"] for slot, name in enumerate(COLOURS, 1)})
    for lighting, image in images.items():
        blocks = pyxy.Pipeline(sigs, max_blocks=None, rules="exact").process(image)
        big = [b for b in blocks if (b.area or 0) >= 500]
        assert sorted(sigs.label(b.signature) for b in big) == sorted(COLOURS), lighting
        for b in big:
            assert iou(box_of(b), scene.object(sigs.label(b.signature)).box) >= IOU_BAR, lighting


def test_white_object_cannot_be_taught(scene: Scene, images: dict[str, np.ndarray]) -> None:
    white = scene.object("white")
    with pytest.raises(TeachError, match=r"grey|white"):
        teach(images["base"], roi=white.inner_roi)
    with pytest.raises(TeachError, match=r"grey|white"):
        teach(images["base"], point=white.centre)


def test_red_in_the_scene_wraps(taught: dict[tuple[str, str], pyxy.Signature]) -> None:
    assert taught["red", "roi"].wraps
    assert taught["red", "point"].wraps
    assert not any(taught[name, "roi"].wraps for name in COLOURS if name != "red")


# --------------------------------------------------------------------------- teach rules


def shaded_patch(rgb: tuple[int, int, int], shape: tuple[int, int] = (40, 60), seed: int = 1) -> np.ndarray:
    """A patch of one colour, shaded left to right (0.6..1.0) with sensor noise."""
    rng = np.random.default_rng(seed)
    shade = np.linspace(0.6, 1.0, shape[1])[None, :, None]
    levels = np.asarray(rgb, np.float64) * shade + rng.normal(0, 2, (*shape, 3))
    return np.clip(np.rint(levels), 0, 255).astype(np.uint8)


def test_red_straddling_hue_zero_teaches_a_wrapping_signature() -> None:
    # Half the pixels just below hue 0, half just above.
    image = np.full((40, 40, 3), 128, np.uint8)
    image[:, :20] = hsv_to_rgb(250, 200, 200)
    image[:, 20:] = hsv_to_rgb(6, 200, 200)
    sig = teach(image, roi=(0, 0, 40, 40))
    assert sig.wraps
    lo, hi = sig.hue
    assert 220 <= lo <= 250
    assert 6 <= hi <= 30
    assert sig.accepts(250, 200, 200)
    assert sig.accepts(6, 200, 200)
    assert not sig.accepts(128, 200, 200)  # the far side of the circle stays out


@given(centre=st.integers(0, 255), half_width=st.integers(0, 10))
def test_hue_box_is_centred_on_the_sample_anywhere_on_the_circle(centre: int, half_width: int) -> None:
    hues = [(centre + d) % 256 for d in range(-half_width, half_width + 1)]
    image = np.array([[hsv_to_rgb(h, 220, 220) for h in hues]] * 16, np.uint8)
    sig = teach(image, mask=np.ones(image.shape[:2], bool))
    levels = pyxy.hsv_full(image)[..., 0]
    lo, hi = sig.hue
    box_centre = (lo + ((hi - lo) % 256) / 2) % 256
    assert abs((box_centre - centre + 128) % 256 - 128) <= 3
    assert sig.wraps == (lo > hi)
    for h in np.unique(levels):
        assert in_hue(sig, int(h))
    assert (hi - lo) % 256 < 100  # a narrow sample teaches a narrow box


def test_percentiles_ignore_stray_pixels_at_the_edge() -> None:
    clean = shaded_patch((40, 160, 70))
    green_hue = int(np.median(pyxy.hsv_full(clean)[..., 0]))
    stray = clean.copy()
    # A row and a column along the edge (4 % of the pixels) of a nearby hue, which
    # min/max would stretch the box to.
    stray_rgb = hsv_to_rgb(green_hue + 14, 190, 160)
    stray[0, :] = stray_rgb
    stray[:, 0] = stray_rgb
    roi = (0, 0, clean.shape[1], clean.shape[0])
    with_strays, without = teach(stray, roi=roi), teach(clean, roi=roi)
    stray_h, stray_s, stray_v = (int(c) for c in pyxy.hsv_full(stray)[0, 0])
    assert not with_strays.accepts(stray_h, stray_s, stray_v)
    for got, want in zip(with_strays.hue + with_strays.saturation, without.hue + without.saturation, strict=True):
        assert abs(got - want) <= 1


def test_a_pale_background_in_the_box_is_left_out() -> None:
    # An orange disc on a beige desk: the box's corners (21 %) are the desk, same hue, far less saturated.
    image = np.full((80, 80, 3), (176, 160, 140), np.uint8)
    cv2.circle(image, (40, 40), 40, (235, 118, 22), cv2.FILLED)
    sig = teach(image, roi=(0, 0, 80, 80))
    desk_h, desk_s, _ = (int(c) for c in pyxy.hsv_full(image)[0, 0])
    assert not sig.accepts(desk_h, desk_s, 176)
    assert sig.saturation[0] > 150


def test_value_is_open_except_near_black() -> None:
    sig = teach(shaded_patch((36, 72, 200)), roi=(0, 0, 60, 40))
    assert sig.value == (HUELESS_VALUE, 255)


def test_bgr_channels_teach_the_same_signature() -> None:
    rgb = shaded_patch((226, 204, 34))
    bgr = np.ascontiguousarray(rgb[..., ::-1])
    assert teach(bgr, roi=(5, 5, 40, 30), channels="bgr") == teach(rgb, roi=(5, 5, 40, 30))


def test_label_and_strided_input() -> None:
    big = np.zeros((80, 120, 3), np.uint8)
    big[::2, ::2] = shaded_patch((200, 28, 36))
    view = big[::2, ::2]
    assert not view.flags.c_contiguous
    sig = teach(view, roi=(0, 0, 60, 40), label="ball")
    assert sig.label == "ball"
    assert sig == teach(np.ascontiguousarray(view), roi=(0, 0, 60, 40), label="ball")


# --------------------------------------------------------------------------- range


@pytest.mark.parametrize("scale", [0.5, 1.5, 2.0])
def test_range_scales_the_taught_box_about_its_centre(scale: float) -> None:
    image = shaded_patch((235, 118, 22))
    plain = teach(image, roi=(0, 0, 60, 40))
    scaled = teach(image, roi=(0, 0, 60, 40), range=scale)
    assert scaled.range == scale
    assert (scaled.hue, scaled.saturation, scaled.value) == (plain.hue, plain.saturation, plain.value)
    (h_lo, h_hi), (s_lo, s_hi), _ = scaled.effective_box()
    span = (plain.hue[1] - plain.hue[0]) % 256
    assert (h_hi - h_lo) % 256 == pytest.approx(span * scale, abs=1.5)
    centre = plain.hue[0] + span / 2
    assert h_lo + ((h_hi - h_lo) % 256) / 2 == pytest.approx(centre, abs=1)
    s_mid = sum(plain.saturation) / 2
    assert (s_lo + s_hi) / 2 == pytest.approx(s_mid, abs=1) or s_hi == 255


def test_range_selects_more_or_fewer_pixels(scene: Scene, images: dict[str, np.ndarray]) -> None:
    image = images["base"]
    roi = scene.object("green").inner_roi
    counts = [int(np.count_nonzero(pyxy.classify(image, {1: teach(image, roi=roi, range=r)}))) for r in (0.3, 1.0, 3.0)]
    assert counts[0] < counts[1] < counts[2]


# --------------------------------------------------------------------------- roi, mask, point


def test_roi_teach_on_an_inner_box(scene: Scene, images: dict[str, np.ndarray]) -> None:
    obj = scene.object("blue")
    region = sample_region(images["base"], roi=obj.inner_roi)
    x, y, w, h = obj.inner_roi
    assert np.count_nonzero(region) == w * h
    assert region[y:, x:][:h, :w].all()


def test_roi_partly_outside_the_image_is_clipped() -> None:
    image = shaded_patch((44, 166, 72))
    region = sample_region(image, roi=(-10, -10, 30, 20))
    assert np.count_nonzero(region) == 20 * 10
    with pytest.warns(pyxy.TeachWarning, match=r"reaches outside the 60x40 image: taught from the 200 px inside it"):
        clipped = teach(image, roi=(-10, -10, 30, 20))
    assert clipped == teach(image, roi=(0, 0, 20, 10))
    result = teach(image, roi=(-10, -10, 30, 20), report=True)  # the warning becomes a note
    assert result.signature == clipped
    assert any("reaches outside" in note for note in result.notes)


def test_mask_teach_finds_the_object(scene: Scene, images: dict[str, np.ndarray]) -> None:
    obj = scene.object("cyan")
    sig = teach(images["base"], mask=obj.alpha >= 0.99)
    for image in images.values():
        blocks = pyxy.Pipeline({1: sig}, rules="exact").process(image)
        assert iou(box_of(blocks[0]), obj.box) >= IOU_BAR


@pytest.mark.parametrize("lighting", list(LIGHTINGS))
@pytest.mark.parametrize("colour", list(COLOURS))
def test_point_teach_grows_to_the_object_edge(
    scene: Scene, images: dict[str, np.ndarray], colour: str, lighting: str
) -> None:
    obj = scene.object(colour)
    region = sample_region(images[lighting], point=obj.centre)
    inside = obj.alpha >= 0.5
    # Covers the object, up to the cells at its soft edge ...
    assert np.count_nonzero(region & inside) >= 0.85 * np.count_nonzero(inside)
    # ... and stops there: nothing beyond one cell outside it.
    near = cv2.dilate(inside.astype(np.uint8), np.ones((2 * CELL + 1, 2 * CELL + 1), np.uint8)) > 0
    assert not (region & ~near).any()
    ys, xs = np.nonzero(region)
    assert iou((int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())), obj.box) >= 0.9


def test_point_teach_stops_between_red_and_orange() -> None:
    # Pixy's two closest recommended colours, touching.
    image = np.zeros((60, 100, 3), np.uint8)
    image[:, :50] = shaded_patch((200, 28, 36), (60, 50), seed=2)
    image[:, 50:] = shaded_patch((235, 118, 22), (60, 50), seed=3)
    region = sample_region(image, point=(20, 30))
    assert region[:, :48].all()
    assert not region[:, 52:].any()
    red = teach(image, point=(20, 30))
    orange = teach(image, point=(80, 30))
    assert red.wraps
    assert not orange.wraps
    classes = pyxy.classify(image, pyxy.SignatureSet({1: red, 2: orange}))
    assert np.count_nonzero(classes[:, :48] == 1) >= 0.95 * 60 * 48
    assert np.count_nonzero(classes[:, 52:] == 2) >= 0.95 * 60 * 48


def test_point_teach_needs_similar_saturation_too() -> None:
    # The same hue, much paler: the growth stops (a beige desk around an orange ball).
    image = np.full((40, 80, 3), (200, 170, 140), np.uint8)
    image[:, :40] = (235, 118, 22)
    region = sample_region(image, point=(10, 20))
    assert region[:, :38].all()
    assert not region[:, 42:].any()


def test_point_teach_at_the_image_corner() -> None:
    image = shaded_patch((128, 56, 192))
    region = sample_region(image, point=(0, 0))
    assert region.all()
    assert not teach(image, point=(0, 0)).wraps


# --------------------------------------------------------------------------- TeachError


def flat(rgb: tuple[int, int, int], shape: tuple[int, int] = (30, 30)) -> np.ndarray:
    return np.full((*shape, 3), rgb, np.uint8)


@pytest.mark.parametrize(
    ("rgb", "kind"),
    [((128, 128, 128), "grey"), ((90, 100, 95), "grey"), ((10, 3, 3), "black"), ((0, 0, 0), "black"),
     ((250, 250, 248), "white"), ((255, 255, 255), "white")],
)  # fmt: skip
@pytest.mark.parametrize("how", ["roi", "mask", "point"])
def test_hueless_samples_raise(rgb: tuple[int, int, int], kind: str, how: str) -> None:
    image = flat(rgb)
    region = {"roi": {"roi": (5, 5, 20, 20)}, "mask": {"mask": np.ones((30, 30), bool)}, "point": {"point": (15, 15)}}
    with pytest.raises(TeachError, match=kind) as info:
        teach(image, **region[how])
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, pyxy.PyxyError)
    assert "Pixy cannot teach grey, black or white" in str(info.value)


def test_noisy_black_is_black_even_though_its_hue_looks_saturated() -> None:
    rng = np.random.default_rng(0)
    image = rng.integers(0, 20, (30, 30, 3)).astype(np.uint8)
    assert np.median(pyxy.hsv_full(image)[..., 1]) > 100  # "saturated", but meaningless
    with pytest.raises(TeachError, match="black"):
        teach(image, roi=(0, 0, 30, 30))


@pytest.mark.parametrize(
    "region",
    [{"roi": (0, 0, 3, 3)}, {"roi": (10, 10, 1, 15)}, {"roi": (-5, -5, 7, 7)}],
)
def test_region_too_small(region: dict[str, object]) -> None:
    with pytest.raises(TeachError, match="too small"):
        teach(shaded_patch((200, 28, 36)), **region)  # type: ignore[arg-type]


def test_mask_too_small() -> None:
    mask = np.zeros((40, 60), bool)
    mask[10, 10:15] = True
    with pytest.raises(TeachError, match="too small"):
        teach(shaded_patch((200, 28, 36)), mask=mask)


def test_image_too_small_for_a_point_teach() -> None:
    with pytest.raises(TeachError, match="too small"):
        teach(shaded_patch((200, 28, 36), (3, 3)), point=(1, 1))


@pytest.mark.parametrize(
    "region",
    [{"roi": (60, 0, 10, 10)}, {"roi": (0, 40, 10, 10)}, {"roi": (-20, -20, 10, 10)}, {"roi": (100, 100, 5, 5)},
     {"point": (60, 0)}, {"point": (0, 40)}, {"point": (-1, 5)}],
)  # fmt: skip
def test_region_outside_the_image(region: dict[str, object]) -> None:
    with pytest.raises(TeachError, match=r"outside the 60x40 image"):
        teach(shaded_patch((200, 28, 36)), **region)  # type: ignore[arg-type]


def test_empty_image_has_no_region() -> None:
    with pytest.raises(TeachError, match="outside"):
        teach(np.zeros((0, 10, 3), np.uint8), roi=(0, 0, 5, 5))


def test_empty_mask() -> None:
    with pytest.raises(TeachError, match="mask is empty"):
        teach(shaded_patch((200, 28, 36)), mask=np.zeros((40, 60), bool))


def test_two_colours_in_equal_parts_have_no_dominant_colour() -> None:
    image = np.zeros((40, 40, 3), np.uint8)
    image[:, :20] = (40, 160, 60)
    image[:, 20:] = (200, 30, 200)
    with pytest.raises(TeachError, match="no dominant colour"):
        teach(image, roi=(0, 0, 40, 40))


# --------------------------------------------------------------------------- bad arguments


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({}, "none of them"),
        ({"roi": (0, 0, 5, 5), "point": (1, 1)}, "roi and point"),
        ({"roi": (0, 0, 5, 5), "mask": np.ones((40, 60), bool), "point": (1, 1)}, "roi and mask and point"),
        ({"roi": (0, 0, 5)}, "roi must be"),
        ({"roi": (0, 0, 0, 5)}, "width and height must be > 0"),
        ({"roi": (0, 0, 5, -1)}, "width and height must be > 0"),
        ({"point": (1, 2, 3)}, "point must be"),
        ({"mask": np.ones((40, 61), bool)}, "mask must have the image's shape"),
        ({"roi": (0, 0, 10, 10), "range": 0}, "range must be"),
        ({"roi": (0, 0, 10, 10), "range": float("nan")}, "range must be"),
        ({"roi": (0, 0, 10, 10), "range": -1.0}, "range must be"),
        ({"roi": (0, 0, 10, 10), "channels": "hsv"}, "channels"),
    ],
)
def test_bad_arguments_raise_parameter_error(kwargs: dict[str, object], needle: str) -> None:
    with pytest.raises(pyxy.ParameterError, match=needle):
        teach(shaded_patch((200, 28, 36)), **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"roi": "0,0,5,5"}, "roi must be"),
        ({"roi": (0, 0, 5.0, 5)}, "roi width must be an integer"),
        ({"roi": (0, 0, True, 5)}, "roi width must be an integer"),
        ({"point": 3}, "point must be"),
        ({"mask": [[True]]}, "mask must be a numpy array"),
        ({"mask": np.ones((40, 60), np.uint8)}, "dtype bool"),
        ({"roi": (0, 0, 10, 10), "range": "2"}, "range must be a number"),
        ({"roi": (0, 0, 10, 10), "range": True}, "range must be a number"),
        ({"roi": (0, 0, 10, 10), "label": 3}, "label must be a string"),
    ],
)
def test_wrong_types_raise_parameter_type_error(kwargs: dict[str, object], needle: str) -> None:
    with pytest.raises(pyxy.ParameterTypeError, match=needle) as info:
        teach(shaded_patch((200, 28, 36)), **kwargs)  # type: ignore[arg-type]
    assert isinstance(info.value, TypeError)


def test_numpy_integers_are_accepted() -> None:
    image = shaded_patch((200, 28, 36))
    roi = tuple(np.array([2, 2, 20, 20]))
    assert teach(image, roi=roi) == teach(image, roi=(2, 2, 20, 20))  # type: ignore[arg-type]
    assert teach(image, point=(np.int32(10), np.int64(10))) == teach(image, point=(10, 10))


@pytest.mark.parametrize("image", [None, np.zeros((4, 4), np.uint8), np.zeros((4, 4, 3), np.float32)])
def test_bad_image_raises_frame_error(image: object) -> None:
    with pytest.raises(pyxy.FrameError, match="image"):
        teach(image, roi=(0, 0, 2, 2))  # type: ignore[arg-type]


# --------------------------------------------------------------------------- real photographs

#: Hand-drawn boxes (left, top, right, bottom) on the 512x512 astronaut photograph.
SUIT = (18, 204, 365, 511)
FACE = (200, 90, 249, 149)
HAIR = (165, 25, 284, 69)
TANK = (400, 5, 434, 114)  # the model shuttle's brown external tank
CHEST = (60, 330, 119, 389)


def selected_share(classes: np.ndarray, box: tuple[int, int, int, int]) -> float:
    left, top, right, bottom = box
    return float(np.mean(classes[top : bottom + 1, left : right + 1] == 1))


@pytest.fixture(scope="module")
def astronaut() -> np.ndarray:
    return sample.astronaut()


@pytest.mark.parametrize("region", [{"roi": (60, 330, 60, 60)}, {"point": (100, 350)}, {"point": (320, 330)}])
def test_astronaut_suit_apart_from_skin_hair_and_brown_tank(astronaut: np.ndarray, region: dict[str, object]) -> None:
    # The closest real case to "a red object on brown wood" in the licensed photographs:
    # the orange suit (hue ~10 of 256) beside skin and hair (hue ~17-28, paler) and a
    # brown external tank (hue ~27) of similar hue.
    sig = teach(astronaut, **region)  # type: ignore[arg-type]
    blocks = pyxy.Pipeline({1: sig}, max_blocks=None, rules="exact").process(astronaut)
    assert iou(box_of(blocks[0]), SUIT) >= IOU_BAR
    classes = pyxy.classify(astronaut, {1: sig})
    assert selected_share(classes, CHEST) >= 0.95
    assert selected_share(classes, FACE) <= 0.06
    assert selected_share(classes, HAIR) <= 0.01
    assert selected_share(classes, TANK) <= 0.02


def test_astronaut_flag_red_wraps_and_leaves_the_suit(astronaut: np.ndarray) -> None:
    sig = teach(astronaut, point=(30, 140))
    assert sig.wraps
    classes = pyxy.classify(astronaut, {1: sig})
    assert selected_share(classes, CHEST) <= 0.02
    # The three largest blocks are the stripes at the left edge.
    stripes = pyxy.Pipeline({1: sig}, rules="exact").process(astronaut)[:3]
    assert all(b.left <= 15 and b.right < 100 and (b.area or 0) >= 2000 for b in stripes)


def test_retina_point_teach_grows_to_the_black_border() -> None:
    image = load_rgb(DATA / "retina.jpg", width=400)
    lit = pyxy.hsv_full(image)[..., 2] >= 40
    ys, xs = np.nonzero(lit)
    disc = (int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max()))
    region = sample_region(image, point=(250, 250))
    rys, rxs = np.nonzero(region)
    assert iou((int(rxs.min()), int(rys.min()), int(rxs.max()), int(rys.max())), disc) >= 0.95
    assert not (region & ~lit).sum() > 0.02 * region.sum()
    sig = teach(image, point=(250, 250))
    blocks = pyxy.Pipeline({1: sig}, rules="exact").process(image)
    assert iou(box_of(blocks[0]), disc) >= 0.95
    with pytest.raises(TeachError, match="black"):
        teach(image, roi=(0, 0, 30, 30))
