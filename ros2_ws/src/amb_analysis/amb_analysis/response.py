"""Steady-state responses of the closed loop to unbalance and static forces (eq. 26)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as la

from amb_model.machine import Machine, MachineError

from . import arguments, export, modal_response
from .closed_loop import closed_loop
from .conditioning import sweep_warnings
from .stability import loop_stability
from .units import RPM_PER_RAD_S


def _stable(flags) -> np.ndarray:
    if flags is None:
        raise ValueError("this result was built without its loop's stability")
    return np.asarray(flags, dtype=bool)


def _major(forward: np.ndarray, backward: np.ndarray) -> np.ndarray:
    """Major semi-axis ``|Z+| + |Z-|`` of the orbit ``Z+ e^{jwt} + Z- e^{-jwt}`` [m]."""
    return np.abs(forward) + np.abs(backward)


@dataclass(frozen=True)
class UnbalanceResponse:
    """Complex amplitudes of ``z = Z+ e^{j Omega t} + Z- e^{-j Omega t}`` against spin
    speed (``displacement`` is ``Z+``; ``Z-`` is zero unless supports, actuators or laws
    differ in x and y).

    ``amplitude`` is the major semi-axis of the orbit, ``|Z+| + |Z-|``: the largest 0-peak
    excursion in any direction (for a circular orbit its radius, the amplitude of x and of
    y; peak-to-peak is twice it). An amplitude at a speed where the loop is unstable
    (``stable[i]`` false) is the formal steady state, which the machine never reaches.
    """

    speeds: np.ndarray  # rad/s, (n,)
    nodes: tuple[int, ...]
    displacement: np.ndarray  # m, (n, len(nodes)) complex
    sensor_displacement: np.ndarray  # m, (n, n_bearings) complex, at each bearing's sensor
    current: np.ndarray  # A, (n, n_bearings) complex control current amplitude
    bearings: tuple[str, ...]
    machine_name: str = "machine"
    least_damped: np.ndarray = field(default=None, repr=False)  # complex s per speed [1/s]
    clearances: tuple[float | None, ...] = ()  # m, auxiliary-bearing clearance per bearing
    loop_stable: np.ndarray = field(default=None, repr=False)  # bool per speed
    # Z- of each output [m, m, A]; not given (an isotropic machine): zeros, circular orbits
    backward: np.ndarray = field(default=None, repr=False)
    sensor_backward: np.ndarray = field(default=None, repr=False)
    current_backward: np.ndarray = field(default=None, repr=False)
    elliptical: bool = field(init=False, repr=False)  # Z- given: the machine differs in x and y

    def __post_init__(self) -> None:
        self_set = object.__setattr__  # frozen: fill the defaults once
        self_set(self, "elliptical", self.backward is not None)
        for name, like in (("backward", self.displacement),
                           ("sensor_backward", self.sensor_displacement),
                           ("current_backward", self.current)):
            if getattr(self, name) is None:
                self_set(self, name, np.zeros_like(like))

    @property
    def stable(self) -> np.ndarray:
        """Per speed: the closed loop is stable (no eigenvalue grows,
        :func:`amb_analysis.stability.growing`)."""
        return _stable(self.loop_stable)

    @property
    def forward(self) -> np.ndarray:
        """``Z+`` [m]: the forward-whirling part of the orbit (``displacement``)."""
        return self.displacement

    @property
    def major_semi_axis(self) -> np.ndarray:
        """``|Z+| + |Z-|`` [m], the orbit ellipse's major semi-axis."""
        return _major(self.displacement, self.backward)

    @property
    def minor_semi_axis(self) -> np.ndarray:
        """``| |Z+| - |Z-| |`` [m], the minor semi-axis (0: a straight-line orbit)."""
        return np.abs(np.abs(self.displacement) - np.abs(self.backward))

    @property
    def forward_whirl(self) -> np.ndarray:
        """Per speed and node: the orbit is run forward (``|Z+| >= |Z-|``)."""
        return np.abs(self.displacement) >= np.abs(self.backward)

    @property
    def sensor_amplitude(self) -> np.ndarray:
        """Major semi-axis of the orbit at each bearing's sensor [m]."""
        return _major(self.sensor_displacement, self.sensor_backward)

    @property
    def current_amplitude(self) -> np.ndarray:
        """Major semi-axis of each bearing's current orbit ``(i_x, i_y)`` [A]: the largest
        0-peak current in any direction (at least the larger of the x and y amplitudes)."""
        return _major(self.current, self.current_backward)

    @property
    def least_decay(self) -> np.ndarray:
        """Per speed: the least decay rate -Re s of the loop [1/s]."""
        return -np.real(self.least_damped)

    @property
    def amplitude(self) -> np.ndarray:
        """0-peak [m]: the orbit's major semi-axis at each node (the radius of a circular
        orbit)."""
        return self.major_semi_axis

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of Z relative to the unbalance force's reference [deg], unwrapped along
        the speed sweep (a lag grows negative through each resonance)."""
        return np.degrees(np.unwrap(np.angle(self.displacement), axis=0))

    def peaks(self) -> list[dict[str, float]]:
        """Largest amplitude at each node and the speed where it occurs."""
        out = []
        for j, node in enumerate(self.nodes):
            i = int(np.argmax(self.amplitude[:, j]))
            out.append({"node": node, "amplitude_m": float(self.amplitude[i, j]),
                        "speed_rpm": float(self.speeds[i] * RPM_PER_RAD_S)})
        return out

    def summary(self) -> dict[str, Any]:
        return {"machine": self.machine_name, "stable_everywhere": bool(np.all(self.stable)),
                "stable": self.stable.tolist(), "least_decay": self.least_decay.tolist(),
                "amplitude": ("0-peak (major semi-axis of the orbit) [m]" if self.elliptical
                              else "0-peak (orbit radius) [m]"),
                "peaks": self.peaks(),
                "max_current_A": (float(self.current_amplitude.max()) if self.current.size
                                  else 0.0)}

    def to_json(self, path: str | Path) -> Path:
        extra = {} if not self.elliptical else {
            "backward": self.backward, "major_semi_axis": self.major_semi_axis,
            "minor_semi_axis": self.minor_semi_axis, "current_backward": self.current_backward}
        return export.write_json(path, {**self.summary(), "speeds": self.speeds,
                                        "nodes": list(self.nodes),
                                        "displacement": self.displacement,
                                        "bearings": list(self.bearings), "current": self.current,
                                        **extra})

    def to_csv(self, path: str | Path) -> Path:
        header, cols = [], []
        for j, node in enumerate(self.nodes):
            z = self.displacement[:, j]
            header += [f"node{node}_amp_m", f"node{node}_phase_rad"]
            cols += [self.amplitude[:, j], np.angle(z)]
            if self.elliptical:
                header += [f"node{node}_minor_m", f"node{node}_backward_phase_rad"]
                cols += [self.minor_semi_axis[:, j], np.angle(self.backward[:, j])]
        return export.write_csv(path, ["speed_rad_s", "speed_rpm", "stable", *header],
                                [self.speeds, self.speeds * RPM_PER_RAD_S,
                                 self.stable.astype(float), *cols])

    def log_to(self, recording=None) -> None:
        from .rerun_views import log_unbalance_response

        log_unbalance_response(self, recording)

    def plot(self, path: str | Path, critical_speeds_rpm=None) -> Path:
        """PNG: 0-peak amplitude with each bearing's clearance, phase, control current."""
        from .figures import plot_unbalance_response

        return plot_unbalance_response(self, path, critical_speeds_rpm=critical_speeds_rpm)


