"""The simulated camera: what the robot sees of the track from where it stands, under each lighting scenario.

Data flow, once per camera (:class:`Camera`)::

    Robot (mounting, field of view) + resolution
        --pinhole rays through each pixel centre, cut with the floor-->
        per pixel: floor point in the body frame, the floor vectors one pixel across and one down
                   (the pixel's footprint), the lens's relative illumination

and once per frame (:meth:`Camera.capture`, one numba pass)::

    body pose (x, y, heading) --> floor point of each pixel in the world
      --> tape coverage of the pixel (signed distance to each piece over the footprint's extent
          across the edge: anti-aliased edges)
      --> albedo (tape and floor mixed by coverage)
      --> ambient light + an overhead lamp (cosine, inverse square) + the lamp's glint on glossy tape (Blinn-Phong)
      --> lens fall-off (vignetting) --> sensor noise (read + shot, seeded) --> uint8 RGB frame

Lighting scenarios (:data:`LIGHTINGS`), modelled on the paper's Table 1
("three scenarios of gradually increased brightness"; 1 is the darkest).
The camera's exposure is fixed, as the paper's scenes differ in brightness,
so brighter light means brighter pixels and, through shot noise, more noise
in digital numbers but a better signal-to-noise ratio:

1. dim, warm room light only;
2. brighter room light and an overhead lamp 1.2 m up, 1 m beyond the finish;
3. daylight (cooler, brightest) and the same lamp.

Vinyl tape is glossy: where the lamp's mirror image falls on it, it shows a
glint, brighter the brighter the lamp and the room. Those glints, and the
dark corners of a wide lens without shading correction, are what a fixed
threshold misjudges; they are modelled because real tapes and lenses have
them, not to reproduce any number of the paper.

The numbers are in digital numbers (DN, 0..255) of a perfect white surface
at the image centre. Noise is Gaussian-like (a sum of four uniforms from a
counter-based hash of seed, frame and pixel), so a frame depends only on
the pose, the scenario, the seed and the frame's index.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from pyxy._validate import check_int
from pyxy.errors import ParameterError
from pyxy.line.robot import PAPER_ROBOT, Robot
from pyxy.line.tracks import Track

__all__ = [
    "BLACK_TAPE",
    "FLOOR",
    "LIGHTINGS",
    "RED_TAPE",
    "Camera",
    "Lighting",
    "Material",
    "Tape",
    "lighting",
]

Tape = Literal["black", "red"]


@dataclass(frozen=True, slots=True)
class Material:
    """A surface: diffuse albedo per channel (R, G, B) and the strength of its glossy reflection."""

    albedo: tuple[float, float, float]
    gloss: float


#: White paper: matte.
FLOOR = Material((0.80, 0.80, 0.78), 0.0)
#: Black vinyl electrical tape: dark and glossy.
BLACK_TAPE = Material((0.045, 0.045, 0.05), 0.05)
#: Red vinyl tape: saturated red and glossy.
RED_TAPE = Material((0.55, 0.06, 0.07), 0.05)
#: Blinn-Phong exponent of the tapes' glint.
SHININESS = 400.0
#: Share of the lens's cos^4 fall-off left uncorrected: corners of Pixy's
#: 75 x 47 degree view get about 70 % of the centre's light.
VIGNETTING = 0.45


@dataclass(frozen=True, slots=True)
class Lighting:
    """One lighting scenario (DN of a perfect white surface at the image centre).

    Attributes
    ----------
    scenario:
        1 (darkest) .. 3 (brightest), as in the paper's Table 1.
    description:
        What the scene is.
    ambient:
        Even room or daylight, per channel R, G, B.
    lamp:
        An overhead lamp's light directly below it, per channel (0: off).
    lamp_height:
        Its height above the floor, metres.
    lamp_beyond_finish, lamp_aside:
        Where it hangs: this far past the finish line along the course's
        final heading, and this far to the left of it, metres.
    read_noise:
        Standard deviation of the sensor's read noise, DN.
    shot_noise:
        Variance of the shot noise per DN of signal.
    """

    scenario: int
    description: str
    ambient: tuple[float, float, float]
    lamp: tuple[float, float, float]
    lamp_height: float
    lamp_beyond_finish: float
    lamp_aside: float
    read_noise: float
    shot_noise: float


#: The three scenarios, 1 darkest to 3 brightest.
_LAMP = (110.0, 104.0, 92.0)
LIGHTINGS: dict[int, Lighting] = {
    1: Lighting(1, "dim warm room light", (150.0, 140.0, 122.0), (0.0, 0.0, 0.0), 1.2, 1.0, 0.2, 3.0, 0.30),
    2: Lighting(2, "room light and an overhead lamp", (175.0, 172.0, 165.0), _LAMP, 1.2, 1.0, 0.2, 2.5, 0.25),
    3: Lighting(3, "daylight and the overhead lamp", (225.0, 230.0, 242.0), _LAMP, 1.2, 1.0, 0.2, 2.5, 0.25),
}


def lighting(scenario: int) -> Lighting:
    """The :class:`Lighting` of scenario 1, 2 or 3."""
    return LIGHTINGS[check_int(scenario, "lighting (1 darkest, 3 brightest)", minimum=1, maximum=3)]


# --------------------------------------------------------------------------- kernels


@njit(cache=True, nogil=True, inline="always")
def _mix64(z: np.uint64) -> np.uint64:  # pragma: no cover - compiled
    """splitmix64's finaliser (a bijection of uint64 with good avalanche)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, nogil=True, inline="always")
