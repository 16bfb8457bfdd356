"""Sampled controller: discretised law, run on many axes at once with a current limit.

The controller node samples the sensor voltages every ``dt`` seconds and holds
the computed coil currents until the next sample. The law it runs is the
controller and the amplifier model together (``mimo.law_state_space`` in series with
``mimo.amplifier_bank``), discretised here (Tustin by default, or zero-order hold).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .laws import channel_tf, controller_tf
from .mimo import amplifier_bank, law_state_space, own_law, place_laws
from .realisation import realise
from .transfer_function import StateSpace

__all__ = ["METHODS", "DiscreteController", "DiscreteStateSpace", "combined",
           "discrete_law", "discretise"]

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


def discrete_law(settings: dict, amplifiers: list[tuple[float, float]], dt: float,
                 method: str = "tustin") -> DiscreteStateSpace:
    """A law of plain settings (:mod:`amb_controller.mimo`) then the amplifiers of its
    outputs (``(gain [A/V], tau [s])`` each, eq. 9), realised and discretised together with
    sample time ``dt`` [s]: sensor voltages [V] in, coil currents [A] out."""
    if _one_channel(settings):
        # a bearing's own law: the controller-and-amplifier transfer function realised at
        # once (eq. 22), the same numbers as ever; any other law: its state space, then
        # the amplifiers in series (the same transfer function for one channel)
        c = settings["channels"][0]
        try:
            law = realise(channel_tf(controller_tf(c.get("pid"), c.get("tf")), *amplifiers[0]))
        except ValueError as exc:
            raise ValueError(f"channels[0].{exc}") from exc
    else:
        law = law_state_space(settings).series(amplifier_bank(amplifiers))
    return discretise(law, dt, method)


def _one_channel(settings: dict) -> bool:
    """One input, one channel, one output, unit matrices: a bearing's own SISO law."""
    return ("state_space" not in settings and len(settings["inputs"]) == 1
            and len(settings["outputs"]) == 1 and len(settings["channels"]) == 1
            and np.array_equal(settings["input_matrix"], [[1.0]])
            and np.array_equal(settings["output_matrix"], [[1.0]]))


