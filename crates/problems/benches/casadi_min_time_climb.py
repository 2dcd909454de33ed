#!/usr/bin/env python3
"""Anchor for the hsv-tpbvp min-time-climb bench: the same problem by CasADi + IPOPT.

Direct collocation (Hermite-Simpson, separated form) of Bryson's supersonic minimum time to climb,
dymos form (SI), on the project's own copies of the dymos data in data/min-time-climb/ (thrust: the
raw 10 x 10 dymos table with CasADi's cubic B-spline interpolant, as dymos interpolates it; aero:
the dymos closed-form fits sampled on a 0.01 Mach grid; atmosphere: the dymos 1 kft US76 table with
geodetic -> geopotential conversion), the same statement as crates/problems/src/min_time_climb.rs:

    hdot = v sin(gamma)
    vdot = (T cos(alpha) - D)/m - g sin(gamma)
    gammadot = (T sin(alpha) + L)/(m v) - (g/v) cos(gamma)
    mdot = -T/(g Isp)

from h = 100 m, v = 135.964 m/s, gamma = 0, m = 19030.468 kg to h = 20 km, M = 1, gamma = 0,
with 100 <= h <= 20 000 m and 0.1 <= M <= 1.8, minimising t_f.

Skips (exit 0 with a message) when casadi is not installed. Usage:

    python3 crates/problems/benches/casadi_min_time_climb.py [--intervals 60] [--repeat 3]

Run it in the same session as `cargo bench -p hsv-problems --bench solve -- min-time-climb` and
compare the medians (docs/BENCHMARKS.md, section hsv-tpbvp).
"""

import argparse
import os
import sys
import time

try:
    import casadi as ca
    import numpy as np
except ImportError as e:  # pragma: no cover - optional anchor
    print(f"skipped: {e} (pip install casadi numpy)")
    sys.exit(0)

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.normpath(os.path.join(HERE, "..", "..", "..", "data", "min-time-climb"))

FT = 0.3048
SLUG_FT3 = 515.378818
LBF = 4.4482216152605
R0 = 6356766.0
S_REF = 49.2386
ISP = 1600.0
G = 9.80665


def read_long(name):
    rows = []
    header = None
    with open(os.path.join(DATA, name)) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            cells = line.strip().split(",")
            if header is None:
                header = cells
                continue
            rows.append([float(c) for c in cells])
    return header, np.array(rows)


def interpolants():
    _, thr = read_long("thrust_dymos_smoothed.csv")
    hs = np.unique(thr[:, 0])
    ms = np.unique(thr[:, 1])
    grid = np.zeros((len(hs), len(ms)))
    for h, m, t in thr:
        grid[np.searchsorted(hs, h), np.searchsorted(ms, m)] = t
    # casadi wants the first axis fastest (column-major)
    thrust = ca.interpolant("thrust", "bspline", [hs, ms], grid.ravel(order="F"))
    _, aero = read_long("aero_dymos_analytic_fit_0p01.csv")
    cla = ca.interpolant("cla", "bspline", [aero[:, 0]], aero[:, 1])
    cd0 = ca.interpolant("cd0", "bspline", [aero[:, 0]], aero[:, 2])
    kap = ca.interpolant("kappa", "bspline", [aero[:, 0]], aero[:, 3])
    _, atm = read_long("atmosphere_us1976_dymos_1kft.csv")
    rho = ca.interpolant("rho", "bspline", [atm[:, 0]], atm[:, 3])
    sos = ca.interpolant("sos", "bspline", [atm[:, 0]], atm[:, 4])
    return thrust, cla, cd0, kap, rho, sos


def rhs(x, alpha, tabs):
    thrust, cla, cd0, kap, rho_t, sos_t = tabs
    h, v, gam, m = x[0], x[1], x[2], x[3]
    hgp_ft = h * R0 / (R0 + h) / FT
    rho = rho_t(hgp_ft) * SLUG_FT3
    a = sos_t(hgp_ft) * FT
    mach = v / a
    q = 0.5 * rho * v * v
    CLa = cla(mach)
    L = q * S_REF * CLa * alpha
    D = q * S_REF * (cd0(mach) + kap(mach) * CLa * alpha * alpha)
    T = thrust(ca.vertcat(h / FT, mach)) * LBF
    return ca.vertcat(
        v * ca.sin(gam),
        (T * ca.cos(alpha) - D) / m - G * ca.sin(gam),
        (T * ca.sin(alpha) + L) / (m * v) - G / v * ca.cos(gam),
        -T / (G * ISP),
    ), mach


def solve(n, tabs):
    opti = ca.Opti()
    X = opti.variable(4, n + 1)
    Xm = opti.variable(4, n)
    U = opti.variable(1, n + 1)
    Um = opti.variable(1, n)
    tf = opti.variable()
    dt = tf / n
    for k in range(n):
        f0, _ = rhs(X[:, k], U[0, k], tabs)
        f1, _ = rhs(X[:, k + 1], U[0, k + 1], tabs)
        fm, machm = rhs(Xm[:, k], Um[0, k], tabs)
        opti.subject_to(Xm[:, k] == 0.5 * (X[:, k] + X[:, k + 1]) + dt / 8 * (f0 - f1))
        opti.subject_to(X[:, k + 1] == X[:, k] + dt / 6 * (f0 + 4 * fm + f1))
        opti.subject_to(opti.bounded(0.1, machm, 1.8))
    for k in range(n + 1):
        _, mach = rhs(X[:, k], U[0, k], tabs)
        opti.subject_to(opti.bounded(0.1, mach, 1.8))
    opti.subject_to(opti.bounded(100.0, X[0, :], 20000.0))
    opti.subject_to(opti.bounded(np.radians(-8), U, np.radians(8)))
    opti.subject_to(opti.bounded(np.radians(-8), Um, np.radians(8)))
    opti.subject_to(opti.bounded(50.0, tf, 1000.0))
    opti.subject_to(X[:, 0] == ca.DM([100.0, 135.964, 0.0, 19030.468]))
    _, mach_f = rhs(X[:, n], U[0, n], tabs)
    opti.subject_to(X[0, n] == 20000.0)
    opti.subject_to(mach_f == 1.0)
    opti.subject_to(X[2, n] == 0.0)
    # initial guess: straight-line altitude and speed, level flight, 350 s
    s = np.linspace(0, 1, n + 1)
    sm = 0.5 * (s[:-1] + s[1:])
    for Z, ss in ((X, s), (Xm, sm)):
        opti.set_initial(Z[0, :], 100 + ss * 19900)
        opti.set_initial(Z[1, :], 135.964 + ss * (295.07 - 135.964))
        opti.set_initial(Z[2, :], 0.0)
        opti.set_initial(Z[3, :], 19030.468 - ss * 2000)
    opti.set_initial(U, 0.02)
    opti.set_initial(Um, 0.02)
    opti.set_initial(tf, 350.0)
    opti.minimize(tf)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 3000})
    t0 = time.perf_counter()
    sol = opti.solve()
    wall = time.perf_counter() - t0
    return float(sol.value(tf)), wall, int(sol.stats()["iter_count"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=int, default=60)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    tabs = interpolants()
    walls = []
    for _ in range(args.repeat):
        tf, wall, it = solve(args.intervals, tabs)
        walls.append(wall)
    walls.sort()
    print(
        f"casadi {ca.__version__} + ipopt, Hermite-Simpson, {args.intervals} intervals: "
        f"t_f = {tf:.4f} s, {it} iterations, median solve {walls[len(walls) // 2]:.3f} s "
        f"(best {walls[0]:.3f} s of {args.repeat})"
    )


if __name__ == "__main__":
    main()
