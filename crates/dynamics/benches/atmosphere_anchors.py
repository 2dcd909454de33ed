#!/usr/bin/env python3
"""Time the PyPI atmosphere anchors named in docs/BENCHMARKS.md (section hsv-dynamics):
ussa1976 (full 0-1000 km model, batched over an altitude grid) and ambiance (ICAO 1993,
0-81 km, vectorized). Prints microseconds per altitude point. Optional: needs
`pip install ussa1976 ambiance`."""
import time

import numpy as np


def per_point(fn, n, repeat=5):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e6


def main():
    z = np.linspace(0.0, 80_000.0, 1000)
    try:
        import ussa1976

        us = per_point(lambda: ussa1976.compute(z=z, variables=["t", "p", "rho"]), z.size, 3)
        print(f"ussa1976 {getattr(ussa1976, '__version__', '?')}: {us:.3f} us/point (batched, 1000 points 0-80 km)")
    except ImportError:
        print("ussa1976 not installed")
    try:
        import ambiance

        def amb():
            a = ambiance.Atmosphere(z)
            return a.temperature, a.pressure, a.density, a.speed_of_sound

        print(f"ambiance: {per_point(amb, z.size):.3f} us/point (vectorized, 1000 points)")

        def amb1():
            for h in z[:200]:
                a = ambiance.Atmosphere(h)
                a.density
                a.speed_of_sound

        print(f"ambiance scalar: {per_point(amb1, 200, 3):.3f} us/point (one call per altitude)")
    except ImportError:
        print("ambiance not installed")


if __name__ == "__main__":
    main()
