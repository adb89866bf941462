"""Frame-to-frame tracking: Pixy2's block ``index`` and ``age`` for any blocks.

A :class:`Tracker` gives every block a tracking ``index`` that stays the same
while the object stays in view, and an ``age``, the number of frames the
object has been seen (saturating at 255, as Pixy2 reports it). It runs a
:class:`~pyxy.Pipeline` on frames (:meth:`Tracker.process`) or takes blocks
that were computed elsewhere, for example decoded from a real Pixy
(:meth:`Tracker.update`).

Data flow (one frame)::

    .process(frame) -> pipeline.process(frame) -> .update(blocks)
    .update(blocks)
        per signature: remembered tracks (seen or lost) x this frame's blocks
          predict   each track's centre: anchor + frames since x velocity,
                    stopping where that path meets the frame border
          cost      distance(predicted centre, block centre)
                    + size_weight x (|width difference| + |height difference|) / 2
                    + 0.2 x max_distance if the track was not seen last frame
          gate      pairs whose distance exceeds max_distance are never matched
          assign    linear_sum_assignment (Jonker-Volgenant, in pyxy._assignment and
                    re-exported here): as many pairs as the gate allows, and
                    among those the least total cost
        unmatched tracks  merged if the prediction lies inside a block of the
                          signature (held there), else missed; forgotten after
                          more than lost_after missed frames in a row
        matched tracks    take the block's centre and size, update the velocity,
                          age + 1 (saturating at max_age); one whose block has
                          a merged track in it is held inside the block instead
        unmatched blocks  new tracks (age 1), ids allocated round-robin
        -> Blocks         the same blocks in the same order, index and age filled

Motion model. Constant velocity: the velocity is the first measured
displacement per frame, then an exponential average of the measured ones
(weight 1/2 on the new one), so one noisy centre cannot throw it far. It is
measured only between blocks that were the object alone (not merged). A
track is predicted at ``anchor + k * velocity``, ``k`` frames after its
anchor was set (the centre it was last seen at, or where it was last held
in a merged block), but the prediction stops at the frame border: an object
that leaves the view is expected back where it left. Crossing objects of one
signature keep their ids because each track's prediction lies on its own
path, and the optimal assignment picks the pairing that fits both.

Ids. ``index`` is 0..255 as on Pixy2. A new track takes the first id at or
after the one following the last id handed out, wrapping from 255 to 0, and
skipping every id a remembered track (seen or lost) still holds. So ids come
out 0, 1, 2, ... like a counter, an id is never reused while it is
remembered, and a freed id is reused as late as possible. If all 256 ids are
remembered, the track lost the longest is forgotten to free its id; if all
256 belong to blocks of the current frame, the remaining new blocks are
reported untracked (``index`` and ``age`` None) for that frame.

Competition. When two tracks can take one block, the optimal assignment
decides on cost; a track not seen in the previous frame pays an extra 0.2 x
max_distance, so a block goes to the track that had it last frame unless a
lost one fits clearly better. This keeps the index of a merged block steady.

Splits and merges (no appearance model: blocks are boxes). When two objects
of one signature touch, the camera reports one block for both. That block
keeps the index of the track it fits best. The other track is not matched,
but its prediction lies inside the block's box: it is *merged*, and merged
frames do not count toward ``lost_after``. A merged track is held inside the
block: it coasts on at its own velocity, stopping at the box's edge (its
velocity across that edge is dropped), and it stays merged while its
prediction stays within its speed + 2 px of the box, for at most as many
frames as it had been seen, and at most 255: the longer an object was seen,
the longer it is believed to be in there. The track that holds a block with a
merged track in it does not take the block's centre, size or velocity (they
describe both objects): it is held inside the box the same way. When the
objects part, each piece goes to the track whose prediction fits it, so both
get their indices back however long the merge lasted, as long as each kept
to its path (two objects passing through or alongside each other); an
object that stopped or turned while hidden may come out with the other's
index. When one object splits into several blocks (an occluding pole, a
shadow), the piece that fits the prediction best keeps the index (the larger
piece, when the pieces sit about equally far from it) and the others start
new tracks; when the pieces join again, the joined block keeps the original
index, and a piece's track, merged into it for as many frames as it was
seen, then missed, gets its index back if the object splits again within
``lost_after`` frames after that. Three or more objects merging and parting
at once can swap indices: boxes alone cannot tell them apart.

Defaults. ``max_distance=None`` gates at 10% of the frame diagonal: 37.8 px
on Pixy2's 316 x 208 frame, 37.7 px on Pixy1's 320 x 200, 147 px at
1280 x 720. The frame size is taken from each frame :meth:`Tracker.process`
sees; :meth:`Tracker.update` uses ``frame_size`` (default Pixy2's 316 x 208).
``lost_after=10`` remembers a lost object for 10 frames (0.2 s at Pixy's
50 Hz).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pyxy._assignment import _gated_assignment, linear_sum_assignment
from pyxy._validate import MAX_SIDE, check_int, check_real, describe
from pyxy.blocks import BLOCK_DTYPE, Block, Blocks
from pyxy.errors import ParameterError, ParameterTypeError, SignatureError
from pyxy.pipeline import Pipeline

__all__ = [
    "DEFAULT_GATE_FRACTION",
    "DEFAULT_LOST_AFTER",
    "INDEX_COUNT",
    "PIXY2_FRAME_SIZE",
    "Track",
    "Tracker",
    "linear_sum_assignment",
]

#: Pixy2 reports ``index`` as one byte (wire-protocols.md: ``u8 index``).
INDEX_COUNT = 256
#: Pixy2's colour-connected-components frame, width x height in pixels.
PIXY2_FRAME_SIZE = (316, 208)
#: The default gate, as a fraction of the frame diagonal.
DEFAULT_GATE_FRACTION = 0.1
#: Frames a lost track is remembered by default.
DEFAULT_LOST_AFTER = 10
#: Weight of a new velocity measurement in the exponential average.
_VELOCITY_GAIN = 0.5
#: Extra cost, as a fraction of the gate, of matching a track not seen in the previous frame.
_LOST_PENALTY = 0.2
#: Longest a track stays merged (5 s at Pixy's 50 Hz), however long it was seen.
_MAX_MERGED = 255


@dataclass(frozen=True, slots=True)
class Track:
    """What a :class:`Tracker` remembers about one object (see :attr:`Tracker.tracks`).

    Parameters
    ----------
    index:
        The tracking id, 0..255.
    signature:
        The signature (or colour-code number) of its blocks.
    x, y:
        The anchor its next prediction starts from, in pixels: the centre of
        the block it was last seen as, or where it was last held inside a
        merged block.
    width, height:
        Size of the block it was last seen as.
    vx, vy:
        Estimated velocity, pixels per frame.
    age:
        Frames seen, saturating at the tracker's ``max_age``.
    lost:
        Frames since it was last seen: 0 if it is in the latest frame.
    merged:
        Not seen in the latest frame, but merged into a block of its
        signature (see the module docstring), so that frame did not count
        toward ``lost_after``.
    """

    index: int
    signature: int
    x: float
    y: float
    width: int
    height: int
    vx: float
    vy: float
    age: int
    lost: int
    merged: bool


class _State:
    """Mutable state of one remembered track.

    The prediction starts from the anchor ``x, y`` set in ``anchor_frame``:
    the centre of the block last matched, or where the track was last held
    inside a merged block. Velocity is measured from ``measured_x,
    measured_y``, the centre of the last block that was this object alone,
    in ``measured_frame``. ``seen`` counts the frames it was seen (``age``
    without saturation). Since then, ``misses`` counts the frames it went
    unmatched and unmerged, ``merged_frames`` those it spent merged (hidden
    in another track's block or holding a block others hid in); ``merged``
    says whether it was hidden in the latest frame.
    """

    __slots__ = (
        "age", "anchor_frame", "has_velocity", "height", "index", "measured_frame", "measured_x", "measured_y",
        "merged", "merged_frames", "misses", "seen", "seen_frame", "signature", "vx", "vy", "width", "x", "y",
    )  # fmt: skip

    def __init__(self, index: int, signature: int, x: float, y: float, width: int, height: int, frame: int) -> None:
        self.index = index
        self.signature = signature
        self.x, self.y = self.measured_x, self.measured_y = x, y
        self.width, self.height = width, height
        self.vx = self.vy = 0.0
        self.has_velocity = False
        self.age = self.seen = 1
        self.anchor_frame = self.seen_frame = self.measured_frame = frame
        self.misses = 0
        self.merged_frames = 0
        self.merged = False

    def public(self, frame: int) -> Track:
        """The read-only view, as of ``frame``."""
        lost = frame - self.seen_frame
        return Track(self.index, self.signature, self.x, self.y, self.width, self.height, self.vx, self.vy, self.age,
                     lost, self.merged)  # fmt: skip

    def predict(self, frame: int, width: int, height: int) -> tuple[float, float]:
        """Centre expected in ``frame``: constant velocity from the anchor, stopping at the frame border."""
        t = float(frame - self.anchor_frame)
        for position, speed, size in ((self.x, self.vx, width), (self.y, self.vy, height)):
            if speed > 0:
                t = min(t, max(0.0, (size - 1 - position) / speed))
            elif speed < 0:
                t = min(t, max(0.0, position / -speed))
        return self.x + t * self.vx, self.y + t * self.vy

    def observe(self, x: float, y: float, width: int, height: int, frame: int, max_age: int) -> None:
        """Take a matched block: centre, size, velocity, age."""
        frames = frame - self.measured_frame
        vx, vy = (x - self.measured_x) / frames, (y - self.measured_y) / frames
        if self.has_velocity:
            vx = self.vx + _VELOCITY_GAIN * (vx - self.vx)
            vy = self.vy + _VELOCITY_GAIN * (vy - self.vy)
        self.vx, self.vy, self.has_velocity = vx, vy, True
        self.x, self.y = self.measured_x, self.measured_y = x, y
        self.width, self.height = width, height
        self.anchor_frame = self.measured_frame = frame
        self._seen(frame, max_age)
        self.merged_frames = 0

    def hide(self, predicted: tuple[float, float], box: tuple[int, int, int, int], frame: int) -> None:
        """Unmatched, but merged into the block with ``box``: held inside it."""
        self.hold(predicted, box, frame)
        self.merged = True

    def hold(self, predicted: tuple[float, float], box: tuple[int, int, int, int], frame: int) -> None:
        """Hold the prediction inside ``box`` (left, top, right, bottom); velocity across an edge it met is dropped."""
        left, top, right, bottom = (float(edge) for edge in box)
        px, py = predicted
        x, y = min(max(px, left), right), min(max(py, top), bottom)
        if x != px:
            self.vx = 0.0
        if y != py:
            self.vy = 0.0
        self.x, self.y = x, y
        self.anchor_frame = frame
        self.merged_frames += 1

    def coast(self, predicted: tuple[float, float], box: tuple[int, int, int, int], frame: int, max_age: int) -> None:
        """Matched to a block other tracks merged into: held in it, not taking its centre, size or velocity."""
        self.hold(predicted, box, frame)
        self._seen(frame, max_age)

    def _seen(self, frame: int, max_age: int) -> None:
        self.seen += 1
        self.age = min(self.age + 1, max_age)
        self.seen_frame = frame
        self.misses = 0
        self.merged = False

    def miss(self) -> None:
        """Unmatched and not merged this frame."""
        self.misses += 1
        self.merged = False


def _check_frame_size(value: Any) -> tuple[int, int]:
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ParameterTypeError(f"frame_size must be a (width, height) pair of integers, got {describe(value)}")
    return (
        check_int(value[0], "frame_size width", minimum=1, maximum=MAX_SIDE),
        check_int(value[1], "frame_size height", minimum=1, maximum=MAX_SIDE),
    )


class Tracker:
    """Pixy2-style tracking: every block gets a stable ``index`` and an ``age``.

    See the module docstring for the motion model, the id allocation and what
    happens on splits and merges.

    Parameters
    ----------
    pipeline_or_signatures:
        The :class:`~pyxy.Pipeline` that :meth:`process` runs (used as is, not
        copied), or anything ``Pipeline`` accepts as signatures (a
        :class:`~pyxy.SignatureSet`, ``{slot: Signature}``, one Signature),
        for a Pipeline with default options (a SignatureError if they are
        not valid signatures). ``None`` makes a tracker for :meth:`update`
        only, for blocks computed elsewhere.
    max_distance:
        The gate, in pixels: a block whose centre is farther than this from a
        track's predicted centre is never matched to it. ``None`` (default):
        10% of the frame diagonal (37.8 px on Pixy2's 316 x 208 frame).
    max_age:
        ``age`` saturates at this value (default 255, as Pixy2's one byte;
        1..2**31 - 1).
    lost_after:
        A track missed in more than this many consecutive frames is
        forgotten; until then an object that reappears inside the gate gets
        its index back (default 10; 0 forgets a track the first frame it is
        missing; at most 2**31 - 1). Frames it spends merged into another
        block of its signature are not missed frames (see the module docstring).
    size_weight:
        Weight of the mean width and height difference, in pixels, against
        the centre distance in the matching cost (default 1: a pixel of size
        difference costs as much as a pixel of distance, about how far the
        box's edges move; 0 matches on position alone).
    frame_size:
        ``(width, height)`` of the frames the blocks passed to :meth:`update`
        come from: it sets the default gate and the border where predictions
        stop. Default Pixy2's ``(316, 208)``; each side 1..65535, as a
        frame's; :meth:`process` uses each frame's own size.

    Examples
    --------
    >>> import pyxy
    >>> from pyxy.tracker import Tracker
    >>> tracker = Tracker(None)
    >>> for x in (100, 104, 108):
    ...     (block,) = tracker.update([pyxy.Block(signature=1, x=x, y=50, width=10, height=10)])
    >>> block.index, block.age
    (0, 3)
    """

    def __init__(
        self,
        pipeline_or_signatures: Pipeline | Any,
        *,
        max_distance: float | None = None,
        max_age: int = 255,
        lost_after: int = DEFAULT_LOST_AFTER,
        size_weight: float = 1.0,
        frame_size: tuple[int, int] = PIXY2_FRAME_SIZE,
    ) -> None:
        if pipeline_or_signatures is None or isinstance(pipeline_or_signatures, Pipeline):
            self._pipeline: Pipeline | None = pipeline_or_signatures
        else:
            try:
                self._pipeline = Pipeline(pipeline_or_signatures)
            except SignatureError as exc:
                message = f"pipeline_or_signatures must be a pyxy.Pipeline, None or signatures; {exc}"
                raise SignatureError(message) from None
        self._max_distance = check_real(max_distance, "max_distance", positive=True, allow_none=True)
        self._max_age = check_int(max_age, "max_age", minimum=1)
        self._lost_after = check_int(lost_after, "lost_after", minimum=0)
        self._size_weight = check_real(size_weight, "size_weight", minimum=0)
        self._frame_size = _check_frame_size(frame_size)
        self._update_frame_size = self._frame_size
        self.reset()

    def reset(self) -> None:
        """Forget every track; the next id handed out is 0 again."""
        self._tracks: dict[int, _State] = {}
        self._frame = 0
        self._next_index = 0

    @property
    def pipeline(self) -> Pipeline | None:
        """The pipeline :meth:`process` runs, or ``None`` for an update-only tracker."""
        return self._pipeline

    @property
    def max_distance(self) -> float:
        """The gate in pixels for the current frame size (the default is 10% of its diagonal)."""
        if self._max_distance is not None:
            return self._max_distance
        return DEFAULT_GATE_FRACTION * math.hypot(*self._frame_size)

    @property
    def max_age(self) -> int:
        """Saturation value of ``age``."""
        return self._max_age

    @property
    def lost_after(self) -> int:
        """Missed frames in a row a lost track is remembered."""
        return self._lost_after

    @property
    def size_weight(self) -> float:
        """Weight of the size difference in the cost."""
        return self._size_weight

    @property
    def frame_size(self) -> tuple[int, int]:
        """``(width, height)`` of the latest frame."""
        return self._frame_size

    @property
    def tracks(self) -> tuple[Track, ...]:
        """Every remembered track, seen or lost, in order of index."""
        return tuple(s.public(self._frame) for s in sorted(self._tracks.values(), key=lambda s: s.index))

    def process(self, frame: np.ndarray) -> Blocks:
        """Run the pipeline on ``frame`` and track its blocks; see :meth:`update`.

        Raises
        ------
        ParameterError
            The tracker was made without a pipeline (``Tracker(None)``).
        FrameError, FrameTypeError
            ``frame`` is not an H x W x 3 ``uint8`` array (from the pipeline).
        """
        if self._pipeline is None:
            raise ParameterError(
                "this Tracker was made with pipeline_or_signatures=None, so it cannot process frames; "
                "pass a Pipeline or signatures, or call update(blocks)"
            )
        blocks = self._pipeline.process(frame)
        self._frame_size = (max(1, frame.shape[1]), max(1, frame.shape[0]))
        return self._track(blocks.array)

    __call__ = process

    def update(self, blocks: Blocks | Iterable[Block]) -> Blocks:
        """Track one frame's blocks, computed elsewhere (for example decoded from a Pixy).

        Parameters
        ----------
        blocks:
            A :class:`~pyxy.Blocks` or an iterable of :class:`~pyxy.Block`:
            everything seen in one frame. Their ``index`` and ``age``, if
            any, are ignored.

        Returns
        -------
        Blocks
            The same blocks in the same order, with ``index`` and ``age``
            filled (None only for a block no id was left for).
        """
        if isinstance(blocks, Blocks):
            array = blocks.array
        elif isinstance(blocks, (str, bytes)) or not isinstance(blocks, Iterable):
            raise ParameterTypeError(f"blocks must be a Blocks or an iterable of Block, got {describe(blocks)}")
        else:
            try:
                array = Blocks.from_blocks(blocks).array
            except TypeError as exc:
                raise ParameterTypeError(f"blocks: {exc}") from None
        self._frame_size = self._update_frame_size
        return self._track(array)

    def _track(self, array: np.ndarray) -> Blocks:
        self._frame += 1
        frame = self._frame
        out = np.array(array, dtype=BLOCK_DTYPE, copy=True)
        n = len(out)
        index = np.full(n, -1, np.int64)
        age = np.full(n, -1, np.int64)
        signature = out["signature"]
        x = out["x"].astype(np.float64)
        y = out["y"].astype(np.float64)
        width = out["width"].astype(np.float64)
        height = out["height"].astype(np.float64)
        gate = self.max_distance
        frame_w, frame_h = self._frame_size

        left = out["x"] - out["width"] // 2
        top = out["y"] - out["height"] // 2
        right = left + out["width"] - 1
        bottom = top + out["height"] - 1
        by_signature: dict[int, list[_State]] = {}
        for state in self._tracks.values():
            by_signature.setdefault(state.signature, []).append(state)
        taken = np.zeros(n, bool)
        for sig, states in by_signature.items():
            cols = np.flatnonzero(signature == sig)
            if len(cols) == 0:
                for state in states:
                    state.miss()
                continue
            predicted = np.array([s.predict(frame, frame_w, frame_h) for s in states])
            sizes = np.array([(s.width, s.height) for s in states], np.float64)
            distance = np.hypot(predicted[:, :1] - x[cols], predicted[:, 1:] - y[cols])
            size_difference = (np.abs(sizes[:, :1] - width[cols]) + np.abs(sizes[:, 1:] - height[cols])) / 2
            unseen = np.array([s.seen_frame < frame - 1 for s in states])[:, None]
            cost = distance + self._size_weight * size_difference + _LOST_PENALTY * gate * unseen
            rows, matched = _gated_assignment(cost, distance <= gate)
            unmatched = np.ones(len(states), bool)
            unmatched[rows] = False
            merged_into = set()
            for r in np.flatnonzero(unmatched).tolist():
                state, (px, py) = states[r], predicted[r].tolist()
                # Unmatched: merged into a block of its signature if its prediction lies inside the block's
                # box (or, merged last frame, within its speed + 2 px of it), up to min(seen, _MAX_MERGED) frames.
                outside = np.hypot(np.maximum(0, np.maximum(left[cols] - px, px - right[cols])),
                                   np.maximum(0, np.maximum(top[cols] - py, py - bottom[cols])))  # fmt: skip
                reach = math.hypot(state.vx, state.vy) + 2 if state.merged else 0.0
                nearest = int(np.argmin(outside))
                if outside[nearest] <= reach and state.merged_frames < min(state.seen, _MAX_MERGED):
                    k = int(cols[nearest])
                    state.hide((px, py), (left[k], top[k], right[k], bottom[k]), frame)
                    merged_into.add(k)
                else:
                    state.miss()
            for r, c in zip(rows.tolist(), matched.tolist(), strict=True):
                state, k = states[r], int(cols[c])
                if k in merged_into:
                    # A block of several objects: this track is held inside it, keeping its own motion and size.
                    px, py = predicted[r].tolist()
                    state.coast((px, py), (left[k], top[k], right[k], bottom[k]), frame, self._max_age)
                else:
                    state.observe(float(x[k]), float(y[k]), int(out["width"][k]), int(out["height"][k]), frame,
                                  self._max_age)  # fmt: skip
                index[k], age[k] = state.index, state.age
                taken[k] = True

        for key in [key for key, s in self._tracks.items() if s.misses > self._lost_after]:
            del self._tracks[key]
        for k in np.flatnonzero(~taken).tolist():
            new_index = self._allocate_index(frame)
            if new_index < 0:
                continue
            w, h = int(out["width"][k]), int(out["height"][k])
            state = _State(new_index, int(signature[k]), float(x[k]), float(y[k]), w, h, frame)
            self._tracks[new_index] = state
            index[k], age[k] = new_index, 1

        out["index"] = index
        out["age"] = age
        return Blocks(out)

    def _allocate_index(self, frame: int) -> int:
        """The next free id round-robin; frees the longest-lost track's id if none is free; -1 if all are in view."""
        if len(self._tracks) >= INDEX_COUNT:
            lost = [s for s in self._tracks.values() if s.seen_frame < frame]
            if not lost:
                return -1
            oldest = min(lost, key=lambda s: (s.seen_frame, s.index))
            del self._tracks[oldest.index]
        for step in range(INDEX_COUNT):
            candidate = (self._next_index + step) % INDEX_COUNT
            if candidate not in self._tracks:
                self._next_index = (candidate + 1) % INDEX_COUNT
                return candidate
        raise AssertionError("unreachable: fewer than INDEX_COUNT tracks leave an id free")  # pragma: no cover

    def __repr__(self) -> str:
        return (
            f"Tracker({self._pipeline!r}, max_distance={self._max_distance!r}, max_age={self._max_age}, "
            f"lost_after={self._lost_after}, size_weight={self._size_weight}, frame_size={self._update_frame_size})"
        )