def _gauss(key: np.uint64) -> float:  # pragma: no cover - compiled
    """A zero-mean, unit-variance noise sample for ``key``: four 16-bit uniforms summed (Irwin-Hall)."""
    h = _mix64(key)
    m = np.uint64(0xFFFF)
    total = float(h & m) + float((h >> np.uint64(16)) & m) + float((h >> np.uint64(32)) & m) + float(h >> np.uint64(48))
    # Each (k + 0.5) / 65536 is uniform on (0, 1): mean 2, variance 4/12 for the sum.
    return ((total + 2.0) / 65536.0 - 2.0) * 1.7320508075688772


@njit(cache=True, nogil=True)
def _render(  # pragma: no cover - compiled
    gx: np.ndarray, gy: np.ndarray, axes: np.ndarray, vig: np.ndarray, cam_x: float, cam_h: float,
    pose: np.ndarray, pieces: np.ndarray, tape_albedo: np.ndarray, tape_gloss: float,
    floor_albedo: np.ndarray, floor_gloss: float, shininess: float, ambient: np.ndarray, lamp: np.ndarray,
    lamp_pos: np.ndarray, read_noise: float, shot_noise: float, seed: int, frame_index: int,
    out: np.ndarray, coverage: np.ndarray,
) -> None:  # fmt: skip
    """Render one frame into ``out`` (H x W x 3 uint8) and the tape coverage into ``coverage`` (H x W float32).

    ``gx, gy, vig``: H x W float64 floor point (body frame) and relative
    illumination (NaN gx: the pixel sees no floor); ``axes``: H x W x 4 float64
    floor vectors (body frame) of one pixel across and one pixel down; ``pose``:
    float64[3] x, y, heading; ``pieces``: prepared tape pieces float64[K, 8];
    ``ambient, lamp``: float64[3]; ``lamp_pos``: float64[3] world x, y, z.
    """
    rows, cols = gx.shape
    c = math.cos(pose[2])
    s = math.sin(pose[2])
    cwx = pose[0] + c * cam_x
    cwy = pose[1] + s * cam_x
    lamp_on = lamp[0] + lamp[1] + lamp[2] > 0.0
    norm = (shininess + 8.0) / 8.0
    base = _mix64(np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(frame_index))
    for y in range(rows):
        for x in range(cols):
            bx = gx[y, x]
            index = np.uint64((y * cols + x) * 3)
            if bx != bx:  # above the horizon: a grey wall
                for ch in range(3):
                    dn = 0.5 * ambient[ch] * vig[y, x]
                    sigma = math.sqrt(read_noise * read_noise + shot_noise * dn)
                    dn += sigma * _gauss(base ^ (index + np.uint64(ch)))
                    out[y, x, ch] = np.uint8(min(255.0, max(0.0, dn + 0.5)))
                coverage[y, x] = 0.0
                continue
            by = gy[y, x]
            wx = pose[0] + c * bx - s * by
            wy = pose[1] + s * bx + c * by
            # The pixel's footprint on the floor, in the world: one pixel across (e) and one down (f).
            ex = c * axes[y, x, 0] - s * axes[y, x, 1]
            ey = s * axes[y, x, 0] + c * axes[y, x, 1]
            fx = c * axes[y, x, 2] - s * axes[y, x, 3]
            fy = s * axes[y, x, 2] + c * axes[y, x, 3]
            cov = 0.0
            for k in range(pieces.shape[0]):
                if pieces[k, 0] == 0.0:  # strip: origin, unit direction, length
                    dx = wx - pieces[k, 1]
                    dy = wy - pieces[k, 2]
                    u = dx * pieces[k, 3] + dy * pieces[k, 4]
                    v = -dx * pieces[k, 4] + dy * pieces[k, 3]
                    across = abs(v) - pieces[k, 7]
                    along = max(-u, u - pieces[k, 5])
                    if across >= along:  # nearest edge: a side (normal across the strip)
                        sd, nx, ny = across, -pieces[k, 4], pieces[k, 3]
                    else:  # an end
                        sd, nx, ny = along, pieces[k, 3], pieces[k, 4]
                else:  # arc: centre, radius, start angle, span
                    dx = wx - pieces[k, 1]
                    dy = wy - pieces[k, 2]
                    a = math.atan2(dy, dx) - pieces[k, 4]
                    a -= 2.0 * math.pi * math.floor(a / (2.0 * math.pi))
                    rho = math.sqrt(dx * dx + dy * dy)
                    if a <= pieces[k, 5] and rho > 0.0:
                        sd, nx, ny = abs(rho - pieces[k, 3]) - pieces[k, 7], dx / rho, dy / rho
                    else:
                        continue
                # Box filter: the edge's distance over the footprint's extent along its normal.
                cv = 0.5 - sd / (abs(ex * nx + ey * ny) + abs(fx * nx + fy * ny))
                if cv > cov:
                    cov = min(cv, 1.0)
            coverage[y, x] = cov
            gloss = cov * tape_gloss + (1.0 - cov) * floor_gloss
            irradiance = 0.0
            glint = 0.0
            if lamp_on:
                lx = lamp_pos[0] - wx
                ly = lamp_pos[1] - wy
                lz = lamp_pos[2]
                d = math.sqrt(lx * lx + ly * ly + lz * lz)
                irradiance = (lz / d) ** 3
                if gloss > 0.0:
                    vx = cwx - wx
                    vy = cwy - wy
                    vd = math.sqrt(vx * vx + vy * vy + cam_h * cam_h)
                    hx = lx / d + vx / vd
                    hy = ly / d + vy / vd
                    hz = lz / d + cam_h / vd
                    cos_h = hz / math.sqrt(hx * hx + hy * hy + hz * hz)
                    glint = gloss * norm * math.exp(shininess * math.log(cos_h)) * irradiance
            for ch in range(3):
                albedo = cov * tape_albedo[ch] + (1.0 - cov) * floor_albedo[ch]
                dn = vig[y, x] * (albedo * (ambient[ch] + lamp[ch] * irradiance) + glint * lamp[ch])
                sigma = math.sqrt(read_noise * read_noise + shot_noise * dn)
                dn += sigma * _gauss(base ^ (index + np.uint64(ch)))
                out[y, x, ch] = np.uint8(min(255.0, max(0.0, dn + 0.5)))


