"""cranestack: the open control stack for overhead cranes, from Python.

The paper's controller (Khatamianfar & Savkin, Sensors 2019) and the other methods of the
``crane`` command, its nonlinear crane simulator, sweeps, gain design and identification. Units
are SI everywhere (m, rad, s, kg, and each drive's command unit: V, N or m/s); the metrics keep
the names of ``metrics.json``, whose few non-SI figures say their unit in their name
(``max_swing_deg``, ``final_error_mm``).

An experiment is given as a path to an experiment file, as TOML text, as an :class:`Experiment`
read before, or by keywords alone; keywords lay overrides over it, by section
(``crane={"load_mass": 2.0}``), by dotted key (``**{"plant.x.coulomb_pos": 46e-4}``) or with
``__`` for the dots (``plant__x__coulomb_pos=46e-4``). What the ``crane`` command refuses is
refused here with the same message, as an :class:`ExperimentError` (a ``ValueError``) naming the
file, the key and the allowed range.

>>> import cranestack as cs
>>> r = cs.run(cs.FAST_TOML, method="zvd-damped")
>>> r.metrics["max_swing_deg"]                      # doctest: +SKIP
>>> r.log["theta_x"]                                # a NumPy array [rad]
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import (
    FAST_TOML,
    SLOW_TOML,
    Command,
    Experiment,
    ExperimentError,
    Measurement,
    SimulationError,
    State,
)

__version__: str = _native.__version__

__all__ = [
    "FAST_TOML",
    "SLOW_TOML",
    "Column",
    "Command",
    "Controller",
    "Experiment",
    "ExperimentError",
    "Measurement",
    "Plant",
    "Result",
    "SimulationError",
    "State",
    "SweepResult",
    "compare",
    "design",
    "experiment",
    "identify",
    "merge",
    "methods",
    "run",
    "sweep",
]

Source = Union[str, "os.PathLike[str]", Experiment, None]


@dataclass(frozen=True)
class Column:
    """One column of a table: its name, SI unit (``""`` for text, ``"-"`` for a pure number)
    and what it is, as the table's schema (``log.json``, ``runs.json``) describes it."""

    name: str
    unit: str
    description: str


def _arrays(columns: Sequence[Tuple[str, str, str, str, Any]]) -> Tuple[Dict[str, np.ndarray], List[Column]]:
    data: Dict[str, np.ndarray] = {}
    cols: List[Column] = []
    for name, unit, doc, kind, values in columns:
        if kind == "f8":
            data[name] = np.frombuffer(values, dtype="<f8")
        elif kind == "i8":
            data[name] = np.frombuffer(values, dtype="<i8")
        else:
            data[name] = np.array(values, dtype=object)
        cols.append(Column(name, unit, doc))
    return data, cols


def _frame(data: Mapping[str, np.ndarray], columns: Sequence[Column]) -> Any:
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas() needs pandas: pip install pandas") from e
    df = pd.DataFrame({c.name: data[c.name] for c in columns})
    df.attrs["units"] = {c.name: c.unit for c in columns}
    df.attrs["descriptions"] = {c.name: c.description for c in columns}
    return df


