"""Free-free uniform Euler-Bernoulli beam (docs/validation.md case 2): checks the element, Guyan
condensation and modal truncation.

Steel E = 211 GPa, nu = 0.3, rho = 7810 kg/m^3; solid OD 50 mm, L = 1.5 m, no supports.
Closed form: omega_n = (beta_n L)^2 / L^2 sqrt(EI / rho A), beta_n L = 4.7300, 7.8532,
10.9956 -> 646.06, 1780.89, 3491.26 rad/s, plus two rigid-body modes at 0 (translation and
tilt; complex coordinates, so two, each a double zero of the state matrix).

Run with ``-s`` to see the convergence tables (elements, retained modes, Guyan).
"""

from __future__ import annotations

import numpy as np
import pytest

import amb_analysis as aa
from amb_model.machine import Machine
from amb_model.plant import modal_plant

E, NU, RHO = 2.11e11, 0.3, 7810.0
OD, LENGTH = 0.05, 1.5
AREA, INERTIA = np.pi * OD**2 / 4, np.pi * OD**4 / 64
BETA_L = np.array([4.7300, 7.8532, 10.9956])  # roots of cos(bL) cosh(bL) = 1
REFERENCE = np.array([646.06, 1780.89, 3491.26])  # rad/s, docs/validation.md case 2
TOL = 1e-3  # docs/validation.md: 0.1 % "with enough elements"
N_ELEMENTS = 16  # mode 3 error 1.5e-4 (full) / 2.5e-4 (Guyan); 12 elements give 4.6e-4 / 9.0e-4


def free_free(n: int = N_ELEMENTS, guyan: bool = False, n_modes: int | None = None) -> Machine:
    return Machine.from_dict({
        "name": "free_free_beam",
        "materials": {"steel": {"E": E, "nu": NU, "rho": RHO}},
        "rotor": {
            "beam_theory": "euler_bernoulli",
            "elements": [{"length": LENGTH, "od": OD, "material": "steel", "n": n}],
        },
        "model": {"guyan": guyan, "n_modes": n_modes},
    })


def flexible(s: np.ndarray, count: int = 3) -> np.ndarray:
    """The lowest ``count`` forward frequencies above the rigid-body cluster [rad/s]."""
    w = np.sort(s.imag[s.imag > 1.0])
    return w[:count]


def errors(n: int, guyan: bool = False) -> np.ndarray:
    w = flexible(aa.eigenvalues(free_free(n, guyan), 0.0, closed_loop=False))
    return w / REFERENCE[: w.size] - 1


def test_the_reference_values_are_the_beta_L_closed_form():
    w = BETA_L**2 / LENGTH**2 * np.sqrt(E * INERTIA / (RHO * AREA))
    assert w == pytest.approx(REFERENCE, rel=2e-5)


@pytest.mark.parametrize("guyan", [False, True], ids=["full", "guyan"])
def test_first_three_free_free_frequencies_match_the_beta_L_closed_form(guyan):
    w = flexible(aa.eigenvalues(free_free(guyan=guyan), 0.0, closed_loop=False))
    assert w == pytest.approx(REFERENCE, rel=TOL)


def test_a_free_beam_has_exactly_two_rigid_body_modes_at_zero_frequency():
    s = aa.eigenvalues(free_free(), 0.0, closed_loop=False)
    # Two complex-coordinate rigid modes, each a double zero of the state matrix: four
    # eigenvalues. A double zero is a Jordan block, so eig() returns it only to about
    # sqrt(eps) * |A|^(1/2) (measured 7e-5 rad/s with 16 elements); 1e-2 rad/s is still
    # 6e4 times below the first flexible mode.
    near_zero = s[np.abs(s) < 1e-2]
    assert near_zero.size == 4
    assert np.min(np.abs(s[np.abs(s) >= 1e-2])) == pytest.approx(REFERENCE[0], rel=TOL)


