"""Pinned-pinned uniform shaft against closed forms (docs/validation.md case 1).

Shaft: solid, OD 0.2 m, L = 1.0 m, E = 211 GPa, G = 81.2 GPa (so nu = E/(2G) - 1 =
0.2993), rho = 7810 kg/m^3; k_n = n pi / L. Reference values are docs/validation.md's; the
Timoshenko and spinning roots are also recomputed here from their dispersion relations so a
typo in either place shows up.

"Pinned" = very stiff translational springs at both ends, slopes free (zero end moment is
then the natural boundary condition). A finite end spring k_s lowers every frequency: the
spring stores V^2/(2 k_s) per end with end shear V = EI k_n^3 A, against the bending energy
EI k_n^4 A^2 L / 4, so to first order  d omega / omega = -2 EI k_n^2 / (k_s L)
(test_end_springs_soften_the_pinned_shaft_as_the_energy_estimate_says checks this).
k_s = 1e14 N/m gives -3.3e-6 on mode 1 and -1.3e-5 on mode 2: two orders below the 0.1 %
tolerance, while the stiffest entry of K stays within ~1e2 of the shaft's own element
stiffness (12 EI / h^3 = 1.3e13 N/m for 40 elements), so the eigenproblem keeps its accuracy.

Element count: 40. Nelson's Timoshenko element converges as ~h^2 here (the elements are
far shorter than the 0.2 m diameter, Phi = 12 EI / (kappa G A h^2) = 35 at 20 elements and
141 at 40): mode 2 is +8.3e-4 high with 20 elements, +2.0e-4 with 40, +4.3e-5 with 80, so
20 would pass the 0.1 % only by a hair. Euler-Bernoulli and Rayleigh are within 1e-5 at 20.
Guyan is off: condensing the slopes raises Timoshenko mode 2 by a further +5.5e-4 at 20
elements (the slopes carry the rotary inertia); a test below shows Guyan's shift is upward
(Rayleigh-Ritz bound) and small.
"""

from __future__ import annotations

import numpy as np
import pytest

import amb_analysis as aa
from amb_model.machine import Machine

RPM = np.pi / 30.0
E, G, RHO = 2.11e11, 81.2e9, 7810.0
OD, LENGTH = 0.2, 1.0
NU = E / (2 * G) - 1  # 0.2993
AREA, INERTIA = np.pi * OD**2 / 4, np.pi * OD**4 / 64
K_SUPPORT = 1.0e14  # N/m, "pinned": see module docstring
N_ELEMENTS = 40
TOL = 1e-3  # docs/validation.md: 0.1 %


def pinned_shaft(theory: str, n: int = N_ELEMENTS, k_support: float = K_SUPPORT,
                 guyan: bool = False) -> Machine:
    return Machine.from_dict({
        "name": f"pinned_{theory}",
        "materials": {"steel": {"E": E, "G": G, "rho": RHO}},
        "rotor": {
            "beam_theory": theory,
            "elements": [{"length": LENGTH, "od": OD, "material": "steel", "n": n}],
        },
        "supports": [{"node": 0, "k": k_support}, {"node": n, "k": k_support}],
        "model": {"guyan": guyan, "n_modes": None},
    })


def forward(s: np.ndarray) -> np.ndarray:
    """Forward whirl frequencies (Im s > 0), ascending [rad/s]."""
    return np.sort(s.imag[s.imag > 1.0])


def backward(s: np.ndarray) -> np.ndarray:
    """Backward whirl frequencies (Im s < 0) as positive numbers, ascending [rad/s]."""
    return np.sort(-s.imag[s.imag < -1.0])


def timoshenko_closed_form(n: int) -> float:
    """Lowest root w of the Timoshenko dispersion relation
    EI k^4 - rho A w^2 - rho I k^2 w^2 (1 + E/(kappa G)) + rho^2 I w^4/(kappa G) = 0."""
    k = n * np.pi / LENGTH
    kappa = 6 * (1 + NU) / (7 + 6 * NU)  # Cowper, solid section
    w2 = np.roots([RHO**2 * INERTIA / (kappa * G),
                   -(RHO * AREA + RHO * INERTIA * k**2 * (1 + E / (kappa * G))),
                   E * INERTIA * k**4])
    return float(np.sqrt(np.min(w2)))


def spinning_rayleigh_closed_form(n: int, speed: float) -> tuple[float, float]:
    """(backward, forward) positive roots of (rho A + rho I k^2) w^2 -+ 2 rho I k^2 W w - EI k^4."""
    k = n * np.pi / LENGTH
    a = RHO * AREA + RHO * INERTIA * k**2
    b = 2 * RHO * INERTIA * k**2 * speed
    c = E * INERTIA * k**4
    root = np.sqrt(b**2 + 4 * a * c)
    return (-b + root) / (2 * a), (b + root) / (2 * a)


