"""A tour of every machine in a folder: ``python -m amb_analysis.demo [config/machines]``.

For each YAML file: the rotor (nodes, mass, bearings), the first natural frequencies of
the free-free rotor and of the rotor on its passive supports, and, with magnetic
bearings, the closed-loop modes at rest, the stability verdict and critical speeds over
0..20 000 rpm (41 speeds) and each bearing's sensitivity peak and ISO 14839-3 zone.
A file that does not load is reported and skipped. Prints only; exits 0 (2 when the
folder does not exist).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from amb_model.machine import Machine, MachineError
from amb_model.plausibility import plausibility_warnings
from amb_model.rotor_properties import rotor_mass

from .campbell import campbell
from .eigen import eigenvalues
from .sensitivity import sensitivity, sensitivity_axes
from .tables import critical_speed_lines, mode_table, stability_verdict
from .units import RPM

SPEEDS_RPM = np.linspace(0.0, 20000.0, 41)
FREQUENCIES_HZ = np.logspace(0.0, np.log10(5000.0), 1500)
N_FREQUENCIES = 6  # natural frequencies listed


def natural_frequencies_hz(machine: Machine) -> tuple[np.ndarray, int]:
    """Distinct positive whirl frequencies at rest [Hz] of the mechanical model (passive
    supports only), and the number of rigid-body (near-zero) eigenvalues."""
    s = eigenvalues(machine, 0.0, closed_loop=False)
    scale = max(float(np.abs(s).max()), 1.0)
    rigid = int(np.sum(np.abs(s) < 1e-6 * scale + 1e-3))
    f = np.sort(s.imag[s.imag > 1e-6 * scale + 1e-3]) / (2 * np.pi)
    return f, rigid


def free_free(machine: Machine) -> Machine:
    """The same rotor with supports, stator and magnetic bearings removed."""
    return machine.model_copy(update={"supports": [], "magnetic_bearings": [], "stator": None})


def _frequencies(label: str, machine: Machine) -> str:
    f, rigid = natural_frequencies_hz(machine)
    text = ", ".join(f"{x:.1f}" for x in f[:N_FREQUENCIES]) or "none"
    extra = f" (+{rigid} rigid-body eigenvalues at 0)" if rigid else ""
    return f"  {label}: {text} Hz{extra}"


def summarise(machine: Machine) -> list[str]:
    bearings = ", ".join(
        f"{b.name} (actuator node {b.actuator_node}, sensor node {b.sensor_node})"
        for b in machine.magnetic_bearings) or "none"
    lines = [
        f"== {machine.name}",
        f"  nodes: {machine.n_nodes}, rotor length {machine.node_positions[-1] * 1e3:.0f} mm, "
        f"rotor mass {rotor_mass(machine):.2f} kg",
        f"  magnetic bearings: {bearings}; passive supports: {len(machine.supports)}",
        "  first natural frequencies, mechanical model at rest:",
        _frequencies("  free-free", free_free(machine)),
        _frequencies("  on passive supports"
                     + (" (none: same as free-free)" if not machine.supports else ""), machine),
    ]
    lines += [f"  warning: {text}" for text in plausibility_warnings(machine)]
    if not machine.magnetic_bearings:
        return lines
    result = campbell(machine, SPEEDS_RPM * RPM)
    rows = result.mode_table(0)
    mech = [r for r in rows if "controller" not in r["kind"]][:8]
    ctrl = [r for r in rows if "controller" in r["kind"]]
    lines += ["  " + stability_verdict(result),
              "  closed loop at rest (lowest mechanical modes):",
              "    " + mode_table(mech).replace("\n", "\n    ")]
    direction = result.orbit_direction()
    if direction is not None and all(direction[0, r["mode"]] == 0 for r in mech):
        lines += ["    (x and y differ: at rest each orbit is a straight line; forward and",
                  "    backward name the whirl each mode takes with speed)"]
    if ctrl:
        slowest = min(r["decay"] for r in ctrl)
        lines.append(f"    + {len(ctrl)} controller modes, slowest decay {slowest:.3g} 1/s")
    lines += ["  " + critical_speed_lines(result)]
    for b in machine.magnetic_bearings:
        for axis in sensitivity_axes(machine):
            s = sensitivity(machine, b.name, FREQUENCIES_HZ, axis=axis)
            zone = f"zone {s.zone}" if s.stable else "unstable loop: no ISO 14839-3 zone"
            lines.append(f"  sensitivity {b.name}.{axis} at rest: {zone}, peak {s.peak:.2f} "
                         f"({20 * np.log10(s.peak):.1f} dB) at {s.peak_frequency_hz:.0f} Hz")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m amb_analysis.demo",
                                 description=__doc__.split("\n\n")[0].split(": ")[0],
                                 epilog="machine files: docs/machine_file.md")
    ap.add_argument("folder", nargs="?", type=Path, default=Path("config/machines"),
                    help="folder of machine files (*.yaml, *.yml)")
    folder = ap.parse_args(argv).folder
    if not folder.is_dir():
        ap.error(f"{folder}: not a folder")
    files = sorted([*folder.glob("*.yaml"), *folder.glob("*.yml")])
    if not files:
        print(f"no machine files (*.yaml) in {folder}")
        return 0
    for path in files:
        try:
            machine = Machine.from_yaml(path)
        except MachineError as exc:
            print(f"== {path.name}: skipped, {' '.join(str(exc).split())}")
            continue
        try:
            print("\n".join(summarise(machine)), flush=True)
        except ValueError as exc:
            print(f"  analysis failed: {' '.join(str(exc).split())}", flush=True)
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
