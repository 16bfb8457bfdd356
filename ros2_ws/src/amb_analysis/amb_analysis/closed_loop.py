"""The exact closed loop A_CL(Omega) of eq. 22-23, controller states included.

Signal chain of each bearing (complex signals; a law that differs in x and y or mixes
them adds conj terms, :func:`axis_law_matrices`):
displacement at the sensor ``y_s`` -> sensor ``ks/(tau_s s + 1)`` -> ``v_t`` -> the law
that reads it (the bearing's own PID and/or TF, or an entry of ``controllers`` over
several bearings: ``amb_model.control_laws``) -> ``v_c`` (amplifier input) ->
amplifier ``ka/(tau_a s + 1)`` -> control current ``i_c`` -> actuator force
``-ki i_c`` on the rotor. With every gain positive the loop restores (net DC
stiffness ``ki ka kc ksens - ks``).

State order of the closed loop: plant modal states ``[eta', eta]``, then the sensor
states of every bearing, then the laws' states (the laws on bearings law after law, then
the paired states of the laws on axes), then the amplifier states, each
state scaled by a power of 2 (diagonal balancing, ``ClosedLoop.scaling``).
``A_CL(Omega) = A0 + Omega A1``: everything that does not depend on speed is built once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

from amb_controller.laws import first_order_lag
from amb_controller.mimo import law_state_space, place_laws
from amb_controller.transfer_function import StateSpace
from amb_model.control_laws import Law, machine_laws
from amb_model.loads import static_force, unbalance_force
from amb_model.machine import Machine, MachineError, MagneticBearing
from amb_model.plant import ModalPlant, anisotropic_loop_parts, doubled, modal_plant


@dataclass(frozen=True)
class BearingLoop:
    """The sensor and amplifier of one bearing, realised in controllable canonical form;
    ``sensor_y``/``amplifier_y`` the y axis's when it differs from x's."""

    name: str
    sensor: StateSpace
    amplifier: StateSpace
    sensor_y: StateSpace | None = None
    amplifier_y: StateSpace | None = None

    @classmethod
    def from_machine(cls, bearing: MagneticBearing) -> BearingLoop:
        def blocks(what: str, axes, isotropic: bool) -> tuple[StateSpace, StateSpace | None]:
            bx, by = (first_order_lag(a.gain, a.tau).to_state_space() for a in axes)
            if not isotropic and bx.n_states != by.n_states:
                raise MachineError(
                    f"bearing {bearing.name}: its {what} has a lag on one axis only (tau 0 on "
                    f"the other); the continuous analyses pair the x and y {what} states, so "
                    "give both axes a tau > 0 or both 0")
            return bx, None if isotropic else by

        sx, sy = blocks("sensor", bearing.axis_sensors, bearing.sensor_isotropic)
        ax, ay = blocks("amplifier", bearing.axis_amplifiers, bearing.amplifier_isotropic)
        return cls(name=bearing.name, sensor=sx, amplifier=ax, sensor_y=sy, amplifier_y=ay)

    @property
    def n_states(self) -> int:
        return self.sensor.n_states + self.amplifier.n_states


def _pairs(loops: list[BearingLoop], what: str) -> tuple[LoopMatrices, LoopMatrices | None]:
    """The bearings' sensors or amplifiers (``what``) on their complex signals:
    ``x' = A x + Ac conj(x) + B u + Bc conj(u)``, ``y = C x + Cc conj(x) + D u + Dc
    conj(u)``. A bearing's x and y lags pair into one complex state, ``(x + y)/2`` in
    ``A, B, C, D`` and ``(x - y)/2`` in the conj terms (None: all the same in x and y)."""
    same = _block_diag([getattr(b, what) for b in loops])
    ys = [getattr(b, what + "_y") for b in loops]
    if all(y is None for y in ys):
        return same, None
    y = _block_diag([getattr(b, what) if yb is None else yb
                     for b, yb in zip(loops, ys, strict=True)])
    return (LoopMatrices(*((getattr(same, k) + getattr(y, k)) / 2 for k in "ABCD")),
            LoopMatrices(*((getattr(same, k) - getattr(y, k)) / 2 for k in "ABCD")))


@dataclass(frozen=True)
class LawLoop:
    """One control law (``amb_model.control_laws``) realised: the sensor voltages of its
    inputs to the amplifier commands of its outputs (bearings' complex signals, or with
    ``on_axes`` real axis signals ``2 j + a``)."""

    name: str
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]
    law: StateSpace
    on_axes: bool = False

    @classmethod
    def from_law(cls, law: Law) -> LawLoop:
        return cls(law.name, law.inputs, law.outputs, law_state_space(law.settings()),
                   law.on_axes)


def machine_loops(machine: Machine, anisotropic: bool = False
                  ) -> tuple[list[BearingLoop], list[LawLoop]]:
    """The bearings' sensor and amplifier blocks, and the machine's laws, realised.
    ``anisotropic``: the caller takes sensors, laws and amplifiers that differ in x and y
    (their terms in conj(q), ``ClosedLoop.A_conj``); otherwise such a part is a
    MachineError naming it (``amb_model.plant.anisotropic_loop_parts``), so that no
    analysis drops those terms unnoticed."""
    laws = machine_laws(machine)
    parts = anisotropic_loop_parts(machine)
    if parts and not anisotropic:
        raise MachineError(
            f"{', '.join(parts)}: sensors, laws or amplifiers that differ in x and y (or laws "
            "that mix them) need the model of q "
            "and conj(q); aa.eigenvalues, campbell, eigen_loci, root_locus, "
            "unbalance_response, static_response, sensitivity, discrete_eigenvalues, the "
            "modal convergence study and the twin take it; the design views and studies and "
            "the loop transfer do not yet")
    return ([BearingLoop.from_machine(b) for b in machine.magnetic_bearings],
            [LawLoop.from_law(law) for law in laws])


def _law_matrices(laws: list[LawLoop], n_bearings: int) -> LoopMatrices:
    """Every law as one system from the bearings' sensor voltages to their amplifier
    commands: the laws' states one after the other, each law's B, C, D at its bearings."""
    A, B, C, D, _ = place_laws([w.law for w in laws], [(w.inputs, w.outputs) for w in laws],
                               n_bearings)
    return LoopMatrices(A, B, C, D)


@dataclass(frozen=True)
class WidelyLinearLaws:
    """Laws on real axis signals written on the complex signals of the bearings:
    ``rho' = A rho + Ac conj(rho) + B v + Bc conj(v)``,
    ``u = C rho + Cc conj(rho) + D v + Dc conj(v)`` (``v`` the bearings' complex sensor
    voltages, ``u`` their complex amplifier commands, ``rho`` complex law states)."""

    A: np.ndarray
    Ac: np.ndarray
    B: np.ndarray
    Bc: np.ndarray
    C: np.ndarray
    Cc: np.ndarray
    D: np.ndarray
    Dc: np.ndarray


def axis_law_matrices(laws: list[LawLoop], n_bearings: int) -> WidelyLinearLaws:
    """The laws on axes as one real system ``r' = R r + S u_r``, ``y_r = P r + Q u_r`` over
    the axis signals (``u_r = [Re v_0, Im v_0, Re v_1, ...]``), written on complex signals.

    The N real states pair into N/2 complex ones, ``rho_k = r_k + j r_(k + N/2)`` (any
    pairing is a change of variables; with one bearing's x and y laws of the same order it
    pairs x state k with y state k), so
    ``r = G rho + conj(G rho)`` with ``G = [I; -j I] / 2`` and ``rho = T r``,
    ``T = [I, j I]``. With ``u_r = E v + conj(E v)`` and ``v_c = F y_r`` (``E`` takes real
    and imaginary parts, ``F`` rebuilds ``x + j y``): ``A = T R G``, ``Ac = T R conj(G)``,
    ``B = T S E``, ``Bc = T S conj(E)``, ``C = F P G``, ``Cc = F P conj(G)``, ``D = F Q E``,
    ``Dc = F Q conj(E)``. An odd N has no such pairing (the real loop would have an odd
    number of states beside complex ones): refused."""
    nb2 = 2 * n_bearings
    R, S, P, Q, _ = place_laws([w.law for w in laws], [(w.inputs, w.outputs) for w in laws],
                               nb2)
    n = R.shape[0]
    if n % 2:
        counts = ", ".join(f"{w.name} {w.law.n_states}" for w in laws)
        raise MachineError(
            f"laws {[w.name for w in laws]}: the laws that differ in x and y have {n} states "
            f"together ({counts}); the continuous analyses model them on q = x + j y and "
            "conj(q) together, which pairs their real states, so their number must be even "
            "(e.g. the same law structure on both axes); the sampled loop and the twin take "
            "any number")
    h = n // 2
    eye = np.eye(h)
    T = np.hstack([eye, 1j * eye])
    G = np.vstack([eye, -1j * eye]) / 2
    E = np.zeros((nb2, n_bearings), dtype=complex)
    E[0::2] = np.eye(n_bearings) / 2
    E[1::2] = -0.5j * np.eye(n_bearings)
    F = np.zeros((n_bearings, nb2), dtype=complex)
    F[:, 0::2] = np.eye(n_bearings)
    F[:, 1::2] = 1j * np.eye(n_bearings)
    return WidelyLinearLaws(A=T @ R @ G, Ac=T @ R @ G.conj(), B=T @ S @ E, Bc=T @ S @ E.conj(),
                            C=F @ P @ G, Cc=F @ P @ G.conj(), D=F @ Q @ E, Dc=F @ Q @ E.conj())


@dataclass(frozen=True)
class LoopMatrices:
    """A real block-diagonal MIMO chain over the bearings: x' = A x + B u, y = C x + D u."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray


