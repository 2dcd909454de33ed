#!/usr/bin/env python3
"""Regenerate aero_dymos_analytic_fit_0p01.csv: the dymos closed-form min-time-climb aerodynamic fits
(dymos/examples/min_time_climb/aero/{cla,cd0,kappa}_comp.py, OpenMDAO/dymos @ 5bfbe394) evaluated on a
0.01 Mach grid (0..2). Standard library only. Usage: python3 tools/make_aero_table.py > aero_dymos_analytic_fit_0p01.csv
"""
import math


def sech2(x):
    return 1.0 / math.cosh(x) ** 2


def fits(m):
    if m < 1.15:
        cla = 3.44 + sech2((m - 1.0) / 0.06)
        cd0 = 0.013 + 0.0144 * (1.0 + math.tanh((m - 0.98) / 0.06))
        kap = 0.54 + 0.15 * (1.0 + math.tanh((m - 0.9) / 0.06))
    else:
        cla = 3.44 + sech2(0.15 / 0.06) - (0.96 / 0.63) * (m - 1.15)
        cd0 = 0.013 + 0.0144 * (1.0 + math.tanh(0.17 / 0.06)) - 0.011 * (m - 1.15)
        kap = 0.54 + 0.15 * (1.0 + math.tanh(0.25 / 0.06)) + 0.14 * (m - 1.15)
    return cla, cd0, kap


print("# source: github.com/OpenMDAO/dymos @ 5bfbe394d251b5b7ccf510109648d576ecf4d390 : dymos/examples/min_time_climb/aero/{cla,cd0,kappa}_comp.py")
print("# dymos closed-form fits (switch at M = 1.15; formulas in tools/make_aero_table.py) evaluated by the hsv project on a")
print("# 0.01 Mach grid (derived data; the 0.05 grid of aero_dymos_analytic_fit_sampled.csv under-resolves the 0.06-wide")
print("# transonic tanh rise). units: CLa per rad, CD0 and kappa dimensionless. CL = CLa alpha, CD = CD0 + kappa CLa alpha^2.")
print("# axes: mach")
print("mach,CLa_per_rad,CD0,kappa")
for i in range(201):
    m = i * 0.01
    cla, cd0, kap = fits(m)
    print(f"{m:.2f},{cla:.15g},{cd0:.15g},{kap:.15g}")
