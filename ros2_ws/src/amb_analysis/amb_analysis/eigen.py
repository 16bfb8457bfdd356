"""Eigenvalues of the closed loop (eq. 25) or of the mechanical model alone."""

from __future__ import annotations

import numpy as np
import scipy.linalg as la

from amb_model.machine import Machine
from amb_model.plant import modal_plant

from . import arguments
from .closed_loop import closed_loop as build_closed_loop


def eigenvalues(machine: Machine, speed: float, closed_loop: bool = True) -> np.ndarray:
    """Every eigenvalue s [1/s] of A_CL(speed), speed in rad/s.

    ``closed_loop=False``: the mechanical model alone (passive supports, no magnetic
    bearings), with the machine's own reduction. Nothing is filtered: an undamped mode is
    the pair +-j omega at rest, rigid-body modes of a free rotor are near-zero values.

    An isotropic machine gives the complex-coordinate spectrum (``Im s > 0`` forward
    whirl, ``< 0`` backward). Supports that differ in x and y give the real system's
    spectrum instead, twice as many values, closed under conjugation (``s`` and
    ``conj(s)`` for every mode; the whirl direction is then in the mode shape).
    """
    speed = arguments.value("speed", speed)
    if closed_loop:
        return la.eigvals(build_closed_loop(machine, anisotropic=True).real_A(speed))
    return la.eigvals(modal_plant(machine, bearings=False, anisotropic=True).real_A(speed))
