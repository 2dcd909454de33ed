#!/usr/bin/env python3
"""Time scipy's RegularGridInterpolator (cubic and pchip) on the grids and
points of crates/tables/benches/tables.rs (same formulas), batched.

    python3 crates/tables/benches/compare_scipy.py [--points N] [--repeat R] [--dims 3 ...] [--no-pchip]

Prints ns per point for the value and, where scipy supports it (`nu=`, the
spline methods), the value plus the N first derivatives (N+1 calls): the
best wall time and the best process CPU time of the repeats (scipy runs on
one thread, so on a machine shared with other work the CPU time is the
steadier measure; compare it with `examples/kernel_timing.rs`).
Needs numpy and scipy (`pip install scipy`).
"""

import argparse
import math
import os
import time

import numpy as np
from scipy.interpolate import RegularGridInterpolator

PRIMES = [2.0, 3.0, 5.0, 7.0]
SIZES = {1: 100, 2: 40, 3: 20, 4: 12}


def grid_points(n, uniform):
    u = np.arange(n, dtype=np.float64) / (n - 1)
    return u if uniform else u ** 1.5


def f(x):
    """x: (..., nd) -> values; the formula of tables.rs."""
    nd = x.shape[-1]
    s = sum(np.sin(3.0 * (k + 1) * x[..., k]) for k in range(nd))
    return s + np.prod(1.0 + x, axis=-1) / 2.0


def points(nd, count):
    j = np.arange(count, dtype=np.float64)
    cols = []
    for k in range(nd):
        v = 0.5 + j * math.sqrt(PRIMES[k])
        cols.append(0.02 + 0.96 * (v - np.floor(v)))
    return np.stack(cols, axis=-1)


def best_time(fn, repeat):
    """(best wall, best process CPU) seconds over `repeat` calls."""
    best, best_cpu = math.inf, math.inf
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best, best_cpu


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dims", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--no-pchip", action="store_true")
    args = ap.parse_args()
    import scipy

    print(
        f"scipy {scipy.__version__}, numpy {np.__version__}; best of {args.repeat}; ns per point; "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    print("| dims | spacing | method | points | value (wall) | value+gradient (wall) | value (CPU) | value+gradient (CPU) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for nd in args.dims:
        n = SIZES[nd]
        for uniform in (True, False):
            grids = [grid_points(n, uniform) for _ in range(nd)]
            mesh = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1)
            vals = f(mesh)
            # fewer points in 4-D cubic: scipy's cubic solves per call
            count = args.points if nd < 4 else max(args.points // 10, 1000)
            for method in ("cubic",) if args.no_pchip else ("cubic", "pchip"):
                # scipy's N-D pchip is ~1e5 times slower per point; time fewer
                npts = count if (method == "cubic" or nd == 1) else min(count, 300)
                xi = points(nd, npts)
                rgi = RegularGridInterpolator(grids, vals, method=method)
                tv = best_time(lambda: rgi(xi), args.repeat)
                tg = None
                try:
                    def value_and_grad():
                        rgi(xi)
                        for k in range(nd):
                            nu = [0] * nd
                            nu[k] = 1
                            rgi(xi, nu=nu)

                    tg = best_time(value_and_grad, args.repeat)
                except (TypeError, ValueError, NotImplementedError):
                    tg = None
                spacing = "uniform" if uniform else "non-uniform"
                ns = lambda t: f"{t / npts * 1e9:.0f}"  # noqa: E731
                g = (ns(tg[0]), ns(tg[1])) if tg is not None else ("n/a", "n/a")
                print(
                    f"| {nd}-D | {spacing} | {method} | {npts} | {ns(tv[0])} | {g[0]} | {ns(tv[1])} | {g[1]} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
