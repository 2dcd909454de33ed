"""Bad input raises a clear Python exception carrying the Rust message; nothing crashes the
interpreter (the last test runs every bad call in a child interpreter and checks its exit)."""

import subprocess
import sys

import numpy as np
import pytest

import hsv
from conftest import DATA

T2 = hsv.Table([[0.0, 1.0, 2.0], [0.0, 1.0]], np.arange(6.0).reshape(3, 2), names=["mach", "alpha_deg"], name="cl")
V = hsv.Vehicle.winged_cone()
X7 = np.array([20_909_723.0 + 60_000.0, 0.3, 0.5, 6000.0, 500.0, -100.0, 8000.0])
U7 = np.array([1.0, 0.0, 0.05])
X9 = np.array([20_909_723.0 + 60_000.0, 0.3, 0.5, 6000.0, 500.0, -100.0, 0.07, 0.0, 8000.0])
U9 = np.array([1.0, 0.0, 0.0, 0.0])

BAD_CALLS = [
    # tables: construction
    (ValueError, r"axis `x0`: value 1 at index 2 does not exceed the previous value 2", lambda: hsv.Table([[0, 2, 1]], [1, 2, 3])),
    (ValueError, r"axis `x0` has 1 point\(s\); at least 2 are needed", lambda: hsv.Table([[0]], [1])),
    (ValueError, r"values must have shape \(3, 2\) \(the axis lengths\) or \(6,\) flat; got \(2, 3\)", lambda: hsv.Table([[0, 1, 2], [0, 1]], np.zeros((2, 3)))),
    (ValueError, r"table `table`: values at index 1 is NaN, must be finite", lambda: hsv.Table([[0, 1]], [0, np.nan])),
    (ValueError, r"axes\[0\] \(`x0`\) must be 1-D", lambda: hsv.Table([np.zeros((2, 2))], np.zeros(4))),
    (ValueError, r"7 axes; a table has 1 to 6 axes", lambda: hsv.Table([[0, 1]] * 7, np.zeros(2**7))),
    (ValueError, r"scheme `cubic`: expected \"draper\", \"tensor\" or \"linear\"", lambda: hsv.Table([[0, 1]], [0, 1], scheme="cubic")),
    (ValueError, r"slopes `akima`", lambda: hsv.Table([[0, 1]], [0, 1], slopes="akima")),
    (ValueError, r"extrapolate `nearest`", lambda: hsv.Table([[0, 1]], [0, 1], extrapolate="nearest")),
    (ValueError, r"extrapolate has 1 entries; the table has 2 axes", lambda: hsv.Table([[0, 1], [0, 1]], np.zeros(4), extrapolate=["clamp"])),
    (ValueError, r"names has 1 entries; there are 2 axes", lambda: hsv.Table([[0, 1], [0, 1]], np.zeros(4), names=["a"])),
    (ValueError, r"axis name `a` is used twice", lambda: hsv.Table([[0, 1], [0, 1]], np.zeros(4), names=["a", "a"])),
    (ValueError, r"axes\[0\]: expected an array of numbers", lambda: hsv.Table([["a", "b"]], [0, 1])),
    # tables: evaluation
    (ValueError, r"points must have shape \(N, 2\) for this 2-D table; got \(4, 3\)", lambda: T2.eval(np.zeros((4, 3)))),
    (ValueError, r"points must have shape \(N, 2\)", lambda: T2.eval(np.zeros((2, 2, 2)))),
    (ValueError, r"point 1: table `cl`: coordinate `alpha_deg` is NaN", lambda: T2.eval([[0.5, 0.5], [0.5, np.nan]])),
    (ValueError, r"points: expected an array of numbers", lambda: T2.eval("abc")),
    # tables: files
    (OSError, r"no_such_file.csv", lambda: hsv.Table.load("/nonexistent/no_such_file.csv")),
    (ValueError, r"bad.csv:4:2: column `y` is not a number|bad.csv:4", None),
    (ValueError, r"unknown table file type", None),
    # atmosphere
    (ValueError, r"model `isa`: expected \"us76\", \"table1km\" or \"smooth\"", lambda: hsv.atmosphere(0.0, model="isa")),
    (ValueError, r"units `imperial`: expected \"si\" or \"us\"", lambda: hsv.atmosphere(0.0, units="imperial")),
    (ValueError, r"altitude\[1\] is NaN; all entries must be finite", lambda: hsv.atmosphere([0.0, np.nan])),
    (ValueError, r"altitude\[0\] is inf", lambda: hsv.atmosphere(np.inf)),
    # vehicle
    (ValueError, r"x must have shape \(N, 7\) or \(7,\); got \(9,\)", lambda: V.seven_state(X9, U7)),
    (ValueError, r"u must have shape \(N, 4\) or \(4,\); got \(3,\)", lambda: V.nine_state(X9, U7)),
    (ValueError, r"x has 2 row\(s\) and u has 3; they must match", lambda: V.seven_state(np.tile(X7, (2, 1)), np.tile(U7, (3, 1)))),
    (ValueError, r"x has 1 row\(s\) \(1-D\) and u has 1; they must match", lambda: V.seven_state(X7, U7[None, :])),
    (ValueError, r"x\[3\] is NaN; all entries must be finite", lambda: V.seven_state(np.where(np.arange(7) == 3, np.nan, X7), U7)),
    (ValueError, r"x\[1, 6\] is NaN; all entries must be finite", lambda: V.seven_state([X7, np.where(np.arange(7) == 6, np.nan, X7)], [U7, U7])),
    (ValueError, r"u\[2\] is inf", lambda: V.nine_state(X9, np.array([1.0, 0.0, np.inf, 0.0]))),
    (ValueError, r"model `vacuum`", lambda: V.nine_state(X9, U9, atmosphere="vacuum")),
    (ValueError, r"elevon = NaN; must be finite", lambda: V.seven_state(X7, U7, elevon=float("nan"))),
    (ValueError, r"alpha_rad has shape \(2,\) but mach has shape \(3,\)", lambda: V.aero([1.0, 2.0, 3.0], [0.0, 0.1], 0.0)),
    (OSError, r"cannot read file", lambda: hsv.Vehicle.load("/nonexistent/vehicle.toml")),
    (TypeError, r"missing 1 required positional argument", lambda: V.seven_state(X7)),
]


