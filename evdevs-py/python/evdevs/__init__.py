"""evdevs from Python: Parallel-DEVS simulation of electric and hybrid vehicle powertrains.

A topology (RON) is read into a :class:`Model`, its parameters overridden with
:meth:`Model.set` (the paths of ``evdevs run --set``), and run on a drive cycle::

    import evdevs
    r = evdevs.Model.from_file("models/bev_bolt.ron").run(cycle="udds")
    r.summary["battery_wh_per_km"]      # the keys of ``evdevs run --summary``
    r.series["soc"]                     # numpy arrays, one per column of ``--out``
    r.to_pandas()                       # when pandas is installed

Studies: :func:`sweep` (a study file or dict, on every core), :func:`perf`, :func:`label` and
:func:`optimum`. Every error is an :class:`Error` (``ModelError``, ``CycleError``, ``RunError``,
``StudyError``) with the CLI's message; a run's warnings are :class:`RunWarning` warnings. The
GIL is released while a run, a sweep or a study simulates. See docs/PYTHON.md.
"""

from __future__ import annotations

import json
import math
import numbers
import operator
import os
import threading
import warnings as _warnings
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import CycleError, Error, ModelError, RunError, StudyError, __version__

__all__ = [
    "Cycle",
    "CycleError",
    "Error",
    "Model",
    "ModelError",
    "Result",
    "RunError",
    "RunWarning",
    "StudyError",
    "Table",
    "__version__",
    "column_unit",
    "cycles",
    "label",
    "optimum",
    "perf",
    "sweep",
]

PathLike = Union[str, "os.PathLike[str]"]


class RunWarning(UserWarning):
    """A run went, but not as the cycle asked (a battery at its SOC floor, demand left
    unserved, an empty tank, a missed trace, an energy imbalance let through)."""


def _f64(buf: bytearray) -> np.ndarray:
    return np.frombuffer(buf, dtype=np.float64)


