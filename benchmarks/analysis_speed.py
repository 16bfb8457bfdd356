"""Cost per speed of Campbell and unbalance sweeps against the bare linear algebra.

For AMB rotors of 20 and 200 elements (reduced: Guyan + 12 modes; and the 20-element
rotor unreduced), measured side by side in one run:

- build: schema validation, assembly, reduction (Guyan + modes), modal plant, loop;
- unbalance response over 500 speeds (one eigendecomposition of the pencil, guarded)
  per speed against one bare ``scipy.linalg.solve`` of the same matrix per speed
  (target <= 0.1x), and the direct path (one solve per speed) for reference;
- Campbell over 50 speeds on one core per speed against one bare batched
  ``numpy.linalg.eig`` of the same 50 matrices (target <= 1.2x), and the speed-up on
  every core (threads; processes measured on the bare eig for comparison);
- with ``ROSS_PYTHON=/path/to/python3.13`` (an interpreter where ``import ross``
  works, ross-rotordynamics 3.1): ROSS's own AMB rotor (``rotor_example_amb_simple``)
  run by ROSS in a subprocess and the same rotor here, side by side.

Prints, never asserts; timings on a shared machine are noisy (best of 3).
Run: ``python benchmarks/analysis_speed.py [--quick]``.
"""

from __future__ import annotations

import argparse
import copy
import importlib
import json
import os
import subprocess
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import scipy.linalg as la

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("amb_model", "amb_controller", "amb_analysis"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / pkg))

import amb_analysis as aa  # noqa: E402
from amb_analysis import response  # noqa: E402
from amb_analysis.closed_loop import close_loop, machine_loops  # noqa: E402
from amb_analysis.tracking import default_workers  # noqa: E402
from amb_model.assembly import assemble  # noqa: E402
from amb_model.machine import Machine  # noqa: E402
from amb_model.plant import modal_plant, reduce  # noqa: E402

# the module, not the function aa.campbell that shadows it as a package attribute
campbell_module = importlib.import_module("amb_analysis.campbell")

BEARING = {
    "actuator": {"K": 2.5e-6, "i0": 2.0, "c": 5.0e-4},
    "sensor": {"gain": 1.0e4, "tau": 3.0e-5},
    "amplifier": {"gain": 1.0, "tau": 1.5e-4},
    "controller": {"pid": {"kc": 1.0, "ti": 0.05, "td": 1.0e-3, "tau_d": 1.0e-4}},
}


