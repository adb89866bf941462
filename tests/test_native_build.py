"""Building against the C kernel: the README's C example, mismatched builds, and the pip install's C build.

- The C example of the README's "Native C kernel" section is extracted as
  written, built with the README's own ``cc`` line against a fresh
  ``make -C native``, run, and its output compared with the README's.
- Built with other limits (``-DPYXY_*``, or the headers of ``native/include``
  instead of the library's ``build/include``), the same program must stop
  with its message and status 1 (``PYXY_CHECK_BUILD``), not overrun its state.
- ``hatch_build.py`` (the build hook of ``pip install``) builds a library
  ``pyxy.native`` loads, and without a compiler only warns.
- ``pyxy.native.library_path`` finds the package's library, or a newer one
  ``make`` built in the checkout.

The C builds need a C compiler (``cc``) and ``make``; they are skipped
without them.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from pyxy import native

ROOT = Path(__file__).resolve().parents[1]
NATIVE = ROOT / "native"
README = ROOT / "README.md"

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")
needs_make = pytest.mark.skipif(shutil.which("make") is None, reason="no make on PATH")


def _hatch_build() -> ModuleType:
    spec = importlib.util.spec_from_file_location("hatch_build", ROOT / "hatch_build.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


hatch_build = _hatch_build()


# --------------------------------------------------------------------------- the README's example


def readme_example() -> tuple[str, list[str], str]:
    """The C program, its ``cc`` command line and its output, as the README's "Native C kernel" section gives them."""
    text = README.read_text(encoding="utf-8")
    section = text[text.index("\n## Native C kernel\n") :]
    section = section[: section.index("\n## ", 1)]
    blocks = [(m.group(1), m.group(2)) for m in re.finditer(r"^```(\w*)\n(.*?)^```$", section, re.M | re.S)]
    programs = [i for i, (language, body) in enumerate(blocks) if language == "c" and "PYXY_CHECK_BUILD()" in body]
    assert len(programs) == 1, "the README has one C example that calls PYXY_CHECK_BUILD()"
    index = programs[0]
    language, commands = blocks[index + 1]
    assert language == "sh"
    cc_lines = [line for line in commands.splitlines() if line.startswith("cc ")]
    assert len(cc_lines) == 1, "the example's sh block has one cc line"
    language, output = blocks[index + 2]
    assert language == "text"
    return blocks[index][1], shlex.split(cc_lines[0]), output


