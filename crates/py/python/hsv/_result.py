"""``hsv.solve``, ``hsv.solve_problem``, ``hsv.read_mcap`` and their ``hsv.Result``.

The solves run the Rust pipeline of ``hsv solve`` (``hsv_cli``) with the GIL released; this
module only sorts out the arguments and wraps what comes back in a :class:`Result`.
"""

from __future__ import annotations

import json
import os
import warnings
from typing import Any, Callable, Mapping, Optional, Union

import numpy as np

from . import _hsv
from ._hsv import InterruptedWarning, SolveError

#: What ``progress`` is called with: ``(iteration, cost, violation, optimality, wall_s)``.
ProgressCallback = Callable[[int, float, float, float, float], Any]

PathLike = Union[str, "os.PathLike[str]"]


class Result:
    """A solve's result, or a history file read back (same structure either way).

    Attributes:
        summary: dict. For ``hsv.solve`` the keys of ``hsv solve --leg N --json``
            (``leg``, ``converged``, ``interrupted``, ``iterations``, ``wall_s``, ``cost_lb``,
            ``propellant_lb``, ``final_time_s``, ``final_state`` (named, units in the names),
            ``terminal``, ``q_max_psf``, ``q_within_5psf_fraction``, ``altitude_min_ft``,
            ``optimality``, ``switch_times_s``, ``failure``, ``output``, and ``previous_leg``
            when the previous leg was solved on the way); for ``hsv.solve_problem`` those of
            ``hsv solve --problem NAME --json``. ``hsv.read_mcap`` returns the object stored
            in the file (``extra.solve_summary`` of its ``/summary`` message), or the
            ``/summary`` message itself for files without one.
        histories: dict channel name -> 1-D numpy array, one entry per sample: ``time_s``
            (float64), ``phase`` (int64) and every state, derived, control and costate
            channel (float64; units in the names, e.g. ``altitude_ft``, ``mach``, ``q_psf``).
        channels: dict group -> channel names (``states``, ``derived``, ``controls``,
            ``costates``), in file order.
        iterations: the convergence record, dict field -> 1-D array, one entry per solver
            iteration: ``iteration``, ``level``, ``nodes``, ``cost``, ``final_time``,
            ``violation``, ``optimality``, ``alpha``, ``trust``, ``rejections``, ``fevals``,
            ``jevals``, ``wall_s``.
        mcap_summary: the ``/summary`` message of the history's MCAP file as a dict
            (``source``, ``converged``, ``terminal``, ``channels``, ``config``, ``extra``, ...).
        interrupted: the solve was stopped by Ctrl-C; the histories are its best iterate.
        converged: the solve converged to its tolerances.
        output: the MCAP file written or read, or None.

    ``result["mach"]`` is ``result.histories["mach"]``; ``result.to_pandas()`` gives a
    DataFrame of the histories (pandas must be installed).
    """

    def __init__(self, summary: dict, history: dict, output: Optional[str]):
        self.summary = summary
        self.histories = {"time_s": history["time_s"], "phase": history["phase"], **history["columns"]}
        self.channels = {k: list(v) for k, v in history["channels"].items()}
        self.iterations = dict(history["iterations"])
        self.mcap_summary = json.loads(history["mcap_summary"])
        self.output = output

    @property
    def interrupted(self) -> bool:
        """True when the solve was stopped by Ctrl-C (the histories are its best iterate)."""
        return bool(self.summary.get("interrupted", self.mcap_summary.get("extra", {}).get("interrupted", False)))

    @property
    def converged(self) -> bool:
        """True when the solve converged to its tolerances."""
        return bool(self.summary.get("converged", self.mcap_summary.get("converged", False)))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.histories[name]

    def __contains__(self, name: object) -> bool:
        return name in self.histories

    def keys(self):
        """The channel names (``time_s``, ``phase`` and every channel)."""
        return self.histories.keys()

    def to_pandas(self, what: str = "histories"):
        """A pandas DataFrame of the histories (``what="histories"``, one row per sample,
        ``time_s`` as a column) or of the convergence record (``what="iterations"``).
        Raises ImportError when pandas is not installed."""
        import pandas as pd  # optional dependency

        if what == "histories":
            return pd.DataFrame(self.histories)
        if what == "iterations":
            return pd.DataFrame(self.iterations)
        raise ValueError(f'what `{what}`: expected "histories" or "iterations"')

    def __repr__(self) -> str:
        s = self.summary
        what = f"leg {s['leg']}" if "leg" in s else s.get("problem", self.mcap_summary.get("source", "?"))
        n = len(self.histories["time_s"])
        flags = "converged" if self.converged else "not converged"
        if self.interrupted:
            flags += ", interrupted"
        return (
            f"<hsv.Result {what}: {flags}, {s.get('iterations', '?')} iterations, "
            f"{n} samples, {len(self.histories) - 2} channels>"
        )


