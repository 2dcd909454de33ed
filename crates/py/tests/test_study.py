"""``hsv.study`` and ``hsv.executors`` (issue 8): the study equals ``hsv study --json`` and its
CSV on the shipped data/cases/leg2-study.toml; the same study with 1 and 2 threads, through a
local Dask cluster and a local Ray instance (both started here) gives the same per-sample
results bit for bit; bad inputs give typed errors.

The nominal (legs 1 and 2) is solved twice in this module: once by the CLI, once by
``hsv.study``; every other run reuses its ``nominal_bytes``. The `hsv` binary comes from
HSV_BIN (scripts/test sets it) or the cargo target directory, as in test_mcap_reader.py.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import hsv
from hsv import executors
from conftest import DATA, REPO

STUDY = DATA / "cases" / "leg2-study.toml"
SAMPLES = 8
CHUNK = 3  # chunks 0..3, 3..6, 6..8: uneven on purpose
# run-specific keys: timings, the executor, the CLI's output paths
TIMING = {"threads", "nominal_solve_s", "replay_wall_s", "samples_per_s", "flights_per_s", "executor", "samples_csv", "plots", "worst_mcaps"}


def hsv_binary():
    env = os.environ.get("HSV_BIN")
    if env:
        assert Path(env).is_file(), f"HSV_BIN={env} is not a file"
        return env
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    if not target.is_absolute():
        target = REPO / target
    for profile in ("release", "debug"):
        p = target / profile / "hsv"
        if p.is_file():
            return str(p)
    return None


def bits(a):
    """A column as comparable bits (float64 -> uint64 view, so NaN == NaN and -0.0 != 0.0)."""
    a = np.asarray(a)
    return a.view(np.uint64).tolist() if a.dtype == np.float64 else list(a)


def assert_same_samples(a, b):
    assert list(a.samples) == list(b.samples)
    for k in a.samples:
        assert bits(a.samples[k]) == bits(b.samples[k]), k


def aggregate(summary):
    return {k: v for k, v in summary.items() if k not in TIMING}


@pytest.fixture(scope="module")
def cli(tmp_path_factory):
    exe = hsv_binary()
    if exe is None:
        pytest.skip("no hsv binary: set HSV_BIN or run `cargo build --release -p hsv-cli`")
    out = tmp_path_factory.mktemp("cli-study")
    p = subprocess.run(
        [exe, "study", str(STUDY), "-o", str(out), "--json", "--samples", str(SAMPLES), "--threads", "2"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    return summary, Path(summary["samples_csv"]).read_text()


@pytest.fixture(scope="module")
def local():
    return hsv.study(STUDY, samples=SAMPLES, threads=2)


def test_study_equals_the_cli_json_and_csv(cli, local):
    summary, text = cli
    assert aggregate(local.summary) == aggregate(summary)
    assert local.statistics == summary["statistics"] and local.nominal == summary["nominal"]
    assert local.worst_cases == summary["worst_cases"]
    assert local.summary["samples"] == SAMPLES and local.summary["failed"] == 0
    assert local.summary["nominal_converged"] is True
    # the CSV: the same bytes, and the arrays hold exactly its values
    assert local.to_csv() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    modes = local.summary["modes"]
    assert modes == ["open_loop", "closed_loop"]
    assert len(rows) == SAMPLES * len(modes) == len(local)
    assert local.samples["mode"].tolist() == modes * SAMPLES
    assert list(local.samples) == list(rows[0].keys())
    for k, col in local.samples.items():
        want = [r[k] for r in rows]
        if k in ("status", "mode"):
            assert list(col) == want
        elif k.startswith("solve_"):
            assert want == [""] * len(rows) and np.all(np.isnan(col))
        elif k == "index":
            assert col.dtype == np.int64 and col.tolist() == [int(v) for v in want]
        else:
            assert col.dtype == np.float64
            assert bits(col) == bits(np.array([float(v) for v in want])), k
    # the samples are real flights: they differ from each other and from the nominal
    prop = local["propellant_lb"]
    assert len(set(prop.tolist())) == len(local)
    assert not np.any(prop == local.nominal["propellant_lb"])
    assert np.all(np.isfinite(prop)) and np.all(local["cd_relative"] != 0.0)


def test_to_pandas_and_write_csv(local, tmp_path):
    import pandas as pd
    df = pd.DataFrame(local.samples)
    assert df.shape == (len(local), 3 + 10 + 4 + 13)
    assert df.equals(local.to_pandas())
    path = tmp_path / "samples.csv"
    local.write_csv(path)
    assert path.read_text() == local.to_csv()
    back = pd.read_csv(path)
    assert bits(back["miss_tol"].to_numpy()) == bits(local["miss_tol"])
    assert "StudyResult 8 samples (0 failed)" in repr(local)


def test_thread_count_and_chunking_do_not_change_the_results(local):
    one = hsv.study(STUDY, samples=SAMPLES, threads=1, nominal=local.nominal_bytes)
    assert_same_samples(one, local)
    assert aggregate(one.summary) == aggregate(local.summary)
    assert one.summary["nominal_solve_s"] == 0.0  # not solved again
    # chunks flown one by one in this process, as a remote task would
    text = STUDY.read_text()
    parts = [executors.fly(text, local.nominal_bytes, a, b) for a, b in executors.chunk_ranges(SAMPLES, CHUNK)]
    assert len(parts) == 3
    assert b"".join(parts) != b"" and hsv._hsv._study_csv(text, parts) == local.to_csv()
    # more samples: the first ones are unchanged (each sample depends on (seed, index) alone)
    more = hsv.study(STUDY, samples=SAMPLES + 3, nominal=local.nominal_bytes)
    for k in local.samples:
        if k in ("status", "mode"):
            assert list(more.samples[k][: len(local)]) == list(local.samples[k]), k
        else:
            assert bits(more.samples[k][: len(local)]) == bits(local.samples[k]), k


def test_nominal_bytes_are_checked(local):
    text = STUDY.read_text()
    b = bytearray(local.nominal_bytes)
    b[-8] ^= 1  # the nominal's last figure (altitude_final_ft): the rebuilt one differs
    with pytest.raises(ValueError, match="altitude_final_ft"):
        executors.fly(text, bytes(b), 0, 1)
    with pytest.raises(ValueError, match="HSVNOM02"):
        executors.fly(text, b"not a nominal", 0, 1)
    with pytest.raises(ValueError, match="trailing|left"):
        hsv.study(STUDY, samples=2, nominal=local.nominal_bytes + b"\0")
    with pytest.raises(ValueError, match="stop"):
        executors.fly(text, local.nominal_bytes, 3, 2)


def test_bad_inputs_are_typed_errors(local):
    with pytest.raises(hsv.ConfigError, match="study.samples"):
        hsv.study(STUDY, samples=0, nominal=local.nominal_bytes)
    with pytest.raises(hsv.ConfigError, match="study.mode"):
        hsv.study(STUDY.read_text().replace('mode = ["open_loop", "closed_loop"]', 'mode = "sideways"'), nominal=local.nominal_bytes)
    with pytest.raises(OSError):
        hsv.study(DATA / "cases" / "no-such-study.toml")
    with pytest.raises(TypeError, match="executor"):
        hsv.study(STUDY, executor=42, nominal=local.nominal_bytes)

    class Short(executors.Executor):
        def run(self, job):
            return [executors.fly(job.study_text, job.nominal, 0, job.samples - 1)]

    with pytest.raises(RuntimeError, match="cover 0..samples"):
        hsv.study(STUDY, Short(), samples=SAMPLES, nominal=local.nominal_bytes)

    class NotBytes(executors.Executor):
        def run(self, job):
            return [1]

    with pytest.raises(TypeError, match="bytes"):
        hsv.study(STUDY, NotBytes(), samples=SAMPLES, nominal=local.nominal_bytes)
    with pytest.raises(ValueError, match="chunk_size"):
        executors.chunk_ranges(5, 0)


@pytest.fixture(scope="module")
def dask_client():
    import distributed
    t0 = time.perf_counter()
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    print(f"dask LocalCluster(n_workers=2) start: {time.perf_counter() - t0:.2f} s")
    yield client
    client.close()
    cluster.close()


def test_dask_cluster_gives_the_local_results(local, dask_client):
    r = hsv.study(STUDY, executors.DaskExecutor(dask_client, chunk_size=CHUNK), samples=SAMPLES, nominal=local.nominal_bytes)
    assert r.summary["executor"] == "DaskExecutor"
    assert_same_samples(r, local)
    assert aggregate(r.summary) == aggregate(local.summary)
    assert r.to_csv() == local.to_csv()
    # the tasks ran on both worker processes, not here
    pids = dask_client.run(os.getpid)
    assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()


def study_file(tmp_path, body_from, body_to, append=""):
    """The shipped study with one edit (and `append` at its end), in tmp_path, its leg config
    by absolute path."""
    text = STUDY.read_text().replace('leg_config = "leg2.toml"', f'leg_config = "{DATA / "cases" / "leg2.toml"}"')
    assert body_from in text
    p = tmp_path / "study.toml"
    p.write_text(text.replace(body_from, body_to) + append)
    return p


def test_every_mode_through_dask_gives_the_local_results(local, dask_client, tmp_path):
    # open loop, closed loop and re-optimization (3 iterations) on the same samples: one record
    # per sample and mode, sample-major, through the same task boundary
    p = study_file(
        tmp_path,
        'mode = ["open_loop", "closed_loop"]',
        'mode = ["open_loop", "closed_loop", "reoptimize"]',
        "\n[study.reoptimize]\nmax_iterations = 3\n",
    )
    n = 3
    here = hsv.study(p, samples=n, threads=2, nominal=local.nominal_bytes)
    assert here["index"].tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    assert here["mode"].tolist() == ["open_loop", "closed_loop", "reoptimize"] * n
    # the open- and closed-loop rows are the shipped (open + closed loop) study's
    for k in local.samples:
        assert bits(here.samples[k][::3]) == bits(local.samples[k][::2][:n]), k
        assert bits(here.samples[k][1::3]) == bits(local.samples[k][1::2][:n]), k
    # the closed loop and the re-solve fly other trajectories
    assert not np.array_equal(here["q_miss_psf"][1::3], here["q_miss_psf"][::3])
    there = hsv.study(p, executors.DaskExecutor(dask_client, chunk_size=2), samples=n, nominal=local.nominal_bytes)
    assert_same_samples(there, here)
    assert aggregate(there.summary) == aggregate(here.summary)


def test_nominal_of_another_leg_is_refused(local, tmp_path):
    leg = (DATA / "cases" / "leg2.toml").read_text().replace("q_hold_kp_deg_per_psf = 0.033", "q_hold_kp_deg_per_psf = 0.034")
    (tmp_path / "leg2-other.toml").write_text(leg)
    (tmp_path / "leg1.toml").write_text((DATA / "cases" / "leg1.toml").read_text())
    p = tmp_path / "study.toml"
    p.write_text(STUDY.read_text().replace('leg_config = "leg2.toml"', 'leg_config = "leg2-other.toml"'))
    with pytest.raises(ValueError, match="differs from this study's leg config"):
        hsv.study(p, samples=2, nominal=local.nominal_bytes)


@pytest.fixture(scope="module")
def ray_instance():
    import ray
    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    print(f"ray.init(num_cpus=2) start: {time.perf_counter() - t0:.2f} s")
    yield ray
    ray.shutdown()


def test_ray_instance_gives_the_local_results(local, ray_instance):
    ray = ray_instance
    r = hsv.study(STUDY, executors.RayExecutor(chunk_size=CHUNK), samples=SAMPLES, nominal=local.nominal_bytes)
    assert r.summary["executor"] == "RayExecutor"
    assert_same_samples(r, local)
    assert aggregate(r.summary) == aggregate(local.summary)
    assert r.to_csv() == local.to_csv()
    # the chunks are flown in Ray worker processes, not in this one
    pid = ray.get(ray.remote(lambda: os.getpid()).remote())
    assert pid != os.getpid()
    assert math.isfinite(r.summary["replay_wall_s"])


# ---- mode reoptimize: the re-solve's figures cross the task boundary (every executor) ----

REOPT_SAMPLES = 3
SHORT_LEG2 = (
    ("[start]\nprevious_leg_config = \"leg1.toml\"",
     "[initial_state]\nradius_ft = 20953000.0\nlongitude_deg = 279.97\nlatitude_deg = 28.87\n"
     "v_north_ft_s = 1982.0\nv_east_ft_s = -165.0\nv_down_ft_s = -200.0\nmass_lb = 285500.0\n"
     "alpha_deg = 3.8\nphi = 0.5"),
    ("v_target_ft_s = 20000.0", "v_target_ft_s = 6000.0"),
    ("intervals = 400", "intervals = 40"),
)
SOLVE_COLUMNS = ("solve_iterations", "solve_converged", "solve_cost_lb", "solve_optimality")


def short_leg2_text(replacements=SHORT_LEG2):
    """The shipped leg 2's config with ``replacements`` made (each must apply)."""
    text = (DATA / "cases" / "leg2.toml").read_text()
    for a, b in replacements:
        assert a in text
        text = text.replace(a, b)
    return text