def _block_diag(systems: list[StateSpace]) -> LoopMatrices:
    def diag(mats: list[np.ndarray]) -> np.ndarray:
        return la.block_diag(*mats) if mats else np.zeros((0, 0))  # no bearings: no loop

    return LoopMatrices(
        A=diag([s.A for s in systems]),
        B=diag([s.B for s in systems]),
        C=diag([s.C for s in systems]),
        D=diag([s.D for s in systems]),
    )


@dataclass(frozen=True)
class ClosedLoop:
    """zeta' = A_CL(Omega) zeta + B_force F, with outputs at the sensors and rotor nodes.

    ``F`` is a complex force vector over the full DOF map (static loads as they are,
    unbalance as ``Omega^2 F_r``). ``B_disturbance`` injects an additive signal at each
    bearing's amplifier input and ``C_amp_input`` reads that signal back; with the
    injection itself, S = 1 + C_amp_input (sI - A)^-1 B_disturbance (sensitivity; with
    conj terms, of the real form: ``amb_analysis.sensitivity``).
    """

    A0: np.ndarray
    A1: np.ndarray
    B_force: np.ndarray
    C_sensor: np.ndarray  # displacement at each sensor [m]
    C_nodes: np.ndarray  # translation of every rotor node [m]
    B_disturbance: np.ndarray  # (n, n_bearings), real signal at the amplifier input [V]
    C_amp_input: np.ndarray  # (n_bearings, n)
    C_current: np.ndarray  # (n_bearings, n): control current i_c [A]
    n_plant: int  # leading states that belong to the mechanical plant
    plant: ModalPlant
    loops: tuple[BearingLoop, ...]
    laws: tuple[LawLoop, ...]
    gain: float
    scaling: np.ndarray  # zeta = scaling * zeta': the diagonal balancing of the states
    # zeta' gains A_conj conj(zeta): supports or actuators that differ in x and y (with an
    # actuator's ki_minus this term carries the loop gain)
    A_conj: np.ndarray | None = None
    # (n, n_bearings): zeta' gains B_disturbance_conj conj(d) (an actuator's ki_minus)
    B_disturbance_conj: np.ndarray | None = None
    # laws on axes: the amplifier input and the current gain these times conj(zeta)
    C_amp_input_conj: np.ndarray | None = None
    C_current_conj: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        return self.A0.shape[0]

    @property
    def controller_states(self) -> slice:
        """States of the sensors, controllers and amplifiers."""
        return slice(self.n_plant, self.n_states)

    def A(self, speed: float) -> np.ndarray:
        """A_CL at spin speed ``speed`` [rad/s]."""
        return self.A0 + speed * self.A1

    def real_A(self, speed: float) -> np.ndarray:
        """The matrix whose spectrum is the real closed loop's: ``A(speed)`` for an
        isotropic machine, else that of ``[zeta, conj(zeta)]`` (the bearings' laws are
        real, so the conjugate loop is the same loop)."""
        return doubled(self.A(speed), self.A_conj)

    def static_force(self, machine: Machine) -> np.ndarray:
        return static_force(machine, self.plant.model)

    def unbalance_force(self, machine: Machine) -> np.ndarray:
        return unbalance_force(machine, self.plant.model)


