"""The M4 kernel's array layouts (``_kernels_m4.Layout``): named regions that never overlap.

``work`` holds the parameters, the assembler state, the box table, the
colour-code scratch and the pool at offsets a ``Layout`` lays end to end;
these tests make sure that every named offset is the one its layout gave,
that the regions of each layout are disjoint and fit the room they are
given, and that the limits the kernels rely on fit their regions.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pyxy.firmware import _kernels_m4 as k


@pytest.mark.parametrize(("layout", "room"), k.LAYOUTS, ids=[layout.name for layout, _ in k.LAYOUTS])
def test_regions_are_disjoint_and_fit_their_room(layout: k.Layout, room: int) -> None:
    spans = sorted((start, start + words, name) for name, (start, words) in layout.regions.items())
    assert spans[0][0] == layout.start
    for (_, end, name), (start, _, following) in itertools.pairwise(spans):
        assert end <= start, f"{layout.name}: {name} overlaps {following}"
    assert all(words > 0 for _, (_, words) in layout.regions.items())
    assert layout.size <= room


@pytest.mark.parametrize("layout", [layout for layout, _ in k.LAYOUTS], ids=lambda layout: layout.name)
def test_every_named_offset_is_its_layouts(layout: k.Layout) -> None:
    # A constant laid by hand instead of through the layout would differ here.
    for name, (start, _) in layout.regions.items():
        assert getattr(k, name) == start, name


def test_sub_layouts_sit_inside_their_regions() -> None:
    for inner, region in ((k.CFG_FIELDS, "CFG"), (k.CLUMP_FIELDS, "CLUMP")):
        start, words = k.WORK.regions[region]
        assert inner.start == start
        assert inner.end <= start + words
    for region in ("CURRENT", "PREVIOUS", "ROW", "FINISHED", "ACTIVE", "ORDER", "LENGTH"):
        assert k.WORK.regions[region][1] >= 7, region  # one word per signature
    assert k.WORK.regions["CFG"][1] == k.CFG_SIZE
    assert k.CFG_FIELDS.regions["CFG_CC"][1] == 8  # CC_SIGNATURE(s) for s = 0..7
    assert all(words >= k.MAX_CLUMP for _, words in k.CLUMP_FIELDS.regions.values())
    assert k.BOX_FIELDS * k.BLOB_COLUMN == k.WORK.regions["BLOBS"][1]
    assert k.BLOB_COLUMN >= k.MAX_BLOBS
    assert k.WORK.regions["CANDIDATES"][1] >= k.MAX_BLOBS
    assert k.WORK.regions["CAND_BOXES"][1] == k.BOX_COLUMNS * k.BLOB_COLUMN
    assert k.BLOBS <= k.NEAR < k.NEAR + k.BLOB_COLUMN <= k.CLUMP
    assert k.BLOB_ROW.size <= k.STRIDE == 1 << k.SHIFT
    assert k.OUT_CODES == 5 * k.MAX_BLOBS
    assert k.OUT_SIZE == k.OUT_CODES + 6 * k.MAX_BLOBS


@pytest.mark.parametrize("n", [0, 1, 17, 1000])
def test_work_sizes_hold_the_pool_and_the_sorts(n: int) -> None:
    # blob_stage: a pool row and 4 sort words per segment after POOL.
    assert k.work_size(n) == k.POOL + n * (k.STRIDE + 4)
    # hs_block_rules: the regions up to BLOBS, the box table with n words a column,
    # a pool row per record, 2 sort words per record.
    assert k.hs_work_size(n) == k.BLOBS + k.BOX_FIELDS * n + n * k.STRIDE + 2 * n


def test_the_kernel_writes_only_its_regions() -> None:
    # blob_stage on one blob of four segments, given exactly work_size(4) words with a
    # sentinel past them (numba checks no bounds): the sentinel survives.
    segs = np.array([(1, row, 10, 20) for row in range(4)], np.int64)
    size = k.work_size(len(segs))
    work = np.zeros(size + 8, np.int32)
    work[k.CFG_MAX_BLOBS] = work[k.CFG_MAX_PER_MODEL] = k.MAX_BLOBS
    work[k.CFG_MERGE_X] = work[k.CFG_MERGE_Y] = k.MAX_MERGE_DIST
    work[k.CFG_MIN_SPAN] = k.MIN_SPAN
    work[size:] = 12345
    out = np.zeros(k.OUT_SIZE + 4, np.uint16)
    out[k.OUT_SIZE :] = 54321
    assert k.blob_stage(segs, len(segs), work[:size], out[: k.OUT_SIZE]) == (1, 0)
    assert out[:5].tolist() == [1, 10, 20, 0, 3]
    assert (work[size:] == 12345).all()
    assert (out[k.OUT_SIZE :] == 54321).all()