def _optional(module: str, what: str) -> Any:
    """`import module`, or an ImportError saying that `what` needs it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise ImportError(f"{what} needs {module}: pip install {module}") from e


def cycles() -> List[str]:
    """The names of the bundled drive cycles."""
    return list(_native.bundled_cycles())


def column_unit(name: str) -> Optional[str]:
    """The unit of a series column by its name (``"s"``, ``"m/s"``, ``"W"``, ``"1"`` for a
    fraction, ``"0/1"`` for a flag), or None."""
    return _native.column_unit(name)


class Cycle:
    """A validated drive cycle: times [s], speeds [m/s], grades (rise/run).

    ``Cycle("udds")`` or ``Cycle("path/to/cycle.csv")`` resolves a name or a path as
    ``evdevs run --cycle`` does; :meth:`bundled`, :meth:`from_csv` and :meth:`from_arrays`
    are the explicit ways.
    """

    __slots__ = ("_c",)

    def __init__(self, name_or_path: Union[PathLike, "Cycle"]):
        if isinstance(name_or_path, Cycle):
            self._c = name_or_path._c
        elif isinstance(name_or_path, _native.Cycle):
            self._c = name_or_path
        else:
            self._c = _native.Cycle.load(os.fspath(name_or_path))

    @classmethod
    def bundled(cls, name: str) -> "Cycle":
        """A bundled cycle (:func:`cycles`), by case-insensitive name."""
        return cls(_native.Cycle.bundled(name))

    @classmethod
    def from_csv(cls, path: PathLike) -> "Cycle":
        """A cycle from a CSV file with the header ``time_s,speed_mps[,grade]``."""
        return cls(_native.Cycle.from_csv(os.fspath(path)))

    @classmethod
    def from_arrays(
        cls,
        time_s: Sequence[float],
        speed_mps: Sequence[float],
        grade: Optional[Sequence[float]] = None,
        name: str = "arrays",
    ) -> "Cycle":
        """A cycle from 1-D arrays of equal length: times [s] from 0, strictly increasing;
        speeds [m/s] >= 0; grades as rise/run (a flat road when None). Errors name the
        1-based point."""
        cols = [time_s, speed_mps] + ([] if grade is None else [grade])
        raw = []
        for label, c in zip(("time_s", "speed_mps", "grade"), cols):
            if isinstance(c, np.ma.MaskedArray) and np.ma.is_masked(c):
                raise ValueError(f"Cycle.from_arrays: {label} has masked (missing) points")
            a = np.asarray(c)
            if a.dtype.kind not in "biuf":
                raise TypeError(f"Cycle.from_arrays: {label} must hold real numbers, got dtype {a.dtype}")
            a = a.astype(np.float64, copy=False)
            if a.ndim != 1:
                raise ValueError(f"Cycle.from_arrays: {label} must be 1-D, got shape {a.shape}")
            raw.append(np.ascontiguousarray(a).tobytes())
        g = raw[2] if grade is not None else None
        return cls(_native.Cycle._from_bytes(name, raw[0], raw[1], g))

    @property
    def name(self) -> str:
        return self._c.name

    @property
    def duration_s(self) -> float:
        """Duration [s]."""
        return self._c.duration_s

    @property
    def distance_m(self) -> float:
        """Distance at the target speed [m]."""
        return self._c.distance_m

    @property
    def time_s(self) -> np.ndarray:
        """Times [s]."""
        return _f64(self._c._column("time_s"))

    @property
    def speed_mps(self) -> np.ndarray:
        """Target speeds [m/s]."""
        return _f64(self._c._column("speed_mps"))

    @property
    def grade(self) -> np.ndarray:
        """Grades (rise/run)."""
        return _f64(self._c._column("grade"))

    def __len__(self) -> int:
        return len(self._c)

    def __reduce__(self) -> Any:
        # Pickled as its points (multiprocessing, joblib): the same cycle, bit for bit.
        return (_cycle_from_arrays, (self.time_s, self.speed_mps, self.grade, self.name))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Cycle) and self._c == other._c

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return repr(self._c)


def _cycle_from_arrays(time_s: Any, speed_mps: Any, grade: Any, name: str) -> Cycle:
    return Cycle.from_arrays(time_s, speed_mps, grade, name=name)


def _model_from_ron(text: str, path: str, allow_slow: bool) -> "Model":
    return Model.from_str(text, path, allow_slow=allow_slow)


def _cycle_arg(cycle: Any) -> Any:
    # The native module takes its own Cycle, a str or a path, and refuses anything else.
    return cycle._c if isinstance(cycle, Cycle) else cycle


def _path_arg(what: str, p: Any) -> Optional[str]:
    if p is None:
        return None
    if isinstance(p, (str, os.PathLike)):
        return os.fspath(p)
    raise TypeError(f"{what}: expected a path, got {type(p).__name__}")


class Model:
    """A topology, parsed (:meth:`from_file`, :meth:`from_str`), with its overrides.

    Relative paths inside it (sub-topologies, tables, a cycle name's ``cycles/*.csv``) are
    resolved against its file's directory, as ``evdevs run`` does.
    """

    __slots__ = ("_m",)

    def __init__(self, native: "_native.Model"):
        if not isinstance(native, _native.Model):
            raise TypeError("use Model.from_file(path) or Model.from_str(text)")
        self._m = native

    @classmethod
    def from_file(cls, path: PathLike, *, allow_slow: bool = False) -> "Model":
        """Reads a topology file (RON). ``allow_slow`` accepts time steps below 3.6e-5 s."""
        return cls(_native.Model.from_file(os.fspath(path), allow_slow))

    @classmethod
    def from_str(
        cls, text: str, path: Optional[PathLike] = None, *, allow_slow: bool = False
    ) -> "Model":
        """Parses topology text (RON); ``path`` is what messages name and what relative paths
        are resolved against (default ``<string>`` in the working directory)."""
        return cls(_native.Model.from_str(text, _path_arg("path", path), allow_slow))

    def set(self, path: str, value: Any) -> "Model":
        """Overrides one parameter, as ``evdevs run --set PATH=VALUE``: a bool, int, float,
        None, list, or a str holding a RON expression (``"EnergyWh(60000.0)"``). Checked at
        once; a refused value raises :class:`ModelError` and leaves the model unchanged.
        Returns the model, so that calls chain."""
        self._m.set(path, value)
        return self

    def update(self, values: Optional[Mapping[str, Any]] = None, **more: Any) -> "Model":
        """Overrides several parameters together (``{path: value}``), as repeated ``--set``:
        applied in order, then each touched block checked once."""
        merged: Dict[str, Any] = dict(values or {})
        merged.update(more)
        self._m.update(merged)
        return self

    def copy(self) -> "Model":
        """An independent copy."""
        return Model(self._m.copy())

    __copy__ = copy

    def __deepcopy__(self, memo: Any) -> "Model":
        return self.copy()

    def __reduce__(self) -> Any:
        # Pickled as its RON (overrides applied) and its path, which relative paths in it are
        # resolved against: a worker process (multiprocessing, joblib) gets the same model.
        return (_model_from_ron, (self.to_ron(), self.path, self._m.allow_slow))

    @property
    def name(self) -> str:
        """The topology's name (the root of every model path)."""
        return self._m.name

    @property
    def path(self) -> str:
        """The file it was read from."""
        return os.fspath(self._m.path)

    def to_ron(self) -> str:
        """The topology as RON, overrides applied."""
        return self._m.to_ron()

    def check(self, cycle: Any = None, events: Optional[PathLike] = None) -> List[Tuple[str, str]]:
        """Builds the model without running it (every block and wire checked); returns
        ``[(block path, block type)]``. The Driver follows ``cycle`` (default udds)."""
        return list(self._m.check(_cycle_arg(cycle), _path_arg("events", events)))

    def run(
        self,
        cycle: Any = None,
        *,
        events: Optional[PathLike] = None,
        until: Optional[float] = None,
        sample: float = 1.0,
        charge_sustaining: bool = False,
        allow_unbalanced: bool = False,
        strict: bool = False,
    ) -> "Result":
        """Runs the model, as ``evdevs run``: on ``cycle`` (a :class:`Cycle`, a bundled name
        or a CSV path), with the event script ``events`` (RON file), to ``until`` [s]
        (default: the end of the cycle), recording the series every ``sample`` [s].
        ``charge_sustaining`` repeats the cycle until the battery is (FASTSim's rule);
        ``allow_unbalanced`` returns a run whose ledger does not close (with a warning);
        ``strict`` makes any warning a :class:`RunError`. The GIL is released meanwhile."""
        out = self._m._run(
            _cycle_arg(cycle),
            _path_arg("events", events),
            until,
            float(sample),
            bool(charge_sustaining),
            bool(allow_unbalanced),
            bool(strict),
            # Ctrl-C is looked for in the main thread only (where Python delivers it).
            threading.current_thread() is threading.main_thread(),
        )
        result = Result(out)
        for w in result.warnings:
            _warnings.warn(f"{self.path}: {w}", RunWarning, stacklevel=2)
        return result

    def __repr__(self) -> str:
        return repr(self._m)


class Result:
    """A run's outputs: :attr:`summary` (``evdevs run --summary``'s keys), :attr:`series`
    (``--out``'s columns as numpy arrays), :attr:`ledger`, :attr:`components`,
    :attr:`warnings`. Each is read from the run when first asked for."""

    __slots__ = ("_out", "_summary", "_series", "warnings")

    def __init__(self, out: "_native.RunOutput"):
        self._out = out
        self._summary: Optional[Dict[str, Any]] = None
        self._series: Optional[Dict[str, np.ndarray]] = None
        #: Warning messages (also issued as :class:`RunWarning`).
        self.warnings: List[str] = list(out.warnings())

    @property
    def summary(self) -> Dict[str, Any]:
        """The summary: the JSON object ``evdevs run --summary`` writes, as a dict."""
        if self._summary is None:
            self._summary = json.loads(self._out.summary_json())
        return self._summary

    @property
    def series(self) -> Dict[str, np.ndarray]:
        """The time series, one float64 array per column (``time_s`` first), in the order
        of ``evdevs run --out``; units in :attr:`units`."""
        if self._series is None:
            cols = self._out.columns()
            n = self._out.num_rows()
            data = _f64(self._out.series_bytes()).reshape(len(cols), n)
            self._series = {c: data[j] for j, c in enumerate(cols)}
        return self._series

    @property
    def columns(self) -> List[str]:
        """The series' column names, in order."""
        return list(self._out.columns())

    @property
    def units(self) -> Dict[str, Optional[str]]:
        """Each series column's unit (:func:`column_unit`)."""
        return {c: _native.column_unit(c) for c in self._out.columns()}

    @property
    def ledger(self) -> Dict[str, float]:
        """The energy ledger [J]: every source and sink by name (``fuel``,
        ``battery_chemical_out``, ``aero``, ``motor_loss``, …)."""
        return {name: j for name, _side, j in self._out.ledger()}

    @property
    def ledger_sides(self) -> Dict[str, str]:
        """Whether each ledger entry is a ``"source"`` or a ``"sink"``."""
        return {name: side for name, side, _j in self._out.ledger()}

    @property
    def components(self) -> Dict[str, Dict[str, Any]]:
        """Each component's own booking: ``{path: {"kind": block type, "ledger": {name: J}}}``,
        in model order; they sum to :attr:`ledger`."""
        return {
            path: {"kind": kind, "ledger": {n: j for n, _s, j in terms}}
            for path, kind, terms in self._out.components()
        }

    def __len__(self) -> int:
        return self._out.num_rows()

    def to_pandas(self) -> "Any":
        """The series as a pandas DataFrame (``attrs["units"]`` holds the units). Needs
        pandas."""
        pd = _optional("pandas", "Result.to_pandas()")
        df = pd.DataFrame(self.series, copy=False)
        df.attrs["units"] = self.units
        return df

    def to_polars(self) -> "Any":
        """The series as a polars DataFrame. Needs polars."""
        pl = _optional("polars", "Result.to_polars()")
        return pl.DataFrame(self.series)

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"Result({s['topology']} on {s['cycle']}: {s['distance_km']:.3f} km, "
            f"{s['battery_wh_per_km']:.3f} Wh/km, {s['fuel_l_per_100km']:.3f} L/100km, "
            f"{len(self)} samples)"
        )


