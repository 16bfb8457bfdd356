"""Assembly of the mechanical model M q'' + (C - j Omega G) q' + (K - j Omega C_r) q = F (eq. 1).

DOF map (0-based): rotor node ``i`` carries the complex translation ``u_i`` at
``2 i`` and the complex slope ``phi_i`` at ``2 i + 1``; stator node ``j`` (when a
``stator`` section exists) carries one complex translation at ``2 n + j``, where
``n`` is the number of rotor nodes. M, C, G, K and C_r are real, symmetric and sparse;
supports that differ in x and y add the terms of ``MechanicalModel.K_skew`` etc.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .beam import beam_element
from .machine import Machine


@dataclass(frozen=True)
class MechanicalModel:
    """Assembled mechanical model (no magnetic bearings)."""

    M: sp.csr_array  # kg, kg m, kg m^2
    C: sp.csr_array  # N s/m ..., non-rotating plus rotating damping
    G: sp.csr_array  # gyroscopic, enters as -j Omega G q'
    K: sp.csr_array  # N/m ..., shaft + supports + stator springs
    Cr: sp.csr_array  # rotating damping, enters as -j Omega Cr q
    n_rotor_nodes: int
    n_stator_nodes: int
    positions: np.ndarray  # m, axial position of each rotor node
    # Supports that differ in x and y or cross-couple (``[fx, fy] = -K [x, y]``). In complex
    # coordinates their force is ``-(K_plus q + K_minus conj(q))``, with
    # K_plus = (kxx + kyy)/2 + j (kyx - kxy)/2 and K_minus = (kxx - kyy)/2 + j (kxy + kyx)/2.
    # K and C above hold Re(K_plus), Re(C_plus); the rest is here (None when zero):
    K_skew: sp.csr_array | None = None  # Im(K_plus), enters as + j K_skew q
    C_skew: sp.csr_array | None = None  # Im(C_plus), enters as + j C_skew q'
    K_conj: sp.csr_array | None = None  # K_minus (complex), acts on conj(q)
    C_conj: sp.csr_array | None = None  # C_minus (complex), acts on conj(q')

    @property
    def isotropic(self) -> bool:
        """No term in conj(q): the complex-coordinate model holds the machine as it is."""
        return self.K_conj is None and self.C_conj is None

    @property
    def n_dofs(self) -> int:
        return 2 * self.n_rotor_nodes + self.n_stator_nodes

    @property
    def translation_dofs(self) -> np.ndarray:
        """DOF index of the translation of each rotor node."""
        return 2 * np.arange(self.n_rotor_nodes)

    @property
    def rotation_dofs(self) -> np.ndarray:
        """DOF index of the slope of each rotor node."""
        return 2 * np.arange(self.n_rotor_nodes) + 1

    @property
    def stator_dofs(self) -> np.ndarray:
        """DOF index of each stator node."""
        return 2 * self.n_rotor_nodes + np.arange(self.n_stator_nodes)

    @property
    def master_dofs(self) -> np.ndarray:
        """All complex translations, rotor then stator: the Guyan masters."""
        return np.concatenate([self.translation_dofs, self.stator_dofs])

    def translation_selector(self) -> sp.csr_array:
        """S_u (n_rotor_nodes x n_dofs): picks the rotor-node translations from q."""
        n = self.n_rotor_nodes
        return sp.csr_array((np.ones(n), (np.arange(n), self.translation_dofs)),
                            shape=(n, self.n_dofs))


class _Triplets:
    """COO accumulator for one global matrix."""

    def __init__(self) -> None:
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.vals: list[np.ndarray] = []

    def add(self, dofs: np.ndarray, block: np.ndarray) -> None:
        r, c = np.meshgrid(dofs, dofs, indexing="ij")
        self.rows.append(r.ravel())
        self.cols.append(c.ravel())
        self.vals.append(np.asarray(block).ravel())

    def spring(self, a: int, b: int | None, k: complex) -> None:
        """Spring k between DOFs a and b (b None = ground)."""
        if b is None:
            self.add(np.array([a]), np.array([[k]]))
        else:
            self.add(np.array([a, b]), k * np.array([[1.0, -1.0], [-1.0, 1.0]]))

    def build(self, n: int) -> sp.csr_array:
        if not self.vals:
            return sp.csr_array((n, n))
        vals = np.concatenate(self.vals)
        return sp.coo_array(
            (vals if np.iscomplexobj(vals) else vals.astype(float),
             (np.concatenate(self.rows), np.concatenate(self.cols))),
            shape=(n, n),
        ).tocsr()

    def build_nonzero(self, n: int) -> sp.csr_array | None:
        """The matrix, or None when every entry is zero (an isotropic machine)."""
        if not any(np.any(v != 0) for v in self.vals):
            return None
        return self.build(n)


def complex_split(m: np.ndarray) -> tuple[complex, complex]:
    """A real 2 x 2 support matrix ``[[mxx, mxy], [myx, myy]]`` in complex coordinates:
    ``m [x, y]`` becomes ``m_plus q + m_minus conj(q)`` with ``q = x + j y``."""
    (mxx, mxy), (myx, myy) = m
    return (complex((mxx + myy) / 2, (myx - mxy) / 2),
            complex((mxx - myy) / 2, (mxy + myx) / 2))


def assemble(machine: Machine) -> MechanicalModel:
    """Assemble M, C, G, K, C_r of the rotor, passive supports and stator (no bearings)."""
    rotor = machine.rotor
    n_nodes = rotor.n_nodes
    n_stator = len(machine.stator.nodes) if machine.stator else 0
    n_dofs = 2 * n_nodes + n_stator
    M, C, G, K, Kb = (_Triplets() for _ in range(5))
    K_skew, C_skew, K_conj, C_conj = (_Triplets() for _ in range(4))

    element = 0
    for section in rotor.elements:
        mat = machine.materials[section.material]
        e = beam_element(
            section.length / section.n,
            section.od,
            section.id,
            mat.youngs_modulus,
            mat.shear_modulus,
            mat.poisson_ratio,
            mat.rho,
            rotor.beam_theory,
        )
        for _ in range(section.n):
            dofs = np.arange(2 * element, 2 * element + 4)
            M.add(dofs, e.M)
            G.add(dofs, e.G)
            Kb.add(dofs, e.K)
            element += 1

    for disk in rotor.masses:
        dofs = np.array([2 * disk.node, 2 * disk.node + 1])
        M.add(dofs, np.diag([disk.m, disk.jt]))
        G.add(dofs, np.diag([0.0, disk.jp]))

    for s in machine.supports:
        other = None if s.to_node is None else 2 * s.to_node
        k_plus, k_minus = complex_split(s.stiffness)
        c_plus, c_minus = complex_split(s.damping)
        K.spring(2 * s.node, other, k_plus.real)
        C.spring(2 * s.node, other, c_plus.real)
        if not s.isotropic:
            K_skew.spring(2 * s.node, other, k_plus.imag)
            C_skew.spring(2 * s.node, other, c_plus.imag)
            K_conj.spring(2 * s.node, other, k_minus)
            C_conj.spring(2 * s.node, other, c_minus)

    if machine.stator:
        base = 2 * n_nodes
        for j, node in enumerate(machine.stator.nodes):
            M.add(np.array([base + j]), np.array([[node.m]]))
            K.spring(base + j, None, node.k)
            C.spring(base + j, None, node.c)
        for link in machine.stator.links:
            a, b = (base + i for i in link.nodes)
            K.spring(a, b, link.k)
            C.spring(a, b, link.c)

    K_shaft = Kb.build(n_dofs)
    Cr = rotor.rotating_damping * K_shaft  # stiffness-proportional internal damping
    return MechanicalModel(
        M=M.build(n_dofs),
        C=C.build(n_dofs) + Cr,  # eq. 1: [C]_m holds non-rotating and rotating damping
        G=G.build(n_dofs),
        K=K.build(n_dofs) + K_shaft,
        Cr=sp.csr_array(Cr),
        n_rotor_nodes=n_nodes,
        n_stator_nodes=n_stator,
        positions=machine.node_positions,
        K_skew=K_skew.build_nonzero(n_dofs),
        C_skew=C_skew.build_nonzero(n_dofs),
        K_conj=K_conj.build_nonzero(n_dofs),
        C_conj=C_conj.build_nonzero(n_dofs),
    )
