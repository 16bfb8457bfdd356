"""Modal basis of the undamped, non-rotating mechanical model (paper: eigenvectors of M^-1 K)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la


@dataclass(frozen=True)
class ModalBasis:
    """Mass-normalised modes, lowest first (rigid-body modes included)."""

    omega2: np.ndarray  # (rad/s)^2, eigenvalues of K x = omega^2 M x
    vectors: np.ndarray  # (n_dofs, n_modes), Phi^T M Phi = I

    @property
    def frequencies(self) -> np.ndarray:
        """Natural frequencies [rad/s]; tiny negative round-off of rigid-body modes read as 0."""
        return np.sqrt(np.clip(self.omega2, 0.0, None))

    @property
    def n_modes(self) -> int:
        return self.vectors.shape[1]


def modal_basis(M: np.ndarray, K: np.ndarray, n_modes: int | None = None) -> ModalBasis:
    """The ``n_modes`` lowest modes of (K, M), clipped to the number of DOFs; None = all."""
    n = M.shape[0]
    keep = n if n_modes is None else min(n_modes, n)
    subset = None if keep == n else (0, keep - 1)
    omega2, vectors = la.eigh(K, M, subset_by_index=subset)
    return ModalBasis(omega2=omega2, vectors=vectors)