@dataclass(frozen=True)
class StaticResponse:
    """Static deflection under the machine's static loads (and gravity) at one speed."""

    speed: float  # rad/s
    positions: np.ndarray  # m, axial position of every rotor node
    displacement: np.ndarray  # m, complex x + j y at every rotor node
    sensor_displacement: np.ndarray  # m, complex at each bearing's sensor
    current: np.ndarray  # A, complex static control current of each bearing
    bearings: tuple[str, ...]
    machine_name: str = "machine"
    least_damped: complex | None = None  # s [1/s] of the loop's least-damped eigenvalue
    loop_stable: bool | None = None

    @property
    def stable(self) -> bool:
        """The closed loop is stable at this speed (a static deflection of an unstable
        loop is the formal equilibrium, never reached)."""
        return bool(_stable(self.loop_stable))

    def summary(self) -> dict[str, Any]:
        return {
            "machine": self.machine_name,
            "stable": self.stable,
            "least_decay": float(-np.real(self.least_damped)),
            "speed_rpm": self.speed * RPM_PER_RAD_S,
            "max_displacement_m": float(np.abs(self.displacement).max()),
            "sensor_displacement_m": {b: abs(complex(z)) for b, z in
                                      zip(self.bearings, self.sensor_displacement, strict=True)},
            "current_A": {b: complex(i) for b, i in zip(self.bearings, self.current, strict=True)},
        }

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {**self.summary(), "positions": self.positions,
                                        "displacement": self.displacement})

    def to_csv(self, path: str | Path) -> Path:
        z = self.displacement
        return export.write_csv(path, ["node", "z_m", "x_m", "y_m"],
                                [np.arange(z.size), self.positions, z.real, z.imag])

    def log_to(self, recording=None) -> None:
        from .rerun_views import log_static_response

        log_static_response(self, recording)

    def plot(self, path: str | Path) -> Path:
        from .figures import plot_static_response

        return plot_static_response(self, path)


