"""hsv: hypersonic-vehicle trajectory toolkit, Python bindings to the Rust crates.

Vectorized over whole numpy arrays; the Rust code runs with the GIL released.

* ``hsv.Table``: N-D cubic Hermite / multilinear tables with gradients (``hsv-tables``).
* ``hsv.atmosphere``: standard atmospheres (US 1976, the seed's 1-km table, a C2 spline).
* ``hsv.Vehicle``: vehicle data and the seed's 7- and 9-state models with analytic Jacobians.

Warnings: ``hsv.OutOfRangeWarning`` (points outside a table or the atmosphere's range),
``hsv.TrimWarning`` (no elevon trim inside the limits). Errors: ``ValueError`` for bad input,
``OSError`` for unreadable files, with the Rust library's message.

Example::

    import numpy as np, hsv
    t = hsv.Table([np.linspace(0, 1, 5), np.linspace(0, 2, 7)], np.random.rand(5, 7))
    values, gradients = t.eval(np.array([[0.5, 1.0], [0.2, 0.3]]))
    atm = hsv.atmosphere(np.linspace(0, 80e3, 9))          # SI, exact US76
    f, f_x, f_u = hsv.Vehicle.winged_cone().nine_state(x, u)  # x (N, 9), u (N, 4)
"""

from ._hsv import OutOfRangeWarning, Table, TrimWarning, Vehicle, __version__, atmosphere

__all__ = ["Table", "Vehicle", "atmosphere", "OutOfRangeWarning", "TrimWarning", "__version__"]
