"""Chunks of an orbit recording like the demo's: the old flush pattern against the new one.

``python benchmarks/orbit_recording.py [OUT_DIR]`` writes two .rrd files of one second of
two-bearing samples at 50 kHz (orbits growing through a resonance, currents, a speed
ramp) through :mod:`amb_analysis.orbit_layout`:

- ``before.rrd``: batches of 30 samples, what a 20 Hz flush timer gives when the twin
  runs 1 s of rotor time in about 85 s of wall time (the demo), no traces;
- ``after.rrd``: batches of 0.1 s of samples (the viewer's ``batch_time`` for files),
  with the orbit traces, the currents and the blueprint.

Prints the chunk count and size of each (``rerun rrd stats`` gives the same count).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

DT = 2e-5
N = 50_000
NAMES = ["A.x", "A.y", "B.x", "B.y"]
TOP_RPM = 12_000.0
CLEARANCE_UM = {"A": 250.0, "B": 250.0}


def demo_signals():
    """t [s], displacement (N, 4) [m], current (N, 4) [A], speed [rpm] at 100 Hz."""
    t = np.arange(N) * DT
    omega = TOP_RPM * np.pi / 30 * t / t[-1]  # rad/s, linear run-up
    phase = np.cumsum(omega) * DT
    # orbit radius: a resonance at ~5700 rpm on a slow rise to 60 um at the end; the
    # radius stays below 55 um before 0.9 s, so the last orbit tells the end of the run
    amp = 10e-6 + 50e-6 * t / t[-1] + 20e-6 * np.exp(-((omega - 600.0) / 120.0) ** 2)
    v = np.empty((N, 4))
    for k, lag in enumerate((0.0, 0.3)):
        v[:, 2 * k] = amp * np.cos(phase - lag)
        v[:, 2 * k + 1] = amp * np.sin(phase - lag) - 100e-6 * np.exp(-t / 0.05)
    i = 0.3 * v / 60e-6
    assert amp[t < 0.9].max() < 55e-6 < 59e-6 < amp[-1] * (1 + 1e-9)
    ts = t[::500]
    return t, v, i, ts, omega[::500] * 30 / np.pi


def log_all(rec, batch: int, traces: bool = True) -> None:
    """Log the signals to ``rec`` in batches of ``batch`` samples (the layout first)."""
    from amb_analysis.orbit_layout import (
        OrbitTraces,
        log_currents,
        log_samples,
        log_speed,
        log_static,
        orbit_blueprint,
    )

    t, v, i, ts, rpm = demo_signals()
    tr = OrbitTraces() if traces else None
    if traces:
        rec.send_blueprint(orbit_blueprint(["A", "B"], CLEARANCE_UM))
        log_static(rec, NAMES, CLEARANCE_UM)
    for k in range(0, N, batch):
        sl = slice(k, k + batch)
        if tr is not None:
            tr.speed = float(np.interp(t[sl][-1], ts, rpm)) * np.pi / 30
        log_samples(rec, NAMES, t[sl], v[sl], tr)
        if traces:
            log_currents(rec, NAMES, t[sl], i[sl])
        m = (ts >= t[sl][0]) & (ts <= t[sl][-1])
        if m.any():
            log_speed(rec, ts[m], rpm[m])


def write(path: Path, batch: int, traces: bool) -> Path:
    """A file: ``log_all`` into ``path``."""
    import rerun as rr

    from amb_analysis.orbit_layout import orbit_blueprint

    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("amb_orbits")
    rec.save(path, default_blueprint=orbit_blueprint(["A", "B"], CLEARANCE_UM)
             if traces else None)
    log_all(rec, batch, traces)
    rec.flush(timeout_sec=30.0)
    rec.disconnect()
    return path


def chunk_count(path: Path) -> int:
    from rerun.chunk import RrdReader

    return sum(1 for _ in RrdReader(str(path)).stream().to_chunks())


def main(argv: list[str]) -> None:
    out = Path(argv[1]) if len(argv) > 1 else Path("out/bench")
    for name, batch, traces in (("before", 30, False), ("after", 5000, True)):
        p = write(out / f"{name}.rrd", batch, traces)
        print(f"{name}: {chunk_count(p)} chunks, {p.stat().st_size / 1e6:.1f} MB ({p})")


if __name__ == "__main__":
    main(sys.argv)
