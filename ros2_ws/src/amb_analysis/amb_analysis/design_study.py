"""Design studies: a grid or a Monte-Carlo sample over machine parameters, on Dask.

``aa.study(machine, parameters, analysis)`` builds one variant of the machine per point
(parameters named by their path, :mod:`.parameter_paths`), validates each by the schema
(``Machine.from_dict`` of the modified description), runs the analyses on it and returns
a :class:`Study` whose ``table`` is a pandas DataFrame, one row per variant. A variant
that fails (a value the schema refuses, a singular loop) is a row with its ``error``
message; the study goes on.

Analyses (columns they add):

- ``least_decay``: over ``speeds`` [rad/s], the least decay rate ``-Re s`` of every
  closed-loop eigenvalue (``least_decay`` [1/s], ``least_decay_speed_rpm``,
  ``least_decay_whirl_hz``, ``stable``: every decay rate positive at every speed).
- ``sensitivity``: peak of |S| of every bearing's x axis over ``frequencies_hz`` at
  ``sensitivity_speed`` [rad/s] (``sensitivity_peak_<bearing>``,
  ``sensitivity_peak_hz_<bearing>``, ``sensitivity_zone_<bearing>``, ISO 14839-3).
- ``critical_speeds``: forward-whirl crossings of the 1x line over ``speeds``
  (``n_critical_speeds``, ``critical_speed_<k>_rpm`` for the first three, empty when fewer).
- a callable ``f(machine) -> dict`` adds its own columns (it must pickle for a cluster).

Where it runs: ``scheduler=None`` or ``"local"`` starts a ``dask.distributed``
LocalCluster on this machine (one single-threaded worker process per core, bound to
127.0.0.1, no dashboard); ``"tcp://host:port"`` connects to a running scheduler;
``client=`` uses a Dask ``Client`` you made; ``"sync"`` runs a plain loop in this process.
"""

from __future__ import annotations

import itertools
import json
import logging
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from amb_model.machine import Machine

from . import arguments, parameter_paths
from .tracking import default_workers

RPM = np.pi / 30.0
ANALYSES = ("least_decay", "sensitivity", "critical_speeds")
N_CRITICAL = 3  # critical-speed columns in the table


# --------------------------------------------------------------------------- parameters

@dataclass(frozen=True)
class Grid:
    """Grid values of one parameter; with ``[*]`` every matched entry takes the value."""

    path: str
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        vals = arguments.sweep(f"{self.path}: values", self.values)
        object.__setattr__(self, "values", tuple(float(v) for v in vals))


@dataclass(frozen=True)
class Tolerance:
    """Uniform relative scatter ``nominal * (1 + u)``, ``u`` in ``[-rel, rel]``.

    ``reciprocal``: the tolerance is on ``1 / value`` (a bandwidth on a time constant:
    ``tau = tau0 / (1 + u)``). ``per_element``: with ``[*]``, one draw per matched entry
    (each sensor its own gain error); else one draw shared by all.
    """

    path: str
    rel: float
    reciprocal: bool = False
    per_element: bool = True

    def __post_init__(self) -> None:
        rel = arguments.value(f"{self.path}: tolerance", self.rel)
        if not 0 <= rel < 1:
            raise ValueError(f"{self.path}: tolerance must be in [0, 1), got {rel:g}")
        object.__setattr__(self, "rel", rel)


Parameter = Grid | Tolerance


def _base_dict(machine: Machine | dict | str | Path) -> tuple[dict[str, Any], str]:
    if isinstance(machine, (str, Path)):
        machine = Machine.from_yaml(machine)
    if isinstance(machine, dict):
        machine = Machine.from_dict(machine)
    if not isinstance(machine, Machine):
        raise ValueError(f"machine: expected a Machine, a dict or a file, got "
                         f"{type(machine).__name__}")
    return machine.model_dump(), machine.name


def _nominal(base: dict[str, Any], path: str) -> float:
    value = parameter_paths.get(base, path)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"parameter path {path!r}: not a number ({value!r})")
    return float(value)


