#!/usr/bin/env python3
"""Regenerate thrust_dymos_cubic_dense.csv: the dymos MaxThrustComp table (thrust_dymos_smoothed.csv,
OpenMDAO/dymos @ 5bfbe394) resampled by the interpolant dymos itself uses (OpenMDAO
MetaModelStructuredComp method='cubic': tensor-product cubic splines; reproduced here with
scipy.interpolate.RegularGridInterpolator(method='cubic'), not-a-knot) on a 1 kft x 0.02 Mach grid.
Needs numpy and scipy. Usage (from data/min-time-climb): python3 tools/make_thrust_dense.py > thrust_dymos_cubic_dense.csv
"""
import numpy as np
from scipy.interpolate import RegularGridInterpolator

rows = [l for l in open("thrust_dymos_smoothed.csv") if not l.startswith("#")]
assert rows[0].strip() == "h_ft,mach,thrust_lbf"
data = np.array([[float(v) for v in r.strip().split(",")] for r in rows[1:] if r.strip()])
h = np.unique(data[:, 0])
m = np.unique(data[:, 1])
t = np.zeros((len(h), len(m)))
for hh, mm, tt in data:
    t[np.searchsorted(h, hh), np.searchsorted(m, mm)] = tt
f = RegularGridInterpolator((h, m), t, method="cubic")
hs = np.arange(0.0, 70000.0 + 1.0, 1000.0)
ms = np.round(np.arange(0.0, 1.8 + 1e-9, 0.02), 2)
print("# source: github.com/OpenMDAO/dymos @ 5bfbe394d251b5b7ccf510109648d576ecf4d390 : dymos/examples/min_time_climb/prop/max_thrust_comp.py")
print("# derived by the hsv project (tools/make_thrust_dense.py): the dymos MaxThrustComp table resampled with the")
print("# interpolant dymos uses (MetaModelStructuredComp method='cubic', tensor cubic splines; scipy")
print("# RegularGridInterpolator method='cubic') on a 1 kft x 0.02 Mach grid, so that hsv-tables' cubic Hermite on")
print("# this grid reproduces dymos' thrust. units: h_ft ft (geodetic), mach -, thrust_lbf lbf")
print("# axes: h_ft, mach")
print("h_ft,mach,thrust_lbf")
for hh in hs:
    for mm in ms:
        print(f"{hh:.1f},{mm:.2f},{f([hh, mm])[0]:.10g}")
