"""The plant as the twin steps it: mechanics plus sensor lag, sampled with a held current.

Continuous "sensed plant" ``x = [z, x_s]`` (modal states, then one sensor state per
bearing): ``x' = A(Omega) x + B_i i_c + B_f F``, measured voltage ``v = C_v x``.
For stepping, two exogenous signals are carried as states so that the discretisation
is exact at constant speed: the unbalance as a rotating phasor ``p' = j Omega p``
(force ``Omega^2 F_r p``), and the static force as a constant. The matrix exponential
of the augmented system gives the zero-order-hold step for the held coil current.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

from .loads import static_force, unbalance_force
from .machine import Machine, MachineError
from .plant import ModalPlant, modal_plant
from .sensor import sensor_lag


@dataclass(frozen=True)
class SensedPlant:
    """Continuous mechanics + sensor lags: A(Omega) = A0 + Omega A1 (complex)."""

    A0: np.ndarray
    A1: np.ndarray
    B_current: np.ndarray  # (n, n_bearings) per ampere
    B_force: np.ndarray  # (n, n_dofs) per newton of nodal force
    C_voltage: np.ndarray  # (n_bearings, n): sensor output [V]
    C_sensor: np.ndarray  # (n_bearings, n): displacement at the sensor [m]
    C_nodes: np.ndarray  # (n_rotor_nodes, n): rotor node translations [m]
    n_plant: int
    plant: ModalPlant
    A_conj: np.ndarray | None = None  # x' gains A_conj conj(x): anisotropic supports
    # x' gains B_current_conj conj(i): an actuator whose ki differs in x and y
    B_current_conj: np.ndarray | None = None
    # v gains C_voltage_conj conj(x): a sensor that differs in x and y
    C_voltage_conj: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        return self.A0.shape[0]

    def A(self, speed: float) -> np.ndarray:
        return self.A0 + speed * self.A1


def sensed_plant(machine: Machine, plant: ModalPlant | None = None) -> SensedPlant:
    """Attach each bearing's sensor lag to the modal plant (supports that differ in x and
    y included: ``A_conj``). A sensor that differs in x and y pairs its x and y lag states
    into one complex state: ``(x + y)/2`` as the lag, ``(x - y)/2`` on conj terms
    (``A_conj``, ``C_voltage_conj``)."""
    plant = plant or modal_plant(machine, bearings=True, anisotropic=True)
    n_p, nb = plant.n_states, len(plant.bearings)
    blocks, conj_blocks = [], []  # per bearing (x + y)/2 and (x - y)/2 of its two lags
    for b in machine.magnetic_bearings:
        lx, ly = (sensor_lag(a.gain, a.tau) for a in b.axis_sensors)
        if lx[0].shape != ly[0].shape:
            raise MachineError(
                f"bearing {b.name}: its sensor has a lag on one axis only (tau 0 on the "
                "other); the model pairs the x and y sensor states, so give both axes a "
                "tau > 0 or both 0")
        blocks.append(tuple((X + Y) / 2 for X, Y in zip(lx, ly, strict=True)))
        conj_blocks.append(None if b.sensor_isotropic
                           else tuple((X - Y) / 2 for X, Y in zip(lx, ly, strict=True)))
    n_s = sum(b[0].shape[0] for b in blocks)
    n = n_p + n_s
    A0 = np.zeros((n, n), dtype=complex)
    A0[:n_p, :n_p] = plant.A0
    A1 = np.zeros((n, n), dtype=complex)
    A1[:n_p, :n_p] = plant.A1
    Cv = np.zeros((nb, n), dtype=complex)
    per_axis = any(c is not None for c in conj_blocks)
    A_conj = np.zeros((n, n), dtype=complex) if per_axis or plant.A_conj is not None else None
    Cv_conj = np.zeros((nb, n), dtype=complex) if per_axis else None
    r = n_p
    for j, ((As, Bs, Cs, Ds), minus) in enumerate(zip(blocks, conj_blocks, strict=True)):
        k = As.shape[0]
        A0[r:r + k, r:r + k] = As
        A0[r:r + k, :n_p] = Bs @ plant.C_sensor[j:j + 1]
        Cv[j, r:r + k] = Cs[0]
        Cv[j, :n_p] += Ds[0, 0] * plant.C_sensor[j]
        if minus is not None:  # the x and y sensors differ: conj terms (reading conj(y))
            Am, Bm, Cm, Dm = minus
            A_conj[r:r + k, r:r + k] = Am
            A_conj[r:r + k, :n_p] = Bm @ plant.C_sensor[j:j + 1].conj()
            Cv_conj[j, r:r + k] = Cm[0]
            Cv_conj[j, :n_p] += Dm[0, 0] * plant.C_sensor[j].conj()
        r += k

    def pad_rows(B: np.ndarray) -> np.ndarray:
        return np.vstack([B, np.zeros((n_s, B.shape[1]), dtype=B.dtype)])

    def pad_cols(C: np.ndarray) -> np.ndarray:
        return np.hstack([C, np.zeros((C.shape[0], n_s), dtype=C.dtype)])

    if plant.A_conj is not None:
        A_conj[:n_p, :n_p] = plant.A_conj
    return SensedPlant(
        A0=A0, A1=A1,
        B_current=pad_rows(plant.B_current),
        B_force=pad_rows(plant.B_force),
        C_voltage=Cv,
        C_sensor=pad_cols(plant.C_sensor),
        C_nodes=pad_cols(plant.C_nodes),
        n_plant=n_p,
        plant=plant,
        A_conj=A_conj,
        B_current_conj=(None if plant.B_current_conj is None
                        else pad_rows(plant.B_current_conj)),
        C_voltage_conj=Cv_conj,
    )


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]."""
    n, m = A.shape[0], B.shape[1]
    aug = np.zeros((n + m, n + m), dtype=np.result_type(A, B, complex))
    aug[:n, :n] = A * dt
    aug[:n, n:] = B * dt
    if not np.all(np.isfinite(aug)):
        raise MachineError(f"sampling at dt = {dt:g} s: non-finite plant matrix entries")
    E = la.expm(aug)
    if not np.all(np.isfinite(E)):
        raise MachineError(f"sampling at dt = {dt:g} s: the exact discretisation overflows "
                           "(a mode far faster than the period; a smaller dt or fewer modes)")
    return E[:n, :n], E[:n, n:]