class Table:
    """A sweep's table: one row per (point, cycle), the columns of ``evdevs sweep --out``
    (``point``, ``cycle``, the parameters, ``status``, the metrics).

    ``table["battery_wh_per_km"]`` is a numpy array: float64 for numbers (``point`` int64),
    a masked array where some rows have no value (their ``status`` says why); text columns
    are arrays of str."""

    __slots__ = ("_t", "_cache")

    def __init__(self, native: "_native.SweepTable"):
        self._t = native
        self._cache: Dict[str, Any] = {}

    @property
    def columns(self) -> List[str]:
        return list(self._t.header())

    def __len__(self) -> int:
        return len(self._t)

    def __contains__(self, name: object) -> bool:
        return name in self._t.header()

    def _column(self, name: str) -> Tuple[np.ndarray, Optional[np.ndarray]]:
        """(values, mask of the missing) of a column."""
        header = self._t.header()
        try:
            j = header.index(name)
        except ValueError:
            raise KeyError(f"{name!r}: not a column of this table; its columns are {', '.join(header)}") from None
        if not self._t.numeric()[j]:
            return np.array(self._t.text_column(j), dtype=str), None
        data, present = self._t.numeric_column(j)
        values = _f64(data)
        if j == 0:
            values = values.astype(np.int64)
        missing = np.frombuffer(present, dtype=np.uint8) == 0
        return values, (missing if missing.any() else None)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._cache:
            values, missing = self._column(name)
            self._cache[name] = values if missing is None else np.ma.masked_array(values, mask=missing)
        return self._cache[name]

    def to_dict(self) -> Dict[str, np.ndarray]:
        """Every column by name."""
        return {c: self[c] for c in self.columns}

    def to_pandas(self) -> "Any":
        """The table as a pandas DataFrame; a numeric column with missing values is of the
        nullable ``Float64`` dtype (``pd.NA``). Needs pandas."""
        pd = _optional("pandas", "Table.to_pandas()")
        cols = {}
        for c in self.columns:
            values, missing = self._column(c)
            cols[c] = values if missing is None else pd.arrays.FloatingArray(values, missing)
        return pd.DataFrame(cols)

    def to_polars(self) -> "Any":
        """The table as a polars DataFrame (missing values null). Needs polars."""
        pl = _optional("polars", "Table.to_polars()")
        cols = {}
        for c in self.columns:
            values, missing = self._column(c)
            if missing is None:
                cols[c] = pl.Series(c, values)
            else:
                cells = [None if m else v for v, m in zip(values.tolist(), missing.tolist())]
                cols[c] = pl.Series(c, cells, dtype=pl.Float64)
        return pl.DataFrame(cols)

    def __repr__(self) -> str:
        return f"Table({len(self)} rows x {len(self.columns)} columns)"


