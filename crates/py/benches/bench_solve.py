"""Overhead of hsv.solve (Python) against the hsv CLI on the same leg config.

    python3 crates/py/benches/bench_solve.py [--config data/cases/leg1.toml] [--rounds 3] [--hsv PATH]

Per round, interleaved: `hsv solve --leg N CONFIG --json -o OUT` as a subprocess, and in-process
`hsv.solve(CONFIG, output=OUT)` without and with a progress callback. Prints, for each, the best
wall time of the call, the solver's own wall_s (from the summary) and the difference (set-up,
history, MCAP write; for the CLI also process start-up), plus the process CPU time of the
in-process calls. The binary defaults to $HSV_BIN, else target/release/hsv.
"""

import argparse
import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

import hsv

REPO = Path(__file__).resolve().parents[3]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=str(REPO / "data" / "cases" / "leg1.toml"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--hsv", default=os.environ.get("HSV_BIN", str(REPO / "target" / "release" / "hsv")))
    a = ap.parse_args()
    out = Path(tempfile.mkdtemp()) / "bench.mcap"
    rows = {"cli": [], "hsv.solve": [], "hsv.solve + progress": []}
    calls = []
    for _ in range(a.rounds):
        t = time.perf_counter()
        run = subprocess.run([a.hsv, "solve", "--leg", "1", a.config, "--json", "-o", str(out)],
                             capture_output=True, text=True, check=True)
        rows["cli"].append((time.perf_counter() - t, json.loads(run.stdout)["wall_s"], float("nan")))
        for name, progress in [("hsv.solve", None), ("hsv.solve + progress", lambda *r: calls.append(r))]:
            t, c = time.perf_counter(), time.process_time()
            r = hsv.solve(a.config, progress=progress, output=out)
            rows[name].append((time.perf_counter() - t, r.summary["wall_s"], time.process_time() - c))
    print(f"config {a.config}, {a.rounds} rounds, load average {os.getloadavg()[0]:.1f}")
    print(f"{'':22s} {'call wall s':>12s} {'solver wall_s':>14s} {'overhead s':>11s} {'CPU s':>7s}")
    for name, rs in rows.items():
        best = min(rs, key=lambda x: x[0])
        print(f"{name:22s} {best[0]:12.3f} {best[1]:14.3f} {best[0] - best[1]:11.3f} {best[2]:7.3f}")
    print(f"progress calls per solve: {len(calls) / a.rounds:.0f}")


if __name__ == "__main__":
    main()
