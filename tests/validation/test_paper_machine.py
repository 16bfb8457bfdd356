"""Regression guard of the paper calibration (issue 5): config/machines/five_axis_motor.yaml
must reproduce the numerical example of the paper within tolerance.

Independent of tools/calibrate_paper.py: the quantities are read back through the public
API (aa.campbell, aa.eigenvalues), the way docs/paper/README.md explains them:
critical speed = forward whirl line meeting the 1x line, decay rate at that speed;
Table I = whirl frequency at standstill. Evaluated on the full model (all 23 Guyan
modes), the model the calibration fitted; stability also with the file's n_modes = 5.
Targets the calibration does not meet are marked xfail(strict=True) with their residual.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import amb_analysis as aa
from amb_model.machine import Machine

ROOT = Path(__file__).resolve().parents[2]
YAML = ROOT / "config" / "machines" / "five_axis_motor.yaml"
RPM = np.pi / 30.0

# key: (paper value, relative tolerance)
TARGETS = {
    "open_crit_f1": (25780.0, 0.02), "open_crit_f2": (54890.0, 0.02),
    "crit_r1": (2990.0, 0.05), "crit_r2": (3880.0, 0.05),
    "decay_r1": (17.4, 0.20), "decay_r2": (28.9, 0.20),
    "crit_c1": (7290.0, 0.02), "crit_c2": (7350.0, 0.02),
    "decay_c1": (20930.0, 0.20), "decay_c2": (20930.0, 0.20),
    "crit_f1": (25860.0, 0.02), "crit_f2": (54810.0, 0.02),
    "decay_f1": (1.86, 0.20), "decay_f2": (1.34, 0.20),
    "rest_r1": (47.9, 0.02), "rest_r2": (60.8, 0.02),
    "rest_f1": (419.0, 0.02), "rest_f2": (855.0, 0.02),
}
# Not met by the calibration (docs/paper/calibration.md): key -> reason. The current fit
# meets all 18 targets, so nothing is expected to fail.
XFAIL: dict[str, str] = {}


@pytest.fixture(scope="module")
def machine() -> Machine:
    return Machine.from_yaml(YAML)


@pytest.fixture(scope="module")
def full(machine) -> Machine:
    return machine.with_model(n_modes=None)


def _forward_crossing(c, j, target_rpm):
    # every 1x crossing, the well-damped controller modes' too (the paper lists them)
    rows = c.crossings()
    crit = np.array([r["speed"] for r in rows])
    modes = np.array([r["mode"] for r in rows], dtype=int)
    mine = crit[modes == j] if crit.size else crit
    if not mine.size:
        return np.nan, np.nan
    speed = mine[np.argmin(np.abs(mine / RPM - target_rpm))]
    return speed / RPM, float(np.interp(speed, c.speeds, c.decay[:, j]))


@pytest.fixture(scope="module")
def values(full) -> dict[str, float]:
    out: dict[str, float] = {}
    # free-free (open loop) critical speeds: fixed point Im s(Omega) = Omega
    s = aa.eigenvalues(full, 0.0, closed_loop=False)
    flex = np.sort(s[s.imag > 2 * np.pi * 50].imag)[:2]
    for key, w in zip(("open_crit_f1", "open_crit_f2"), flex, strict=True):
        for _ in range(30):
            ev = aa.eigenvalues(full, w, closed_loop=False)
            w = ev[np.argmin(np.abs(ev - 1j * w))].imag
        out[key] = w / RPM
    # Table I: standstill whirl frequencies of the lightly damped modes
    s = aa.eigenvalues(full, 0.0)
    mech = s[(s.imag > 1.0) & (s.real > -3000.0)]
    for key, f in zip(("rest_r1", "rest_r2", "rest_f1", "rest_f2"),
                      np.sort(mech.imag)[:4] / (2 * np.pi), strict=True):
        out[key] = f
    # Campbell: mechanical forward modes and controller modes
    c = aa.campbell(full, np.linspace(0.0, 60_000 * RPM, 121))
    cols = sorted((j for j, k in enumerate(c.kind) if k == "forward mechanical"
                   and c.whirl[0, j] > 1.0), key=lambda j: c.whirl[0, j])[:4]
    for j, key in zip(cols, ("r1", "r2", "f1", "f2"), strict=True):
        out[f"crit_{key}"], out[f"decay_{key}"] = _forward_crossing(c, j, TARGETS[f"crit_{key}"][0])
    ctrl = [j for j, k in enumerate(c.kind) if k == "forward controller"
            and 10_000 < c.decay[0, j] < 40_000]
    found = sorted(_forward_crossing(c, j, 7300.0) for j in ctrl)
    found = [f for f in found if np.isfinite(f[0])][:2]
    for key, (rpm, d) in zip(("c1", "c2"), found, strict=False):
        out[f"crit_{key}"], out[f"decay_{key}"] = rpm, d
    return out


def test_element_counts(machine):
    assert machine.rotor.n_elements == 22 and machine.n_nodes == 23
    assert len(machine.rotor.masses) == 3 and len(machine.magnetic_bearings) == 2
    assert machine.model.guyan is True
    for b in machine.magnetic_bearings:
        assert b.sensor_node != b.actuator_node  # not collocated
    core = next(d for d in machine.rotor.masses if d.node == 6)
    assert machine.unbalance[0].node == 6
    assert machine.unbalance[0].me == pytest.approx(core.m * 1e-6, rel=1e-4)


@pytest.mark.parametrize("key", [
    pytest.param(k, marks=pytest.mark.xfail(strict=True, reason=XFAIL[k])) if k in XFAIL else k
    for k in TARGETS])
def test_target(values, key):
    target, tol = TARGETS[key]
    v = values.get(key, np.nan)
    assert np.isfinite(v) and abs(v - target) <= tol * abs(target), (
        f"{key}: model {v:.5g}, paper {target:.5g} (tolerance {100 * tol:.0f} %, "
        f"off by {100 * (v / target - 1):+.2f} %)")


@pytest.mark.parametrize("n_modes", [None, 5])
def test_stable_0_to_40000_rpm(machine, n_modes):
    m = machine.with_model(n_modes=n_modes)
    for rpm in np.linspace(0.0, 40_000.0, 11):
        s = aa.eigenvalues(m, rpm * RPM)
        assert s.real.max() < 0.0, f"unstable at {rpm:.0f} rpm (n_modes={n_modes}): " \
                                   f"max Re s = {s.real.max():.3g}"
