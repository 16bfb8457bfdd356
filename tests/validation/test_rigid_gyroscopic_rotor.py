"""Rigid gyroscopic rotor on two springs (docs/validation.md case 3; Friswell et al., Dynamics of
Rotating Machines, Example 3.5.1 data).

m = 122.7 kg, Jp = 0.6134, Jt = 2.8625 kg m^2 at mid-span, isotropic springs k = 1 MN/m at
a = +-0.25 m. Closed forms (rigid body, massless shaft):
  cylindrical  omega = sqrt(2 k / m) = 127.67 rad/s, independent of speed;
  conical      Jt omega^2 -+ Jp Omega omega - 2 k a^2 = 0: 208.97 rad/s at rest,
               168.85 (backward) and 258.61 (forward) rad/s at 4000 rpm.

The model needs a shaft: 2 Euler-Bernoulli elements (0.5 m, OD 50 mm), E = 1e3 x steel
(2.11e14 Pa) and rho = 1e-4 x steel (0.781 kg/m^3), full model (no Guyan, all modes). The
approximation is quantified, not hidden: test_the_stiff_light_shaft_accounts_for_the_residual
adds the shaft's own mass, tilt inertia and bending compliance to the closed forms and finds
the model within 2e-6 of that; the shaft's share alone is 4e-5, well inside the 0.1 %.
Why not stiffer or lighter: at 1e5 x steel and 1e-6 x steel the parasitic end-node modes sit
at 1e12 rad/s and the dense eig() starts to lose digits on the rigid modes.
"""

from __future__ import annotations

import numpy as np
import pytest

import amb_analysis as aa
from amb_model.machine import Machine

RPM = np.pi / 30.0
M, JP, JT = 122.7, 0.6134, 2.8625  # kg, kg m^2 (Friswell Example 3.5.1)
K, A = 1.0e6, 0.25  # N/m, m
E_SHAFT, RHO_SHAFT = 2.11e14, 0.781  # 1e3 x steel stiffness, 1e-4 x steel density
OD, SPAN = 0.05, 2 * A
TOL = 1e-3  # docs/validation.md: 0.1 %


def rigid_rotor(guyan: bool = False, n_modes: int | None = None) -> Machine:
    return Machine.from_dict({
        "name": "friswell_3_5_1",
        "materials": {"stiff_light": {"E": E_SHAFT, "nu": 0.3, "rho": RHO_SHAFT}},
        "rotor": {
            "beam_theory": "euler_bernoulli",
            "elements": [{"length": SPAN, "od": OD, "material": "stiff_light", "n": 2}],
            "masses": [{"node": 1, "m": M, "jp": JP, "jt": JT}],
        },
        "supports": [{"node": 0, "k": K}, {"node": 2, "k": K}],
        "model": {"guyan": guyan, "n_modes": n_modes},
    })


def conical(jt: float, jp: float, k_tilt: float, speed: float) -> tuple[float, float]:
    """(backward, forward) positive roots of jt w^2 -+ jp W w - k_tilt = 0."""
    root = np.sqrt((jp * speed) ** 2 + 4 * jt * k_tilt)
    return (-jp * speed + root) / (2 * jt), (jp * speed + root) / (2 * jt)