_STUDY_DICT = "<study dict>"


def _plain(x: Any, at: str) -> Any:
    """`x` (a study dict's value at key path `at`) as JSON values: paths as text, numpy
    scalars as numbers; a NaN or an object JSON cannot hold is a StudyError naming the key."""
    where = at or "the study"
    if isinstance(x, Mapping):
        out = {}
        for k, v in x.items():
            if not isinstance(k, str):
                raise StudyError(f"{_STUDY_DICT}: {where}: the key {k!r} is not a str")
            out[k] = _plain(v, f"{at}.{k}" if at else k)
        return out
    if isinstance(x, (list, tuple)):
        return [_plain(v, f"{at}[{i}]") for i, v in enumerate(x)]
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    if isinstance(x, (np.ndarray, np.generic)):
        return _plain(x.tolist(), at)
    if isinstance(x, numbers.Integral):
        return int(x)
    if isinstance(x, numbers.Real):
        f = float(x)
        if not math.isfinite(f):
            raise StudyError(f"{_STUDY_DICT}: {where}: {x!r} is not a finite number")
        return f
    raise StudyError(f"{_STUDY_DICT}: {where}: a {type(x).__name__} cannot be written in a study")


def sweep(study: Union[PathLike, Mapping[str, Any]], *, jobs: Optional[int] = None) -> Table:
    """Runs a study, as ``evdevs sweep``: ``study`` is a study file (RON) or a dict with the
    same fields (an enum with fields as a one-key dict: ``{"Linspace": {"start": 1400,
    "end": 2000, "count": 7}}``; ``"sampling": "Grid"``); a dict's relative paths are
    resolved against the working directory. ``jobs`` threads (default: every core); the
    table is the same whatever their number. The GIL is released; Ctrl-C stops the sweep
    between chunks of points (KeyboardInterrupt)."""
    if jobs is not None:
        jobs = operator.index(jobs)
    if isinstance(study, Mapping):
        text = json.dumps(_plain(study, ""), indent=2)
        where = os.path.join(os.getcwd(), _STUDY_DICT)
        return Table(_native.sweep(where, text, jobs))
    return Table(_native.sweep(_path_arg("study", study), None, jobs))