class DiscreteController:
    """Runs one discretised law on ``n_axes`` independent axes at once (x and y of the
    bearings it serves), SISO or MIMO.

    The state array has shape ``(n_states, n_axes)``; every axis uses the same
    matrices. At sample k, with the sensor voltages ``v_k`` [V] of the law's inputs::

        u_k     = gain_scale * (C x_k + D v_k)        # currents [A], held over [k, k+1)
        x_{k+1} = A x_k + B v_k

    Output saturation at ``+-limit`` [A] (None = no limit; one value, one per output, or
    per output a sequence of one per axis)
    with anti-windup by *conditional integration (clamping)*, per axis: when an unsaturated
    output ``|u_k|`` exceeds its limit and the state update would move the state's
    contribution to that output further out (``sign(u_k) C (x_{k+1} - x_k) > 0``), the
    axis's state is held (``x_{k+1} = x_k``); otherwise it updates normally. This works for
    any state-space law (integrators, lead filters, amplifier lag) without a tuning gain,
    and while no output saturates it is exactly the plain law.

    ``anti_windup=False`` only clips the output (the state runs on as if
    unlimited): kept for comparison, it winds up.

    ``gain_scale`` [-] multiplies the law's output (the loop gain factor of a
    root locus); settable at run time, must be finite and >= 0.

    A SISO law steps ``v`` of shape ``(n_axes,)`` and returns ``(n_axes,)``; a law of
    ``n_in`` inputs and ``n_out`` outputs steps ``(n_in, n_axes)`` and returns
    ``(n_out, n_axes)`` (a SISO law takes ``(1, n_axes)`` too).

    ``groups``: several independent laws stepped as one (block-diagonal ``A``), each a
    ``(state rows, output rows)`` pair; clamping then holds only the states of the law
    whose output saturates. None: one law.
    """

    def __init__(
        self,
        law: DiscreteStateSpace,
        n_axes: int,
        limit: float | list | None = None,
        gain_scale: float = 1.0,
        anti_windup: bool = True,
        groups: list[tuple[slice, list[int]]] | None = None,
    ) -> None:
        if any(np.iscomplexobj(getattr(law, k)) for k in "ABCD"):
            raise ValueError("law: matrices must be real")
        if isinstance(n_axes, bool) or not isinstance(n_axes, (int, np.integer)) or n_axes < 1:
            raise ValueError(f"n_axes: must be an integer >= 1, got {n_axes!r}")
        n, n_in, n_out = law.n_states, law.B.shape[1], law.C.shape[0]
        if n_in < 1 or n_out < 1:
            raise ValueError(f"law: needs at least one input and one output, got {n_in} "
                             f"inputs and {n_out} outputs")
        self.law = law
        self.n_axes = int(n_axes)
        self._limits = _limits(limit, n_out, self.n_axes)
        self.anti_windup = bool(anti_windup)
        self.gain_scale = gain_scale
        self._n, self._n_out = n, n_out
        self.siso = n_in == 1 and n_out == 1
        # One product does the outputs and the update: [[C, D], [A, B]] @ [[x], [v]].
        M = np.empty((n_out + n, n + n_in))
        M[:n_out, :n] = law.C
        M[:n_out, n:] = law.D
        M[n_out:, :n] = law.A
        M[n_out:, n:] = law.B
        self._M = M
        self._C = np.ascontiguousarray(law.C)
        self._z = np.zeros((n + n_in, self.n_axes))     # rows :n state x_k, rows n: input v_k
        self._w = np.empty((n_out + n, self.n_axes))    # rows :n_out C x + D v, then x_{k+1}
        self._dx = np.empty((n, self.n_axes))
        self._shape = (self.n_axes,) if self.siso else (n_in, self.n_axes)
        self._shape2 = (n_in, self.n_axes)
        self._lim = float(self._limits.min())  # below it no output saturates
        self._groups = [(slice(0, n), list(range(n_out)))] if groups is None else list(groups)

    @classmethod
    def from_law(
        cls,
        settings: dict,
        amplifiers: list[tuple[float, float]],
        dt: float,
        n_axes: int,
        method: str = "tustin",
        limit: float | list[float | None] | None = None,
        anti_windup: bool = True,
    ) -> DiscreteController:
        """A law of plain settings (:mod:`amb_controller.mimo`) then the amplifiers of its
        outputs (``(gain [A/V], tau [s])`` each, eq. 9), realised and discretised together
        with sample time ``dt`` [s]: sensor voltages in, coil currents out."""
        return cls(discrete_law(settings, amplifiers, dt, method), n_axes, limit=limit,
                   anti_windup=anti_windup)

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
        """A bearing's own law: controller (eq. 11/12/13) then amplifier (eq. 9, gain
        [A/V], tau [s]), through :meth:`from_law` (one channel, unit matrices)."""
        if pid is None and tf is None:
            raise ValueError("controller: give pid, tf or both, got neither")
        settings = own_law("controller", 0, pid, tf)
        try:
            return cls.from_law(settings, [(amp_gain, amp_tau)], dt, n_axes, method=method,
                                limit=limit, anti_windup=anti_windup)
        except ValueError as exc:
            raise ValueError(str(exc).removeprefix("channels[0].").replace(
                "amplifier[0].", "amplifier.")) from exc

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
        """Current limit [A] of a SISO law (the smallest of a MIMO law's), None = unlimited."""
        lim = float(self._limits.min())
        return None if lim == math.inf else lim

    @property
    def state(self) -> np.ndarray:
        """Copy of the state ``x_k``, shape ``(n_states, n_axes)``."""
        return self._z[: self._n].copy()

    def reset(self) -> None:
        """Zero the state of every axis."""
        self._z[:] = 0.0

    def step(self, v: np.ndarray) -> np.ndarray:
        """Sensor voltages ``v`` [V] at sample k -> coil currents [A] to hold over
        ``[k, k+1)`` (shapes in the class docstring). The returned array is the caller's."""
        v = np.asarray(v, dtype=float)
        flat = v.shape == (self.n_axes,) and self.siso
        if not flat and v.shape != self._shape2:
            raise ValueError(f"v: expected shape {self._shape}, got {v.shape}")
        n, n_out, z, w = self._n, self._n_out, self._z, self._w
        z[n:] = v
        np.dot(self._M, z, out=w)
        u = w[:n_out] * self._gain
        # max of a few floats is cheaper in Python than a numpy reduction on a tiny array
        if max(map(abs, u.ravel().tolist())) <= self._lim:
            z[:n] = w[n_out:]
            return u[0] if flat else u
        lim = self._limits
        if self.anti_windup:
            # Clamping: hold the axes of a law with an output saturated and driven further
            # out (the other laws, and that law's other axes, update).
            np.subtract(w[n_out:], z[:n], out=self._dx)
            driven_out = (np.abs(u) > lim) & (np.sign(u) * (self._C @ self._dx) > 0)
            for rows, outs in self._groups:
                hold = driven_out[outs].any(axis=0)
                np.copyto(z[rows], w[n_out:][rows], where=~hold)
        else:
            z[:n] = w[n_out:]
        np.minimum(u, lim, out=u)
        np.maximum(u, -lim, out=u)
        return u[0] if flat else u


def combined(laws: list[DiscreteStateSpace], wiring: list[tuple[list[int], list[int]]],
             n_signals: int) -> tuple[DiscreteStateSpace, list[tuple[slice, list[int]]]]:
    """Several discrete laws as one system over ``n_signals`` inputs and outputs: law k
    reads the inputs ``wiring[k][0]`` and drives the outputs ``wiring[k][1]``; states law
    after law. Returns the system and its groups (:class:`DiscreteController`)."""
    A, B, C, D, groups = place_laws(laws, wiring, n_signals)
    dt, method = laws[0].dt, laws[0].method
    return DiscreteStateSpace(A, B, C, D, dt, method), groups


def _limits(limit, n_out: int, n_axes: int) -> np.ndarray:
    """Current limits [A] per output and axis, shape ``(n_out, n_axes)`` (inf = none), from
    None, one value, one per output, or one ``[per axis]`` sequence per output."""
    values = [limit] * n_out if limit is None or np.isscalar(limit) else list(limit)
    if len(values) != n_out:
        raise ValueError(f"limit: need one value per output ({n_out}), got {len(values)}")
    out = np.full((n_out, n_axes), math.inf)
    for j, value in enumerate(values):
        axes = [value] * n_axes if value is None or np.isscalar(value) else list(value)
        if len(axes) != n_axes:
            raise ValueError(f"limit[{j}]: need one value per axis ({n_axes}), got {len(axes)}")
        for a, v in enumerate(axes):
            if v is None:
                continue
            x = float(v)
            if not (math.isfinite(x) and x > 0):
                raise ValueError(f"limit: must be finite and > 0 [A] (None = no limit), got {x}")
            out[j, a] = x
    return out