def variants(base: dict[str, Any], parameters: Sequence[Parameter], samples: int | None = None,
             seed: int = 0) -> tuple[list[dict[str, float]], str, list[str]]:
    """The assignments (concrete path -> value) of every variant, the study kind
    (``"grid"`` or ``"monte_carlo"``) and the parameter columns."""
    if not parameters:
        raise ValueError("parameters: give at least one parameter")
    grids = [p for p in parameters if isinstance(p, Grid)]
    tols = [p for p in parameters if isinstance(p, Tolerance)]
    if len(grids) + len(tols) != len(parameters):
        bad = [type(p).__name__ for p in parameters if not isinstance(p, (Grid, Tolerance))]
        raise ValueError(f"parameters: expected Grid or Tolerance entries, got {bad}")
    if grids and tols:
        raise ValueError("parameters: a study is a grid or a Monte-Carlo sample; do not mix "
                         "Grid and Tolerance parameters")
    if grids:
        if samples is not None:
            raise ValueError("samples: only for a Monte-Carlo study (Tolerance parameters)")
        expanded = [parameter_paths.expand(base, g.path) for g in grids]
        for paths in expanded:
            for p in paths:
                _nominal(base, p)
        out = []
        for combo in itertools.product(*(g.values for g in grids)):
            a: dict[str, float] = {}
            for paths, v in zip(expanded, combo, strict=True):
                a.update(dict.fromkeys(paths, v))
            out.append(a)
        return out, "grid", [g.path for g in grids]
    samples = arguments.count("samples", samples if samples is not None else 100, minimum=1)
    rng = np.random.default_rng(seed)
    columns: list[str] = []
    draws: dict[str, np.ndarray] = {}
    for t in tols:
        paths = parameter_paths.expand(base, t.path)
        shared = rng.uniform(-t.rel, t.rel, samples)
        for p in paths:
            u = rng.uniform(-t.rel, t.rel, samples) if t.per_element else shared
            nominal = _nominal(base, p)
            draws[p] = nominal / (1 + u) if t.reciprocal else nominal * (1 + u)
            columns.append(p)
    out = [{p: float(draws[p][i]) for p in columns} for i in range(samples)]
    return out, "monte_carlo", columns


# --------------------------------------------------------------------------- analyses

@dataclass(frozen=True)
class AnalysisSpec:
    """What to compute on each variant (picklable: it travels to the workers)."""

    analyses: tuple[str | Callable[[Machine], dict[str, Any]], ...]
    speeds: np.ndarray  # rad/s
    frequencies_hz: np.ndarray
    sensitivity_speed: float  # rad/s


#: Mechanical plants kept per process: variants that differ only in their loop (sensor,
#: amplifier, controller) or loads share the assembly, reduction and modal projection.
PLANT_CACHE = 8
_plants: dict[str, Any] = {}

_PLANT_KEYS = ("materials", "rotor", "supports", "stator", "model")
_BEARING_PLANT_KEYS = ("name", "actuator_node", "sensor_node", "stator_actuator_node",
                       "stator_sensor_node", "actuator")


def _plant_key(data: dict[str, Any]) -> str:
    """Everything :func:`amb_model.plant.modal_plant` reads from a machine's dict."""
    part = {k: data.get(k) for k in _PLANT_KEYS}
    part["magnetic_bearings"] = [{k: b.get(k) for k in _BEARING_PLANT_KEYS}
                                 for b in data.get("magnetic_bearings", [])]
    return json.dumps(part, sort_keys=True, default=repr)


def closed_loop_of(machine: Machine):
    """``closed_loop(machine)`` with the mechanical plant from the per-process cache."""
    from amb_model.plant import modal_plant

    from .closed_loop import close_loop, machine_loops

    key = _plant_key(machine.model_dump())
    plant = _plants.get(key)
    if plant is None:
        plant = modal_plant(machine, bearings=True)
        if len(_plants) >= PLANT_CACHE:
            _plants.pop(next(iter(_plants)))
        _plants[key] = plant
    return close_loop(plant, *machine_loops(machine))


