"""Cost per speed of Campbell and unbalance sweeps against the bare linear algebra.

For AMB rotors of 20 and 200 elements, reduced (Guyan + 12 modes) and unreduced, times
in one run: a Campbell sweep (100 speeds) against one bare ``scipy.linalg.eigvals`` of
the same A_CL per speed, and an unbalance sweep (1000 speeds) against one bare
``scipy.linalg.solve`` of the same system per speed. Prints, never asserts.
Targets (issue 3): both ratios within 3x; cost per speed independent of the element count
once reduced. Run: ``python benchmarks/analysis_speed.py [--quick]``.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.linalg as la

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("amb_model", "amb_controller", "amb_analysis"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / pkg))

import amb_analysis as aa  # noqa: E402
from amb_model.machine import Machine  # noqa: E402


def rotor(n_elements: int, reduced: bool) -> Machine:
    """A 0.6 m AMB rotor with a central disk, sensors next to the actuators."""
    n = n_elements
    bearing = {
        "actuator": {"K": 2.5e-6, "i0": 2.0, "c": 5.0e-4},
        "sensor": {"gain": 1.0e4, "tau": 3.0e-5},
        "amplifier": {"gain": 1.0, "tau": 1.5e-4},
        "controller": {"pid": {"kc": 1.0, "ti": 0.05, "td": 1.0e-3, "tau_d": 1.0e-4}},
    }
    a, b = max(1, n // 10), n - max(1, n // 10)
    return Machine.from_dict({
        "name": f"bench_{n}",
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810}},
        "rotor": {"elements": [{"length": 0.6, "od": 0.05, "material": "steel", "n": n}],
                  "masses": [{"node": n // 2, "m": 5.0, "jp": 0.02, "jt": 0.015}]},
        "magnetic_bearings": [
            {"name": "A", "actuator_node": a, "sensor_node": a - 1, **bearing},
            {"name": "B", "actuator_node": b, "sensor_node": b + 1, **bearing},
        ],
        "unbalance": [{"node": n // 2, "me": 5.0e-6}],
        "model": {"guyan": reduced, "n_modes": 12 if reduced else None},
    })


def best_of(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def measure(n_el: int, reduced: bool, n_campbell: int, n_unbalance: int) -> tuple:
    """One table row: build, sweep and bare linear-algebra times for one rotor."""
    m = rotor(n_el, reduced)
    loop = aa.closed_loop(m)
    speeds_c = np.linspace(0.0, 3000.0, n_campbell)
    speeds_u = np.linspace(10.0, 3000.0, n_unbalance)
    repeat = 3 if loop.n_states < 200 else 1
    t_build = best_of(lambda: aa.closed_loop(m), repeat)
    t_camp = best_of(lambda: aa.campbell(m, speeds_c), repeat)
    t_bare_eig = best_of(lambda: [la.eigvals(loop.A(w)) for w in speeds_c], repeat)
    t_unb = best_of(lambda: aa.unbalance_response(m, speeds_u, [n_el // 2]), repeat)
    b = loop.B_force @ loop.unbalance_force(m)
    eye = np.eye(loop.n_states)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", la.LinAlgWarning)
        t_bare_solve = best_of(
            lambda: [la.solve(1j * w * eye - loop.A(w), w**2 * b) for w in speeds_u], repeat)
    print(".", end="", flush=True)
    # per speed: the sweep's own cost once the loop is built (the build is paid once)
    camp, unb = (t_camp - t_build) / n_campbell, (t_unb - t_build) / n_unbalance
    return (n_el, "reduced" if reduced else "full", loop.n_states, t_build,
            camp * 1e3, t_bare_eig / n_campbell * 1e3, camp * n_campbell / t_bare_eig,
            unb * 1e6, t_bare_solve / n_unbalance * 1e6, unb * n_unbalance / t_bare_solve)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer speeds (smoke run)")
    args = parser.parse_args()
    n_campbell, n_unbalance = (10, 50) if args.quick else (100, 1000)
    rows = [measure(n_el, reduced, n_campbell, n_unbalance)
            for n_el in (20, 200) for reduced in (True, False)]
    print()
    print("per-speed costs exclude the one-off build (assembly, reduction, realisation),")
    print("shown in its own column; ratios compare with bare scipy calls on the same A_CL.")
    head = ("elements", "model", "states", "build s", "campbell ms/speed", "eigvals ms",
            "ratio", "unbalance us/speed", "solve us", "ratio")
    print(" | ".join(f"{h:>10}" for h in head))
    for r in rows:
        print(" | ".join([f"{r[0]:>10}", f"{r[1]:>10}", f"{r[2]:>10}", f"{r[3]:>10.3f}",
                          f"{r[4]:>10.3f}", f"{r[5]:>10.3f}", f"{r[6]:>10.2f}",
                          f"{r[7]:>10.1f}", f"{r[8]:>10.1f}", f"{r[9]:>10.2f}"]))
    red = [r for r in rows if r[1] == "reduced"]
    print(f"reduced Campbell cost per speed, 200 vs 20 elements: {red[1][4] / red[0][4]:.2f}x; "
          f"unbalance: {red[1][7] / red[0][7]:.2f}x")
    try:
        import ross  # noqa: F401
        print("ross-rotordynamics is importable, but no side-by-side model is wired here yet")
    except ImportError:
        print("ross-rotordynamics not importable: no ROSS comparison in this run")


if __name__ == "__main__":
    main()
