"""SISO transfer functions and continuous state-space systems (eq. 9-13, 22).

Polynomials are numpy coefficient arrays, highest power of ``s`` first, as in
``numpy.polyval``. Time in s, frequencies (``s``) in rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import numpy as np

__all__ = ["StateSpace", "TransferFunction"]


def _real_poly(coeffs, name: str) -> np.ndarray:
    """Coefficients as a 1-D real float array with exact leading zeros stripped."""
    arr = np.atleast_1d(np.asarray(coeffs))
    if arr.ndim != 1:
        raise ValueError(f"{name}: must be a 1-D list of coefficients, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name}: must have at least one coefficient, got none")
    if np.iscomplexobj(arr):
        if np.any(arr.imag != 0):
            raise ValueError(f"{name}: coefficients must be real, got {arr.tolist()}")
        arr = arr.real
    try:
        arr = arr.astype(float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: coefficients must be numbers, got {arr.tolist()}") from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: coefficients must be finite, got {arr.tolist()}")
    nz = np.flatnonzero(arr)
    if nz.size == 0:
        return np.zeros(1)
    return arr[nz[0] :].copy()


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class TransferFunction:
    """Real-coefficient SISO transfer function ``num(s) / den(s)``.

    On construction leading zero coefficients are stripped, ``den`` is scaled so
    that ``den[0] == 1`` and properness (deg num <= deg den) is checked
    (``ValueError`` otherwise). The arrays are read-only.
    """

    num: np.ndarray
    den: np.ndarray

    def __post_init__(self) -> None:
        num = _real_poly(self.num, "num")
        den = _real_poly(self.den, "den")
        if den[0] == 0.0:
            raise ValueError("den: the denominator polynomial is identically zero")
        m, n = _degree(num), den.size - 1
        if m > n:
            raise ValueError(
                f"transfer function is not proper: numerator degree m={m} exceeds "
                f"denominator degree n={n} (need m <= n)"
            )
        lead = den[0]
        object.__setattr__(self, "num", _frozen(num / lead))
        object.__setattr__(self, "den", _frozen(den / lead))

    # -- composition -------------------------------------------------------
    def __mul__(self, other: TransferFunction | float) -> TransferFunction:
        """Series connection ``self * other`` (SISO: order does not matter)."""
        if isinstance(other, TransferFunction):
            num = np.polymul(self.num, other.num)
            return TransferFunction(num, np.polymul(self.den, other.den))
        if isinstance(other, Real):
            return self.scaled(float(other))
        return NotImplemented

    def __rmul__(self, other: float) -> TransferFunction:
        if isinstance(other, Real):
            return self.scaled(float(other))
        return NotImplemented

    def __add__(self, other: TransferFunction | float) -> TransferFunction:
        """Parallel connection (sum of outputs, common input)."""
        if isinstance(other, Real):
            other = TransferFunction([float(other)], [1.0])
        if not isinstance(other, TransferFunction):
            return NotImplemented
        if np.array_equal(self.den, other.den):
            return TransferFunction(np.polyadd(self.num, other.num), self.den)
        num = np.polyadd(np.polymul(self.num, other.den), np.polymul(other.num, self.den))
        return TransferFunction(num, np.polymul(self.den, other.den))

    def __radd__(self, other: float) -> TransferFunction:
        return self.__add__(other)

    def scaled(self, k: float) -> TransferFunction:
        """The same transfer function with its gain multiplied by ``k``."""
        return TransferFunction(self.num * float(k), self.den)

    # -- evaluation --------------------------------------------------------
    def __call__(self, s: complex | np.ndarray) -> complex | np.ndarray:
        """Value at complex frequency ``s`` [rad/s]; vectorised over arrays of ``s``."""
        s_arr = np.asarray(s, dtype=complex)
        value = np.polyval(self.num, s_arr) / np.polyval(self.den, s_arr)
        if s_arr.ndim == 0:
            return complex(value)
        return value

    @property
    def order(self) -> int:
        """Number of poles (degree of the denominator)."""
        return self.den.size - 1

    @property
    def poles(self) -> np.ndarray:
        """Roots of the denominator [rad/s]."""
        return np.roots(self.den)

    @property
    def zeros(self) -> np.ndarray:
        """Roots of the numerator [rad/s]."""
        return np.roots(self.num)

    @property
    def dc_gain(self) -> float:
        """Limit of G(s) as s -> 0+; ``+-inf`` for a pole at 0 (not cancelled by a zero)."""
        num_nz = np.flatnonzero(self.num[::-1])
        if num_nz.size == 0:
            return 0.0
        den_nz = np.flatnonzero(self.den[::-1])
        j, k = int(num_nz[0]), int(den_nz[0])       # multiplicity of the zero / pole at s = 0
        ratio = self.num[-1 - j] / self.den[-1 - k]
        if j > k:
            return 0.0
        if j < k:
            return math.copysign(math.inf, ratio)
        return float(ratio)

    # -- realisation -------------------------------------------------------
    def to_state_space(self) -> StateSpace:
        """Controllable canonical (companion) realisation, as ``scipy.signal.tf2ss``.

        For ``G = (b0 s^n + ... + bn) / (s^n + a1 s^(n-1) + ... + an)``::

            A = [[-a1, -a2, ..., -an],      B = [1, 0, ..., 0]^T
                 [  1,   0, ...,   0],      C = [b1 - b0 a1, ..., bn - b0 an]
                 [      ...          ],      D = b0
                 [  0, ...,   1,   0]]

        Order 0 gives ``A`` (0x0), ``B`` (0x1), ``C`` (1x0), ``D`` (1x1).
        """
        n = self.order
        b = np.concatenate([np.zeros(n + 1 - self.num.size), self.num])
        a = self.den
        d = b[0]
        A = np.zeros((n, n))
        if n:
            A[0, :] = -a[1:]
            A[1:, :-1] = np.eye(n - 1)
        B = np.zeros((n, 1))
        if n:
            B[0, 0] = 1.0
        C = (b[1:] - d * a[1:]).reshape(1, n)
        D = np.array([[d]])
        return StateSpace(A, B, C, D)

    def __repr__(self) -> str:
        return f"TransferFunction(num={self.num.tolist()}, den={self.den.tolist()})"


def _degree(poly: np.ndarray) -> int:
    """Degree of a stripped polynomial (the zero polynomial counts as degree 0)."""
    return poly.size - 1


def _matrix(x, name: str) -> np.ndarray:
    arr = np.asarray(x)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        raise ValueError(f"{name}: must be a 2-D matrix, got shape {arr.shape}")
    dtype = complex if np.iscomplexobj(arr) else float
    arr = np.array(arr, dtype=dtype)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: entries must be finite")
    return _frozen(arr)


@dataclass(frozen=True, eq=False)
class StateSpace:
    """Continuous LTI system ``x' = A x + B u``, ``y = C x + D u`` (SISO or MIMO).

    Matrices are real in the controller; complex ones are accepted (the complex
    closed loop of the paper, eq. 20-23). The arrays are read-only copies.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def __post_init__(self) -> None:
        A, B, C, D = (_matrix(getattr(self, k), k) for k in "ABCD")
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f"A: must be square, got shape {A.shape}")
        if B.shape[0] != n:
            raise ValueError(f"B: must have {n} rows (one per state), got shape {B.shape}")
        if C.shape[1] != n:
            raise ValueError(f"C: must have {n} columns (one per state), got shape {C.shape}")
        if D.shape != (C.shape[0], B.shape[1]):
            raise ValueError(
                f"D: must have shape (outputs, inputs) = {(C.shape[0], B.shape[1])}, "
                f"got {D.shape}"
            )
        for k, v in zip("ABCD", (A, B, C, D), strict=True):
            object.__setattr__(self, k, v)

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` [rad/s]."""
        return np.linalg.eigvals(self.A) if self.n_states else np.zeros(0, dtype=complex)

    def series(self, other: StateSpace) -> StateSpace:
        """``self`` then ``other`` (other's input is self's output), like python-control
        ``series(self, other)``. States: self's first, then other's."""
        if other.n_inputs != self.n_outputs:
            raise ValueError(
                f"series: the second system has {other.n_inputs} inputs but the first "
                f"has {self.n_outputs} outputs"
            )
        n1, n2 = self.n_states, other.n_states
        A = np.block([[self.A, np.zeros((n1, n2))], [other.B @ self.C, other.A]])
        B = np.vstack([self.B, other.B @ self.D])
        C = np.hstack([other.D @ self.C, other.C])
        D = other.D @ self.D
        return StateSpace(A, B, C, D)

    def feedback(self, other: StateSpace, sign: int = -1) -> StateSpace:
        """Closed loop with ``self`` forward and ``other`` in the return path:
        ``u = r + sign * other(y)``, output ``y`` (python-control ``feedback``).
        States: self's first, then other's."""
        if sign not in (-1, 1):
            raise ValueError(f"feedback: sign must be -1 or +1, got {sign}")
        if other.n_inputs != self.n_outputs or other.n_outputs != self.n_inputs:
            raise ValueError(
                f"feedback: the return path must map {self.n_outputs} outputs to "
                f"{self.n_inputs} inputs, got {other.n_inputs} -> {other.n_outputs}"
            )
        n1, n2 = self.n_states, other.n_states
        p, m = self.n_outputs, self.n_inputs
        F = np.linalg.inv(np.eye(p) - sign * self.D @ other.D)
        Cy = F @ np.hstack([self.C, sign * self.D @ other.C])          # y = Cy x + Dy r
        Dy = F @ self.D
        Ce = np.hstack([np.zeros((m, n1)), sign * other.C]) + sign * other.D @ Cy
        De = np.eye(m) + sign * other.D @ Dy                               # e = Ce x + De r
        A = np.block([[self.A, np.zeros((n1, n2))], [np.zeros((n2, n1)), other.A]])
        A = A + np.vstack([self.B @ Ce, other.B @ Cy])
        B = np.vstack([self.B @ De, other.B @ Dy])
        return StateSpace(A, B, Cy, Dy)

    def frequency_response(self, s: complex | np.ndarray) -> np.ndarray:
        """``C (sI - A)^-1 B + D`` at complex frequency ``s`` [rad/s].

        Returns a complex array of shape ``np.shape(s) + (n_outputs, n_inputs)``
        (a SISO system at one ``s`` gives shape ``(1, 1)``).
        """
        s_arr = np.asarray(s, dtype=complex)
        flat = s_arr.reshape(-1)
        n, m, p = self.n_states, self.n_inputs, self.n_outputs
        if n == 0:
            G = np.broadcast_to(self.D.astype(complex), (flat.size, p, m)).copy()
        else:
            M = flat[:, None, None] * np.eye(n) - self.A
            X = np.linalg.solve(M, np.broadcast_to(self.B, (flat.size, n, m)))
            G = self.C @ X + self.D
        return G.reshape(s_arr.shape + (p, m))
