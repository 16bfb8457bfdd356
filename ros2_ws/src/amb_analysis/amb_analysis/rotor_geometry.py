"""The rotor as drawn: shaft sections by outer and inner diameter, disks, bearings, sensors.

Numbers straight from the machine file (no model): each shaft element after the ``n:``
split is one section ``[z0, z1]`` with its ``od``/``id``; the shaft mass is
``rho pi (od^2 - id^2) / 4 L`` per section; disks and concentrated masses add ``m``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from amb_model.machine import Machine

from . import export


@dataclass(frozen=True)
class RotorGeometry:
    """Sections ``(z0, z1, od, id)`` [m], disks ``(node, z, m, jp, jt)``, bearings
    ``(name, actuator node, z_actuator, sensor node, z_sensor, clearance or nan)``."""

    sections: np.ndarray  # (n_elements, 4) m
    section_mass: np.ndarray  # kg per section
    disks: tuple[tuple[int, float, float, float, float], ...]
    bearings: tuple[tuple[str, int, float, int, float, float], ...]
    supports: tuple[tuple[int, float], ...]  # (node, z) of passive supports
    positions: np.ndarray  # m, every rotor node
    machine_name: str = "machine"

    @property
    def length(self) -> float:
        """Rotor length [m]."""
        return float(self.positions[-1] - self.positions[0])

    @property
    def shaft_mass(self) -> float:
        return float(self.section_mass.sum())

    @property
    def total_mass(self) -> float:
        """Shaft plus every disk / concentrated mass [kg]."""
        return self.shaft_mass + float(sum(d[2] for d in self.disks))

    @property
    def bearing_span(self) -> float:
        """Distance between the outermost bearing actuators [m] (0 with fewer than two)."""
        z = [b[2] for b in self.bearings]
        return float(max(z) - min(z)) if len(z) > 1 else 0.0

    def summary(self) -> dict[str, Any]:
        return {"machine": self.machine_name, "length_m": self.length,
                "shaft_mass_kg": self.shaft_mass, "total_mass_kg": self.total_mass,
                "bearing_span_m": self.bearing_span, "n_nodes": int(self.positions.size),
                "max_od_m": float(self.sections[:, 2].max())}

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {
            **self.summary(), "positions": self.positions,
            "sections": [{"z0": s[0], "z1": s[1], "od": s[2], "id": s[3], "mass": m}
                         for s, m in zip(self.sections.tolist(), self.section_mass, strict=True)],
            "disks": [dict(zip(("node", "z", "m", "jp", "jt"), d, strict=True))
                      for d in self.disks],
            "bearings": [dict(zip(("name", "actuator_node", "z_actuator", "sensor_node",
                                   "z_sensor", "clearance"), b, strict=True))
                         for b in self.bearings]})

    def to_csv(self, path: str | Path) -> Path:
        s = self.sections
        return export.write_csv(path, ["z0_m", "z1_m", "od_m", "id_m", "mass_kg"],
                                [s[:, 0], s[:, 1], s[:, 2], s[:, 3], self.section_mass])

    def plot(self, path: str | Path) -> Path:
        from .figures_design import plot_rotor

        return plot_rotor(self, path)


def rotor_geometry(machine: Machine) -> RotorGeometry:
    """The drawing data of ``machine``'s rotor."""
    z = machine.node_positions
    rows, mass = [], []
    i = 0
    for e in machine.rotor.elements:
        rho = machine.materials[e.material].rho
        for _ in range(e.n):
            rows.append((z[i], z[i + 1], e.od, e.id))
            mass.append(rho * np.pi * (e.od**2 - e.id**2) / 4 * (z[i + 1] - z[i]))
            i += 1
    disks = tuple((d.node, float(z[d.node]), d.m, d.jp, d.jt) for d in machine.rotor.masses)
    bearings = tuple((b.name, b.actuator_node, float(z[b.actuator_node]), b.sensor_node,
                      float(z[b.sensor_node]),
                      float(b.clearance) if b.clearance is not None else float("nan"))
                     for b in machine.magnetic_bearings)
    supports = tuple((s.node, float(z[s.node])) for s in machine.supports)
    return RotorGeometry(np.array(rows, dtype=float), np.array(mass), disks, bearings,
                         supports, z, machine.name)