@pytest.fixture(scope="module")
def reopt(tmp_path_factory):
    """A small re-optimization study (the short leg 2 of crates/cli/tests/study.rs: fixed
    initial state, to 6000 ft/s, 40 intervals; small dispersions; 5 re-solve iterations) in
    all three modes, run by the CLI (``--json``, its CSV) and by ``hsv.study`` locally:
    ``(study path, CLI summary, CLI CSV text, local result)``."""
    exe = hsv_binary()
    if exe is None:
        pytest.skip("no hsv binary: set HSV_BIN or run `cargo build --release -p hsv-cli`")
    d = tmp_path_factory.mktemp("reopt")
    (d / "leg2-short.toml").write_text(short_leg2_text())
    p = d / "study.toml"
    p.write_text(
        "[study]\nleg_config = \"leg2-short.toml\"\nseed = 11\nsamples = 3\nworst_cases = 1\n"
        "mode = [\"open_loop\", \"closed_loop\", \"reoptimize\"]\n"
        "[study.reoptimize]\nmax_iterations = 5\n"
        "[study.cd]\nsigma_frac = 0.01\n[study.density]\nsigma_frac = 0.005\n"
        "[study.initial]\nmass_sigma_lb = 100.0\n"
    )
    t0 = time.perf_counter()
    out = d / "cli"
    run = subprocess.run(
        [exe, "study", str(p), "-o", str(out), "--json", "--threads", "2"],
        capture_output=True, text=True, timeout=600,
    )
    assert run.returncode == 0, run.stderr
    t1 = time.perf_counter()
    summary = json.loads(run.stdout)
    local = hsv.study(p, threads=2)
    print(f"reoptimize study: CLI {t1 - t0:.2f} s, hsv.study {time.perf_counter() - t1:.2f} s")
    return p, summary, Path(summary["samples_csv"]).read_text(), local


