"""Sensitivity function of a bearing axis, its peak and the ISO 14839-3 zone.

S = 1/(1 + L) of one bearing's loop broken at the amplifier input (the controller
output), every other loop closed. Equivalently S is the closed-loop transfer from
an additive disturbance at the amplifier input to the amplifier input itself, which
is how it is computed here. The x and y axes of a spinning rotor are coupled by
gyroscopics, so the complex closed loop is written in real form (states ``[Re, Im]``)
and the disturbance enters one real axis only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.linalg as la
from scipy.optimize import minimize_scalar

from amb_model.machine import Machine, MachineError

from . import arguments, export, modal_response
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


def with_peak(f: np.ndarray, db: np.ndarray, peak_f: float,
              peak_db: float) -> tuple[np.ndarray, np.ndarray]:
    """The curve ``db(f)`` with the refined peak ``(peak_f, peak_db)`` in its place among
    the grid points (unchanged if the peak is a grid point)."""
    if np.any(f == peak_f):
        return f, db
    k = int(np.searchsorted(f, peak_f))
    return np.insert(f, k, peak_f), np.insert(db, k, peak_db)


def _real_form(A: np.ndarray, A_conj: np.ndarray | None = None) -> np.ndarray:
    """The real system of ``zeta' = A zeta + A_conj conj(zeta)`` in ``[Re zeta, Im zeta]``."""
    R = np.block([[A.real, -A.imag], [A.imag, A.real]])
    if A_conj is not None:
        R = R + np.block([[A_conj.real, A_conj.imag], [A_conj.imag, -A_conj.real]])
    return R


def sensitivity_axes(machine: Machine) -> tuple[str, ...]:
    """The axes whose sensitivity differs: ``("x",)`` for a machine the same in every
    direction (y is x turned by 90 degrees), ``("x", "y")`` with supports, actuators or
    laws that differ in x and y (``amb_model.plant.anisotropic_parts``)."""
    from amb_model.plant import anisotropic_parts

    return ("x", "y") if anisotropic_parts(machine) else ("x",)


def sensitivity(
    machine: Machine,
    bearing: str,
    frequencies_hz,
    speed: float = 0.0,
    axis: Literal["x", "y"] = "x",
    method: str = "auto",
) -> Sensitivity:
    """S(j 2 pi f) of ``bearing``'s ``axis`` at spin ``speed`` [rad/s], other loops closed.

    ``method``: ``"auto"`` (default) one eigendecomposition of A_CL(speed) for every
    frequency, checked against direct solves (and at the peak), falling back to
    ``"direct"`` (one solve per frequency, the reference) with one
    :class:`~.modal_response.ModalFallbackWarning` when the check fails; ``"modal"``
    raises instead of falling back (:mod:`.modal_response`).
    """
    names = [b.name for b in machine.magnetic_bearings]
    if bearing not in names:
        raise ValueError(f"bearing: no bearing named {bearing!r}, expected one of {names}")
    if axis not in ("x", "y"):
        raise ValueError(f"axis: expected 'x' or 'y', got {axis!r}")
    method = modal_response.check_method(method)
    f = np.sort(arguments.sweep("frequencies_hz", frequencies_hz, positive=True))
    speed = arguments.value("speed", speed)
    loop = closed_loop(machine, anisotropic=True)
    if loop.A_conj is not None and method == "modal":
        raise ValueError("method: 'modal' is not available with supports, actuators or "
                         "laws that differ in x and y (the "
                         "sensitivity is solved directly at each frequency); use 'auto' or "
                         "'direct'")
    j = names.index(bearing)
    A_complex = loop.A(speed)
    A = _real_form(A_complex, loop.A_conj)
    b, c = loop.B_disturbance[:, j], loop.C_amp_input[j]
    if axis == "x":  # d real on x; read Re(v_c)
        B = np.concatenate([b.real, b.imag])
        C = np.concatenate([c.real, -c.imag])
    else:  # d = j d_y; read Im(v_c)
        B = np.concatenate([-b.imag, b.real])
        C = np.concatenate([c.imag, c.real])
    if loop.C_amp_input_conj is not None:  # laws on axes: v_c gains cc conj(zeta)
        cc = loop.C_amp_input_conj[j]
        C = C + (np.concatenate([cc.real, cc.imag]) if axis == "x"
                 else np.concatenate([cc.imag, -cc.real]))
    if loop.B_disturbance_conj is not None:  # an actuator's ki_minus: + bc conj(d)
        bc = loop.B_disturbance_conj[:, j]
        B = B + (np.concatenate([bc.real, bc.imag]) if axis == "x"
                 else np.concatenate([bc.imag, -bc.real]))
    eye = np.eye(A.shape[0])

    def S_direct(freq: float) -> complex:
        w = 2 * np.pi * freq
        try:
            return 1.0 + C @ la.solve(1j * w * eye - A, B, check_finite=False)
        except la.LinAlgError:
            raise MachineError(f"sensitivity: the loop is singular at {freq:.6g} Hz (an "
                               "undamped closed-loop mode on the axis)") from None

    stability = loop_stability(loop, [speed])
    stable = bool(stability.stable[0])

    def result(S: np.ndarray, peak: float, peak_f: float) -> Sensitivity:
        return Sensitivity(bearing, axis, float(speed), f, S, peak, peak_f,
                           iso_zone(peak, stable=stable), machine.name,
                           complex(stability.least_damped[0]), stable)

    if method != "direct" and loop.A_conj is None:
        with sweep_warnings("sensitivity"):
            expansion = modal_response.real_form_expansion(A_complex, B, C[None, :])

            def S_modal(freq: float) -> complex:
                return 1.0 + complex(expansion(np.array([2 * np.pi * freq]))[0, 0])

            S, peak, peak_f = _sweep_and_peak(f, lambda x: 1.0 + expansion(2 * np.pi * x)[:, 0],
                                              S_modal)
            # the guard compares S - 1 (the loop's own part) at the check points and peak
            check = modal_response.guard(
                expansion, 2 * np.pi * f, (S - 1.0)[:, None], np.ones(f.size),
                lambda w: np.array([S_direct(w / (2 * np.pi)) - 1.0]),
                extra=(2 * np.pi * peak_f,), extra_values=(np.array([S_modal(peak_f) - 1.0]),))
        if check.ok:
            return result(S, peak, peak_f)
        modal_response.fallback("sensitivity", check, f.size, " Hz", 1 / (2 * np.pi), method)
    with sweep_warnings("sensitivity"):
        S, peak, peak_f = _sweep_and_peak(f, lambda x: np.array([S_direct(v) for v in x]),
                                          S_direct)
    return result(S, peak, peak_f)


def _sweep_and_peak(f: np.ndarray, S_of: Callable[[np.ndarray], np.ndarray],
                    S_at: Callable[[float], complex]) -> tuple[np.ndarray, float, float]:
    """S on the grid ``f`` [Hz] and its peak magnitude and frequency, refined between the
    grid neighbours of the five highest local maxima: a sharp resonance can peak between
    grid points above the grid's own maximum."""
    S = S_of(f)
    mag = np.abs(S)
    k = int(np.argmax(mag))
    peak, peak_f = float(mag[k]), float(f[k])
    inner = np.flatnonzero((mag[1:-1] >= mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1
    for i in inner[np.argsort(mag[inner])[::-1][:5]]:
        res = minimize_scalar(lambda x: -abs(S_at(x)), bounds=(f[i - 1], f[i + 1]),
                              method="bounded", options={"xatol": 1e-9 * f[i]})
        if -res.fun > peak:
            peak, peak_f = float(-res.fun), float(res.x)
    return S, peak, peak_f
