"""Executors of :func:`hsv.study`: where the samples of a robustness study are flown.

The nominal trajectory is solved once, in the calling process; the sample indices
``0..samples`` are then split into contiguous chunks and each chunk is one *task*: a call of
:func:`fly` with the study's TOML text, the nominal as bytes (:attr:`StudyJob.nominal`:
its leg config, exact initial state, control history and figures) and the index range,
returning the chunk's records as bytes (each record whole: its mode, the flown figures and, in
mode ``reoptimize``, the re-solve's iterations, converged flag, cost and wall time; a versioned
format, bytes of another ``hsv`` version are refused with a ``ValueError``). A task needs
nothing but the installed ``hsv`` wheel
(and, for a leg config naming a ``vehicle.file``, that file at the same absolute path); it
does not solve anything. Every sample depends on (study seed, index) alone, so the study's
results do not depend on the executor, the chunking or the thread counts: they equal the
local rayon run bit for bit.

* :class:`LocalExecutor` (the default): every sample in this process, on rayon threads.
* :class:`RayExecutor`: one Ray task per chunk (``ray`` from PyPI); the nominal goes once
  into Ray's object store.
* :class:`DaskExecutor`: one ``dask.distributed`` task per chunk; the nominal is scattered
  once to every worker.

Parameter sweeps (:func:`hsv.sweep`, or :func:`hsv.study` of a ``[sweep]`` file) go through
the same executors: the points are solved wave by wave (each warm-started from a point of the
wave before), and the points of one wave are independent tasks, each a call of
:func:`solve_point` with the sweep file's text and directory, the point, its wave and its
parent's result as bytes, returning the point's result as bytes (its table row and its
solutions, the warm start of its children). A task reads the sweep's leg configs (and vehicle
files) at the same absolute paths as the caller: on a cluster, a shared file system or the same
checkout on every node. The table equals the local run's bit for bit, wall times aside.

No cluster is started here beyond what Ray and Dask do themselves: connect to yours first
(``ray.init(address=...)``, ``distributed.Client(...)``); see docs/ROBUSTNESS.md,
"Distributed studies". Another engine is a subclass of :class:`Executor` whose
:meth:`Executor.map_tasks` runs a function over a list of argument tuples (and, for studies,
whose :meth:`Executor.run` maps :func:`fly` over :attr:`StudyJob.chunks`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Optional, Sequence

from . import _hsv

__all__ = [
    "StudyJob",
    "SweepJob",
    "Executor",
    "LocalExecutor",
    "RayExecutor",
    "DaskExecutor",
    "fly",
    "solve_point",
    "chunk_ranges",
]


def fly(study_text: str, nominal: bytes, start: int, stop: int, threads: int = 1) -> bytes:
    """One task: fly the samples ``start..stop`` of the study (its TOML text) on the nominal
    (:attr:`StudyJob.nominal`) with ``threads`` rayon threads (0: all cores) and return their
    records as bytes (for :func:`hsv.study` to assemble). The GIL is released meanwhile.

    The nominal's bytes are decoded once per process (a small cache keyed by the bytes): the
    leg problem is rebuilt from the leg config and the nominal flown once and checked bit for
    bit against the solved one (a ``ValueError`` names the figure that differs, e.g. when the
    worker's vehicle file is not the caller's)."""
    return _hsv._study_fly(study_text, nominal, int(start), int(stop), int(threads))


def solve_point(
    text: str,
    file: str,
    directory: str,
    index: int,
    wave: int,
    parent_index: Optional[int] = None,
    parent: Optional[bytes] = None,
) -> bytes:
    """One sweep task: solve point ``index`` of the sweep (its file's text, name and directory)
    in wave ``wave``, warm-started from ``parent`` (the bytes :func:`solve_point` returned for
    point ``parent_index``; ``None``: from the config's guess), and return its result as bytes
    (for :func:`hsv.sweep` to assemble and to pass to its children). The GIL is released
    meanwhile."""
    return _hsv._sweep_point(
        text,
        file,
        directory,
        int(index),
        int(wave),
        None if parent_index is None else int(parent_index),
        None if parent is None else bytes(parent),
    )


def chunk_ranges(samples: int, chunk_size: int) -> list[tuple[int, int]]:
    """``[(0, c), (c, 2c), ..., (k c, samples)]``: the index ranges of chunks of at most
    ``chunk_size`` samples."""
    if chunk_size < 1:
        raise ValueError(f"chunk_size {chunk_size}: must be at least 1")
    return [(a, min(a + chunk_size, samples)) for a in range(0, samples, chunk_size)]


@dataclasses.dataclass(frozen=True)
class StudyJob:
    """What an executor runs.

    Attributes:
        study_text: the study's TOML text (its ``[study]`` section: seed, mode, dispersions).
        nominal: the solved nominal as bytes (picklable; pass once to every worker).
        samples: number of samples (indices ``0..samples``).
        threads: the thread count asked for (``hsv.study(threads=)`` or ``[study] threads``;
            0: all cores). The local executor uses it; distributed ones use their own
            ``threads_per_task``.
    """

    study_text: str
    nominal: bytes
    samples: int
    threads: int = 0

    def chunks(self, chunk_size: int) -> list[tuple[int, int]]:
        """The index ranges of chunks of at most ``chunk_size`` samples."""
        return chunk_ranges(self.samples, chunk_size)


@dataclasses.dataclass(frozen=True)
class SweepJob:
    """What an executor runs for a sweep.

    Attributes:
        text: the sweep file's TOML text.
        file: its name (in error messages).
        directory: the absolute directory its ``leg_config`` is relative to.
        points: number of points (table order ``0..points``).
        waves: the points of each wave, in solve order (the first: the start point).
        parents: per point, the point of an earlier wave it is warm-started from (``None``:
            the start point).
        cold: ``[sweep] cold``: every point from the config's guess.
        threads: the thread count asked for (the local executor's rayon threads; 0: all).
    """

    text: str
    file: str
    directory: str
    points: int
    waves: tuple
    parents: tuple
    cold: bool = False
    threads: int = 0


class Executor:
    """Runs the tasks of a study or a sweep. :meth:`run` returns one :func:`fly` result per
    chunk of a study, in index order (the chunks must cover ``0..job.samples`` in order, each
    once); :meth:`run_sweep` one :func:`solve_point` result per point of a sweep, through
    :meth:`map_tasks`."""

    def run(self, job: StudyJob) -> list[bytes]:  # pragma: no cover - interface
        raise NotImplementedError

    def map_tasks(self, fn: Any, calls: Sequence[tuple]) -> list:  # pragma: no cover - interface
        """``[fn(*args) for args in calls]``, the calls as independent tasks (any order, in
        parallel); the results in the order of ``calls``."""
        raise NotImplementedError

    def run_sweep(self, job: SweepJob) -> list[bytes]:
        """Solve the sweep wave by wave: the points of a wave are one :meth:`map_tasks` of
        :func:`solve_point`, each with its parent's result (the warm start; none for a cold
        sweep). Returns the points' results in table order."""
        results: list[bytes] = [b""] * job.points
        for w, wave in enumerate(job.waves):
            calls = []
            for i in wave:
                p = None if job.cold else job.parents[i]
                parent = None if p is None else results[p]
                calls.append((job.text, job.file, job.directory, i, w, p, parent))
            for i, out in zip(wave, self.map_tasks(solve_point, calls)):
                if not isinstance(out, (bytes, bytearray, memoryview)):
                    raise TypeError(
                        f"{self!r}.map_tasks returned a {type(out).__name__} for sweep point {i}, "
                        "expected the bytes of hsv.executors.solve_point"
                    )
                results[i] = bytes(out)
        return results

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={v!r}" for k, v in vars(self).items() if not k.startswith("_"))
        return f"{type(self).__name__}({fields})"


class LocalExecutor(Executor):
    """Every sample in this process: one :func:`fly` over ``0..samples`` on ``threads`` rayon
    threads (``None``: the job's, i.e. ``hsv.study(threads=)`` or ``[study] threads``; 0: all
    cores). This is ``hsv study``'s own run."""

    def __init__(self, threads: Optional[int] = None):
        self.threads = threads

    def run(self, job: StudyJob) -> list[bytes]:
        threads = job.threads if self.threads is None else self.threads
        return [fly(job.study_text, job.nominal, 0, job.samples, threads)]

    def map_tasks(self, fn: Any, calls: Sequence[tuple]) -> list:
        return [fn(*args) for args in calls]

    def run_sweep(self, job: SweepJob) -> list[bytes]:
        """The sweep as ``hsv study SWEEP.toml`` runs it: in this process, the points of each
        wave on ``threads`` rayon threads."""
        threads = job.threads if self.threads is None else self.threads
        return [bytes(b) for b in _hsv._sweep_local(job.text, job.file, job.directory, int(threads))]


class RayExecutor(Executor):
    """One Ray task per chunk of ``chunk_size`` samples, each asking for ``threads_per_task``
    CPUs and flying its chunk on that many rayon threads. The nominal's bytes are put once in
    the object store.

    Ray must be installed (``pip install ray``). When no Ray instance is connected,
    ``ray.init()`` starts a local one with its defaults; for a cluster, call
    ``ray.init(address="auto")`` (or ``"ray://HEAD:10001"``) before :func:`hsv.study`. Every
    node needs the ``hsv`` wheel (same version) in the Python that runs its Ray workers."""

    def __init__(self, chunk_size: int = 25, threads_per_task: int = 1, **remote_options: Any):
        if threads_per_task < 1:
            raise ValueError(f"threads_per_task {threads_per_task}: must be at least 1")
        self.chunk_size = int(chunk_size)
        self.threads_per_task = int(threads_per_task)
        self.remote_options = remote_options

    def run(self, job: StudyJob) -> list[bytes]:
        import ray

        if not ray.is_initialized():
            ray.init()
        options = {"num_cpus": self.threads_per_task, **self.remote_options}
        task = ray.remote(fly).options(**options)
        nominal = ray.put(job.nominal)
        refs = [
            task.remote(job.study_text, nominal, a, b, self.threads_per_task)
            for a, b in job.chunks(self.chunk_size)
        ]
        return list(ray.get(refs))

    def map_tasks(self, fn: Any, calls: Sequence[tuple]) -> list:
        """One Ray task per call, each asking for ``threads_per_task`` CPUs."""
        import ray

        if not ray.is_initialized():
            ray.init()
        task = ray.remote(fn).options(num_cpus=self.threads_per_task, **self.remote_options)
        return list(ray.get([task.remote(*args) for args in calls]))


class DaskExecutor(Executor):
    """One ``dask.distributed`` task per chunk of ``chunk_size`` samples, each flying its
    chunk on ``threads_per_task`` rayon threads. The nominal's bytes are scattered once to
    every worker.

    ``client`` is a ``distributed.Client``; ``None`` takes the current one
    (``distributed.get_client()``), which must exist. Every worker needs the ``hsv`` wheel
    (same version). The tasks release the GIL, so a worker's threads fly chunks in
    parallel."""

    def __init__(self, client: Any = None, chunk_size: int = 25, threads_per_task: int = 1):
        if threads_per_task < 1:
            raise ValueError(f"threads_per_task {threads_per_task}: must be at least 1")
        self.client = client
        self.chunk_size = int(chunk_size)
        self.threads_per_task = int(threads_per_task)

    def run(self, job: StudyJob) -> list[bytes]:
        client = self.client
        if client is None:
            from distributed import get_client

            client = get_client()
        [nominal] = client.scatter([job.nominal], broadcast=True, hash=False)
        futures = [
            client.submit(fly, job.study_text, nominal, a, b, self.threads_per_task, pure=False)
            for a, b in job.chunks(self.chunk_size)
        ]
        try:
            return list(client.gather(futures))
        finally:
            client.cancel([nominal, *futures])

    def map_tasks(self, fn: Any, calls: Sequence[tuple]) -> list:
        """One ``dask.distributed`` task per call."""
        client = self.client
        if client is None:
            from distributed import get_client

            client = get_client()
        futures = [client.submit(fn, *args, pure=False) for args in calls]
        try:
            return list(client.gather(futures))
        finally:
            client.cancel(futures)


def executor_of(executor: Any, threads: Optional[int]) -> Executor:
    """The executor ``hsv.study`` uses: an :class:`Executor`, or a name (``"local"``,
    ``"ray"``, ``"dask"``, with their defaults), or ``None`` (local)."""
    if executor is None or executor == "local":
        return LocalExecutor(threads)
    if executor == "ray":
        return RayExecutor()
    if executor == "dask":
        return DaskExecutor()
    if isinstance(executor, Executor):
        return executor
    raise TypeError(
        f"executor: expected an hsv.executors.Executor, \"local\", \"ray\", \"dask\" or None, "
        f"got {executor!r}"
    )


def check_chunks(parts: Sequence[Any], executor: Executor) -> list[bytes]:
    """The executor's results as a list of bytes (a clear error otherwise)."""
    out = list(parts)
    for p in out:
        if not isinstance(p, (bytes, bytearray, memoryview)):
            raise TypeError(
                f"{executor!r}.run returned a {type(p).__name__}, expected the bytes of hsv.executors.fly"
            )
    return [bytes(p) for p in out]