def assert_cli_reopt(r, summary, text):
    """``r`` (an hsv.study result) is the CLI's: CSV bytes, every column against the CSV's
    cells (the re-solve ones included), the aggregate with the re-solve statistics."""
    assert r.to_csv() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    assert list(r.samples) == list(rows[0].keys()) and len(rows) == len(r) == 3 * REOPT_SAMPLES
    assert r["mode"].tolist() == ["open_loop", "closed_loop", "reoptimize"] * REOPT_SAMPLES
    for k in SOLVE_COLUMNS:
        col = r[k]
        assert col.dtype == np.float64
        for x, row in zip(col, rows):
            cell = row[k]
            if cell == "":
                assert row["mode"] != "reoptimize" and math.isnan(x), (k, row)
            else:
                want = {"true": 1.0, "false": 0.0}.get(cell, None) if k == "solve_converged" else float(cell)
                assert want is not None and bits([x]) == bits(np.array([want])), (k, cell, x)
    re = r["mode"] == "reoptimize"
    assert np.all(r["status"][re] == "ok")
    # the re-solve columns are real: no NaN in mode reoptimize, at least one iteration each
    for k in SOLVE_COLUMNS:
        assert np.all(np.isfinite(r[k][re])), k
        assert np.all(np.isnan(r[k][~re])), k
    assert np.all(r["solve_iterations"][re] >= 1)
    assert set(r["solve_converged"][re].tolist()) <= {0.0, 1.0}
    assert aggregate(r.summary) == aggregate(summary)
    by = r.summary["by_mode"]["reoptimize"]
    assert by["solve_iterations"] == summary["by_mode"]["reoptimize"]["solve_iterations"]
    assert by["solve_iterations"]["mean"] == float(np.mean(r["solve_iterations"][re]))
    assert by["solve_converged"] == int(np.sum(r["solve_converged"][re]))


