"""Campbell diagram, velocity eigen loci and root locus (eq. 24-25) on the exact closed loop."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from amb_model.machine import Machine

from . import arguments, export
from .closed_loop import closed_loop, with_gain
from .stability import growing
from .tracking import kind_at, mode_kinds, mode_order, track_modes
from .units import RPM_PER_RAD_S

#: A 1x crossing is a critical speed only if the mode's damping ratio there is below this.
#: API 684 calls a mode with amplification factor AF < 2.5 critically damped (no separation
#: margin needed); for one mode AF = 1/(2 zeta) near resonance, so AF 2.5 is zeta 0.2. The
#: well-damped controller modes of an AMB loop (zeta near 1) cross 1x but are not critical.
CRITICAL_DAMPING_RATIO = 0.2
#: An orbit whose backward share is within this of 1/2 is a straight line (no direction).
ORBIT_TIE = 1e-3


@dataclass(frozen=True)
class Campbell:
    """Eigenvalues tracked over spin speed.

    ``eigenvalues[i, j]``: mode ``j`` at ``speeds[i]`` [rad/s]; whirl ``Im s`` (positive =
    forward), decay ``-Re s`` (positive = stable).
    """

    speeds: np.ndarray  # rad/s, (n,)
    eigenvalues: np.ndarray  # complex s [1/s], (n, k)
    kind: tuple[str, ...]  # per column, e.g. "forward mechanical"
    controller_share: np.ndarray = field(repr=False)  # (n, k) participation in loop states
    machine_name: str = "machine"
    # (n, k): share of each mode's orbit that whirls backward, for a machine whose supports
    # differ in x and y (every whirl is then Im s > 0, the direction is in the orbit);
    # None for an isotropic machine (Im s < 0 is backward whirl)
    backward_share: np.ndarray | None = field(default=None, repr=False)

    @property
    def whirl(self) -> np.ndarray:
        """Whirl frequency Im s [rad/s]."""
        return self.eigenvalues.imag

    @property
    def whirl_hz(self) -> np.ndarray:
        """Whirl frequency Im s / 2 pi [Hz]."""
        return self.eigenvalues.imag / (2 * np.pi)

    @property
    def decay(self) -> np.ndarray:
        """Decay rate -Re s [1/s]; positive is stable."""
        return -self.eigenvalues.real

    @property
    def damping_ratio(self) -> np.ndarray:
        """-Re s / |s| [-]."""
        return -self.eigenvalues.real / np.maximum(np.abs(self.eigenvalues), 1e-300)

    @property
    def stable(self) -> np.ndarray:
        """Per speed: no eigenvalue grows (decay >= 0 up to round-off,
        :func:`amb_analysis.stability.growing`)."""
        return ~np.any(growing(self.eigenvalues), axis=1)

    @property
    def least_decay(self) -> np.ndarray:
        """Per speed: the smallest decay rate -Re s over the modes [1/s]; > 0 is stable."""
        return self.decay.min(axis=1)

    @property
    def least_damped_mode(self) -> int:
        """Mode (column) with the smallest decay rate anywhere in the sweep."""
        return int(np.unravel_index(np.argmin(self.decay), self.decay.shape)[1])

    @property
    def unstable_modes(self) -> list[int]:
        """Modes (columns) that grow at some speed of the sweep."""
        return [int(j) for j in np.flatnonzero(np.any(growing(self.eigenvalues), axis=0))]

    def orbit_direction(self) -> np.ndarray | None:
        """(n, k) with anisotropic supports: +1 where a mode's orbit runs forward, -1
        backward, 0 where it is a straight line (forward and backward parts equal within
        0.1 %, e.g. at rest); None for an isotropic machine."""
        if self.backward_share is None:
            return None
        b = self.backward_share
        return np.where(b < 0.5 - ORBIT_TIE, 1, np.where(b > 0.5 + ORBIT_TIE, -1, 0))

    def kind_at(self, i: int, j: int) -> str:
        """Kind of mode ``j`` at ``speeds[i]``: "real ..." where it does not oscillate;
        with anisotropic supports, forward or backward by the orbit there (the mode's own
        kind where the orbit is a straight line)."""
        kind = self.kind[j]
        direction = self.orbit_direction()
        if direction is not None and not kind.startswith("real") and direction[i, j] != 0:
            word = "forward" if direction[i, j] > 0 else "backward"
            kind = f"{word} {kind.split(' ', 1)[-1]}"
        return kind_at(kind, complex(self.eigenvalues[i, j]))

    def _crossings(self) -> list[tuple[float, int]]:
        """(speed, column) where a line with Im s > 0 meets Im s = Omega: a sign change of
        Im s - Omega between sweep points (interpolated), or an exact hit at a point.
        With anisotropic supports every whirl is Im s > 0 and every such crossing counts,
        a backward-whirling orbit's too: its orbit is an ellipse, so the unbalance
        excites it as well (the split pair of a Jeffcott rotor has two critical speeds).
        Whirl below 1e-5 of the top sweep speed counts as none: the round-off whirl of a
        free rotor's rigid-body eigenvalues is no critical speed."""
        out = []
        tiny = 1e-5 * max(np.abs(self.speeds).max(), 1e-9)
        W, w = self.speeds, self.whirl
        for j in range(w.shape[1]):
            f = w[:, j] - W
            f[np.abs(f) <= tiny] = 0.0
            for i in range(f.size - 1):
                if f[i] * f[i + 1] < 0:
                    t = f[i] / (f[i] - f[i + 1])
                elif f[i + 1] == 0 and (i + 2 == f.size or f[i] * f[i + 2] < 0):
                    t = 1.0  # an exact hit at point i + 1, counted once
                else:
                    continue
                speed = W[i] + t * (W[i + 1] - W[i])
                if w[i, j] + t * (w[i + 1, j] - w[i, j]) > tiny:
                    out.append((float(speed), j))
        return sorted(out)

    def crossings(self) -> list[dict[str, Any]]:
        """Every meeting of a forward-whirl line with Im s = Omega: speed [rad/s] and rpm,
        mode, decay [1/s] and damping ratio there (interpolated), and ``critical``: damping
        ratio below :data:`CRITICAL_DAMPING_RATIO` (API 684: a heavily damped mode is not
        a critical speed)."""
        rows = []
        for speed, j in self._crossings():
            s = complex(np.interp(speed, self.speeds, self.eigenvalues[:, j].real),
                        np.interp(speed, self.speeds, self.eigenvalues[:, j].imag))
            zeta = -s.real / max(abs(s), 1e-300)
            rows.append({"speed": speed, "speed_rpm": speed * RPM_PER_RAD_S, "mode": j,
                         "kind": self.kind[j], "decay": -s.real, "damping_ratio": zeta,
                         "critical": bool(zeta < CRITICAL_DAMPING_RATIO)})
        return rows

    @property
    def critical_speeds(self) -> np.ndarray:
        """Speeds [rad/s] where a forward-whirl line of a mode with damping ratio below
        :data:`CRITICAL_DAMPING_RATIO` meets Im s = Omega (interpolated)."""
        return np.array([r["speed"] for r in self.crossings() if r["critical"]])

    @property
    def critical_speed_modes(self) -> np.ndarray:
        """Mode (column) behind each of :attr:`critical_speeds`."""
        return np.array([r["mode"] for r in self.crossings() if r["critical"]], dtype=int)

    @property
    def critical_speed_damping(self) -> np.ndarray:
        """Damping ratio of the mode at each of :attr:`critical_speeds` [-]."""
        return np.array([r["damping_ratio"] for r in self.crossings() if r["critical"]])

    def mode_table(self, at: int = 0) -> list[dict[str, Any]]:
        """One row per mode at ``speeds[at]``: frequency, decay, damping, kind (``real``
        where the eigenvalue does not oscillate at that speed)."""
        s = self.eigenvalues[at]
        return [
            {
                "mode": int(j),
                "kind": self.kind_at(at, j),
                "whirl_hz": float(s[j].imag / (2 * np.pi)),
                "whirl_rpm": float(s[j].imag * RPM_PER_RAD_S),
                "decay": float(-s[j].real),
                "damping_ratio": float(self.damping_ratio[at, j]),
            }
            for j in mode_order(s)
        ]

    def summary(self) -> dict[str, Any]:
        j = self.least_damped_mode
        i = int(np.argmin(self.decay[:, j]))
        return {
            "machine": self.machine_name,
            "stable_everywhere": bool(np.all(self.stable)),
            "stable": self.stable.tolist(),
            "min_decay": float(self.decay.min()),
            "least_damped": {"mode": j, "kind": self.kind[j], "decay": float(self.decay[i, j]),
                             "speed_rpm": float(self.speeds[i] * RPM_PER_RAD_S),
                             "whirl_hz": float(self.whirl_hz[i, j])},
            "unstable_modes": self.unstable_modes,
            "speeds_rpm": [float(self.speeds[0] * RPM_PER_RAD_S),
                           float(self.speeds[-1] * RPM_PER_RAD_S)],
            "n_modes": int(self.eigenvalues.shape[1]),
            "critical_damping_ratio": CRITICAL_DAMPING_RATIO,
            "critical_speeds_rpm": (self.critical_speeds * RPM_PER_RAD_S).tolist(),
            "critical_speed_modes": self.critical_speed_modes.tolist(),
            "crossings": [{k: v for k, v in r.items() if k != "speed"}
                          for r in self.crossings()],
        }

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {
            **self.summary(),
            "speeds": self.speeds,
            "kind": list(self.kind),
            "eigenvalues": self.eigenvalues,
            "controller_share": self.controller_share,
        })

    def to_csv(self, path: str | Path) -> Path:
        header, cols = export.complex_columns("s", self.eigenvalues)
        return export.write_csv(path, ["speed_rad_s", "speed_rpm", *header],
                                [self.speeds, self.speeds * RPM_PER_RAD_S, *cols])

    def log_to(self, recording=None) -> None:
        """Log whirl and decay per mode on a ``spin_speed_rpm`` timeline (rerun)."""
        from .rerun_views import log_campbell

        log_campbell(self, recording)

    def plot(self, path: str | Path, max_whirl_hz: float | None = None) -> Path:
        """PNG: Campbell diagram with the 1x line and critical speeds, and decay rates."""
        from .figures import plot_campbell

        return plot_campbell(self, path, max_whirl_hz=max_whirl_hz)


