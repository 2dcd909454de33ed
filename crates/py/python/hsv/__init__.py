"""hsv: hypersonic-vehicle trajectory toolkit, Python bindings to the Rust crates.

Vectorized over whole numpy arrays; the Rust code runs with the GIL released.

* ``hsv.Table``: N-D cubic Hermite / multilinear tables with gradients (``hsv-tables``).
* ``hsv.atmosphere``: standard atmospheres (US 1976, the seed's 1-km table, a C2 spline).
* ``hsv.Vehicle``: vehicle data and the seed's 7- and 9-state models with analytic Jacobians.
* ``hsv.solve``: an ascent leg from its TOML config, as ``hsv solve --leg N`` (progress
  callback, Ctrl-C keeps the best iterate); ``hsv.solve_full``: the 9-state full trajectory,
  as ``hsv solve --full``; ``hsv.solve_problem``: the benchmark problems.
* ``hsv.read_mcap``: a history file written by ``hsv solve -o OUT.mcap``; both return an
  ``hsv.Result`` (``summary``, ``histories`` as numpy arrays, ``iterations``).
* ``hsv.study``: a robustness study, as ``hsv study``; its samples flown locally (rayon) or
  as Ray / Dask tasks through ``hsv.executors``, with the same results bit for bit.
* ``hsv.sweep``: a parameter sweep, as ``hsv study SWEEP.toml``; the points of each wave
  solved locally (rayon) or as Ray / Dask tasks, with the same table bit for bit.

Warnings: ``hsv.OutOfRangeWarning`` (points outside a table or the atmosphere's range),
``hsv.TrimWarning`` (no elevon trim inside the limits), ``hsv.InterruptedWarning`` (a solve
stopped by Ctrl-C returned its best iterate). Errors: ``ValueError`` for bad input
(``hsv.ConfigError`` for a bad leg config, ``hsv.HistoryError`` for a bad history file),
``OSError`` for unreadable files, ``hsv.SolveError`` (a ``RuntimeError``) when the solver
fails, each with the Rust library's one-line message.

Example::

    import numpy as np, hsv
    t = hsv.Table([np.linspace(0, 1, 5), np.linspace(0, 2, 7)], np.random.rand(5, 7))
    values, gradients = t.eval(np.array([[0.5, 1.0], [0.2, 0.3]]))
    atm = hsv.atmosphere(np.linspace(0, 80e3, 9))          # SI, exact US76
    f, f_x, f_u = hsv.Vehicle.winged_cone().nine_state(x, u)  # x (N, 9), u (N, 4)
    r = hsv.solve("data/cases/leg1.toml", output="leg1.mcap")
    r.summary["propellant_lb"], r["mach"], r["altitude_ft"]
    back = hsv.read_mcap("leg1.mcap")
"""

from ._hsv import (
    ConfigError,
    HistoryError,
    InterruptedWarning,
    OutOfRangeWarning,
    SolveError,
    Table,
    TrimWarning,
    Vehicle,
    __version__,
    atmosphere,
)
from ._result import PROBLEMS, Result, read_mcap, solve, solve_full, solve_problem
from ._study import StudyResult, study
from ._sweep import SweepResult, sweep
from . import executors

__all__ = [
    "Table",
    "Vehicle",
    "atmosphere",
    "solve",
    "solve_problem",
    "solve_full",
    "read_mcap",
    "Result",
    "study",
    "StudyResult",
    "sweep",
    "SweepResult",
    "PROBLEMS",
    "ConfigError",
    "SolveError",
    "HistoryError",
    "OutOfRangeWarning",
    "TrimWarning",
    "InterruptedWarning",
    "__version__",
]