# --------------------------------------------------------------------------- the camera


def _prepare(pieces: np.ndarray) -> np.ndarray:
    """Strips as (origin, unit direction, length); arcs as (centre, radius, start, span)."""
    out = np.zeros_like(pieces)
    for k, p in enumerate(pieces):
        if p[0] == 0.0:
            dx, dy = p[3] - p[1], p[4] - p[2]
            length = math.hypot(dx, dy)
            out[k] = (0.0, p[1], p[2], dx / length, dy / length, length, 0.0, p[7])
        else:
            out[k] = (1.0, p[1], p[2], p[3], p[4], p[5] - p[4], 0.0, p[7])
    return out


class Camera:
    """The robot's camera: renders frames of a track from a body pose.

    Parameters
    ----------
    robot:
        Geometry and camera mounting (default :data:`~pyxy.line.robot.PAPER_ROBOT`).
    width, height:
        Frame size in pixels (default Pixy's 320 x 200).
    """

    def __init__(self, robot: Robot = PAPER_ROBOT, width: int = 320, height: int = 200) -> None:
        self.robot = robot
        self.width = check_int(width, "width (pixels)", minimum=8, maximum=4096)
        self.height = check_int(height, "height (pixels)", minimum=8, maximum=4096)
        self._prepared: dict[Track, np.ndarray] = {}
        self._setup()

    def _rays(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Body-frame ray directions through image points (u, v) in pixels (corners at integers)."""
        r = self.robot
        fx = (self.width / 2) / math.tan(math.radians(r.fov_deg[0] / 2))
        fy = (self.height / 2) / math.tan(math.radians(r.fov_deg[1] / 2))
        a = (u - self.width / 2) / fx  # to the right
        b = (v - self.height / 2) / fy  # downwards
        t = math.radians(r.camera_tilt_deg)
        # forward axis (cos t, 0, -sin t), right axis (0, -1, 0), image-down axis (-sin t, 0, -cos t)
        return math.cos(t) - b * math.sin(t), -a, -math.sin(t) - b * math.cos(t)

    def _floor(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rx, ry, rz = self._rays(u, v)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(rz < -1e-6, self.robot.camera_height / -rz, np.nan)
        return self.robot.camera_x + lam * rx, lam * ry

    def _setup(self) -> None:
        w, h = self.width, self.height
        uc, vc = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        gx, gy = self._floor(uc, vc)
        # Footprint: the floor vectors of one pixel across and one down, from the pixel's corners.
        uk, vk = np.meshgrid(np.arange(w + 1.0), np.arange(h + 1.0))
        kx, ky = self._floor(uk, vk)
        ex = (kx[:-1, 1:] - kx[:-1, :-1] + kx[1:, 1:] - kx[1:, :-1]) / 2
        ey = (ky[:-1, 1:] - ky[:-1, :-1] + ky[1:, 1:] - ky[1:, :-1]) / 2
        fx_ = (kx[1:, :-1] - kx[:-1, :-1] + kx[1:, 1:] - kx[:-1, 1:]) / 2
        fy_ = (ky[1:, :-1] - ky[:-1, :-1] + ky[1:, 1:] - ky[:-1, 1:]) / 2
        foot = np.sqrt(np.abs(ex * fy_ - ey * fx_))
        axes = np.stack([ex, ey, fx_, fy_], axis=-1)
        rx, ry, rz = self._rays(uc, vc)
        cos_axis = 1.0 / np.sqrt(rx * rx + ry * ry + rz * rz)  # the rays' forward component is 1
        vig = (1.0 - VIGNETTING) + VIGNETTING * cos_axis**4
        blind = ~np.isfinite(gx) | ~np.isfinite(foot)
        gx[blind] = np.nan
        foot[blind] = 1.0
        axes[blind] = 1.0
        self.floor_x = np.ascontiguousarray(gx)
        self.floor_y = np.ascontiguousarray(np.where(blind, 0.0, gy))
        #: Square root of the floor area each pixel sees, metres.
        self.footprint = np.ascontiguousarray(foot)
        #: Floor vectors (body frame) of one pixel across and one down: H x W x (ex, ey, fx, fy).
        self.pixel_axes = np.ascontiguousarray(axes)
        self.vignette = np.ascontiguousarray(vig)

    def row_distance(self, row: int) -> float:
        """Distance in metres ahead of the body centre seen at the middle of ``row``."""
        return float(self.floor_x[row, self.width // 2])

    def capture(
        self,
        track: Track,
        pose: tuple[float, float, float],
        scenario: Lighting,
        tape: Tape = "black",
        *,
        seed: int = 0,
        frame_index: int = 0,
        coverage: np.ndarray | None = None,
    ) -> np.ndarray:
        """One RGB frame (H x W x 3 ``uint8``) of ``track`` seen from body ``pose`` under ``scenario``.

        Parameters
        ----------
        track:
            The course (:func:`~pyxy.line.track`).
        pose:
            Body centre x, y (metres) and heading (radians).
        scenario:
            The lighting (:func:`lighting`).
        tape:
            ``"black"`` (on white, for Otsu and the RGB rule) or ``"red"`` (for Pixy's HS tracking).
        seed, frame_index:
            Select the sensor noise; the same values give the same frame.
        coverage:
            If given, an H x W ``float32`` array that receives the tape's
            share of each pixel (0 floor .. 1 tape): the ground truth.
        """
        if tape not in ("black", "red"):
            raise ParameterError(f"tape must be 'black' or 'red', got {tape!r}")
        seed = check_int(seed, "seed", minimum=0)
        material = BLACK_TAPE if tape == "black" else RED_TAPE
        prepared = self._prepared.get(track)
        if prepared is None:
            prepared = self._prepared[track] = _prepare(track.pieces)
        fx, fy, fh = track.finish
        c, s = math.cos(fh), math.sin(fh)
        lamp_pos = np.array([
            fx + c * scenario.lamp_beyond_finish - s * scenario.lamp_aside,
            fy + s * scenario.lamp_beyond_finish + c * scenario.lamp_aside,
            scenario.lamp_height,
        ])  # fmt: skip
        out = np.empty((self.height, self.width, 3), np.uint8)
        if coverage is None:
            coverage = np.empty((self.height, self.width), np.float32)
        _render(
            self.floor_x, self.floor_y, self.pixel_axes, self.vignette,
            self.robot.camera_x, self.robot.camera_height, np.array(pose, np.float64), prepared,
            np.array(material.albedo), material.gloss, np.array(FLOOR.albedo), FLOOR.gloss, SHININESS,
            np.array(scenario.ambient), np.array(scenario.lamp), lamp_pos,
            scenario.read_noise, scenario.shot_noise, int(seed) & 0xFFFFFFFFFFFF, int(frame_index),
            out, coverage,
        )  # fmt: skip
        return out