class Result:
    """A run: what ``crane run`` writes, in memory.

    - ``metrics``: the dict of ``metrics.json``.
    - ``log``: each column of ``log.csv`` by name, as a NumPy array (``float64`` in SI units,
      ``int64`` for counts, ``object`` for names such as ``zone``).
    - ``columns``: the log's :class:`Column` descriptions, in order; ``units`` by name.
    - ``events``: the rows of ``events.csv`` as ``(t [s], kind, detail)``.
    """

    def __init__(self, raw: Mapping[str, Any]):
        self.experiment: str = raw["experiment"]
        self.method: str = raw["method"]
        self.metrics: Dict[str, Any] = json.loads(raw["metrics_json"])
        self.log, self.columns = _arrays(raw["columns"])
        self.events: List[Tuple[float, str, str]] = list(raw["events"])
        self.load_final: Tuple[float, float, float] = tuple(raw["load_final"])  # type: ignore[assignment]
        self.command_units: Tuple[str, str, str] = tuple(raw["command_units"])  # type: ignore[assignment]

    @property
    def units(self) -> Dict[str, str]:
        """Each log column's unit, by name."""
        return {c.name: c.unit for c in self.columns}

    @property
    def completed(self) -> bool:
        """Whether the run completed its plan (``metrics["outcome"] == "completed"``)."""
        return bool(self.metrics.get("outcome") == "completed")

    def to_pandas(self) -> Any:
        """The log as a ``pandas.DataFrame`` (needs pandas); units and descriptions in
        ``df.attrs``."""
        return _frame(self.log, self.columns)

    def __repr__(self) -> str:
        n = len(next(iter(self.log.values()))) if self.log else 0
        return (
            f"Result(experiment={self.experiment!r}, method={self.method!r}, "
            f"outcome={self.metrics.get('outcome')!r}, samples={n})"
        )


def experiment(source: Source = None, method: Optional[str] = None, **overrides: Any) -> Experiment:
    """Reads and validates an experiment (a path, TOML text, or keywords alone) with overrides,
    as ``crane check`` would; raises :class:`ExperimentError` naming what is wrong."""
    return _native.experiment(source, method, **overrides)


def methods() -> Dict[str, str]:
    """Every registered method, name to a line on what it is."""
    return dict(_native.methods())


def run(source: Source = None, method: Optional[str] = None, **overrides: Any) -> Result:
    """Runs an experiment on the simulated crane (``crane run`` without its files): the
    metrics, the log, the events. The GIL is released while it simulates."""
    return Result(_native.run(experiment(source, method, **overrides)))


def compare(
    source: Source = None, methods: Optional[Iterable[str]] = None, **overrides: Any
) -> Dict[str, Result]:
    """Runs the experiment under each method side by side (``crane compare``): the results by
    method, in the order given (default: the paper's I, II, III and the compared methods)."""
    names = list(methods) if methods is not None else list(_native.compared_methods())
    base = experiment(source, None, **overrides)
    exps = [experiment(base, m) for m in names]
    return {m: Result(r) for m, r in zip(names, _native.compare(exps))}


class Controller(_native.Controller):
    """A control stack for one crane: the method with its planner and supervisor, as
    ``crane run`` builds it for the experiment (any method, any crane the files describe:
    voltage, force or speed drives).

    ``Controller(experiment=None, *, method=None, log=False, **overrides)``.

    Each :meth:`step` takes what the encoders read (a :class:`Measurement` or five numbers
    ``x, y, l`` [m], ``theta_x, theta_y`` [rad]) and returns the :class:`Command` to hold over
    the next sample (each drive's unit). Close the loop around your own plant or hardware::

        ctrl = cs.Controller("experiments/fast.toml")
        while not ctrl.done:
            u = ctrl.step(read_encoders())
            write_drives(u.x, u.y, u.l)

    ``metrics()`` and ``result()`` give what ``crane run`` would record of the samples so far
    (with ``log=True``, the log too). ``plan(moves)`` gives it new moves; ``request_stop()``
    brakes to rest; ``reset()`` starts again.

    With ``manual=True`` the method is driven by an operator's stick instead of the plan:
    ``set_stick((x, y, l), suppression=True)``, each a fraction in [-1, 1] of its axis' speed
    limit, sway suppression acting on it (the method's own anti-sway: a shaper, load-swing
    control (39), a regulator); ``metrics()["manual"]`` then has the releases and the time from
    each to the load still.
    """

    def metrics(self, truth: Any = None) -> Dict[str, Any]:
        """The metrics of the samples so far (``metrics.json``'s dict); ``truth`` the true state
        after the last sample where known (a :class:`State` or the :class:`Plant`)."""
        return dict(json.loads(self._result(truth)["metrics_json"]))

    def result(self, truth: Any = None) -> Result:
        """What ``crane run`` records of the samples so far: metrics, events and, with
        ``log=True``, the log."""
        return Result(self._result(truth))


