"""The sampled loop exactly as the twin runs it, and its eigenvalues.

Plant side (``amb_model.sampled``): mechanics + sensor lag, zero-order hold on the
coil current. Controller side (``amb_controller.discrete``): the controller law and
the amplifier model realised together and discretised by the controller's own method
(Tustin by default). ``delay_steps`` whole samples separate a sensor sample from the
current it produces. Both sides are the very objects the nodes step.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la

from amb_controller.channel import ControllerBank
from amb_controller.discrete import DiscreteController
from amb_model.machine import Machine, MachineError
from amb_model.realtime import computation_delay
from amb_model.sampled import SampledStep, sample, sensed_plant
from amb_model.twin import controller_laws, controller_settings

from . import arguments


def machine_bank(machine: Machine, dt: float, method: str = "tustin",
                 gain_scale: float = 1.0) -> ControllerBank:
    """The discrete laws exactly as the controller node runs them (one per law of the
    machine, :mod:`amb_model.control_laws`)."""
    return ControllerBank(controller_settings(machine), dt, method=method,
                          gain_scale=gain_scale, laws=controller_laws(machine))


def sampled_loop_matrix(step: SampledStep, C_voltage: np.ndarray,
                        laws: list[DiscreteController], delay_steps: int = 0,
                        wiring: list[tuple[list[int], list[int]]] | None = None) -> np.ndarray:
    """Closed-loop transition matrix of plant step, discrete laws and a pure delay.

    ``wiring``: each law's (input bearings, output bearings); None: law j serves bearing j.
    With supports or actuators that differ in x and y (``step.Ad_conj``), the matrix of
    ``[state, conj(state)]``: ``[[T, T_conj], [conj(T_conj), conj(T)]]``, where ``T_conj``
    carries the plant's ``Ad_conj conj(x) + Bd_conj conj(i)`` (the laws are real, so the
    conjugate loop is the same loop). Its eigenvalues are the real sampled loop's."""
    if delay_steps < 0:
        raise ValueError(f"delay_steps: must be >= 0, got {delay_steps}")
    nb = C_voltage.shape[0]
    wiring = [([j], [j]) for j in range(len(laws))] if wiring is None else wiring
    n_p = step.Ad.shape[0]
    n_c = sum(c.law.n_states for c in laws)
    n = n_p + n_c + delay_steps * nb
    T = np.zeros((n, n), dtype=complex)
    T[:n_p, :n_p] = step.Ad
    # u_k = g (Cc xc_k + Dc v_k), v_k = C_v x_k, as a row map of the state (one per bearing)
    u = np.zeros((nb, n), dtype=complex)
    r = n_p
    for c, (ins, outs) in zip(laws, wiring, strict=True):
        k = c.law.n_states
        g = c.gain_scale
        Cv = C_voltage[ins]
        T[r:r + k, r:r + k] = c.law.A
        T[r:r + k, :n_p] = c.law.B @ Cv
        u[outs, r:r + k] = g * c.law.C
        u[outs, :n_p] = g * c.law.D @ Cv
        r += k
    # i_k as a row map of the state: u itself, or the last delay register
    held = u
    if delay_steps > 0:
        d0 = n_p + n_c  # registers r_1..r_d per bearing, r_1 <- u_k, i_k = r_d
        first = slice(d0, d0 + nb)
        T[first] = u
        for m in range(1, delay_steps):
            T[d0 + m * nb:d0 + (m + 1) * nb, d0 + (m - 1) * nb:d0 + m * nb] = np.eye(nb)
        held = np.zeros((nb, n), dtype=complex)
        held[:, d0 + (delay_steps - 1) * nb:] = np.eye(nb)
    T[:n_p] += step.Bd @ held
    if step.Ad_conj is None:
        return T
    Tc = np.zeros((n, n), dtype=complex)
    Tc[:n_p, :n_p] = step.Ad_conj
    Tc[:n_p] += step.Bd_conj @ held.conj()
    return np.block([[T, Tc], [Tc.conj(), T.conj()]])


class SampledLoop:
    """The sampled loop at one period: plant side and discrete laws built once, the
    transition matrix and its eigenvalues at any speed."""

    def __init__(self, machine: Machine, dt: float, delay_steps: int = 0,
                 method: str = "tustin") -> None:
        self.dt = arguments.value("dt", dt)
        if not self.dt > 0:
            raise ValueError(f"dt: must be > 0 s, got {dt}")
        self.delay_steps = arguments.count("delay_steps", delay_steps)
        self.sensed = sensed_plant(machine)
        bank = machine_bank(machine, self.dt, method=method)
        every = list(range(len(machine.magnetic_bearings)))
        self.laws, self.wiring = [bank.controller], [(every, every)]  # the laws as one

    def matrix(self, speed: float) -> np.ndarray:
        """Closed-loop transition matrix over one sample at ``speed`` [rad/s]."""
        step = sample(self.sensed, arguments.value("speed", speed), self.dt)
        return sampled_loop_matrix(step, self.sensed.C_voltage, self.laws, self.delay_steps,
                                   self.wiring)

    def eigenvalues(self, speed: float) -> np.ndarray:
        """s-plane eigenvalues ``ln(z)/dt`` [1/s] (z = 0 maps to -inf)."""
        T = self.matrix(speed)
        if not np.all(np.isfinite(T)):
            raise MachineError(f"sampled loop at dt = {self.dt:g} s: non-finite transition "
                               "matrix")
        z = la.eigvals(T)
        with np.errstate(divide="ignore"):
            return np.log(z.astype(complex)) / self.dt


def discrete_eigenvalues(machine: Machine, speed: float, dt: float, delay_steps: int = 0,
                         method: str = "tustin", mode: str = "lockstep") -> np.ndarray:
    """s-plane eigenvalues ``ln(z)/dt`` of the sampled loop (z = 0 maps to -inf).

    ``delay_steps`` samples of input delay; ``mode="realtime"`` adds the realtime twin's
    computation delay (the answer to sample k acts at tick k + 1:
    :data:`amb_model.realtime.COMPUTATION_DELAY`), so the loop is the one the realtime
    model runs. For many speeds at one period, build a :class:`SampledLoop` once instead.
    """
    delay = arguments.count("delay_steps", delay_steps) + computation_delay(mode)
    return SampledLoop(machine, dt, delay, method).eigenvalues(speed)