def least_decay(machine: Machine, speeds: np.ndarray) -> dict[str, Any]:
    """Least decay rate over every eigenvalue of A_CL at every speed (batched eig)."""
    loop = closed_loop_of(machine)
    s = np.linalg.eigvals(loop.A0[None] + speeds[:, None, None] * loop.A1[None])
    decay = -s.real
    i, j = np.unravel_index(np.argmin(decay), decay.shape)
    return {"least_decay": float(decay[i, j]), "least_decay_speed_rpm": float(speeds[i] / RPM),
            "least_decay_whirl_hz": float(abs(s[i, j].imag) / (2 * np.pi)),
            "stable": bool(np.all(decay > 0))}


def sensitivity_peaks(machine: Machine, frequencies_hz: np.ndarray,
                      speed: float) -> dict[str, Any]:
    from .sensitivity import sensitivity

    out: dict[str, Any] = {}
    for b in machine.magnetic_bearings:
        r = sensitivity(machine, b.name, frequencies_hz, speed)
        out[f"sensitivity_peak_{b.name}"] = r.peak
        out[f"sensitivity_peak_hz_{b.name}"] = r.peak_frequency_hz
        out[f"sensitivity_zone_{b.name}"] = r.zone
    return out


def critical_speeds(machine: Machine, speeds: np.ndarray) -> dict[str, Any]:
    from .campbell import campbell

    crit = campbell(machine, speeds, workers=1).critical_speeds / RPM
    out: dict[str, Any] = {"n_critical_speeds": int(crit.size)}
    for k in range(N_CRITICAL):
        out[f"critical_speed_{k + 1}_rpm"] = float(crit[k]) if k < crit.size else None
    return out


def analyse(machine: Machine, spec: AnalysisSpec) -> dict[str, Any]:
    """Every analysis of ``spec`` on one machine: one dict of scalar columns."""
    out: dict[str, Any] = {}
    for a in spec.analyses:
        if a == "least_decay":
            out.update(least_decay(machine, spec.speeds))
        elif a == "sensitivity":
            out.update(sensitivity_peaks(machine, spec.frequencies_hz, spec.sensitivity_speed))
        elif a == "critical_speeds":
            out.update(critical_speeds(machine, spec.speeds))
        else:
            out.update(a(machine))
    return out


def _error(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"


def evaluate_batch(base: dict[str, Any], batch: list[tuple[int, dict[str, float]]],
                   spec: AnalysisSpec) -> list[dict[str, Any]]:
    """Rows of a batch of variants: ``(index, assignment)`` each; never raises for one
    variant (its row carries the error)."""
    rows = []
    for index, assignment in batch:
        row: dict[str, Any] = {"variant": index}
        try:
            machine = Machine.from_dict(parameter_paths.set_values(base, assignment))
            row.update(analyse(machine, spec))
            row["error"] = None
        except Exception as exc:  # one variant's failure is that row's data
            row["error"] = _error(exc)
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- running

def _batches(items: list, size: int) -> list[list]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def local_cluster(workers: int | None = None, processes: bool = True):
    """A LocalCluster on 127.0.0.1 only (TCP on loopback, also with ``processes=False``), no
    dashboard: ``workers`` single-threaded workers (default one per core)."""
    import dask
    from distributed import LocalCluster

    # a study is many short pure-Python tasks: the workers' statistical profiler (a stack
    # sample every 10 ms) only costs time here
    with dask.config.set({"distributed.worker.profile.enabled": False}):
        return LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1,
                            processes=processes, protocol="tcp://", host="127.0.0.1",
                            dashboard_address=None, silence_logs=logging.WARNING)


def _run_dask(client, base: dict, batches: list[list], spec: AnalysisSpec,
              progress: Callable[[int, int], None] | None, total: int) -> list[dict]:
    from distributed import as_completed

    [base_future] = client.scatter([base], broadcast=True)
    futures = {client.submit(evaluate_batch, base_future, b, spec, pure=False): b
               for b in batches}
    rows: list[dict] = []
    done = 0
    for fut in as_completed(futures):
        batch = futures[fut]
        try:
            rows.extend(fut.result())
        except Exception as exc:  # a lost worker or task: its variants are rows with the error
            rows.extend({"variant": i, "error": _error(exc)} for i, _ in batch)
        fut.release()
        done += len(batch)
        if progress is not None:
            progress(done, total)
    return rows