def whirl(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(backward, forward) whirl frequencies, ascending, rigid-body range only [rad/s]."""
    low = s[np.abs(s) < 1e3]
    return np.sort(-low.imag[low.imag < 0]), np.sort(low.imag[low.imag > 0])


def test_the_reference_values_solve_the_rigid_rotor_closed_forms():
    # to the book's rounding (168.854 is printed 168.85)
    assert np.sqrt(2 * K / M) == pytest.approx(127.67, rel=5e-5)
    assert conical(JT, JP, 2 * K * A**2, 0.0)[1] == pytest.approx(208.97, rel=5e-5)
    assert conical(JT, JP, 2 * K * A**2, 4000 * RPM) == pytest.approx((168.85, 258.61), rel=5e-5)


@pytest.mark.parametrize("rpm", [0, 4000, 10_000])
def test_cylindrical_whirl_is_127_67_rad_s_at_every_speed(rpm):
    backward, forward = whirl(aa.eigenvalues(rigid_rotor(), rpm * RPM, closed_loop=False))
    # sqrt(2 k / m) = 127.67 rad/s; the disk sits at a node of the cylindrical mode's slope,
    # so Jp does not couple: the forward and backward cylindrical lines coincide. Picked by
    # value, not by rank: by 10 000 rpm the backward conical line (125.0) has crossed below.
    fwd = forward[np.argmin(np.abs(forward - 127.67))]
    bwd = backward[np.argmin(np.abs(backward - 127.67))]
    assert fwd == pytest.approx(127.67, rel=TOL)
    assert bwd == pytest.approx(127.67, rel=TOL)
    assert fwd == pytest.approx(bwd, rel=1e-9)


def test_conical_whirl_is_208_97_rad_s_at_rest():
    backward, forward = whirl(aa.eigenvalues(rigid_rotor(), 0.0, closed_loop=False))
    assert forward[1] == pytest.approx(208.97, rel=TOL)  # sqrt(2 k a^2 / Jt)
    assert backward[1] == pytest.approx(208.97, rel=TOL)


def test_conical_whirl_splits_at_4000_rpm_as_the_closed_form_says():
    backward, forward = whirl(aa.eigenvalues(rigid_rotor(), 4000 * RPM, closed_loop=False))
    # Jt w^2 -+ Jp W w - 2 k a^2 = 0 (Friswell Example 3.5.1)
    assert forward[1] == pytest.approx(258.61, rel=TOL)
    assert backward[1] == pytest.approx(168.85, rel=TOL)


def test_the_stiff_light_shaft_accounts_for_the_residual():
    """Shaft corrections to the closed forms, each exact for a massless-end, static shaft:
    mass m + rho A L (consistent mass is exact for a rigid translation); tilt inertia
    Jt + rho A L^3 / 12 (EB: no rotary inertia, no shaft gyroscopics); bending in series with
    the springs: 48 EI / L^3 under the disk's force (cylindrical), 12 EI / L under its couple
    (conical, simply supported span with a central moment)."""
    area, inertia = np.pi * OD**2 / 4, np.pi * OD**4 / 64
    m_shaft = RHO_SHAFT * area * SPAN  # 7.7e-4 kg
    jt_shaft = m_shaft * SPAN**2 / 12
    k_cyl = 1 / (1 / (2 * K) + SPAN**3 / (48 * E_SHAFT * inertia))
    k_tilt = 1 / (1 / (2 * K * A**2) + SPAN / (12 * E_SHAFT * inertia))
    speed = 4000 * RPM
    backward, forward = whirl(aa.eigenvalues(rigid_rotor(), speed, closed_loop=False))
    cyl = np.sqrt(k_cyl / (M + m_shaft))
    con_b, con_f = conical(JT + jt_shaft, JP, k_tilt, speed)
    assert forward[0] == pytest.approx(cyl, rel=2e-6)
    assert forward[1] == pytest.approx(con_f, rel=2e-6)
    assert backward[1] == pytest.approx(con_b, rel=2e-6)
    # the approximation itself: how far the stiff, light shaft moves the rigid answers
    rigid = np.array([np.sqrt(2 * K / M), *conical(JT, JP, 2 * K * A**2, speed)])
    share = np.abs(np.array([cyl, con_b, con_f]) / rigid - 1)
    assert np.all(share < 1e-4)  # measured 4.3e-5, 5.1e-5, 3.5e-5
    assert np.all(share > 1e-6)  # and not zero: the shaft is really there


def test_guyan_and_two_retained_modes_give_the_same_rigid_rotor():
    # Guyan keeps the three translations (the slopes follow statically), so the tilt of a
    # stiff shaft is exact; two retained modes (cylindrical + conical) keep the gyroscopic
    # coupling within them, which is all the rigid rotor has
    speed = 4000 * RPM
    reference = np.array([127.67, 168.85, 258.61])  # rad/s, cylindrical, conical b / f
    for guyan, n_modes in [(True, None), (False, 2), (True, 2)]:
        backward, forward = whirl(aa.eigenvalues(rigid_rotor(guyan, n_modes), speed,
                                                 closed_loop=False))
        assert np.array([forward[0], backward[1], forward[1]]) == pytest.approx(reference,
                                                                                rel=TOL)
