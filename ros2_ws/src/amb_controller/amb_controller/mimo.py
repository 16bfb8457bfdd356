"""A law of several inputs and outputs, realised from plain settings (no machine file).

Settings (``amb_model.control_laws.Law.settings``)::

    {"name": str, "inputs": [bearing index, ...], "outputs": [bearing index, ...],
     "channels": [{"pid": {...} | None, "tf": {...} | None}, ...],
     "input_matrix": [[...]],   # channels x inputs
     "output_matrix": [[...]]}  # outputs x channels
    or, instead of the last three, "state_space": {"A", "B", "C", "D"} (continuous)

The law maps the inputs' sensor voltages [V] to the outputs' amplifier commands [V]. A
bearing's own PID/TF law is the case of one input, one channel and one output with unit
matrices; the closed loop realises it here like any other law, the controller bank from
its controller-and-amplifier transfer function (``amb_controller.discrete.discrete_law``,
kept bit for bit from before the laws were general).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la

from .laws import controller_tf, first_order_lag
from .transfer_function import StateSpace

__all__ = ["amplifier_bank", "law_state_space", "own_law", "place_laws"]


def _matrix(rows, n_rows: int, n_cols: int, name: str) -> np.ndarray:
    """``rows`` as an ``n_rows x n_cols`` float matrix (an empty one may be given as [])."""
    m = np.asarray(rows, dtype=float)
    if m.size == 0 and n_rows * n_cols == 0:
        return np.zeros((n_rows, n_cols))
    if m.shape != (n_rows, n_cols):
        raise ValueError(f"{name}: must be {n_rows} x {n_cols}, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name}: every entry must be finite")
    return m


def law_state_space(settings: dict) -> StateSpace:
    """The law's continuous state space, inputs' sensor voltages [V] to outputs' amplifier
    commands [V]. Channels: each realised in controllable canonical form (eq. 11-13), states
    channel after channel; ``A = diag(A_k)``, ``B = diag(B_k) P``, ``C = Q diag(C_k)``,
    ``D = Q diag(D_k) P`` with ``P`` the input and ``Q`` the output matrix."""
    n_in, n_out = len(settings["inputs"]), len(settings["outputs"])
    ss = settings.get("state_space")
    if ss is not None:
        n = len(ss["A"])
        return StateSpace(_matrix(ss["A"], n, n, "state_space.A"),
                          _matrix(ss["B"], n, n_in, "state_space.B"),
                          _matrix(ss["C"], n_out, n, "state_space.C"),
                          _matrix(ss["D"], n_out, n_in, "state_space.D"))
    parts = []
    for k, c in enumerate(settings["channels"]):
        try:
            parts.append(controller_tf(c.get("pid"), c.get("tf")).to_state_space())
        except ValueError as exc:
            raise ValueError(f"channels[{k}].{exc}") from exc
    P = _matrix(settings["input_matrix"], len(parts), n_in, "input_matrix")
    Q = _matrix(settings["output_matrix"], n_out, len(parts), "output_matrix")
    A = la.block_diag(*[p.A for p in parts])
    B = la.block_diag(*[p.B for p in parts])
    C = la.block_diag(*[p.C for p in parts])
    D = la.block_diag(*[p.D for p in parts])
    return StateSpace(A, B @ P, Q @ C, Q @ D @ P)


def amplifier_bank(amplifiers: list[tuple[float, float]]) -> StateSpace:
    """The outputs' amplifiers ``gain / (tau s + 1)`` (eq. 9; gain [A/V], tau [s]) side by
    side: amplifier commands [V] in, coil currents [A] out."""
    parts = []
    for j, (gain, tau) in enumerate(amplifiers):
        try:
            parts.append(first_order_lag(gain, tau).to_state_space())
        except ValueError as exc:
            raise ValueError(f"amplifier[{j}].{exc}") from exc
    return StateSpace(la.block_diag(*[p.A for p in parts]), la.block_diag(*[p.B for p in parts]),
                      la.block_diag(*[p.C for p in parts]), la.block_diag(*[p.D for p in parts]))


def place_laws(laws, wiring, n_signals: int):
    """Several laws as one system over ``n_signals`` inputs and outputs (the bearings'
    sensor voltages in, their amplifier commands out): law k (anything with ``A``, ``B``,
    ``C``, ``D`` and ``n_states``, continuous or discrete) reads the inputs ``wiring[k][0]``
    and drives the outputs ``wiring[k][1]``; states law after law. Returns ``A, B, C, D``
    and each law's ``(state rows, outputs)``. The closed loop and the controller bank both
    place their laws with it."""
    n = sum(law.n_states for law in laws)
    A, B = np.zeros((n, n)), np.zeros((n, n_signals))
    C, D = np.zeros((n_signals, n)), np.zeros((n_signals, n_signals))
    groups, r = [], 0
    for law, (ins, outs) in zip(laws, wiring, strict=True):
        k, ins, outs = law.n_states, list(ins), list(outs)
        rows = slice(r, r + k)
        A[rows, rows] = law.A
        B[rows, ins] = law.B
        C[np.ix_(outs, range(r, r + k))] = law.C
        D[np.ix_(outs, ins)] = law.D
        groups.append((rows, outs))
        r += k
    return A, B, C, D, groups


def own_law(name: str, bearing: int, pid: dict | None, tf: dict | None) -> dict:
    """The settings of a bearing's own ``pid``/``tf`` law: one channel from bearing index
    ``bearing`` to itself, unit matrices (``amb_model.control_laws`` builds the same from a
    machine file)."""
    if pid is None and tf is None:
        raise ValueError(f"{name}: give pid, tf or both")
    return {"name": name, "inputs": [bearing], "outputs": [bearing],
            "channels": [{"pid": pid, "tf": tf}], "input_matrix": [[1.0]],
            "output_matrix": [[1.0]]}
