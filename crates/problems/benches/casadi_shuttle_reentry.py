#!/usr/bin/env python3
"""Anchor for the hsv shuttle reentry solves: the same problem by CasADi + IPOPT.

Betts' Space Shuttle maximum-crossrange reentry (the statement of crates/problems/src/shuttle_reentry.rs
and data/benchmarks/README.md; constants from the project's copy data/shuttle-reentry/
betts_shuttle_max_crossrange.toml): spherical non-rotating Earth, exponential atmosphere, states
(h, phi, theta, v, gamma, psi), controls alpha [deg] and bank beta, C_L = a0 + a1 alpha,
C_D = b0 + b1 alpha + b2 alpha^2, from h = 260,000 ft, v = 25,600 ft/s, gamma = -1 deg, psi = 90 deg
to h = 80,000 ft, v = 2,500 ft/s, gamma = -5 deg, maximising the final latitude theta; with
--heating the path constraint q = q_a(alpha) 17700 sqrt(rho) (1e-4 v)^3.07 <= 70 BTU/ft^2/s.
Direct collocation, Hermite-Simpson (separated form), t_f free. Bounds as the data file (alpha in
[-90, 90] deg, beta in [-89, 1] deg).

Skips (exit 0 with a message) when casadi is not installed. Usage:

    python3 crates/problems/benches/casadi_shuttle_reentry.py [--heating] [--intervals 100] [--repeat 3]

Compare with `cargo run --release -p hsv-problems --example shuttle_heating` (docs/BENCHMARKS.md).
"""

import argparse
import math
import os
import sys
import time

try:
    import casadi as ca
    import numpy as np
except ImportError as e:  # pragma: no cover - optional anchor
    print(f"skipped: {e} (pip install casadi numpy)")
    sys.exit(0)

try:
    import tomllib
except ImportError:  # pragma: no cover - python < 3.11
    print("skipped: tomllib needs python >= 3.11")
    sys.exit(0)

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.normpath(
    os.path.join(HERE, "..", "..", "..", "data", "shuttle-reentry", "betts_shuttle_max_crossrange.toml")
)


def constants():
    with open(DATA, "rb") as f:
        return tomllib.load(f)


def rhs(x, u, c):
    h, phi, theta, v, gam, psi = x[0], x[1], x[2], x[3], x[4], x[5]
    alpha, beta = u[0], u[1]
    pl, at, ve = c["planet"], c["atmosphere"], c["vehicle"]
    m = ve["weight_lb"] / pl["g0_ft_per_s2"]
    r = pl["earth_radius_ft"] + h
    g = pl["mu_ft3_per_s2"] / r**2
    rho = at["rho0_slug_per_ft3"] * ca.exp(-h / at["scale_height_ft"])
    q = 0.5 * rho * v * v * ve["reference_area_ft2"]
    cl = ve["cl"]["a0"] + ve["cl"]["a1"] * alpha
    cd = ve["cd"]["b0"] + ve["cd"]["b1"] * alpha + ve["cd"]["b2"] * alpha**2
    lift, drag = q * cl, q * cd
    return ca.vertcat(
        v * ca.sin(gam),
        v * ca.cos(gam) * ca.sin(psi) / (r * ca.cos(theta)),
        v * ca.cos(gam) * ca.cos(psi) / r,
        -drag / m - g * ca.sin(gam),
        lift * ca.cos(beta) / (m * v) + ca.cos(gam) * (v / r - g / v),
        lift * ca.sin(beta) / (m * v * ca.cos(gam))
        + v * ca.cos(gam) * ca.sin(psi) * ca.sin(theta) / (r * ca.cos(theta)),
    )


def heat(x, u, c):
    qa = c["heating"]["q_a"]
    a = u[0]
    rho = c["atmosphere"]["rho0_slug_per_ft3"] * ca.exp(-x[0] / c["atmosphere"]["scale_height_ft"])
    return (qa["c0"] + qa["c1"] * a + qa["c2"] * a**2 + qa["c3"] * a**3) * 17700.0 * ca.sqrt(rho) * (
        1e-4 * x[3]
    ) ** 3.07


