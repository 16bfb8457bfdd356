"""Two-disk rotor of Friswell et al., Dynamics of Rotating Machines, Example 5.9.1
(docs/validation.md case 4).

Shaft 1.5 m, solid OD 50 mm, 6 equal Timoshenko elements (one schema section of length
1.5 m split with n = 6), E = 211 GPa, G = 81.2 GPa (both given, so nu = E/(2G) - 1 = 0.2993
as in the book), rho = 7810 kg/m^3. Disks at nodes 2 and 4 (0-based):
m = 32.59 kg, Jp = 0.3296, Jt = 0.1781 kg m^2 and m = 51.53 kg, Jp = 0.8051, Jt = 0.4236.
Isotropic undamped springs 1 MN/m at nodes 0 and 6.

Full model (no Guyan, all modes), as in the book: with only 6 elements the slopes carry
the disks' tilt inertia, and condensing them raises the third pair by 1.5 % (quantified
below), far outside the book's 0.1 %.
"""

from __future__ import annotations

import numpy as np
import pytest

import amb_analysis as aa
from amb_model.machine import Machine

RPM = np.pi / 30.0
TOL = 1e-3  # docs/validation.md: 0.1 % (the book's rounding)
# Friswell Example 5.9.1, rad/s
AT_REST = np.array([86.66, 274.31, 716.79])  # each twice, backward and forward
AT_4000_RPM = np.array([85.39, 87.80, 251.78, 294.71, 600.18, 827.08])
BACKWARD_4000 = AT_4000_RPM[[0, 2, 4]]  # the lower line of each pair
FORWARD_4000 = AT_4000_RPM[[1, 3, 5]]


def two_disk_rotor(guyan: bool = False, n_modes: int | None = None) -> Machine:
    return Machine.from_dict({
        "name": "friswell_5_9_1",
        "materials": {"steel": {"E": 2.11e11, "G": 81.2e9, "rho": 7810.0}},
        "rotor": {
            "beam_theory": "timoshenko",
            "elements": [{"length": 1.5, "od": 0.05, "material": "steel", "n": 6}],
            "masses": [
                {"node": 2, "m": 32.59, "jp": 0.3296, "jt": 0.1781},
                {"node": 4, "m": 51.53, "jp": 0.8051, "jt": 0.4236},
            ],
        },
        "supports": [{"node": 0, "k": 1.0e6}, {"node": 6, "k": 1.0e6}],
        "model": {"guyan": guyan, "n_modes": n_modes},
    })


def whirl(s: np.ndarray, count: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """(backward, forward) lowest ``count`` whirl frequencies, ascending [rad/s]."""
    return np.sort(-s.imag[s.imag < 0])[:count], np.sort(s.imag[s.imag > 0])[:count]


def test_the_nodes_of_the_two_disk_rotor_are_a_quarter_metre_apart():
    assert two_disk_rotor().node_positions == pytest.approx(np.linspace(0.0, 1.5, 7))


def test_two_disk_rotor_at_rest_has_the_book_frequencies_each_twice():
    backward, forward = whirl(aa.eigenvalues(two_disk_rotor(), 0.0, closed_loop=False))
    assert forward == pytest.approx(AT_REST, rel=TOL)
    assert backward == pytest.approx(AT_REST, rel=TOL)


def test_two_disk_rotor_at_4000_rpm_splits_into_the_book_backward_and_forward_lines():
    backward, forward = whirl(aa.eigenvalues(two_disk_rotor(), 4000 * RPM, closed_loop=False))
    assert backward == pytest.approx(BACKWARD_4000, rel=TOL)
    assert forward == pytest.approx(FORWARD_4000, rel=TOL)
    # gyroscopic stiffening: every forward line above its rest value, every backward below
    assert np.all(forward > AT_REST)
    assert np.all(backward < AT_REST)


def test_condensing_the_slopes_of_the_two_disk_rotor_costs_percents_on_the_third_pair():
    full_b, full_f = whirl(aa.eigenvalues(two_disk_rotor(), 4000 * RPM, closed_loop=False))
    g_b, g_f = whirl(aa.eigenvalues(two_disk_rotor(guyan=True), 4000 * RPM, closed_loop=False))
    shift_b, shift_f = g_b / full_b - 1, g_f / full_f - 1
    # measured: backward +2.5e-4, +7.0e-3, +5.2e-2; forward +1.2e-4, +1.3e-3, +8.1e-4
    assert np.all(shift_b > 0)
    assert np.all(shift_f > 0)
    assert shift_b[0] < TOL  # the first pair survives Guyan
    assert shift_b[2] > 0.02  # the third does not: Guyan is off for this case


def test_two_disk_rotor_eigenvalues_converge_with_retained_modes_at_speed():
    # With gyroscopics, truncation does move the retained eigenvalues (G couples the modes).
    # n_modes counts complex modes; the full model has 14.
    ref_b, ref_f = whirl(aa.eigenvalues(two_disk_rotor(), 4000 * RPM, closed_loop=False))
    reference = np.concatenate([ref_b, ref_f])
    err = []
    for n in (4, 6, 8, 10):
        b, f = whirl(aa.eigenvalues(two_disk_rotor(n_modes=n), 4000 * RPM, closed_loop=False))
        err.append(np.max(np.abs(np.concatenate([b, f]) / reference - 1)))
    # measured 2.3e-2, 3.1e-4, 2.5e-4, 5.9e-7
    assert np.all(np.diff(err) <= 0)
    assert err[0] > 1e-2  # 4 modes: the third pair's partner is missing, 2 % off
    assert err[1] < TOL
    assert err[-1] < 1e-5