@dataclass(frozen=True)
class EigenLoci(Campbell):
    """Velocity eigen loci: the Campbell data plotted as Im s against Re s."""

    def log_to(self, recording=None) -> None:
        from .rerun_views import log_eigen_loci

        log_eigen_loci(self, recording)

    def plot(self, path: str | Path, max_whirl_hz: float | None = None) -> Path:
        from .figures import plot_eigen_loci

        return plot_eigen_loci(self, path, max_whirl_hz=max_whirl_hz)


@dataclass(frozen=True)
class RootLocus:
    """Closed-loop eigenvalues at fixed speed against an overall loop-gain factor."""

    gains: np.ndarray  # (n,)
    eigenvalues: np.ndarray  # (n, k), columns tracked along the gain
    kind: tuple[str, ...]
    speed: float  # rad/s
    machine_name: str = "machine"
    # (n, k) with anisotropic supports: the backward share of each mode's orbit (every
    # whirl is then Im s > 0); None for an isotropic machine
    backward_share: np.ndarray | None = field(default=None, repr=False)

    @property
    def max_real(self) -> np.ndarray:
        """Largest Re s at each gain [1/s]."""
        return self.eigenvalues.real.max(axis=1)

    @property
    def stable(self) -> np.ndarray:
        """Per gain factor: no eigenvalue grows (:func:`amb_analysis.stability.growing`)."""
        return ~np.any(growing(self.eigenvalues), axis=1)

    @property
    def stable_at_unity(self) -> bool | None:
        """The nominal loop (gain 1) stable? ``None`` when 1 is outside the gain range."""
        if not self.gains[0] <= 1.0 <= self.gains[-1]:
            return None
        i = int(np.argmin(np.abs(self.gains - 1.0)))
        if np.isclose(self.gains[i], 1.0, rtol=1e-9):
            return bool(self.stable[i])
        return bool(np.interp(1.0, self.gains, self.max_real) < 0)

    def stability_limits(self) -> np.ndarray:
        """Gain factors where the loop changes between stable and unstable (interpolated)."""
        f = self.max_real
        out = []
        for i in np.flatnonzero(np.sign(f[:-1]) != np.sign(f[1:])):
            t = f[i] / (f[i] - f[i + 1])
            out.append(self.gains[i] + t * (self.gains[i + 1] - self.gains[i]))
        return np.array(out)

    def summary(self) -> dict[str, Any]:
        return {
            "machine": self.machine_name,
            "stable_at_unity": self.stable_at_unity,
            "stable": self.stable.tolist(),
            "speed_rpm": self.speed * RPM_PER_RAD_S,
            "gains": [float(self.gains[0]), float(self.gains[-1])],
            "stability_limits": self.stability_limits().tolist(),
        }

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {**self.summary(), "gain_values": self.gains,
                                        "kind": list(self.kind), "eigenvalues": self.eigenvalues})

    def to_csv(self, path: str | Path) -> Path:
        header, cols = export.complex_columns("s", self.eigenvalues)
        return export.write_csv(path, ["gain", *header], [self.gains, *cols])

    def log_to(self, recording=None) -> None:
        from .rerun_views import log_root_locus

        log_root_locus(self, recording)

    def plot(self, path: str | Path) -> Path:
        from .figures import plot_root_locus

        return plot_root_locus(self, path)


