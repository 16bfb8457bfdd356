"""Undamped critical speed map (API 684) with the bearings' closed-loop stiffness overlaid.

The map: every magnetic bearing replaced by one isotropic spring ``k`` [N/m] at its
actuator node (to ground, or to its stator node), no damping, the passive supports kept,
and the synchronous forward critical speeds (whirl = spin, gyroscopics included) found for
each ``k``: with ``q = q0 e^{j w t}`` at spin ``Omega = w`` the model of
:mod:`amb_model.assembly` gives ``(K + k S - w^2 (M - G)) q0 = 0``, a generalised
eigenproblem in ``w^2``. The full FE model is used (no Guyan, no modal truncation).

The overlay: each bearing's frequency-dependent closed-loop stiffness
``K_eq(j w) = ki Ga(j w) C(j w) Gs(j w) - ks`` [N/m] (actuator, amplifier, controller and
sensor of that bearing, as if sensor and actuator were collocated); its real part against
``w`` is the classic AMB design chart. Where a bearing's curve meets a map line the
critical speed of that mode is estimated (the damping ``Im K_eq / w`` is left out).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as la

from amb_controller.laws import controller_tf, first_order_lag
from amb_model.assembly import assemble
from amb_model.machine import Machine, MachineError, MagneticBearing

from . import arguments, export

RPM_PER_RAD_S = 30.0 / np.pi


def bearing_stiffness(bearing: MagneticBearing, s) -> np.ndarray:
    """K_eq(s) = ki Ga(s) C(s) Gs(s) - ks [N/m] of one bearing (collocated), s [1/s]."""
    ki, ks = bearing.axis_coefficients[0]  # the map refuses actuators that differ in x, y
    axes = bearing.axis_controllers
    if axes is None:
        raise MachineError(f"critical speed map: bearing {bearing.name} is driven by an entry "
                           "of controllers, which has no stiffness of its own bearing alone")
    if axes[0] != axes[1] or not (bearing.amplifier_isotropic and bearing.sensor_isotropic):
        raise MachineError(f"critical speed map: bearing {bearing.name} has other laws, "
                           "sensors or amplifiers in x and y; the map takes one stiffness per "
                           "bearing")
    ctrl = axes[0]
    law = controller_tf(ctrl.pid.model_dump() if ctrl.pid else None,
                        ctrl.tf.model_dump() if ctrl.tf else None)
    a, g = bearing.axis_amplifiers[0], bearing.axis_sensors[0]  # the same on both axes
    amp = first_order_lag(a.gain, a.tau)
    sensor = first_order_lag(g.gain, g.tau)
    s = np.asarray(s, dtype=complex)
    return ki * amp(s) * law(s) * sensor(s) - ks


@dataclass(frozen=True)
class CriticalSpeedMap:
    """``critical_speeds[i, n]``: mode ``n`` [rad/s] at bearing stiffness ``stiffness[i]``
    (nan where the mode has no synchronous forward critical speed); ``K_eq[:, b]`` the
    closed-loop stiffness of bearing ``b`` at ``overlay_speeds``."""

    stiffness: np.ndarray  # N/m, (n,)
    critical_speeds: np.ndarray  # rad/s, (n, n_modes)
    bearings: tuple[str, ...]
    overlay_speeds: np.ndarray  # rad/s, (m,)
    K_eq: np.ndarray  # complex N/m, (m, n_bearings)
    machine_name: str = "machine"

    @property
    def critical_speeds_rpm(self) -> np.ndarray:
        return self.critical_speeds * RPM_PER_RAD_S

    def intersections(self) -> list[dict[str, Any]]:
        """Where ``Re K_eq`` of each bearing crosses each map line (log-interpolated):
        estimated critical speeds [rpm] with the stiffness there."""
        out = []
        logk = np.log(self.stiffness)
        for b, name in enumerate(self.bearings):
            keq = self.K_eq[:, b].real
            for n in range(self.critical_speeds.shape[1]):
                line = self.critical_speeds[:, n]
                ok = np.isfinite(line)
                if ok.sum() < 2:
                    continue
                inside = (keq > self.stiffness[0]) & (keq < self.stiffness[-1])
                # the mode's critical speed at the bearing's stiffness, minus the speed
                w_line = np.full(keq.shape, np.nan)
                w_line[inside] = np.interp(np.log(keq[inside]), logk[ok], line[ok],
                                           left=np.nan, right=np.nan)
                g = w_line - self.overlay_speeds
                for i in np.flatnonzero(np.isfinite(g[:-1]) & np.isfinite(g[1:])
                                        & (np.sign(g[:-1]) * np.sign(g[1:]) < 0)):
                    t = g[i] / (g[i] - g[i + 1])
                    w = self.overlay_speeds[i] + t * (self.overlay_speeds[i + 1]
                                                      - self.overlay_speeds[i])
                    k = np.exp(np.log(keq[i]) + t * (np.log(keq[i + 1]) - np.log(keq[i])))
                    out.append({"bearing": name, "mode": n, "speed_rpm": float(w * RPM_PER_RAD_S),
                                "stiffness_n_per_m": float(k)})
        return out

    def summary(self) -> dict[str, Any]:
        return {"machine": self.machine_name,
                "stiffness_range_n_per_m": [float(self.stiffness[0]), float(self.stiffness[-1])],
                "n_modes": int(self.critical_speeds.shape[1]),
                "intersections": self.intersections()}

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {**self.summary(), "stiffness": self.stiffness,
                                        "critical_speeds_rpm": self.critical_speeds_rpm,
                                        "bearings": list(self.bearings),
                                        "overlay_speeds_rpm": self.overlay_speeds * RPM_PER_RAD_S,
                                        "K_eq": self.K_eq})

    def to_csv(self, path: str | Path) -> Path:
        n = self.critical_speeds.shape[1]
        return export.write_csv(path, ["stiffness_n_per_m", *[f"mode{j}_rpm" for j in range(n)]],
                                [self.stiffness, *self.critical_speeds_rpm.T])

    def log_to(self, recording=None) -> None:
        from .views_design import log_critical_speed_map

        log_critical_speed_map(self, recording)

    def plot(self, path: str | Path) -> Path:
        from .figures_design import plot_critical_speed_map

        return plot_critical_speed_map(self, path)


def _spring_matrix(machine: Machine, n_dofs: int, n_rotor: int) -> np.ndarray:
    """Unit isotropic springs at every bearing's actuator node (to ground or stator)."""
    S = np.zeros((n_dofs, n_dofs))
    for b in machine.magnetic_bearings:
        a = 2 * b.actuator_node
        S[a, a] += 1.0
        if b.stator_actuator_node is not None:
            s = 2 * n_rotor + b.stator_actuator_node
            S[s, s] += 1.0
            S[a, s] -= 1.0
            S[s, a] -= 1.0
    return S


