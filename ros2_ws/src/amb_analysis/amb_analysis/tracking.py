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

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment


@dataclass(frozen=True)
class TrackedModes:
    params: np.ndarray  # (n,)
    eigenvalues: np.ndarray  # (n, k) complex, column j is one mode
    controller_share: np.ndarray  # (n, k) in [0, 1]
    # (n, k) in [0, 1]: share of the orbit that whirls backward (|Z-|^2 / (|Z+|^2 + |Z-|^2)
    # of the modal displacements), when the states hold q and conj(q) (else None)
    backward_share: np.ndarray | None = None


def _correlation_vectors(V: np.ndarray, s: np.ndarray, n_velocity: int,
                         scaling: np.ndarray) -> np.ndarray:
    """Unit columns of the mechanical part of each mode shape, in physical (unbalanced)
    modal coordinates, with the modal velocities scaled by 1/|s| so that forward and
    backward whirl of one shape (velocity +-j omega x displacement) come out orthogonal.
    Loop states (arbitrary units) stay out of the correlation. ``V`` (..., n, n), ``s``
    (..., n): one point or a stack of points."""
    U = V[..., :2 * n_velocity, :] * scaling[:2 * n_velocity, None]
    U[..., :n_velocity, :] /= np.maximum(np.abs(s), 1.0)[..., None, :]
    return U / np.maximum(np.linalg.norm(U, axis=-2, keepdims=True), 1e-300)


@dataclass(frozen=True)
class _EigenData:
    """Per point of a chunk: eigenvalues, controller share, slope ds/dp, MAC vectors."""

    s: np.ndarray  # (k, n)
    ctrl: np.ndarray  # (k, n)
    slope: np.ndarray  # (k, n)
    U: np.ndarray  # (k, 2 n_velocity, n)
    back: np.ndarray | None  # (k, n) backward share, or None


#: Memory for one chunk's stacked matrices (A, V, W, A1 V) [bytes]; bounds the chunk size.
CHUNK_BYTES = 64 * 2**20


def _backward_share(V: np.ndarray, scaling: np.ndarray, halves: tuple[slice, slice]
                    ) -> np.ndarray:
    """|Z-|^2 / (|Z+|^2 + |Z-|^2) per mode: the modal displacements of the conj(q) half
    (``halves[1]``) against those of the q half (``halves[0]``), balancing undone."""
    fwd, back = (np.sum(np.abs(V[..., h, :] * scaling[h, None]) ** 2, axis=-2) for h in halves)
    return back / np.maximum(fwd + back, 1e-300)