def test_reoptimize_local_equals_the_cli(reopt):
    p, summary, text, local = reopt
    assert_cli_reopt(local, summary, text)
    # the re-solved flights differ from the open loop's
    re = local["mode"] == "reoptimize"
    ol = local["mode"] == "open_loop"
    assert np.all(local["miss_tol"][re] < local["miss_tol"][ol])

    # a custom executor (chunks of 1 flown one by one here, as remote tasks) gives the same
    class OneByOne(executors.Executor):
        def run(self, job):
            return [executors.fly(job.study_text, job.nominal, a, b) for a, b in job.chunks(1)]

    r = hsv.study(p, OneByOne(), nominal=local.nominal_bytes)
    assert_cli_reopt(r, summary, text)


def test_reoptimize_through_dask_equals_the_cli(reopt, dask_client):
    p, summary, text, local = reopt
    r = hsv.study(p, executors.DaskExecutor(dask_client, chunk_size=2), nominal=local.nominal_bytes)
    assert_cli_reopt(r, summary, text)


def test_reoptimize_through_ray_equals_the_cli(reopt, ray_instance):
    p, summary, text, local = reopt
    r = hsv.study(p, executors.RayExecutor(chunk_size=1), nominal=local.nominal_bytes)
    assert r.summary["executor"] == "RayExecutor"
    assert_cli_reopt(r, summary, text)


