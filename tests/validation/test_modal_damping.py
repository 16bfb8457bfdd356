"""Modal damping (``model.modal_damping``): the equivalent viscous damping ratio the paper
puts in place of hysteretic damping, given to every retained mode of the natural system.

References:
- closed form: a mass-normalised mode with modal damping ``2 zeta omega`` has the roots
  ``s = -zeta omega +- j omega sqrt(1 - zeta^2)``, so ``-Re(s) / |s| = zeta`` and
  ``|s| = omega`` (the undamped frequency) for every flexible mode of a free-free beam at
  rest, whatever the discretisation;
- an independent computation: the same damping built in physical coordinates,
  ``C = M Phi diag(2 zeta omega) Phi^T M`` from scipy's own ``eigh(K, M)`` of the
  assembled matrices, and the eigenvalues of the full first-order system.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as la
from test_free_free_beam import REFERENCE, free_free

import amb_analysis as aa
from amb_model.assembly import assemble
from amb_model.machine import Machine
from amb_model.plant import modal_plant

ZETA = 0.02


def damped(machine: Machine, zeta: float = ZETA) -> Machine:
    return machine.with_model(modal_damping=zeta)


def flexible_roots(s: np.ndarray) -> np.ndarray:
    """Upper-half-plane roots above the rigid-body cluster, by frequency."""
    s = s[(s.imag > 1.0)]
    return s[np.argsort(np.abs(s))]


@pytest.mark.parametrize(("guyan", "n_modes"), [(False, None), (True, None), (True, 8)],
                         ids=["full", "guyan", "guyan-8-modes"])
def test_every_flexible_mode_of_a_free_free_beam_has_the_ratio_it_sets(guyan, n_modes):
    beam = free_free(guyan=guyan, n_modes=n_modes)
    s = flexible_roots(aa.eigenvalues(damped(beam), 0.0, closed_loop=False))
    s0 = flexible_roots(aa.eigenvalues(beam, 0.0, closed_loop=False))
    assert s.size == s0.size >= 3
    assert -s.real / np.abs(s) == pytest.approx(np.full(s.size, ZETA), rel=1e-8)
    assert np.abs(s) == pytest.approx(s0.imag, rel=1e-9)  # |s| = the undamped omega
    assert s.imag == pytest.approx(s0.imag * np.sqrt(1 - ZETA**2), rel=1e-9)
    assert np.abs(s[:3]) == pytest.approx(REFERENCE, rel=1e-3)  # still the beta-L modes


def test_rigid_body_modes_stay_undamped():
    s = aa.eigenvalues(damped(free_free()), 0.0, closed_loop=False)
    assert np.sum(np.abs(s) < 1e-2) == 4  # two complex rigid modes, double zeros


def test_the_modal_path_matches_the_damping_built_in_physical_coordinates():
    beam = free_free(n=8)
    model = assemble(beam)
    M, K = model.M.toarray(), model.K.toarray()
    w2, phi = la.eigh(K, M)
    w = np.sqrt(np.clip(w2, 0.0, None))
    C = M @ phi @ np.diag(2 * ZETA * w) @ phi.T @ M
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-la.solve(M, K), -la.solve(M, C)]])
    ref = flexible_roots(la.eigvals(A))
    got = flexible_roots(aa.eigenvalues(damped(beam), 0.0, closed_loop=False))
    assert got == pytest.approx(ref, rel=1e-8)


RIG = Path(__file__).resolve().parents[2] / "config/machines/rig_two_bearing.yaml"


@pytest.mark.parametrize("machine", [free_free(), Machine.from_yaml(RIG)], ids=["beam", "rig"])
def test_zero_modal_damping_is_the_undamped_plant_bit_for_bit(machine):
    a, b = modal_plant(machine), modal_plant(damped(machine, 0.0))
    assert np.array_equal(a.A0, b.A0) and np.array_equal(a.A1, b.A1)


def test_the_closed_loop_gains_exactly_the_modal_decay_it_was_given():
    """The rig on its AMBs, controller states included: the sum of the closed loop's
    eigenvalues is the trace of A_CL, so modal damping moves it by exactly
    -sum(2 zeta omega_i) over the retained modes, and nothing else changes."""
    rig = Machine.from_yaml(RIG)
    omega = modal_plant(rig).reduction.basis.frequencies
    s0, s1 = aa.eigenvalues(rig, 0.0), aa.eigenvalues(damped(rig), 0.0)
    assert s0.size == s1.size
    assert np.sum(s1).real - np.sum(s0).real == pytest.approx(-2 * ZETA * omega.sum(),
                                                              rel=1e-7)
    assert abs(np.sum(s1).imag - np.sum(s0).imag) < 1e-6 * omega.sum()