def _sweep(machine: Machine, speeds, progress=None, workers: int | None = None):
    speeds = arguments.sweep("speeds", speeds, ascending=True)
    loop = closed_loop(machine, anisotropic=True)
    if loop.A_conj is not None:
        return _anisotropic_sweep(loop, speeds, progress, workers)
    modes = track_modes(loop.A0, loop.A1, speeds, loop.controller_states,
                        n_velocity=loop.plant.n_modes, scaling=loop.scaling,
                        progress=progress, workers=_workers(workers))
    order = mode_order(modes.eigenvalues[0])  # mode numbers: see tracking.mode_order
    eig, share = modes.eigenvalues[:, order], modes.controller_share[:, order]
    return speeds, eig, share, mode_kinds(eig, share), None


def _anisotropic_sweep(loop, speeds: np.ndarray, progress, workers):
    """Supports that differ in x and y: :func:`_track_doubled` over spin speed."""
    eig, share, kinds, back = _track_doubled(loop, loop.A0, loop.A1, speeds, progress, workers)
    return speeds, eig, share, kinds, back


def _track_doubled(loop, A0: np.ndarray, A1: np.ndarray, params: np.ndarray, progress,
                   workers, A_conj0: np.ndarray | None = None,
                   A_conj1: np.ndarray | None = None):
    """The modes of ``[zeta, conj(zeta)]`` for ``A0 + p A1`` with ``A_conj0 + p A_conj1``
    (default the loop's own ``A_conj``, which does not depend on speed), tracked over
    ``params`` with the states
    reordered (modal velocities of both halves, then the displacements of both, then the
    loop states of both), so the correlation sees the whole orbit. Every oscillating mode
    appears there twice, as ``s`` and ``conj(s)``; the column with ``Im s > 0`` is kept,
    its whirl direction read from its orbit (backward share), and every non-oscillating
    column is kept. A column is forward or backward by the majority of its points;
    ``kind_at`` gives the direction at each point. Returns (eigenvalues, controller share,
    kinds, backward share), columns numbered by :func:`mode_order` at the first point."""
    n, nv = loop.n_states, loop.plant.n_modes
    Z = np.zeros((n, n), dtype=complex)
    Ac0 = loop.A_conj if A_conj0 is None else A_conj0
    Ac1 = Z if A_conj1 is None else A_conj1
    D0 = np.block([[A0, Ac0], [Ac0.conj(), A0.conj()]])
    D1 = np.block([[A1, Ac1], [Ac1.conj(), A1.conj()]])
    half = np.arange(n)
    order = np.concatenate([half[:nv], n + half[:nv], half[nv:2 * nv], n + half[nv:2 * nv],
                            half[2 * nv:], n + half[2 * nv:]])
    D0, D1 = D0[np.ix_(order, order)], D1[np.ix_(order, order)]
    scaling = np.concatenate([loop.scaling, loop.scaling])[order]
    modes = track_modes(D0, D1, params, slice(4 * nv, 2 * n), n_velocity=2 * nv,
                        scaling=scaling, progress=progress, workers=_workers(workers),
                        halves=(slice(2 * nv, 3 * nv), slice(3 * nv, 4 * nv)))
    s = modes.eigenvalues
    tiny = 1e-3 * np.maximum(np.median(np.abs(s), axis=0), 1e-12)
    keep = np.flatnonzero((np.median(s.imag, axis=0) > tiny)
                          | (np.abs(np.median(s.imag, axis=0)) <= tiny))
    eig, share = s[:, keep], modes.controller_share[:, keep]
    back = modes.backward_share[:, keep]
    first = mode_order(eig[0])
    eig, share, back = eig[:, first], share[:, first], back[:, first]
    kinds = []
    for j, kind in enumerate(mode_kinds(eig, share)):
        if not kind.startswith("real"):
            backward = np.sum(back[:, j] > 0.5 + ORBIT_TIE) > np.sum(back[:, j] < 0.5 - ORBIT_TIE)
            kind = f"{'backward' if backward else 'forward'} {kind.split(' ', 1)[-1]}"
        kinds.append(kind)
    return eig, share, tuple(kinds), back


