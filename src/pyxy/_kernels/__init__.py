"""numba kernels behind pyxy's Python API.

Kernels take arrays and tables as arguments (no module globals, so numba's
on-disk cache stays valid), never raise, never allocate per pixel and write
into output buffers the Python layer sized from the frame. Every ``@njit``
callee of a kernel lives in the kernel's own module, as ``cache=True`` needs:
numba's cache notices an edit of the caller's file only. A kernel that calls
kernels of other modules (``frame.frame_blocks``) is decorated with
``_cache.njit_across(those modules)``, whose cache is stale when any of them
changes.

Every kernel also runs as plain Python (``NUMBA_DISABLE_JIT=1``), which is
how CI measures their line coverage (``tests/test_kernels_nojit.py``).
So record fields are read and written as ``blob["area"]``, not
``blob.area``: numpy's structured scalars support only the first, and
numba compiles both to the same machine code (compared instruction by
instruction for ``find_band``, ``find_blobs_banded``, ``select_blocks``
and ``hs_block_rules``).
"""