@pytest.fixture(scope="module")
def checkout(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder laid out as the README's commands expect: ``native/build`` from ``make -C native``, ``track.c``."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc) on PATH")
    if shutil.which("make") is None:
        pytest.skip("no make on PATH (the README builds the library with make -C native)")
    root = tmp_path_factory.mktemp("checkout")
    build = root / "native" / "build"
    subprocess.run(["make", "-s", "-C", str(NATIVE), f"BUILD={build}"], check=True, capture_output=True)
    source, _, _ = readme_example()
    (root / "track.c").write_text(source, encoding="utf-8")
    return root


def build_and_run(root: Path, command: list[str], program: str = "track") -> subprocess.CompletedProcess[str]:
    built = subprocess.run(command, cwd=root, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    assert built.stderr == "", "the example compiles without a warning"
    return subprocess.run([str(root / program)], capture_output=True, text=True, timeout=60)


def test_readme_names_the_build_and_its_output() -> None:
    source, command, output = readme_example()
    assert command[0] == "cc"
    assert "-Inative/build/include" in command
    assert "native/build/libpyxy.a" in command
    assert not any(arg.startswith("-DPYXY_") for arg in command), "the library's limits come from its header"
    assert "PYXY_CHECK_BUILD()" in source
    assert output.startswith("signature 1 at ")


def test_readme_c_example_builds_and_runs_as_written(checkout: Path) -> None:
    _, command, output = readme_example()
    ran = build_and_run(checkout, command)
    assert (ran.returncode, ran.stderr) == (0, "")
    assert ran.stdout == output


MISMATCH = re.compile(
    r"pyxy.h and the library disagree: PYXY_MAX_WIDTH (\d+), sizeof\(pyxy_state\) (\d+) here; "
    r"(\d+), (\d+) in the library\n"
)


@pytest.mark.parametrize(
    ("change", "width"),
    [
        pytest.param(["-DPYXY_MAX_WIDTH=640"], 640, id="another width"),
        pytest.param(["-DPYXY_MAX_RUNS=100"], 8192, id="other runs"),
        pytest.param(["-DPYXY_MOMENTS=0"], 8192, id="no moments"),
        pytest.param(["-DPYXY_MAX_OPEN=64"], 8192, id="fewer open blobs"),
        pytest.param("source headers", 320, id="native/include (the issue's segfault)"),
    ],
)
def test_a_mismatched_build_is_an_error_not_a_crash(checkout: Path, change: Any, width: int) -> None:
    _, command, _ = readme_example()
    if change == "source headers":  # the headers for firmware: Pixy's 320 pixels, a 50,640-byte state on x86-64
        command = [f"-I{NATIVE / 'include'}" if arg == "-Inative/build/include" else arg for arg in command]
    else:
        command = [command[0], *change, *command[1:]]
    command[command.index("-o") + 1] = "mismatched"
    ran = build_and_run(checkout, command, "mismatched")
    assert ran.returncode == 1, f"exit status {ran.returncode} (negative: killed by a signal)"
    assert ran.stdout == ""
    match = MISMATCH.fullmatch(ran.stderr)
    assert match is not None, ran.stderr
    here_width, here_state, library_width, library_state = map(int, match.groups())
    assert (here_width, library_width) == (width, 8192)
    assert here_state < library_state


def test_readme_quotes_the_mismatch_message() -> None:
    text = README.read_text(encoding="utf-8")
    quoted = re.search(r"prints `(pyxy.h and the library disagree: [^`]+)`", text)
    assert quoted is not None
    assert MISMATCH.fullmatch(" ".join(quoted.group(1).split()) + "\n")


@needs_cc
@needs_make
def test_a_library_built_with_other_limits_has_a_matching_header(tmp_path: Path) -> None:
    """make HOST_MAX_WIDTH=640 rebuilds the library and its header: the README's example still just works."""
    build = tmp_path / "native" / "build"
    for width in (8192, 640):
        made = subprocess.run(
            ["make", "-C", str(NATIVE), f"BUILD={build}", f"HOST_MAX_WIDTH={width}", "HOST_ARCH=", "HOST_OPT=-O1"],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
        assert f"wrote {build}/include/pyxy_config.h" in made.stdout
        assert "pyxy_blobs.c" in made.stdout, "the objects are rebuilt for the new limits"
    header = (build / "include" / "pyxy_config.h").read_text()
    assert "#define PYXY_MAX_WIDTH 640\n" in header
    assert (build / "include" / "pyxy.h").read_bytes() == (NATIVE / "include" / "pyxy.h").read_bytes()
    again = subprocess.run(
        ["make", "-C", str(NATIVE), f"BUILD={build}", "HOST_MAX_WIDTH=640", "HOST_ARCH=", "HOST_OPT=-O1"],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    assert "wrote" not in again.stdout
    assert "cc " not in again.stdout, "nothing is rebuilt when the limits stay the same"
    source, command, output = readme_example()
    (tmp_path / "track.c").write_text(source, encoding="utf-8")
    ran = build_and_run(tmp_path, command)
    assert (ran.returncode, ran.stderr, ran.stdout) == (0, "", output)


# --------------------------------------------------------------------------- the pip install's C build


def run_python(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    environ = {k: v for k, v in os.environ.items() if k not in ("PYXY_BACKEND", native.LIBRARY_ENV)}
    environ.update(env)
    return subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True, text=True, timeout=120)


def test_the_hook_compiles_the_makefile_s_sources_with_its_limits() -> None:
    settings = hatch_build.makefile_settings(NATIVE / "Makefile")
    assert sorted(settings["SOURCES"].split()) == sorted(f"src/{p.name}" for p in (NATIVE / "src").glob("*.c"))
    assert settings["HOST_MAX_WIDTH"] == "8192"
    assert settings["HOST_CHUNK"] == "512"


def test_the_hook_names_a_bad_makefile(tmp_path: Path) -> None:
    (tmp_path / "Makefile").write_text("SOURCES = a.c\nHOST_MAX_WIDTH ?= wide\nHOST_CHUNK = 1\n")
    with pytest.raises(hatch_build.NativeBuildError, match="HOST_MAX_WIDTH must be a number, got 'wide'"):
        hatch_build.makefile_settings(tmp_path / "Makefile")
    (tmp_path / "Makefile").write_text("SOURCES = a.c\n")
    with pytest.raises(hatch_build.NativeBuildError, match="does not set HOST_MAX_WIDTH"):
        hatch_build.makefile_settings(tmp_path / "Makefile")


@pytest.mark.skipif(os.name != "posix", reason="the stand-in compiler is a shell script")
def test_the_hook_finds_the_compiler_cc_names(tmp_path: Path) -> None:
    fake = tmp_path / "mycc"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    path = str(tmp_path)
    assert hatch_build.find_compiler({"CC": "mycc -m64", "PATH": path}) == [str(fake), "-m64"]
    with pytest.raises(hatch_build.NativeBuildError, match="CC='no-such-cc' is not a program on PATH"):
        hatch_build.find_compiler({"CC": "no-such-cc", "PATH": path})
    with pytest.raises(hatch_build.NativeBuildError, match="no C compiler found"):
        hatch_build.find_compiler({"PATH": path})


def test_without_a_compiler_the_wheel_is_pure_python_with_a_warning(tmp_path: Path) -> None:
    build_data: dict[str, Any] = {"force_include": {}, "pure_python": True, "infer_tag": False}
    infos: list[str] = []
    warnings: list[str] = []
    environ = {"CC": str(tmp_path / "missing-cc"), "PATH": str(tmp_path)}
    for version in ("standard", "editable"):
        temporary = hatch_build.prepare_wheel(ROOT, version, build_data, environ, infos.append, warnings.append)
        assert temporary is None
    assert build_data == {"force_include": {}, "pure_python": True, "infer_tag": False}
    assert len(warnings) == 2
    assert "the C library (the 'native' backend) is not built: CC=" in warnings[0]
    assert "install a C compiler and reinstall" in warnings[0]
    assert hatch_build.prepare_wheel(ROOT, "standard", build_data, {"PYXY_BUILD_NATIVE": "0"}, infos.append,
                                     warnings.append) is None  # fmt: skip
    assert infos == ["pyxy: PYXY_BUILD_NATIVE=0, the C library is not built"]
    assert len(warnings) == 2


@needs_cc
def test_the_hook_builds_a_library_pyxy_native_loads(tmp_path: Path) -> None:
    # A checkout of its own (native/ as a link), so the editable build writes into tmp_path, not this checkout.
    (tmp_path / "native").symlink_to(NATIVE)
    build_data: dict[str, Any] = {"force_include": {}, "pure_python": True, "infer_tag": False}
    infos: list[str] = []
    environ = {"PATH": os.environ.get("PATH", ""), "CFLAGS": "-O1"}
    temporary = hatch_build.prepare_wheel(tmp_path, "standard", build_data, environ, infos.append, pytest.fail)
    assert temporary is not None
    try:
        ((built, destination),) = build_data["force_include"].items()
        assert destination == "pyxy/_native/libpyxy.so"
        assert (build_data["pure_python"], build_data["infer_tag"]) == (False, True)
        assert infos[0].startswith(f"pyxy: built the pyxy C library {built} in ")
        probe = (
            "from pyxy import native; print(native.library_path(), native.max_width(), native.load().pyxy_max_open())"
        )
        out = run_python(probe, PYXY_NATIVE_LIB=built)
        assert out.stdout.split() == [built, "8192", "16384"], out.stderr
    finally:
        shutil.rmtree(temporary)
    assert hatch_build.prepare_wheel(tmp_path, "editable", build_data, environ, infos.append, pytest.fail) is None
    assert (tmp_path / "src" / "pyxy" / "_native" / "libpyxy.so").is_file()
    assert not list((tmp_path / "src" / "pyxy" / "_native").glob(".*.tmp")), "no partial file is left"


@pytest.mark.skipif(os.name != "posix", reason="the stand-in compiler is a shell script")
def test_a_failing_compiler_is_named_with_its_message(tmp_path: Path) -> None:
    fake = tmp_path / "badcc"
    fake.write_text("#!/bin/sh\necho 'badcc: cannot compile today' >&2\nexit 3\n")
    fake.chmod(0o755)
    with pytest.raises(hatch_build.NativeBuildError, match=r"exit status 3\): badcc: cannot compile today"):
        hatch_build.build_native(ROOT, tmp_path / "libpyxy.so", {"CC": str(fake), "PATH": ""})
    assert list(tmp_path.iterdir()) == [fake], "no library and no partial file"


# --------------------------------------------------------------------------- where pyxy.native looks


def test_library_path_prefers_the_package_s_then_a_newer_checkout_build(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    package, checkout = tmp_path / "package.so", tmp_path / "checkout.so"
    monkeypatch.setattr(native, "PACKAGE_LIBRARY", package)
    monkeypatch.setattr(native, "CHECKOUT_LIBRARY", checkout)
    monkeypatch.delenv(native.LIBRARY_ENV, raising=False)
    assert native.library_path() == package  # neither: the package's, for the message
    checkout.write_bytes(b"")
    assert native.library_path() == checkout  # make -C native only
    package.write_bytes(b"")
    os.utime(package, (1000, 1000))
    os.utime(checkout, (1000, 1000))
    assert native.library_path() == package  # both, built together: pip install's
    os.utime(checkout, (2000, 2000))
    assert native.library_path() == checkout  # make ran after the install: the new C code
    os.utime(package, (3000, 3000))
    assert native.library_path() == package
    monkeypatch.setenv(native.LIBRARY_ENV, str(tmp_path / "mine.so"))
    assert native.library_path() == tmp_path / "mine.so"


def test_without_a_library_the_error_names_both_places_and_how_to_build() -> None:
    probe = (
        "from pathlib import Path\nfrom pyxy import native\n"
        "native.PACKAGE_LIBRARY = Path('/nonexistent/p.so'); native.CHECKOUT_LIBRARY = Path('/nonexistent/c.so')\n"
        "try:\n    native.load()\nexcept native.NativeLibraryError as exc:\n    print(exc)\n"
    )
    out = run_python(probe).stdout
    assert "neither /nonexistent/p.so nor /nonexistent/c.so exists" in out
    assert "C compiler" in out
