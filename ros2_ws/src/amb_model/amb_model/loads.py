"""External forces as complex vectors over the full DOF map.

Static loads and gravity: ``F_n`` (N, ``F = Fx + j Fy``; gravity is ``-j m g``
including the shaft's own weight, as consistent nodal loads ``-j g M r`` with
``r`` the unit rigid translation). Unbalance: ``F_r = me e^{j phase}`` so that the
rotating force is ``Omega^2 F_r e^{j Omega t}``.
"""

from __future__ import annotations

import numpy as np

from .assembly import MechanicalModel
from .machine import G_ACCEL, Machine


def gravity_force(model: MechanicalModel) -> np.ndarray:
    """Self weight of every mass in the model, complex nodal forces [N, N m]."""
    r = np.zeros(model.n_dofs)
    r[model.master_dofs] = 1.0
    return -1j * G_ACCEL * (model.M @ r)


def static_force(machine: Machine, model: MechanicalModel) -> np.ndarray:
    """F_n: the static loads of the machine file, plus gravity when ``gravity: true``."""
    f = np.zeros(model.n_dofs, dtype=complex)
    for load in machine.static_loads:
        f[2 * load.node] += load.fx + 1j * load.fy
    if machine.gravity:
        f += gravity_force(model)
    return f


def unbalance_force(machine: Machine, model: MechanicalModel) -> np.ndarray:
    """F_r [kg m]: unbalance phasors; the force is Omega^2 F_r e^{j Omega t}."""
    f = np.zeros(model.n_dofs, dtype=complex)
    for u in machine.unbalance:
        f[2 * u.node] += u.me * np.exp(1j * u.phase)
    return f
