"""``hsv.sweep``: a parameter sweep as ``hsv study SWEEP.toml`` runs it, its points solved by an
executor (:mod:`hsv.executors`: local rayon threads, Ray, Dask), wave by wave.

Every point's solve, the table and the summary are the Rust library's (``hsv_cli::study::sweep``);
this module hands the waves to the executor and wraps what comes back in a :class:`SweepResult`.
"""

from __future__ import annotations

import csv
import io
import json
import os
import time
from typing import Any, Optional, Union

import numpy as np

from . import _hsv
from ._result import PathLike, _config_source
from .executors import Executor, SweepJob, executor_of


def _column(values: list[str]) -> np.ndarray:
    """A CSV column as float64 when every cell is a number (empty: NaN), else as strings."""
    try:
        return np.array([float(v) if v != "" else np.nan for v in values], dtype=np.float64)
    except ValueError:
        return np.array(values, dtype=object)


class SweepResult:
    """The result of :func:`hsv.sweep`.

    Attributes:
        table: the trade table, dict column -> 1-D array, one entry per point in table order
            (``pd.DataFrame(result.table)``): the columns of ``hsv study``'s
            ``sweep-table.csv`` (``index``, one column per swept field, ``converged``,
            ``propellant_lb``, ``iterations``, ``q_max_psf``, ``alpha_min_deg``,
            ``final_time_s``, ``altitude_final_ft``, ``mass_final_lb``, ``wall_s``,
            ``warm_from``, ``wave``, ``legs_iterations``, ``legs_gamma_end_deg``, ``error``),
            numbers as float64 (empty cells NaN; ``converged`` as strings ``"true"``/``"false"``),
            the others as object arrays.
        points: the rows of ``sweep-table.json`` (per point and leg: terminal constraints,
            optimality, failure, end flight-path angle).
        summary: the ``hsv study SWEEP --json`` object (points, converged, failed, start point,
            iterations, the lowest-propellant converged point, wall time) plus ``executor`` and
            ``threads``.
    """

    def __init__(self, summary: dict, points: list, csv_text: str):
        self.summary = summary
        self.points = points
        self._csv = csv_text
        rows = list(csv.reader(io.StringIO(csv_text)))
        header, body = rows[0], rows[1:]
        self.table = {h: _column([r[k] for r in body]) for k, h in enumerate(header)}

    def to_pandas(self):
        """The table as a ``pandas.DataFrame`` (pandas must be installed)."""
        import pandas as pd

        return pd.DataFrame(self.table)

    def to_csv(self) -> str:
        """The table as the text of ``hsv study``'s ``sweep-table.csv``."""
        return self._csv

    def write_csv(self, path: PathLike) -> None:
        """Write :meth:`to_csv` to ``path`` (atomically: temporary file and rename)."""
        _hsv._sweep_write_csv(self._csv, os.fspath(path))

    def __len__(self) -> int:
        return len(self.points)

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"<hsv.SweepResult: {s.get('points')} points, {s.get('converged')} converged, "
            f"executor {s.get('executor', '?')}>"
        )


def sweep(
    config: Union[PathLike, str],
    executor: Union[Executor, str, None] = None,
    threads: Optional[int] = None,
) -> SweepResult:
    """Run a parameter sweep as ``hsv study SWEEP.toml [--threads N]`` does: the start point
    from the config's guess, then wave after wave, each point warm-started from a solved
    neighbour one step closer to the start.

    Args:
        config: the sweep file (``[sweep]``: ``leg_config``, ``[[sweep.parameter]]``): a path,
            or TOML text (its ``leg_config`` then relative to the current directory).
        executor: where the points are solved: ``None`` or ``"local"`` (this process, the
            points of a wave on rayon threads), an :class:`hsv.executors.RayExecutor` or
            :class:`hsv.executors.DaskExecutor` (or ``"ray"`` / ``"dask"``; one task per point
            of a wave), or any :class:`hsv.executors.Executor`. The table is the same bit for
            bit whichever it is (wall times aside). Workers read the leg configs at the same
            absolute paths.
        threads: rayon threads of the local executor (overrides ``[sweep] threads``; 0: all).

    Returns:
        a :class:`SweepResult`: ``table`` (dict of numpy arrays), ``points``, ``summary``,
        ``to_csv()``, ``write_csv(path)``, ``to_pandas()``.

    Raises:
        hsv.ConfigError: bad sweep or leg config (the message names the file, the field and
            the allowed range).
        OSError: unreadable file.

    Example::

        r = hsv.sweep("data/cases/qlimit-sweep.toml")
        r.table["propellant_lb"], r.summary["converged"]
        r2 = hsv.sweep("data/cases/qlimit-sweep.toml", hsv.executors.RayExecutor())
    """
    kind, source = _config_source(config)
    if kind not in ("path", "toml"):
        raise TypeError("sweep config: expected a path or TOML text")
    ex = executor_of(executor, threads)
    text, file, directory, n, waves, parents, cold, nthreads = _hsv._sweep_prepare(kind, source, threads)
    job = SweepJob(
        text=text,
        file=file,
        directory=directory,
        points=int(n),
        waves=tuple(tuple(w) for w in waves),
        parents=tuple(parents),
        cold=bool(cold),
        threads=int(nthreads),
    )
    t0 = time.perf_counter()
    parts = ex.run_sweep(job)
    wall = time.perf_counter() - t0
    summary_text, points_text, csv_text = _hsv._sweep_assemble(
        job.text, job.file, job.directory, [bytes(p) for p in parts], wall
    )
    summary = json.loads(summary_text)
    summary.update(executor=type(ex).__name__, threads=job.threads)
    return SweepResult(summary, json.loads(points_text), csv_text)
