"""hsv.solve / hsv.solve_problem / hsv.read_mcap: the CLI's pipeline from Python.

* A leg-1 solve from Python equals the CLI's on the same config (every --json value to 1e-9
  relative; the solver is deterministic, so in practice bit for bit) and its histories equal
  the CLI's MCAP file read back.
* The config as a path, TOML text or dict gives the same solve.
* The progress callback is rate limited and ends with the last iteration; an exception in it
  stops the solve and propagates; KeyboardInterrupt from it or from a real SIGINT returns the
  best iterate marked interrupted (with hsv.InterruptedWarning) and writes it to the MCAP.
* Config errors are hsv.ConfigError (a ValueError) naming the file and field.
"""

import json
import math
import os
import re
import signal
import subprocess
import sys
import tomllib
import warnings

import numpy as np
import pytest

import hsv
from conftest import DATA
from test_mcap_reader import HSV

LEG1 = DATA / "cases" / "leg1.toml"
LEG2 = DATA / "cases" / "leg2.toml"
VOLATILE = {"wall_s", "output"}


@pytest.fixture(scope="module")
def leg1(tmp_path_factory):
    """Leg 1 solved once from Python, with its MCAP file."""
    out = tmp_path_factory.mktemp("leg1") / "leg1.mcap"
    calls = []
    r = hsv.solve(LEG1, progress=lambda *a: calls.append(a), output=out)
    return r, out, calls