def rotor_dict(n_elements: int, reduced: bool) -> dict:
    """A 0.6 m AMB rotor with a central disk, sensors next to the actuators."""
    n = n_elements
    a, b = max(1, n // 10), n - max(1, n // 10)
    return {
        "name": f"bench_{n}",
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810}},
        "rotor": {"elements": [{"length": 0.6, "od": 0.05, "material": "steel", "n": n}],
                  "masses": [{"node": n // 2, "m": 5.0, "jp": 0.02, "jt": 0.015}]},
        "magnetic_bearings": [
            {"name": "A", "actuator_node": a, "sensor_node": a - 1, **BEARING},
            {"name": "B", "actuator_node": b, "sensor_node": b + 1, **BEARING},
        ],
        "unbalance": [{"node": n // 2, "me": 5.0e-6}],
        "model": {"guyan": reduced, "n_modes": 12 if reduced else None},
    }


def best_of(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _eig_chunk(stack: np.ndarray):
    return np.linalg.eig(stack)


def build_costs(data: dict, repeat: int) -> dict[str, float]:
    """Seconds for each build stage of one machine (best of ``repeat``)."""
    m = Machine.from_dict(data)
    model = assemble(m)
    plant = modal_plant(m)
    loops, laws = machine_loops(m)
    return {
        "schema": best_of(lambda: Machine.from_dict(data), repeat),
        "assembly": best_of(lambda: assemble(m), repeat),
        "reduction": best_of(lambda: reduce(model, m.model.guyan, m.model.n_modes), repeat),
        "plant": best_of(lambda: modal_plant(m), repeat),  # assembly + reduction + projection
        "loop": best_of(lambda: close_loop(plant, *machine_loops(m)), repeat),
        "closed_loop": best_of(lambda: aa.closed_loop(m), repeat),
        "_loops": len(loops),
    }


@contextmanager
def prebuilt(loop):
    """The sweeps' ``closed_loop(machine)`` returns ``loop``: times without the build."""
    saved = response.closed_loop, campbell_module.closed_loop
    response.closed_loop = campbell_module.closed_loop = lambda machine: loop
    try:
        yield
    finally:
        response.closed_loop, campbell_module.closed_loop = saved


def measure(label: str, m: Machine, n_campbell: int, n_unbalance: int, cores: int,
            repeat: int) -> dict:
    loop = aa.closed_loop(m)
    n = loop.n_states
    speeds_c = np.linspace(0.0, 3000.0, n_campbell)
    speeds_u = np.linspace(10.0, 3000.0, n_unbalance)
    node = [m.unbalance[0].node]
    t_build = best_of(lambda: aa.closed_loop(m), repeat)
    b = loop.B_force @ loop.unbalance_force(m)
    eye = np.eye(n)
    stack = loop.A0[None] + speeds_c[:, None, None] * loop.A1[None]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t_unb_total = best_of(lambda: aa.unbalance_response(m, speeds_u, node), repeat)
        t_camp_total = best_of(lambda: aa.campbell(m, speeds_c, workers=cores), repeat)
        with prebuilt(loop):  # sweep costs alone, interleaved with their bare references
            t_unb = best_of(lambda: aa.unbalance_response(m, speeds_u, node), repeat)
            t_solve = best_of(lambda: [la.solve(1j * w * eye - loop.A(w), w**2 * b,
                                                check_finite=False) for w in speeds_u], repeat)
            t_unb_direct = best_of(lambda: aa.unbalance_response(m, speeds_u, node,
                                                                 method="direct"), repeat)
            t_camp1 = best_of(lambda: aa.campbell(m, speeds_c, workers=1), repeat)
            t_eig = best_of(lambda: np.linalg.eig(stack), repeat)
            t_campn = best_of(lambda: aa.campbell(m, speeds_c, workers=cores), repeat)
    chunks = np.array_split(stack, cores)
    with ThreadPoolExecutor(cores) as pool:
        t_eig_thr = best_of(lambda: list(pool.map(_eig_chunk, chunks)), repeat)
    with ProcessPoolExecutor(cores) as pool:
        list(pool.map(_eig_chunk, chunks))  # start the processes
        t_eig_proc = best_of(lambda: list(pool.map(_eig_chunk, chunks)), repeat)
    print(".", end="", flush=True)
    unb = t_unb / n_unbalance
    camp1 = t_camp1 / n_campbell
    campn = t_campn / n_campbell
    return {"label": label, "states": n, "build_ms": t_build * 1e3,
            "unb_us": unb * 1e6, "solve_us": t_solve / n_unbalance * 1e6,
            "unb_ratio": unb * n_unbalance / t_solve,
            "unb_direct_ratio": t_unb_direct / t_solve,
            "camp_ms": camp1 * 1e3, "eig_ms": t_eig / n_campbell * 1e3,
            "camp_ratio": camp1 * n_campbell / t_eig, "speedup": camp1 / campn,
            "eig_thr": t_eig / t_eig_thr, "eig_proc": t_eig / t_eig_proc,
            "t_unb": t_unb_total, "t_camp": t_camp_total}


# --------------------------------------------------------------------------- ROSS

ROSS_SCRIPT = r"""
import json, sys, time, warnings
warnings.filterwarnings("ignore")
import numpy as np
import ross as rs
n_campbell, n_unbalance = int(sys.argv[1]), int(sys.argv[2])
t0 = time.perf_counter(); rotor = rs.rotor_example_amb_simple(); t_build = time.perf_counter() - t0
speeds = np.linspace(0.0, 3000.0, n_campbell)
t0 = time.perf_counter(); rotor.run_campbell(speeds); t_camp = time.perf_counter() - t0
freqs = np.linspace(10.0, 3000.0, n_unbalance)
t0 = time.perf_counter()
rotor.run_unbalance_response(5, 5e-6, 0.0, freqs)
t_unb = time.perf_counter() - t0
shaft = [{"L": float(e.L), "od": float(e.odl), "id": float(e.idl), "E": float(e.material.E),
          "rho": float(e.material.rho), "nu": float(e.material.Poisson)}
         for e in rotor.shaft_elements]
disks = [{"node": int(d.n), "m": float(d.m), "Id": float(d.Id), "Ip": float(d.Ip)}
         for d in rotor.disk_elements]
ambs = [{"node": int(b.n), "ks": abs(float(b.ks)), "ki": abs(float(b.ki))}
        for b in rotor.bearing_elements if hasattr(b, "ki")]
print(json.dumps({"version": rs.__version__, "t_build": t_build, "t_camp": t_camp,
                  "t_unb": t_unb, "shaft": shaft, "disks": disks, "ambs": ambs}))
"""


def ross_machine(geo: dict) -> Machine:
    """ROSS's rotor in this project's format: same shaft, disk and actuator coefficients
    (ks, ki); this project's PID on each axis (ROSS's PID gains use another convention),
    unreduced like ROSS (every DOF kept)."""
    mats, elements = {}, []
    for e in geo["shaft"]:
        key = f"m{e['E']:.4g}_{e['rho']:.4g}"
        mats[key] = {"E": e["E"], "nu": e["nu"], "rho": e["rho"]}
        elements.append({"length": e["L"], "od": e["od"], "id": e["id"], "material": key})
    bearings = []
    for k, b in enumerate(geo["ambs"]):
        # DC stiffness ki * kc * 1e4 V/m about 3 ks, derivative lead as in BEARING
        kc = 3 * b["ks"] / (b["ki"] * 1.0e4)
        bearings.append({"name": f"AMB{k}", "actuator_node": b["node"], "sensor_node": b["node"],
                         "actuator": {"ki": b["ki"], "ks": b["ks"]},
                         "sensor": BEARING["sensor"], "amplifier": BEARING["amplifier"],
                         "controller": {"pid": {"kc": kc, "ti": 0.05, "td": 1e-3,
                                                "tau_d": 1e-4}}})
    d = geo["disks"][0]
    return Machine.from_dict({
        "name": "ross_amb_simple", "materials": mats,
        "rotor": {"beam_theory": "timoshenko", "elements": elements,
                  "masses": [{"node": x["node"], "m": x["m"], "jp": x["Ip"], "jt": x["Id"]}
                             for x in geo["disks"]]},
        "magnetic_bearings": bearings,
        "unbalance": [{"node": d["node"], "me": 5e-6}],
        "model": {"guyan": False, "n_modes": None},
    })


def ross_column(n_campbell: int, n_unbalance: int, cores: int, repeat: int) -> None:
    py = os.environ.get("ROSS_PYTHON")
    if not py:
        print("ROSS: set ROSS_PYTHON to a Python 3.13 with ross-rotordynamics for a ROSS column")
        return
    try:
        proc = subprocess.run([py, "-c", ROSS_SCRIPT, str(n_campbell), str(n_unbalance)],
                              capture_output=True, text=True, timeout=1800, check=True)
        ross = json.loads(proc.stdout.strip().splitlines()[-1])
    except (OSError, subprocess.SubprocessError, ValueError, IndexError) as exc:
        print(f"ROSS: could not run {py}: {' '.join(str(exc).split())[:300]}")
        return
    m = ross_machine(ross)
    r = measure("ROSS rotor", m, n_campbell, n_unbalance, cores, repeat)
    print(f"\nROSS {ross['version']} on its own AMB rotor (rotor_example_amb_simple, "
          f"{len(ross['shaft'])} elements; here unreduced, {r['states']} states):")
    print(f"  Campbell, {n_campbell} speeds: ROSS {ross['t_camp']:.3f} s, here "
          f"{r['t_camp']:.4f} s (build included, {cores} cores) -> "
          f"{ross['t_camp'] / r['t_camp']:.0f}x")
    print(f"  unbalance, {n_unbalance} speeds: ROSS {ross['t_unb']:.3f} s, here "
          f"{r['t_unb']:.4f} s (build included) -> {ross['t_unb'] / r['t_unb']:.0f}x")


def anisotropy_cost(n_campbell: int, n_unbalance: int, repeat: int) -> None:
    """Campbell and unbalance per speed for the 20-element reduced rotor, isotropic and
    with an anisotropic, cross-coupled seal at its disk (the model of q and conj(q): twice
    the states, so about 8x the eig cost), side by side, one core."""
    iso_d = rotor_dict(20, True)
    aniso_d = {**iso_d, "supports": [{"node": 10, "kxx": 2.0e5, "kyy": 5.0e4, "kxy": 3.0e4,
                                      "kyx": -8.0e4, "cxx": 40.0, "cyy": 10.0}]}
    iso_d = {**iso_d, "supports": [{"node": 10, "k": 1.25e5, "c": 25.0}]}  # its average
    # isotropic supports, each bearing with a stiffer law on y (laws on the axis signals)
    laws_d = copy.deepcopy(iso_d)
    for b in laws_d["magnetic_bearings"]:
        c = b["controller"]
        b["controller"] = {"x": c, "y": {**c, "pid": {**c["pid"], "kc": 1.3 * c["pid"]["kc"]}}}
    speeds_c = np.linspace(0.0, 3000.0, n_campbell)
    speeds_u = np.linspace(10.0, 3000.0, n_unbalance)
    out = {}
    for label, d in (("isotropic", iso_d), ("anisotropic", aniso_d), ("per-axis laws", laws_d)):
        m = Machine.from_dict(d)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t_c = best_of(lambda m=m: aa.campbell(m, speeds_c, workers=1), repeat)
            t_u = best_of(lambda m=m: aa.unbalance_response(m, speeds_u), repeat)
        states = aa.eigenvalues(m, 0.0).size
        out[label] = (states, t_c / n_campbell, t_u / n_unbalance)
    print(f"\nanisotropic supports, 20 reduced + a seal at the disk, one core (Campbell "
          f"{n_campbell} speeds, unbalance {n_unbalance} speeds, build included):")
    print(f"  {'':>13} | {'states':>7} | {'camp ms/spd':>11} | {'unb us/spd':>11}")
    for label, (states, tc, tu) in out.items():
        print(f"  {label:>13} | {states:>7} | {tc * 1e3:>11.3f} | {tu * 1e6:>11.1f}")
    (_, c0, u0) = out["isotropic"]
    for label in ("anisotropic", "per-axis laws"):
        _, c1, u1 = out[label]
        print(f"  ratio {label} / isotropic: Campbell {c1 / c0:.2f} x (target <= ~8: a "
              f"doubled matrix), unbalance {u1 / u0:.2f} x (direct solves of the doubled "
              "loop against the isotropic modal path)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer speeds (smoke run)")
    args = parser.parse_args()
    n_campbell, n_unbalance = (10, 50) if args.quick else (50, 500)
    cores = default_workers()
    repeat = 1 if args.quick else 3
    print(f"{os.cpu_count()} CPUs, {cores} usable; OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    cases = [("20 reduced", rotor_dict(20, True)), ("20 full", rotor_dict(20, False)),
             ("200 reduced", rotor_dict(200, True))]
    print("build cost [ms] (best of 3):")
    head = ("rotor", "schema", "assembly", "reduction", "plant", "loop", "closed_loop")
    print("  " + " | ".join(f"{h:>11}" for h in head))
    for label, data in cases:
        c = build_costs(data, 3)
        print("  " + " | ".join([f"{label:>11}"] + [f"{c[k] * 1e3:>11.2f}" for k in head[1:]]))
    rows = [measure(label, Machine.from_dict(d), n_campbell, n_unbalance, cores, repeat)
            for label, d in cases]
    print()
    print(f"unbalance over {n_unbalance} speeds and Campbell over {n_campbell} speeds; per-speed"
          " costs exclude the one-off build (loop built once, then the sweeps timed)")
    head = ("rotor", "states", "build ms", "unb us/spd", "solve us", "unb/solve",
            "direct/solve", "camp ms/spd", "eig ms", "camp/eig", f"{cores}-core x",
            "eig thr x", "eig proc x")
    print(" | ".join(f"{h:>11}" for h in head))
    for r in rows:
        print(" | ".join([f"{r['label']:>11}", f"{r['states']:>11}", f"{r['build_ms']:>11.2f}",
                          f"{r['unb_us']:>11.1f}", f"{r['solve_us']:>11.1f}",
                          f"{r['unb_ratio']:>11.3f}", f"{r['unb_direct_ratio']:>11.2f}",
                          f"{r['camp_ms']:>11.3f}", f"{r['eig_ms']:>11.3f}",
                          f"{r['camp_ratio']:>11.2f}", f"{r['speedup']:>11.2f}",
                          f"{r['eig_thr']:>11.2f}", f"{r['eig_proc']:>11.2f}"]))
    print("unb/solve: target <= 0.1; camp/eig (one core): target <= 1.2; "
          f"{cores}-core x: Campbell sweep speed-up on {cores} threads; eig thr/proc x: "
          "bare batched eig split over threads / processes against one call")
    anisotropy_cost(n_campbell, n_unbalance, repeat)
    ross_column(n_campbell, n_unbalance, cores, repeat)


if __name__ == "__main__":
    main()
