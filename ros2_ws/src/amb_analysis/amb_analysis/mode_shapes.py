"""Mode shapes: the complex deflection of every rotor node in one eigenvector.

A mode ``s`` of the closed loop ``A_CL(Omega)`` (or of the mechanical model alone) with
right eigenvector ``v`` moves rotor node ``n`` as ``u_n(t) = Re(U_n e^{s t})`` in complex
coordinates (``u = x + j y``), ``U = C_nodes v``. Shapes are normalised to a largest
``|U_n|`` of 1 with that entry real and positive, so the ``x`` deflection at ``t = 0``
(``Re U``) is the drawn line; ``Im U`` is the deflection a quarter period later for a
forward mode. The shape at a critical speed is that of the tracked Campbell mode crossing
the 1x line, computed at the critical speed itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as la

from amb_model.machine import Machine
from amb_model.plant import modal_plant

from . import arguments, export
from .campbell import Campbell, campbell
from .closed_loop import closed_loop as build_closed_loop

RPM_PER_RAD_S = 30.0 / np.pi


@dataclass(frozen=True)
class RotorLayout:
    """Where things sit along the rotor [m]: nodes, disks, bearing actuators and sensors."""

    positions: np.ndarray  # m, every rotor node
    disk_nodes: tuple[int, ...]
    bearings: tuple[tuple[str, int, int], ...]  # (name, actuator node, sensor node)

    @classmethod
    def of(cls, machine: Machine) -> RotorLayout:
        return cls(machine.node_positions, tuple(d.node for d in machine.rotor.masses),
                   tuple((b.name, b.actuator_node, b.sensor_node)
                         for b in machine.magnetic_bearings))


@dataclass(frozen=True)
class ModeShapes:
    """``shapes[i]``: complex translation of every rotor node in mode ``i`` (unit max)."""

    speeds: np.ndarray  # rad/s, spin speed of each shape
    eigenvalues: np.ndarray  # complex s [1/s] of each shape
    labels: tuple[str, ...]  # e.g. "critical speed 5237 rpm (mode 4)"
    shapes: np.ndarray  # complex (k, n_nodes), max |U| = 1, that entry real > 0
    layout: RotorLayout
    machine_name: str = "machine"

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Im s / 2 pi [Hz] of each shape."""
        return self.eigenvalues.imag / (2 * np.pi)

    def summary(self) -> dict[str, Any]:
        return {"machine": self.machine_name, "n_shapes": int(self.shapes.shape[0]),
                "shapes": [{"label": lab, "speed_rpm": float(w * RPM_PER_RAD_S),
                            "whirl_hz": float(s.imag / (2 * np.pi)), "decay": float(-s.real)}
                           for lab, w, s in zip(self.labels, self.speeds, self.eigenvalues,
                                                strict=True)]}

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {**self.summary(), "positions": self.layout.positions,
                                        "eigenvalues": self.eigenvalues, "shapes": self.shapes})

    def to_csv(self, path: str | Path) -> Path:
        header, cols = export.complex_columns("shape", self.shapes.T)
        return export.write_csv(path, ["node", "z_m", *header],
                                [np.arange(self.layout.positions.size), self.layout.positions,
                                 *cols])

    def log_to(self, recording=None) -> None:
        from .views_design import log_mode_shapes

        log_mode_shapes(self, recording)

    def plot(self, path: str | Path) -> Path:
        from .figures_design import plot_mode_shapes

        return plot_mode_shapes(self, path)


def normalise(U: np.ndarray) -> np.ndarray:
    """Scale each row to max |U| = 1 with that entry real and positive (of entries equal
    to the max within 1e-9, the first: an antisymmetric shape keeps a definite sign)."""
    U = np.atleast_2d(np.asarray(U, dtype=complex))
    mag = np.abs(U)
    k = np.argmax(mag >= (1 - 1e-9) * mag.max(axis=1, keepdims=True), axis=1)
    peak = U[np.arange(U.shape[0]), k]
    return U / np.where(np.abs(peak) > 0, peak, 1.0)[:, None]


