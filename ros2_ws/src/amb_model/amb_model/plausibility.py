"""Warnings, not errors, for a machine file that looks mistyped.

A machine file is in SI units (m, kg, N, s). A value in mm where m is meant is accepted
by the schema (every number is positive) and gives results that look like results:
critical speeds of "1 rpm". :func:`plausibility_warnings` flags the usual slips; every
command of ``python -m amb_analysis`` prints them on stderr and the nodes log them at
start. Pure: no I/O, no ROS.

Checked (limits chosen far outside any rotor on magnetic bearings):

- rotor lighter than 10 g, or longer than 50 m, or a diameter above 5 m;
- an auxiliary-bearing clearance or an actuator air gap above 10 mm;
- two magnetic bearings acting on one node (or two passive supports on one node);
- lengths far from the diameters (length over largest diameter above 200: a length in
  mm with diameters in m);
- Young's modulus outside 1e8..1e13 Pa (GPa or MPa typed for Pa) and density outside
  100..30 000 kg/m^3 (g/cm^3 typed for kg/m^3).
"""

from __future__ import annotations

from collections import Counter

from .machine import ActuatorAxes, Machine
from .rotor_properties import max_diameter, rotor_length, rotor_mass

MIN_MASS = 0.01  # kg
MAX_LENGTH = 50.0  # m
MAX_DIAMETER = 5.0  # m
MAX_CLEARANCE = 0.01  # m
MAX_SLENDERNESS = 200.0  # rotor length / largest diameter
YOUNG_RANGE = (1e8, 1e13)  # Pa
DENSITY_RANGE = (100.0, 30000.0)  # kg/m^3


def plausibility_warnings(machine: Machine) -> list[str]:
    """One sentence per implausible value, naming the field and what it may mean."""
    out = []
    mass, length, dia = rotor_mass(machine), rotor_length(machine), max_diameter(machine)
    if mass < MIN_MASS:
        out.append(f"rotor mass {mass * 1e3:.3g} g is below {MIN_MASS * 1e3:g} g "
                   "(density in g/cm^3, or dimensions in km?)")
    if length > MAX_LENGTH:
        out.append(f"rotor length {length:.4g} m is above {MAX_LENGTH:g} m "
                   "(rotor.elements[].length in mm? the file is in metres)")
    if dia > MAX_DIAMETER:
        out.append(f"largest diameter {dia:.4g} m is above {MAX_DIAMETER:g} m "
                   "(rotor.elements[].od in mm? the file is in metres)")
    if length <= MAX_LENGTH and dia <= MAX_DIAMETER and length > MAX_SLENDERNESS * dia:
        out.append(f"rotor length {length:.4g} m is {length / dia:.0f} times its largest "
                   f"diameter {dia:.4g} m (lengths and diameters in different units?)")
    for i, b in enumerate(machine.magnetic_bearings):
        if b.clearance is not None and b.clearance > MAX_CLEARANCE:
            out.append(f"magnetic_bearings[{i}].clearance {b.clearance:.4g} m is above "
                       f"{MAX_CLEARANCE * 1e3:g} mm (in mm? the file is in metres)")
        per_axis = isinstance(b.actuator, ActuatorAxes)
        for axis, a in zip("xy", b.axis_actuators[:2 if per_axis else 1], strict=False):
            where = f"actuator.{axis}.c" if per_axis else "actuator.c"
            if a.c is not None and a.c > MAX_CLEARANCE:
                out.append(f"magnetic_bearings[{i}].{where} {a.c:.4g} m is above "
                           f"{MAX_CLEARANCE * 1e3:g} mm (in mm? the file is in metres)")
    for node, n in sorted(Counter(b.actuator_node for b in machine.magnetic_bearings).items()):
        if n > 1:
            out.append(f"{n} magnetic bearings act on node {node} (magnetic_bearings[]."
                       "actuator_node: a copied entry?)")
    for node, n in sorted(Counter(s.node for s in machine.supports).items()):
        if n > 1:
            out.append(f"{n} passive supports on node {node} (supports[].node)")
    for name, mat in machine.materials.items():
        e = mat.youngs_modulus
        if not YOUNG_RANGE[0] <= e <= YOUNG_RANGE[1]:
            out.append(f"materials.{name}: Young's modulus {e:.3g} Pa is outside "
                       f"{YOUNG_RANGE[0]:.0e}..{YOUNG_RANGE[1]:.0e} Pa (GPa typed for Pa?)")
        if not DENSITY_RANGE[0] <= mat.rho <= DENSITY_RANGE[1]:
            out.append(f"materials.{name}.rho {mat.rho:.4g} kg/m^3 is outside "
                       f"{DENSITY_RANGE[0]:g}..{DENSITY_RANGE[1]:g} kg/m^3 "
                       "(g/cm^3 typed for kg/m^3?)")
    return out


def log_plausibility(machine: Machine, warn) -> list[str]:
    """Call ``warn(text)`` once per warning (a node's ``get_logger().warn``, or print);
    returns the warnings."""
    found = plausibility_warnings(machine)
    for text in found:
        warn(f"machine {machine.name!r} looks mistyped: {text}")
    return found