@dataclass(frozen=True)
class SampledStep:
    """x_{k+1} = Ad x_k + Bd i_k + Bn (static) + Bu p_k, p_{k+1} = rot p_k, at one speed."""

    Ad: np.ndarray
    Bd: np.ndarray  # per ampere of held current
    b_static: np.ndarray  # effect of one sample of the (constant) static force
    b_unbalance: np.ndarray  # effect of one sample of the unbalance, per unit phasor p_k
    rotation: complex  # e^{j Omega dt}
    speed: float
    dt: float
    # anisotropic supports: x_{k+1} also gains Ad_conj conj(x_k) + Bd_conj conj(i_k)
    # + b_unbalance_conj conj(p_k) (None for an isotropic machine)
    Ad_conj: np.ndarray | None = None
    Bd_conj: np.ndarray | None = None
    b_unbalance_conj: np.ndarray | None = None


def sample(sensed: SensedPlant, speed: float, dt: float, b_static: np.ndarray | None = None,
           b_unbalance: np.ndarray | None = None) -> SampledStep:
    """Exact step of the sensed plant at constant ``speed`` [rad/s] over ``dt`` [s].

    ``b_static = B_force F_n`` and ``b_unbalance = B_force F_r`` (state-space vectors,
    projected once by the caller; None = no such force). The unbalance phasor ``p``
    (state, ``p' = j Omega p``, ``p_0 = 1`` at t = 0) and the constant static force are
    part of the exponential, so no input is approximated but the coil current, which the
    amplifier model of the controller holds.
    """
    if sensed.A_conj is not None:
        return _sample_doubled(sensed, speed, dt, b_static, b_unbalance)
    n, nb = sensed.n_states, sensed.B_current.shape[1]
    A = np.zeros((n + 1, n + 1), dtype=complex)
    A[:n, :n] = sensed.A(speed)
    if b_unbalance is not None:
        A[:n, n] = speed**2 * b_unbalance
    A[n, n] = 1j * speed
    B = np.zeros((n + 1, nb + 1), dtype=complex)
    B[:n, :nb] = sensed.B_current
    if b_static is not None:
        B[:n, nb] = b_static
    Ad, Bd = zoh(A, B, dt)
    return SampledStep(
        Ad=Ad[:n, :n], Bd=Bd[:n, :nb], b_static=Bd[:n, nb], b_unbalance=Ad[:n, n],
        rotation=complex(Ad[n, n]), speed=float(speed), dt=float(dt),
    )


