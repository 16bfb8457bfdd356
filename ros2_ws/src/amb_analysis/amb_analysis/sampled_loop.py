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


def _axis_maps(nb: int) -> tuple[np.ndarray, np.ndarray]:
    """``E`` (2 nb x nb) with ``[Re v_0, Im v_0, ...] = E v + conj(E v)``, and ``F``
    (nb x 2 nb) with ``v = F [v_0x, v_0y, ...]``."""
    E = np.zeros((2 * nb, nb), dtype=complex)
    E[0::2], E[1::2] = np.eye(nb) / 2, -0.5j * np.eye(nb)
    F = np.zeros((nb, 2 * nb), dtype=complex)
    F[:, 0::2], F[:, 1::2] = np.eye(nb), 1j * np.eye(nb)
    return E, F


def sampled_loop_matrix(step: SampledStep, C_voltage: np.ndarray,
                        laws: list[DiscreteController], delay_steps: int = 0,
                        wiring: list[tuple[list[int], list[int]]] | None = None,
                        axis_law: DiscreteController | None = None,
                        C_voltage_conj: np.ndarray | None = None) -> np.ndarray:
    """Closed-loop transition matrix of plant step, discrete laws and a pure delay.

    ``wiring``: each law's (input bearings, output bearings); None: law j serves bearing j.
    ``axis_law``: the laws on axes as one real law over every axis signal (``A.x, A.y,
    B.x, ...``), its outputs the axes the laws on bearings leave undriven.
    ``C_voltage_conj``: the sensor voltages' conj(x) term (sensors that differ in x and y).
    With supports or actuators that differ in x and y (``step.Ad_conj``) or such sensors,
    the matrix of ``[state, conj(state)]``: ``[[T, T_conj], [conj(T_conj), conj(T)]]``,
    where ``T_conj`` carries every conj term (the laws on bearings are real and alike on
    x and y). With an ``axis_law``, the matrix of ``[state, conj(state), r]`` (``r`` its
    real states): ``[[T, T_conj, T_r], [conj(T_conj), conj(T), conj(T_r)], [R, conj(R),
    A_r]]``. Either way its eigenvalues are the real sampled loop's."""
    if delay_steps < 0:
        raise ValueError(f"delay_steps: must be >= 0, got {delay_steps}")
    nb = C_voltage.shape[0]
    wiring = [([j], [j]) for j in range(len(laws))] if wiring is None else wiring
    n_p = step.Ad.shape[0]
    n_c = sum(c.law.n_states for c in laws)
    n = n_p + n_c + delay_steps * nb
    Cvc = np.zeros_like(C_voltage) if C_voltage_conj is None else C_voltage_conj
    T = np.zeros((n, n), dtype=complex)
    Tc = np.zeros((n, n), dtype=complex)  # the conj(state) terms
    T[:n_p, :n_p] = step.Ad
    # u_k = g (Cc xc_k + Dc v_k), v_k = C_v x_k (+ C_v,c conj(x_k)), as a row map of the
    # state (one per bearing), u_conj of conj(state)
    u = np.zeros((nb, n), dtype=complex)
    u_conj = np.zeros((nb, n), dtype=complex)
    r = n_p
    for c, (ins, outs) in zip(laws, wiring, strict=True):
        k = c.law.n_states
        g = c.gain_scale
        Cv = C_voltage[ins]
        T[r:r + k, r:r + k] = c.law.A
        T[r:r + k, :n_p] = c.law.B @ Cv
        u[outs, r:r + k] = g * c.law.C
        u[outs, :n_p] = g * c.law.D @ Cv
        if C_voltage_conj is not None:
            Tc[r:r + k, :n_p] = c.law.B @ Cvc[ins]
            u_conj[outs, :n_p] = g * c.law.D @ Cvc[ins]
        r += k
    # the laws on axes read [Re v, Im v] = P x + conj(P x) and give u_r r (real states r)
    nr = axis_law.law.n_states if axis_law is not None else 0
    u_r = np.zeros((nb, nr), dtype=complex)
    if axis_law is not None:
        E, F = _axis_maps(nb)
        P = E @ C_voltage + E.conj() @ Cvc.conj()  # of x; of conj(x): conj(P)
        g, law = axis_law.gain_scale, axis_law.law
        u[:, :n_p] += g * F @ law.D @ P
        u_conj[:, :n_p] += g * F @ law.D @ P.conj()
        u_r[:] = g * F @ law.C
    # i_k as a row map of the state: u itself, or the last delay register
    held, held_conj, held_r = u, u_conj, u_r
    if delay_steps > 0:
        d0 = n_p + n_c  # registers r_1..r_d per bearing, r_1 <- u_k, i_k = r_d
        first = slice(d0, d0 + nb)
        T[first] = u
        Tc[first] = u_conj
        for m in range(1, delay_steps):
            T[d0 + m * nb:d0 + (m + 1) * nb, d0 + (m - 1) * nb:d0 + m * nb] = np.eye(nb)
        held = np.zeros((nb, n), dtype=complex)
        held[:, d0 + (delay_steps - 1) * nb:] = np.eye(nb)
        held_conj, held_r = np.zeros_like(u_conj), np.zeros_like(u_r)
    T[:n_p] += step.Bd @ held
    Tc[:n_p] += step.Bd @ held_conj
    if step.Ad_conj is not None:
        Tc[:n_p, :n_p] += step.Ad_conj
        Tc[:n_p] += step.Bd_conj @ held.conj()
        T[:n_p] += step.Bd_conj @ held_conj.conj()
    if step.Ad_conj is None and axis_law is None and C_voltage_conj is None:
        return T
    if axis_law is None:
        return np.block([[T, Tc], [Tc.conj(), T.conj()]])
    Tr = np.zeros((n, nr), dtype=complex)
    Tr[:n_p] += step.Bd @ held_r
    if delay_steps > 0:
        Tr[first] = u_r
    if step.Ad_conj is not None:
        Tr[:n_p] += step.Bd_conj @ held_r.conj()
    R = np.zeros((nr, n), dtype=complex)
    R[:, :n_p] = axis_law.law.B @ P
    return np.block([[T, Tc, Tr], [Tc.conj(), T.conj(), Tr.conj()],
                     [R, R.conj(), axis_law.law.A.astype(complex)]])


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
        # the laws on bearings as one, and the laws on axes as one (either may be absent)
        self.laws = [] if bank.controller is None else [bank.controller]
        self.wiring = [(every, every)] if self.laws else []
        self.axis_law = bank.axis_controller

    def matrix(self, speed: float) -> np.ndarray:
        """Closed-loop transition matrix over one sample at ``speed`` [rad/s]."""
        step = sample(self.sensed, arguments.value("speed", speed), self.dt)
        return sampled_loop_matrix(step, self.sensed.C_voltage, self.laws, self.delay_steps,
                                   self.wiring, self.axis_law, self.sensed.C_voltage_conj)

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