def _model_arg(model: Any) -> "_native.Model":
    if isinstance(model, Model):
        return model._m
    if isinstance(model, (str, os.PathLike)):
        return Model.from_file(model)._m
    raise TypeError(f"model: expected an evdevs.Model or a topology path, got {type(model).__name__}")


def perf(model: Union[Model, PathLike], *, hold: Optional[float] = None) -> Dict[str, Any]:
    """The performance tests at full pedal, as ``evdevs perf --json``: 0-60 mph and other
    times [s], top speed [km/h], gradeability [%], … (None where not reached, with
    ``reasons``). ``hold``: duration of each held-speed test [s], 10 to 300 (default 60, as
    ``--hold``)."""
    return json.loads(_native.perf(_model_arg(model), None if hold is None else float(hold)))


def label(model: Union[Model, PathLike], *, model_year: Optional[int] = None) -> Dict[str, Any]:
    """The EPA window-sticker label as FASTSim 3.1 computes it, as ``evdevs label --json``."""
    year = None if model_year is None else operator.index(model_year)
    return json.loads(_native.label(_model_arg(model), year))


def optimum(
    model: Union[Model, PathLike],
    cycle: Any,
    *,
    soc_points: Optional[int] = None,
    controls: Optional[int] = None,
    parallel: bool = False,
    allow_infeasible: bool = False,
    replay: bool = True,
) -> Dict[str, Any]:
    """The dynamic-programming optimum of a hybrid's fuel on ``cycle`` (charge-sustaining):
    the keys of ``evdevs optimum --json`` (without ``compare``; the ``replay…`` keys None
    without ``replay``), ``trajectory`` (numpy arrays per step: time_s, speed_mps, demand_w,
    soc, engine_w, motor_w, brake_w, battery_w, fuel_w) and, with ``replay``, ``replay``: the
    whole summary of the schedule played back through the forward model. The
    grid: ``soc_points`` SOC points (default 301) and ``controls`` engine powers per step plus
    off (default 41), as ``--soc-points`` and ``--controls``."""
    o = json.loads(
        _native.optimum(
            _model_arg(model),
            _cycle_arg(cycle),
            None if soc_points is None else operator.index(soc_points),
            None if controls is None else operator.index(controls),
            bool(parallel),
            bool(allow_infeasible),
            bool(replay),
        )
    )
    o["trajectory"] = {k: np.asarray(v, dtype=np.float64) for k, v in o["trajectory"].items()}
    return o