def assert_close(a, b, path=""):
    """Equal structure; numbers equal to 1e-9 relative."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            assert_close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_close(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-300), path
    else:
        assert a == b, path


def leg2_from_state(final_state, **solver):
    """The shipped leg-2 config started from a given state (no leg 1 on the way)."""
    cfg = tomllib.loads(LEG2.read_text())
    del cfg["start"]
    fs = final_state
    cfg["initial_state"] = {
        k: fs[k]
        for k in ["radius_ft", "longitude_deg", "latitude_deg", "v_north_ft_s", "v_east_ft_s", "v_down_ft_s", "mass_lb", "alpha_deg", "phi"]
    }
    assert 0.0 <= cfg["initial_state"]["longitude_deg"] < 360.0  # reported east in [0, 360)
    cfg["solver"].update(solver)
    return cfg


def test_leg1_matches_the_cli(leg1, tmp_path):
    r, out, _ = leg1
    assert HSV is not None, "no hsv binary (set HSV_BIN)"
    cli_out = tmp_path / "cli.mcap"
    run = subprocess.run(
        [HSV, "solve", "--leg", "1", str(LEG1), "-o", str(cli_out), "--json"],
        capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr
    cli = json.loads(run.stdout)
    assert set(r.summary) == set(cli)
    assert r.summary["output"] == str(out) and cli["output"] == str(cli_out)
    assert_close({k: v for k, v in r.summary.items() if k not in VOLATILE},
                 {k: v for k, v in cli.items() if k not in VOLATILE})
    assert r.summary["converged"] is True and r.summary["interrupted"] is False
    # the CLI's history file holds the same channels and values
    back = hsv.read_mcap(cli_out)
    assert back.channels == r.channels
    assert set(back.histories) == set(r.histories)
    for name, values in r.histories.items():
        np.testing.assert_allclose(back[name], values, rtol=1e-9, atol=0, err_msg=name)
    for field, values in r.iterations.items():
        if field != "wall_s":
            np.testing.assert_allclose(back.iterations[field], values, rtol=1e-9, atol=0, err_msg=field)


def test_leg1_result_structure(leg1):
    r, out, _ = leg1
    h = r.histories
    n = len(h["time_s"])
    assert n == r.mcap_summary["samples"] > 2
    for group in ["states", "derived", "controls", "costates"]:
        assert r.channels[group], group
        for name in r.channels[group]:
            assert h[name].shape == (n,) and h[name].dtype == np.float64, name
    assert h["phase"].dtype == np.int64
    for name in ["altitude_ft", "mach", "q_psf", "qdot_psf_s", "alpha_deg", "elevon_deg", "thrust_lbf"]:
        assert name in r, name
    assert np.all(np.diff(h["time_s"]) >= 0)
    assert h["time_s"][-1] == pytest.approx(r.summary["final_time_s"], rel=1e-12)
    assert h["q_psf"].max() == pytest.approx(r.summary["q_max_psf"], rel=1e-12)
    fs = r.summary["final_state"]
    assert h["altitude_ft"][-1] == pytest.approx(fs["altitude_ft"], rel=1e-12)
    assert h["mach"][-1] == pytest.approx(fs["mach"], rel=1e-12)
    it = r.iterations
    assert len(it["iteration"]) >= r.summary["iterations"]
    assert it["iteration"][-1] == r.summary["iterations"]
    assert r.output == str(out) and r.converged and not r.interrupted
    assert "leg 1" in repr(r)


def test_read_mcap_returns_what_solve_returned(leg1):
    r, out, _ = leg1
    back = hsv.read_mcap(out)
    assert back.summary == r.summary
    assert back.mcap_summary == r.mcap_summary
    assert back.channels == r.channels
    for name, values in r.histories.items():
        np.testing.assert_array_equal(back[name], values, err_msg=name)
    for field, values in r.iterations.items():
        np.testing.assert_array_equal(back.iterations[field], values, err_msg=field)
    assert back.mcap_summary["extra"]["solve_summary"] == r.summary
    assert back.mcap_summary["extra"]["interrupted"] is False
    assert back.output == str(out)


def test_progress_is_rate_limited_and_ends_with_the_last_iteration(leg1):
    r, _, calls = leg1
    assert len(calls) >= 2
    for c in calls:
        assert len(c) == 5 and isinstance(c[0], int) and all(isinstance(x, float) for x in c[1:])
    iters = [c[0] for c in calls]
    assert iters[0] == 0 and iters == sorted(iters)
    assert iters[-1] == r.summary["iterations"]
    assert calls[-1][1] == r.iterations["cost"][-1]
    # at most one call per 0.2 s of solver time, except the final one
    walls = [c[4] for c in calls[:-1]]
    assert all(b - a >= 0.19 for a, b in zip(walls, walls[1:])), walls
    assert len(calls) < len(r.iterations["iteration"])


def test_config_as_text_and_dict_solve_the_same(leg1):
    r, _, _ = leg1
    text = LEG1.read_text()
    # shortened: the first 30 iterations of each, compared with each other
    short = re.sub(r"(?m)^max_iterations\s*=\s*\d+", "max_iterations = 30", text)
    assert short != text
    a = hsv.solve(short)
    cfg = tomllib.loads(short)
    b = hsv.solve(cfg, leg=1)
    assert a.summary["iterations"] == b.summary["iterations"] == 30
    assert_close({k: v for k, v in a.summary.items() if k not in VOLATILE},
                 {k: v for k, v in b.summary.items() if k not in VOLATILE})
    for name, values in a.histories.items():
        np.testing.assert_array_equal(b[name], values, err_msg=name)
    # the first 30 iterations of the full solve are these
    np.testing.assert_array_equal(a.iterations["cost"], r.iterations["cost"][:31])
    assert a.mcap_summary["config"]["toml"] == short


@pytest.mark.parametrize("problem", ["brachistochrone", "double-integrator-switch", "min-time-climb"])
def test_solve_problem_matches_the_cli(problem):
    r = hsv.solve_problem(problem)
    assert HSV is not None, "no hsv binary (set HSV_BIN)"
    run = subprocess.run([HSV, "solve", "--problem", problem, "--json"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    cli = json.loads(run.stdout)
    assert set(r.summary) == set(cli)
    assert cli["output"] is None and r.summary["output"] is None
    assert_close({k: v for k, v in r.summary.items() if k not in VOLATILE},
                 {k: v for k, v in cli.items() if k not in VOLATILE})
    assert r.converged and r.summary["problem"] == problem


def test_brachistochrone_known_optimum():
    r = hsv.solve_problem("brachistochrone")
    assert r.summary["final_time_s"] == pytest.approx(1.8016031, abs=1e-6)
    assert r["x_m"][-1] == pytest.approx(10.0, abs=1e-9)
    assert r["v_m_s"][-1] == pytest.approx(math.sqrt(2 * 9.80665 * 5.0), rel=1e-9)
    assert set(hsv.PROBLEMS) >= {"brachistochrone", "zermelo", "orbit-raising", "double-integrator-switch", "min-time-climb"}


def test_keyboard_interrupt_in_progress_returns_the_best_iterate(tmp_path):
    out = tmp_path / "stopped.mcap"
    seen = []

    def progress(i, *rest):
        seen.append(i)
        raise KeyboardInterrupt

    with pytest.warns(hsv.InterruptedWarning, match="best iterate"):
        r = hsv.solve(LEG1, progress=progress, output=out)
    assert seen == [0]
    assert r.interrupted and not r.converged
    assert r.summary["interrupted"] is True and r.summary["converged"] is False
    assert r.summary["iterations"] <= 1
    back = hsv.read_mcap(out)
    assert back.interrupted and back.summary == r.summary
    np.testing.assert_array_equal(back["q_psf"], r["q_psf"])


def test_exception_in_progress_stops_the_solve_and_propagates(tmp_path):
    out = tmp_path / "never.mcap"

    def progress(i, *rest):
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        hsv.solve(LEG1, progress=progress, output=out)
    with pytest.raises(ZeroDivisionError):
        hsv.solve_problem("brachistochrone", progress=progress)


SIGINT_CHILD = r"""
import json, sys, warnings
import hsv
cfg = json.loads(sys.argv[1])
def progress(i, c, v, o, t):
    if i == 0:
        print("started", flush=True)
