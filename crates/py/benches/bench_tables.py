#!/usr/bin/env python3
"""Speed of hsv.Table from Python on 1e6 points of a 3-D table, against

* the bare Rust batch (`hsv_tables::Table::eval_batch` on the same table and points in the same
  process, timed inside Rust: the ratio is the cost of the Python call, the numpy conversion
  and the result arrays), and
* scipy.interpolate.RegularGridInterpolator(method="cubic") on the same grid and points
  (scipy returns values only; `Table.__call__` is the like-for-like hsv call, `Table.eval`
  also returns the gradient).

    python3 crates/py/benches/bench_tables.py [--points N] [--rounds R] [--threads T]

`--threads 1` runs hsv's batches (its rayon pool) on one thread, for the per-core comparison with
scipy, which is single-threaded (it sets RAYON_NUM_THREADS before hsv is imported).

Every contender is timed once per round, rounds interleaved, and the best round is kept, so
that load from other processes (the machine has 2 cores, shared) biases no contender. Wall
time and process CPU time are both printed: on a loaded machine the CPU time (hsv's summed over
its threads, scipy is single-threaded) is the steadier measure of work; the wall-time ratio to
scipy also contains hsv's use of both cores.
"""

import argparse
import math
import os
import time

import numpy as np
from scipy.interpolate import RegularGridInterpolator

hsv = None  # imported in main(), after RAYON_NUM_THREADS is set


def timed(fn):
    """(wall, process CPU) seconds of one call (CPU summed over the rayon threads)."""
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def rust(t, pts, gradient):
    """(wall, CPU) of one bare Rust batch: wall timed inside Rust; CPU as the difference
    between 1 + 3 and 1 batches of the helper (which also converts the points once)."""
    w = t._rust_batch_seconds(pts, 1, gradient=gradient)
    _, c1 = timed(lambda: t._rust_batch_seconds(pts, 1, gradient=gradient))
    _, c4 = timed(lambda: t._rust_batch_seconds(pts, 4, gradient=gradient))
    return w, (c4 - c1) / 3


def grid(rng, uniform):
    shape = (20, 15, 12)  # the size of the vehicle's elevon table
    if uniform:
        return [np.linspace(0.0, 1.0, n) for n in shape]
    return [np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, n - 2)])) for n in shape]


def run(args, uniform):
    rng = np.random.default_rng(1)
    axes = grid(rng, uniform)
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    values = np.sin(3 * X) + np.cos(2 * Y) * Z + X * Y * Z
    pts = rng.uniform(0.0, 1.0, (args.points, 3))
    tables = {s: hsv.Table(axes, values, scheme=s) for s in ("tensor", "draper", "linear")}
    sp = RegularGridInterpolator(axes, values, method="cubic")
    contenders = {"scipy": lambda: timed(lambda: sp(pts))}
    for s, t in tables.items():
        contenders[f"{s} eval"] = lambda t=t: timed(lambda: t.eval(pts))
        contenders[f"{s} eval rust"] = lambda t=t: rust(t, pts, True)
        contenders[f"{s} call"] = lambda t=t: timed(lambda: t(pts))
        contenders[f"{s} call rust"] = lambda t=t: rust(t, pts, False)
    wall = {k: math.inf for k in contenders}
    cpu = {k: math.inf for k in contenders}
    for _ in range(args.rounds):
        for k, fn in contenders.items():
            w, c = fn()
            wall[k], cpu[k] = min(wall[k], w), min(cpu[k], c)
    name = "uniform" if uniform else "non-uniform"
    print(f"  {name} 20 x 15 x 12 grid; scipy RegularGridInterpolator(method='cubic'): wall {wall['scipy'] * 1e3:.1f} ms, CPU {cpu['scipy'] * 1e3:.1f} ms")
    for label, m in (("wall", wall), ("CPU", cpu)):
        print(f"    {label:4s} ms  {'eval':>7s} {'Rust':>7s} {'Py/Rust':>7s} | {'call':>7s} {'Rust':>7s} {'Py/Rust':>7s} | scipy/call scipy/eval")
        for s in tables:
            e, er, c, cr = m[f"{s} eval"], m[f"{s} eval rust"], m[f"{s} call"], m[f"{s} call rust"]
            print(
                f"    {s:8s} {e * 1e3:7.1f} {er * 1e3:7.1f} {e / er:6.2f}x | {c * 1e3:7.1f} {cr * 1e3:7.1f} {c / cr:6.2f}x |"
                f" {m['scipy'] / c:8.1f}x {m['scipy'] / e:8.1f}x"
            )
    v = tables["tensor"](pts[:10_000])
    print(f"  max |scipy cubic - hsv tensor| = {np.max(np.abs(sp(pts[:10_000]) - v)):.2e} (different cubics: not-a-knot spline vs Hermite)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=None, help="rayon threads for hsv (default: all cores)")
    args = ap.parse_args()
    if args.threads is not None:
        os.environ["RAYON_NUM_THREADS"] = str(args.threads)
    global hsv
    import hsv as hsv_module
    import scipy

    hsv = hsv_module

    load = os.getloadavg()[0]
    print(
        f"hsv {hsv.__version__}, numpy {np.__version__}, scipy {scipy.__version__}; {os.cpu_count()} cores, "
        f"load average {load:.1f}; {args.points:.0e} random points; best of {args.rounds} interleaved rounds; "
        f"hsv threads: {os.environ.get('RAYON_NUM_THREADS', 'all cores')}"
    )
    print("  eval = Table.eval (values + gradients), call = Table.__call__ (values only); Rust = bare eval_batch of the same")
    for uniform in (False, True):
        run(args, uniform)


if __name__ == "__main__":
    main()
