"""Frequency responses from one eigendecomposition per sweep, guarded by direct solves.

A sweep solves ``(x B - A) z = f`` at many points ``x`` and reads ``y = C z``:

- unbalance response: ``x = Omega``, ``A = A0``, ``B = j I - A1`` (from
  ``(j Omega I - A0 - Omega A1) zeta = Omega^2 b``);
- sensitivity, compliance, Bode/Nyquist at a fixed speed: ``x = omega``, ``B = j I``.

One decomposition of the pencil makes every point ``O(n * outputs)``:
``(x B - A) V = Q (x D_beta - D_alpha)`` with the homogeneous eigenvalues ``(alpha, beta)``
(``|alpha|^2 + |beta|^2 = 1``) and ``Q = B V conj(D_beta) + A V conj(D_alpha)``, so

    y(x) = (C V) diag(1 / (x beta_k - alpha_k)) Q^-1 f.

Why the generalized (QZ) form and not ``B^-1 A``: ``B = j I - A1`` is singular when a
gyroscopic asymptote has whirl ratio exactly 1 (a mode whose frequency tends to the spin
speed, ``Jp = Jt`` of a disk-like mode) and ill-conditioned near it; QZ is backward stable
on the pencil whatever ``B`` is, an infinite eigenvalue is ``beta = 0`` and drops out of
the sum on its own, whereas forming ``B^-1 A`` loses ``log10 cond(B)`` digits before the
eigensolver starts. For ``B = c I`` the pencil is a standard eigenproblem and that is used.

The guard (:func:`evaluate`): the eigenvector basis condition number must be moderate,
every value finite, and the modal result must match direct solves at a few points (first,
middle and last of the sweep and the point where the modal sum cancels most, i.e. where
its round-off is largest) to :data:`RTOL` of each output's amplitude over the sweep.
``method="auto"`` falls back to the direct path with one :class:`ModalFallbackWarning`
when the guard fails; ``"modal"`` raises :class:`ModalAccuracyError` instead;
``"direct"`` is the reference path, one LU solve per point.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

METHODS = ("auto", "modal", "direct")

#: Relative agreement required between modal and direct values at the check points, on
#: each output's scale (its largest amplitude over the sweep).
RTOL = 1e-10
#: Eigenvector basis condition number above which the modal path is not used at all:
#: round-off grows like eps * cond, so 1e6 leaves four digits of margin under RTOL.
MAX_CONDITION = 1e6


class ModalFallbackWarning(UserWarning):
    """The modal path failed its accuracy check: the sweep used direct solves instead."""


class ModalAccuracyError(ValueError):
    """``method="modal"`` was asked for but the modal path failed its accuracy check."""


def check_method(method: str) -> str:
    if method not in METHODS:
        raise ValueError(f"method: expected one of {list(METHODS)}, got {method!r}")
    return method


@dataclass(frozen=True)
class ModalExpansion:
    """``y(x) = left @ (right / (x beta - alpha))``: the pole-residue form of one sweep.

    ``alpha``, ``beta``: homogeneous eigenvalues of the pencil (m,); ``left``: C V
    (outputs, m); ``right``: Q^-1 f (m,); ``condition``: 2-norm condition number of the
    eigenvector basis (the worse of V and Q; LAPACK's 1-norm estimate).
    """

    alpha: np.ndarray
    beta: np.ndarray
    left: np.ndarray
    right: np.ndarray
    condition: float

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Outputs at every point of ``x`` (k,): shape (k, outputs)."""
        x = np.asarray(x, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            weights = self.right[None, :] / (x[:, None] * self.beta[None, :] - self.alpha)
        return weights @ self.left.T

    def cancellation(self, x: np.ndarray, scale: np.ndarray) -> np.ndarray:
        """Per point: largest ratio over the outputs of the sum of the terms' magnitudes to
        the output's ``scale``; round-off of the sum grows with it."""
        x = np.asarray(x, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            mags = np.abs(self.right[None, :] / (x[:, None] * self.beta[None, :] - self.alpha))
            return (mags @ np.abs(self.left).T / scale[None, :]).max(axis=1)


def _factor(M: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray] | None, float]:
    """LU factors of M and its 1-norm condition number estimate (LAPACK gecon, O(n^2)
    after the factorisation); ``(None, inf)`` when M is singular or not finite."""
    if not np.all(np.isfinite(M)):
        return None, np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", la.LinAlgWarning)
        lu, piv = la.lu_factor(M, check_finite=False)
    gecon, = la.get_lapack_funcs(("gecon",), (lu,))
    rcond, info = gecon(lu, np.linalg.norm(M, 1), norm="1")
    if info != 0 or not rcond > 0:
        return None, np.inf
    return (lu, piv), float(1.0 / rcond)


def _solve(factors, f: np.ndarray) -> np.ndarray:
    if factors is None:
        return np.full(f.shape, np.nan, dtype=complex)
    return la.lu_solve(factors, f, check_finite=False)


def pencil_expansion(A: np.ndarray, B: np.ndarray, f: np.ndarray,
                     C: np.ndarray) -> ModalExpansion:
    """Expansion of ``y(x) = C (x B - A)^-1 f`` by the QZ algorithm on the pencil (A, B)."""
    ab, V = la.eig(A, B, homogeneous_eigvals=True, check_finite=False)
    alpha, beta = ab
    r = np.hypot(np.abs(alpha), np.abs(beta))
    r[r == 0] = 1.0  # a singular pencil: (0, 0); the guard rejects it (Q is singular)
    alpha, beta = alpha / r, beta / r
    Q = (B @ V) * beta.conj() + (A @ V) * alpha.conj()
    _, cond_v = _factor(V)
    factors, cond_q = _factor(Q)
    return ModalExpansion(alpha, beta, C @ V, _solve(factors, f), max(cond_v, cond_q))


def standard_expansion(A: np.ndarray, f: np.ndarray, C: np.ndarray,
                       c: complex = 1j) -> ModalExpansion:
    """Expansion of ``y(x) = C (x c I - A)^-1 f`` from one eigendecomposition of A."""
    lam, V = la.eig(A, check_finite=False)
    factors, cond = _factor(V)
    return ModalExpansion(lam, np.full(lam.shape, c, dtype=complex), C @ V, _solve(factors, f),
                          cond)


def real_form_expansion(A: np.ndarray, f: np.ndarray, C: np.ndarray,
                        c: complex = 1j) -> ModalExpansion:
    """Expansion of ``y(x) = C (x c I - M)^-1 f`` for the real form
    ``M = [[Re A, -Im A], [Im A, Re A]]`` of a complex ``A`` (n, n); ``f`` (2n,), ``C``
    (outputs, 2n). M is similar to ``diag(A, conj A)``: with ``A V = V Lambda`` the
    eigenvectors of M are ``[V; -j V]`` and ``[conj V; j conj V]``, so one complex
    decomposition of A serves, and a real A (every eigenvalue of M then double) needs
    no special care."""
    n = A.shape[0]
    lam, V = la.eig(A, check_finite=False)
    factors, cond = _factor(V)
    f1, f2 = f[:n], f[n:]
    C1, C2 = C[:, :n], C[:, n:]
    g1 = _solve(factors, (f1 + 1j * f2) / 2)
    g2 = _solve(factors, (f1 - 1j * f2).conj() / 2).conj()
    left = np.hstack([C1 @ V - 1j * (C2 @ V), C1 @ V.conj() + 1j * (C2 @ V.conj())])
    alpha = np.concatenate([lam, lam.conj()])
    return ModalExpansion(alpha, np.full(2 * n, c, dtype=complex), left,
                          np.concatenate([g1, g2]), cond)


@dataclass(frozen=True)
class Check:
    """Outcome of the accuracy guard of one sweep."""

    ok: bool
    error: float  # largest relative deviation at the check points (inf: not comparable)
    at: float  # the point x where it occurred
    condition: float
    reason: str


def check_points(expansion: ModalExpansion, x: np.ndarray, values: np.ndarray,
                 weight: np.ndarray) -> np.ndarray:
    """Indices of the check points: first, middle and last point with a non-zero forcing
    ``weight``, and the point of largest cancellation in the modal sum."""
    live = np.flatnonzero(weight != 0)
    if live.size == 0:
        return live
    scale = np.maximum(np.abs(values[live]).max(axis=0), 1e-300)
    canc = expansion.cancellation(x[live], scale)
    canc = np.where(np.isfinite(canc), canc, np.inf)
    picks = {live[0], live[live.size // 2], live[-1], live[int(np.argmax(canc))]}
    return np.array(sorted(picks))


def guard(expansion: ModalExpansion, x: np.ndarray, values: np.ndarray, weight: np.ndarray,
          direct: Callable[[float], np.ndarray], extra: tuple[float, ...] = (),
          extra_values: tuple[np.ndarray, ...] = ()) -> Check:
    """Check modal ``values`` (k, outputs) at points ``x`` (forcing ``weight`` (k,)) against
    ``direct(x_i)`` (outputs,) at the check points, plus ``extra`` points whose modal
    values are ``extra_values``."""
    cond = expansion.condition
    if not cond <= MAX_CONDITION:
        return Check(False, np.inf, np.nan, cond,
                     f"eigenvector condition number {cond:.2g} > {MAX_CONDITION:.0e}")
    if not (np.all(np.isfinite(values)) and all(np.all(np.isfinite(v)) for v in extra_values)):
        return Check(False, np.inf, np.nan, cond, "non-finite modal values")
    idx = check_points(expansion, x, values, weight)
    pts = [float(x[i]) for i in idx] + [float(p) for p in extra]
    modal = [values[i] for i in idx] + list(extra_values)
    ref = [np.asarray(direct(p)) for p in pts]
    if not pts:
        return Check(True, 0.0, np.nan, cond, "no forcing")
    scale = np.max(np.abs(np.vstack([values, *ref])), axis=0)
    scale = np.where(scale > 0, scale, 1e-300)
    errs = [float(np.max(np.abs(m - r) / scale)) if np.all(np.isfinite(r)) else np.inf
            for m, r in zip(modal, ref, strict=True)]
    k = int(np.argmax(errs))
    ok = errs[k] <= RTOL
    return Check(ok, errs[k], pts[k], cond,
                 "agrees with direct solves" if ok else
                 f"relative error {errs[k]:.2g} > {RTOL:.0e} against a direct solve")


def fallback(what: str, check: Check, n_points: int, unit: str = "", to_unit: float = 1.0,
             method: str = "auto") -> None:
    """Warn once for the sweep (``auto``) or raise (``modal``): the guard failed."""
    where = f" at {check.at * to_unit:.6g}{unit}" if np.isfinite(check.at) else ""
    cond = "" if "condition" in check.reason else f"; eigenvector condition {check.condition:.2g}"
    msg = f"{what}: the modal path failed its accuracy check ({check.reason}{where}{cond})"
    if method == "modal":
        raise ModalAccuracyError(msg + "; use method='direct' or 'auto'")
    warnings.warn(f"{msg}; used direct solves at all {n_points} points instead",
                  ModalFallbackWarning, stacklevel=3)
