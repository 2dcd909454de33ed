"""Type stubs of the hsv package (the compiled module hsv._hsv, re-exported)."""

from os import PathLike
from typing import Any, Callable, KeysView, Literal, Mapping, Sequence, TypedDict, final, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import executors as executors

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

__version__: str

_Scheme = Literal["draper", "tensor", "linear"]
_SlopeRule = Literal["draper", "monotone"]
_Policy = Literal["clamp", "linear", "error"]
_AtmosphereModel = Literal["us76", "table1km", "smooth"]
_Units = Literal["si", "us"]
_F64 = NDArray[np.float64]

class OutOfRangeWarning(UserWarning):
    """Points lay outside a table's grid (or the atmosphere's altitude range) and were clamped
    or extrapolated; the message names the table, axis, grid range and the points' range."""

class TrimWarning(UserWarning):
    """Rows of a 7-state evaluation had no elevon trim inside the deflection limits."""

class InterruptedWarning(UserWarning):
    """A solve was stopped by Ctrl-C and returned its best iterate (``result.interrupted``)."""

class ConfigError(ValueError):
    """A bad leg configuration or problem name; the message names the file and the field."""

class SolveError(RuntimeError):
    """The solver failed. ``result`` holds the best iterate when there is one (step-control
    failure), else None."""

    result: Result | None

class HistoryError(ValueError):
    """A history could not be built, or a file is not an MCAP history written by hsv."""

@final
class Table:
    """An N-D table (1 to 6 axes) with value and gradient interpolation (hsv-tables).

    ``values`` has shape ``(len(axes[0]), ..., len(axes[-1]))`` or is flat in C order.
    ``scheme``: "draper" (seed V.A.2 dimension reduction), "tensor" (tensor-product cubic
    Hermite, C1) or "linear". ``slopes``: "draper" (Eqs V.1-V.2) or "monotone"
    (Fritsch-Carlson). ``extrapolate``: "clamp", "linear" or "error", or one per axis.
    Raises ValueError for bad axes or values (message names table and axis).
    """

    def __new__(
        cls,
        axes: Sequence[ArrayLike],
        values: ArrayLike,
        scheme: _Scheme = "draper",
        slopes: _SlopeRule = "draper",
        extrapolate: _Policy | Sequence[_Policy] = "clamp",
        names: Sequence[str] | None = None,
        name: str = "table",
    ) -> Table: ...
    @staticmethod
    def load(
        path: str | PathLike[str],
        var: str | None = None,
        scheme: _Scheme = "draper",
        slopes: _SlopeRule = "draper",
        extrapolate: _Policy | Sequence[_Policy] = "clamp",
    ) -> Table:
        """Load a .csv (long form) or .toml table file; ``var`` may be omitted when the file
        has one variable. OSError if unreadable, ValueError for bad content."""
    @overload
    def eval(self, points: ArrayLike, mask: Literal[False] = False) -> tuple[_F64, _F64]:
        """Values (N,) and gradients (N, d) at points (N, d) [and, with mask=True, the (N, d)
        out-of-range mask]. Out-of-range points issue one OutOfRangeWarning per call; with
        extrapolate="error" a ValueError names the point, axis and range; NaN raises."""
    @overload
    def eval(self, points: ArrayLike, mask: Literal[True]) -> tuple[_F64, _F64, NDArray[np.bool_]]: ...
    def __call__(self, points: ArrayLike) -> _F64:
        """Values only (N,) at points (N, d): the cheaper kernel."""
    def _rust_batch_seconds(self, points: ArrayLike, repeat: int = 5, gradient: bool = True) -> float:
        """Benchmark helper (not API): best time of the bare Rust batch on these points."""
    @property
    def ndim(self) -> int: ...
    @property
    def name(self) -> str: ...
    @property
    def axis_names(self) -> list[str]: ...
    @property
    def axes(self) -> list[_F64]: ...
    @property
    def scheme(self) -> _Scheme: ...
    @property
    def slopes(self) -> _SlopeRule: ...
    @property
    def extrapolate(self) -> list[_Policy]: ...

class _AtmosphereResult(TypedDict):
    temperature: _F64
    pressure: _F64
    density: _F64
    speed_of_sound: _F64
    drho_dh: _F64
    d2rho_dh2: _F64
    da_dh: _F64
    out_of_range: NDArray[np.bool_]

def atmosphere(altitude: ArrayLike, model: _AtmosphereModel = "us76", units: _Units = "si") -> _AtmosphereResult:
    """Standard-atmosphere properties and altitude derivatives at GEOMETRIC altitudes [m | ft].

    Returns arrays of the altitude's shape: temperature [K | R], pressure [Pa | psf], density
    [kg/m^3 | slug/ft^3], speed_of_sound [m/s | ft/s], drho_dh, d2rho_dh2, da_dh [1/s] and
    out_of_range (outside -5..1000 km: extrapolated, OutOfRangeWarning).
    """