def _nodes(machine: Machine, nodes) -> tuple[int, ...]:
    if nodes is None:
        return tuple(range(machine.n_nodes))
    out = tuple(arguments.count("nodes", n) for n in np.atleast_1d(nodes).tolist())
    for n in out:
        if not 0 <= n < machine.n_nodes:
            raise ValueError(f"nodes: node {n} does not exist (rotor has {machine.n_nodes} "
                             f"nodes, 0..{machine.n_nodes - 1})")
    return out


def unbalance_response(machine: Machine, speeds, nodes=None, progress=None,
                       method: str = "auto") -> UnbalanceResponse:
    """Solve (j Omega I - A_CL(Omega)) zeta = Omega^2 B F_r for each speed (eq. 26).

    ``speeds`` [rad/s]; ``nodes``: rotor nodes to report (default all). The unbalance is
    the machine's ``unbalance`` list, ``Omega^2 me e^{j phase}``.
    ``method``: ``"auto"`` (default) one eigendecomposition of the pencil for the whole
    sweep, checked against direct solves, with a fallback to ``"direct"`` (one solve per
    speed, the reference) and one :class:`~.modal_response.ModalFallbackWarning` when the
    check fails; ``"modal"`` raises instead of falling back (:mod:`.modal_response`).
    """
    if not machine.unbalance:
        raise MachineError("unbalance: the machine file defines no unbalance")
    method = modal_response.check_method(method)
    nodes = _nodes(machine, nodes)
    speeds = arguments.sweep("speeds", speeds)
    loop = closed_loop(machine, anisotropic=True)
    b = loop.B_force @ loop.unbalance_force(machine)  # once per sweep
    out = np.vstack([loop.C_nodes[list(nodes)], loop.C_sensor, loop.C_current])
    if loop.A_conj is not None:
        return _anisotropic_unbalance(machine, loop, speeds, nodes, b, out, method, progress)
    eye = np.eye(loop.n_states)

    def direct(w: float) -> np.ndarray:
        try:
            zeta = la.solve(1j * w * eye - loop.A0 - w * loop.A1, w**2 * b, check_finite=False)
        except la.LinAlgError:
            raise MachineError(f"unbalance: the loop is singular at {w:.6g} rad/s (an "
                               "undamped mode exactly at the spin speed)") from None
        return out @ zeta

    result = None
    if method != "direct":
        with sweep_warnings("unbalance_response"):
            expansion = modal_response.pencil_expansion(loop.A0, 1j * eye - loop.A1, b, out)
            result = (speeds**2)[:, None] * expansion(speeds)
            result[speeds == 0] = 0.0  # no forcing at rest (also where A0 is singular)
            check = modal_response.guard(expansion, speeds, result, speeds**2, direct)
        if not check.ok:
            modal_response.fallback("unbalance_response", check, speeds.size, " rpm",
                                    30 / np.pi, method)
            result = None
        elif progress is not None:
            progress(speeds.size, speeds.size)
    if result is None:
        result = np.empty((speeds.size, out.shape[0]), dtype=complex)
        with sweep_warnings("unbalance_response"):
            for i, w in enumerate(speeds):
                result[i] = direct(w)
                if progress is not None:
                    progress(i + 1, speeds.size)
    return _response(machine, loop, speeds, nodes, result)


def _response(machine: Machine, loop, speeds: np.ndarray, nodes, forward: np.ndarray,
              backward: np.ndarray | None = None) -> UnbalanceResponse:
    """The result from the solved outputs ``[nodes, sensors, currents]`` per speed (``Z+``,
    and ``Z-`` when the orbits are ellipses), with the loop's stability at each speed."""
    nn, nb = len(nodes), len(loop.loops)

    def split(x: np.ndarray | None) -> tuple:
        return (None,) * 3 if x is None else (x[:, :nn], x[:, nn:nn + nb], x[:, nn + nb:])

    (z, sensor, current), (zb, sensor_b, current_b) = split(forward), split(backward)
    stability = loop_stability(loop, speeds)
    return UnbalanceResponse(
        speeds=speeds, nodes=nodes, displacement=z, sensor_displacement=sensor,
        current=current, bearings=tuple(b.name for b in loop.loops),
        machine_name=machine.name, least_damped=stability.least_damped,
        clearances=tuple(b.clearance for b in machine.magnetic_bearings),
        loop_stable=stability.stable, backward=zb, sensor_backward=sensor_b,
        current_backward=current_b,
    )


