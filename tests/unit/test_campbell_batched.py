"""Batched, threaded Campbell sweeps equal the per-speed loop they replace (round-off):
the reference below is the tracking as it was before batching, one scipy eig per speed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as la
from scipy.optimize import linear_sum_assignment

import amb_analysis as aa
from amb_analysis import tracking
from amb_model.machine import Machine
from amb_model.plant import anisotropic_parts

ROOT = Path(__file__).resolve().parents[2]
# the batched tracking of the complex-coordinate model: every machine file the same in x
# and y (one that differs is tracked on [q, conj(q)]: test_anisotropic_supports)
MACHINE_FILES = [p for p in sorted((ROOT / "config" / "machines").glob("*.yaml")) + [
    ROOT / "tests" / "integration" / "twin_machine.yaml"]
    if not anisotropic_parts(Machine.from_yaml(p))]
RPM = np.pi / 30


def reference_track(A0, A1, params, controller_states, n_velocity, scaling):
    """The per-point loop (scipy eig + inv at each point, then the same pairing)."""
    n = A0.shape[0]
    eig = np.empty((params.size, n), dtype=complex)
    share = np.empty((params.size, n))
    prev = None
    for i, p in enumerate(params):
        s, V = la.eig(A0 + p * A1)
        W = la.inv(V)
        P = np.abs(V * W.T)
        ctrl = P[controller_states].sum(axis=0) / P.sum(axis=0)
        slope = np.einsum("ij,ji->i", W, A1 @ V)
        U = V[:2 * n_velocity] * scaling[:2 * n_velocity, None]
        U[:n_velocity] /= np.maximum(np.abs(s), 1.0)
        U = U / np.maximum(np.linalg.norm(U, axis=0), 1e-300)
        if prev is None:
            order = np.lexsort((s.imag, np.abs(s.imag)))
        else:
            s0, slope0, U0, p0 = prev
            guess = s0 + (p - p0) * slope0
            mac = np.abs(U0.conj().T @ U) ** 2
            dist = np.abs(guess[:, None] - s[None, :]) / (
                np.abs(guess)[:, None] + np.abs(s)[None, :] + 1.0)
            rows, cols = linear_sum_assignment((1.0 - mac) + dist)
            order = cols[np.argsort(rows)]
        s, slope, U, ctrl = s[order], slope[order], U[:, order], ctrl[order]
        eig[i], share[i] = s, ctrl
        prev = (s, slope, U, p)
    return eig, share


@pytest.mark.parametrize("path", MACHINE_FILES, ids=lambda p: p.stem)
@pytest.mark.parametrize("workers", [1, 2, 3])
def test_batched_campbell_equals_the_per_speed_loop(path, workers, monkeypatch):
    m = Machine.from_yaml(path)
    loop = aa.closed_loop(m)
    speeds = np.linspace(0.0, 25000 * RPM, 61)
    # small chunks so that several threads really share the sweep
    monkeypatch.setattr(tracking, "CHUNK_BYTES", 7 * 4 * 16 * loop.n_states ** 2)
    assert len(tracking._chunks(speeds.size, loop.n_states, workers)) > workers
    got = aa.campbell(m, speeds, workers=workers)
    eig, share = reference_track(loop.A0, loop.A1, speeds, loop.controller_states,
                                 loop.plant.n_modes, loop.scaling)
    order = tracking.mode_order(eig[0])  # the Campbell numbers its modes at the first speed
    eig, share = eig[:, order], share[:, order]
    scale = np.maximum(np.abs(eig), 1.0)
    assert np.max(np.abs(got.eigenvalues - eig) / scale) < 1e-9
    np.testing.assert_allclose(got.controller_share, share, atol=1e-9)
    assert got.kind == tracking.mode_kinds(eig, share)


def test_progress_reaches_the_end_once_per_chunk(monkeypatch):
    m = Machine.from_yaml(MACHINE_FILES[0])
    calls = []
    monkeypatch.setattr(tracking, "CHUNK_BYTES", 10 * 4 * 16 * aa.closed_loop(m).n_states ** 2)
    aa.campbell(m, np.linspace(0, 1000, 35), progress=lambda i, n: calls.append((i, n)),
                workers=2)
    assert calls[-1] == (35, 35)
    assert [i for i, _ in calls] == sorted(i for i, _ in calls)
    assert len(calls) == 4  # chunks of 10, 10, 10, 5


def test_workers_is_checked():
    m = Machine.from_yaml(MACHINE_FILES[0])
    with pytest.raises(ValueError, match="workers"):
        aa.campbell(m, [0.0, 1.0], workers=0)
