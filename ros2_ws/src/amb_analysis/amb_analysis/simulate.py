"""Offline simulation of the sampled loop the twin runs, with the very cores the nodes step.

``amb_model.twin.Twin`` (what the model node steps) and
``amb_controller.channel.ControllerBank`` (what the controller node steps), paired in the
lockstep order: sample k is measured, the controller answers it, the twin holds that
answer (through its input delay) over ``[k, k+1)`` and steps. A lockstep run of the two
nodes reproduces this to round-off, sample by sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amb_controller.channel import ControllerBank
from amb_model.blas_threads import blas_threads
from amb_model.machine import Machine
from amb_model.twin import Twin, controller_laws, controller_settings


@dataclass(frozen=True)
class Simulation:
    """Sampled signals of an offline run, per axis in ``names`` order."""

    dt: float  # s
    names: tuple[str, ...]
    positions: np.ndarray  # m, (n_steps + 1, n_axes): measured sample k = 0..n_steps
    currents: np.ndarray  # A, (n_steps, n_axes): answer to sample k
    speed: np.ndarray  # rad/s, (n_steps + 1,), spin speed at each sample

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.positions.shape[0]) * self.dt

    def orbit(self, bearing_index: int) -> np.ndarray:
        """Complex measured displacement x + j y of a bearing [m], per sample."""
        return self.positions[:, 2 * bearing_index] + 1j * self.positions[:, 2 * bearing_index + 1]


def make_pair(machine: Machine, dt: float, method: str = "tustin", gain_scale: float = 1.0,
              **twin_options) -> tuple[Twin, ControllerBank]:
    """The twin and the controller bank exactly as the two nodes build them."""
    twin = Twin(machine, dt, **twin_options)
    bank = ControllerBank(controller_settings(machine), dt, method=method, gain_scale=gain_scale,
                          laws=controller_laws(machine))
    return twin, bank


def simulate(machine: Machine, dt: float, n_steps: int, method: str = "tustin",
             gain_scale: float = 1.0, **twin_options) -> Simulation:
    """Run ``n_steps`` samples of the loop; ``twin_options`` go to :class:`Twin`. Built and
    stepped with one BLAS thread, as the node processes run: the same numbers, bit for
    bit, whatever this process's BLAS does elsewhere."""
    with blas_threads(1):
        twin, bank = make_pair(machine, dt, method, gain_scale, **twin_options)
        n = bank.n_axes
        y = np.empty((n_steps + 1, n))
        u = np.empty((n_steps, n))
        w = np.empty(n_steps + 1)
        for k in range(n_steps):
            y[k] = twin.measure()
            w[k] = twin.plant.speed
            u[k] = bank.step(y[k])
            twin.step(u[k])
        y[n_steps] = twin.measure()
        w[n_steps] = twin.plant.speed
    return Simulation(float(dt), tuple(twin.names), y, u, w)