class _TrimResult(TypedDict):
    delta_e_rad: _F64
    residual: _F64
    converged: NDArray[np.bool_]
    ddelta_e: _F64
    evaluations: NDArray[np.int64]

@final
class Vehicle:
    """Vehicle data and the seed's 7-state (trimmed) and 9-state models (ft, s, slug, lbf, rad)."""

    @staticmethod
    def load(path: str | PathLike[str]) -> Vehicle:
        """Load a vehicle.toml (tables relative to it). OSError / ValueError naming file and field."""
    @staticmethod
    def winged_cone() -> Vehicle:
        """The embedded NASA TM-102610 winged-cone."""
    @property
    def name(self) -> str: ...
    @property
    def reference(self) -> dict[str, float]: ...
    @property
    def limits(self) -> dict[str, float]: ...
    @property
    def rocket(self) -> dict[str, float]: ...
    def seven_state(
        self,
        x: ArrayLike,
        u: ArrayLike,
        *,
        atmosphere: _AtmosphereModel = "smooth",
        j2: bool = False,
        airbreathing: bool = True,
        rocket: bool = False,
        elevon: float | None = None,
        aerodynamics: bool = True,
    ) -> tuple[_F64, _F64, _F64]:
        """x (N, 7) = (r, nu, mu, v1, v2, v3, m), u (N, 3) = (u_a, u_R, alpha) ->
        f (N, 7), f_x (N, 7, 7), f_u (N, 7, 3); 1-D input gives unbatched shapes."""
    def nine_state(
        self,
        x: ArrayLike,
        u: ArrayLike,
        *,
        atmosphere: _AtmosphereModel = "smooth",
        j2: bool = False,
        airbreathing: bool = True,
        rocket: bool = False,
        aerodynamics: bool = True,
    ) -> tuple[_F64, _F64, _F64]:
        """x (N, 9) = (r, nu, mu, v1, v2, v3, theta, q, m), u (N, 4) = (u_a, u_R, delta_e,
        delta_R) -> f (N, 9), f_x (N, 9, 9), f_u (N, 9, 4)."""
    def trim(
        self,
        x: ArrayLike,
        u: ArrayLike,
        *,
        atmosphere: _AtmosphereModel = "smooth",
        j2: bool = False,
        airbreathing: bool = True,
        rocket: bool = False,
    ) -> _TrimResult:
        """Elevon trim of the 7-state model at x (N, 7), u (N, 3)."""
    def aero(self, mach: ArrayLike, alpha_rad: ArrayLike, delta_e_rad: ArrayLike) -> dict[str, _F64]:
        """cl, cd, cm, cmq and partials dcl, dcd, dcm, dcmq (..., 3) wrt (Mach, alpha, delta_e)."""
    def propulsion(self, phi: ArrayLike, mach: ArrayLike, q_psf: ArrayLike) -> dict[str, _F64]:
        """ct_ft2, isp_s and partials dct, disp (..., 3) wrt (phi, Mach, q_psf)."""
    def mass_properties(self, mass_lbm: ArrayLike) -> dict[str, _F64]:
        """iyy_slugft2, diyy_dm, x_cg_ft (aft of the MRC), dx_cg_dm at masses [lbm]."""


# ---- solves and histories (hsv._result over hsv._hsv) ----

_Path = str | PathLike[str]
_Progress = Callable[[int, float, float, float, float], Any]

PROBLEMS: tuple[str, ...]
"""The benchmark problem names `solve_problem` accepts."""

class Result:
    """A solve's result or a history file read back: ``summary`` (the ``hsv solve --json``
    keys), ``histories`` (channel -> array, ``time_s``, ``phase`` and every channel),
    ``channels`` (group -> names), ``iterations`` (field -> array), ``mcap_summary`` (the
    MCAP ``/summary`` message), ``output`` (the MCAP path or None)."""

    summary: dict[str, Any]
    histories: dict[str, NDArray[Any]]
    channels: dict[str, list[str]]
    iterations: dict[str, NDArray[Any]]
    mcap_summary: dict[str, Any]
    output: str | None
    @property
    def interrupted(self) -> bool: ...
    @property
    def converged(self) -> bool: ...
    def __getitem__(self, name: str) -> NDArray[Any]: ...
    def __contains__(self, name: object) -> bool: ...
    def keys(self) -> KeysView[str]: ...
    def to_pandas(self, what: Literal["histories", "iterations"] = "histories") -> Any:
        """A pandas DataFrame of the histories or of the iteration record."""