def _config_source(config) -> tuple[str, str]:
    if isinstance(config, Mapping):
        return "json", json.dumps(config, allow_nan=True)
    if isinstance(config, os.PathLike):
        return "path", os.fspath(config)
    if isinstance(config, str):
        return ("toml", config) if "\n" in config else ("path", config)
    raise TypeError(
        f"config: expected a path, TOML text or a dict, got {type(config).__name__}"
    )


def _finish(solved, output) -> Result:
    summary_text, history, interrupted = solved
    result = Result(json.loads(summary_text), history, None if output is None else os.fspath(output))
    failure = result.summary.get("failure")
    if interrupted:
        warnings.warn(
            f"solve stopped by Ctrl-C after {result.summary.get('iterations')} iterations: "
            "returning the best iterate (result.interrupted is True)",
            InterruptedWarning,
            stacklevel=3,
        )
    elif failure:
        err = SolveError(f"{failure}; best iterate in the exception's `result`")
        err.result = result
        raise err
    return result


def solve(
    config: Union[PathLike, str, Mapping[str, Any]],
    *,
    leg: Optional[int] = None,
    progress: Optional[ProgressCallback] = None,
    output: Optional[PathLike] = None,
) -> Result:
    """Solve an ascent leg, exactly as ``hsv solve --leg N CONFIG [-o OUTPUT]`` does.

    Args:
        config: the leg configuration: a path (``str`` without a newline, or
            ``pathlib.Path``), TOML text (a ``str`` with newlines), or a dict with the TOML's
            structure. Relative paths inside TOML text or a dict resolve against the current
            directory; inside a file, against the file's directory.
        leg: the leg expected (1 or 2); ``None`` takes the config's ``leg``. A mismatch is an
            ``hsv.ConfigError``.
        progress: called as ``progress(iteration, cost, violation, optimality, wall_s)``
            during the solve, at most every 0.2 s, and once more with the last iteration.
            A leg-2 config that solves leg 1 on the way reports leg 1's iterations first.
            An exception raised by it stops the solve and propagates.
        output: write the history to this MCAP file (atomically), as ``-o`` does.

    Returns:
        an :class:`hsv.Result`: ``summary`` (the ``--json`` keys), ``histories`` (name ->
        numpy array, ``time_s`` and every channel), ``iterations``, ``interrupted``.

    Ctrl-C (KeyboardInterrupt; "interrupt kernel" in Jupyter) stops the solve cleanly after
    the current iteration and *returns* the best iterate so far with
    ``result.interrupted = True`` (and ``summary["interrupted"]``), issuing an
    ``hsv.InterruptedWarning``; the MCAP file, if asked for, holds that iterate. A Ctrl-C
    while a leg-2 config is solving leg 1 on the way (or a leg-3 config leg 2) returns that
    earlier leg's best iterate the same way (``summary["leg"]`` is that leg,
    ``summary["not_started_leg"]`` the one asked for). Python delivers signals to the main thread only: a solve running in
    another thread is not interrupted by Ctrl-C (stop it from ``progress`` by raising
    KeyboardInterrupt there).

    Raises:
        hsv.ConfigError: bad config (TOML syntax, unknown field, value out of range, vehicle
            file, guess); the message names the file and the field.
        OSError: unreadable config or unwritable output file.
        hsv.SolveError: the solver failed; for a step-control failure ``err.result`` holds
            the best iterate (also written to ``output``).

    The GIL is released while the solver runs.

    Example::

        r = hsv.solve("data/cases/leg1.toml", progress=lambda i, c, v, o, t: print(i, c))
        r.summary["propellant_lb"], r["altitude_ft"], r["mach"]
    """
    kind, source = _config_source(config)
    out = None if output is None else os.fspath(output)
    return _finish(_hsv._solve_leg(kind, source, leg, progress, out), output)


