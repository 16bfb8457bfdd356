"""The four-node magnetic bearing element (eq. 8, 15, 17).

Nodes: actuator rotor/stator ``k``/``l``, sensor rotor/stator ``p``/``q``. With a
rigid stator ``l`` and ``q`` are grounded (``None``). The linearised force on the
rotor is ``F_k = -ki ic + ks (z_k - z_l)``, the reaction on the stator its opposite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .assembly import MechanicalModel
from .machine import Machine, MagneticBearing


@dataclass(frozen=True)
class AmbElement:
    """One radial bearing (one complex channel) placed in the DOF map.

    ``ki``, ``ks`` are the means of the x and y axes; an actuator given per axis
    (``ki_axes``, ``ks_axes`` differ) adds ``ki_minus conj(i)`` to the force and
    ``ks_minus conj(z)`` to the negative stiffness, ``minus = (x - y) / 2``.
    """

    name: str
    ki: float  # N/A, (ki_x + ki_y) / 2
    ks: float  # N/m, negative stiffness of the biased actuator, (ks_x + ks_y) / 2
    k: int  # DOF of the actuator's rotor node
    l: int | None  # noqa: E741 - the paper's name; DOF of the actuator's stator node
    p: int  # DOF of the sensor's rotor node
    q: int | None  # DOF of the sensor's stator node
    ki_axes: tuple[float, float] = (0.0, 0.0)  # N/A, x and y
    ks_axes: tuple[float, float] = (0.0, 0.0)  # N/m, x and y

    @property
    def ki_minus(self) -> float:
        return (self.ki_axes[0] - self.ki_axes[1]) / 2

    @property
    def ks_minus(self) -> float:
        return (self.ks_axes[0] - self.ks_axes[1]) / 2

    @property
    def isotropic(self) -> bool:
        return self.ki_minus == 0 and self.ks_minus == 0

    @classmethod
    def from_machine(cls, bearing: MagneticBearing, model: MechanicalModel) -> AmbElement:
        (kix, ksx), (kiy, ksy) = bearing.axis_coefficients
        ki, ks = (kix + kiy) / 2, (ksx + ksy) / 2
        stator = model.stator_dofs

        def stator_dof(index: int | None) -> int | None:
            return None if index is None else int(stator[index])

        return cls(
            name=bearing.name,
            ki=ki,
            ks=ks,
            k=2 * bearing.actuator_node,
            l=stator_dof(bearing.stator_actuator_node),
            p=2 * bearing.sensor_node,
            q=stator_dof(bearing.stator_sensor_node),
            ki_axes=(float(kix), float(kiy)),
            ks_axes=(float(ksx), float(ksy)),
        )

    def force_per_current(self, n_dofs: int, ki: float | None = None) -> np.ndarray:
        """Column of S_c K_i (eq. 8, 15): nodal force per ampere of control current, with
        ``ki`` [N/A] (default the mean of the axes; ``ki_minus`` for the conj(i) term, one
        of ``ki_axes`` for one axis in real coordinates)."""
        ki = self.ki if ki is None else ki
        b = np.zeros(n_dofs)
        b[self.k] = -ki
        if self.l is not None:
            b[self.l] = ki
        return b

    def sensor_row(self, n_dofs: int) -> np.ndarray:
        """Row of S_s (eq. 17): measured displacement z_p - z_q."""
        c = np.zeros(n_dofs)
        c[self.p] = 1.0
        if self.q is not None:
            c[self.q] = -1.0
        return c

    def negative_stiffness(self, n_dofs: int, ks: float | None = None) -> sp.csr_array:
        """K_u (eq. 15): the ks term of eq. 8 moved to the left-hand side (non-positive),
        with ``ks`` [N/m] (default the mean of the axes; ``ks_minus`` for the conj(z)
        term, one of ``ks_axes`` for one axis in real coordinates)."""
        ks = self.ks if ks is None else ks
        dofs = [self.k] if self.l is None else [self.k, self.l]
        block = np.array([[1.0]]) if self.l is None else np.array([[1.0, -1.0], [-1.0, 1.0]])
        r, c = np.meshgrid(dofs, dofs, indexing="ij")
        return sp.coo_array((-ks * block.ravel(), (r.ravel(), c.ravel())),
                            shape=(n_dofs, n_dofs)).tocsr()


def bearing_elements(machine: Machine, model: MechanicalModel) -> list[AmbElement]:
    """Every magnetic bearing of the machine, in file order."""
    return [AmbElement.from_machine(b, model) for b in machine.magnetic_bearings]