class Plant(_native.Plant):
    """The simulated crane of an experiment: the nonlinear plant (2)-(6) with its drives,
    friction, encoders and injected faults, as ``crane run`` simulates it.

    ``Plant(experiment=None, **overrides)``. ``measurement`` is what the encoders read now,
    ``state`` the true :class:`State`; ``step(command)`` holds the command over ``ts`` and
    returns the next measurement. Serve it to your own controller::

        plant = cs.Plant(cs.FAST_TOML)
        y = plant.measurement
        for _ in range(1000):
            y = plant.step(my_controller(y))
    """


def _parse_shard(shard: Union[str, Tuple[int, int], None]) -> Optional[Tuple[int, int]]:
    if shard is None:
        return None
    if isinstance(shard, str):
        k, sep, n = shard.partition("/")
        if not sep:
            raise ValueError(f"shard {shard!r}: give K/N, for example 1/4")
        try:
            return int(k), int(n)
        except ValueError:
            raise ValueError(f"shard {shard!r}: K and N must be integers") from None
    k, n = shard
    return int(k), int(n)


class SweepResult:
    """A sweep: what ``crane sweep`` writes, in memory.

    - ``summary``: the dict of ``summary.json`` (statistics of each figure, violation counts,
      ``elapsed_s``, ``interrupted``).
    - ``runs``: each column of ``runs.csv`` by name, as a NumPy array; ``columns`` describes them.
    - ``interrupted``: whether it was stopped (Ctrl-C) before every run was done; the runs done
      are kept.
    - ``shard``: ``(K, N)`` for a shard's slice, ``None`` for a whole sweep. Shards merge into
      exactly the whole sweep with :func:`merge`.
    """

    def __init__(self, raw: Mapping[str, Any], shard: Optional[Tuple[int, int]] = None):
        self._raw = dict(raw)
        self.summary: Dict[str, Any] = json.loads(raw["summary_json"])
        self.runs, self.columns = _arrays(raw["columns"])
        self.interrupted: bool = bool(raw["interrupted"])
        self.elapsed_s: float = float(raw["elapsed_s"])
        self.shard = shard
        self._partial: Optional[str] = raw.get("partial_json")

    def to_pandas(self) -> Any:
        """``runs.csv`` as a ``pandas.DataFrame`` (needs pandas)."""
        return _frame(self.runs, self.columns)

    def __reduce__(self) -> Any:
        raw = dict(self._raw)
        raw["columns"] = [(n, u, d, k, bytes(v) if k != "str" else list(v)) for n, u, d, k, v in raw["columns"]]
        return (_rebuild_sweep, (raw, self.shard))

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"SweepResult(method={s.get('method')!r}, runs_done={s.get('runs_done')}, "
            f"runs_requested={s.get('runs_requested')}, shard={self.shard}, interrupted={self.interrupted})"
        )


def _rebuild_sweep(raw: Mapping[str, Any], shard: Optional[Tuple[int, int]]) -> SweepResult:
    raw = dict(raw)
    raw["columns"] = [(n, u, d, k, bytearray(v) if k != "str" else v) for n, u, d, k, v in raw["columns"]]
    return SweepResult(raw, shard)


