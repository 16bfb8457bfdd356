"""Sampled controller: discretised law, run on many axes at once with a current limit.

The controller node samples the sensor voltages every ``dt`` seconds and holds
the computed coil currents until the next sample. The law it runs is the
controller and the amplifier model together (``laws.channel_tf``), discretised
here (Tustin by default, or zero-order hold).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .laws import channel_tf, controller_tf
from .realisation import realise
from .transfer_function import StateSpace

__all__ = ["METHODS", "DiscreteController", "DiscreteStateSpace", "discretise"]

METHODS = ("tustin", "zoh")


@dataclass(frozen=True, eq=False)
class DiscreteStateSpace:
    """``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``, sample time ``dt`` [s].

    ``method`` records how it was obtained from the continuous system.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    method: str

    def __post_init__(self) -> None:
        # Reuse the continuous system's shape checks, then keep its read-only arrays.
        ss = StateSpace(self.A, self.B, self.C, self.D)
        for k in "ABCD":
            object.__setattr__(self, k, getattr(ss, k))
        object.__setattr__(self, "dt", _check_dt(self.dt))

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues ``z`` of ``A``."""
        return np.linalg.eigvals(self.A) if self.n_states else np.zeros(0, dtype=complex)

    def frequency_response(self, omega: float | np.ndarray) -> np.ndarray:
        """``C (zI - A)^-1 B + D`` at ``z = exp(j omega dt)``, omega [rad/s].

        Shape ``np.shape(omega) + (n_outputs, n_inputs)``.
        """
        z = np.exp(1j * np.asarray(omega, dtype=float) * self.dt)
        return StateSpace(self.A, self.B, self.C, self.D).frequency_response(z)


def _check_dt(dt) -> float:
    try:
        x = float(dt)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"dt: must be a number [s], got {dt!r}") from exc
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"dt: sample time must be finite and > 0 [s], got {dt!r}")
    return x


def discretise(ss: StateSpace, dt: float, method: str = "tustin") -> DiscreteStateSpace:
    """Sampled version of ``ss`` with sample time ``dt`` [s].

    ``"tustin"``: bilinear map ``s = (2/dt)(z - 1)/(z + 1)``, so each pole maps
    to ``z = (1 + s dt/2)/(1 - s dt/2)``; the state form is
    ``Ad = (I - A dt/2)^-1 (I + A dt/2)``, ``Bd = (I - A dt/2)^-1 B dt``,
    ``Cd = C (I - A dt/2)^-1``, ``Dd = D + Cd B dt/2``.

    ``"zoh"``: exact for an input held over each sample,
    ``expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]``, ``Cd = C``, ``Dd = D``.
    """
    dt = _check_dt(dt)
    if method not in METHODS:
        raise ValueError(f"method: unknown discretisation {method!r}, expected one of {METHODS}")
    A, B, C, D = ss.A, ss.B, ss.C, ss.D
    n, m = ss.n_states, ss.n_inputs
    if n == 0:
        return DiscreteStateSpace(A, B, C, D, dt, method)
    if method == "zoh":
        aug = np.zeros((n + m, n + m), dtype=np.result_type(A, B))
        aug[:n, :n] = A * dt
        aug[:n, n:] = B * dt
        E = scipy.linalg.expm(aug)
        return DiscreteStateSpace(E[:n, :n], E[:n, n:], C, D, dt, method)
    eye = np.eye(n)
    lhs = eye - A * (dt / 2)
    Ad = np.linalg.solve(lhs, eye + A * (dt / 2))
    Bd = np.linalg.solve(lhs, B * dt)
    Cd = np.linalg.solve(lhs.T, C.T).T
    Dd = D + C @ Bd / 2
    return DiscreteStateSpace(Ad, Bd, Cd, Dd, dt, method)


class DiscreteController:
    """Runs one discretised SISO law on ``n_axes`` independent axes at once.

    The state array has shape ``(n_states, n_axes)``; every axis uses the same
    matrices. At sample k, with sensor voltages ``v_k`` [V]::

        u_k     = gain_scale * (C x_k + D v_k)        # current [A], held over [k, k+1)
        x_{k+1} = A x_k + B v_k

    Output saturation at ``+-limit`` [A] (None = no limit) with anti-windup by
    *conditional integration (clamping)*, per axis: when the unsaturated output
    ``|u_k|`` exceeds ``limit`` and the state update would move the state's
    contribution to the output further out (``sign(u_k) C (x_{k+1} - x_k) > 0``),
    the state is held (``x_{k+1} = x_k``); otherwise it updates normally. This
    works for any state-space law (integrators, lead filters, amplifier lag)
    without a tuning gain, and while no axis saturates it is exactly the plain law.

    ``anti_windup=False`` only clips the output (the state runs on as if
    unlimited): kept for comparison, it winds up.

    ``gain_scale`` [-] multiplies the law's output (the loop gain factor of a
    root locus); settable at run time, must be finite and >= 0.
    """

    def __init__(
        self,
        law: DiscreteStateSpace,
        n_axes: int,
        limit: float | None = None,
        gain_scale: float = 1.0,
        anti_windup: bool = True,
    ) -> None:
        if law.A.shape[0] != law.B.shape[0] or law.B.shape[1] != 1 or law.C.shape[0] != 1:
            raise ValueError(
                f"law: must be SISO (one input, one output), got {law.C.shape[0]} outputs "
                f"and {law.B.shape[1]} inputs"
            )
        if any(np.iscomplexobj(getattr(law, k)) for k in "ABCD"):
            raise ValueError("law: matrices must be real")
        if isinstance(n_axes, bool) or not isinstance(n_axes, (int, np.integer)) or n_axes < 1:
            raise ValueError(f"n_axes: must be an integer >= 1, got {n_axes!r}")
        if limit is not None:
            limit = float(limit)
            if not (math.isfinite(limit) and limit > 0):
                raise ValueError(
                    f"limit: must be finite and > 0 [A] (None = no limit), got {limit}"
                )
        self.law = law
        self.n_axes = int(n_axes)
        self._limit = limit
        self.anti_windup = bool(anti_windup)
        self.gain_scale = gain_scale
        n = law.n_states
        self._n = n
        # One product does the output and the update: [[C, D], [A, B]] @ [[x], [v]].
        M = np.empty((n + 1, n + 1))
        M[0, :n] = law.C[0]
        M[0, n] = law.D[0, 0]
        M[1:, :n] = law.A
        M[1:, n] = law.B[:, 0]
        self._M = M
        self._c = np.ascontiguousarray(law.C[0])
        self._z = np.zeros((n + 1, self.n_axes))   # rows :n state x_k, row n input v_k
        self._w = np.empty((n + 1, self.n_axes))   # row 0 C x + D v, rows 1: x_{k+1}
        self._dx = np.empty((n, self.n_axes))
        self._shape = (self.n_axes,)

    @classmethod
    def from_settings(
        cls,
        pid: dict | None,
        tf: dict | None,
        amp_gain: float,
        amp_tau: float,
        dt: float,
        n_axes: int,
        method: str = "tustin",
        limit: float | None = None,
        anti_windup: bool = True,
    ) -> DiscreteController:
        """Controller (eq. 11/12/13) then amplifier (eq. 9, gain [A/V], tau [s]),
        realised and discretised with sample time ``dt`` [s]: sensor voltage in,
        coil current out."""
        law = channel_tf(controller_tf(pid, tf), amp_gain, amp_tau)
        law_d = discretise(realise(law), dt, method)
        return cls(law_d, n_axes, limit=limit, anti_windup=anti_windup)

    @property
    def gain_scale(self) -> float:
        return self._gain

    @gain_scale.setter
    def gain_scale(self, value: float) -> None:
        g = float(value)
        if not (math.isfinite(g) and g >= 0):
            raise ValueError(f"gain_scale: must be finite and >= 0, got {value!r}")
        self._gain = g

    @property
    def limit(self) -> float | None:
        """Current limit [A], None = unlimited."""
        return self._limit

    @property
    def state(self) -> np.ndarray:
        """Copy of the state ``x_k``, shape ``(n_states, n_axes)``."""
        return self._z[: self._n].copy()

    def reset(self) -> None:
        """Zero the state of every axis."""
        self._z[:] = 0.0

    def step(self, v: np.ndarray) -> np.ndarray:
        """Sensor voltages ``v`` [V], shape ``(n_axes,)``, at sample k -> coil currents [A],
        shape ``(n_axes,)``, to hold over ``[k, k+1)``. The returned array is the caller's."""
        v = np.asarray(v, dtype=float)
        if v.shape != self._shape:
            raise ValueError(f"v: expected shape {self._shape}, got {v.shape}")
        n, z, w = self._n, self._z, self._w
        z[n] = v
        np.dot(self._M, z, out=w)
        u = w[0] * self._gain
        lim = self._limit
        if lim is None:
            z[:n] = w[1:]
            return u
        # max of a few floats is cheaper in Python than a numpy reduction on a tiny array
        if max(map(abs, u.tolist())) <= lim:
            z[:n] = w[1:]
            return u
        if self.anti_windup:
            # Clamping: hold the axes that are saturated and would be driven further out.
            np.subtract(w[1:], z[:n], out=self._dx)
            moving_out = np.sign(u) * (self._c @ self._dx) > 0
            hold = (np.abs(u) > lim) & moving_out
            np.copyto(z[:n], w[1:], where=~hold)
        else:
            z[:n] = w[1:]
        np.minimum(u, lim, out=u)
        np.maximum(u, -lim, out=u)
        return u
