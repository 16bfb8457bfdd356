"""Loop transfer functions of one bearing axis: controller C, plant P, open loop L, margins.

The loop of bearing ``j`` is broken at its amplifier input (the controller output), as
for the sensitivity function, every other loop closed. With the loop broken, ``d`` is the
signal fed into the amplifier and ``u`` what the controller puts out; the closed loop is
``v_c = u + d``, so ``L = -u/d`` (negative-feedback convention) and ``S = 1/(1 + L)``.

- ``C(s)``: the controller law alone, sensor voltage in to amplifier command out [V/V].
- ``P(s) = L(s) / C(s)``: the plant the controller sees, amplifier input to sensor output
  [V/V] with the sign flipped, so that ``L = C P`` (amplifier, actuator, the rotor with the
  other bearings closed, sensor). For a rigid rotor ``P`` is negative at DC: the actuator's
  negative stiffness makes the open loop unstable.

x axis: the disturbance enters Re(v_c) of that bearing; y axis: Im(v_c). The complex
closed loop is written in real form (states ``[Re, Im]``), so L(-j w) = conj L(j w) also
at speed and the Nyquist plot of positive frequencies is mirrored for negative ones.

Margins (:func:`stability_margins`): every crossing of ``|L| = 1`` gives a phase margin
``180 deg - |arg L|`` (arg in (-180, 180]): the phase change, either way, that would put
L on -1 there (for a stable open loop this is the textbook ``180 deg + arg L``; with the
open-loop unstable plant of an AMB the direction carries no meaning); every crossing of
the negative real axis gives a gain margin ``1/|L|`` (> 1: gain may rise by that factor;
< 1: gain may fall by it, the lower margin of an open-loop-unstable plant). The Nyquist
criterion needs the count of open-loop unstable poles,
:attr:`LoopTransfer.open_loop_unstable_poles`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.linalg as la
from scipy.optimize import brentq, minimize_scalar

from amb_controller.laws import controller_tf
from amb_model.machine import Machine, MachineError

from . import arguments, export
from .closed_loop import closed_loop
from .conditioning import sweep_warnings

RPM_PER_RAD_S = 30.0 / np.pi


@dataclass(frozen=True)
class Margins:
    """Crossings of a loop L(j 2 pi f).

    ``gain_crossings_hz``/``phase_margins_deg``: where |L| = 1 and 180 - |arg L| there
    (``crossing_phases_deg``: arg L there, in (-360, 0]).
    ``phase_crossings_hz``/``gain_margins``: where L is real and negative and 1/|L| there.
    """

    gain_crossings_hz: np.ndarray
    phase_margins_deg: np.ndarray
    phase_crossings_hz: np.ndarray
    gain_margins: np.ndarray
    crossing_phases_deg: np.ndarray

    @property
    def phase_margin_deg(self) -> float:
        """The smallest phase margin [deg] (nan when |L| never crosses 1)."""
        return float(self.phase_margins_deg.min()) if self.phase_margins_deg.size else np.nan

    @property
    def upper_gain_margin(self) -> float:
        """Smallest factor > 1 the loop gain may rise by before L meets -1 (inf if none)."""
        up = self.gain_margins[self.gain_margins > 1]
        return float(up.min()) if up.size else np.inf

    @property
    def lower_gain_margin(self) -> float:
        """Largest factor < 1 the loop gain may fall to before L meets -1 (0 if none)."""
        down = self.gain_margins[self.gain_margins < 1]
        return float(down.max()) if down.size else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {"gain_crossings_hz": self.gain_crossings_hz,
                "phase_margins_deg": self.phase_margins_deg,
                "phase_crossings_hz": self.phase_crossings_hz,
                "gain_margins": self.gain_margins,
                "phase_margin_deg": self.phase_margin_deg,
                "upper_gain_margin": self.upper_gain_margin,
                "lower_gain_margin": self.lower_gain_margin}


def _phase_deg(L: np.ndarray | complex) -> np.ndarray:
    """arg L in (-360, 0] degrees."""
    p = np.degrees(np.angle(L))
    return np.where(p > 0, p - 360.0, p)


def stability_margins(L: Callable[[np.ndarray], np.ndarray], frequencies_hz) -> Margins:
    """Gain and phase margins of ``L(s)`` (``s`` complex [1/s], vectorised) found on the
    grid ``frequencies_hz`` and refined between grid points by Brent's method. Every local
    extremum of |L| on the grid is refined first, so a resonance narrower than the grid
    spacing that crosses |L| = 1 is not missed; a phase crossing between two grid points
    with the same sign of Im L (two crossings within one step) can still be."""
    f = np.sort(arguments.sweep("frequencies_hz", frequencies_hz, positive=True))

    def at(freq):
        return np.asarray(L(2j * np.pi * np.asarray(freq, dtype=float)), dtype=complex)

    def one(freq: float) -> complex:
        return complex(at(np.array([freq]))[0])

    values = at(f)
    mag = np.log(np.abs(values))
    # a sharp resonance can poke above |L| = 1 between grid points: refine every local
    # extremum of |L| and insert it into the grid before looking for sign changes
    grid = list(zip(f.tolist(), mag.tolist(), strict=True))
    for i in range(1, f.size - 1):
        for sign in (1.0, -1.0):
            if sign * mag[i] >= sign * mag[i - 1] and sign * mag[i] >= sign * mag[i + 1]:
                res = minimize_scalar(lambda q, sg=sign: -sg * np.log(abs(one(q))),
                                      bounds=(f[i - 1], f[i + 1]), method="bounded",
                                      options={"xatol": 1e-10 * f[i]})
                grid.append((float(res.x), float(-sign * res.fun)))
    grid.sort()
    gf = np.array([g[0] for g in grid])
    gm_ = np.array([g[1] for g in grid])
    gain_f, pm = [], []
    for i in np.flatnonzero(np.sign(gm_[:-1]) * np.sign(gm_[1:]) < 0):
        if gf[i + 1] <= gf[i]:
            continue
        x = brentq(lambda q: np.log(abs(one(q))), gf[i], gf[i + 1], xtol=1e-12 * gf[i])
        gain_f.append(x)
        pm.append(180.0 - abs(float(np.degrees(np.angle(one(x))))))
    # negative real axis: Im L changes sign with Re L < 0
    im = values.imag
    phase_f, gm = [], []
    for i in np.flatnonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0):
        x = brentq(lambda q: one(q).imag, f[i], f[i + 1], xtol=1e-12 * f[i])
        v = one(x)
        if v.real < 0:
            phase_f.append(x)
            gm.append(1.0 / abs(v))
    phases = np.array([float(_phase_deg(one(x))) for x in gain_f])
    return Margins(np.array(gain_f), np.array(pm), np.array(phase_f), np.array(gm), phases)


@dataclass(frozen=True)
class LoopTransfer:
    """C, P and L = C P of one bearing axis on ``frequencies_hz``, and their margins."""

    bearing: str
    axis: str
    speed: float  # rad/s
    frequencies_hz: np.ndarray
    C: np.ndarray  # complex, controller [V/V]
    P: np.ndarray  # complex, plant seen by the controller [V/V], sign such that L = C P
    L: np.ndarray  # complex, open loop broken at the amplifier input
    margins: Margins
    open_loop_unstable_poles: int  # poles of the broken loop with Re s > 0
    closed_loop_stable: bool
    machine_name: str = "machine"
    _L_at: Callable | None = field(default=None, repr=False, compare=False)

    @property
    def nyquist_encirclements(self) -> int:
        """Counter-clockwise encirclements of -1 by L(j w), w from -inf to inf (from the
        winding of 1 + L over the grid, mirrored for negative frequencies). The Nyquist
        criterion: the closed loop is stable iff this equals the open-loop unstable poles
        (the grid must reach beyond every crossing for the count to be right)."""
        g = 1.0 + self.L
        full = np.concatenate([np.conj(g[::-1]), g])
        turns = np.sum(np.diff(np.unwrap(np.angle(full)))) / (2 * np.pi)
        return int(np.rint(turns))

    def summary(self) -> dict[str, Any]:
        return {"machine": self.machine_name, "bearing": self.bearing, "axis": self.axis,
                "speed_rpm": self.speed * RPM_PER_RAD_S,
                "closed_loop_stable": self.closed_loop_stable,
                "open_loop_unstable_poles": self.open_loop_unstable_poles,
                "nyquist_encirclements": self.nyquist_encirclements,
                **self.margins.as_dict()}

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {**self.summary(), "frequencies_hz": self.frequencies_hz,
                                        "C": self.C, "P": self.P, "L": self.L})

    def to_csv(self, path: str | Path) -> Path:
        cols, header = [self.frequencies_hz], ["frequency_hz"]
        for name in ("C", "P", "L"):
            v = getattr(self, name)
            header += [f"{name}_re", f"{name}_im", f"{name}_db", f"{name}_phase_deg"]
            cols += [v.real, v.imag, 20 * np.log10(np.abs(v)), _phase_deg(v)]
        return export.write_csv(path, header, cols)

    def log_to(self, recording=None) -> None:
        from .views_design import log_loop_transfer

        log_loop_transfer(self, recording)

    def plot(self, path: str | Path) -> Path:
        """PNG: Bode plots of C, P and L with the margins marked."""
        from .figures_design import plot_bode

        return plot_bode(self, path)

    def plot_nyquist(self, path: str | Path) -> Path:
        """PNG: Nyquist plot of L with the -1 point, unit circle and margins."""
        from .figures_design import plot_nyquist

        return plot_nyquist(self, path)


def _real_form(A: np.ndarray) -> np.ndarray:
    return np.block([[A.real, -A.imag], [A.imag, A.real]])


def _axis_vectors(b: np.ndarray, c: np.ndarray, axis: str) -> tuple[np.ndarray, np.ndarray]:
    """Real-form input and output vectors for a signal injected/read on one axis."""
    if axis == "x":  # real signal on Re, read Re
        return np.concatenate([b.real, b.imag]), np.concatenate([c.real, -c.imag])
    return np.concatenate([-b.imag, b.real]), np.concatenate([c.imag, c.real])  # j d_y, Im


def broken_loop(machine: Machine, bearing: str, speed: float = 0.0,
                axis: Literal["x", "y"] = "x"):
    """(A_open, B, C) in real form: d at the amplifier input of ``bearing``'s ``axis`` to
    the controller output u, that loop broken, every other loop closed (L = -C (sI-A)^-1 B)."""
    names = [b.name for b in machine.magnetic_bearings]
    if bearing not in names:
        raise ValueError(f"bearing: no bearing named {bearing!r}, expected one of {names}")
    if axis not in ("x", "y"):
        raise ValueError(f"axis: expected 'x' or 'y', got {axis!r}")
    loop = closed_loop(machine)
    j = names.index(bearing)
    A = _real_form(loop.A(speed))
    B, C = _axis_vectors(loop.B_disturbance[:, j], loop.C_amp_input[j], axis)
    # A_CL holds the feedback v_c = u of this axis as B C (the amplifier input is read by
    # C_amp_input and fed through B_disturbance); removing it breaks the loop.
    return A - np.outer(B, C), B, C


def loop_transfer(machine: Machine, bearing: str, frequencies_hz, speed: float = 0.0,
                  axis: Literal["x", "y"] = "x") -> LoopTransfer:
    """C, P, L of ``bearing``'s ``axis`` at spin ``speed`` [rad/s] on ``frequencies_hz``."""
    f = np.sort(arguments.sweep("frequencies_hz", frequencies_hz, positive=True))
    speed = arguments.value("speed", speed)
    axes = machine.bearing(bearing).axis_controllers
    if axes is None:
        raise MachineError(f"loop_transfer: bearing {bearing} is driven by an entry of "
                           "controllers, whose law spans several bearings: the split of "
                           "this axis's loop into a controller C and a plant P is not "
                           "defined (its broken loop is: loop_transfer.broken_loop, "
                           "aa.sensitivity)")
    ctrl = axes["xy".index(axis)] if axis in ("x", "y") else axes[0]  # broken_loop checks
    A, B, C = broken_loop(machine, bearing, speed, axis)
    # modal form, once: C (sI - A)^-1 B = sum_k (C v_k)(w_k B) / (s - lambda_k); checked
    # against direct solves at a few frequencies below (falls back to solves if it drifts)
    lam, V = la.eig(A)
    cv, wb = C @ V, la.solve(V, B)
    eye = np.eye(A.shape[0])

    def L_direct(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        return np.array([-(C @ la.solve(x * eye - A, B, check_finite=False)) for x in s])
    law = controller_tf(ctrl.pid.model_dump() if ctrl.pid else None,
                        ctrl.tf.model_dump() if ctrl.tf else None)

    def L_modal(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        return -((cv * wb)[None, :] / (s[:, None] - lam[None, :])).sum(axis=1)

    probe = 2j * np.pi * f[np.linspace(0, f.size - 1, min(f.size, 7)).astype(int)]
    ref = L_direct(probe)
    L_at = L_modal if np.allclose(L_modal(probe), ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max()) \
        else L_direct

    with sweep_warnings("loop_transfer"):
        L = L_at(2j * np.pi * f)
        Cv = np.asarray(law(2j * np.pi * f), dtype=complex)
        margins = stability_margins(lambda s: L_at(s), f)
        poles = la.eigvals(A)
        closed = la.eigvals(A + np.outer(B, C))
    return LoopTransfer(bearing, axis, float(speed), f, Cv, L / Cv, L, margins,
                        int(np.sum(poles.real > 0)), bool(np.all(closed.real < 0)),
                        machine.name, L_at)
