"""Modal convergence: the same eigen-analysis with n and more retained modes, side by side."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as la
from scipy.optimize import linear_sum_assignment

from amb_model.machine import Machine
from amb_model.plant import modal_plant

from .closed_loop import closed_loop as build_closed_loop


@dataclass(frozen=True)
class ModalConvergence:
    n_modes: tuple[int, ...]  # retained modes of each run; the last is the reference
    speed: float  # rad/s
    max_frequency: float  # rad/s, modes of interest have |Im s| below this
    eigenvalues: tuple[np.ndarray, ...]  # per run, the modes of interest matched to the reference
    reference: np.ndarray  # modes of interest of the last run

    @property
    def max_relative_change(self) -> np.ndarray:
        """Per run: largest |s - s_ref| / |s_ref| over the modes of interest."""
        ref = self.reference
        return np.array([np.max(np.abs(s - ref) / np.maximum(np.abs(ref), 1e-12))
                         for s in self.eigenvalues])

    def table(self) -> list[dict[str, Any]]:
        return [{"n_modes": n, "max_relative_change": float(c)}
                for n, c in zip(self.n_modes, self.max_relative_change, strict=True)]


def modal_convergence(machine: Machine, n_modes, speed: float = 0.0,
                      max_frequency: float | None = None, closed_loop: bool = True
                      ) -> ModalConvergence:
    """Eigenvalues at ``speed`` for each retained-mode count in ``n_modes`` (ascending; the
    last run, e.g. ``None`` = all modes, is the reference); of the real system when the
    machine differs in x and y. Modes of interest: reference
    eigenvalues with |Im s| < ``max_frequency`` [rad/s] (default: the lowest run's band)."""
    runs, resolved = [], []
    for n in n_modes:
        m = machine.with_model(n_modes=n)
        # a machine that differs in x and y: the real spectrum (the model of q and conj(q))
        system = (build_closed_loop(m, anisotropic=True) if closed_loop
                  else modal_plant(m, bearings=False, anisotropic=True))
        runs.append(la.eigvals(system.real_A(speed)))
        resolved.append(system.plant.n_modes if closed_loop else system.n_modes)
    ref_all = runs[-1]
    if max_frequency is None:
        first = runs[0]
        max_frequency = 0.8 * np.max(np.abs(first.imag))
    ref = ref_all[np.abs(ref_all.imag) < max_frequency]
    matched = []
    for s in runs:
        cost = np.abs(ref[:, None] - s[None, :])
        rows, cols = linear_sum_assignment(cost)
        matched.append(s[cols[np.argsort(rows)]])
    return ModalConvergence(tuple(resolved), float(speed), float(max_frequency), tuple(matched),
                            ref)
