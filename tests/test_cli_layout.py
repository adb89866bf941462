"""The command line's layout (:mod:`pyxy.cli`): a verb table loaded lazily, imports running one way only."""

from __future__ import annotations

import ast
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pyxy.cli import COMMANDS, VERBS, load_verb

SRC = Path(__file__).resolve().parents[1] / "src" / "pyxy"


def _modules_after(argv: list[str]) -> set[str]:
    """The modules imported by ``pyxy ARGV`` in a fresh interpreter."""
    code = (
        "import json, sys\n"
        "from pyxy.cli import main\n"
        f"code = main({argv!r})\n"
        "sys.stderr.write('\\nMODULES ' + json.dumps(sorted(sys.modules)) + '\\n')\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC.parent), *sys.path])}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    line = next(line for line in done.stderr.splitlines() if line.startswith("MODULES "))
    return set(json.loads(line.removeprefix("MODULES ")))


def test_help_imports_no_verb_module() -> None:
    modules = _modules_after(["--help"])
    verb_modules = {command.module for command in COMMANDS.values()}
    assert not verb_modules & modules, sorted(verb_modules & modules)
    assert not {"tty", "termios", "pyxy.cli.teach_firmware", "pyxy.cli.emulate_chirp"} & modules


def test_a_verb_imports_its_own_module_only() -> None:
    modules = _modules_after(["decode", "--help"])
    loaded = {command.module for command in COMMANDS.values()} & modules
    assert loaded == {"pyxy.cli.decode"}


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_table_entry_registers_its_verb(name: str) -> None:
    command = COMMANDS[name]
    module = importlib.import_module(command.module)
    assert module.__name__ == command.module
    verb = load_verb(name)
    assert VERBS[name] is verb
    assert verb.name == name
    assert verb.summary == command.summary
    assert verb.examples[0].startswith(f"pyxy {name}")


def test_every_verb_module_is_in_the_table() -> None:
    # A module with @verb(...) that the table does not name would never run.
    named = {command.module for command in COMMANDS.values()}
    for path in sorted((SRC / "cli").glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        decorated = [
            node
            for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "verb"
        ]
        if decorated:
            assert f"pyxy.cli.{path.stem}" in named, path.name


def test_the_library_never_imports_the_command_line() -> None:
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        relative = path.relative_to(SRC)
        if relative.parts[0] == "cli" or relative.name == "__main__.py":  # the CLI itself, and its `python -m` entry
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            if any(name == "pyxy.cli" or name.startswith("pyxy.cli.") for name in names):
                offenders.append(f"{relative}:{node.lineno}")
    assert not offenders


def test_an_unknown_verb_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    from pyxy.cli import main

    assert main(["no-such-verb"]) == 2
    assert "invalid choice: 'no-such-verb'" in capsys.readouterr().err
