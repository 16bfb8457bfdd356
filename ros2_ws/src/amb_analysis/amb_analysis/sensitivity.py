"""Sensitivity function of a bearing axis, its peak and the ISO 14839-3 zone.

S = 1/(1 + L) of one bearing's loop broken at the amplifier input (the controller
output), every other loop closed. Equivalently S is the closed-loop transfer from
an additive disturbance at the amplifier input to the amplifier input itself, which
is how it is computed here. The x and y axes of a spinning rotor are coupled by
gyroscopics, so the complex closed loop is written in real form (states ``[Re, Im]``)
and the disturbance enters one real axis only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.linalg as la
from scipy.optimize import minimize_scalar

from amb_model.machine import Machine

from . import arguments, export
from .closed_loop import closed_loop
from .conditioning import sweep_warnings
from .iso14839 import sensitivity_zone as iso_zone
from .stability import loop_stability
from .units import RPM_PER_RAD_S

__all__ = ["Sensitivity", "iso_zone", "sensitivity"]


@dataclass(frozen=True)
class Sensitivity:
    """|S(j 2 pi f)| of one bearing axis. ``zone`` is the ISO 14839-3 letter of the peak
    for a stable loop and ``"unstable"`` otherwise: the sensitivity of an unstable loop is
    no stability margin (its peak is finite and means nothing)."""

    bearing: str
    axis: str
    speed: float  # rad/s
    frequencies_hz: np.ndarray
    S: np.ndarray  # complex
    peak: float  # max |S| (refined between grid points)
    peak_frequency_hz: float
    zone: str
    machine_name: str = "machine"
    least_damped: complex | None = field(default=None)  # s [1/s] of the least-damped mode
    loop_stable: bool | None = None

    @property
    def stable(self) -> bool:
        """The closed loop at this speed is stable (no eigenvalue grows,
        :func:`amb_analysis.stability.growing`)."""
        if self.loop_stable is None:
            raise ValueError("this result was built without its loop's stability")
        return bool(self.loop_stable)

    @property
    def least_decay(self) -> float:
        """The least decay rate -Re s of the loop at this speed [1/s]."""
        return float(-self.least_damped.real)

    @property
    def magnitude_db(self) -> np.ndarray:
        return 20 * np.log10(np.abs(self.S))

    def summary(self) -> dict[str, Any]:
        return {"machine": self.machine_name, "stable": self.stable,
                "least_decay": self.least_decay, "zone": self.zone,
                "bearing": self.bearing, "axis": self.axis,
                "speed_rpm": self.speed * RPM_PER_RAD_S, "peak": self.peak,
                "peak_db": float(20 * np.log10(self.peak)),
                "peak_frequency_hz": self.peak_frequency_hz}

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {**self.summary(), "frequencies_hz": self.frequencies_hz,
                                        "S": self.S})

    def to_csv(self, path: str | Path) -> Path:
        return export.write_csv(path, ["frequency_hz", "S_re", "S_im", "S_abs", "S_db"],
                                [self.frequencies_hz, self.S.real, self.S.imag,
                                 np.abs(self.S), self.magnitude_db])

    def log_to(self, recording=None) -> None:
        from .rerun_views import log_sensitivity

        log_sensitivity(self, recording)

    def plot(self, path: str | Path) -> Path:
        from .figures import plot_sensitivity

        return plot_sensitivity(self, path)


def _real_form(A: np.ndarray) -> np.ndarray:
    return np.block([[A.real, -A.imag], [A.imag, A.real]])


def sensitivity(
    machine: Machine,
    bearing: str,
    frequencies_hz,
    speed: float = 0.0,
    axis: Literal["x", "y"] = "x",
) -> Sensitivity:
    """S(j 2 pi f) of ``bearing``'s ``axis`` at spin ``speed`` [rad/s], other loops closed."""
    names = [b.name for b in machine.magnetic_bearings]
    if bearing not in names:
        raise ValueError(f"bearing: no bearing named {bearing!r}, expected one of {names}")
    if axis not in ("x", "y"):
        raise ValueError(f"axis: expected 'x' or 'y', got {axis!r}")
    f = np.sort(arguments.sweep("frequencies_hz", frequencies_hz, positive=True))
    speed = arguments.value("speed", speed)
    loop = closed_loop(machine)
    j = names.index(bearing)
    A = _real_form(loop.A(speed))
    b, c = loop.B_disturbance[:, j], loop.C_amp_input[j]
    if axis == "x":  # d real on x; read Re(v_c)
        B = np.concatenate([b.real, b.imag])
        C = np.concatenate([c.real, -c.imag])
    else:  # d = j d_y; read Im(v_c)
        B = np.concatenate([-b.imag, b.real])
        C = np.concatenate([c.imag, c.real])
    eye = np.eye(A.shape[0])

    def S_at(freq: float) -> complex:
        w = 2 * np.pi * freq
        return 1.0 + C @ la.solve(1j * w * eye - A, B, check_finite=False)

    with sweep_warnings("sensitivity"):
        S = np.array([S_at(x) for x in f])
        mag = np.abs(S)
        k = int(np.argmax(mag))
        peak, peak_f = float(mag[k]), float(f[k])
        # refine between the grid neighbours of the five highest local maxima: a sharp
        # resonance can peak between grid points above the grid's own maximum
        inner = np.flatnonzero((mag[1:-1] >= mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1
        for i in inner[np.argsort(mag[inner])[::-1][:5]]:
            res = minimize_scalar(lambda x: -abs(S_at(x)), bounds=(f[i - 1], f[i + 1]),
                                  method="bounded", options={"xatol": 1e-9 * f[i]})
            if -res.fun > peak:
                peak, peak_f = float(-res.fun), float(res.x)
    stability = loop_stability(loop, [speed])
    stable = bool(stability.stable[0])
    return Sensitivity(bearing, axis, float(speed), f, S, peak, peak_f,
                       iso_zone(peak, stable=stable), machine.name,
                       complex(stability.least_damped[0]), stable)
