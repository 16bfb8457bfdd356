"""Summary numbers of a machine's rotor: mass, length, bearing span (SI units)."""

from __future__ import annotations

import math

from .machine import Machine


def rotor_mass(machine: Machine) -> float:
    """Shaft elements (annular cross-section x length x density) plus concentrated masses
    [kg]."""
    shaft = sum(math.pi / 4 * (e.od**2 - e.id**2) * e.length
                * machine.materials[e.material].rho for e in machine.rotor.elements)
    return float(shaft + sum(m.m for m in machine.rotor.masses))


def rotor_length(machine: Machine) -> float:
    """Axial length of the shaft [m]."""
    return float(sum(e.length for e in machine.rotor.elements))


def bearing_span(machine: Machine) -> float:
    """Axial distance between the outermost magnetic-bearing actuators [m] (0 with fewer
    than two bearings)."""
    z = machine.node_positions
    nodes = [b.actuator_node for b in machine.magnetic_bearings]
    if len(nodes) < 2:
        return 0.0
    return float(z[max(nodes)] - z[min(nodes)])


def max_diameter(machine: Machine) -> float:
    """Largest outer diameter of the shaft elements [m]."""
    return float(max(e.od for e in machine.rotor.elements))