# docs/validation.md case 1, rad/s
REFERENCE = {
    "euler_bernoulli": (2564.99, 10259.96),  # k^2 sqrt(EI / rho A)
    "rayleigh": (2533.92, 9788.29),  # (rho A + rho I k^2) w^2 = EI k^4
    "timoshenko": (2450.77, 8774.74),  # Timoshenko dispersion relation, Cowper kappa
}


def test_the_reference_values_solve_their_dispersion_relations():
    k = np.pi * np.arange(1, 3) / LENGTH
    eb = k**2 * np.sqrt(E * INERTIA / (RHO * AREA))
    rayleigh = np.sqrt(E * INERTIA * k**4 / (RHO * AREA + RHO * INERTIA * k**2))
    assert eb == pytest.approx(REFERENCE["euler_bernoulli"], rel=1e-5)
    assert rayleigh == pytest.approx(REFERENCE["rayleigh"], rel=1e-5)
    assert [timoshenko_closed_form(1), timoshenko_closed_form(2)] == pytest.approx(
        REFERENCE["timoshenko"], rel=1e-5)
    assert spinning_rayleigh_closed_form(1, 10_000 * RPM) == pytest.approx((2508.83, 2559.26),
                                                                           rel=1e-5)
    assert spinning_rayleigh_closed_form(1, 30_000 * RPM) == pytest.approx((2459.40, 2610.70),
                                                                           rel=1e-5)


@pytest.mark.parametrize("theory", ["euler_bernoulli", "rayleigh", "timoshenko"])
def test_first_two_pinned_frequencies_match_the_closed_form_of_each_beam_theory(theory):
    s = aa.eigenvalues(pinned_shaft(theory), 0.0, closed_loop=False)
    fwd, bwd = forward(s), backward(s)
    assert fwd[:2] == pytest.approx(REFERENCE[theory], rel=TOL)  # docs/validation.md case 1
    # at rest every undamped mode is the pair +-j omega: backward equals forward
    assert bwd[:2] == pytest.approx(fwd[:2], rel=1e-9)
    assert np.max(np.abs(s.real)) < 1e-6 * np.max(np.abs(s.imag))  # undamped


def test_rotary_inertia_and_shear_each_lower_the_pinned_frequencies():
    w = {t: forward(aa.eigenvalues(pinned_shaft(t), 0.0, closed_loop=False))[:2]
         for t in REFERENCE}
    assert np.all(w["timoshenko"] < w["rayleigh"])
    assert np.all(w["rayleigh"] < w["euler_bernoulli"])


@pytest.mark.parametrize(
    ("rpm", "ref_backward", "ref_forward"),
    [(10_000, 2508.83, 2559.26), (30_000, 2459.40, 2610.70)],  # docs/validation.md case 1, rad/s
)
def test_spinning_rayleigh_shaft_splits_into_backward_and_forward_whirl_as_the_closed_form_says(
        rpm, ref_backward, ref_forward):
    s = aa.eigenvalues(pinned_shaft("rayleigh"), rpm * RPM, closed_loop=False)
    # (rho A + rho I k^2) w^2 -+ 2 rho I k^2 W w - EI k^4 = 0
    assert forward(s)[0] == pytest.approx(ref_forward, rel=TOL)
    assert backward(s)[0] == pytest.approx(ref_backward, rel=TOL)


def test_end_springs_soften_the_pinned_shaft_as_the_energy_estimate_says():
    # d omega / omega = -2 EI k_n^2 / (k_s L): with k_s = 1e12 the support effect (3e-4,
    # 1.3e-3) dominates the discretisation error of the Euler-Bernoulli model (< 1e-5)
    k_s = 1.0e12
    w = forward(aa.eigenvalues(pinned_shaft("euler_bernoulli", k_support=k_s), 0.0,
                               closed_loop=False))[:2]
    drop = w / np.array(REFERENCE["euler_bernoulli"]) - 1
    k_n = np.pi * np.arange(1, 3) / LENGTH
    estimate = -2 * E * INERTIA * k_n**2 / (k_s * LENGTH)  # -3.27e-4, -1.31e-3
    assert drop == pytest.approx(estimate, rel=0.05)
    # and the value used in the tests keeps the support effect at ~1e-5 or below
    assert 2 * E * INERTIA * k_n[1] ** 2 / (K_SUPPORT * LENGTH) < 2e-5


def test_guyan_condensation_raises_the_timoshenko_frequencies_only_slightly():
    full = forward(aa.eigenvalues(pinned_shaft("timoshenko", n=20), 0.0, closed_loop=False))[:2]
    guyan = forward(aa.eigenvalues(pinned_shaft("timoshenko", n=20, guyan=True), 0.0,
                                   closed_loop=False))[:2]
    shift = guyan / full - 1
    # Guyan is a Rayleigh-Ritz reduction: frequencies can only rise. Measured 2e-5, 5.5e-4.
    assert np.all(shift > 0)
    assert shift[0] < 1e-4
    assert shift[1] < 1e-3