def solve_full(
    config: Union[PathLike, str, Mapping[str, Any]],
    *,
    progress: Optional[ProgressCallback] = None,
    output: Optional[PathLike] = None,
) -> Result:
    """Solve the full trajectory on the 9-state model, exactly as
    ``hsv solve --full CONFIG [-o OUTPUT]`` does: the legs of the ``[full]`` section's
    ``legs_config`` (a leg-2 config: legs 1-2; a leg-3 config: legs 1-3, to orbit) are
    solved on the way and joined, then the 9-state problem is solved from them.

    Args:
        config: the ``[full]`` configuration, as for :func:`hsv.solve` (path, TOML text or
            dict); its ``legs_config`` resolves against the file's directory (the current
            directory for text or a dict).
        progress, output: as for :func:`hsv.solve` (the legs' iterations come first).

    Returns:
        an :class:`hsv.Result` whose ``summary`` has the keys of ``hsv solve --full --json``
        (``leg`` = ``"full"``, ``target``, ``propellant_lb``, ``legs_sum_propellant_lb``,
        ``legs_propellant_lb``, ``switch_times_s``, ``terminal``, ...).

    Raises:
        hsv.ConfigError, OSError, hsv.SolveError: as :func:`hsv.solve`. A Ctrl-C while the
        legs are solved on the way raises KeyboardInterrupt (no full-trajectory iterate yet).

    Example::

        r = hsv.solve_full("data/cases/full.toml")       # about 1.5 min
        r.summary["propellant_lb"], r.summary["legs_sum_propellant_lb"], r["gimbal_deg"]
    """
    kind, source = _config_source(config)
    out = None if output is None else os.fspath(output)
    return _finish(_hsv._solve_full(kind, source, progress, out), output)


def solve_problem(
    name: str,
    *,
    progress: Optional[ProgressCallback] = None,
    output: Optional[PathLike] = None,
) -> Result:
    """Solve a benchmark problem from its documented default guess, as
    ``hsv solve --problem NAME [-o OUTPUT]`` does.

    Args:
        name: one of :data:`hsv.PROBLEMS` (brachistochrone, zermelo, orbit-raising,
            double-integrator-switch, bryson-denham, min-time-climb, shuttle-reentry, ...).
        progress, output: as for :func:`hsv.solve`.

    Returns:
        an :class:`hsv.Result` whose ``summary`` has the keys of
        ``hsv solve --problem NAME --json`` (``problem``, ``converged``, ``interrupted``,
        ``iterations``, ``wall_s``, ``cost``, ``final_time_s``, ``terminal``,
        ``switch_times_s``, ``optimality``, ``objective``, ``failure``, ``output``).

    Ctrl-C and errors as for :func:`hsv.solve` (an unknown name is an ``hsv.ConfigError``).

    Example::

        r = hsv.solve_problem("brachistochrone")
        r.summary["final_time_s"]   # 1.8016 s
    """
    out = None if output is None else os.fspath(output)
    return _finish(_hsv._solve_problem(name, progress, out), output)


def read_mcap(path: PathLike) -> Result:
    """Read a history file written by ``hsv solve -o OUT.mcap`` (or ``hsv.solve(output=)``)
    with the Rust reader of the ``hsv`` toolkit.

    Returns an :class:`hsv.Result` with the same structure as :func:`hsv.solve`:
    ``histories`` (``time_s``, ``phase`` and every ``/trajectory``, ``/controls`` and
    ``/costates`` field as numpy arrays), ``iterations`` (the ``/solver/iterations``
    messages), ``mcap_summary`` (the ``/summary`` message) and ``summary`` (the solve's
    ``--json`` object stored in the file).

    Raises OSError for a file that cannot be read, ``hsv.HistoryError`` for one that is not
    a history ``hsv`` wrote (the message names the topic and the message).
    """
    p = os.fspath(path)
    history = _hsv._read_mcap(p)
    mcap_summary = json.loads(history["mcap_summary"])
    summary = mcap_summary.get("extra", {}).get("solve_summary")
    if not isinstance(summary, dict):
        summary = mcap_summary
    return Result(summary, history, p)


#: The benchmark problem names :func:`hsv.solve_problem` accepts.
PROBLEMS: tuple[str, ...] = tuple(_hsv._problem_names())
