"""Position sensor lag ks/(tau s + 1) (eq. 10), on the plant side of the sampled loop.

Realised in controllable canonical form, exactly as ``amb_controller`` realises its
blocks (a test checks the two agree); kept here so the model core needs no controller.
"""

from __future__ import annotations

import numpy as np


def sensor_lag(gain: float, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of gain/(tau s + 1): gain [V/m], tau [s]; tau = 0 is a pure gain."""
    if tau == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[gain]])
    return (np.array([[-1.0 / tau]]), np.array([[1.0]]), np.array([[gain / tau]]),
            np.zeros((1, 1)))
