"""Command line: ``python -m amb_analysis COMMAND MACHINE.yaml [options]``.

Commands: campbell, eigenloci, unbalance, static, rootlocus, sensitivity, report, and the
design views loop, compliance, csmap, modeshapes, rotor. Each prints the stability verdict
first, then its table, and writes the result's files into ``--out`` (default
``out/<command>``), named as the library and the ROS node name them
(:func:`amb_analysis.outputs.file_stem`: ``campbell``, ``eigen_loci``, ``root_locus``,
``unbalance_response``, ``static_response``, ``sensitivity_<bearing>_<axis>``, each as
``.csv``, ``.json``, ``.png`` and ``.rrd``); ``report`` writes ``report.html`` and
``report.json``. Speeds on the command line are in rpm, frequencies in Hz. Plausibility
warnings about the machine file go to stderr.

Exit status: 0; 2 for a bad machine file or bad arguments, with a one-line message; 3
with ``--fail-unstable`` when the loop is unstable anywhere in the analysis (for CI).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from amb_model.machine import Machine, MachineError
from amb_model.plausibility import plausibility_warnings

from .campbell import campbell, eigen_loci, root_locus
from .output_paths import inside, safe_stem
from .outputs import write_result
from .response import static_response, unbalance_response
from .sensitivity import sensitivity
from .tables import (
    critical_speed_lines,
    mode_table,
    point_verdict,
    stability_verdict,
    sweep_verdict,
    table,
)
from .units import RPM

COMMANDS = ("campbell", "eigenloci", "unbalance", "static", "rootlocus", "sensitivity",
            "report")
EXIT_UNSTABLE = 3


class Progress:
    """``progress(i, n)`` callback: a live counter on a terminal, one line otherwise."""

    def __init__(self, label: str, stream=None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.live = hasattr(self.stream, "isatty") and self.stream.isatty()

    def __call__(self, i: int, n: int) -> None:
        if self.live:
            self.stream.write(f"\r{self.label}: {i}/{n}")
            if i == n:
                self.stream.write("\n")
            self.stream.flush()
        elif i == n:
            self.stream.write(f"{self.label}: {i}/{n} done\n")


def _linspace(values, name: str, parser: argparse.ArgumentParser, log: bool = False):
    if values is None:
        return None
    start, stop, n = values
    if n != int(n) or n < 1:
        parser.error(f"{name}: N must be a positive integer, got {n:g}")
    if log:
        if start <= 0 or stop <= start:
            parser.error(f"{name}: need 0 < FMIN < FMAX, got {start:g} {stop:g}")
        return np.logspace(np.log10(start), np.log10(stop), int(n))
    if stop < start:
        parser.error(f"{name}: STOP must be >= START, got {start:g} {stop:g}")
    return np.linspace(start, stop, int(n))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m amb_analysis",
        description="Closed-loop analyses of a rotor on active magnetic bearings.",
    )
    p.add_argument("command", choices=COMMANDS)
    p.add_argument("machine", type=Path,
                   help="machine description (YAML, see docs/machine_file.md)")
    p.add_argument("--speeds", nargs=3, type=float, metavar=("START_RPM", "STOP_RPM", "N"),
                   help="speed sweep [rpm] (default 0 20000 41; unbalance 0 20000 201)")
    p.add_argument("--nodes", nargs="+", type=int,
                   help="rotor nodes for unbalance (default sensor and unbalance nodes)")
    p.add_argument("--gains", nargs=3, type=float, metavar=("START", "STOP", "N"),
                   help="loop-gain factors for rootlocus (default 0.1 3 59)")
    p.add_argument("--bearing", help="bearing for sensitivity (default every bearing)")
    p.add_argument("--axis", choices=("x", "y"), default="x", help="sensitivity axis")
    p.add_argument("--frequencies", nargs=3, type=float, metavar=("FMIN", "FMAX", "N"),
                   help="log-spaced frequencies [Hz] for sensitivity (default 1 5000 2000)")
    p.add_argument("--speed-rpm", type=float, default=0.0,
                   help="spin speed [rpm] for static, rootlocus, sensitivity (default 0)")
    p.add_argument("--max-whirl-hz", type=float, default=None,
                   help="upper whirl limit of the Campbell / eigen-loci figure")
    p.add_argument("--operating-range", nargs=2, type=float, metavar=("N_MIN", "N_MCS"),
                   help="report: operating speed range [rpm] for the API 617 audit")
    p.add_argument("--fail-unstable", action="store_true",
                   help=f"exit {EXIT_UNSTABLE} when the loop is unstable anywhere in the analysis")
    p.add_argument("--out", type=Path, default=None, help="output folder (default out/COMMAND)")
    design_arguments(p)
    return p


def _save(out: Path, result, **plot_options) -> list[Path]:
    return write_result(result, out, plot_options=plot_options)


def run_campbell(machine, args, parser, out, eigenloci=False):
    speeds = _linspace(args.speeds or (0.0, 20000.0, 41), "--speeds", parser)
    fn = eigen_loci if eigenloci else campbell
    name = "eigenloci" if eigenloci else "campbell"
    result = fn(machine, speeds * RPM, progress=Progress(f"{name}: speeds"))
    lines = [f"{machine.name}: {'velocity eigen loci' if eigenloci else 'Campbell diagram'}, "
             f"{speeds[0]:.0f}-{speeds[-1]:.0f} rpm, {speeds.size} speeds, "
             f"{len(result.kind)} tracked modes",
             "Stability: " + stability_verdict(result),
             f"Modes at {speeds[0]:.0f} rpm:", mode_table(result.mode_table(0)),
             critical_speed_lines(result)]
    files = _save(out, result, max_whirl_hz=args.max_whirl_hz)
    return lines, files, bool(np.all(result.stable))


def _default_nodes(machine: Machine) -> list[int]:
    nodes = {b.sensor_node for b in machine.magnetic_bearings}
    nodes |= {u.node for u in machine.unbalance}
    return sorted(nodes) or list(range(machine.n_nodes))


def run_unbalance(machine, args, parser, out):
    speeds = _linspace(args.speeds or (0.0, 20000.0, 201), "--speeds", parser)
    nodes = args.nodes if args.nodes is not None else _default_nodes(machine)
    result = unbalance_response(machine, speeds * RPM, nodes,
                                progress=Progress("unbalance: speeds"))
    crit = np.array([])
    if machine.magnetic_bearings:
        crit = campbell(machine, speeds * RPM).critical_speeds / RPM
    rows = [[p["node"], f"{p['amplitude_m'] * 1e6:.3g}", f"{p['speed_rpm']:.0f}"]
            for p in result.peaks()]
    imax = result.current_amplitude.max(axis=0) if result.current.size else []
    lines = [f"{machine.name}: unbalance response, {speeds[0]:.0f}-{speeds[-1]:.0f} rpm, "
             f"{speeds.size} speeds",
             sweep_verdict(result.stable, result.least_decay, result.speeds),
             table(rows, ["node", "peak major semi-axis 0-peak [um]" if result.elliptical
                          else "peak |Z| 0-peak [um]", "at [rpm]"]),
             "Peak control current (0-peak): " + (", ".join(
                 f"{b} {i:.3g} A" for b, i in zip(result.bearings, imax, strict=True)) or "-"),
             "Critical speeds: " + (", ".join(f"{c:.0f} rpm" for c in crit) or "none")]
    files = _save(out, result, critical_speeds_rpm=crit)
    return lines, files, bool(np.all(result.stable))


def run_static(machine, args, parser, out):
    result = static_response(machine, args.speed_rpm * RPM)
    z = result.displacement
    rows = [[k, f"{result.positions[k] * 1e3:.1f}", f"{z[k].real * 1e6:.3f}",
             f"{z[k].imag * 1e6:.3f}"] for k in range(z.size)]
    lines = [f"{machine.name}: static deflection at {args.speed_rpm:.0f} rpm",
             point_verdict(result.stable, float(-np.real(result.least_damped)),
                           f"{args.speed_rpm:.0f} rpm"),
             table(rows, ["node", "z [mm]", "x [um]", "y [um]"])]
    for b, s, i in zip(result.bearings, result.sensor_displacement, result.current, strict=True):
        lines.append(f"Bearing {b}: sensor displacement {abs(s) * 1e6:.3g} um, "
                     f"static current x {i.real:+.3f} A, y {i.imag:+.3f} A")
    return lines, _save(out, result), result.stable


def run_rootlocus(machine, args, parser, out):
    gains = _linspace(args.gains or (0.1, 3.0, 59), "--gains", parser)
    result = root_locus(machine, args.speed_rpm * RPM, gains,
                        progress=Progress("rootlocus: gains"))
    summary = result.summary()
    limits = summary["stability_limits"]
    unity = result.stable_at_unity
    lines = [f"{machine.name}: root locus at {args.speed_rpm:.0f} rpm, loop gain x "
             f"{gains[0]:g}..{gains[-1]:g} ({gains.size} factors)",
             "At unity gain: " + ({True: "STABLE", False: "UNSTABLE",
                                   None: "not in the range"}[unity]),
             "Stability limits (gain factor): " + (", ".join(f"{g:.3g}" for g in limits)
                                                   or "none in the range")]
    i = int(np.argmin(np.abs(gains - 1.0)))
    s = result.eigenvalues[i]
    order = np.argsort(-s.real)[:8]
    from .tracking import kind_at

    lines.append(f"Least damped modes at gain x {gains[i]:g}:")
    lines.append(table([[j, kind_at(result.kind[j], s[j]), f"{s[j].real:.4g}",
                         f"{s[j].imag / (2 * np.pi):.1f}"] for j in order],
                       ["mode", "kind", "Re s [1/s]", "Im s [Hz]"]))
    return lines, _save(out, result), unity is not False


def run_sensitivity(machine, args, parser, out):
    freqs = _linspace(args.frequencies or (1.0, 5000.0, 2000), "--frequencies", parser,
                      log=True)
    names = [args.bearing] if args.bearing else [b.name for b in machine.magnetic_bearings]
    if not names:
        raise ValueError("magnetic_bearings: the machine has no magnetic bearing")
    results = [sensitivity(machine, n, freqs, args.speed_rpm * RPM, args.axis) for n in names]
    stable = results[0].stable
    rows = [[r.bearing, r.axis, r.zone, f"{r.peak:.3f}", f"{20 * np.log10(r.peak):.2f}",
             f"{r.peak_frequency_hz:.1f}"] for r in results]
    lines = [f"{machine.name}: sensitivity at {args.speed_rpm:.0f} rpm, "
             f"{freqs[0]:g}-{freqs[-1]:g} Hz ({freqs.size} frequencies)",
             point_verdict(stable, results[0].least_decay, f"{args.speed_rpm:.0f} rpm")
             + ("" if stable else ": no ISO 14839-3 zone for an unstable loop"),
             table(rows, ["bearing", "axis", "ISO 14839-3 zone", "peak |S|", "peak [dB]",
                          "at [Hz]"])]
    files = [f for r in results for f in _save(out, r)]
    return lines, files, stable


def run_report(machine, args, parser, out):
    from .report import design_report, write_report

    rng = None
    if args.operating_range is not None:
        n1, n2 = args.operating_range
        if not 0 < n1 <= n2:
            parser.error(f"--operating-range: need 0 < N_MIN <= N_MCS, got {n1:g} {n2:g}")
        rng = (n1, n2)
    rep = design_report(machine, rng, progress=Progress("report: speeds"))
    lines = [f"{machine.name}: design audit"]
    lines += [f"{check}: {verdict} ({detail})" for check, verdict, detail in rep.verdicts]
    return lines, write_report(rep, out), rep.stable


RUNNERS = {
    "campbell": run_campbell,
    "eigenloci": lambda *a: run_campbell(*a, eigenloci=True),
    "unbalance": run_unbalance,
    "static": run_static,
    "rootlocus": run_rootlocus,
    "sensitivity": run_sensitivity,
    "report": run_report,
}


# --------------------------------------------------------------------------- design views
# loop: Bode (C, P, L) and Nyquist with margins per bearing; compliance; csmap: undamped
# critical speed map with each bearing's K_eq; modeshapes: shapes at the critical speeds
# and at rest; rotor: the rotor drawing.

DESIGN_COMMANDS = ("loop", "compliance", "csmap", "modeshapes", "rotor")


def design_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--stiffness", nargs=3, type=float, metavar=("KMIN", "KMAX", "N"),
                   help="log-spaced bearing stiffness [N/m] for csmap (default 1e5 1e10 61)")


def _write(result, out: Path, stem: str, recording=None) -> list[Path]:
    """A design view's CSV, JSON and PNG as ``out/<stem>.*`` (numbers first), and its
    rerun view into ``recording`` when given."""
    stem = safe_stem(stem)  # machine data in names: sanitised, every path checked inside out
    files = [result.to_csv(inside(out, f"{stem}.csv")),
             result.to_json(inside(out, f"{stem}.json")),
             result.plot(inside(out, f"{stem}.png"))]
    if recording is not None:
        result.log_to(recording)
    return files


def _with_rrd(out: Path, command: str, machine: Machine, body) -> list[Path]:
    """Run ``body(recording)`` with a rerun recording to ``out/<command>.rrd``."""
    from .rerun_views import recording_to_file  # rerun loads only when there is output

    rrd = inside(out, f"{safe_stem(command)}.rrd")
    recording = recording_to_file(rrd, f"amb_analysis_{command}_{machine.name}")
    try:
        files = body(recording)
    finally:
        recording.disconnect()
    return [*files, rrd]


def _design(runner):
    """A design view with the stability verdict of its loop at ``--speed-rpm`` first."""
    def run(machine, args, parser, out):
        from .closed_loop import closed_loop
        from .stability import loop_stability

        st = loop_stability(closed_loop(machine), [args.speed_rpm * RPM])
        stable, decay = bool(st.stable[0]), float(st.least_decay[0])
        lines, files = runner(machine, args, parser, out)
        verdict = point_verdict(stable, decay, f"{args.speed_rpm:.0f} rpm")
        return [lines[0], verdict, *lines[1:]], files, stable
    return run


def _bearings(machine: Machine, args) -> list[str]:
    names = [args.bearing] if args.bearing else [b.name for b in machine.magnetic_bearings]
    if not names:
        raise ValueError("magnetic_bearings: the machine has no magnetic bearing")
    return names


def run_loop(machine, args, parser, out):
    from .loop_transfer import loop_transfer

    freqs = _linspace(args.frequencies or (1.0, 5000.0, 2000), "--frequencies", parser,
                      log=True)
    results = [loop_transfer(machine, n, freqs, args.speed_rpm * RPM, args.axis)
               for n in _bearings(machine, args)]
    rows = [[r.bearing, r.axis, "stable" if r.closed_loop_stable else "UNSTABLE",
             f"{r.margins.phase_margin_deg:.1f}", f"{r.margins.lower_gain_margin:.3g}",
             f"{r.margins.upper_gain_margin:.3g}", r.open_loop_unstable_poles,
             r.nyquist_encirclements] for r in results]
    lines = [f"{machine.name}: loop broken at the amplifier input, {args.speed_rpm:.0f} rpm, "
             f"{freqs[0]:g}-{freqs[-1]:g} Hz",
             table(rows, ["bearing", "axis", "closed loop", "PM [deg]", "GM down [x]",
                           "GM up [x]", "open-loop RHP poles", "encirclements"])]

    def body(rec):
        files = []
        for r in results:
            stem = f"loop_{r.bearing}_{r.axis}"
            files += _write(r, out, f"{stem}_bode", recording=rec)
            files.append(r.plot_nyquist(out / f"{stem}_nyquist.png"))
        return files

    return lines, _with_rrd(out, "loop", machine, body)


def run_compliance(machine, args, parser, out):
    from .compliance import compliance

    freqs = _linspace(args.frequencies or (1.0, 5000.0, 2000), "--frequencies", parser,
                      log=True)
    result = compliance(machine, freqs, args.speed_rpm * RPM, args.axis,
                        [args.bearing] if args.bearing else None)
    rows = [[p["bearing"], f"{p['peak_compliance_m_per_n'] * 1e6:.4g}",
             f"{p['peak_frequency_hz']:.1f}", f"{p['min_dynamic_stiffness_n_per_m']:.4g}"]
            for p in result.peaks()]
    lines = [f"{machine.name}: closed-loop compliance, {args.axis} axis, "
             f"{args.speed_rpm:.0f} rpm",
             table(rows, ["bearing", "peak |x/F| [um/N]", "at [Hz]", "min |K_dyn| [N/m]"])]
    return lines, _with_rrd(out, "compliance", machine,
                            lambda rec: _write(result, out, "compliance", recording=rec))


def run_csmap(machine, args, parser, out):
    from .critical_speed_map import critical_speed_map

    k = _linspace(args.stiffness or (1e5, 1e10, 61), "--stiffness", parser, log=True)
    result = critical_speed_map(machine, k)
    rows = [[h["bearing"], h["mode"] + 1, f"{h['speed_rpm']:.0f}",
             f"{h['stiffness_n_per_m']:.3g}"] for h in result.intersections()]
    lines = [f"{machine.name}: undamped critical speed map, {k[0]:g}-{k[-1]:g} N/m",
             "Where Re K_eq(jw) of each bearing meets a map line:",
             table(rows, ["bearing", "mode", "speed [rpm]", "stiffness [N/m]"]) if rows
             else "  none in the range"]
    return lines, _with_rrd(out, "csmap", machine,
                            lambda rec: _write(result, out, "csmap", recording=rec))


def run_modeshapes(machine, args, parser, out):
    from .mode_shapes import critical_mode_shapes, mode_shapes

    speeds = _linspace(args.speeds or (0.0, 20000.0, 41), "--speeds", parser)
    crit = critical_mode_shapes(machine, speeds * RPM)
    rest = mode_shapes(machine, args.speed_rpm * RPM)
    lines = [f"{machine.name}: mode shapes",
             "At the critical speeds: " + ("; ".join(crit.labels) or "none in the sweep"),
             f"At {args.speed_rpm:.0f} rpm: " + "; ".join(rest.labels)]

    def body(rec):
        files = _write(crit, out, "modeshapes_critical", recording=rec)
        return files + _write(rest, out, "modeshapes_rest")

    return lines, _with_rrd(out, "modeshapes", machine, body)


def run_rotor(machine, args, parser, out):
    from .rotor_geometry import rotor_geometry

    g = rotor_geometry(machine)
    s = g.summary()
    lines = [f"{machine.name}: length {s['length_m'] * 1e3:.1f} mm, total mass "
             f"{s['total_mass_kg']:.3f} kg (shaft {s['shaft_mass_kg']:.3f} kg), bearing span "
             f"{s['bearing_span_m'] * 1e3:.1f} mm, {s['n_nodes']} nodes"]
    files = [g.to_csv(out / "rotor.csv"), g.to_json(out / "rotor.json"),
             g.plot(out / "rotor.png")]
    return lines, files


COMMANDS = (*COMMANDS, *DESIGN_COMMANDS)
RUNNERS.update({name: _design(fn) for name, fn in (
    ("loop", run_loop), ("compliance", run_compliance), ("csmap", run_csmap),
    ("modeshapes", run_modeshapes), ("rotor", run_rotor))})


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


def main(argv: list[str] | None = None) -> int:
    # `study` has its own arguments (a study file, a scheduler): see amb_analysis.study_cli
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["study"]:
        from .study_cli import main as study_main

        return study_main(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        machine = Machine.from_yaml(args.machine)
    except MachineError as exc:
        print(f"error: bad machine file: {_one_line(exc)}", file=sys.stderr)
        return 2
    for text in plausibility_warnings(machine):
        print(f"warning: {args.machine}: {text}", file=sys.stderr)
    out = args.out if args.out is not None else Path("out") / args.command
    try:
        lines, files, stable = RUNNERS[args.command](machine, args, parser, out)
    except (MachineError, ValueError) as exc:
        print(f"error: {args.command}: {_one_line(exc)}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    print("Wrote " + ", ".join(str(f) for f in files))
    if args.fail_unstable and not stable:
        print(f"error: {args.command}: the loop is unstable (--fail-unstable)", file=sys.stderr)
        return EXIT_UNSTABLE
    return 0


if __name__ == "__main__":
    sys.exit(main())
