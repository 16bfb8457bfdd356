"""Shaft element: Timoshenko beam in complex coordinates (Nelson 1980, Genta).

Element DOFs are ``(u1, phi1, u2, phi2)`` with ``u = x + j y`` and the complex
slope ``phi = phi_y - j phi_x = du/dz``. With this convention the isotropic
element's mass and stiffness are the real x-z plane matrices and the gyroscopic
term enters the equation of motion as ``-j Omega G q'`` with ``G`` symmetric.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

BeamTheory = Literal["timoshenko", "rayleigh", "euler_bernoulli"]


@dataclass(frozen=True)
class Section:
    """Annular cross-section properties."""

    area: float  # m^2
    inertia: float  # m^4, diametral second moment I (polar Ip = 2 I)
    ratio: float  # ID/OD

    @classmethod
    def annulus(cls, od: float, id: float = 0.0) -> Section:
        """Section of a tube of outer/inner diameter od, id [m]."""
        return cls(
            area=np.pi * (od**2 - id**2) / 4,
            inertia=np.pi * (od**4 - id**4) / 64,
            ratio=id / od,
        )


def shear_coefficient(nu: float, ratio: float = 0.0) -> float:
    """Cowper's (1966) shear coefficient of a hollow circular section (ratio = ID/OD)."""
    m2 = ratio**2
    return 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)


def shear_parameter(E: float, G: float, nu: float, section: Section, length: float) -> float:
    """Phi = 12 E I / (kappa G A L^2) [-]."""
    kappa = shear_coefficient(nu, section.ratio)
    return 12 * E * section.inertia / (kappa * G * section.area * length**2)


def stiffness(E: float, inertia: float, length: float, phi: float = 0.0) -> np.ndarray:
    """Bending stiffness with shear (Timoshenko); phi = 0 gives Euler-Bernoulli [N/m, N, N m]."""
    L = length
    return (E * inertia / ((1 + phi) * L**3)) * np.array(
        [
            [12, 6 * L, -12, 6 * L],
            [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2],
            [-12, -6 * L, 12, -6 * L],
            [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2],
        ]
    )


def translational_mass(rho: float, area: float, length: float, phi: float = 0.0) -> np.ndarray:
    """Consistent mass of the translational inertia [kg, kg m, kg m^2]."""
    L, p = length, phi
    a = 312 + 588 * p + 280 * p**2
    b = (44 + 77 * p + 35 * p**2) * L
    c = 108 + 252 * p + 140 * p**2
    d = (26 + 63 * p + 35 * p**2) * L
    e = (8 + 14 * p + 7 * p**2) * L**2
    f = (6 + 14 * p + 7 * p**2) * L**2
    return (rho * area * L / (840 * (1 + p) ** 2)) * np.array(
        [[a, b, c, -d], [b, e, d, -f], [c, d, a, -b], [-d, -f, -b, e]]
    )


def rotary_mass(rho: float, inertia: float, length: float, phi: float = 0.0) -> np.ndarray:
    """Consistent mass of the rotary (diametral) inertia of the section."""
    L, p = length, phi
    a = 36.0
    b = (3 - 15 * p) * L
    e = (4 + 5 * p + 10 * p**2) * L**2
    f = (-1 - 5 * p + 5 * p**2) * L**2
    return (rho * inertia / (30 * (1 + p) ** 2 * L)) * np.array(
        [[a, b, -a, b], [b, e, -b, f], [-a, -b, a, -b], [b, f, -b, e]]
    )


@dataclass(frozen=True)
class BeamMatrices:
    """Element matrices (4x4, real symmetric) in the DOFs (u1, phi1, u2, phi2)."""

    M: np.ndarray
    G: np.ndarray
    K: np.ndarray


def beam_element(
    length: float,
    od: float,
    id: float,
    E: float,
    G: float,
    nu: float,
    rho: float,
    theory: BeamTheory = "timoshenko",
) -> BeamMatrices:
    """Mass, gyroscopic and stiffness matrices of one shaft element.

    ``timoshenko``: translational and rotary inertia, shear (Phi from Cowper's kappa),
    gyroscopics; ``rayleigh``: no shear; ``euler_bernoulli``: no shear, no rotary inertia,
    no gyroscopics. The gyroscopic matrix is twice the rotary-inertia matrix (Ip = 2 I).
    """
    sec = Section.annulus(od, id)
    phi = shear_parameter(E, G, nu, sec, length) if theory == "timoshenko" else 0.0
    K = stiffness(E, sec.inertia, length, phi)
    M = translational_mass(rho, sec.area, length, phi)
    if theory == "euler_bernoulli":
        return BeamMatrices(M=M, G=np.zeros((4, 4)), K=K)
    Mr = rotary_mass(rho, sec.inertia, length, phi)
    return BeamMatrices(M=M + Mr, G=2 * Mr, K=K)