def _workers(workers: int | None) -> int | None:
    return None if workers is None else arguments.count("workers", workers, minimum=1)


def campbell(machine: Machine, speeds, progress=None, workers: int | None = None) -> Campbell:
    """Campbell diagram of the closed loop over ``speeds`` [rad/s] (sorted ascending).

    The eigenproblems are solved in batches (stacked LAPACK calls) over ``workers``
    threads (default: every core this process may use; 1 = this thread only)."""
    speeds, eig, share, kinds, back = _sweep(machine, speeds, progress, workers)
    return Campbell(speeds, eig, kinds, share, machine.name, back)


def eigen_loci(machine: Machine, speeds, progress=None, workers: int | None = None) -> EigenLoci:
    """Velocity eigen loci over ``speeds`` [rad/s]: Campbell data for Im s vs Re s plots."""
    speeds, eig, share, kinds, back = _sweep(machine, speeds, progress, workers)
    return EigenLoci(speeds, eig, kinds, share, machine.name, back)


def root_locus(machine: Machine, speed: float, gains, progress=None,
               workers: int | None = None) -> RootLocus:
    """Closed-loop eigenvalues at ``speed`` [rad/s] with every controller output scaled by
    each factor of ``gains``. A_CL is affine in the factor, so modes are tracked along it."""
    gains = arguments.sweep("gains", gains, ascending=True)
    speed = arguments.value("speed", speed)
    one = closed_loop(machine, gain=1.0, anisotropic=True)
    zero = with_gain(one, 0.0)
    base = zero.A(speed)
    if one.A_conj is not None:  # supports or actuators that differ in x and y
        # an actuator's ki_minus puts the loop gain into A_conj too: affine in the factor
        eig, _, kinds, back = _track_doubled(one, base, one.A(speed) - base, gains, progress,
                                             workers, zero.A_conj, one.A_conj - zero.A_conj)
        order = mode_order(_at_unity(gains, eig))
        return RootLocus(gains, eig[:, order], tuple(kinds[j] for j in order), float(speed),
                         machine.name, back[:, order])
    modes = track_modes(base, one.A(speed) - base, gains, one.controller_states,
                        n_velocity=one.plant.n_modes, scaling=one.scaling, progress=progress,
                        workers=_workers(workers))
    # number the modes at unity gain (the nominal loop), as the Campbell diagram does
    order = mode_order(_at_unity(gains, modes.eigenvalues))
    eig, share = modes.eigenvalues[:, order], modes.controller_share[:, order]
    return RootLocus(gains, eig, mode_kinds(eig, share), float(speed), machine.name)


def _at_unity(gains: np.ndarray, eigenvalues: np.ndarray) -> np.ndarray:
    """Each tracked mode at gain factor 1 (clipped to the range), interpolated."""
    g1 = float(np.clip(1.0, gains[0], gains[-1]))
    return np.array([np.interp(g1, gains, c.real) + 1j * np.interp(g1, gains, c.imag)
                     for c in eigenvalues.T])