with warnings.catch_warnings(record=True) as w:
    warnings.simplefilter("always")
    r = hsv.solve(cfg, leg=2, progress=progress, output=sys.argv[2])
print(json.dumps({"interrupted": r.interrupted, "summary": r.summary,
                  "warnings": [x.category.__name__ for x in w]}), flush=True)
"""


def test_sigint_stops_a_long_solve_and_keeps_the_best_iterate(leg1, tmp_path):
    """A real Ctrl-C (SIGINT to a child interpreter) during a long leg-2 solve."""
    r1, _, _ = leg1
    cfg = leg2_from_state(r1.summary["final_state"], tol_optimality=1e-12, max_iterations=1_000_000)
    out = tmp_path / "leg2.mcap"
    child = subprocess.Popen(
        [sys.executable, "-c", SIGINT_CHILD, json.dumps(cfg), str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        assert child.stdout.readline().strip() == "started", child.stderr.read()
        child.send_signal(signal.SIGINT)
        stdout, stderr = child.communicate(timeout=120)
    finally:
        child.kill()
    assert child.returncode == 0, stderr
    res = json.loads(stdout.strip().splitlines()[-1])
    assert res["interrupted"] is True
    assert res["warnings"] == ["InterruptedWarning"]
    s = res["summary"]
    assert s["interrupted"] is True and s["converged"] is False and s["leg"] == 2
    back = hsv.read_mcap(out)
    assert back.summary == s
    assert back.interrupted
    assert len(back["time_s"]) > 2
    assert back["time_s"][-1] == pytest.approx(s["final_time_s"], rel=1e-12)


CONFIG_ERRORS = [
    # (exception, message regex, config)
    (hsv.ConfigError, r"^<string>:3: unknown field `bogus`", "leg = 1\n[target]\nbogus = 2\n"),
    (hsv.ConfigError, r"^<string>:2: ", "leg = 1\n[target\n"),
    (hsv.ConfigError, r"<dict>: field `target.v_target_ft_s` = 90000 is outside the allowed range \[500, 26000\]", "RANGE"),
    (hsv.ConfigError, r"leg1.toml: field `leg` = 1 but leg=2 was asked for", "LEG"),
    (OSError, r"no_such.toml: cannot read", "/nonexistent/no_such.toml"),
    (TypeError, r"config: expected a path, TOML text or a dict, got int", 42),
]


@pytest.mark.parametrize("case", range(len(CONFIG_ERRORS)))
def test_config_errors_are_typed_and_name_the_field(case):
    exc, pattern, cfg = CONFIG_ERRORS[case]
    kw = {}
    if cfg == "RANGE":
        cfg = tomllib.loads(LEG1.read_text())
        cfg["target"]["v_target_ft_s"] = 90000.0
    elif cfg == "LEG":
        cfg, kw = LEG1, {"leg": 2}
    with pytest.raises(exc, match=pattern) as info:
        hsv.solve(cfg, **kw)
    assert "\n" not in str(info.value)


def test_config_error_is_a_value_error_and_unknown_problem_lists_the_names():
    assert issubclass(hsv.ConfigError, ValueError)
    assert issubclass(hsv.SolveError, RuntimeError)
    assert issubclass(hsv.HistoryError, ValueError)
    with pytest.raises(hsv.ConfigError, match=r"solve --problem nope: unknown problem; expected one of brachistochrone"):
        hsv.solve_problem("nope")


def test_read_mcap_errors(tmp_path):
    with pytest.raises(OSError, match="missing.mcap"):
        hsv.read_mcap(tmp_path / "missing.mcap")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(hsv.HistoryError, match="bad.mcap"):
        hsv.read_mcap(bad)


def test_to_pandas(leg1):
    pd = pytest.importorskip("pandas")
    r, _, _ = leg1
    df = r.to_pandas()
    assert list(df.columns) == list(r.histories)
    assert len(df) == len(r["time_s"])
    assert isinstance(r.to_pandas("iterations"), pd.DataFrame)
    with pytest.raises(ValueError, match="what"):
        r.to_pandas("costates")


LEG3 = DATA / "cases" / "leg3-explicit.toml"


def test_leg3_from_python_reports_switch_times_and_orbit_terminals(tmp_path):
    """Leg 3 (explicit start, shortened to 20 + 20 iterations) through hsv.solve: the
    summary carries both switch times and the orbit terminal values, equal to the CLI's."""
    text = LEG3.read_text()
    short = re.sub(r"(?m)^max_iterations\s*=\s*\d+", "max_iterations = 20", text)
    short = re.sub(r"(?m)^continuation_iterations\s*=\s*\d+", "continuation_iterations = 20", short)
    assert short.count("= 20") >= 2
    out = tmp_path / "leg3.mcap"
    r = hsv.solve(short, leg=3, output=out)
    s = r.summary
    assert s["leg"] == 3
    assert set(s["switch_times_s"]) == {"rocket_ignition", "airbreathing_shutdown"}
    t_ign, t_off = s["switch_times_s"]["rocket_ignition"], s["switch_times_s"]["airbreathing_shutdown"]
    assert 0.0 <= t_ign <= t_off
    assert set(s["terminal"]) >= {"radius_minus_target_ft", "v_down_ft_s"}
    # the cutoff is an event: inertial speed = circular speed at the end, whatever the iterate
    assert abs(s["inertial_speed_ft_s"] - s["circular_speed_ft_s"]) < 1e-6
    assert 40_000.0 < s["propellant_lb"] < 90_000.0
    assert out.exists()
    # the same config through the CLI gives the same figures
    cfg = tmp_path / "leg3.toml"
    cfg.write_text(short)
    cli = json.loads(subprocess.run([HSV, "solve", "--leg", "3", str(cfg), "--json"],
                                    check=True, capture_output=True, text=True).stdout)
    assert_close({k: v for k, v in s.items() if k not in VOLATILE},
                 {k: v for k, v in cli.items() if k not in VOLATILE})