def file_cases(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("# axes: x\nx,y\n0,1\n1,abc\n")
    odd = tmp_path / "t.xlsx"
    odd.write_text("x")
    calls = [lambda: hsv.Table.load(bad), lambda: hsv.Table.load(odd)]
    slots = [i for i, c in enumerate(BAD_CALLS) if c[2] is None]
    return dict(zip(slots, calls))


@pytest.mark.parametrize("case", range(len(BAD_CALLS)))
def test_bad_input_raises(case, tmp_path):
    exc, pattern, call = BAD_CALLS[case]
    if call is None:
        call = file_cases(tmp_path)[case]
    with pytest.raises(exc, match=pattern):
        call()


def test_bad_vehicle_file_names_file_and_field(tmp_path):
    text = (DATA / "winged-cone" / "vehicle.toml").read_text().replace("s_ref_ft2 = 3603.0", "s_ref_ft2 = -1.0")
    p = tmp_path / "vehicle.toml"
    p.write_text(text)
    with pytest.raises(ValueError, match=r"vehicle.toml: field `reference.s_ref_ft2` = -1 is outside the allowed range"):
        hsv.Vehicle.load(p)


def test_bad_calls_do_not_crash_the_interpreter(tmp_path):
    """Every bad call above in a child interpreter: it must end normally (exit 0)."""
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "import test_errors as t, pathlib\n"
        "files = t.file_cases(pathlib.Path(%r))\n"
        "n = 0\n"
        "for i, (exc, pat, call) in enumerate(t.BAD_CALLS):\n"
        "    try:\n"
        "        (call or files[i])()\n"
        "    except exc:\n"
        "        n += 1\n"
        "print(n)\n"
    ) % (str(DATA.parent / "crates" / "py" / "tests"), str(tmp_path))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.split()[-1]) == len(BAD_CALLS)