def solve(
    config: _Path | Mapping[str, Any],
    *,
    leg: int | None = None,
    progress: _Progress | None = None,
    output: _Path | None = None,
) -> Result:
    """Solve an ascent leg as ``hsv solve --leg N CONFIG [-o OUTPUT]``: config is a path,
    TOML text (a str with newlines) or a dict. ``progress(iteration, cost, violation,
    optimality, wall_s)`` is called at most every 0.2 s. Ctrl-C returns the best iterate with
    ``result.interrupted`` (and an InterruptedWarning). Raises ConfigError, OSError,
    SolveError (``err.result`` holds the best iterate of a step-control failure)."""

def solve_problem(
    name: str,
    *,
    progress: _Progress | None = None,
    output: _Path | None = None,
) -> Result:
    """Solve a benchmark problem (one of PROBLEMS) as ``hsv solve --problem NAME``."""

def solve_full(
    config: _Path | Mapping[str, Any],
    *,
    progress: _Progress | None = None,
    output: _Path | None = None,
) -> Result:
    """Solve the full trajectory on the 9-state model as ``hsv solve --full CONFIG``: the
    ``[full]`` config's legs solved on the way and joined (legs 1-2, or 1-3 to orbit)."""

def read_mcap(path: _Path) -> Result:
    """Read a history file written by ``hsv solve -o OUT.mcap`` (the Rust reader)."""

# ---- robustness studies (hsv._study, hsv.executors over hsv._hsv) ----

class StudyResult:
    """A study's result: ``samples`` (column -> array, one row per sample and mode: ``index``,
    ``mode``, ``status``, the outcome, re-solve (``solve_iterations``, ``solve_converged``,
    ``solve_cost_lb``, ``solve_optimality``: NaN outside mode ``reoptimize``) and dispersion columns of
    ``study-samples.csv``), ``summary`` (the
    ``hsv study --json`` object), ``statistics``, ``nominal``, ``worst_cases``,
    ``nominal_bytes`` (the solved nominal, for ``study(nominal=...)``)."""

    summary: dict[str, Any]
    samples: dict[str, NDArray[Any]]
    nominal_bytes: bytes
    @property
    def statistics(self) -> dict[str, dict[str, float]]: ...
    @property
    def nominal(self) -> dict[str, float]: ...
    @property
    def worst_cases(self) -> list[dict[str, Any]]: ...
    def __getitem__(self, column: str) -> NDArray[Any]: ...
    def __len__(self) -> int: ...
    def to_pandas(self) -> Any:
        """The per-sample table as a pandas DataFrame."""
    def to_csv(self) -> str:
        """The per-sample table as the text of ``hsv study``'s ``study-samples.csv``."""
    def write_csv(self, path: _Path) -> None:
        """Write that CSV to ``path`` atomically."""

def study(
    config: _Path | Mapping[str, Any],
    executor: executors.Executor | Literal["local", "ray", "dask"] | None = None,
    samples: int | None = None,
    threads: int | None = None,
    *,
    nominal: bytes | None = None,
) -> StudyResult | SweepResult:
    """Run a robustness study as ``hsv study CONFIG``: the nominal solved once here, the
    samples flown by ``executor`` (local rayon threads by default; Ray or Dask tasks through
    ``hsv.executors``), the same results bit for bit. ``nominal`` reuses an earlier result's
    ``nominal_bytes``. A ``[sweep]`` file runs :func:`sweep` and returns its SweepResult.
    Raises ConfigError, OSError, SolveError."""

class SweepResult:
    """A sweep's result: ``table`` (column -> array, one row per point: the columns of
    ``sweep-table.csv``), ``points`` (the rows of ``sweep-table.json``), ``summary`` (the
    ``hsv study SWEEP --json`` object plus ``executor`` and ``threads``)."""

    summary: dict[str, Any]
    points: list[dict[str, Any]]
    table: dict[str, NDArray[Any]]
    def __len__(self) -> int: ...
    def to_pandas(self) -> Any:
        """The table as a pandas DataFrame."""
    def to_csv(self) -> str:
        """The table as the text of ``hsv study``'s ``sweep-table.csv``."""
    def write_csv(self, path: _Path) -> None:
        """Write that CSV to ``path`` atomically."""

def sweep(
    config: _Path,
    executor: executors.Executor | Literal["local", "ray", "dask"] | None = None,
    threads: int | None = None,
) -> SweepResult:
    """Run a parameter sweep as ``hsv study SWEEP.toml``: the points solved wave by wave, each
    warm-started from a solved neighbour, by ``executor`` (local rayon threads by default; one
    Ray or Dask task per point of a wave), the same table bit for bit. Raises ConfigError,
    OSError."""
