"""How model building scales with rotor size: assembly, Guyan, Guyan + modal, modal_plant.

Run: ``.venv/bin/python benchmarks/model_scaling.py`` (from the repository root; the
packages are put on the path here). Prints a table of median wall times and the growth
exponent (log-log slope between successive sizes); never asserts.

BLAS runs single-threaded unless OPENBLAS_NUM_THREADS / OMP_NUM_THREADS are set: on a shared
2-core box, threaded dense eigh of the 2000-element model took 18 s against 3.5 s on one
thread, and the numbers then measure the neighbours, not the model. Each cell is the median
of up to REPEATS runs, fewer once a cell has used BUDGET seconds (the run count is printed).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("amb_model", "amb_controller", "amb_analysis"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / pkg))

from amb_model.assembly import assemble  # noqa: E402
from amb_model.guyan import guyan_transformation, project  # noqa: E402
from amb_model.machine import Machine  # noqa: E402
from amb_model.plant import modal_plant, reduce  # noqa: E402

SIZES = (20, 200, 2000)  # shaft elements
N_MODES = 12
REPEATS = 5
BUDGET = 6.0  # s per cell: stop repeating once spent


def rotor(n: int) -> Machine:
    """A 1 m Timoshenko shaft in n elements with two disks, on two springs."""
    return Machine.from_dict({
        "name": f"scaling_{n}",
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810.0}},
        "rotor": {
            "beam_theory": "timoshenko",
            "elements": [{"length": 1.0, "od": 0.05, "material": "steel", "n": n}],
            "masses": [{"node": n // 4, "m": 5.0, "jp": 0.02, "jt": 0.012},
                       {"node": 3 * n // 4, "m": 8.0, "jp": 0.04, "jt": 0.022}],
        },
        "supports": [{"node": n // 10, "k": 1e7}, {"node": n - n // 10, "k": 1e7}],
        "model": {"guyan": True, "n_modes": N_MODES},
    })


def median_time(fn) -> tuple[float, int]:
    """(median wall time [s], runs) of fn over up to REPEATS runs within BUDGET seconds."""
    times: list[float] = []
    while len(times) < REPEATS and sum(times) < BUDGET:
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), len(times)


def main() -> None:
    steps = {
        "assemble": lambda m, model: assemble(m),
        "guyan (T, T'MT, T'KT)": lambda m, model: [
            project(T, X) for T in [guyan_transformation(model.K, model.master_dofs)]
            for X in (model.M, model.K)],
        f"guyan + modal ({N_MODES})": lambda m, model: reduce(model, True, N_MODES),
        f"modal_plant ({N_MODES})": lambda m, model: modal_plant(m, bearings=False),
    }
    table = {name: [] for name in steps}
    t_start = time.perf_counter()
    for n in SIZES:
        m = rotor(n)
        model = assemble(m)
        for name, fn in steps.items():
            table[name].append(median_time(lambda fn=fn, m=m, model=model: fn(m, model)))
    total = time.perf_counter() - t_start

    threads = os.environ["OPENBLAS_NUM_THREADS"]
    print(f"Model scaling: Timoshenko rotor, median wall time [s] (runs), "
          f"BLAS threads {threads}")
    dofs = "  ".join(f"{2 * (n + 1):>10d}" for n in SIZES)
    head = "  ".join(f"{n:>7d} el" for n in SIZES)
    slopes = "  ".join(f"{a}->{b}".rjust(9) for a, b in zip(SIZES, SIZES[1:], strict=False))
    print(f"{'step':<24}{head}  {slopes}")
    print(f"{'(complex DOFs)':<24}{dofs}")
    for name, cells in table.items():
        times = [t for t, _ in cells]
        cols = "  ".join(f"{t:7.1e}({r})" for t, r in cells)
        exps = "  ".join(f"{np.log(b / a) / np.log(SIZES[i + 1] / SIZES[i]):9.2f}"
                         for i, (a, b) in enumerate(zip(times, times[1:], strict=False)))
        print(f"{name:<24}{cols}  {exps}")
    print(f"(growth exponent = log-log slope of time vs elements; total {total:.1f} s)")


if __name__ == "__main__":
    main()