def _sample_doubled(sensed: SensedPlant, speed: float, dt: float,
                    b_static: np.ndarray | None, b_unbalance: np.ndarray | None
                    ) -> SampledStep:
    """The exact step with supports that differ in x and y: the zero-order hold of the
    model of ``[x, conj(x), p, conj(p)]`` with inputs ``[i, conj(i), 1]`` (the conjugate
    half forced by the conjugate unbalance and static force), read on its ``x`` rows."""
    n, nb = sensed.n_states, sensed.B_current.shape[1]
    A, Ac = sensed.A(speed), sensed.A_conj
    N = 2 * n + 2
    M = np.zeros((N, N), dtype=complex)
    M[:n, :n], M[:n, n:2 * n] = A, Ac
    M[n:2 * n, :n], M[n:2 * n, n:2 * n] = Ac.conj(), A.conj()
    if b_unbalance is not None:
        M[:n, 2 * n] = speed**2 * b_unbalance
        M[n:2 * n, 2 * n + 1] = speed**2 * b_unbalance.conj()
    M[2 * n, 2 * n], M[2 * n + 1, 2 * n + 1] = 1j * speed, -1j * speed
    B = np.zeros((N, 2 * nb + 1), dtype=complex)
    B[:n, :nb] = sensed.B_current
    B[n:2 * n, nb:2 * nb] = sensed.B_current.conj()
    if sensed.B_current_conj is not None:  # ki_minus conj(i), and its conjugate
        B[:n, nb:2 * nb] = sensed.B_current_conj
        B[n:2 * n, :nb] = sensed.B_current_conj.conj()
    if b_static is not None:
        B[:n, 2 * nb] = b_static
        B[n:2 * n, 2 * nb] = b_static.conj()
    Ad, Bd = zoh(M, B, dt)
    return SampledStep(
        Ad=Ad[:n, :n], Bd=Bd[:n, :nb], b_static=Bd[:n, 2 * nb], b_unbalance=Ad[:n, 2 * n],
        rotation=complex(Ad[2 * n, 2 * n]), speed=float(speed), dt=float(dt),
        Ad_conj=Ad[:n, n:2 * n], Bd_conj=Bd[:n, nb:2 * nb],
        b_unbalance_conj=Ad[:n, 2 * n + 1],
    )


