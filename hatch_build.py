"""Hatchling build hook: ``pip install`` compiles the C kernel (``native/``) into the package.

So the README's set-up commands give the ``native`` backend too, with no
``make`` step, whenever a C compiler is found; without one the install still
succeeds, with a warning (``pip install -v`` shows it), and pyxy runs on numba
alone (``pyxy.native`` then says how to build the library later)::

    native/src/*.c, native/include/ --CC -std=c99 -O3 -march=native -fPIC -shared--> libpyxy.so
        editable install (pip install -e .): written to src/pyxy/_native/libpyxy.so
            (the checkout is what runs; .gitignore keeps it out of git)
        wheel (pip install .): built in a temporary folder and added to the wheel as
            pyxy/_native/libpyxy.so; the wheel is then tagged for this platform

The sources and the library's limits (``SOURCES``, ``HOST_MAX_WIDTH``,
``HOST_CHUNK``) are read from ``native/Makefile``, so this build and
``make -C native`` give the same library. It calls the compiler directly,
so ``make`` is not needed. A build that fails with ``-march=native`` (a
compiler without it) is tried once more without it.

Environment:

- ``CC``: the compiler, with any arguments of its own (``"ccache gcc"``);
  default the first of ``cc``, ``gcc``, ``clang`` on ``PATH``.
- ``CFLAGS``: replaces ``-O3 -march=native`` (``CFLAGS=-O3`` builds a library
  for any machine of this architecture, for a wheel to hand out).
- ``PYXY_BUILD_NATIVE=0``: skip the C build.

The functions below do not need hatchling, so the tests call them directly.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

try:
    from hatchling.builders.hooks.plugin.interface import BuildHookInterface
except ImportError:  # imported by the tests, outside a build: only the functions are used
    BuildHookInterface = object  # type: ignore[assignment,misc,unused-ignore]

#: Where the library goes inside the package; pyxy.native looks there first.
PACKAGE_LIBRARY = "pyxy/_native/libpyxy.so"
DEFAULT_CFLAGS = ("-O3", "-march=native")
_COMPILERS = ("cc", "gcc", "clang")
_MAKEFILE_SETTINGS = ("SOURCES", "HOST_MAX_WIDTH", "HOST_CHUNK")


class NativeBuildError(Exception):
    """The C library could not be built; the message says why (the install goes on without it)."""


def makefile_settings(makefile: Path) -> dict[str, str]:
    """``SOURCES``, ``HOST_MAX_WIDTH`` and ``HOST_CHUNK`` as ``native/Makefile`` sets them (``=`` or ``?=``)."""
    text = makefile.read_text(encoding="utf-8")
    settings = {}
    for name in _MAKEFILE_SETTINGS:
        match = re.search(rf"^{name}\s*\??=\s*(.+?)\s*$", text, re.MULTILINE)
        if match is None:
            raise NativeBuildError(f"{makefile} does not set {name}")
        settings[name] = match.group(1)
    for name in ("HOST_MAX_WIDTH", "HOST_CHUNK"):
        if not settings[name].isdigit():
            raise NativeBuildError(f"{makefile}: {name} must be a number, got {settings[name]!r}")
    return settings


def find_compiler(environ: Mapping[str, str] = os.environ) -> list[str]:
    """The compiler command: ``$CC`` split as a shell would, else the first of cc, gcc, clang on ``PATH``."""
    chosen = environ.get("CC", "").strip()
    if chosen:
        command = shlex.split(chosen)
        found = shutil.which(command[0], path=environ.get("PATH"))
        if found is None:
            raise NativeBuildError(f"CC={chosen!r} is not a program on PATH")
        return [found, *command[1:]]
    for name in _COMPILERS:
        found = shutil.which(name, path=environ.get("PATH"))
        if found is not None:
            return [found]
    raise NativeBuildError(f"no C compiler found (none of {', '.join(_COMPILERS)} on PATH, and CC is not set)")


def compile_library(
    native: Path,
    target: Path,
    compiler: list[str],
    cflags: list[str] | None = None,
) -> list[str]:
    """Compile ``native``'s sources into the shared library ``target``; return the command that worked.

    ``target`` is replaced in one rename, so a process that has the old
    library loaded keeps a valid file. ``cflags`` default
    :data:`DEFAULT_CFLAGS`; when the compiler refuses ``-march=native``
    the build is tried once without it.

    Raises
    ------
    NativeBuildError
        The Makefile is not as expected, or the compiler failed (its last
        lines of output are in the message).
    """
    settings = makefile_settings(native / "Makefile")
    sources = [str(native / source) for source in settings["SOURCES"].split()]
    flags = list(DEFAULT_CFLAGS if cflags is None else cflags)
    attempts = [flags]
    if "-march=native" in flags:
        attempts.append([flag for flag in flags if flag != "-march=native"])
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    failure = ""
    try:
        for attempt in attempts:
            command = [
                *compiler, "-std=c99", *attempt, "-fPIC", "-shared", f"-I{native / 'include'}",
                f"-DPYXY_MAX_WIDTH={settings['HOST_MAX_WIDTH']}", f"-DPYXY_ROW_CHUNK={settings['HOST_CHUNK']}",
                *sources, "-o", str(partial),
            ]  # fmt: skip
            try:
                result = subprocess.run(command, capture_output=True, text=True, check=False)
            except OSError as exc:
                raise NativeBuildError(f"cannot run {compiler[0]}: {exc}") from None
            if result.returncode == 0:
                os.replace(partial, target)
                return [*command[:-1], str(target)]
            output = (result.stderr or result.stdout).strip().splitlines()
            failure = f"{shlex.join(command)} failed (exit status {result.returncode}): " + " | ".join(output[-5:])
    finally:
        partial.unlink(missing_ok=True)
    raise NativeBuildError(failure)


def build_native(root: Path, target: Path, environ: Mapping[str, str] = os.environ) -> str:
    """Build ``root/native`` into ``target`` with the environment's compiler and flags; say what was done.

    Raises :class:`NativeBuildError` when no compiler is found or the build fails.
    """
    compiler = find_compiler(environ)
    cflags = shlex.split(environ["CFLAGS"]) if environ.get("CFLAGS", "").strip() else None
    start = time.perf_counter()
    command = compile_library(root / "native", target, compiler, cflags)
    return f"built the pyxy C library {target} in {time.perf_counter() - start:.1f} s: {shlex.join(command)}"


def prepare_wheel(
    root: Path,
    version: str,
    build_data: dict[str, Any],
    environ: Mapping[str, str],
    info: Callable[[str], object],
    warn: Callable[[str], object],
) -> str | None:
    """The hook's work for one wheel build of ``root``; the temporary folder to remove afterwards, if any.

    ``version`` is hatchling's: ``"editable"`` builds into the checkout's
    package, ``"standard"`` into a temporary folder that ``build_data``'s
    ``force_include`` adds to the wheel. A failed build is one ``warn``
    and leaves ``build_data`` as it was (a pure-Python wheel).
    """
    if environ.get("PYXY_BUILD_NATIVE", "").strip() == "0":
        info("pyxy: PYXY_BUILD_NATIVE=0, the C library is not built")
        return None
    temporary = None if version == "editable" else tempfile.mkdtemp(prefix="pyxy-native-")
    target = root / "src" / PACKAGE_LIBRARY if temporary is None else Path(temporary) / "libpyxy.so"
    try:
        info(f"pyxy: {build_native(root, target, environ)}")
    except (NativeBuildError, OSError) as exc:
        warn(
            f"pyxy: the C library (the 'native' backend) is not built: {exc}. pyxy works without it (on the "
            f"numba backend); to add it, install a C compiler and reinstall, or run 'make -C native' in a checkout."
        )
        if temporary is not None:
            shutil.rmtree(temporary, ignore_errors=True)
        return None
    if temporary is not None:
        build_data["force_include"][str(target)] = PACKAGE_LIBRARY
        build_data["pure_python"] = False  # a platform wheel: it holds a compiled library
        build_data["infer_tag"] = True
    return temporary


class NativeBuildHook(BuildHookInterface):  # type: ignore[misc,valid-type,unused-ignore]
    """The wheel target's hook (``[tool.hatch.build.targets.wheel.hooks.custom]`` in pyproject.toml)."""

    PLUGIN_NAME = "custom"

    def initialize(self, version: str, build_data: dict[str, Any]) -> None:
        self._temporary: str | None = None
        if self.target_name == "wheel":
            self._temporary = prepare_wheel(
                Path(self.root), version, build_data, os.environ, self.app.display_info, self.app.display_warning
            )

    def finalize(self, version: str, build_data: dict[str, Any], artifact_path: str) -> None:
        temporary = getattr(self, "_temporary", None)
        if temporary is not None:
            shutil.rmtree(temporary, ignore_errors=True)
