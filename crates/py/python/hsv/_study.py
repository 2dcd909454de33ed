"""``hsv.study``: a robustness study as ``hsv study`` runs it, its samples flown by an
executor (:mod:`hsv.executors`: local rayon threads, Ray, Dask).

The nominal solve, the sample flights and the statistics are the Rust library's
(``hsv_cli::study``); this module sorts out the arguments, hands the chunks to the executor
and wraps what comes back in a :class:`StudyResult`.
"""

from __future__ import annotations

import json
import os
import time
from typing import Any, Mapping, Optional, Union

import numpy as np

from . import _hsv
from ._result import PathLike, _config_source
from .executors import Executor, StudyJob, check_chunks, executor_of


class StudyResult:
    """The result of :func:`hsv.study`.

    Attributes:
        samples: the per-sample table, dict column -> 1-D array, one entry per sample in index
            order (``pd.DataFrame(result.samples)``; with several ``[study] mode``s, one entry
            per sample and mode, sample-major, modes in the order listed, as the CLI's CSV):
            ``index`` (int64), ``mode`` (object array: ``"open_loop"``, ``"closed_loop"`` or
            ``"reoptimize"``), ``status`` (object
            array: ``"ok"`` or the integration error), the outcome columns
            ``final_time_s, q_miss_psf, qdot_miss_psf_s, miss_tol, q_max_psf, q_min_psf,
            time_outside_5psf_s, propellant_lb, altitude_min_ft, altitude_final_ft`` (float64, NaN for a failed
            sample), the re-solve columns of mode ``"reoptimize"`` ``solve_iterations,
            solve_converged, solve_cost_lb, solve_optimality`` (float64: accepted iterations,
            1.0 / 0.0 for converged, total cost J [lb], the optimality measure at the stop
            relative to the leg's cost scale; NaN in the other modes and for a failed re-solve,
            where the CSV's cells are empty; whichever executor flew the samples) and the
            dispersion columns ``cl_relative, cl_additive, cd_relative,
            cd_additive, cm_relative, cm_additive, ct_relative, isp_relative,
            density_relative, initial_altitude_error_ft, initial_speed_error_ft_s,
            initial_flight_path_error_deg, initial_mass_error_lb`` (float64: the constant
            parts of the sample's dispersions). The same values as ``study-samples.csv``.
        summary: the aggregate object of ``hsv study --json``: ``nominal_file``,
            ``nominal_converged``, ``nominal``, ``samples``, ``failed``, ``statistics``,
            ``worst_cases`` (of the first mode), ``modes`` and ``by_mode`` (per mode: ``samples``,
            ``failed``, ``statistics``, ``worst_cases``; mode ``"reoptimize"`` also
            ``solve_iterations`` statistics and ``solve_converged`` count), ``threads``, ``nominal_solve_s``, ``replay_wall_s``,
            ``samples_per_s``, ``flights_per_s`` (samples x modes), plus ``executor`` (not the CLI's output paths ``samples_csv``,
            ``plots``, ``worst_mcaps``: see :meth:`write_csv`).
        statistics: ``summary["statistics"]``: per outcome column, ``mean``, ``sigma``,
            ``min``, ``p1``, ``p5``, ``p50``, ``p95``, ``p99``, ``max`` over the successful
            samples.
        nominal: ``summary["nominal"]``: the nominal trajectory's figures (same columns).
        worst_cases: ``summary["worst_cases"]``: the largest terminal misses, worst first.
        nominal_bytes: the solved nominal as bytes: pass it as ``hsv.study(nominal=...)`` to
            run the same study again (more samples, another executor) without solving.
    """

    def __init__(self, summary: dict, samples: dict, chunks: list[bytes], nominal: bytes, study_text: str):
        self.summary = summary
        self._study_text = study_text
        samples = dict(samples)
        samples["status"] = np.array(samples["status"], dtype=object)
        samples["mode"] = np.array(samples["mode"], dtype=object)
        self.samples = samples
        self.nominal_bytes = nominal
        self._chunks = chunks

    @property
    def statistics(self) -> dict:
        """Per outcome column: mean, sigma, min, p1, p5, p50, p95, p99, max."""
        return self.summary["statistics"]

    @property
    def nominal(self) -> dict:
        """The nominal trajectory's figures (the outcome columns)."""
        return self.summary["nominal"]

    @property
    def worst_cases(self) -> list:
        """The largest terminal misses (``miss_tol``), worst first."""
        return self.summary["worst_cases"]

    def __getitem__(self, column: str) -> np.ndarray:
        """``result["propellant_lb"]`` is ``result.samples["propellant_lb"]``."""
        return self.samples[column]

    def __len__(self) -> int:
        """Number of rows of the per-sample table."""
        return len(self.samples["index"])

    def to_pandas(self):
        """The per-sample table as a pandas DataFrame (pandas must be installed)."""
        import pandas as pd  # optional dependency

        return pd.DataFrame(self.samples)

    def to_csv(self) -> str:
        """The per-sample table as the text of ``hsv study``'s ``study-samples.csv`` (same
        bytes: shortest round-trip floats, so reading it back is exact)."""
        return _hsv._study_csv(self._study_text, self._chunks)

    def write_csv(self, path: PathLike) -> None:
        """Write :meth:`to_csv` to ``path`` (atomically: temporary file and rename)."""
        _hsv._study_write_csv(self._study_text, self._chunks, os.fspath(path))

    def __repr__(self) -> str:
        s = self.summary
        p = self.statistics.get("propellant_lb", {})
        return (
            f"<hsv.StudyResult {s['samples']} samples ({s['failed']} failed), "
            f"propellant_lb mean {p.get('mean', float('nan')):.6g} sigma {p.get('sigma', float('nan')):.3g}, "
            f"executor {s.get('executor', '?')}>"
        )


