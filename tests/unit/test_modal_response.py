"""Frequency responses from one eigendecomposition (method="modal"/"auto") against one
direct solve per point (method="direct", the reference): agreement to 1e-9 of each
output's amplitude over the sweep on every machine file, and the guard's fallback on a
loop whose pencil is defective."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as la

import amb_analysis as aa
from amb_analysis import modal_response
from amb_model.machine import Machine
from amb_model.plant import anisotropic_parts

ROOT = Path(__file__).resolve().parents[2]
# the modal method is that of the complex-coordinate model: every machine file the same in
# x and y (one that differs is solved directly: test_anisotropic_*, test_per_axis_*)
MACHINE_FILES = [p for p in sorted((ROOT / "config" / "machines").glob("*.yaml")) + [
    ROOT / "tests" / "integration" / "twin_machine.yaml"]
    if not anisotropic_parts(Machine.from_yaml(p))]
RPM = np.pi / 30
RTOL = 1e-9


def assert_close(fast: np.ndarray, ref: np.ndarray) -> None:
    """Relative 1e-9 of each output's (column's) largest amplitude over the sweep."""
    scale = np.abs(ref).max(axis=0)
    assert np.all(scale > 0)
    err = np.abs(fast - ref).max(axis=0) / scale
    assert err.max() <= RTOL, err


@pytest.fixture(scope="module", params=MACHINE_FILES, ids=lambda p: p.stem)
def machine(request) -> Machine:
    return Machine.from_yaml(request.param)


def test_machine_files_found():
    assert len(MACHINE_FILES) >= 3


def test_unbalance_modal_equals_direct(machine):
    speeds = np.linspace(0.0, 25000 * RPM, 300)
    with warnings.catch_warnings():
        warnings.simplefilter("error", aa.ModalFallbackWarning)  # no fallback here
        fast = aa.unbalance_response(machine, speeds, method="modal")
        auto = aa.unbalance_response(machine, speeds)
    ref = aa.unbalance_response(machine, speeds, method="direct")
    for name in ("displacement", "sensor_displacement", "current"):
        assert_close(getattr(fast, name), getattr(ref, name))
        np.testing.assert_array_equal(getattr(auto, name), getattr(fast, name))
    assert np.all(fast.displacement[0] == 0)  # no forcing at rest


@pytest.mark.parametrize("speed_rpm", [0.0, 12000.0])
def test_sensitivity_modal_equals_direct(machine, speed_rpm):
    f = np.logspace(0, np.log10(5000), 300)
    for b in machine.magnetic_bearings:
        for axis in ("x", "y"):
            with warnings.catch_warnings():
                warnings.simplefilter("error", aa.ModalFallbackWarning)
                fast = aa.sensitivity(machine, b.name, f, speed_rpm * RPM, axis, method="modal")
            ref = aa.sensitivity(machine, b.name, f, speed_rpm * RPM, axis, method="direct")
            assert_close((fast.S - 1)[:, None], (ref.S - 1)[:, None])
            assert fast.peak == pytest.approx(ref.peak, rel=RTOL)
            assert fast.peak_frequency_hz == pytest.approx(ref.peak_frequency_hz, rel=1e-6)
            assert fast.zone == ref.zone


def test_method_is_checked(machine):
    with pytest.raises(ValueError, match="method"):
        aa.unbalance_response(machine, [100.0], method="fast")
    with pytest.raises(ValueError, match="method"):
        aa.sensitivity(machine, machine.magnetic_bearings[0].name, [10.0], method="qz")


# ------------------------------------------------------------------ the expansions alone

def _random(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))


def test_pencil_expansion_with_a_singular_B():
    """B singular (an infinite eigenvalue of the pencil, beta = 0): QZ still gives the
    exact resolvent, where B^-1 A does not exist."""
    n = 8
    A, B = _random(n, 1) - 3 * np.eye(n), _random(n, 2)
    B[:, 0] = 0.0  # rank n - 1
    f, C = _random(n, 3)[:, 0], _random(n, 4)[:3]
    e = modal_response.pencil_expansion(A, B, f, C)
    assert np.min(np.abs(e.beta)) < 1e-12
    x = np.linspace(-2, 2, 7)
    ref = np.array([C @ la.solve(xi * B - A, f) for xi in x])
    np.testing.assert_allclose(e(x), ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())


def test_real_form_expansion_equals_the_real_form():
    n = 6
    A = _random(n, 5)
    M = np.block([[A.real, -A.imag], [A.imag, A.real]])
    rng = np.random.default_rng(6)
    f, C = rng.standard_normal(2 * n), rng.standard_normal((2, 2 * n))
    e = modal_response.real_form_expansion(A, f, C)
    x = np.linspace(0.1, 5, 9)
    ref = np.array([C @ la.solve(1j * xi * np.eye(2 * n) - M, f) for xi in x])
    np.testing.assert_allclose(e(x), ref, rtol=1e-11, atol=1e-13 * np.abs(ref).max())
    # a real A: every eigenvalue of M is double, the expansion is still exact
    e = modal_response.real_form_expansion(A.real + 0j, f, C)
    Mr = np.block([[A.real, 0 * A.real], [0 * A.real, A.real]])
    ref = np.array([C @ la.solve(1j * xi * np.eye(2 * n) - Mr, f) for xi in x])
    np.testing.assert_allclose(e(x), ref, rtol=1e-11, atol=1e-13 * np.abs(ref).max())


def test_guard_catches_a_wrong_expansion():
    n = 10
    A, B = _random(n, 7) - 4 * np.eye(n), 1j * np.eye(n)
    f, C = _random(n, 8)[:, 0], _random(n, 9)[:2]
    e = modal_response.pencil_expansion(A, B, f, C)
    x = np.linspace(0.0, 3.0, 50)

    def direct(xi):
        return C @ la.solve(xi * B - A, f)

    good = modal_response.guard(e, x, e(x), np.ones(x.size), direct)
    assert good.ok and good.error < 1e-12
    bad_right = e.right.copy()
    bad_right[3] *= 1 + 1e-8  # one residue off by 1e-8
    bad = modal_response.ModalExpansion(e.alpha, e.beta, e.left, bad_right, e.condition)
    check = modal_response.guard(bad, x, bad(x), np.ones(x.size), direct)
    assert not check.ok and 1e-10 < check.error < 1e-6


# ------------------------------------------------------------------ the fallback

def cancelled_double_pole(a: float = 2 * np.pi * 300) -> Machine:
    """The rig with a controller factor (s + a)^2 / (s + a)^2 in series: the double pole
    is unobservable from the loop, so it stays a 2x2 Jordan block of A_CL at every speed
    (a defective pencil); the frequency responses are the rig's own."""
    data = Machine.from_yaml(ROOT / "config" / "machines" / "rig_two_bearing.yaml").model_dump()
    for b in data["magnetic_bearings"]:
        b["controller"]["tf"] = {"num": [1.0, 2 * a, a * a], "den": [1.0, 2 * a, a * a]}
    return Machine.from_dict(data)