def solve(n, c, heating):
    opti = ca.Opti()
    X = opti.variable(6, n + 1)
    Xm = opti.variable(6, n)
    U = opti.variable(2, n + 1)
    Um = opti.variable(2, n)
    tf = opti.variable()
    dt = tf / n
    # scaled variables would help IPOPT; the states are scaled by reference magnitudes
    sx = ca.DM([1e5, 1.0, 1.0, 1e4, 1.0, 1.0])
    for k in range(n):
        f0 = rhs(X[:, k] * sx, U[:, k], c) / sx
        f1 = rhs(X[:, k + 1] * sx, U[:, k + 1], c) / sx
        fm = rhs(Xm[:, k] * sx, Um[:, k], c) / sx
        opti.subject_to(Xm[:, k] == 0.5 * (X[:, k] + X[:, k + 1]) + dt / 8 * (f0 - f1))
        opti.subject_to(X[:, k + 1] == X[:, k] + dt / 6 * (f0 + 4 * fm + f1))
        if heating:
            opti.subject_to(heat(Xm[:, k] * sx, Um[:, k], c) <= c["heating"]["limit_btu_per_ft2_s"])
    if heating:
        for k in range(n + 1):
            opti.subject_to(heat(X[:, k] * sx, U[:, k], c) <= c["heating"]["limit_btu_per_ft2_s"])
    b = c["bounds"]
    for Z in (U, Um):
        opti.subject_to(opti.bounded(b["alpha_deg"][0], Z[0, :], b["alpha_deg"][1]))
        opti.subject_to(opti.bounded(math.radians(b["beta_deg"][0]), Z[1, :], math.radians(b["beta_deg"][1])))
    opti.subject_to(opti.bounded(0.0, X[0, :], 3.0))
    opti.subject_to(opti.bounded(-math.radians(89), X[2, :], math.radians(89)))
    opti.subject_to(opti.bounded(0.01, X[3, :], 4.0))
    opti.subject_to(opti.bounded(-math.radians(89), X[4, :], math.radians(89)))
    opti.subject_to(opti.bounded(1000.0, tf, 4000.0))
    i, fi = c["initial"], c["final"]
    opti.subject_to(
        X[:, 0]
        == ca.DM(
            [
                i["h_ft"] / 1e5,
                0.0,
                math.radians(i["theta_deg"]),
                i["v_ft_per_s"] / 1e4,
                math.radians(i["gamma_deg"]),
                math.radians(i["psi_deg"]),
            ]
        )
    )
    opti.subject_to(X[0, n] == fi["h_ft"] / 1e5)
    opti.subject_to(X[3, n] == fi["v_ft_per_s"] / 1e4)
    opti.subject_to(X[4, n] == math.radians(fi["gamma_deg"]))
    # initial guess: linear h, v, gamma; theta to 30 deg; alpha 17 deg, bank -75 deg, 2000 s
    s = np.linspace(0, 1, n + 1)
    sm = 0.5 * (s[:-1] + s[1:])
    for Z, ss in ((X, s), (Xm, sm)):
        opti.set_initial(Z[0, :], 2.6 - ss * 1.8)
        opti.set_initial(Z[1, :], ss * math.radians(75))
        opti.set_initial(Z[2, :], ss * math.radians(30))
        opti.set_initial(Z[3, :], 2.56 - ss * 2.31)
        opti.set_initial(Z[4, :], math.radians(-1) - ss * math.radians(4))
        opti.set_initial(Z[5, :], math.radians(90) - ss * math.radians(80))
    for Z in (U, Um):
        opti.set_initial(Z[0, :], 17.0)
        opti.set_initial(Z[1, :], math.radians(-75))
    opti.set_initial(tf, 2000.0)
    opti.minimize(-X[2, n])
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 3000})
    t0 = time.perf_counter()
    sol = opti.solve()
    wall = time.perf_counter() - t0
    qmax = float("nan")
    if heating:
        xs = sol.value(X) * np.array(sx).reshape(-1, 1)
        us = sol.value(U)
        qmax = max(float(heat(xs[:, k], us[:, k], c)) for k in range(n + 1))
    return (
        math.degrees(float(sol.value(X[2, n]))),
        float(sol.value(tf)),
        wall,
        int(sol.stats()["iter_count"]),
        qmax,
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--heating", action="store_true")
    ap.add_argument("--intervals", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    c = constants()
    walls = []
    for _ in range(args.repeat):
        th, tf, wall, it, qmax = solve(args.intervals, c, args.heating)
        walls.append(wall)
    walls.sort()
    print(
        f"casadi {ca.__version__} + ipopt, Hermite-Simpson, {args.intervals} intervals"
        f"{' heating-limited' if args.heating else ''}: theta_f = {th:.6f} deg, t_f = {tf:.3f} s, "
        f"q_max = {qmax:.3f}, {it} iterations, median solve {walls[len(walls) // 2]:.3f} s "
        f"(best {walls[0]:.3f} s of {args.repeat})"
    )


if __name__ == "__main__":
    main()
