"""Soak the file paths of pyxy: the atomic writer, signature files and ``.prm`` files.

The long versions of ``tests/test_robustness_files.py`` (issue 15, "Files").
Run ``python benchmarks/soak_files.py`` (about two minutes with the
defaults); ``--help`` lists the options. Each part prints one row; the
script exits 1 if any invariant broke.

Data flow::

    kills     a child process saves a 2 MB file in a loop (write_atomic);
              SIGKILL at a random moment -> temporaries left? -> one save
              here -> temporaries left after it (must be 0), target whole
              (one of the payloads, never a mix)
    writers   three processes save one file --saves times each: a save that
              fails (its temporary taken by another's cleanup) must be 0
    umask     under umask 077: a file created after every C call of 20 saves
              (a profile hook), then a thread saving new files in a loop while
              this one creates files -> files with group or world bits (must be 0)
    sigfiles  a valid signature file with 1-4 byte flips, insertions and
              deletions, or with a long integer or deep nesting inserted, plus
              random JSON values in every field -> SignatureSet.load -> a set, a SignatureError, or
              anything else (must be 0)
    prmfiles  the same mutations of a .prm file -> parse_prm (warnings as
              errors) -> a PrmFile, a PrmError, or anything else (must be 0)
    labels    random text over all of Unicode, surrogates and controls
              included -> format_prm -> refused with a PrmError naming the
              slot, or parse_prm gives the label back (mismatches must be 0)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
import warnings
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pyxy import SignatureError, SignatureSet
from pyxy._atomic import write_atomic
from pyxy.errors import PrmError
from pyxy.firmware import FirmwareSignature
from pyxy.firmware.prm import format_prm, parse_prm

SIZE = 2 * 1024 * 1024
_CHILD = textwrap.dedent(
    """
    import sys
    from pyxy._atomic import write_atomic
    size, n = int(sys.argv[2]), 0
    print("ready", flush=True)
    while True:
        n += 1
        write_atomic(sys.argv[1], bytes([n % 251]) * size)
    """
)

_WRITER = textwrap.dedent(
    """
    import sys
    from pyxy._atomic import write_atomic
    data, failed = bytes([int(sys.argv[3])]) * 100_000, 0
    for _ in range(int(sys.argv[2])):
        try:
            write_atomic(sys.argv[1], data)
        except OSError as exc:
            failed += 1
            print(repr(exc), file=sys.stderr)
    print(failed)
    """
)

VALID_SIGNATURES = (
    b'{"format": "pyxy-signatures", "version": 1, "signatures": [\n'
    b'  {"slot": 1, "label": "ball", "hue": [4, 18], "saturation": [150, 255], "value": [0, 255], '
    b'"range": 1.5, "color_code": false, "enabled": true},\n'
    b'  {"slot": 3, "hue": [240, 3], "saturation": [170, 255]}\n]}\n'
)
VALID_PRM = format_prm(
    {1: FirmwareSignature(10351, 12371, 11360, -3883, -2867, -3374, rgb=0xDC5D37)}, labels={1: "suit & <red>"}
).encode()
FIELDS = ["slot", "label", "hue", "saturation", "value", "range", "color_code", "enabled"]


def temporaries(folder: Path, name: str) -> list[str]:
    return [f for f in os.listdir(folder) if f.startswith(f".{name}.") and f.endswith(".tmp")]


def mutate(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        at = rng.randrange(len(out) + 1)
        kind = rng.choice(("flip", "insert", "delete"))
        if kind == "flip" and at < len(out):
            out[at] ^= rng.randint(1, 255)
        elif kind == "insert":
            out[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 3)))
        else:
            del out[at : at + rng.randint(1, 3)]
    return bytes(out)


def random_json(rng: random.Random, depth: int = 0) -> Any:
    pick = rng.randrange(9 if depth < 3 else 6)
    if pick == 0:
        return None
    if pick == 1:
        return rng.random() < 0.5
    if pick == 2:
        return rng.choice([0, 1, 7, 255, 256, -1, 2**63, 10**29])
    if pick == 3:
        return rng.choice([0.5, 1e308, -0.0, float("nan"), float("inf")])
    if pick == 4:
        return "".join(chr(rng.randrange(0x20, 0x3000)) for _ in range(rng.randrange(6)))
    if pick == 5:
        return rng.choice(["ball", "", "x" * 1000])
    if pick in (6, 7):
        return [random_json(rng, depth + 1) for _ in range(rng.randrange(4))]
    return {rng.choice(FIELDS): random_json(rng, depth + 1) for _ in range(rng.randrange(4))}


def random_label(rng: random.Random) -> str:
    def char() -> str:
        kind = rng.randrange(4)
        if kind == 0:
            return chr(rng.randrange(0x20))  # controls
        if kind == 1:
            return chr(rng.choice([0xD800, 0xDBFF, 0xDC00, 0xDFFF, 0xFFFE, 0xFFFF, 0xFFFD, 0x85, 0x2028]))
        return chr(rng.randrange(0x110000))

    return "".join(char() for _ in range(rng.randrange(1, 10)))


# ---------------------------------------------------------------- parts


def soak_kills(kills: int, rng: random.Random, folder: Path) -> tuple[dict[str, int], bool]:
    target = folder / "big.bin"
    payloads = {bytes([n]) * SIZE for n in range(251)}
    counts = Counter(kills=0, left_by_kill=0, left_after_save=0, torn_targets=0)
    seen: set[str] = set()
    for _ in range(kills):
        child = subprocess.Popen([sys.executable, "-c", _CHILD, str(target), str(SIZE)], stdout=subprocess.PIPE)
        assert child.stdout is not None
        child.stdout.readline()
        time.sleep(rng.uniform(0.0, 0.3))
        child.send_signal(signal.SIGKILL)
        child.wait()
        child.stdout.close()
        counts["kills"] += 1
        if target.exists() and target.read_bytes() not in payloads:
            counts["torn_targets"] += 1
        seen.update(temporaries(folder, target.name))
        write_atomic(target, bytes([rng.randrange(251)]) * SIZE)
        left = temporaries(folder, target.name)
        counts["left_after_save"] = max(counts["left_after_save"], len(left))
    # left_by_kill: distinct temporaries seen after the kills; left_after_save: the most seen after a save.
    counts["left_by_kill"] = len(seen)
    return dict(counts), counts["left_after_save"] == 0 and counts["torn_targets"] == 0


def soak_writers(saves: int, rng: random.Random, folder: Path) -> tuple[dict[str, int], bool]:
    target = folder / "shared.json"
    children = [
        subprocess.Popen(
            [sys.executable, "-c", _WRITER, str(target), str(saves), str(n)], stdout=subprocess.PIPE, text=True
        )
        for n in (1, 2, 3)
    ]
    failed = sum(int(child.communicate()[0]) for child in children)
    whole = target.read_bytes() in {bytes([n]) * 100_000 for n in (1, 2, 3)}
    left = len(temporaries(folder, target.name))
    figures = {"processes": 3, "saves": 3 * saves, "failed_saves": failed, "target_whole": int(whole), "left": left}
    return figures, failed == left == 0 and whole


def soak_umask(creations: int, rng: random.Random, folder: Path) -> tuple[dict[str, int], bool]:
    stop = threading.Event()
    saves = 0

    def saver() -> None:
        nonlocal saves
        while not stop.is_set():
            path = folder / f"saved{saves % 16}.json"
            write_atomic(path, b"x")
            path.unlink()
            saves += 1

    # First the deterministic probe: after every C call a save makes, a file created
    # there shows the process umask as another thread would see it at that moment.
    moments = wide_moments = 0

    def probe(frame: Any, event: str, arg: Any) -> None:
        nonlocal moments, wide_moments
        if event == "c_return":
            fd = os.open(folder / "probe", os.O_CREAT | os.O_WRONLY, 0o666)
            os.close(fd)
            moments += 1
            wide_moments += stat.S_IMODE(os.stat(folder / "probe").st_mode) & 0o077 != 0
            os.unlink(folder / "probe")

    old_umask = os.umask(0o077)
    try:
        for i in range(20):
            sys.setprofile(probe)
            try:
                write_atomic(folder / f"probed{i % 2}.json", b"x")  # new files and replacements
            finally:
                sys.setprofile(None)
    finally:
        os.umask(old_umask)

    old_umask, old_interval = os.umask(0o077), sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    thread = threading.Thread(target=saver)
    thread.start()
    wide = 0
    try:
        for i in range(creations):
            path = folder / f"created{i % 64}"
            fd = os.open(path, os.O_CREAT | os.O_WRONLY, 0o666)
            os.close(fd)
            wide += stat.S_IMODE(os.stat(path).st_mode) & 0o077 != 0
            path.unlink()
    finally:
        stop.set()
        thread.join()
        sys.setswitchinterval(old_interval)
        os.umask(old_umask)
    figures = {
        "probed_moments": moments,
        "wide_moments": wide_moments,
        "files_created": creations,
        "saves_meanwhile": saves,
        "wide_files": wide,
    }
    return figures, wide == wide_moments == 0


def _outcomes(n: int, make: Callable[[], bytes], check: Callable[[bytes], str]) -> tuple[dict[str, int], bool]:
    counts: Counter[str] = Counter()
    first_other = ""
    for _ in range(n):
        data = make()
        try:
            counts[check(data)] += 1
        except Exception as exc:
            counts["other"] += 1
            first_other = first_other or f"{type(exc).__name__}: {str(exc)[:80]} from {data[:60]!r}"
    if first_other:
        print(f"  first unexpected error: {first_other}", file=sys.stderr)
    return dict(counts), counts["other"] == 0


def soak_signature_files(n: int, rng: random.Random, folder: Path) -> tuple[dict[str, int], bool]:
    path = folder / "sigs.json"

    def make() -> bytes:
        pick = rng.random()
        if pick < 0.05:  # the hostile values: long integers, deep nesting, anywhere in the file
            data = bytearray(VALID_SIGNATURES)
            at = rng.randrange(len(data) + 1)
            data[at:at] = rng.choice([b"1" * rng.randint(31, 6000), b"[" * rng.randint(500, 100_000)])
            return bytes(data)
        if pick < 0.5:
            return mutate(VALID_SIGNATURES, rng)
        entries = [{rng.choice(FIELDS): random_json(rng) for _ in range(rng.randrange(9))} for _ in range(3)]
        for entry in entries:
            entry.setdefault("slot", rng.randint(1, 7))
        obj = {"format": "pyxy-signatures", "version": 1, "signatures": entries}
        return json.dumps(obj).encode()

    def check(data: bytes) -> str:
        path.write_bytes(data)
        try:
            SignatureSet.load(path)
        except SignatureError:
            return "SignatureError"
        return "loaded"

    return _outcomes(n, make, check)


def soak_prm_files(n: int, rng: random.Random, folder: Path) -> tuple[dict[str, int], bool]:
    def check(data: bytes) -> str:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                parse_prm(data)
            except PrmError:
                return "PrmError"
        return "parsed"

    return _outcomes(n, lambda: mutate(VALID_PRM, rng), check)


def soak_labels(n: int, rng: random.Random, folder: Path) -> tuple[dict[str, int], bool]:
    counts: Counter[str] = Counter()
    for _ in range(n):
        label = random_label(rng)
        slot = rng.randint(1, 7)
        try:
            text = format_prm({}, labels={slot: label})
        except PrmError as exc:
            counts["refused" if exc.key == f"Signature label {slot}" else "refused_wrong_key"] += 1
            continue
        except Exception:
            counts["other"] += 1
            continue
        try:
            same = parse_prm(text.encode("utf-8")).labels[slot - 1] == label
        except Exception:
            same = False
        counts["round_trips" if same else "mismatches"] += 1
    ok = counts["other"] == counts["mismatches"] == counts["refused_wrong_key"] == 0
    return dict(counts), ok


PARTS = {
    "kills": soak_kills,
    "writers": soak_writers,
    "umask": soak_umask,
    "sigfiles": soak_signature_files,
    "prmfiles": soak_prm_files,
    "labels": soak_labels,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--kills", type=int, default=60, help="SIGKILLs of a saving child (default 60)")
    parser.add_argument("--saves", type=int, default=2000, help="saves of one file by each of 3 processes (2000)")
    parser.add_argument("--creations", type=int, default=100_000, help="files created under umask 077 (100000)")
    parser.add_argument("--sigfiles", type=int, default=10_000, help="mutated or random signature files (10000)")
    parser.add_argument("--prmfiles", type=int, default=30_000, help="mutated .prm files (30000)")
    parser.add_argument("--labels", type=int, default=100_000, help="random labels written and read (100000)")
    parser.add_argument("--seed", type=int, default=15)
    parser.add_argument("--only", choices=sorted(PARTS), action="append", help="run only these parts")
    args = parser.parse_args(argv)
    sizes = {
        "kills": args.kills,
        "writers": args.saves,
        "umask": args.creations,
        "sigfiles": args.sigfiles,
        "prmfiles": args.prmfiles,
        "labels": args.labels,
    }
    print(f"# soak_files: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print("| part | n | seconds | figures | invariant |")
    print("|---|---:|---:|---|---|")
    all_ok = True
    for name, run in PARTS.items():
        if args.only and name not in args.only:
            continue
        rng = random.Random(f"{args.seed}-{name}")
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            figures, ok = run(sizes[name], rng, Path(folder))
            seconds = time.perf_counter() - start
        all_ok &= ok
        shown = ", ".join(f"{key} {value}" for key, value in figures.items())
        print(f"| {name} | {sizes[name]} | {seconds:.1f} | {shown} | {'held' if ok else 'BROKEN'} |", flush=True)
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
