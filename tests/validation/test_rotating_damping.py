"""Rotating (internal) damping destabilises forward whirl above a threshold speed.

Jeffcott rotor: a disk m at mid-span of a massless shaft of stiffness k = 48 E I / L^3
on pinned ends, rotating damping C_r = beta k (``rotor.rotating_damping: beta``) and a
non-rotating damper c_n at the disk. In complex coordinates
    m z'' + (c_n + c_r) z' + (k - j Omega c_r) z = 0,
whose forward root has zero real part at Omega* = omega_n (1 + c_n / c_r) with
omega_n = sqrt(k / m) (e.g. Genta, Dynamics of Rotating Systems, sec. 4.x).
"""

import numpy as np
import pytest

import amb_analysis as aa
from amb_model.machine import Machine, StaticLoad

E, OD, L, MASS = 2.11e11, 0.02, 0.6, 10.0
BETA, CN = 2.0e-4, 40.0


@pytest.fixture(scope="module")
def jeffcott() -> Machine:
    return Machine.from_dict({
        "materials": {"light": {"E": E, "nu": 0.3, "rho": 1.0e-3}},
        "rotor": {"beam_theory": "euler_bernoulli", "rotating_damping": BETA,
                  "elements": [{"length": L, "od": OD, "material": "light", "n": 2}],
                  "masses": [{"node": 1, "m": MASS}]},
        "supports": [{"node": 0, "k": 1.0e13}, {"node": 2, "k": 1.0e13}, {"node": 1, "c": CN}],
        "model": {"guyan": True},
    })


def closed_form_roots(speed: float) -> np.ndarray:
    k = 48 * E * (np.pi * OD**4 / 64) / L**3
    cr = BETA * k
    return np.roots([MASS, CN + cr, k - 1j * speed * cr])


def by_imag(roots: np.ndarray) -> np.ndarray:
    return roots[np.argsort(roots.imag)]


def test_whirl_roots_match_the_jeffcott_closed_form(jeffcott):
    for speed in (0.0, 300.0, 900.0):
        s = aa.eigenvalues(jeffcott, speed, closed_loop=False)
        low = s[np.abs(s) < 1e4]
        # ordered by imaginary part: at rest the two roots are a conjugate pair whose real
        # parts are equal but for round-off, which np.sort_complex would order by
        assert by_imag(low) == pytest.approx(by_imag(closed_form_roots(speed)), rel=1e-6)


def test_forward_whirl_goes_unstable_at_omega_n_times_one_plus_cn_over_cr(jeffcott):
    k = 48 * E * (np.pi * OD**4 / 64) / L**3
    threshold = np.sqrt(k / MASS) * (1 + CN / (BETA * k))
    below = aa.eigenvalues(jeffcott, 0.99 * threshold, closed_loop=False)
    above = aa.eigenvalues(jeffcott, 1.01 * threshold, closed_loop=False)
    assert np.max(below[np.abs(below) < 1e4].real) < 0
    unstable = above[(np.abs(above) < 1e4) & (above.real > 0)]
    assert unstable.size == 1 and unstable[0].imag > 0  # the forward whirl


def test_static_response_depends_on_speed_through_rotating_damping(jeffcott):
    # with a static load F at the disk: (k - j Omega c_r) z = F -> the deflection rotates
    loaded = jeffcott.model_copy(update={"static_loads": [StaticLoad(node=1, fy=-100.0)]})
    k = 48 * E * (np.pi * OD**4 / 64) / L**3
    for speed in (0.0, 500.0):
        z = aa.static_response(loaded, speed).displacement[1]
        assert z == pytest.approx(-100j / (k - 1j * speed * BETA * k), rel=1e-6)