class SampledPlant:
    """The plant the model node steps: held currents in, sensor voltages and node
    displacements out. Recomputes the exact step when the speed changes.

    One sample is one matrix-vector product: ``[x; p]_{k+1} = F [x; p; i; 1]_k`` with
    ``F = [[Ad, b_unbalance, Bd, b_static], [0, e^{j Omega dt}, 0, 0]]``; with supports
    that differ in x and y, plus ``F_conj conj([x; p; i; 1]_k)`` (``F_conj`` from
    ``Ad_conj``, ``b_unbalance_conj``, ``Bd_conj``). The product's rows are the head
    ``[x; p]`` of the next stacked vector, copied back in one assignment.
    """

    def __init__(self, machine: Machine, dt: float, speed: float = 0.0) -> None:
        if not dt > 0:
            raise ValueError(f"dt: must be > 0 s, got {dt}")
        self.machine = machine
        self.sensed = sensed_plant(machine)
        self.dt = float(dt)
        model = self.sensed.plant.model
        self.f_static = static_force(machine, model)
        self.f_unbalance = unbalance_force(machine, model)
        self._b_static = self.sensed.B_force @ self.f_static  # projected once
        self._b_unbalance = self.sensed.B_force @ self.f_unbalance
        n, nb = self.sensed.n_states, self.sensed.B_current.shape[1]
        self._n, self._nb = n, nb
        # stacked vector [x; p; i; 1], its parts as views (made once: a slice costs a
        # numpy call per step), and the product's target [x; p]
        self._v = np.zeros(n + nb + 2, dtype=complex)
        self._v[n] = 1.0
        self._v[-1] = 1.0
        self._x, self._head = self._v[:n], self._v[:n + 1]
        self._current = self._v[n + 1:n + 1 + nb]
        self._next = np.empty(n + 1, dtype=complex)
        self.t = 0.0
        self._build(speed)

    def _build(self, speed: float) -> None:
        s = sample(self.sensed, speed, self.dt, self._b_static, self._b_unbalance)
        n, nb = self._n, self._nb
        F = np.zeros((n + 1, n + nb + 2), dtype=complex)
        F[:n, :n] = s.Ad
        F[:n, n] = s.b_unbalance
        F[:n, n + 1:n + 1 + nb] = s.Bd
        F[:n, n + nb + 1] = s.b_static
        F[n, n] = s.rotation
        Fc = None
        if s.Ad_conj is not None:
            Fc = np.zeros_like(F)
            Fc[:n, :n] = s.Ad_conj
            Fc[:n, n] = s.b_unbalance_conj
            Fc[:n, n + 1:n + 1 + nb] = s.Bd_conj
            self._conj_next = np.empty(n + 1, dtype=complex)
        self._step, self._F, self._F_conj = s, F, Fc

    @property
    def x(self) -> np.ndarray:
        """State at the current sample (a view: read it, or assign a whole new state)."""
        return self._x

    @x.setter
    def x(self, value: np.ndarray) -> None:
        self._x[:] = value

    @property
    def phasor(self) -> complex:
        """Unbalance phasor e^{j theta} of the current sample."""
        return complex(self._v[self._n])

    @phasor.setter
    def phasor(self, value: complex) -> None:
        self._v[self._n] = value

    @property
    def speed(self) -> float:
        return self._step.speed

    def set_speed(self, speed: float) -> None:
        """Change the spin speed [rad/s]; rebuilds the exact step if it differs."""
        if speed != self._step.speed:
            self._build(speed)

    def step(self, current: np.ndarray) -> None:
        """Advance one sample with the complex control currents ``current`` [A] held."""
        v = self._v
        self._current[:] = current
        np.dot(self._F, v, out=self._next)
        if self._F_conj is not None:
            np.dot(self._F_conj, v.conj(), out=self._conj_next)
            self._next += self._conj_next
        self._head[:] = self._next
        self.t += self.dt

    def voltages(self) -> np.ndarray:
        """Complex sensor outputs v = v_x + j v_y [V], one per bearing."""
        v = self.sensed.C_voltage @ self.x
        if self.sensed.C_voltage_conj is not None:
            v = v + self.sensed.C_voltage_conj @ self.x.conj()
        return v

    def sensor_displacements(self) -> np.ndarray:
        """Complex displacement at each sensor [m]."""
        return self.sensed.C_sensor @ self.x

    def node_displacements(self) -> np.ndarray:
        """Complex translation of every rotor node [m]."""
        return self.sensed.C_nodes @ self.x
