"""Start-up verdict of the sampled loop a node is about to run: is the machine's own
controller stable at this sample period (with this input delay), which mode is the least
damped (or growing), and the largest stable period found by bisection over dt.

The model and controller nodes call :func:`loop_verdict` at start (the controller refuses
an unstable law unless told otherwise, the model warns). It is the eigenvalue problem of
:class:`amb_analysis.sampled_loop.SampledLoop`, the very discrete laws and plant step the
nodes run. No ROS here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from amb_model.machine import Machine

from . import arguments
from .sampled_loop import SampledLoop

__all__ = ["LoopVerdict", "loop_verdict", "largest_stable_dt", "least_damped"]


@dataclass(frozen=True)
class LoopVerdict:
    """The sampled loop at one period. ``growth`` [1/s] is ``max Re s`` over the loop's
    eigenvalues ``s = ln(z)/dt`` (> 0: that mode grows, the loop is unstable);
    ``mode_hz`` its frequency ``|Im s| / 2 pi`` [Hz]; ``largest_stable_dt`` [s] the
    largest stable period the bisection found (None: none found, or not searched)."""

    dt: float
    delay_steps: int
    speed: float  # rad/s
    method: str
    stable: bool
    growth: float
    mode_hz: float
    largest_stable_dt: float | None
    searched: bool

    def sentence(self) -> str:
        """One line for a log or a diagnostic."""
        at = (f"dt {self.dt:.6g} s, input delay {self.delay_steps}, "
              f"{self.speed * 60 / (2 * math.pi):.0f} rpm, {self.method}")
        mode = f"{self.mode_hz:.1f} Hz mode, growth rate {self.growth:.4g} 1/s"
        if self.stable:
            text = f"sampled loop stable at {at} (least damped: {mode})"
        else:
            text = f"sampled loop UNSTABLE at {at}: {mode}"
        if self.searched:
            text += (f"; largest stable dt found {self.largest_stable_dt:.3g} s"
                     if self.largest_stable_dt is not None else "; no stable dt found")
        return text


def least_damped(loop: SampledLoop, speed: float) -> tuple[float, float]:
    """(growth rate max Re s [1/s], its frequency [Hz]) of the loop at ``speed`` [rad/s]."""
    s = loop.eigenvalues(speed)
    s = s[np.isfinite(s)]
    j = int(np.argmax(s.real))
    return float(s[j].real), float(abs(s[j].imag) / (2 * math.pi))


def _stable(machine: Machine, dt: float, delay_steps: int, method: str, speed: float) -> bool:
    return least_damped(SampledLoop(machine, dt, delay_steps, method), speed)[0] < 0


def largest_stable_dt(machine: Machine, dt: float, delay_steps: int = 0,
                      method: str = "tustin", speed: float = 0.0, rel_tol: float = 0.01,
                      max_doublings: int = 12) -> float | None:
    """Largest stable sample period near ``dt`` [s] by bisection (geometric, to
    ``rel_tol``): from ``dt`` halve until stable (or double until unstable), then bisect
    the bracket. Returns the stable end of the final bracket, None when no stable period
    turned up within ``max_doublings`` halvings; ``2**max_doublings dt`` when every
    doubling stayed stable. Stability is taken as monotone in dt within the bracket."""
    dt = arguments.value("dt", dt)
    if not dt > 0:
        raise ValueError(f"dt: must be > 0 s, got {dt}")

    def ok(h: float) -> bool:
        return _stable(machine, h, delay_steps, method, speed)

    if ok(dt):
        lo, hi = dt, None
        for _ in range(max_doublings):
            if not ok(2 * lo):
                hi = 2 * lo
                break
            lo *= 2
        if hi is None:
            return lo
    else:
        lo, hi = None, dt
        for _ in range(max_doublings):
            if ok(hi / 2):
                lo = hi / 2
                break
            hi /= 2
        if lo is None:
            return None
    while hi / lo > 1 + rel_tol:
        mid = math.sqrt(lo * hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def loop_verdict(machine: Machine, dt: float, delay_steps: int = 0, method: str = "tustin",
                 speed: float = 0.0, search: bool = True) -> LoopVerdict:
    """Verdict of the machine's own sampled loop at ``dt`` [s], ``delay_steps`` samples
    of input delay, spin ``speed`` [rad/s]; ``search`` also bisects for the largest stable
    dt (a few dozen small eigenvalue problems)."""
    dt = arguments.value("dt", dt)
    if not dt > 0:
        raise ValueError(f"dt: must be > 0 s, got {dt}")
    if not machine.magnetic_bearings:
        raise ValueError("machine: no magnetic bearings, no sampled loop to check")
    growth, hz = least_damped(SampledLoop(machine, dt, delay_steps, method), speed)
    best = largest_stable_dt(machine, dt, delay_steps, method, speed) if search else None
    return LoopVerdict(dt=dt, delay_steps=int(delay_steps), speed=float(speed), method=method,
                       stable=growth < 0, growth=growth, mode_hz=hz, largest_stable_dt=best,
                       searched=search)
