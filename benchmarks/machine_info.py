"""What every benchmark reports about the machine it ran on.

Data flow::

    /proc/cpuinfo, sysfs caches, os, platform, the libraries' versions, git
        --describe(script, **extra)--> one "machine" record (a dict; the
        first JSON line of a benchmark's ``--json`` output)
        --summary(record)--> the "Machine: ..." line above a table

A figure without its machine means little here: the project's VM drifts
by up to 2x in speed from minute to minute, so every record also carries
the load average at the start and the command that produced it.

The benchmarks are scripts run from the repository (``python
benchmarks/bench_x.py``), whose own folder is first on ``sys.path``, so
they import this module by its bare name.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent


def _cpuinfo() -> list[str]:
    """The lines of ``/proc/cpuinfo`` (Linux), or none."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            return fh.read().splitlines()
    except OSError:
        return []


def cpu_model(cpuinfo: list[str] | None = None) -> str:
    """The CPU's model name from ``/proc/cpuinfo`` (Linux), else what :mod:`platform` knows."""
    for line in _cpuinfo() if cpuinfo is None else cpuinfo:
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def virtual_machine(cpuinfo: list[str] | None = None) -> bool:
    """Whether the CPU flags say a hypervisor runs this machine (Linux only; else False)."""
    lines = _cpuinfo() if cpuinfo is None else cpuinfo
    return any(line.startswith("flags") and " hypervisor" in line for line in lines)


def cache_sizes() -> str:
    """``"L1d 32K, L2 512K, L3 16384K (shared by 2)"`` from sysfs, or ``""``."""
    parts = []
    base = Path("/sys/devices/system/cpu/cpu0/cache")
    try:
        for index in sorted(base.glob("index*")):
            level = (index / "level").read_text().strip()
            kind = (index / "type").read_text().strip()
            if kind == "Instruction":
                continue
            size = (index / "size").read_text().strip()
            name = f"L{level}" + ("d" if kind == "Data" else "")
            shared = (index / "shared_cpu_list").read_text().strip()
            n_shared = 0
            for item in shared.split(","):
                a, _, b = item.partition("-")
                n_shared += int(b or a) - int(a) + 1
            parts.append(f"{name} {size}" + (f" (shared by {n_shared})" if n_shared > 1 else ""))
    except (OSError, ValueError):
        return ""
    return ", ".join(parts)


def usable_cores() -> int | None:
    """Cores this process may run on (``taskset`` narrows them), or all of them off Linux."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count()


def load_average() -> float | None:
    """The 1-minute load average (what else was running), or None where the system has none."""
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def git_commit() -> str:
    """``git describe --always --dirty`` of the repository, or ``""`` outside a checkout."""
    try:
        return subprocess.run(
            ["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def describe(script: str, **extra: Any) -> dict[str, Any]:
    """The "machine" record of a run of ``benchmarks/<script>``, with ``extra`` keys appended.

    Keys: type ("machine"), cpu, virtual_machine, cores, usable_cores,
    caches, system, python, numpy, numba, opencv, pyxy, git, load_average
    (at the start), command (as typed from the repository's top level).
    """
    import cv2
    import numba
    import numpy as np

    import pyxy

    cpuinfo = _cpuinfo()
    return {
        "type": "machine",
        "cpu": cpu_model(cpuinfo),
        "virtual_machine": virtual_machine(cpuinfo),
        "cores": os.cpu_count(),
        "usable_cores": usable_cores(),
        "caches": cache_sizes(),
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "opencv": cv2.__version__,
        "pyxy": pyxy.__version__,
        "git": git_commit(),
        "load_average": load_average(),
        "command": " ".join(["python", f"benchmarks/{script}", *sys.argv[1:]]),
        **extra,
    }


def summary(info: dict[str, Any]) -> str:
    """One line for the top of a table: the CPU, its cores, the versions and the load average."""
    vm = " (virtual machine)" if info["virtual_machine"] else ""
    cores = f"{info['cores']} cores"
    if info["usable_cores"] != info["cores"]:
        cores += f" ({info['usable_cores']} usable)"
    load = "unknown" if info["load_average"] is None else f"{info['load_average']:.2f}"
    git = f" (git {info['git']})" if info["git"] else ""
    return (
        f"{info['cpu']}{vm}, {cores}, {info['system']}; Python {info['python']}, numpy {info['numpy']}, "
        f"numba {info['numba']}, OpenCV {info['opencv']}, pyxy {info['pyxy']}{git}; "
        f"load average {load} at the start"
    )
