"""Robust stability of the test rig under component tolerances, from Python.

The same study as ``examples/rig_robust_stability.yaml`` (sensor gains +-10 %, amplifier
bandwidths +-20 %, disk mass +-5 %, 1000 samples), run with ``amb_analysis.study`` on a
local dask cluster (or ``--scheduler tcp://host:8786``). Writes the table (Parquet, CSV)
and the histograms into ``--out`` and prints the verdict.

Run: ``python examples/rig_robust_stability.py [--samples 1000] [--out out/rig_robust]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("amb_model", "amb_controller", "amb_analysis"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / pkg))

import amb_analysis as aa  # noqa: E402
from amb_analysis.study_cli import RateProgress, summary_lines  # noqa: E402
from amb_model.machine import Machine  # noqa: E402

RPM = np.pi / 30


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--scheduler", default="local", help="local, sync or tcp://host:port")
    parser.add_argument("--out", type=Path, default=Path("out") / "rig_robust")
    args = parser.parse_args()
    rig = Machine.from_yaml(ROOT / "config" / "machines" / "rig_two_bearing.yaml")
    result = aa.study(
        rig,
        [aa.Tolerance("magnetic_bearings[*].sensor.gain", 0.10),
         aa.Tolerance("magnetic_bearings[*].amplifier.tau", 0.20, reciprocal=True),
         aa.Tolerance("rotor.masses[1].m", 0.05)],
        ["least_decay", "sensitivity"],
        samples=args.samples, seed=1,
        speeds=np.linspace(0.0, 20000 * RPM, 21),
        frequencies_hz=np.logspace(0, np.log10(5000), 400),
        scheduler=args.scheduler, progress=RateProgress("robust stability: samples"),
    )
    files = [result.to_parquet(args.out / "study.parquet"),
             result.to_csv(args.out / "study.csv"), result.plot(args.out / "study.png")]
    print("\n".join(summary_lines(result)))
    print("Wrote " + ", ".join(str(f) for f in files))
    return 0


if __name__ == "__main__":
    sys.exit(main())