def _eig(machine: Machine, speed: float, closed_loop: bool):
    """Eigenvalues, node shapes (rows) and controller share of every mode at ``speed``."""
    if closed_loop:
        loop = build_closed_loop(machine)
        s, V = la.eig(loop.A(speed))
        W = la.inv(V)
        P = np.abs(V * W.T)
        share = P[loop.controller_states].sum(axis=0) / P.sum(axis=0)
        U = (loop.C_nodes @ V).T
    else:
        plant = modal_plant(machine, bearings=False)
        s, V = la.eig(plant.A(speed))
        share = np.zeros(s.size)
        U = (plant.C_nodes @ V).T
    return s, U, share


def mode_shapes(machine: Machine, speed: float = 0.0, closed_loop: bool = True,
                max_whirl_hz: float | None = None, n_shapes: int | None = 6) -> ModeShapes:
    """Shapes of the mechanical modes with Im s > 0 at ``speed`` [rad/s], lowest whirl
    first (``max_whirl_hz`` and ``n_shapes`` limit the list). ``closed_loop=False``: the
    mechanical model alone (passive supports, no magnetic bearings)."""
    speed = arguments.value("speed", speed)
    s, U, share = _eig(machine, speed, closed_loop)
    keep = (s.imag > 1e-7 * np.abs(s).max()) & (share <= 0.5)  # rigid-body round-off out
    if max_whirl_hz is not None:
        keep &= s.imag / (2 * np.pi) <= max_whirl_hz
    idx = np.flatnonzero(keep)[np.argsort(s.imag[keep], kind="stable")]
    if n_shapes is not None:
        idx = idx[:arguments.count("n_shapes", n_shapes, minimum=1)]
    labels = tuple(f"{s[i].imag / (2 * np.pi):.1f} Hz at {speed * RPM_PER_RAD_S:.0f} rpm"
                   for i in idx)
    return ModeShapes(np.full(idx.size, speed), s[idx], labels, normalise(U[idx])
                      if idx.size else np.zeros((0, machine.n_nodes), complex),
                      RotorLayout.of(machine), machine.name)


def critical_mode_shapes(machine: Machine, speeds=None, result: Campbell | None = None
                         ) -> ModeShapes:
    """The shape of each critical speed's mode at that speed (closed loop).

    Give a Campbell ``result`` or a sweep ``speeds`` [rad/s] to compute one. The mode is
    the closed-loop eigenvalue at the critical speed nearest to the tracked Campbell line
    (interpolated between its sweep points)."""
    if result is None:
        if speeds is None:
            raise ValueError("speeds: give a speed sweep [rad/s] or a Campbell result")
        result = campbell(machine, speeds)
    loop = build_closed_loop(machine)
    out_s, out_u, out_w, labels = [], [], [], []
    for w, j in zip(result.critical_speeds, result.critical_speed_modes, strict=True):
        line = result.eigenvalues[:, j]
        guess = np.interp(w, result.speeds, line.real) + 1j * np.interp(w, result.speeds,
                                                                       line.imag)
        s, V = la.eig(loop.A(float(w)))
        i = int(np.argmin(np.abs(s - guess)))
        out_s.append(s[i])
        out_u.append(loop.C_nodes @ V[:, i])
        out_w.append(float(w))
        labels.append(f"critical speed {w * RPM_PER_RAD_S:.0f} rpm (mode {j}, "
                      f"{s[i].imag / (2 * np.pi):.1f} Hz)")
    shapes = normalise(np.array(out_u)) if out_u else np.zeros((0, machine.n_nodes), complex)
    return ModeShapes(np.array(out_w), np.array(out_s, dtype=complex), tuple(labels), shapes,
                      RotorLayout.of(machine), machine.name)
