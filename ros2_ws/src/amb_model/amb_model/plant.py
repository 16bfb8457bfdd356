"""The open-loop plant in complex modal state space (eq. 14-21).

State ``z = [eta', eta]`` (modal velocities, then modal displacements; eq. 19).
Everything that does not depend on the spin speed is built once: the state matrix
is ``A(Omega) = A0 + Omega A1``, with the gyroscopic and rotating-damping terms in
``A1``. Inputs: control currents of each bearing (``B_current``) and complex
physical forces over the full DOF map (``B_force``; static loads use it as is,
unbalance as ``Omega^2 F_r``). Outputs: sensor displacements (``C_sensor``) and
complex translations of every rotor node (``C_nodes``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp

from .amb_element import AmbElement, bearing_elements
from .assembly import MechanicalModel, assemble, complex_split
from .guyan import guyan_transformation, project
from .machine import Machine, MachineError
from .modal import ModalBasis, modal_basis


@dataclass(frozen=True)
class Reduction:
    """q = T Phi eta: Guyan (or identity) then modal truncation."""

    T: np.ndarray  # (n_dofs, n_reduced)
    basis: ModalBasis  # modes of the reduced (T^T M T, T^T K T)

    @property
    def Psi(self) -> np.ndarray:
        """Full DOFs per modal coordinate (n_dofs, n_modes)."""
        return self.T @ self.basis.vectors


def reduce(model: MechanicalModel, guyan: bool = True, n_modes: int | None = None) -> Reduction:
    """Guyan condensation onto the translations (if asked), then the modal basis.

    The modes come from the non-rotating mechanical model with passive supports and
    without the bearings' negative stiffness (docs/conventions.md).
    """
    _finite("assembly", model.M, model.K, model.C, model.G)
    try:
        T = guyan_transformation(model.K, model.master_dofs) if guyan else np.eye(model.n_dofs)
    except RuntimeError as exc:  # splu: "Factor is exactly singular"
        raise MachineError("model.guyan: the slopes cannot be condensed onto the translations "
                           f"(K_ss is singular: {exc}); set model.guyan: false") from None
    Mr, Kr = project(T, model.M), project(T, model.K)
    _finite("model.guyan: the condensed model", Mr, Kr)
    try:
        basis = modal_basis(Mr, Kr, n_modes)
    except (la.LinAlgError, ValueError) as exc:
        raise MachineError("rotor: no modal basis (the mass matrix is not positive definite "
                           f"or the eigensolver failed: {' '.join(str(exc).split())[:120]})"
                           ) from None
    _finite("rotor: the modal basis", basis.omega2, basis.vectors)
    return Reduction(T=T, basis=basis)


def modal_damping(basis: ModalBasis, zeta: float) -> np.ndarray:
    """Equivalent viscous damping in the modal coordinates, ``diag(2 zeta omega_i)``
    [1/s, per unit modal mass]: with mass-normalised modes (``Phi^T M Phi = I``) each
    mode of the natural system alone then has the damping ratio ``zeta`` (its roots
    ``-zeta omega_i +- j omega_i sqrt(1 - zeta^2)``). Non-rotating: it does not add the
    rotating-damping terms of ``rotor.rotating_damping``."""
    return np.diag(2.0 * zeta * basis.frequencies)


def _finite(what: str, *arrays) -> None:
    """MachineError if a matrix built from a loaded machine holds inf or nan."""
    for a in arrays:
        data = a.data if hasattr(a, "tocsr") else np.asarray(a)
        if not np.all(np.isfinite(data)):
            raise MachineError(f"{what}: non-finite matrix entries (the machine's numbers "
                               "span too many decades to be combined in double precision)")


@dataclass(frozen=True)
class ModalPlant:
    """Open-loop plant z' = A(Omega) z + B_current i_c + B_force F, y_s = C_sensor z (eq. 18-21)."""

    A0: np.ndarray  # (2n, 2n) complex
    A1: np.ndarray  # (2n, 2n) complex, per rad/s of spin speed
    B_current: np.ndarray  # (2n, n_bearings): per ampere of control current
    B_force: np.ndarray  # (2n, n_dofs): per newton of complex nodal force
    C_sensor: np.ndarray  # (n_bearings, 2n): measured displacement z_p - z_q [m]
    C_nodes: np.ndarray  # (n_rotor_nodes, 2n): translation of every rotor node [m]
    bearings: tuple[AmbElement, ...]
    model: MechanicalModel
    reduction: Reduction
    # (2n, 2n) complex: z' gains A_conj conj(z) when supports or actuators differ in x and
    # y (MechanicalModel.K_conj, C_conj, the actuators' ks_minus); None for an isotropic
    # machine
    A_conj: np.ndarray | None = None
    # (2n, n_bearings): z' gains B_current_conj conj(i_c) when an actuator's ki differs in
    # x and y (ki_minus); None when none does
    B_current_conj: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        return self.A0.shape[0]

    @property
    def n_modes(self) -> int:
        return self.n_states // 2

    def A(self, speed: float) -> np.ndarray:
        """State matrix at spin speed ``speed`` [rad/s] (eq. 19)."""
        return self.A0 + speed * self.A1

    def real_A(self, speed: float) -> np.ndarray:
        """The matrix whose spectrum is the real system's: ``A(speed)`` when isotropic,
        else the state matrix of ``[z, conj(z)]`` (see :func:`doubled`)."""
        return doubled(self.A(speed), self.A_conj)