def critical_speed_map(machine: Machine, stiffness, n_modes: int = 4,
                       overlay_speeds=None) -> CriticalSpeedMap:
    """Critical speeds [rad/s] of the first ``n_modes`` synchronous forward modes for each
    bearing stiffness in ``stiffness`` [N/m] (ascending, > 0), and each bearing's
    ``K_eq(j w)`` at ``overlay_speeds`` [rad/s] (default 200 log-spaced up to 1.5 times the
    highest critical speed of the map)."""
    if not machine.magnetic_bearings:
        raise ValueError("magnetic_bearings: the map needs at least one magnetic bearing")
    k = arguments.sweep("stiffness", stiffness, positive=True, ascending=True)
    n_modes = arguments.count("n_modes", n_modes, minimum=1)
    model = assemble(machine)
    coupled = [f"supports[{i}]" for i, s in enumerate(machine.supports) if not s.isotropic]
    coupled += [f"magnetic_bearings[{i}].actuator" for i, b in enumerate(machine.magnetic_bearings)
                if not b.actuator_isotropic]
    if coupled:  # K holds only the average stiffness of such a support
        raise MachineError(f"{', '.join(coupled)}: the critical speed map takes supports "
                           "and actuators that are the same in x and y and uncoupled only (it "
                           "is a map of undamped synchronous modes of the symmetric stiffness)")
    M, K, G = (x.toarray() for x in (model.M, model.K, model.G))
    S = _spring_matrix(machine, model.n_dofs, model.n_rotor_nodes)
    B = M - G
    out = np.full((k.size, n_modes), np.nan)
    for i, ki in enumerate(k):
        lam = la.eigvals(K + ki * S, B)
        lam = lam[np.isfinite(lam)]
        lam = np.sort(lam.real[(np.abs(lam.imag) <= 1e-9 * np.abs(lam)) & (lam.real > 0)])
        w = np.sqrt(lam[:n_modes])
        out[i, :w.size] = w
    if overlay_speeds is None:
        top = np.nanmax(out) if np.any(np.isfinite(out)) else 1e4
        overlay_speeds = np.logspace(np.log10(top / 1e3), np.log10(1.5 * top), 200)
    speeds = arguments.sweep("overlay_speeds", overlay_speeds, positive=True, ascending=True)
    keq = np.column_stack([bearing_stiffness(b, 1j * speeds) for b in machine.magnetic_bearings])
    return CriticalSpeedMap(k, out, tuple(b.name for b in machine.magnetic_bearings), speeds,
                            keq, machine.name)
