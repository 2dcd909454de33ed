"""Wall time of ``hsv.sweep`` through the executors (issue 8), on this machine.

    python3 crates/py/benches/bench_sweep_executors.py [--sweep data/cases/qlimit-sweep.toml]

Runs the sweep (default: the shipped Q_D sweep, 20 points, legs 1 + 2) locally (rayon, 2
threads), on a local Dask cluster (``LocalCluster(n_workers=2, threads_per_worker=1,
processes=True)``) and on a local Ray instance (``ray.init(num_cpus=2)``), prints the size of
the points' bytes, and checks each table equal to the local one (``sweep-table.csv``, wall times aside). Prints one line per
run (for docs/BENCHMARKS.md). Never part of the test suite.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import hsv
from hsv import executors as ex

REPO = Path(__file__).resolve().parents[3]


def table(r):
    """The trade table's CSV rows without the wall-time column (run-specific)."""
    rows = [line.split(",") for line in r.to_csv().splitlines()]
    k = rows[0].index("wall_s")
    return [row[:k] + row[k + 1 :] for row in rows]


def timed(name, f, local=None):
    t0 = time.perf_counter()
    r = f()
    wall = time.perf_counter() - t0
    same = "" if local is None else f", table equal to the local one: {table(r) == table(local)}"
    print(f"{name}: {wall:.2f} s, {r.summary['converged']} of {r.summary['points']} converged{same}")
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sweep", default=str(REPO / "data" / "cases" / "qlimit-sweep.toml"))
    args = ap.parse_args()
    local = timed("local (rayon, 2 threads)", lambda: hsv.sweep(args.sweep, threads=2))
    text, file, directory, *_ = hsv._hsv._sweep_prepare("path", args.sweep, 2)
    sizes = [len(b) for b in hsv._hsv._sweep_local(text, file, directory, 2)]
    print(f"point bytes (table row + warm start): {min(sizes)}-{max(sizes)} B")

    import distributed

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = distributed.Client(cluster)
    try:
        timed("dask LocalCluster(n_workers=2)", lambda: hsv.sweep(args.sweep, ex.DaskExecutor(client)), local)
    finally:
        client.close()
        cluster.close()

    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        timed("ray.init(num_cpus=2)", lambda: hsv.sweep(args.sweep, ex.RayExecutor()), local)
    finally:
        ray.shutdown()


if __name__ == "__main__":
    main()
