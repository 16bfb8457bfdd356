"""What the controller node steps: one discrete law per bearing (x and y axes), the
enable switch and the watchdog. Plain arrays in, plain arrays out; no ROS, no amb_model.

Per bearing the settings are a plain dict (the node reads them from the machine file)::

    {"name": "A", "pid": {...} | None, "tf": {...} | None,
     "amp_gain": A/V, "amp_tau": s, "sensor_gain": V/m, "max_current": A | None}

At sample k the measured displacements ``y_k`` [m] (axis order ``A.x, A.y, B.x, ...``)
are turned back into sensor voltages ``v_k = sensor_gain * y_k`` and each bearing's law
(controller + amplifier, discretised at the loop period, current limit with clamping
anti-windup: :class:`~amb_controller.discrete.DiscreteController`) gives the coil
currents to hold over ``[k, k+1)``.
"""

from __future__ import annotations

import math

import numpy as np

from .discrete import METHODS, DiscreteController

__all__ = ["ControllerBank", "watchdog_expired", "bearing_settings_error"]


def watchdog_expired(last_sample_time: float | None, now: float, timeout: float) -> bool:
    """True when no sensor sample arrived for more than ``timeout`` [s] (any clock, same
    units); ``last_sample_time`` None (never any sample) counts as expired."""
    return last_sample_time is None or now - last_sample_time > timeout


def bearing_settings_error(s: dict) -> str | None:
    """Reason a bearing's settings cannot be used, or None."""
    for key in ("amp_gain", "sensor_gain"):
        v = s.get(key)
        if not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            return f"{s.get('name', '?')}.{key}: must be finite and > 0, got {v!r}"
    tau = s.get("amp_tau", 0.0)
    if not isinstance(tau, (int, float)) or not (math.isfinite(tau) and tau >= 0):
        return f"{s.get('name', '?')}.amp_tau: must be finite and >= 0 [s], got {tau!r}"
    if s.get("pid") is None and s.get("tf") is None:
        return f"{s.get('name', '?')}: give pid, tf or both"
    return None


class ControllerBank:
    """The discrete laws of every bearing at loop period ``dt`` [s]."""

    def __init__(self, bearings: list[dict], dt: float, method: str = "tustin",
                 gain_scale: float = 1.0, enabled: bool = True) -> None:
        if not bearings:
            raise ValueError("bearings: need at least one bearing")
        if method not in METHODS:
            raise ValueError(
                f"method: unknown discretisation {method!r}, expected one of {METHODS}")
        for s in bearings:
            why = bearing_settings_error(s)
            if why:
                raise ValueError(why)
        self.names = [f"{s['name']}.{a}" for s in bearings for a in ("x", "y")]
        self.dt = float(dt)
        self.method = method
        self.laws = [DiscreteController.from_settings(
            s.get("pid"), s.get("tf"), s["amp_gain"], s.get("amp_tau", 0.0), dt, 2,
            method=method, limit=s.get("max_current")) for s in bearings]
        self._gain = np.repeat([float(s["sensor_gain"]) for s in bearings], 2)
        self._out = np.zeros(len(self.names))
        self._v = np.empty(len(self.names))
        self.gain_scale = gain_scale
        self.enabled = bool(enabled)

    @property
    def n_axes(self) -> int:
        return len(self.names)

    @property
    def gain_scale(self) -> float:
        return self._gain_scale

    @gain_scale.setter
    def gain_scale(self, value: float) -> None:
        for law in self.laws:
            law.gain_scale = value  # validates (finite, >= 0)
        self._gain_scale = float(value)

    def enable(self, on: bool) -> None:
        """Levitate (True) or drop (False: zero current). Either way the law restarts
        from rest, so a new levitation does not inherit an old integrator."""
        on = bool(on)
        if on != self.enabled:
            self.reset()
        self.enabled = on

    def reset(self) -> None:
        for law in self.laws:
            law.reset()

    def step(self, positions: np.ndarray) -> np.ndarray:
        """Measured displacements [m] per axis at sample k -> coil currents [A] per axis to
        hold over [k, k+1); zeros while disabled. The returned array is reused."""
        out = self._out
        if not self.enabled:
            out[:] = 0.0
            return out
        v = self._v
        np.multiply(positions, self._gain, out=v)
        for j, law in enumerate(self.laws):
            out[2 * j:2 * j + 2] = law.step(v[2 * j:2 * j + 2])
        return out

    def zero(self) -> np.ndarray:
        """Currents of a tripped watchdog: zero on every axis (the law is reset)."""
        self.reset()
        self._out[:] = 0.0
        return self._out
