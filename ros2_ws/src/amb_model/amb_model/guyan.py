"""Guyan (static) condensation onto chosen master DOFs."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def guyan_transformation(K: sp.csr_array, masters: np.ndarray) -> np.ndarray:
    """T (n_dofs x n_masters) with q = T q_m: slaves follow masters statically.

    T has the identity on the master rows and -K_ss^-1 K_sm on the slave rows; the
    reduced matrices are T^T X T. K_ss must be non-singular (every slave DOF is held by
    some stiffness when the masters are fixed: true for beam slopes).
    """
    n = K.shape[0]
    masters = np.asarray(masters)
    slaves = np.setdiff1d(np.arange(n), masters)
    T = np.zeros((n, masters.size))
    T[masters, np.arange(masters.size)] = 1.0
    if slaves.size:
        K = sp.csr_array(K)
        Kss = K[slaves][:, slaves].tocsc()
        Ksm = K[slaves][:, masters].toarray()
        T[slaves] = -spla.splu(Kss).solve(Ksm)
    return T


def project(T: np.ndarray, X: sp.csr_array) -> np.ndarray:
    """T^T X T as a dense array."""
    return T.T @ (X @ T)
