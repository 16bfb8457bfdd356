"""``python -m amb_analysis study STUDY.yaml``: a design study from a study file.

The study file (YAML; paths relative to the file)::

    machine: ../config/machines/rig_two_bearing.yaml
    analysis: [least_decay, sensitivity]       # and/or critical_speeds
    speeds_rpm: [0, 20000, 21]                 # START STOP N (least decay, critical speeds)
    sensitivity: {frequencies_hz: [1, 5000, 400], speed_rpm: 0}
    samples: 1000                              # Monte Carlo (tolerance parameters)
    seed: 1
    parameters:
      - {path: "magnetic_bearings[*].sensor.gain", tolerance: 0.10}
      - {path: "magnetic_bearings[*].amplifier.tau", tolerance: 0.20, reciprocal: true}
      - {path: "rotor.masses[1].m", tolerance: 0.05}
      # a grid instead: {path: "magnetic_bearings[*].controller.pid.kc", values: [1, 1.5]}
      #             or: {path: ..., start: 1.0, stop: 2.0, n: 11}

Writes ``study.parquet``, ``study.csv``, ``study.png`` into ``--out`` (default
``out/study``) and prints a summary. Exit status 2 for a bad study or machine file.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from amb_model.machine import Machine, MachineError

from .design_study import Grid, Study, Tolerance, study

RPM = np.pi / 30.0


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ParameterEntry(_Strict):
    path: str
    tolerance: float | None = Field(default=None, ge=0, lt=1)
    reciprocal: bool = False
    per_element: bool = True
    values: list[float] | None = None
    start: float | None = None
    stop: float | None = None
    n: int | None = Field(default=None, ge=1)

    @model_validator(mode="after")
    def _one_kind(self) -> ParameterEntry:
        kinds = [self.tolerance is not None, self.values is not None,
                 self.start is not None or self.stop is not None or self.n is not None]
        if sum(kinds) != 1:
            raise ValueError("give exactly one of: tolerance, values, or start/stop/n")
        if kinds[2] and None in (self.start, self.stop, self.n):
            raise ValueError("a range needs start, stop and n")
        return self

    def to_parameter(self) -> Grid | Tolerance:
        if self.tolerance is not None:
            return Tolerance(self.path, self.tolerance, self.reciprocal, self.per_element)
        if self.values is not None:
            return Grid(self.path, tuple(self.values))
        return Grid(self.path, tuple(np.linspace(self.start, self.stop, self.n)))


class SensitivityEntry(_Strict):
    frequencies_hz: tuple[float, float, int] = (1.0, 5000.0, 400)
    speed_rpm: float = 0.0


class StudyFile(_Strict):
    machine: str
    analysis: list[Literal["least_decay", "sensitivity", "critical_speeds"]] = ["least_decay"]
    speeds_rpm: tuple[float, float, int] = (0.0, 20000.0, 21)
    sensitivity: SensitivityEntry = SensitivityEntry()
    samples: int | None = Field(default=None, ge=1)
    seed: int = 0
    parameters: list[ParameterEntry] = Field(min_length=1)


def _describe(exc: ValidationError) -> str:
    parts = []
    for e in exc.errors():
        where = ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in e["loc"])
        parts.append(f"{where.replace('.[', '[')}: {e['msg']}")
    return "; ".join(parts)


def read_study_file(path: Path) -> tuple[StudyFile, Path]:
    """The validated study file and the machine file it names (ValueError if bad)."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ValueError(f"{path}: cannot read study file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({exc})") from None
    try:
        spec = StudyFile.model_validate(data if data is not None else {})
    except ValidationError as exc:
        raise ValueError(f"{path}: {_describe(exc)}") from None
    machine = Path(spec.machine)
    if not machine.is_absolute():
        machine = Path(path).resolve().parent / machine
    return spec, machine