def doubled(A: np.ndarray, A_conj: np.ndarray | None) -> np.ndarray:
    """``[[A, A_conj], [conj(A_conj), conj(A)]]``: the state matrix of ``[z, conj(z)]``
    for ``z' = A z + A_conj conj(z)``. Its spectrum is that of the real system (closed
    under conjugation); ``A`` itself when ``A_conj`` is None."""
    if A_conj is None:
        return A
    return np.block([[A, A_conj], [A_conj.conj(), A.conj()]])


def anisotropic_supports(machine: Machine) -> list[str]:
    """Paths of the supports that differ in x and y (not a complex-coordinate model)."""
    return [f"supports[{i}]" for i, s in enumerate(machine.supports)
            if complex_split(s.stiffness)[1] != 0 or complex_split(s.damping)[1] != 0]


def anisotropic_plant_parts(machine: Machine) -> list[str]:
    """Paths of the plant's parts that differ in x and y: supports, and actuators given per
    axis with other ki or ks in y than in x."""
    return anisotropic_supports(machine) + [
        f"magnetic_bearings[{i}].actuator" for i, b in enumerate(machine.magnetic_bearings)
        if not b.actuator_isotropic]


def anisotropic_loop_parts(machine: Machine) -> list[str]:
    """Paths of the loop's parts that differ in x and y: sensors, and what puts laws on
    axis signals (``amb_model.control_laws.laws_on_axes``: laws that differ or mix the
    planes, amplifiers that differ)."""
    from .control_laws import laws_on_axes

    laws = laws_on_axes(machine)
    sensors = [f"magnetic_bearings[{i}].sensor" for i, b in enumerate(machine.magnetic_bearings)
               if not b.sensor_isotropic]
    amplifiers = [f"magnetic_bearings[{i}].amplifier"
                  for i, b in enumerate(machine.magnetic_bearings)
                  if not b.amplifier_isotropic and f"magnetic_bearings[{i}].amplifier" not in laws]
    return sensors + laws + amplifiers


def anisotropic_parts(machine: Machine) -> list[str]:
    """Paths of everything that differs in x and y: the plant's parts
    (:func:`anisotropic_plant_parts`) and the loop's (:func:`anisotropic_loop_parts`).
    Empty: the machine is the same in every direction (the complex-coordinate model holds
    it)."""
    return anisotropic_plant_parts(machine) + anisotropic_loop_parts(machine)