def test_full_trajectory_from_python_equals_the_cli(tmp_path):
    """hsv.solve_full on a short full trajectory (legs 1-2 joined to 3000 ft/s, 5 iterations):
    the summary's keys and figures equal ``hsv solve --full --json`` on the same files, and
    the histories carry the 9-state channels (pitch rate, elevon, gimbal, forces)."""
    leg2 = LEG2.read_text()
    leg2 = leg2.replace('previous_leg_config = "leg1.toml"', f'previous_leg_config = "{LEG1.as_posix()}"')
    leg2 = re.sub(r"(?m)^v_target_ft_s\s*=.*$", "v_target_ft_s = 3000.0", leg2)
    leg2 = re.sub(r"(?m)^intervals\s*=.*$", "intervals = 40", leg2)
    assert "v_target_ft_s = 3000.0" in leg2 and LEG1.as_posix() in leg2
    (tmp_path / "leg2.toml").write_text(leg2)
    cfg = tmp_path / "full.toml"
    cfg.write_text('[full]\nlegs_config = "leg2.toml"\nv_target_ft_s = 3000.0\nintervals = 40\nmax_iterations = 5\n')
    out = tmp_path / "full.mcap"
    r = hsv.solve_full(cfg, output=out)
    s = r.summary
    assert s["leg"] == "full" and s["target"] == "leg2_end" and s["iterations"] == 5
    assert set(s["terminal"]) == {"q_minus_q_target_psf", "qdot_psf_s"}
    assert 0.0 < s["propellant_lb"] < 1.1 * s["legs_sum_propellant_lb"]
    for channel in ("pitch_rate_deg_s", "elevon_deg", "gimbal_deg", "lift_lbf", "thrust_lbf"):
        assert np.all(np.isfinite(r[channel])), channel
    assert out.exists()
    cli = json.loads(subprocess.run([HSV, "solve", "--full", str(cfg), "--json"],
                                    check=True, capture_output=True, text=True).stdout)
    volatile = VOLATILE | {"legs_wall_s"}
    assert_close({k: v for k, v in s.items() if k not in volatile},
                 {k: v for k, v in cli.items() if k not in volatile})
    with pytest.raises(hsv.ConfigError, match="full.max_step_s"):
        hsv.solve_full("[full]\nlegs_config = \"leg2.toml\"\nmax_step_s = 0.0\n")
