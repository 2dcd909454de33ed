"""The MCAP histories written by `hsv solve --problem NAME -o OUT.mcap` read back with the PyPI
`mcap` package (the reader Foxglove's Python tooling uses): every topic, every message, JSON
schemas, zstd chunks, log_time = simulation time in ns (docs/MCAP.md). `hsv.read_mcap` (the
toolkit's Rust reader) returns exactly what the `mcap` package reads, for the benchmark problems
and for a leg-1 history.

The `hsv` binary comes from the HSV_BIN environment variable (scripts/test sets it after the
cargo build), else from the cargo target directory; the test is skipped only if no binary exists.
"""

import json
import math
import os
import subprocess
from pathlib import Path

import pytest
import numpy as np
from mcap.reader import make_reader

import hsv
from conftest import DATA, REPO

TOPICS = ["/trajectory", "/controls", "/costates", "/solver/iterations", "/summary"]


def _hsv_binary():
    env = os.environ.get("HSV_BIN")
    if env:
        assert Path(env).is_file(), f"HSV_BIN={env} is not a file"
        return env
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    if not target.is_absolute():
        target = REPO / target
    for profile in ("release", "debug"):
        exe = target / profile / "hsv"
        if exe.is_file():
            return str(exe)
    return None


HSV = _hsv_binary()
pytestmark = pytest.mark.skipif(
    HSV is None, reason="no hsv binary: set HSV_BIN or run `cargo build --release -p hsv-cli`"
)


def solve_to_mcap(problem, path):
    what = ["--leg", "1", str(DATA / "cases" / "leg1.toml")] if problem == "leg1" else ["--problem", problem]
    run = subprocess.run(
        [HSV, "solve", *what, "-o", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert path.is_file()


def read_all(path):
    """Every message by topic, in log-time order, decoded from JSON; plus the file summary."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        by_topic = {}
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json"
            assert schema.encoding == "jsonschema"
            by_topic.setdefault(channel.topic, []).append(
                (message.log_time, message.sequence, json.loads(message.data), json.loads(schema.data))
            )
    return summary, by_topic


@pytest.mark.parametrize("problem", ["brachistochrone", "min-time-climb", "double-integrator-switch"])
def test_every_topic_reads_back(tmp_path, problem):
    path = tmp_path / "out.mcap"
    solve_to_mcap(problem, path)
    summary, topics = read_all(path)

    assert sorted(topics) == sorted(TOPICS)
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    counts = summary.statistics.channel_message_counts
    for cid, channel in summary.channels.items():
        assert counts[cid] == len(topics[channel.topic])

    (_, _, s, s_schema), = topics["/summary"]
    assert s["source"] == f"problem {problem}"
    assert s["config"]["problem"] == problem
    assert s["converged"] is True
    for field in s_schema["required"]:
        assert field in s
    ch = s["channels"]
    assert set(s["terminal"]) == set(ch["constraints"])

    n = s["samples"]
    assert n >= 2
    groups = {
        "/trajectory": ch["states"] + ch["derived"],
        "/controls": ch["controls"],
        "/costates": ch["costates"],
    }
    times = None
    for topic, names in groups.items():
        msgs = sorted(topics[topic], key=lambda m: m[1])
        assert len(msgs) == n
        t = [m[2]["time_s"] for m in msgs]
        # log_time is the simulation time in ns, non-decreasing along the trajectory
        for log_time, _, msg, schema in msgs:
            assert log_time == round(msg["time_s"] * 1e9)
            for field in schema["required"]:
                assert field in msg, (topic, field)
            assert set(msg) == {"time_s", "phase", *names}
            for name in names:
                v = msg[name]
                assert v is None or isinstance(v, (int, float))
        assert all(b >= a for a, b in zip(t, t[1:]))
        times = times or t
        assert t == times
    # the last trajectory sample is the solve's final time
    assert math.isclose(times[-1], s["final_time_s"], rel_tol=0, abs_tol=1e-12)

    iters = sorted(topics["/solver/iterations"], key=lambda m: m[1])
    assert len(iters) >= s["iterations"]
    assert [m[2]["iteration"] for m in iters] == sorted(m[2]["iteration"] for m in iters)
    assert iters[-1][2]["cost"] == pytest.approx(s["cost"], rel=1e-12)
    for _, _, msg, schema in iters:
        assert set(schema["required"]) <= set(msg)


def test_brachistochrone_values_are_the_known_optimum(tmp_path):
    path = tmp_path / "b.mcap"
    solve_to_mcap("brachistochrone", path)
    _, topics = read_all(path)
    (_, _, s, _), = topics["/summary"]
    assert s["final_time_s"] == pytest.approx(1.8016031, abs=1e-6)
    last = max(topics["/trajectory"], key=lambda m: m[1])[2]
    assert last["x_m"] == pytest.approx(10.0, abs=1e-9)
    assert last["y_m"] == pytest.approx(5.0, abs=1e-9)
    # cycloid: v = sqrt(2 g (10 - y)) by energy conservation
    assert last["v_m_s"] == pytest.approx(math.sqrt(2 * 9.80665 * 5.0), rel=1e-9)


def test_switch_times_and_phases(tmp_path):
    path = tmp_path / "d.mcap"
    solve_to_mcap("double-integrator-switch", path)
    _, topics = read_all(path)
    (_, _, s, _), = topics["/summary"]
    t1, t2 = s["switch_times_s"]
    assert t1 == pytest.approx((3 - math.sqrt(5)) / 2, abs=1e-5)
    assert t2 == pytest.approx((3 + math.sqrt(5)) / 2, abs=1e-5)
    for _, _, m, _ in topics["/trajectory"]:
        if m["time_s"] < t1:
            assert m["phase"] == 0 and m["u"] == 1.0
        elif m["time_s"] > t2:
            assert m["phase"] == 2 and m["u"] == -1.0


def as_float(v):
    return np.nan if v is None else float(v)


@pytest.mark.parametrize("problem", ["brachistochrone", "double-integrator-switch", "orbit-raising", "leg1"])
def test_hsv_read_mcap_equals_the_mcap_package(tmp_path, problem):
    """Every sampled field, every iteration field and the summary message, value for value."""
    path = tmp_path / "out.mcap"
    solve_to_mcap(problem, path)
    _, topics = read_all(path)
    r = hsv.read_mcap(path)

    (_, _, s, _), = topics["/summary"]
    assert r.mcap_summary == s
    assert r.summary == s["extra"]["solve_summary"]
    assert r.summary["output"] == str(path)
    assert r.channels == {g: s["channels"][g] for g in ["states", "derived", "controls", "costates"]}

    seen = {"time_s", "phase"}
    for topic in ["/trajectory", "/controls", "/costates"]:
        msgs = [m[2] for m in sorted(topics[topic], key=lambda m: m[1])]
        np.testing.assert_array_equal(r["time_s"], [m["time_s"] for m in msgs])
        np.testing.assert_array_equal(r["phase"], [m["phase"] for m in msgs])
        for name in msgs[0]:
            if name in ("time_s", "phase"):
                continue
            np.testing.assert_array_equal(r[name], [as_float(m[name]) for m in msgs], err_msg=f"{topic} {name}")
            seen.add(name)
    assert seen == set(r.histories)

    its = [m[2] for m in sorted(topics["/solver/iterations"], key=lambda m: m[1])]
    assert set(r.iterations) == set(its[0])
    for field, values in r.iterations.items():
        np.testing.assert_array_equal(values, [as_float(m[field]) for m in its], err_msg=field)