def modal_plant(machine: Machine, bearings: bool = True, anisotropic: bool = False
                ) -> ModalPlant:
    """Assemble, reduce and cast the machine into the modal state space of eq. 18-21.

    With ``bearings=False`` the plant is the mechanical model alone (no negative
    stiffness, no current inputs). The reduction follows ``machine.model``.
    ``anisotropic``: whether the caller takes a plant with ``A_conj`` (supports that
    differ in x and y); otherwise such a machine is a MachineError naming the supports,
    so that no analysis drops the conj(q) terms unnoticed.
    """
    model = assemble(machine)
    per_axis = bearings and any(not b.actuator_isotropic for b in machine.magnetic_bearings)
    if (not model.isotropic or per_axis) and not anisotropic:
        raise MachineError(
            f"{', '.join(anisotropic_plant_parts(machine))}: supports or actuators that "
            "differ in x "
            "and y (kxx != kyy, or kxy + kyx != 0, or the same in damping; ki or ks per axis) "
            "need the model of q and conj(q); aa.eigenvalues, campbell, eigen_loci, "
            "root_locus, "
            "unbalance_response, static_response, sensitivity, discrete_eigenvalues, the "
            "modal convergence study and the twin take it; the design views and studies "
            "do not yet "
            "(docs/machine_file.md, \"Anisotropic supports\")")
    red = reduce(model, machine.model.guyan, machine.model.n_modes)
    Psi = red.Psi
    elements = tuple(bearing_elements(machine, model)) if bearings else ()
    n, nd = red.basis.n_modes, model.n_dofs

    Mbar = Psi.T @ (model.M @ Psi)  # projected, not assumed diagonal
    Cbar = Psi.T @ (model.C @ Psi) + modal_damping(red.basis, machine.model.modal_damping)
    Gbar = Psi.T @ (model.G @ Psi)
    Crbar = Psi.T @ (model.Cr @ Psi)
    K = model.K.copy()
    for e in elements:
        K = K + e.negative_stiffness(nd)
    Kbar = Psi.T @ (K @ Psi)  # eq. 16: K + K_u
    if model.K_skew is not None:  # cross-coupling that turns with the rotor frame
        Kbar = Kbar + 1j * (Psi.T @ (model.K_skew @ Psi))
    if model.C_skew is not None:
        Cbar = Cbar + 1j * (Psi.T @ (model.C_skew @ Psi))

    _finite("model: the modal matrices", Mbar, Cbar, Gbar, Crbar, Kbar)
    try:
        chol = la.cho_factor(Mbar)
    except la.LinAlgError:
        raise MachineError("rotor: the projected mass matrix is not positive definite "
                           "(retain fewer modes, or give the massless DOFs some mass)") from None

    def minv(X: np.ndarray) -> np.ndarray:
        return la.cho_solve(chol, X)

    zero, eye = np.zeros((n, n)), np.eye(n)
    A0 = np.block([[-minv(Cbar), -minv(Kbar)], [eye, zero]]).astype(complex)
    A1 = np.block([[1j * minv(Gbar), 1j * minv(Crbar)], [zero, zero]])
    force = np.vstack([minv(Psi.T), np.zeros((n, nd))]).astype(complex)

    if elements:
        b = np.column_stack([e.force_per_current(nd) for e in elements])
        c = np.vstack([e.sensor_row(nd) for e in elements])
        B_current = force @ b
        C_sensor = np.hstack([np.zeros((len(elements), n)), c @ Psi]).astype(complex)
    else:
        B_current = np.zeros((2 * n, 0), dtype=complex)
        C_sensor = np.zeros((0, 2 * n), dtype=complex)
    C_nodes = np.hstack([np.zeros((model.n_rotor_nodes, n)), Psi[model.translation_dofs]])
    _finite("model: the modal state space", A0, A1, force, B_current, C_sensor)
    A_conj = B_current_conj = None
    per_axis = [e for e in elements if not e.isotropic]
    if not model.isotropic or per_axis:  # conj(q) terms: - Mbar^-1 (C_minus q' + K_minus q)
        def conj_term(X: sp.csr_array | None) -> np.ndarray:
            return np.zeros((n, n)) if X is None else -minv(Psi.T @ (X @ Psi))

        K_conj = model.K_conj
        for e in per_axis:
            Ku = e.negative_stiffness(nd, e.ks_minus)
            K_conj = Ku if K_conj is None else K_conj + Ku
        A_conj = np.block([[conj_term(model.C_conj), conj_term(K_conj)],
                           [zero, zero]]).astype(complex)
        _finite("model: the conj(q) terms of the supports and actuators", A_conj)
        if per_axis:
            B_current_conj = force @ np.column_stack(
                [e.force_per_current(nd, e.ki_minus) for e in elements])

    return ModalPlant(
        A0=A0,
        A1=A1,
        B_current=B_current,
        B_force=force,
        C_sensor=C_sensor,
        C_nodes=C_nodes.astype(complex),
        bearings=elements,
        model=model,
        reduction=red,
        A_conj=A_conj,
        B_current_conj=B_current_conj,
    )
