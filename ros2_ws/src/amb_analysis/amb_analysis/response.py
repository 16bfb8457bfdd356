"""Steady-state responses of the closed loop to unbalance and static forces (eq. 26)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as la

from amb_model.machine import Machine, MachineError

from . import arguments, export
from .closed_loop import closed_loop
from .conditioning import sweep_warnings


@dataclass(frozen=True)
class UnbalanceResponse:
    """Complex amplitudes of z = Z e^{j Omega t} against spin speed."""

    speeds: np.ndarray  # rad/s, (n,)
    nodes: tuple[int, ...]
    displacement: np.ndarray  # m, (n, len(nodes)) complex
    sensor_displacement: np.ndarray  # m, (n, n_bearings) complex, at each bearing's sensor
    current: np.ndarray  # A, (n, n_bearings) complex control current amplitude
    bearings: tuple[str, ...]
    machine_name: str = "machine"

    @property
    def amplitude(self) -> np.ndarray:
        """|Z| [m], radius of the circular orbit at each node."""
        return np.abs(self.displacement)

    def peaks(self) -> list[dict[str, float]]:
        """Largest amplitude at each node and the speed where it occurs."""
        out = []
        for j, node in enumerate(self.nodes):
            i = int(np.argmax(self.amplitude[:, j]))
            out.append({"node": node, "amplitude_m": float(self.amplitude[i, j]),
                        "speed_rpm": float(self.speeds[i] * 30 / np.pi)})
        return out

    def summary(self) -> dict[str, Any]:
        return {"machine": self.machine_name, "peaks": self.peaks(),
                "max_current_A": float(np.abs(self.current).max()) if self.current.size else 0.0}

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {**self.summary(), "speeds": self.speeds,
                                        "nodes": list(self.nodes),
                                        "displacement": self.displacement,
                                        "bearings": list(self.bearings), "current": self.current})

    def to_csv(self, path: str | Path) -> Path:
        header, cols = [], []
        for j, node in enumerate(self.nodes):
            z = self.displacement[:, j]
            header += [f"node{node}_amp_m", f"node{node}_phase_rad"]
            cols += [np.abs(z), np.angle(z)]
        return export.write_csv(path, ["speed_rad_s", "speed_rpm", *header],
                                [self.speeds, self.speeds * 30 / np.pi, *cols])

    def log_to(self, recording=None) -> None:
        from .rerun_views import log_unbalance_response

        log_unbalance_response(self, recording)

    def plot(self, path: str | Path) -> Path:
        from .figures import plot_unbalance_response

        return plot_unbalance_response(self, path)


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

    def summary(self) -> dict[str, Any]:
        return {
            "machine": self.machine_name,
            "speed_rpm": self.speed * 30 / np.pi,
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


def unbalance_response(machine: Machine, speeds, nodes=None, progress=None) -> UnbalanceResponse:
    """Solve (j Omega I - A_CL(Omega)) zeta = Omega^2 B F_r for each speed (eq. 26).

    ``speeds`` [rad/s]; ``nodes``: rotor nodes to report (default all). The unbalance is
    the machine's ``unbalance`` list, ``Omega^2 me e^{j phase}``.
    """
    if not machine.unbalance:
        raise MachineError("unbalance: the machine file defines no unbalance")
    nodes = _nodes(machine, nodes)
    speeds = arguments.sweep("speeds", speeds)
    loop = closed_loop(machine)
    b = loop.B_force @ loop.unbalance_force(machine)  # once per sweep
    out = np.vstack([loop.C_nodes[list(nodes)], loop.C_sensor, loop.C_current])
    eye = np.eye(loop.n_states)
    result = np.empty((speeds.size, out.shape[0]), dtype=complex)
    with sweep_warnings("unbalance_response"):
        for i, w in enumerate(speeds):
            try:
                zeta = la.solve(1j * w * eye - loop.A0 - w * loop.A1, w**2 * b,
                                check_finite=False)
            except la.LinAlgError:
                raise MachineError(f"unbalance: the loop is singular at {w:.6g} rad/s (an "
                                   "undamped mode exactly at the spin speed)") from None
            result[i] = out @ zeta
            if progress is not None:
                progress(i + 1, speeds.size)
    nn, nb = len(nodes), len(loop.loops)
    return UnbalanceResponse(
        speeds=speeds,
        nodes=nodes,
        displacement=result[:, :nn],
        sensor_displacement=result[:, nn:nn + nb],
        current=result[:, nn + nb:],
        bearings=tuple(b.name for b in loop.loops),
        machine_name=machine.name,
    )


def static_response(machine: Machine, speed: float = 0.0) -> StaticResponse:
    """Solve -A_CL(Omega) zeta = B F_n (eq. 26): static loads and gravity, integral action
    honoured (A_CL depends on speed through rotating damping)."""
    speed = arguments.value("speed", speed)
    loop = closed_loop(machine)
    f = loop.static_force(machine)
    try:
        zeta = la.solve(-loop.A(speed), loop.B_force @ f)
    except la.LinAlgError:
        raise MachineError("static response: A_CL is singular (an unsuspended rigid-body "
                           "mode?)") from None
    return StaticResponse(
        speed=float(speed),
        positions=machine.node_positions,
        displacement=loop.C_nodes @ zeta,
        sensor_displacement=loop.C_sensor @ zeta,
        current=loop.C_current @ zeta,
        bearings=tuple(b.name for b in loop.loops),
        machine_name=machine.name,
    )