def _anisotropic_unbalance(machine: Machine, loop, speeds: np.ndarray, nodes, b: np.ndarray,
                           out: np.ndarray, method: str, progress) -> UnbalanceResponse:
    """Supports, actuators or laws that differ in x and y: one solve per speed of the model of
    ``[zeta, conj(zeta)]`` forced by ``[b, 0] e^{j Omega t}`` (its conjugate forcing
    ``[0, conj(b)] e^{-j Omega t}`` gives the conjugate answer). ``Z+`` is read from the
    ``zeta`` half, ``Z-`` is the conjugate of what the ``conj(zeta)`` half reads."""
    if method == "modal":
        raise ValueError("method: 'modal' is not available with supports, actuators or laws "
                         "that differ in x and y (the "
                         "response is solved directly at each speed); use 'auto' or 'direct'")
    n = loop.n_states
    eye = np.eye(2 * n)
    rhs = np.concatenate([b, np.zeros_like(b)])
    # y = out zeta + out_conj conj(zeta); zeta = Z+ e^{j W t} + Z- e^{-j W t} with
    # Z+ = w2[:n], Z- = conj(w2[n:])
    out_conj = None
    if loop.C_current_conj is not None:
        out_conj = np.zeros_like(out)
        out_conj[-loop.C_current_conj.shape[0]:] = loop.C_current_conj
    forward = np.empty((speeds.size, out.shape[0]), dtype=complex)
    backward = np.empty_like(forward)
    with sweep_warnings("unbalance_response"):
        for i, w in enumerate(speeds):
            if w == 0:  # no forcing at rest (where A may be singular)
                forward[i] = backward[i] = 0.0
                if progress is not None:
                    progress(i + 1, speeds.size)
                continue
            try:
                w2 = la.solve(1j * w * eye - loop.real_A(w), w**2 * rhs, check_finite=False)
            except la.LinAlgError:
                raise MachineError(f"unbalance: the loop is singular at {w:.6g} rad/s (an "
                                   "undamped mode exactly at the spin speed)") from None
            forward[i], backward[i] = out @ w2[:n], (out.conj() @ w2[n:]).conj()
            if out_conj is not None:  # outputs with a conj(zeta) term (laws on axes)
                forward[i] += out_conj @ w2[n:]
                backward[i] += (out_conj.conj() @ w2[:n]).conj()
            if progress is not None:
                progress(i + 1, speeds.size)
    return _response(machine, loop, speeds, nodes, forward, backward)


def static_response(machine: Machine, speed: float = 0.0) -> StaticResponse:
    """Solve -A_CL(Omega) zeta = B F_n (eq. 26): static loads and gravity, integral action
    honoured (A_CL depends on speed through rotating damping)."""
    speed = arguments.value("speed", speed)
    loop = closed_loop(machine, anisotropic=True)
    f = loop.static_force(machine)
    stability = loop_stability(loop, [speed])
    b = loop.B_force @ f
    try:
        if loop.A_conj is None:
            zeta = la.solve(-loop.A(speed), b)
        else:  # 0 = A zeta + A_conj conj(zeta) + b, with its conjugate: one real equilibrium
            zeta = la.solve(-loop.real_A(speed), np.concatenate([b, b.conj()]))[:loop.n_states]
    except la.LinAlgError:
        raise MachineError("static response: A_CL is singular (an unsuspended rigid-body "
                           "mode?)") from None
    return StaticResponse(
        speed=float(speed),
        positions=machine.node_positions,
        displacement=loop.C_nodes @ zeta,
        sensor_displacement=loop.C_sensor @ zeta,
        current=loop.C_current @ zeta + (0.0 if loop.C_current_conj is None
                                         else loop.C_current_conj @ zeta.conj()),
        bearings=tuple(b.name for b in loop.loops),
        machine_name=machine.name,
        least_damped=complex(stability.least_damped[0]),
        loop_stable=bool(stability.stable[0]),
    )
