"""Electromagnet pair of a radial AMB axis: the force laws of eq. 5-7."""

from __future__ import annotations

import numpy as np


def actuator_coefficients(K: float, i0: float, c: float) -> tuple[float, float]:
    """Linearised force coefficients of an electromagnet pair (eq. 7).

    K [N m^2/A^2] of eq. 5, bias current i0 [A], nominal air gap c [m].
    Returns (ki [N/A], ks [N/m]) for F = -ki * ic + ks * x.
    """
    return 4 * K * i0 / c**2, 4 * K * i0**2 / c**3


def pair_force(
    K: float, i0: float, c: float, ic: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """Nonlinear force of the opposed pair on the rotor along one axis [N] (eq. 6).

    ``ic`` control current [A], ``x`` rotor displacement towards the first magnet [m];
    arrays broadcast. Currents in a coil cannot reverse: each coil current is clipped at 0.
    """
    ic = np.asarray(ic, dtype=float)
    x = np.asarray(x, dtype=float)
    near = np.maximum(i0 - ic, 0.0)  # coil on the +x side
    far = np.maximum(i0 + ic, 0.0)
    return K * (near / (c - x)) ** 2 - K * (far / (c + x)) ** 2