def run_rows(base: dict, assignments: list[dict[str, float]], spec: AnalysisSpec, *,
             client=None, scheduler: str | None = None, workers: int | None = None,
             batch_size: int | None = None,
             progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """Evaluate every assignment; rows in any order."""
    items = list(enumerate(assignments))
    total = len(items)
    if client is None and scheduler == "sync":
        rows: list[dict] = []
        for b in _batches(items, batch_size or 1):
            rows.extend(evaluate_batch(base, b, spec))
            if progress is not None:
                progress(len(rows), total)
        return rows
    n_workers = workers or default_workers()
    # a few batches per worker: amortises the per-task cost, keeps the load balanced
    size = batch_size or max(1, min(200, total // (8 * n_workers) or 1))
    batches = _batches(items, size)
    if client is not None:
        return _run_dask(client, base, batches, spec, progress, total)
    from distributed import Client

    if scheduler in (None, "local"):
        with local_cluster(workers) as cluster, Client(cluster) as c:
            return _run_dask(c, base, batches, spec, progress, total)
    if isinstance(scheduler, str) and "://" in scheduler:
        with Client(scheduler) as c:
            return _run_dask(c, base, batches, spec, progress, total)
    raise ValueError(f"scheduler: expected 'local', 'sync' or an address such as "
                     f"tcp://host:8786, got {scheduler!r}")


# --------------------------------------------------------------------------- result

@dataclass(frozen=True)
class Study:
    """One row per variant: ``variant``, the parameter values, the analyses' columns and
    ``error`` (empty when the variant ran)."""

    table: Any  # pandas.DataFrame
    kind: str  # "grid" or "monte_carlo"
    parameters: tuple[str, ...]  # parameter columns
    analyses: tuple[str, ...]
    machine_name: str = "machine"
    grid_shape: tuple[int, ...] = field(default=())

    @property
    def failed(self):
        """Rows of the variants that did not run."""
        return self.table[self.table["error"].notna()]

    def summary(self) -> dict[str, Any]:
        t = self.table
        ok = t[t["error"].isna()]
        out: dict[str, Any] = {"machine": self.machine_name, "kind": self.kind,
                               "variants": int(len(t)), "failed": int(len(t) - len(ok)),
                               "parameters": list(self.parameters)}
        if "stable" in t and len(ok):
            stable = ok["stable"].astype(bool)
            out["stable"] = int(stable.sum())
            out["stable_fraction"] = float(stable.mean())
            worst = ok.loc[ok["least_decay"].idxmin()]
            out["worst_variant"] = int(worst["variant"])
            out["worst_least_decay"] = float(worst["least_decay"])
        return out

    def to_parquet(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.table.to_parquet(path, index=False)
        return path

    def to_csv(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.table.to_csv(path, index=False)
        return path

    def plot(self, path: str | Path, metric: str | None = None) -> Path:
        """PNG: stability map (grid of two parameters), a line (one), histograms (Monte
        Carlo)."""
        from .study_figures import plot_study

        return plot_study(self, path, metric)


def _table(rows: list[dict], assignments: list[dict[str, float]], columns: list[str],
           kind: str, patterns: list[str]):
    import pandas as pd

    rows = sorted(rows, key=lambda r: r["variant"])
    records = []
    for r in rows:
        a = assignments[r["variant"]]
        values = ({c: a[parameter_paths_first(a, c)] for c in patterns} if kind == "grid"
                  else {c: a[c] for c in columns})
        records.append({"variant": r["variant"], **values,
                        **{k: v for k, v in r.items() if k not in ("variant", "error")},
                        "error": r.get("error")})
    table = pd.DataFrame.from_records(records)
    if "error" not in table:
        table["error"] = None
    cols = ["variant", *(patterns if kind == "grid" else columns)]
    rest = [c for c in table.columns if c not in cols and c != "error"]
    table = table[[*cols, *rest, "error"]]
    table["error"] = table["error"].astype("string")
    if "stable" in table:
        table["stable"] = table["stable"].astype("boolean")
    if "n_critical_speeds" in table:
        table["n_critical_speeds"] = table["n_critical_speeds"].astype("Int64")
    for c in table.columns:
        if c.startswith("sensitivity_zone_"):
            table[c] = table[c].astype("string")
    return table


def parameter_paths_first(assignment: dict[str, float], pattern: str) -> str:
    """The first concrete path of ``assignment`` that ``pattern`` (maybe with ``[*]``)
    names."""
    tokens = parameter_paths.parse(pattern)
    for p in assignment:
        t = parameter_paths.parse(p)
        if len(t) == len(tokens) and all(a == b or (a == "*" and isinstance(b, int))
                                         for a, b in zip(tokens, t, strict=True)):
            return p
    raise KeyError(pattern)


def study(
    machine: Machine | dict | str | Path,
    parameters: Sequence[Parameter] | Parameter,
    analysis: str | Callable | Iterable[str | Callable] = "least_decay",
    *,
    samples: int | None = None,
    seed: int = 0,
    speeds=None,
    frequencies_hz=None,
    sensitivity_speed: float = 0.0,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    batch_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Study:
    """Run ``analysis`` on every variant of ``machine`` over ``parameters``.

    ``parameters``: :class:`Grid` entries (full factorial grid) or :class:`Tolerance`
    entries (``samples`` Monte-Carlo draws from ``seed``). ``analysis``: one or more of
    ``"least_decay"``, ``"sensitivity"``, ``"critical_speeds"`` or callables
    ``f(machine) -> dict``. ``speeds`` [rad/s] (default 0..20 000 rpm, 21 speeds),
    ``frequencies_hz`` (default 400 log-spaced 1-5000 Hz), ``sensitivity_speed`` [rad/s].
    ``client`` / ``scheduler`` / ``workers`` / ``batch_size``: where and how it runs (see
    the module doc); ``progress(i, n)`` is called as variants finish.
    """
    base, name = _base_dict(machine)
    if isinstance(parameters, (Grid, Tolerance)):
        parameters = [parameters]
    parameters = list(parameters)
    analyses = tuple([analysis] if isinstance(analysis, str) or callable(analysis)
                     else analysis)
    if not analyses:
        raise ValueError("analysis: give at least one analysis")
    for a in analyses:
        if not callable(a) and a not in ANALYSES:
            raise ValueError(f"analysis: expected one of {list(ANALYSES)} or a callable, "
                             f"got {a!r}")
    spec = AnalysisSpec(
        analyses=analyses,
        speeds=arguments.sweep("speeds", np.linspace(0.0, 20000 * RPM, 21)
                               if speeds is None else speeds, ascending=True),
        frequencies_hz=np.sort(arguments.sweep(
            "frequencies_hz", np.logspace(0, np.log10(5000), 400)
            if frequencies_hz is None else frequencies_hz, positive=True)),
        sensitivity_speed=arguments.value("sensitivity_speed", sensitivity_speed),
    )
    if workers is not None:
        workers = arguments.count("workers", workers, minimum=1)
    if batch_size is not None:
        batch_size = arguments.count("batch_size", batch_size, minimum=1)
    assignments, kind, columns = variants(base, parameters, samples, seed)
    rows = run_rows(base, assignments, spec, client=client, scheduler=scheduler,
                    workers=workers, batch_size=batch_size, progress=progress)
    patterns = [p.path for p in parameters]
    table = _table(rows, assignments, columns, kind, patterns)
    shape = tuple(len(p.values) for p in parameters) if kind == "grid" else ()
    return Study(table, kind, tuple(patterns if kind == "grid" else columns),
                 tuple(a if isinstance(a, str) else getattr(a, "__name__", "custom")
                       for a in analyses), name, shape)
