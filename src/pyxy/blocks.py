"""Blocks: what pyxy reports per detected object, as Pixy does.

A :class:`Block` is one object: its signature, the centre and size of its
bounding box (Pixy's fields) and, when it came from pyxy's own pipeline, its
pixel area and centroid. A block decoded from a Pixy's bytes only has the
Pixy fields; the rest are ``None``.

:class:`Blocks` is the pipeline's result: a read-only sequence of Block,
stored as one numpy structured array (``Blocks.array``) so large results
cost one allocation and can be handed to numpy code as is. Items are built
on access.

Field formulas (the Pixy ones): ``width = right - left + 1``,
``x = left + width // 2`` and likewise for height and y, so
``left = x - width // 2`` recovers the box exactly.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np

__all__ = ["BLOCK_DTYPE", "Block", "Blocks"]

#: Layout of ``Blocks.array``: fifteen 8-byte fields, filled record by record
#: by the selection kernel (``pyxy._kernels.select``). Unknown optional fields
#: are stored as -1 (integers) or NaN (centroid) and read back as ``None``.
BLOCK_DTYPE = np.dtype(
    [
        ("signature", np.int64),
        ("x", np.int64),
        ("y", np.int64),
        ("width", np.int64),
        ("height", np.int64),
        ("angle", np.int64),
        ("area", np.int64),
        ("cx", np.float64),
        ("cy", np.float64),
        ("index", np.int64),
        ("age", np.int64),
        ("major", np.float64),
        ("minor", np.float64),
        ("density", np.float64),
        ("elongation", np.float64),
    ]
)


@dataclass(frozen=True, slots=True)
class Block:
    """One detected object.

    Parameters
    ----------
    signature:
        Signature number 1..7 (or a colour-code number).
    x, y:
        Centre of the bounding box in pixels (Pixy's formula, integers).
    width, height:
        Size of the bounding box in pixels.
    angle:
        Degrees; 0 for normal blocks (colour codes carry an angle).
    area:
        Pixel count of the blob, or ``None`` when unknown (blocks from the wire).
    cx, cy:
        Centroid (mean pixel position), or ``None`` when unknown.
    index, age:
        Tracking id and frames seen (Pixy2), or ``None``.
    major, minor:
        Axis lengths in pixels of the ellipse with the blob's second moments
        (as scikit-image's ``regionprops``), or ``None``.
    density:
        Area divided by bounding-box area, or ``None``.
    elongation:
        ``1 - minor / major``: 0 for a disc, towards 1 for a line; or ``None``.

    Examples
    --------
    >>> b = Block(signature=1, x=10, y=5, width=4, height=3)
    >>> (b.left, b.top, b.right, b.bottom)
    (8, 4, 11, 6)
    """

    signature: int
    x: int
    y: int
    width: int
    height: int
    angle: int = 0
    area: int | None = None
    cx: float | None = None
    cy: float | None = None
    index: int | None = None
    age: int | None = None
    major: float | None = None
    minor: float | None = None
    density: float | None = None
    elongation: float | None = None

    @property
    def left(self) -> int:
        """Leftmost column of the bounding box (inclusive)."""
        return self.x - self.width // 2

    @property
    def top(self) -> int:
        """Top row of the bounding box (inclusive)."""
        return self.y - self.height // 2

    @property
    def right(self) -> int:
        """Rightmost column of the bounding box (inclusive)."""
        return self.left + self.width - 1

    @property
    def bottom(self) -> int:
        """Bottom row of the bounding box (inclusive)."""
        return self.top + self.height - 1

    @property
    def bbox(self) -> tuple[int, int, int, int]:
        """``(left, top, width, height)``, as OpenCV's rectangles."""
        return (self.left, self.top, self.width, self.height)


def _block_from_row(row: tuple[Any, ...]) -> Block:
    """A Block from one ``BLOCK_DTYPE`` row as Python scalars (``array.tolist()``)."""
    sig, x, y, width, height, angle, area, cx, cy, index, age, major, minor, density, elongation = row
    return Block(
        sig,
        x,
        y,
        width,
        height,
        angle,
        None if area < 0 else area,
        None if cx != cx else cx,  # NaN means unknown
        None if cx != cx else cy,
        None if index < 0 else index,
        None if age < 0 else age,
        None if major != major else major,
        None if minor != minor else minor,
        None if density != density else density,
        None if elongation != elongation else elongation,
    )


class Blocks(Sequence[Block]):
    """A read-only sequence of :class:`Block`, backed by a structured array.

    ``blocks.array`` is the ``BLOCK_DTYPE`` array itself (read-only), for
    vectorised work: ``blocks.array["x"]``.
    """

    __slots__ = ("_array",)

    def __init__(self, array: np.ndarray) -> None:
        if (
            not isinstance(array, np.ndarray)
            or array.ndim != 1
            or (array.dtype is not BLOCK_DTYPE and array.dtype != BLOCK_DTYPE)
        ):
            raise TypeError(
                "Blocks wraps a 1-D array of pyxy.blocks.BLOCK_DTYPE; use Blocks.from_blocks for Block objects"
            )
        array.setflags(write=False)
        self._array = array

    @classmethod
    def _trusted(cls, array: np.ndarray) -> Blocks:
        """Wrap a 1-D ``BLOCK_DTYPE`` array from pyxy's own kernels (or a slice of one), without ``__init__``'s checks.

        A frame's blocks come through here: the checks' dtype comparison
        costs several microseconds once the caches are evicted.
        """
        array.setflags(write=False)
        return wrap_read_only(array)

    @classmethod
    def from_blocks(cls, blocks: Iterable[Block]) -> Blocks:
        """Build a Blocks from Block objects (for example decoded ones)."""
        items = list(blocks)
        array = np.empty(len(items), BLOCK_DTYPE)
        for i, b in enumerate(items):
            if not isinstance(b, Block):
                raise TypeError(f"blocks[{i}] must be a pyxy.Block, got {type(b).__name__}")
            array[i] = (
                b.signature, b.x, b.y, b.width, b.height, b.angle,
                -1 if b.area is None else b.area,
                np.nan if b.cx is None else b.cx,
                np.nan if b.cy is None else b.cy,
                -1 if b.index is None else b.index,
                -1 if b.age is None else b.age,
                np.nan if b.major is None else b.major,
                np.nan if b.minor is None else b.minor,
                np.nan if b.density is None else b.density,
                np.nan if b.elongation is None else b.elongation,
            )  # fmt: skip
        return cls(array)

    @property
    def array(self) -> np.ndarray:
        """The underlying read-only structured array (``BLOCK_DTYPE``)."""
        return self._array

    def __len__(self) -> int:
        return len(self._array)

    @overload
    def __getitem__(self, i: int) -> Block: ...
    @overload
    def __getitem__(self, i: slice) -> Blocks: ...
    def __getitem__(self, i: int | slice) -> Block | Blocks:
        if isinstance(i, slice):
            return Blocks._trusted(self._array[i])  # a slice of a checked array
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise TypeError(f"Blocks indices must be integers or slices, got {type(i).__name__}")
        return _block_from_row(self._array[i].tolist())

    def __iter__(self) -> Iterator[Block]:
        for row in self._array.tolist():
            yield _block_from_row(row)

    def __eq__(self, other: Any) -> bool:
        if isinstance(other, Blocks):
            return bool(np.array_equal(self._array, other._array, equal_nan=False)) or list(self) == list(other)
        if isinstance(other, Sequence):
            return list(self) == list(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        if len(self) <= 3:
            return f"Blocks({list(self)!r})"
        return f"Blocks([{self[0]!r}, ... {len(self)} blocks])"

    def table(self, labels: Any = None) -> str:
        """A fixed-width text table of the blocks, for people.

        ``labels``, when given, names signatures (anything with
        ``label(slot)``, such as a :class:`~pyxy.SignatureSet`). A colour
        code's signature is shown with its octal digits, ``83 (0o123)``,
        and its angle in degrees.
        """
        head = (
            f"{'#':>3} {'sig':>10} {'label':<10} {'x':>5} {'y':>5} {'width':>6} {'height':>6} {'angle':>5} {'area':>8}"
        )
        lines = [head]
        for n, b in enumerate(self, 1):
            code = b.signature > 7
            label = labels.label(b.signature) if labels is not None and not code else ""
            sig = f"{b.signature} ({b.signature:#o})" if code else str(b.signature)
            area = "" if b.area is None else str(b.area)
            lines.append(
                f"{n:>3} {sig:>10} {label:<10} {b.x:>5} {b.y:>5} {b.width:>6} {b.height:>6} {b.angle:>5} {area:>8}"
            )
        return "\n".join(lines)


def wrap_read_only(array: np.ndarray) -> Blocks:
    """A :class:`Blocks` around a read-only 1-D ``BLOCK_DTYPE`` array from pyxy's own kernels, unchecked.

    The blocks of a frame come through here, from a kernel that hands its
    array over read-only: after the caches are evicted, each attribute
    access or method call from Python costs microseconds, so this does
    nothing but wrap.
    """
    blocks = _new(Blocks)
    blocks._array = array
    return blocks


_new = object.__new__
