"""Is the loop a result came from stable? Eigenvalues of A_CL at each speed.

Every result of the package carries this verdict, so that nothing (a zone, a response
amplitude, a table) is read as if the loop were stable when it is not. The loop is
stable at a speed when every eigenvalue has Re s < 0 (decay -Re s > 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

from .closed_loop import ClosedLoop


@dataclass(frozen=True)
class LoopStability:
    """Per speed: the least decay rate and the eigenvalue that has it."""

    speeds: np.ndarray  # rad/s, (n,)
    least_damped: np.ndarray  # complex s [1/s] of the least-damped eigenvalue, (n,)

    @property
    def least_decay(self) -> np.ndarray:
        """min over the modes of -Re s [1/s] at each speed; > 0 is stable."""
        return -self.least_damped.real

    @property
    def stable(self) -> np.ndarray:
        """Per speed: every eigenvalue has Re s < 0."""
        return self.least_decay > 0


def loop_stability(loop: ClosedLoop, speeds) -> LoopStability:
    """Eigenvalues of ``loop.A(speed)`` at each of ``speeds`` [rad/s]."""
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    least = np.empty(speeds.size, dtype=complex)
    for i, w in enumerate(speeds):
        s = la.eigvals(loop.A(w), check_finite=False, overwrite_a=True)
        least[i] = s[np.argmax(s.real)]
    return LoopStability(speeds, least)


def verdict_word(stable) -> str:
    """"STABLE" when every entry of ``stable`` is true, else "UNSTABLE"."""
    return "STABLE" if bool(np.all(stable)) else "UNSTABLE"
