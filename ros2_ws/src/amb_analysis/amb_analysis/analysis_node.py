"""ROS 2 node of the analyses: one std_srvs/Trigger service per analysis of ``amb_analysis``.

Settings are node parameters (speeds in rpm at this edge); results are written under
``output_dir`` only (CSV, JSON, PNG, .rrd) and the response message is a short JSON
summary naming the files. Services: ``~/compute_campbell``, ``~/compute_unbalance_response``,
``~/compute_static_response``, ``~/compute_root_locus``, ``~/compute_eigen_loci``,
``~/compute_sensitivity``, ``~/compute_report`` (the HTML design audit; the API 617 part
needs ``operating_range_rpm``). File names are the library's
(:func:`amb_analysis.outputs.file_stem`), the same as the command line's. A failure
answers ``success=False`` with the reason.

``machine`` and ``output_dir`` are read-only (fixed at start): no participant on the
domain can point the node at another file or make it write elsewhere. Every file path is
resolved and must lie inside ``output_dir`` (:mod:`amb_analysis.output_paths`).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_srvs.srv import Trigger

import amb_analysis as aa
from amb_analysis.outputs import write_result
from amb_analysis.sensitivity import sensitivity_axes
from amb_analysis.units import RPM
from amb_model.machine import BEARING_NAME, Machine
from amb_model.node_main import run_node
from amb_model.node_parameters import Limit, declare, refusal, usage
from amb_model.plausibility import log_plausibility

PARAMETERS = {
    "machine": ("", "machine description file (YAML, docs/machine_file.md)"),
    "output_dir": ("out/analysis", "every result file goes under this directory"),
    "speed_min_rpm": (0.0, "sweep start [rpm]"),
    "speed_max_rpm": (30000.0, "sweep end [rpm]"),
    "n_speeds": (61, "sweep points"),
    "speed_rpm": (0.0, "speed of root locus, static response and sensitivity [rpm]"),
    "nodes": ([-1], "unbalance response nodes; [-1] = the bearings' sensor nodes"),
    "gain_min": (0.1, "root locus: smallest loop gain factor"),
    "gain_max": (3.0, "root locus: largest loop gain factor"),
    "n_gains": (60, "root locus points"),
    "n_modes": (0, "retained modes, 0 = the machine file's model.n_modes"),
    "bearing": ("", "sensitivity: bearing name, empty = every bearing"),
    "frequency_max_hz": (3000.0, "sensitivity: highest frequency [Hz]"),
    "n_frequencies": (400, "sensitivity: frequency points, log-spaced from 1 Hz"),
    "operating_range_rpm": ([0.0, 0.0], "report: operating speed range [n_min, n_mcs] in rpm "
                            "for the API 617 audit; [0, 0] = not assessed"),
}
RPM_MAX = 1e6  # 1e5 rad/s, as the model node's speed limit
# ranges and read-only flags (amb_model.node_parameters)
LIMITS = {
    "machine": Limit(read_only=True),
    "output_dir": Limit(read_only=True),
    "speed_min_rpm": Limit(-RPM_MAX, RPM_MAX),
    "speed_max_rpm": Limit(-RPM_MAX, RPM_MAX),
    "n_speeds": Limit(2, 10_000, integer=True),
    "speed_rpm": Limit(-RPM_MAX, RPM_MAX),
    "nodes": Limit(-1, 100_000, integer=True, max_length=1000),
    "gain_min": Limit(0.0, 1e3),
    "gain_max": Limit(0.0, 1e3),
    "n_gains": Limit(1, 10_000, integer=True),
    "n_modes": Limit(0, 100_000, integer=True),
    "frequency_max_hz": Limit(1.0, 1e6),
    "n_frequencies": Limit(2, 100_000, integer=True),
    "operating_range_rpm": Limit(0.0, RPM_MAX, length=2),
}


class AnalysisNode(Node):
    def __init__(self) -> None:
        super().__init__("amb_analysis")
        _, self._problems = declare(self, PARAMETERS, LIMITS)
        for problem in self._problems:
            self.get_logger().error(f"refused: {problem}")
        self.add_on_set_parameters_callback(self._on_set_parameters)
        for name in ("campbell", "unbalance_response", "static_response", "root_locus",
                     "eigen_loci", "sensitivity", "report"):
            self.create_service(Trigger, f"~/compute_{name}", self._handler(name))

    def _handler(self, name: str):
        def handle(request, response):
            try:
                files, summary = getattr(self, f"_{name}")(self._params())
                response.success = True
                response.message = json.dumps({"analysis": name, "files": files,
                                               "summary": summary}, default=str)
            except Exception as exc:  # the answer carries the reason; the node stays up
                response.success = False
                response.message = json.dumps({"analysis": name, "error": str(exc)})
                self.get_logger().warn(f"{name}: {exc}")
            return response
        return handle

    def _on_set_parameters(self, params) -> SetParametersResult:
        new = {n: self.get_parameter(n).value for n in PARAMETERS}
        new.update({prm.name: prm.value for prm in params if prm.name in PARAMETERS})
        reason = refusal(new, PARAMETERS, LIMITS, params)
        if reason:
            self.get_logger().warn(f"parameters refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        # values are read per request: applied from the next one; a value refused at start
        # is forgotten once that parameter is set again
        names = {prm.name for prm in params}
        self._problems = [q for q in self._problems if q.split(":", 1)[0] not in names]
        return SetParametersResult(successful=True)

    def _params(self) -> dict:
        p = {n: self.get_parameter(n).value for n in PARAMETERS}
        reason = self._problems[0] if self._problems else refusal(p, PARAMETERS, LIMITS)
        if reason:
            raise ValueError(reason)
        if p["bearing"] and not re.match(BEARING_NAME, p["bearing"]):
            raise ValueError(f"bearing: not a bearing name: {p['bearing'][:40]!r}")
        if not p["machine"]:
            raise ValueError("machine: no machine file given (parameter 'machine')")
        m = Machine.from_yaml(p["machine"])
        log_plausibility(m, self.get_logger().warn)
        if int(p["n_modes"]) > 0:
            m = m.with_model(n_modes=int(p["n_modes"]))
        p["m"] = m
        p["out"] = Path(p["output_dir"])
        if int(p["n_speeds"]) < 2 or float(p["speed_max_rpm"]) <= float(p["speed_min_rpm"]):
            raise ValueError("speed range: need n_speeds >= 2 and speed_max_rpm > speed_min_rpm")
        p["speeds"] = np.linspace(float(p["speed_min_rpm"]), float(p["speed_max_rpm"]),
                                  int(p["n_speeds"])) * RPM
        return p

    def _write(self, result, out: Path, stem: str | None = None) -> list[str]:
        """CSV and JSON first (the numbers survive a failing figure), then PNG and .rrd,
        named by :func:`amb_analysis.outputs.file_stem` (``stem`` is not used)."""
        return [str(f) for f in write_result(result, out)]

    def _report(self, p):
        from amb_analysis.report import design_report, write_report

        n_min, n_mcs = (float(v) for v in p["operating_range_rpm"])
        if (n_min, n_mcs) != (0.0, 0.0) and not 0 < n_min <= n_mcs:
            raise ValueError(f"operating_range_rpm: need 0 < n_min <= n_mcs, got "
                             f"[{n_min:g}, {n_mcs:g}]")
        rep = design_report(p["m"], (n_min, n_mcs) if n_mcs > 0 else None)
        return [str(f) for f in write_report(rep, p["out"])], {
            "stable": rep.stable, "verdicts": {c: v for c, v, _ in rep.verdicts}}

    def _campbell(self, p):
        r = aa.campbell(p["m"], p["speeds"])
        return self._write(r, p["out"], "campbell"), {
            "critical_speeds_rpm": (np.asarray(r.critical_speeds) / RPM).tolist()}

    def _eigen_loci(self, p):
        r = aa.eigen_loci(p["m"], p["speeds"])
        return self._write(r, p["out"], "eigen_loci"), {"n_modes": int(r.eigenvalues.shape[1])}

    def _unbalance_response(self, p):
        nodes = [int(n) for n in p["nodes"]]
        if nodes == [-1]:
            nodes = sorted({b.sensor_node for b in p["m"].magnetic_bearings})
        r = aa.unbalance_response(p["m"], p["speeds"], nodes)
        return self._write(r, p["out"], "unbalance_response"), {"peaks": r.peaks()}

    def _static_response(self, p):
        r = aa.static_response(p["m"], float(p["speed_rpm"]) * RPM)
        return self._write(r, p["out"], "static_response"), {
            "max_displacement_m": float(np.abs(r.displacement).max())}

    def _root_locus(self, p):
        gains = np.linspace(float(p["gain_min"]), float(p["gain_max"]), int(p["n_gains"]))
        r = aa.root_locus(p["m"], float(p["speed_rpm"]) * RPM, gains)
        return self._write(r, p["out"], "root_locus"), {
            "stability_limits": np.asarray(r.stability_limits()).tolist()}

    def _sensitivity(self, p):
        names = [p["bearing"]] if p["bearing"] else [b.name for b in p["m"].magnetic_bearings]
        # log-spaced, as the plot (a linear grid put 1 point below 8 Hz and 7.5 Hz steps at
        # a 1350 Hz resonance 5 Hz wide; the refined peak then stood above the curve)
        f = np.geomspace(1.0, float(p["frequency_max_hz"]), int(p["n_frequencies"]))
        files, summary = [], {}
        for name in names:
            worst = None  # both axes when the machine differs in x and y: the worse one
            for axis in sensitivity_axes(p["m"]):
                r = aa.sensitivity(p["m"], name, f, speed=float(p["speed_rpm"]) * RPM,
                                   axis=axis)
                files += self._write(r, p["out"], f"sensitivity_{name}")
                if worst is None or r.peak > worst.peak:
                    worst = r
            summary[name] = {"peak": worst.peak, "peak_frequency_hz": worst.peak_frequency_hz,
                             "zone": worst.zone, "axis": worst.axis}
        return files, summary


def main(args=None) -> None:
    run_node(AnalysisNode, args, usage("amb_analysis.analysis_node", __doc__, PARAMETERS, LIMITS))


if __name__ == "__main__":
    main()