def _eigen_chunk(A0: np.ndarray, A1: np.ndarray, params: np.ndarray, controller_states: slice,
                 n_velocity: int, scaling: np.ndarray,
                 halves: tuple[slice, slice] | None = None) -> _EigenData:
    """One batched eigendecomposition (LAPACK geev on a (k, n, n) stack) and what the
    tracking needs from it; numpy's linalg releases the GIL, so chunks run in threads."""
    M = A0[None] + params[:, None, None] * A1[None]
    s, V = np.linalg.eig(M)
    try:
        W = np.linalg.inv(V)
    except np.linalg.LinAlgError:  # a defective A (e.g. the double zero of a free rigid body)
        W = np.linalg.pinv(V)
    P = np.abs(V * np.swapaxes(W, -1, -2))  # P[p, k, j] = |v_kj w_jk|
    ctrl = P[:, controller_states].sum(axis=1) / P.sum(axis=1)
    # ds/dp = w^H A1 v over the rows and columns where A1 is non-zero (the plant's
    # gyroscopic block of a Campbell sweep: a fraction of the n^3 of the full product)
    rows, cols = np.flatnonzero(np.any(A1 != 0, axis=1)), np.flatnonzero(np.any(A1 != 0, axis=0))
    slope = np.einsum("pij,pji->pi", W[:, :, rows], A1[np.ix_(rows, cols)] @ V[:, cols, :])
    back = None if halves is None else _backward_share(V, scaling, halves)
    return _EigenData(s, ctrl, slope, _correlation_vectors(V, s, n_velocity, scaling), back)


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _chunks(n_points: int, n: int, workers: int) -> list[slice]:
    per = max(1, CHUNK_BYTES // (4 * 16 * n * n))
    size = min(per, max(1, -(-n_points // max(1, workers))))
    return [slice(i, min(i + size, n_points)) for i in range(0, n_points, size)]


def track_modes(
    A0: np.ndarray,
    A1: np.ndarray,
    params: np.ndarray,
    controller_states: slice,
    n_velocity: int,
    scaling: np.ndarray | None = None,
    progress=None,
    workers: int | None = None,
    halves: tuple[slice, slice] | None = None,
) -> TrackedModes:
    """Eigenvalues of A0 + p A1 for each p in ``params``, columns tracked across p.

    ``n_velocity``: the number of modal velocities, the leading states (followed by as many
    modal displacements): the MAC uses these ``2 n_velocity`` states. ``scaling``: the
    diagonal state scaling of A0/A1 (``ClosedLoop.scaling``), undone for the MAC.
    ``progress``: optional callable(i, n) called as points are done. ``workers``: threads
    for the batched eigendecompositions (default: every core this process may use; 1 =
    in this thread). With several threads, keep BLAS single-threaded
    (``OPENBLAS_NUM_THREADS=1``): the chunks are the parallelism. ``halves``: the modal
    displacement states of q and of conj(q), for a model of both (anisotropic supports):
    then ``backward_share`` is filled in.
    """
    params = np.asarray(params, dtype=float)
    n = A0.shape[0]
    scaling = np.ones(n) if scaling is None else np.asarray(scaling, dtype=float)
    A0, A1 = np.asarray(A0, dtype=complex), np.asarray(A1, dtype=complex)
    workers = default_workers() if workers is None else max(1, int(workers))
    chunks = _chunks(params.size, n, workers)

    def run(sl: slice) -> _EigenData:
        return _eigen_chunk(A0, A1, params[sl], controller_states, n_velocity, scaling,
                            halves)

    done = 0
    data: list[_EigenData] = []
    if workers == 1 or len(chunks) == 1:
        for sl in chunks:
            data.append(run(sl))
            done += sl.stop - sl.start
            if progress is not None:
                progress(done, params.size)
    else:
        with ThreadPoolExecutor(max_workers=min(workers, len(chunks))) as pool:
            for sl, d in zip(chunks, pool.map(run, chunks), strict=True):
                data.append(d)
                done += sl.stop - sl.start
                if progress is not None:
                    progress(done, params.size)
    s_all = np.concatenate([d.s for d in data])
    ctrl_all = np.concatenate([d.ctrl for d in data])
    slope_all = np.concatenate([d.slope for d in data])
    U_all = np.concatenate([d.U for d in data])
    back_all = None if halves is None else np.concatenate([d.back for d in data])

    eig = np.empty((params.size, n), dtype=complex)
    share = np.empty((params.size, n))
    back = None if halves is None else np.empty((params.size, n))
    prev = None
    for i, p in enumerate(params):
        s, slope, U = s_all[i], slope_all[i], U_all[i]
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
        s, slope, U = s[order], slope[order], U[:, order]
        eig[i], share[i] = s, ctrl_all[i][order]
        if back is not None:
            back[i] = back_all[i][order]
        prev = (s, slope, U, p)
    return TrackedModes(params=params, eigenvalues=eig, controller_share=share,
                        backward_share=back)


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


def mode_order(s: np.ndarray) -> np.ndarray:
    """Column order that numbers modes: by |Im s| (compared to 1e-9 of the largest |s|, so
    the two members of a conjugate pair are told apart by sign, not by round-off), then
    Im s (backward before forward), then decay -Re s (least damped first).

    Applied to the eigenvalues of the nominal loop (gain 1) at a reference speed, it gives
    the mode numbers every analysis uses: the Campbell diagram and eigen loci number at
    their first speed, the root locus at unity gain and its speed, so with the same speed
    the same mode has the same number everywhere.
    """
    s = np.asarray(s)
    scale = max(float(np.abs(s).max()) if s.size else 0.0, 1e-300)
    width = np.round(np.abs(s.imag) / scale, 9)
    return np.lexsort((-s.real, np.round(s.imag / scale, 9), width))


def kind_at(kind: str, s: complex) -> str:
    """``kind`` of a tracked mode at one point: "real ..." when that eigenvalue does not
    oscillate (|Im s| below 0.1 % of |s|), whatever the whirl of its line elsewhere."""
    if abs(s.imag) <= 1e-3 * max(abs(s), 1e-12):
        return "real " + kind.split(" ", 1)[-1]
    return kind