def test_defective_loop_falls_back_to_direct():
    m = cancelled_double_pole()
    speeds = np.linspace(0.0, 20000 * RPM, 120)
    loop = aa.closed_loop(m)
    e = modal_response.pencil_expansion(loop.A0, 1j * np.eye(loop.n_states) - loop.A1,
                                        loop.B_force @ loop.unbalance_force(m), loop.C_sensor)
    assert e.condition > modal_response.MAX_CONDITION  # nearly parallel eigenvectors
    with pytest.warns(aa.ModalFallbackWarning, match="direct solves at all 120 points") as rec:
        auto = aa.unbalance_response(m, speeds)
    assert len([w for w in rec if issubclass(w.category, aa.ModalFallbackWarning)]) == 1
    ref = aa.unbalance_response(m, speeds, method="direct")
    np.testing.assert_array_equal(auto.displacement, ref.displacement)
    np.testing.assert_array_equal(auto.current, ref.current)
    with pytest.raises(aa.ModalAccuracyError, match="accuracy check"):
        aa.unbalance_response(m, speeds, method="modal")

    f = np.logspace(0, np.log10(5000), 200)
    with pytest.warns(aa.ModalFallbackWarning, match="sensitivity"):
        s_auto = aa.sensitivity(m, "A", f)
    s_ref = aa.sensitivity(m, "A", f, method="direct")
    np.testing.assert_array_equal(s_auto.S, s_ref.S)
    assert s_auto.peak == s_ref.peak


def test_defective_loop_fails_the_direct_checks_too(monkeypatch):
    """Without the condition-number screen, the direct solves at the check points alone
    catch the defective loop's modal error (about 6e-9 here, above the guard's 1e-10)."""
    m = cancelled_double_pole()
    speeds = np.linspace(0.0, 20000 * RPM, 120)
    monkeypatch.setattr(modal_response, "MAX_CONDITION", np.inf)
    ref = aa.unbalance_response(m, speeds, method="direct")
    with pytest.warns(aa.ModalFallbackWarning, match="relative error"):
        auto = aa.unbalance_response(m, speeds)
    np.testing.assert_array_equal(auto.displacement, ref.displacement)
