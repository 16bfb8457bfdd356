"""Is the loop a result came from stable? Eigenvalues of A_CL at each speed.

Every result of the package carries this verdict, so that nothing (a zone, a response
amplitude, a table) is read as if the loop were stable when it is not. The loop is
stable at a speed when no eigenvalue grows: ``Re s <= MARGINAL |s|`` for every one. An
undamped mode (a model without material or rotating damping keeps its high bending modes
undamped) has Re s = 0 up to round-off, about 1e-14 of |s| in double precision: that is
marginal, not unstable, and counts as stable here; a real instability (the paper motor's
-0.098 1/s at |s| = 1.1e4 1/s is 9e-6 of |s|) is far above the threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

from .closed_loop import ClosedLoop

#: Re s above this fraction of |s| (and of 1 1/s) is growth; below it, round-off.
MARGINAL = 1e-10


def growing(s) -> np.ndarray:
    """Elementwise: the eigenvalue grows (Re s > MARGINAL max(|s|, 1 1/s))."""
    s = np.asarray(s)
    return s.real > MARGINAL * np.maximum(np.abs(s), 1.0)


@dataclass(frozen=True)
class LoopStability:
    """Per speed: the least decay rate and the eigenvalue that has it."""

    speeds: np.ndarray  # rad/s, (n,)
    least_damped: np.ndarray  # complex s [1/s] of the least-damped eigenvalue, (n,)
    stable: np.ndarray  # (n,) bool: no eigenvalue grows (see :func:`growing`)

    @property
    def least_decay(self) -> np.ndarray:
        """min over the modes of -Re s [1/s] at each speed; > 0 is stable."""
        return -self.least_damped.real


def loop_stability(loop: ClosedLoop, speeds) -> LoopStability:
    """Eigenvalues of the loop at each of ``speeds`` [rad/s] (``loop.real_A``: the real
    system's, anisotropic supports included)."""
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    least = np.empty(speeds.size, dtype=complex)
    stable = np.empty(speeds.size, dtype=bool)
    for i, w in enumerate(speeds):
        s = la.eigvals(loop.real_A(w), check_finite=False, overwrite_a=True)
        least[i] = s[np.argmax(s.real)]
        stable[i] = not np.any(growing(s))
    return LoopStability(speeds, least, stable)


def verdict_word(stable) -> str:
    """"STABLE" when every entry of ``stable`` is true, else "UNSTABLE"."""
    return "STABLE" if bool(np.all(stable)) else "UNSTABLE"
