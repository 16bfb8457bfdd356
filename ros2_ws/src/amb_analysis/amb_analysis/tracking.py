"""Following modes along a parameter (spin speed, loop gain) by eigenvector correlation.

For ``A(p) = A0 + p A1``: at every point the eigenproblem is solved once; modes are
paired with the previous point by the Hungarian algorithm on a cost that combines
the eigenvector correlation (MAC) with the distance to a first-order prediction of
each eigenvalue, ``s(p + dp) ~ s + dp (w^H A1 v)``. Sorting plays no part, so
crossing and veering lines keep their identity.

Where a mode lives: participation factors ``p_ki = |v_ki w_ik|`` (right and left
eigenvectors, ``W = V^-1``), which do not depend on how the states are scaled; the
controller share of a mode is the sum over the controller states.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
from scipy.optimize import linear_sum_assignment


@dataclass(frozen=True)
class TrackedModes:
    params: np.ndarray  # (n,)
    eigenvalues: np.ndarray  # (n, k) complex, column j is one mode
    controller_share: np.ndarray  # (n, k) in [0, 1]


def _correlation_vectors(V: np.ndarray, s: np.ndarray, n_velocity: int,
                         scaling: np.ndarray) -> np.ndarray:
    """Unit columns of the mechanical part of each mode shape, in physical (unbalanced)
    modal coordinates, with the modal velocities scaled by 1/|s| so that forward and
    backward whirl of one shape (velocity +-j omega x displacement) come out orthogonal.
    Loop states (arbitrary units) stay out of the correlation."""
    U = V[:2 * n_velocity] * scaling[:2 * n_velocity, None]
    U[:n_velocity] /= np.maximum(np.abs(s), 1.0)
    return U / np.maximum(np.linalg.norm(U, axis=0), 1e-300)


def track_modes(
    A0: np.ndarray,
    A1: np.ndarray,
    params: np.ndarray,
    controller_states: slice,
    n_velocity: int,
    scaling: np.ndarray | None = None,
    progress=None,
) -> TrackedModes:
    """Eigenvalues of A0 + p A1 for each p in ``params``, columns tracked across p.

    ``n_velocity``: the number of modal velocities, the leading states (followed by as many
    modal displacements): the MAC uses these ``2 n_velocity`` states. ``scaling``: the
    diagonal state scaling of A0/A1 (``ClosedLoop.scaling``), undone for the MAC.
    ``progress``: optional callable(i, n) called after each point.
    """
    params = np.asarray(params, dtype=float)
    n = A0.shape[0]
    scaling = np.ones(n) if scaling is None else np.asarray(scaling, dtype=float)
    eig = np.empty((params.size, n), dtype=complex)
    share = np.empty((params.size, n))
    prev = None
    for i, p in enumerate(params):
        s, V = la.eig(A0 + p * A1, check_finite=False, overwrite_a=True)
        try:
            W = la.inv(V, check_finite=False)
        except la.LinAlgError:  # defective A (e.g. the double zero of a free rigid body)
            W = la.pinv(V)
        P = np.abs(V * W.T)  # P[k, j] = |v_kj w_jk|
        ctrl = P[controller_states].sum(axis=0) / P.sum(axis=0)
        slope = np.einsum("ij,ji->i", W, A1 @ V)  # ds/dp = w^H A1 v
        U = _correlation_vectors(V, s, n_velocity, scaling)
        if prev is None:
            order = np.lexsort((s.imag, np.abs(s.imag)))
        else:
            s0, slope0, U0, p0 = prev
            guess = s0 + (p - p0) * slope0
            mac = np.abs(U0.conj().T @ U) ** 2
            dist = np.abs(guess[:, None] - s[None, :]) / (
                np.abs(guess)[:, None] + np.abs(s)[None, :] + 1.0
            )
            rows, cols = linear_sum_assignment((1.0 - mac) + dist)
            order = cols[np.argsort(rows)]
        s, slope, U, ctrl = s[order], slope[order], U[:, order], ctrl[order]
        eig[i], share[i] = s, ctrl
        prev = (s, slope, U, p)
        if progress is not None:
            progress(i + 1, params.size)
    return TrackedModes(params=params, eigenvalues=eig, controller_share=share)


def mode_kinds(eigenvalues: np.ndarray, controller_share: np.ndarray) -> tuple[str, ...]:
    """Label each column: whirl direction (forward/backward, or real for a non-oscillating
    mode) and where it lives (mechanical/controller)."""
    kinds = []
    for j in range(eigenvalues.shape[1]):
        s = eigenvalues[:, j]
        w = np.median(s.imag)
        if abs(w) <= 1e-3 * max(np.median(np.abs(s)), 1e-12):  # |Im s| < 0.1 % of |s|
            direction = "real"
        else:
            direction = "forward" if w > 0 else "backward"
        where = "controller" if np.mean(controller_share[:, j]) > 0.5 else "mechanical"
        kinds.append(f"{direction} {where}")
    return tuple(kinds)