def study(
    config: Union[PathLike, str, Mapping[str, Any]],
    executor: Union[Executor, str, None] = None,
    samples: Optional[int] = None,
    threads: Optional[int] = None,
    *,
    nominal: Optional[bytes] = None,
) -> StudyResult:
    """Run a robustness study, as ``hsv study CONFIG [--samples N] [--threads N]`` does:
    solve the nominal leg once (here), fly every dispersed sample (through ``executor``),
    and summarise. A ``[sweep]`` file runs :func:`hsv.sweep` instead (as ``hsv study`` does)
    and returns its :class:`hsv.SweepResult`.

    Args:
        config: the study file (``[study]``: ``leg_config``, ``seed``, ``samples``, the
            dispersions): a path, TOML text or a dict (as for :func:`hsv.solve`; its
            ``leg_config`` resolves against the file's directory, the current directory for
            text or a dict).
        executor: where the samples fly: ``None`` or ``"local"`` (this process, rayon
            threads), an :class:`hsv.executors.RayExecutor` or
            :class:`hsv.executors.DaskExecutor` (or ``"ray"`` / ``"dask"`` with their
            defaults), or any :class:`hsv.executors.Executor`. The results are the same bit
            for bit whichever it is.
        samples: number of samples (overrides ``[study] samples``).
        threads: rayon threads of the local executor (overrides ``[study] threads``; 0: all
            cores).
        nominal: the ``nominal_bytes`` of an earlier result of the same study: skip the
            nominal solve (the bytes are checked: rebuilt and flown once, compared bit for
            bit).

    Returns:
        a :class:`StudyResult`: ``samples`` (dict of numpy arrays, one row per sample;
        ``pd.DataFrame(result.samples)``), ``summary``/``statistics``/``nominal``/
        ``worst_cases`` (the values of ``hsv study --json``), ``to_csv()`` (its CSV).

    Raises:
        hsv.ConfigError: bad study or leg config (the message names the file and field).
        OSError: unreadable file.
        hsv.SolveError: the nominal solve failed.

    The GIL is released during the solve and the flights.

    Example::

        r = hsv.study("data/cases/leg2-study.toml", samples=50)
        r.statistics["propellant_lb"]["sigma"], r.to_pandas().describe()
        r2 = hsv.study("data/cases/leg2-study.toml", hsv.executors.RayExecutor(chunk_size=25),
                       nominal=r.nominal_bytes)
    """
    kind, source = _config_source(config)
    if _hsv._is_sweep(kind, source):
        # a [sweep] file: as `hsv study SWEEP.toml`
        from ._sweep import sweep

        if samples is not None or nominal is not None:
            raise TypeError(f"{source}: a sweep file takes neither samples nor nominal")
        return sweep(config, executor, threads)
    ex = executor_of(executor, threads)
    text, _file, nom, n, nthreads, worst, solve_s = _hsv._study_prepare(kind, source, samples, threads, nominal)
    job = StudyJob(study_text=text, nominal=bytes(nom), samples=int(n), threads=int(nthreads))
    t0 = time.perf_counter()
    chunks = check_chunks(ex.run(job), ex)
    wall = time.perf_counter() - t0
    summary_text, columns = _hsv._study_assemble(job.study_text, job.nominal, chunks, worst)
    summary = json.loads(summary_text)
    # one record per sample and mode, index-major: 0, 0, ..., 1, 1, ... (one mode: 0, 1, 2, ...)
    index = columns["index"]
    per = len(index) // job.samples if job.samples else 0
    if per < 1 or not np.array_equal(index, np.repeat(np.arange(job.samples), per)):
        raise RuntimeError(
            f"{ex!r} returned {len(index)} records for {job.samples} samples: its chunks must "
            "cover 0..samples in order, each once"
        )
    summary.update(
        threads=int(nthreads) if nthreads else os.cpu_count(),
        nominal_solve_s=solve_s,
        replay_wall_s=wall,
        samples_per_s=job.samples / wall if wall > 0 else float("inf"),
        flights_per_s=len(index) / wall if wall > 0 else float("inf"),
        executor=type(ex).__name__,
    )
    return StudyResult(summary, columns, chunks, job.nominal, job.study_text)
