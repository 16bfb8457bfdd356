"""Design-study throughput: variants of the rig per second on a dask LocalCluster.

A Monte-Carlo study of config/machines/rig_two_bearing.yaml (sensor gains +-10 %,
amplifier bandwidths +-20 %, disk mass +-5 %), the least decay rate over 0-20 000 rpm at
21 speeds per variant. Measured in one run: the same analysis in a plain loop in this
process (``scheduler="sync"``), then on a LocalCluster with 1 and with 2 worker
processes (cluster start-up timed apart). Prints variants/s, the 1 -> 2 worker scaling
and the overhead per variant against the plain loop; never asserts.
Run: ``python benchmarks/study_scale.py [--variants 10000]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("amb_model", "amb_controller", "amb_analysis"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / pkg))

import amb_analysis as aa  # noqa: E402
from amb_analysis import design_study  # noqa: E402
from amb_model.machine import Machine  # noqa: E402

RPM = np.pi / 30
PARAMETERS = [aa.Tolerance("magnetic_bearings[*].sensor.gain", 0.10),
              aa.Tolerance("magnetic_bearings[*].amplifier.tau", 0.20, reciprocal=True),
              aa.Tolerance("rotor.masses[1].m", 0.05)]
SPEEDS = np.linspace(0.0, 20000 * RPM, 21)


def run(machine: Machine, n: int, **kwargs) -> tuple[float, aa.Study]:
    t0 = time.perf_counter()
    result = aa.study(machine, PARAMETERS, "least_decay", samples=n, seed=1, speeds=SPEEDS,
                      **kwargs)
    return time.perf_counter() - t0, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=int, default=10000)
    parser.add_argument("--loop-variants", type=int, default=None,
                        help="variants for the plain-loop reference (default: same)")
    args = parser.parse_args()
    from distributed import Client

    m = Machine.from_yaml(ROOT / "config" / "machines" / "rig_two_bearing.yaml")
    n = args.variants
    n_loop = args.loop_variants or n
    print(f"{os.cpu_count()} CPUs; {n} variants of {m.name}, least decay at {SPEEDS.size} speeds")
    t_loop, ref = run(m, n_loop, scheduler="sync")
    per_loop = t_loop / n_loop
    print(f"plain loop ({n_loop} variants): {t_loop:.1f} s, {n_loop / t_loop:.1f} variants/s, "
          f"{per_loop * 1e3:.2f} ms per variant")
    rates = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        with design_study.local_cluster(workers=workers) as cluster, Client(cluster) as client:
            client.wait_for_workers(workers)
            t_start = time.perf_counter() - t0
            t_run, result = run(m, n, client=client)
        rates[workers] = n / t_run
        same = result.table["least_decay"].to_numpy()[:n_loop]
        agree = np.allclose(same, ref.table["least_decay"].to_numpy()[:same.size], rtol=1e-12)
        print(f"LocalCluster, {workers} worker(s): start {t_start:.1f} s; {t_run:.1f} s, "
              f"{rates[workers]:.1f} variants/s; overhead per variant "
              f"{(t_run / n - per_loop / 1) * 1e3:+.2f} ms against the plain loop "
              f"(x{t_run / n / per_loop:.2f}); failed {len(result.failed)}; "
              f"rows equal the plain loop's: {agree}")
    print(f"scaling 1 -> 2 workers: x{rates[2] / rates[1]:.2f} "
          f"(2 cores shared with whatever else runs on this machine)")
    s = ref.summary()
    print(f"robust stability: stable in {s['stable']} of {s['variants']} samples; least decay "
          f"{s['worst_least_decay']:.3f} 1/s")


if __name__ == "__main__":
    main()
