"""The shared argument checks in pyxy._validate, and a guard that the package uses them.

The helpers are tested on the values that slip through hand-written checks:
bools (an ``int`` subclass), numpy scalars, NaN, infinity, integers too large
for a float. The guard scans the package's source for ``isinstance`` tests on
``bool`` outside ``_validate.py``: a new one is either an argument check, which
belongs in ``_validate``, or a type dispatch, which goes in ``DISPATCH`` with
the reason.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pyxy
from pyxy._validate import MAX_INT, check_bool, check_choice, check_int, check_ints, check_real
from pyxy.errors import ParameterError, ParameterTypeError, ProtocolError, PyxyError

# ---------------------------------------------------------------- check_real


@pytest.mark.parametrize("value", [0, 0.5, 1, np.float32(0.25), np.int16(1), np.float64(0.0)])
def test_check_real_accepts_numbers_in_range_as_float(value: object) -> None:
    result = check_real(value, "gain", minimum=0, maximum=1)
    assert type(result) is float
    assert result == float(value)  # type: ignore[arg-type]


@pytest.mark.parametrize("value", [True, np.True_, "1", None, [1.0], 1j])
def test_check_real_refuses_non_numbers_with_a_type_error(value: object) -> None:
    with pytest.raises(ParameterTypeError, match=r"^gain must be a number in \[0, 1\], got "):
        check_real(value, "gain", minimum=0, maximum=1)


@pytest.mark.parametrize(
    ("kwargs", "value", "message"),
    [
        ({"minimum": 0, "maximum": 1}, -0.5, r"gain must be a finite number in \[0, 1\], got -0\.5"),
        ({"minimum": 0, "maximum": 1}, 2, r"gain must be a finite number in \[0, 1\], got 2"),
        ({"positive": True}, 0, r"gain must be a finite number > 0, got 0"),
        ({"positive": True, "maximum": 11}, 12.0, r"gain must be a finite number in \(0, 11\], got 12\.0"),
        ({"minimum": 0}, -1, r"gain must be a finite number >= 0, got -1"),
        ({"maximum": 3}, 4, r"gain must be a finite number <= 3, got 4"),
        ({}, math.nan, r"gain must be a finite number, got nan"),
        ({}, math.inf, r"gain must be a finite number, got inf"),
        ({"minimum": 0, "finite": False}, math.nan, r"gain must be a number >= 0, got nan"),
        ({"maximum": 1e300}, 10**400, r"gain must be a finite number <= 1e\+300, got 1000"),
    ],
)
def test_check_real_names_the_argument_and_the_bounds(kwargs: dict[str, Any], value: object, message: str) -> None:
    with pytest.raises(ParameterError, match=message) as info:
        check_real(value, "gain", **kwargs)
    assert not isinstance(info.value, TypeError)


def test_check_real_infinity_nan_and_none_when_asked() -> None:
    assert check_real(math.inf, "timeout", positive=True, finite=False) == math.inf
    assert math.isnan(check_real(math.nan, "Float.value", finite=False, allow_nan=True))
    assert check_real(None, "max_distance", positive=True, allow_none=True) is None
    with pytest.raises(ParameterTypeError, match="a number or None"):
        check_real("x", "max_distance", allow_none=True)
    with pytest.raises(ParameterError):
        check_real(None, "max_distance")


def test_check_real_huge_integers_are_out_of_range_not_overflow() -> None:
    with pytest.raises(ParameterError, match="range"):
        check_real(-(10**400), "range", positive=True)
    with pytest.raises(ParameterError, match="range"):
        check_real(10**400, "range", positive=True, maximum=100)


# ---------------------------------------------------------------- check_choice


def test_check_choice_returns_the_choice() -> None:
    assert check_choice("only", "color_codes", ("disabled", "enabled", "only")) == "only"


def test_check_choice_lists_the_choices() -> None:
    with pytest.raises(ParameterError, match=r"^mode must be one of 'a', 'b', got 'c'$") as info:
        check_choice("c", "mode", ("a", "b"))
    assert not isinstance(info.value, TypeError)
    with pytest.raises(ParameterTypeError, match=r"^mode must be one of 'a', 'b', got int 1$"):
        check_choice(1, "mode", ("a", "b"))


# ---------------------------------------------------------------- check_bool, check_int, check_ints


@pytest.mark.parametrize("value", [True, False, np.True_, np.False_])
def test_check_bool_accepts_bools(value: object) -> None:
    assert check_bool(value, "orientation") is bool(value)


@pytest.mark.parametrize("value", [0, 1, "yes", None, np.int8(1), 1.0])
def test_check_bool_refuses_other_values(value: object) -> None:
    with pytest.raises(ParameterTypeError, match=r"^orientation must be True or False, got "):
        check_bool(value, "orientation")


def test_check_bool_numeric_takes_zero_and_one_only() -> None:
    assert check_bool(np.uint8(1), "delayed_turn", numeric=True) is True
    assert check_bool(0, "delayed_turn", numeric=True) is False
    with pytest.raises(ParameterTypeError, match=r"True or False \(or 0 or 1\), got int 2"):
        check_bool(2, "delayed_turn", numeric=True)


def test_check_int_and_check_bool_raise_the_modules_own_error() -> None:
    with pytest.raises(ProtocolError, match=r"Call\.proc must be in -32768\.\.32767, got 40000"):
        check_int(40000, "Call.proc", minimum=-0x8000, maximum=0x7FFF, error=ProtocolError)
    with pytest.raises(ProtocolError, match="must be an integer"):
        check_int(True, "Call.proc", minimum=0, error=ProtocolError)
    with pytest.raises(pyxy.SignatureError, match="color_code must be True or False"):
        check_bool(1, "color_code", error=pyxy.SignatureError)
    with pytest.raises(ProtocolError, match=r"Float\.value must be a number"):
        check_real("1", "Float.value", error=ProtocolError)


def test_check_int_default_maximum_is_what_every_kernel_holds() -> None:
    assert check_int(MAX_INT, "min_area", minimum=0) == MAX_INT
    with pytest.raises(ParameterError, match=r"min_area must be in 0\.\.2147483647"):
        check_int(2**63, "min_area", minimum=0)


def test_check_ints_names_each_part() -> None:
    assert check_ints(np.array([1, 2]), "point", length=2, minimum=0, parts=("x", "y")) == (1, 2)
    with pytest.raises(ParameterTypeError, match=r"^point y must be an integer"):
        check_ints((1, 2.0), "point", length=2, minimum=0, parts=("x", "y"))
    with pytest.raises(ParameterError, match=r"^size\[1\] must be in 1\.\.9, got 10$"):
        check_ints([1, 10], "size", length=2, minimum=1, maximum=9)
    for bad in ("12", {1, 2}, (1, 2, 3), 5):
        with pytest.raises(ParameterError, match="must be a sequence of 2 integers"):
            check_ints(bad, "size", length=2, minimum=0)


def test_every_check_error_is_a_pyxy_error_and_a_builtin() -> None:
    for call in (
        lambda: check_real("x", "a"),
        lambda: check_real(-1, "a", minimum=0),
        lambda: check_choice(0, "a", ("b",)),
        lambda: check_bool(0, "a"),
    ):
        with pytest.raises(PyxyError) as info:
            call()
        assert isinstance(info.value, ValueError)


# ---------------------------------------------------------------- the guard

SOURCE = Path(pyxy.__file__).parent

#: isinstance tests on bool that dispatch on a value's type rather than check
#: an argument, as (path in the package, text on the line, why it stays).
DISPATCH = [
    (
        "images.py",
        "isinstance(source, (bool, np.bool_))",
        "frames(source): a path or a camera index; a bool is neither (True would open camera 1)",
    ),
    (
        "firmware/signature.py",
        "isinstance(ranges, (int, float, np.integer, np.floating)) and not isinstance(ranges, bool)",
        "Params.signature_ranges: one number for all seven slots, or a sequence; each goes through check_real",
    ),
    (
        "blocks.py",
        "isinstance(i, bool) or not isinstance(i, (int, np.integer))",
        "Blocks[i]: an int or a slice, with the sequence protocol's plain TypeError",
    ),
    (
        "studio/server.py",
        "isinstance(ident, (int, str)) or isinstance(ident, bool)",
        "a page message's id is echoed back when it is an int or a str and dropped otherwise; nothing is refused",
    ),
]

_BOOL_TEST = re.compile(r"isinstance\([^\n]*\b(?:bool|np\.bool_)\b")


def test_no_hand_written_bool_checks_outside_validate() -> None:
    found = []
    for path in sorted(SOURCE.rglob("*.py")):
        relative = path.relative_to(SOURCE).as_posix()
        if relative == "_validate.py":
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if not _BOOL_TEST.search(line):
                continue
            if any(relative == where and text in line for where, text, _ in DISPATCH):
                continue
            found.append(f"{relative}:{number}: {line.strip()}")
    assert not found, (
        "hand-written bool checks: use pyxy._validate (check_bool, check_int, check_real, ...), "
        "or list a type dispatch in DISPATCH with its reason:\n" + "\n".join(found)
    )


def test_the_dispatch_allowlist_is_current() -> None:
    for where, text, reason in DISPATCH:
        assert reason
        assert text in (SOURCE / where).read_text(encoding="utf-8"), f"{where} no longer has {text!r}: drop it"
