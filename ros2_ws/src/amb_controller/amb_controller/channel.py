"""What the controller node steps: the machine's discrete laws (x and y axes), the
enable switch and the watchdog. Plain arrays in, plain arrays out; no ROS, no amb_model.

Per bearing the settings are a plain dict (the node reads them from the machine file)::

    {"name": "A", "amp_gain": A/V, "amp_tau": s, "sensor_gain": V/m, "max_current": A | None,
     "pid": {...} | None, "tf": {...} | None}     # pid/tf: the bearing's own law, if any

(``amp_gain``, ``amp_tau``, ``sensor_gain`` and ``max_current`` may be ``[x, y]`` pairs)

and the laws, when given, are the plain settings of :mod:`amb_controller.mimo` (inputs and
outputs as bearing indices; with ``"on": "axes"`` as axis indices ``2 j + a``, a law on
real axis signals); without them each bearing runs its own ``pid``/``tf``.

At sample k the measured displacements ``y_k`` [m] (axis order ``A.x, A.y, B.x, ...``)
are turned back into sensor voltages ``v_k = sensor_gain * y_k`` and each law (its
inputs' voltages of that sample in, then the amplifiers of its outputs, discretised at the
loop period) gives the coil currents of its outputs to hold over ``[k, k+1)``. The laws
on bearings are stepped as one block-diagonal system on the x and y columns alike, one
matrix product per sample; the laws on axes (if any) as a second one on the axis signals;
each law with its current limit and clamping anti-windup on its own
(:class:`~amb_controller.discrete.DiscreteController` with groups).
"""

from __future__ import annotations

import math

import numpy as np

from .discrete import METHODS, DiscreteController, combined, discrete_law
from .mimo import own_law

__all__ = ["ControllerBank", "bearing_settings_error", "on_axes", "watchdog_expired"]


def watchdog_expired(last_sample_time: float | None, now: float, timeout: float) -> bool:
    """True when no sensor sample arrived for more than ``timeout`` [s] (any clock, same
    units); ``last_sample_time`` None (never any sample) counts as expired."""
    return last_sample_time is None or now - last_sample_time > timeout


def _per_axis(v) -> list:
    """A setting given once or as ``[x, y]``, as ``[x, y]``."""
    return list(v) if isinstance(v, (list, tuple)) and len(v) == 2 else [v, v]


def bearing_settings_error(s: dict) -> str | None:
    """Reason a bearing's settings cannot be used, or None (``sensor_gain``, ``amp_gain``
    and ``amp_tau`` may be given per axis as ``[x, y]``)."""
    name = s.get("name", "?")
    for v in _per_axis(s.get("sensor_gain")):
        if not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            return f"{name}.sensor_gain: must be finite and > 0, got {s.get('sensor_gain')!r}"
    for v in _per_axis(s.get("amp_gain")):
        if not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            return f"{name}.amp_gain: must be finite and > 0, got {s.get('amp_gain')!r}"
    for tau in _per_axis(s.get("amp_tau", 0.0)):
        if not isinstance(tau, (int, float)) or not (math.isfinite(tau) and tau >= 0):
            return f"{name}.amp_tau: must be finite and >= 0 [s], got {s.get('amp_tau')!r}"
    return None


def amplifier_of(s: dict, axis: int | None) -> tuple[float, float]:
    """(gain [A/V], tau [s]) of a bearing's amplifier on ``axis`` (0 x, 1 y); None: the
    bearing's one amplifier (ValueError if it differs in x and y: a law on the bearing's
    complex signal cannot hold it)."""
    gains, taus = _per_axis(s["amp_gain"]), _per_axis(s.get("amp_tau", 0.0))
    if axis is None:
        if gains[0] != gains[1] or taus[0] != taus[1]:
            raise ValueError(f"amplifier: bearing {s.get('name', '?')}'s amplifier differs in "
                             "x and y; a law on the bearing's complex signal cannot drive it "
                             "(give the law on its axes)")
        axis = 0
    return float(gains[axis]), float(taus[axis])


def own_laws(bearings: list[dict]) -> list[dict]:
    """Each bearing's own ``pid``/``tf`` as a law of one channel from it to itself."""
    return [own_law(s.get("name", f"bearing {j}"), j, s.get("pid"), s.get("tf"))
            for j, s in enumerate(bearings)]


def on_axes(law: dict) -> bool:
    """A law on real axis signals (indices ``2 j + a``), not alike on x and y."""
    return law.get("on") == "axes"