def test_records_of_another_wire_version_or_study_are_refused(reopt):
    p, _summary, _text, local = reopt
    text = p.read_text()
    chunk = executors.fly(text, local.nominal_bytes, 0, 1)
    assert chunk[:8] == b"HSVREC04"
    with pytest.raises(ValueError, match="version HSVREC03, this build reads HSVREC04"):
        hsv._hsv._study_csv(text, [b"HSVREC03" + chunk[8:]])
    with pytest.raises(ValueError, match="records: malformed bytes"):
        hsv._hsv._study_csv(text, [chunk[:-3]])
    # the chunk of a study in other modes: the mode list does not match
    other = text.replace('mode = ["open_loop", "closed_loop", "reoptimize"]', 'mode = ["reoptimize", "open_loop", "closed_loop"]')
    with pytest.raises(ValueError, match="record 0 \\(sample 0\\) is of mode open_loop"):
        hsv._hsv._study_csv(other, [chunk])


# ---- parameter sweeps (hsv.sweep): the points of each wave as tasks (every executor) ----


def strip_wall(v):
    """A sweep table's JSON without its wall times (run-specific)."""
    if isinstance(v, dict):
        return {k: strip_wall(x) for k, x in v.items() if k != "wall_s"}
    if isinstance(v, list):
        return [strip_wall(x) for x in v]
    return v


SWEEP_RUN_KEYS = {"wall_s", "points_wall_s", "threads", "executor", "table_csv", "table_json", "plot_png"}


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    """A 3-point Q_D sweep (950, 1000, 1050 psf) of leg 1 chained with a short leg 2 (to 6000
    ft/s, 40 intervals), in a temporary directory."""
    d = tmp_path_factory.mktemp("sweep")
    (d / "leg1.toml").write_text((DATA / "cases" / "leg1.toml").read_text())
    # leg 2 keeps its [start] (leg 1 solved first; the sweep starts it from each point's end)
    (d / "leg2-short.toml").write_text(short_leg2_text(SHORT_LEG2[1:]))
    p = d / "sweep.toml"
    p.write_text(
        '[sweep]\nleg_config = "leg2-short.toml"\nthreads = 2\n[[sweep.parameter]]\n'
        'field = "target.q_target_psf"\nlegs = [1, 2]\nvalues = [950.0, 1000.0, 1050.0]\n'
    )
    return p


@pytest.fixture(scope="module")
def sweep_local(sweep_file):
    t0 = time.perf_counter()
    r = hsv.sweep(sweep_file)
    print(f"hsv.sweep (local, 3 points): {time.perf_counter() - t0:.2f} s")
    return r