class _Bar:
    """A progress line on stderr (a notebook shows it in place), at most a few times a second."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.last, self.start = total, enabled, 0.0, time.monotonic()

    def show(self, done: int, failed: int, incomplete: int, final: bool = False) -> None:
        now = time.monotonic()
        if not self.enabled or (not final and now - self.last < 0.25):
            return
        self.last = now
        rate = done / max(now - self.start, 1e-9)
        pct = 100.0 * done / max(self.total, 1)
        line = f"\rsweep: {done}/{self.total} runs ({pct:.0f} %), {failed} failed, {incomplete} incomplete, {rate:.0f} runs/s"
        sys.stderr.write(line + ("\n" if final else ""))
        sys.stderr.flush()


def sweep(
    source: Source = None,
    runs: int = 1000,
    seed: int = 0,
    method: Optional[str] = None,
    *,
    shard: Union[str, Tuple[int, int], None] = None,
    progress: bool = True,
    **overrides: Any,
) -> SweepResult:
    """Runs a robustness sweep (``crane sweep``): ``runs`` cranes drawn from the file's
    ``[sweep]`` ranges, run ``i`` from ``(seed, i)`` alone, on every core with the GIL released.
    ``shard=(K, N)`` (or ``"K/N"``) runs only the K-th of N slices; :func:`merge` joins them.
    Progress shows on stderr (in Jupyter too); Ctrl-C stops it and keeps the finished runs
    (``interrupted`` is then true, and a warning says so)."""
    exp = experiment(source, method, **overrides)
    sh = _parse_shard(shard)
    job = _native.start_sweep(exp, int(runs), int(seed), sh)
    total = job.progress()[3]
    bar = _Bar(total, progress)
    try:
        while not job.wait(0.1):
            bar.show(*job.progress()[:3])
    except KeyboardInterrupt:
        job.cancel()
        job.wait(3600.0)
        import warnings

        warnings.warn(
            f"sweep interrupted: {job.progress()[0]} of {total} runs done; the result keeps them",
            RuntimeWarning,
            stacklevel=2,
        )
    bar.show(*job.progress()[:3], final=True)
    return SweepResult(job.result(), sh)


def merge(parts: Iterable[SweepResult]) -> SweepResult:
    """Joins the shards of one sweep into exactly the sweep run whole (every row, every
    statistic); refuses shards of different experiments, seeds, run counts or versions, and a
    set that misses or repeats a shard."""
    parts = list(parts)
    partials = []
    for p in parts:
        if p._partial is None:
            raise ValueError("merge: every part must be a shard of a sweep (sweep(..., shard=(K, N)))")
        partials.append(p._partial)
    return SweepResult(_native.merge_sweeps(partials), None)


def design(
    source: Source = None,
    *,
    poles: Optional[Sequence[float]] = None,
    lqr: Optional[Sequence[float]] = None,
    observer_poles: Optional[Sequence[float]] = None,
    swing_damping: float = 0.07,
    **overrides: Any,
) -> Dict[str, Any]:
    """Designs gains for the crane the experiment describes (``crane design``): ``poles`` two
    negative feedback poles [rad/s] or ``lqr`` weights on position error, velocity error and
    command; ``observer_poles`` [rad/s]; ``swing_damping`` the pendulum's damping ratio from the
    swing gain (39). Returns ``toml`` (the ``[controller]`` section), ``controller`` (the same as
    a dict, to pass as ``controller=...`` to :class:`Controller` or :func:`run`), ``report``,
    ``poles``, ``margins`` and ``rope`` [m]."""
    d = dict(
        _native.design(
            source,
            poles=None if poles is None else list(poles),
            lqr=None if lqr is None else list(lqr),
            observer_poles=None if observer_poles is None else list(observer_poles),
            swing_damping=swing_damping,
            **overrides,
        )
    )
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        tomllib = None  # type: ignore[assignment]
    if tomllib is not None:
        d["controller"] = tomllib.loads(d["toml"])["controller"]
    return d


def identify(log: Any, crane: Any = None, partial: bool = False) -> Dict[str, Any]:
    """Fits the axis model (7)-(9) with Coulomb friction (15) to a log (``crane identify``):
    ``log`` a CSV path, a :class:`Result`, a ``pandas.DataFrame`` or a mapping of columns.
    Returns ``ok``, ``toml`` (the ``[crane]`` fragment), ``summary``, ``failures`` and
    ``result`` (the dict of ``crane identify --json``)."""
    if isinstance(log, Result):
        log = dict(log.log)
    elif hasattr(log, "to_dict") and hasattr(log, "columns"):
        log = {str(c): np.asarray(log[c], dtype=float) for c in log.columns if log[c].dtype.kind in "fiu"}
    out = dict(_native.identify(log, crane, partial))
    out["result"] = json.loads(out["result"])
    return out
