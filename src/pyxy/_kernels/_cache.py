"""``njit_across``: a cached numba kernel that may call kernels (and read dtypes) of other modules.

Data flow::

    @njit_across(blobs, select)            the modules the kernel reaches into
    def frame_blocks(...)                  numba.njit(nogil=True), then its cache replaced:
        FunctionCache (numba's own: index and data files, found where numba finds them)
            locator wrapped: freshness stamp = (numba's stamp of this file,
                                                 (mtime, size) of every listed module's file)

Why: numba's on-disk cache keeps a compiled function, its callees compiled
into it, until the *caller's* file changes. A caller in one module and a
callee in another would keep running the old callee after an edit of the
callee's module (checked with a two-file test: the stale result came back).
So plain ``@njit(cache=True)`` kernels keep their callees in their own
module (the rule in ``pyxy._kernels``), and a kernel that reaches into other
modules says which, here: an edit of any of them recompiles it.

This replaces one object inside numba (the cache's locator, through
``numba.core.caching``, which numba's own ``NUMBA_CACHE_LOCATOR_CLASSES``
option also builds on). Should a numba release move those internals, the
kernel falls back to numba's own cache, which misses only edits of the
listed modules: what someone editing pyxy's source needs, not a user of an
installed pyxy. With ``NUMBA_DISABLE_JIT=1`` the decorator returns the
plain function, as ``njit`` does.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from types import ModuleType
from typing import Any

from numba import njit
from numba.core.caching import CompileResultCacheImpl, FunctionCache
from numba.core.dispatcher import Dispatcher

__all__ = ["njit_across"]


def _file_stamps(files: tuple[str, ...]) -> tuple[tuple[str, float | None, int | None], ...]:
    stamps: list[tuple[str, float | None, int | None]] = []
    for path in files:
        try:
            st = os.stat(path)
        except OSError:  # not a plain file (a zip install): numba's own stamp of the caller still counts
            stamps.append((os.path.basename(path), None, None))
        else:
            stamps.append((os.path.basename(path), st.st_mtime, st.st_size))
    return tuple(stamps)


class _FollowingLocator:
    """numba's cache locator for a function, with a stamp that also covers ``files``."""

    def __init__(self, inner: Any, files: tuple[str, ...]) -> None:
        self._inner = inner
        self._files = files

    def get_source_stamp(self) -> Any:
        return self._inner.get_source_stamp(), _file_stamps(self._files)

    def __getattr__(self, name: str) -> Any:  # everything else is numba's locator's
        return getattr(self._inner, name)


class _FollowingImpl(CompileResultCacheImpl):
    def __init__(self, py_func: Callable[..., Any], files: tuple[str, ...]) -> None:
        super().__init__(py_func)  # type: ignore[no-untyped-call]
        self._locator = _FollowingLocator(self._locator, files)


class _FollowingCache(FunctionCache):
    def __init__(self, py_func: Callable[..., Any], files: tuple[str, ...]) -> None:
        self._impl_class = functools.partial(_FollowingImpl, files=files)  # type: ignore[assignment]
        super().__init__(py_func)  # type: ignore[no-untyped-call]


def njit_across(*modules: ModuleType, **options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(cache=True, nogil=True, **options)`` whose cache is also stale when one of ``modules`` changes.

    List every module whose kernels, dtypes or constants the function uses
    (its own module is always covered). The cache is always on: ``cache``
    is not an option here.
    """
    if "cache" in options:
        raise TypeError("njit_across always caches; do not pass cache=")
    files = tuple(sorted({os.path.abspath(m.__file__) for m in modules if m.__file__}))
    options.setdefault("nogil", True)

    def decorate(func: Callable[..., Any]) -> Any:
        dispatcher = njit(**options)(func)
        if isinstance(dispatcher, Dispatcher):  # not with NUMBA_DISABLE_JIT=1
            try:
                dispatcher._cache = _FollowingCache(dispatcher.py_func, files)  # type: ignore[attr-defined]
            except (AttributeError, TypeError):  # pragma: no cover - a numba whose cache internals moved
                # numba's own cache: it misses edits of the listed modules only, which an installed
                # pyxy never sees (they matter to someone editing pyxy's source).
                dispatcher.enable_caching()
        return dispatcher

    return decorate