def close_loop(plant: ModalPlant, loops: list[BearingLoop], laws: list[LawLoop],
               gain: float = 1.0, scaling: np.ndarray | None = None) -> ClosedLoop:
    """Series then feedback connection of plant, bearing chains and laws (eq. 22-23,
    Fig. 2): sensors, then the laws (each from its inputs to its outputs), then amplifiers.

    Laws on bearings act on the complex signals as they are; laws on axes (``on_axes``)
    through :func:`axis_law_matrices`, their conj terms in ``A_conj`` (states after those
    of the laws on bearings). ``gain`` multiplies every law's output (root locus against
    loop gain). ``scaling``: the diagonal state scaling to use (default: balance this
    loop's A0).
    """
    np_ = plant.n_states
    nb = len(loops)
    sen, sen_c = _pairs(loops, "sensor")  # sen_c: sensors that differ in x and y
    ctl = _law_matrices([w for w in laws if not w.on_axes], nb)
    axial = [w for w in laws if w.on_axes]
    wl = axis_law_matrices(axial, nb) if axial else None
    amp, amp_c = _pairs(loops, "amplifier")  # amp_c: amplifiers that differ in x and y
    nw = wl.A.shape[0] if wl is not None else 0
    ns, nc, na = sen.A.shape[0], ctl.A.shape[0] + nw, amp.A.shape[0]
    n = np_ + ns + nc + na
    ip, is_, ic, ia = (slice(0, np_), slice(np_, np_ + ns), slice(np_ + ns, np_ + ns + nc),
                       slice(np_ + ns + nc, n))
    ib, iw = slice(ic.start, ic.stop - nw), slice(ic.stop - nw, ic.stop)  # on bearings, axes
    Cp, Bi = plant.C_sensor, plant.B_current
    g = gain

    # Signals as linear maps of the closed-loop state (and of the injection d):
    #   v_t = Ds Cp z + Cs xs;  v_c = g (Cc xc + Dc v_t) + d;  i_c = Ca xa + Da v_c
    # and of its conjugate (sensors, laws or amplifiers that differ in x and y): v_t gains
    # vt_conj conj(zeta), v_c vc_conj, i_c i_conj
    vt = np.zeros((nb, n), dtype=complex)
    vt[:, ip] = sen.D @ Cp
    vt[:, is_] = sen.C
    vt_conj = vc_conj = i_conj = None
    if sen_c is not None:
        vt_conj = np.zeros((nb, n), dtype=complex)
        vt_conj[:, ip] = sen_c.D @ Cp.conj()
        vt_conj[:, is_] = sen_c.C
        vc_conj = g * (ctl.D @ vt_conj)
    vc = g * (ctl.D @ vt)
    vc[:, ib] += g * ctl.C
    if wl is not None:
        vc += g * (wl.D @ vt)
        vc[:, iw] += g * wl.C
        add = g * (wl.Dc @ vt.conj())
        add[:, iw] += g * wl.Cc
        if vt_conj is not None:
            vc += g * (wl.Dc @ vt_conj.conj())
            add += g * (wl.D @ vt_conj)
        vc_conj = add if vc_conj is None else vc_conj + add
    if vc_conj is not None:
        i_conj = amp.D @ vc_conj
    i_c = amp.D @ vc
    i_c[:, ia] += amp.C
    if amp_c is not None:  # i gains Dc conj(v_c) + Cc conj(x_a)
        i_conj = amp_c.D @ vc.conj() if i_conj is None else i_conj + amp_c.D @ vc.conj()
        i_conj[:, ia] += amp_c.C
        if vc_conj is not None:
            i_c += amp_c.D @ vc_conj.conj()

    A0 = np.zeros((n, n), dtype=complex)
    A0[ip, ip] = plant.A0
    A0[ip] += Bi @ i_c
    A0[is_, ip] = sen.B @ Cp
    A0[is_, is_] += sen.A
    A0[ib] += ctl.B @ vt
    A0[ib, ib] += ctl.A
    if wl is not None:
        A0[iw] += wl.B @ vt
        A0[iw, iw] += wl.A
    A0[ia] += amp.B @ vc
    A0[ia, ia] += amp.A
    A1 = np.zeros((n, n), dtype=complex)
    A1[ip, ip] = plant.A1
    # the conj(zeta) terms: the plant's (supports, actuators that differ in x and y), the
    # laws on axes'
    A_conj = None
    if plant.A_conj is not None or vc_conj is not None or amp_c is not None:
        A_conj = np.zeros((n, n), dtype=complex)
        if plant.A_conj is not None:
            A_conj[ip, ip] = plant.A_conj
        if sen_c is not None:  # x_s' gains As_c conj(x_s) + Bs_c conj(y)
            A_conj[is_, ip] += sen_c.B @ Cp.conj()
            A_conj[is_, is_] += sen_c.A
            A_conj[ib] += ctl.B @ vt_conj
            if wl is not None:
                A_conj[iw] += wl.B @ vt_conj
                A0[iw] += wl.Bc @ vt_conj.conj()
        if plant.B_current_conj is not None:  # ki_minus conj(i_c): the current's conj term
            A_conj[ip] += plant.B_current_conj @ i_c.conj()
            if i_conj is not None:
                A0[ip] += plant.B_current_conj @ i_conj.conj()
        if i_conj is not None:
            A_conj[ip] += Bi @ i_conj
        if wl is not None:
            A_conj[iw] += wl.Bc @ vt.conj()
            A_conj[iw, iw] += wl.Ac
        if vc_conj is not None:
            A_conj[ia] += amp.B @ vc_conj
        if amp_c is not None:  # x_a' gains Ac conj(x_a) + Bc conj(v_c)
            A_conj[ia] += amp_c.B @ vc.conj()
            A_conj[ia, ia] += amp_c.A
            if vc_conj is not None:
                A0[ia] += amp_c.B @ vc_conj.conj()

    # Injection d at the amplifier input: enters the amplifier states and i_c (and, through
    # amplifiers that differ in x and y, conj(d) too).
    Bd = np.zeros((n, nb), dtype=complex)
    Bd[ia] = amp.B
    Bd[ip] += Bi @ amp.D

    def pad(C: np.ndarray) -> np.ndarray:
        return np.hstack([C, np.zeros((C.shape[0], n - np_))])

    # Diagonal balancing (exact powers of 2): zeta = D zeta'. Modal velocities, modal
    # displacements and loop states differ by many decades; balancing keeps the sweeps'
    # solves well conditioned. Eigenvalues, participation and every output are unchanged.
    if not (np.all(np.isfinite(A0)) and np.all(np.isfinite(A1))):
        raise MachineError("magnetic_bearings: the closed loop has non-finite entries (the "
                           "plant and the bearing gains span too many decades)")
    if scaling is None:
        _, (scaling, _) = la.matrix_balance(A0, permute=False, separate=True)
    d = scaling
    left, right = 1.0 / d[:, None], d[None, :]
    Bd_conj = None
    if plant.B_current_conj is not None or amp_c is not None:
        Bd_conj = np.zeros((n, nb), dtype=complex)
        if plant.B_current_conj is not None:
            Bd_conj[ip] = plant.B_current_conj @ amp.D
        if amp_c is not None:  # i gains Dc conj(d), x_a' gains Bc conj(d)
            Bd_conj[ia] = amp_c.B
            Bd_conj[ip] += Bi @ amp_c.D
            if plant.B_current_conj is not None:
                Bd[ip] += plant.B_current_conj @ amp_c.D.conj()
        Bd_conj = Bd_conj * left
    if A_conj is not None:
        A_conj = A_conj * left * right

    return ClosedLoop(
        A0=A0 * left * right,
        A1=A1 * left * right,
        B_force=np.vstack([plant.B_force, np.zeros((n - np_, plant.B_force.shape[1]))]) * left,
        C_sensor=pad(plant.C_sensor) * right,
        C_nodes=pad(plant.C_nodes) * right,
        B_disturbance=Bd * left,
        C_amp_input=vc * right,
        C_current=i_c * right,
        n_plant=np_,
        plant=plant,
        loops=tuple(loops),
        laws=tuple(laws),
        gain=gain,
        scaling=d,
        A_conj=A_conj,
        B_disturbance_conj=Bd_conj,
        C_amp_input_conj=None if vc_conj is None else vc_conj * right,
        C_current_conj=None if i_conj is None else i_conj * right,
    )


def closed_loop(machine: Machine, gain: float = 1.0, anisotropic: bool = False) -> ClosedLoop:
    """Build A_CL(Omega) for a machine: assembly, reduction and realisation, once.
    ``anisotropic``: the caller takes supports, actuators or laws that differ in x and y
    (``A_conj``, ``C_amp_input_conj``, ``C_current_conj``)."""
    # A machine without magnetic bearings gives the mechanical model alone (no loop states).
    plant = modal_plant(machine, bearings=True, anisotropic=anisotropic)
    loops, laws = machine_loops(machine, anisotropic)
    return close_loop(plant, loops, laws, gain)


def with_gain(loop: ClosedLoop, gain: float) -> ClosedLoop:
    """The same loop with another overall gain factor (same plant, same state scaling, so
    the two state matrices can be compared and combined)."""
    return close_loop(loop.plant, list(loop.loops), list(loop.laws), gain, loop.scaling)