class RateProgress:
    """``progress(i, n)`` with rate and time left, one line per update on stderr (a live
    line on a terminal, at most one line every few seconds otherwise)."""

    def __init__(self, label: str, stream=None, every: float = 5.0):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.live = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.every = every
        self.t0 = time.perf_counter()
        self.last = -np.inf

    def __call__(self, i: int, n: int) -> None:
        now = time.perf_counter()
        if not self.live and i < n and now - self.last < self.every:
            return
        self.last = now
        dt = max(now - self.t0, 1e-9)
        rate = i / dt
        left = (n - i) / rate if rate > 0 else float("inf")
        width = 30
        bar = "#" * int(width * i / max(n, 1))
        text = (f"{self.label}: [{bar:<{width}}] {i}/{n} ({rate:.1f}/s, "
                f"{'done' if i == n else f'{left:.0f} s left'})")
        if self.live:
            self.stream.write("\r" + text + ("\n" if i == n else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m amb_analysis study",
        description="Design study over machine parameters (grid or Monte Carlo) on Dask.",
    )
    p.add_argument("study_file", type=Path, help="study description (YAML, see the module doc)")
    p.add_argument("--samples", type=int, default=None, help="Monte-Carlo samples (overrides)")
    p.add_argument("--seed", type=int, default=None, help="random seed (overrides)")
    p.add_argument("--scheduler", default="local",
                   help="'local' (LocalCluster on 127.0.0.1, default), 'sync' (plain loop "
                        "in this process) or a scheduler address tcp://host:port")
    p.add_argument("--workers", type=int, default=None,
                   help="local cluster workers (default one per core)")
    p.add_argument("--out", type=Path, default=Path("out") / "study", help="output folder")
    return p


def summary_lines(result: Study) -> list[str]:
    s = result.summary()
    lines = [f"{s['machine']}: {s['kind'].replace('_', ' ')} study, {s['variants']} variants "
             f"over {', '.join(s['parameters'])}; {s['failed']} failed"]
    if "stable_fraction" in s:
        lines.append(f"Stable: {s['stable']} of {s['variants'] - s['failed']} variants "
                     f"({100 * s['stable_fraction']:.1f} %); least decay "
                     f"{s['worst_least_decay']:.4g} 1/s (variant {s['worst_variant']})")
    t = result.table
    ok = t[t["error"].isna()]
    for c in [c for c in t.columns if c.startswith("sensitivity_peak_")
              and not c.startswith("sensitivity_peak_hz_")]:
        v = ok[c].to_numpy(float)
        if v.size:
            zone = ok[c.replace("peak", "zone")]
            lines.append(f"{c}: {v.min():.3f}..{v.max():.3f}; zones "
                         + ", ".join(f"{z} {n}" for z, n in sorted(zone.value_counts().items())))
    for _, r in result.failed.head(3).iterrows():
        lines.append(f"failed variant {r['variant']}: {r['error']}")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        spec, machine_path = read_study_file(args.study_file)
        machine = Machine.from_yaml(machine_path)
        parameters = [p.to_parameter() for p in spec.parameters]
    except (MachineError, ValueError) as exc:
        print(f"error: study: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    a, b, n = spec.speeds_rpm
    f0, f1, nf = spec.sensitivity.frequencies_hz
    is_mc = any(isinstance(p, Tolerance) for p in parameters)
    samples = args.samples if args.samples is not None else spec.samples
    kwargs: dict[str, Any] = {}
    if args.scheduler != "local":
        kwargs["scheduler"] = args.scheduler
    try:
        result = study(
            machine, parameters, spec.analysis,
            samples=samples if is_mc else None,
            seed=args.seed if args.seed is not None else spec.seed,
            speeds=np.linspace(a, b, n) * RPM,
            frequencies_hz=np.logspace(np.log10(f0), np.log10(f1), nf) if f0 > 0 else [f0],
            sensitivity_speed=spec.sensitivity.speed_rpm * RPM,
            workers=args.workers, progress=RateProgress("study: variants"), **kwargs)
    except (MachineError, ValueError) as exc:
        print(f"error: study: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    files = [result.to_parquet(args.out / "study.parquet"), result.to_csv(args.out / "study.csv"),
             result.plot(args.out / "study.png")]
    print("\n".join(summary_lines(result)))
    print("Wrote " + ", ".join(str(f) for f in files))
    return 0


if __name__ == "__main__":
    sys.exit(main())