def _check_wiring(laws: list[dict], n_bearings: int) -> None:
    """Every axis driven by exactly one law; every index a bearing (a law on bearings) or an
    axis (a law on axes)."""
    driven: dict[int, str] = {}
    for law in laws:
        name = law.get("name", "?")
        axes = on_axes(law)
        n = 2 * n_bearings if axes else n_bearings
        what = "axis indices" if axes else "bearing indices"
        for key in ("inputs", "outputs"):
            idx = law.get(key)
            if not idx or any(isinstance(j, bool) or not isinstance(j, (int, np.integer))
                              or not 0 <= j < n for j in idx):
                raise ValueError(f"{name}.{key}: must be {what} 0..{n - 1}, got {idx!r}")
            if len(set(idx)) != len(idx):
                raise ValueError(f"{name}.{key}: {'an axis' if axes else 'a bearing'} named "
                                 f"more than once, got {idx!r}")
        for j in law["outputs"]:
            for a in ((j,) if axes else (2 * j, 2 * j + 1)):
                if a in driven:
                    raise ValueError(f"{name}.outputs: axis {a} (bearing {a // 2}) is already "
                                     f"driven by {driven[a]}")
                driven[a] = name
    missing = sorted(set(range(2 * n_bearings)) - set(driven))
    bearings = sorted({a // 2 for a in missing})
    if missing and len(missing) == 2 * len(bearings):  # both axes of each
        raise ValueError(f"laws: bearings {bearings} are driven by no law")
    if missing:
        named = ", ".join(f"bearing {a // 2} {'xy'[a % 2]}" for a in missing)
        raise ValueError(f"laws: axes {missing} ({named}) are driven by no law")


def _axis_limit(s: dict, axis: int) -> float | None:
    """The current limit [A] of axis ``axis`` (0 x, 1 y) of a bearing's settings."""
    lim = s.get("max_current")
    return lim[axis] if isinstance(lim, (list, tuple)) else lim


def _discrete(laws: list[dict], bearings: list[dict], dt: float, method: str,
              axes: bool = False) -> list:
    """Each law with the amplifiers of its outputs (a law on axes: of the axes' bearings),
    discretised at ``dt`` [s]."""
    out = []
    for law in laws:
        try:
            amps = [amplifier_of(bearings[j // 2], j % 2) if axes
                    else amplifier_of(bearings[j], None) for j in law["outputs"]]
            out.append(discrete_law(law, amps, dt, method))
        except ValueError as exc:
            raise ValueError(f"{law.get('name', '?')}.{exc}") from exc
    return out


class ControllerBank:
    """The discrete laws of every bearing at loop period ``dt`` [s]; ``laws`` None: each
    bearing's own ``pid``/``tf``."""

    def __init__(self, bearings: list[dict], dt: float, method: str = "tustin",
                 gain_scale: float = 1.0, enabled: bool = True,
                 laws: list[dict] | None = None) -> None:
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
        laws = own_laws(bearings) if laws is None else laws
        _check_wiring(laws, len(bearings))
        nb = len(bearings)
        paired = [law for law in laws if not on_axes(law)]
        axial = [law for law in laws if on_axes(law)]
        self.law_names = [law.get("name", "?") for law in paired + axial]
        # the laws on bearings, stepped as one system on the x and y columns alike (one
        # product per sample), each clamped on its own; None if every law is on axes
        self.wiring = [(list(law["inputs"]), list(law["outputs"])) for law in paired]
        self.controller = None
        if paired:
            system, groups = combined(_discrete(paired, bearings, dt, method), self.wiring,
                                      nb)
            self.controller = DiscreteController(
                system, 2, limit=[s.get("max_current") for s in bearings], groups=groups)
        # the laws on axes, as one system on the axis signals (one column); None if none
        self.axis_wiring = [(list(law["inputs"]), list(law["outputs"])) for law in axial]
        self.axis_controller = None
        if axial:
            system, groups = combined(_discrete(axial, bearings, dt, method, axes=True),
                                      self.axis_wiring, 2 * nb)
            self.axis_controller = DiscreteController(
                system, 1, limit=[_axis_limit(bearings[a // 2], a % 2) for a in range(2 * nb)],
                groups=groups)
        self._gain = np.array([float(g) for s in bearings for g in _per_axis(s["sensor_gain"])])
        self._out = np.zeros(len(self.names))
        self._v = np.empty(len(self.names))
        self._v2 = self._v.reshape(-1, 2)  # (bearing, axis) view
        self._v1 = self._v.reshape(-1, 1)  # (axis signal, one column) view
        self.gain_scale = gain_scale
        self.enabled = bool(enabled)

    @property
    def n_axes(self) -> int:
        return len(self.names)

    @property
    def controllers(self) -> list[DiscreteController]:
        """The stepped systems: the laws on bearings, then the laws on axes (if any)."""
        return [c for c in (self.controller, self.axis_controller) if c is not None]

    @property
    def gain_scale(self) -> float:
        return self._gain_scale

    @gain_scale.setter
    def gain_scale(self, value: float) -> None:
        for c in self.controllers:
            c.gain_scale = value  # validates (finite, >= 0)
        self._gain_scale = float(value)

    def enable(self, on: bool) -> None:
        """Levitate (True) or drop (False: zero current). Either way the law restarts
        from rest, so a new levitation does not inherit an old integrator."""
        on = bool(on)
        if on != self.enabled:
            self.reset()
        self.enabled = on

    def reset(self) -> None:
        for c in self.controllers:
            c.reset()

    def step(self, positions: np.ndarray) -> np.ndarray:
        """Measured displacements [m] per axis at sample k -> coil currents [A] per axis to
        hold over [k, k+1); zeros while disabled. The returned array is reused."""
        out = self._out
        if not self.enabled:
            out[:] = 0.0
            return out
        np.multiply(positions, self._gain, out=self._v)
        if self.controller is not None:
            out[:] = self.controller.step(self._v2).ravel()
        else:
            out[:] = 0.0
        if self.axis_controller is not None:  # its axes are zero rows of the first
            out += self.axis_controller.step(self._v1).ravel()
        return out

    def zero(self) -> np.ndarray:
        """Currents of a tripped watchdog: zero on every axis (the law is reset)."""
        self.reset()
        self._out[:] = 0.0
        return self._out