def test_sweep_equals_the_cli(sweep_file, sweep_local, tmp_path):
    exe = hsv_binary()
    if exe is None:
        pytest.skip("no hsv binary (set HSV_BIN or build hsv-cli)")
    out = tmp_path / "cli"
    done = subprocess.run([exe, "study", str(sweep_file), "-o", str(out), "--json"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    cli = json.loads(done.stdout)
    r = sweep_local
    assert r.summary["executor"] == "LocalExecutor" and len(r) == 3
    assert strip_wall(r.points) == strip_wall(json.loads((out / "sweep-table.json").read_text()))
    assert {k: v for k, v in r.summary.items() if k not in SWEEP_RUN_KEYS} == {
        k: v for k, v in cli.items() if k not in SWEEP_RUN_KEYS
    }
    # the CSV: the same text but for the wall-time column; the arrays hold its values
    want = list(csv.DictReader((out / "sweep-table.csv").read_text().splitlines()))
    got = list(csv.DictReader(r.to_csv().splitlines()))
    assert [{k: v for k, v in row.items() if k != "wall_s"} for row in got] == [
        {k: v for k, v in row.items() if k != "wall_s"} for row in want
    ]
    assert r.table["propellant_lb"].tolist() == [float(row["propellant_lb"]) for row in want]
    assert list(r.table["converged"]) == [row["converged"] for row in want]
    # warm starts: the start point (1000 psf) cold, the others from it
    assert [p["warm_from"] for p in r.points] == [1, None, 1]
    # the warm-started points converge (the cold start point's short leg 2 stops unconverged on
    # the development machine, 32 iterations; whichever it does, the CLI's table says the same)
    assert r.points[0]["converged"] and r.points[2]["converged"]
    assert r.to_pandas().shape[0] == 3
    r.write_csv(tmp_path / "table.csv")
    assert (tmp_path / "table.csv").read_text() == r.to_csv()
    assert "3 points, 2 converged" in repr(r)


def test_sweep_thread_count_does_not_change_the_table(sweep_file, sweep_local):
    r = hsv.sweep(sweep_file, threads=1)
    assert strip_wall(r.points) == strip_wall(sweep_local.points)
    assert r.summary["threads"] == 1


def test_study_of_a_sweep_file_runs_the_sweep(sweep_file, sweep_local):
    r = hsv.study(sweep_file)
    assert isinstance(r, hsv.SweepResult)
    assert strip_wall(r.points) == strip_wall(sweep_local.points)
    with pytest.raises(TypeError, match="neither samples nor nominal"):
        hsv.study(sweep_file, samples=3)


def test_sweep_through_dask_gives_the_local_table(sweep_file, sweep_local, dask_client):
    r = hsv.sweep(sweep_file, executors.DaskExecutor(dask_client))
    assert r.summary["executor"] == "DaskExecutor"
    assert strip_wall(r.points) == strip_wall(sweep_local.points)


def test_sweep_through_ray_gives_the_local_table(sweep_file, sweep_local, ray_instance):
    r = hsv.sweep(sweep_file, executors.RayExecutor())
    assert r.summary["executor"] == "RayExecutor"
    assert strip_wall(r.points) == strip_wall(sweep_local.points)


def test_sweep_bad_inputs_are_typed_errors(sweep_file, tmp_path):
    bad = sweep_file.parent / "bad.toml"
    bad.write_text(sweep_file.read_text().replace("values = [950.0, 1000.0, 1050.0]", "from = 900.0\nto = 1000.0\npoints = 1"))
    with pytest.raises(hsv.ConfigError, match=r"sweep\.parameter\[0\]\.points"):
        hsv.sweep(bad)
    with pytest.raises(OSError):
        hsv.sweep(tmp_path / "missing.toml")
    # a task's bytes of another point format version are refused
    good = executors.solve_point(sweep_file.read_text(), str(sweep_file), str(sweep_file.parent), 1, 0)
    assert good[:8] == b"HSVPNT01"
    with pytest.raises(ValueError, match="HSVPNT00"):
        executors.solve_point(sweep_file.read_text(), str(sweep_file), str(sweep_file.parent), 0, 1, 1, b"HSVPNT00" + good[8:])