def test_free_free_error_falls_with_the_number_of_elements_like_h_to_the_fourth():
    counts = [2, 4, 8, 16, 32]
    table = np.array([np.pad(errors(n), (0, 3 - errors(n).size), constant_values=np.nan)
                      for n in counts])
    print("\nfree-free EB beam, relative frequency error vs closed form (full model)")
    print(f"{'elements':>8} {'mode 1':>10} {'mode 2':>10} {'mode 3':>10}")
    for n, row in zip(counts, table, strict=True):
        print(f"{n:8d} " + " ".join(f"{e:10.2e}" for e in row))
    # consistent mass: frequencies are upper bounds and converge from above
    assert np.all(table[np.isfinite(table)] > 0)
    assert np.all(np.diff(table, axis=0)[np.isfinite(np.diff(table, axis=0))] < 0)
    # halving h from 8 to 16 to 32 elements: each error drops by > 5 (h^4 would be 16;
    # measured 9-15)
    for mode in range(3):
        ratios = table[2:-1, mode] / table[3:, mode]
        assert np.all(ratios > 5), (mode, ratios)
    assert table[-1] == pytest.approx(np.zeros(3), abs=1e-5)  # 32 elements: 6e-7 .. 8e-6


def point_receptance(machine: Machine, omega: float, node: int = 0) -> complex:
    """Translation at ``node`` per unit force at ``node`` at frequency omega [m/N]."""
    plant = modal_plant(machine, bearings=False)
    A = plant.A(0.0)
    rhs = plant.B_force[:, 2 * node]
    z = np.linalg.solve(1j * omega * np.eye(A.shape[0]) - A, rhs)
    return complex(plant.C_nodes[node] @ z)


def test_modal_truncation_keeps_retained_frequencies_and_its_receptance_error_falls_with_modes():
    # n_modes counts complex modes with the two rigid-body modes first: n_modes = 2 + r keeps
    # r flexible modes. The retained frequencies are exact eigenpairs of the full model (the
    # basis is eigh(K, M)); what truncation loses is the missing modes' static flexibility,
    # seen in the end-point receptance below the first mode (omega = 300 rad/s).
    omega = 300.0
    full_w = flexible(aa.eigenvalues(free_free(), 0.0, closed_loop=False))
    full_h = point_receptance(free_free(), omega)
    counts = [3, 4, 5, 6, 8, 12, 20]
    rows = []
    for n in counts:
        m = free_free(n_modes=n)
        w = flexible(aa.eigenvalues(m, 0.0, closed_loop=False))
        rows.append((n, w.size, np.max(np.abs(w / full_w[: w.size] - 1)),
                     np.max(np.abs(w / REFERENCE[: w.size] - 1)),
                     abs(point_receptance(m, omega) / full_h - 1)))
    print("\nfree-free EB beam, 16 elements, modal truncation (n_modes includes 2 rigid modes)")
    print(f"{'n_modes':>7} {'flex kept':>9} {'freq vs full':>12} {'freq vs ref':>11} "
          f"{'H(300) error':>12}")
    for n, kept, wf, wr, h in rows:
        print(f"{n:7d} {kept:9d} {wf:12.1e} {wr:11.2e} {h:12.2e}")
    kept = [r[1] for r in rows]
    assert kept == [min(n - 2, 3) for n in counts]
    assert max(r[2] for r in rows) < 1e-9  # retained modes are exact
    h_err = np.array([r[4] for r in rows])
    assert np.all(np.diff(h_err) < 0)  # falls with every mode added
    assert h_err[0] > 1e-3  # one flexible mode: receptance visibly off
    # a point force at the free end excites every mode: the error falls only algebraically
    # (measured 6.2e-2 with 1 flexible mode, 3.7e-4 with 10, 6.5e-5 with 18)
    assert h_err[-1] < 1e-4


def test_guyan_error_on_the_free_free_beam_is_upward_small_and_falls_with_elements():
    counts = [4, 8, 16, 32]
    shift = []
    for n in counts:
        full = flexible(aa.eigenvalues(free_free(n), 0.0, closed_loop=False))
        guyan = flexible(aa.eigenvalues(free_free(n, guyan=True), 0.0, closed_loop=False))
        shift.append(guyan / full - 1)
    shift = np.array(shift)
    print("\nfree-free EB beam, Guyan (slopes condensed) vs full model, relative shift")
    print(f"{'elements':>8} {'mode 1':>10} {'mode 2':>10} {'mode 3':>10}")
    for n, row in zip(counts, shift, strict=True):
        print(f"{n:8d} " + " ".join(f"{e:10.2e}" for e in row))
    assert np.all(shift > 0)  # Rayleigh-Ritz on a subspace: never lower
    assert np.all(np.diff(shift, axis=0) < 0)  # more masters, smaller error
    # 16 elements: measured 3.6e-6, 2.7e-5, 1.1e-4; a tenth of the 0.1 % tolerance or less
    assert np.all(shift[2] < 2e-4)
