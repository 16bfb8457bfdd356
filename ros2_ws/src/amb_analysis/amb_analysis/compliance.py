"""Closed-loop compliance and dynamic stiffness at each magnetic bearing.

The ISO 14839-3 practice for judging a levitated rotor's robustness besides the
sensitivity function: excite the rotor at the bearing with a force and measure the
displacement at that bearing's sensor, every loop closed. Here the force is a unit
harmonic force ``F e^{j w t}`` on the x (or y) axis at the bearing's actuator node and the
output the sensor displacement on the same axis:

``G(j w) = x_sensor / F_x`` [m/N] (compliance) and ``K_dyn = 1 / G`` [N/m] (dynamic
stiffness). At rest with integral action ``|G| -> 0`` at DC; without it the DC compliance is
that of the rotor on the bearings' net static stiffness ``ki ka kc ksens - ks``.

Like the sensitivity, the complex closed loop is written in real form so one axis is
excited at a time (the axes couple through gyroscopics at speed).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.linalg as la

from amb_model.machine import Machine

from . import arguments, export
from .closed_loop import closed_loop
from .conditioning import sweep_warnings
from .loop_transfer import _axis_vectors, _real_form

RPM_PER_RAD_S = 30.0 / np.pi


@dataclass(frozen=True)
class Compliance:
    """Compliance ``G`` [m/N] at each bearing (columns) on ``frequencies_hz``."""

    bearings: tuple[str, ...]
    axis: str
    speed: float  # rad/s
    frequencies_hz: np.ndarray
    G: np.ndarray  # complex (n_freq, n_bearings) [m/N]
    machine_name: str = "machine"

    @property
    def dynamic_stiffness(self) -> np.ndarray:
        """1/G [N/m], complex."""
        return 1.0 / self.G

    def peaks(self) -> list[dict[str, Any]]:
        """Per bearing: the largest |G| on the grid [m/N], its frequency, and the smallest
        |K_dyn| = 1 / max |G| [N/m]."""
        out = []
        for j, b in enumerate(self.bearings):
            mag = np.abs(self.G[:, j])
            i = int(np.argmax(mag))
            out.append({"bearing": b, "peak_compliance_m_per_n": float(mag[i]),
                        "peak_frequency_hz": float(self.frequencies_hz[i]),
                        "min_dynamic_stiffness_n_per_m": float(1.0 / mag[i])})
        return out

    def summary(self) -> dict[str, Any]:
        return {"machine": self.machine_name, "axis": self.axis,
                "speed_rpm": self.speed * RPM_PER_RAD_S, "peaks": self.peaks()}

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {**self.summary(), "bearings": list(self.bearings),
                                        "frequencies_hz": self.frequencies_hz, "G": self.G})

    def to_csv(self, path: str | Path) -> Path:
        header, cols = ["frequency_hz"], [self.frequencies_hz]
        for j, b in enumerate(self.bearings):
            g = self.G[:, j]
            header += [f"{b}_G_re_m_per_n", f"{b}_G_im_m_per_n", f"{b}_G_abs_m_per_n",
                       f"{b}_Kdyn_abs_n_per_m"]
            cols += [g.real, g.imag, np.abs(g), 1.0 / np.abs(g)]
        return export.write_csv(path, header, cols)

    def log_to(self, recording=None) -> None:
        from .views_design import log_compliance

        log_compliance(self, recording)

    def plot(self, path: str | Path) -> Path:
        from .figures_design import plot_compliance

        return plot_compliance(self, path)


def compliance(machine: Machine, frequencies_hz, speed: float = 0.0,
               axis: Literal["x", "y"] = "x", bearings=None) -> Compliance:
    """Closed-loop compliance at each bearing (``bearings``: names, default all) at spin
    ``speed`` [rad/s]: unit force at the actuator node, displacement at the sensor."""
    if not machine.magnetic_bearings:
        raise ValueError("magnetic_bearings: the machine has no magnetic bearing")
    if axis not in ("x", "y"):
        raise ValueError(f"axis: expected 'x' or 'y', got {axis!r}")
    names = [b.name for b in machine.magnetic_bearings]
    chosen = names if bearings is None else [str(b) for b in bearings]
    for b in chosen:
        if b not in names:
            raise ValueError(f"bearings: no bearing named {b!r}, expected one of {names}")
    f = np.sort(arguments.sweep("frequencies_hz", frequencies_hz, positive=True))
    speed = arguments.value("speed", speed)
    loop = closed_loop(machine)
    A = _real_form(loop.A(speed))
    eye = np.eye(A.shape[0])
    G = np.empty((f.size, len(chosen)), dtype=complex)
    with sweep_warnings("compliance"):
        for j, name in enumerate(chosen):
            k = names.index(name)
            bearing = machine.magnetic_bearings[k]
            B, C = _axis_vectors(loop.B_force[:, 2 * bearing.actuator_node],
                                 loop.C_sensor[k], axis)
            for i, freq in enumerate(f):
                G[i, j] = C @ la.solve(2j * np.pi * freq * eye - A, B, check_finite=False)
    return Compliance(tuple(chosen), axis, float(speed), f, G, machine.name)
