"""Command line: ``python -m amb_analysis COMMAND MACHINE.yaml [options]``.

Commands: campbell, eigenloci, unbalance, static, rootlocus, sensitivity. Each prints a
table and writes ``<command>.csv``, ``.json``, ``.png`` and ``.rrd`` into ``--out``
(default ``out/<command>``). Speeds on the command line are in rpm, frequencies in Hz.
Exit status 2 for a bad machine file or bad arguments, with a one-line message.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from amb_model.machine import Machine, MachineError

from .campbell import campbell, eigen_loci, root_locus
from .output_paths import inside, safe_stem
from .response import static_response, unbalance_response
from .sensitivity import sensitivity

RPM = np.pi / 30.0  # rad/s per rpm
COMMANDS = ("campbell", "eigenloci", "unbalance", "static", "rootlocus", "sensitivity")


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


def _table(rows: list[list], header: list[str]) -> str:
    cells = [header] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(header))]
    def numeric(text: str) -> bool:
        try:
            float(text)
        except ValueError:
            return False
        return True

    left = [not all(numeric(r[k]) for r in cells[1:]) for k in range(len(header))]
    lines = ["  ".join(c.ljust(w) if lft else c.rjust(w)
                       for c, w, lft in zip(r, widths, left, strict=True)) for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def mode_table(rows: list[dict]) -> str:
    """Rows of :meth:`Campbell.mode_table` as text."""
    return _table(
        [[r["mode"], r["kind"], f"{round(r['whirl_hz'], 1) + 0.0:.1f}",
          f"{round(r['whirl_rpm']) + 0.0:.0f}",
          f"{r['decay']:.4g}", f"{r['damping_ratio']:.3f}"] for r in rows],
        ["mode", "kind", "whirl [Hz]", "whirl [rpm]", "decay [1/s]", "damping [-]"],
    )


def stability_verdict(result) -> str:
    """One line: stable over the sweep, or where and which mode goes unstable first."""
    rpm = result.speeds / RPM
    span = f"{rpm[0]:.0f}-{rpm[-1]:.0f} rpm"
    decay = result.decay
    if np.all(result.stable):
        i, j = np.unravel_index(np.argmin(decay), decay.shape)
        return (f"STABLE over {span}: least decay {decay[i, j]:.3g} 1/s "
                f"(mode {j}, {result.kind[j]}, {result.whirl_hz[i, j]:.0f} Hz at {rpm[i]:.0f} rpm)")
    i = int(np.flatnonzero(~result.stable)[0])
    j = int(np.argmin(decay[i]))
    return (f"UNSTABLE at {rpm[i]:.0f} rpm (first of {span}): mode {j} ({result.kind[j]}, "
            f"{result.whirl_hz[i, j]:.0f} Hz) decay {decay[i, j]:.3g} 1/s")


def critical_speed_lines(result) -> str:
    crit = result.critical_speeds / RPM
    if not crit.size:
        return "Critical speeds: none in the sweep"
    parts = [f"{c:.0f} rpm (mode {j})" for c, j in zip(crit, result.critical_speed_modes,
                                                         strict=True)]
    return "Critical speeds: " + ", ".join(parts)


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
    p.add_argument("machine", type=Path, help="machine description (YAML, see API.md)")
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
    p.add_argument("--out", type=Path, default=None, help="output folder (default out/COMMAND)")
    return p


def _write(result, out: Path, stem: str, plot: Callable[[Path], Path] | None = None,
           recording=None) -> list[Path]:
    """CSV, JSON and PNG of ``result`` inside ``out`` (stems from machine data sanitised,
    every path checked to resolve inside ``out``)."""
    stem = safe_stem(stem)
    files = [result.to_csv(inside(out, f"{stem}.csv")),
             result.to_json(inside(out, f"{stem}.json")),
             (plot or result.plot)(inside(out, f"{stem}.png"))]
    if recording is not None:
        result.log_to(recording)
    return files


def _with_rrd(out: Path, command: str, machine: Machine, body) -> list[Path]:
    from .rerun_views import recording_to_file  # rerun loads only when there is output

    rrd = inside(out, f"{safe_stem(command)}.rrd")
    recording = recording_to_file(rrd, f"amb_analysis_{command}_{machine.name}")
    try:
        files = body(recording)
    finally:
        recording.disconnect()
    return [*files, rrd]


def run_campbell(machine, args, parser, out, eigenloci=False):
    speeds = _linspace(args.speeds or (0.0, 20000.0, 41), "--speeds", parser)
    fn = eigen_loci if eigenloci else campbell
    name = "eigenloci" if eigenloci else "campbell"
    result = fn(machine, speeds * RPM, progress=Progress(f"{name}: speeds"))
    lines = [f"{machine.name}: {'velocity eigen loci' if eigenloci else 'Campbell diagram'}, "
             f"{speeds[0]:.0f}-{speeds[-1]:.0f} rpm, {speeds.size} speeds, "
             f"{len(result.kind)} tracked modes",
             f"Modes at {speeds[0]:.0f} rpm:", mode_table(result.mode_table(0)),
             critical_speed_lines(result), "Stability: " + stability_verdict(result)]
    files = _with_rrd(out, name, machine, lambda rec: _write(
        result, out, name, lambda p: result.plot(p, max_whirl_hz=args.max_whirl_hz), rec))
    return lines, files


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
    imax = np.abs(result.current).max(axis=0) if result.current.size else []
    lines = [f"{machine.name}: unbalance response, {speeds[0]:.0f}-{speeds[-1]:.0f} rpm, "
             f"{speeds.size} speeds",
             _table(rows, ["node", "peak |Z| [um]", "at [rpm]"]),
             "Peak control current: " + (", ".join(
                 f"{b} {i:.3g} A" for b, i in zip(result.bearings, imax, strict=True)) or "-"),
             "Critical speeds: " + (", ".join(f"{c:.0f} rpm" for c in crit) or "none")]
    from .figures import plot_unbalance_response

    files = _with_rrd(out, "unbalance", machine, lambda rec: _write(
        result, out, "unbalance",
        lambda p: plot_unbalance_response(result, p, critical_speeds_rpm=crit), rec))
    return lines, files


def run_static(machine, args, parser, out):
    result = static_response(machine, args.speed_rpm * RPM)
    z = result.displacement
    rows = [[k, f"{result.positions[k] * 1e3:.1f}", f"{z[k].real * 1e6:.3f}",
             f"{z[k].imag * 1e6:.3f}"] for k in range(z.size)]
    lines = [f"{machine.name}: static deflection at {args.speed_rpm:.0f} rpm",
             _table(rows, ["node", "z [mm]", "x [um]", "y [um]"])]
    for b, s, i in zip(result.bearings, result.sensor_displacement, result.current, strict=True):
        lines.append(f"Bearing {b}: sensor displacement {abs(s) * 1e6:.3g} um, "
                     f"static current x {i.real:+.3f} A, y {i.imag:+.3f} A")
    files = _with_rrd(out, "static", machine, lambda rec: _write(result, out, "static",
                                                                 recording=rec))
    return lines, files


def run_rootlocus(machine, args, parser, out):
    gains = _linspace(args.gains or (0.1, 3.0, 59), "--gains", parser)
    result = root_locus(machine, args.speed_rpm * RPM, gains,
                        progress=Progress("rootlocus: gains"))
    summary = result.summary()
    limits = summary["stability_limits"]
    unity = summary["stable_at_unity"]
    lines = [f"{machine.name}: root locus at {args.speed_rpm:.0f} rpm, loop gain x "
             f"{gains[0]:g}..{gains[-1]:g} ({gains.size} factors)",
             "Stability limits (gain factor): " + (", ".join(f"{g:.3g}" for g in limits)
                                                   or "none in the range"),
             "At unity gain: " + ({True: "stable", False: "UNSTABLE",
                                   None: "not in the range"}[unity])]
    i = int(np.argmin(np.abs(gains - 1.0)))
    s = result.eigenvalues[i]
    order = np.argsort(-s.real)[:8]
    lines.append(f"Least damped modes at gain x {gains[i]:g}:")
    lines.append(_table([[j, result.kind[j], f"{s[j].real:.4g}",
                          f"{s[j].imag / (2 * np.pi):.1f}"] for j in order],
                        ["mode", "kind", "Re s [1/s]", "Im s [Hz]"]))
    files = _with_rrd(out, "rootlocus", machine, lambda rec: _write(result, out, "rootlocus",
                                                                    recording=rec))
    return lines, files


def run_sensitivity(machine, args, parser, out):
    freqs = _linspace(args.frequencies or (1.0, 5000.0, 2000), "--frequencies", parser,
                      log=True)
    names = [args.bearing] if args.bearing else [b.name for b in machine.magnetic_bearings]
    if not names:
        raise ValueError("magnetic_bearings: the machine has no magnetic bearing")
    results = [sensitivity(machine, n, freqs, args.speed_rpm * RPM, args.axis) for n in names]
    rows = [[r.bearing, r.axis, f"{r.peak:.3f}", f"{20 * np.log10(r.peak):.2f}",
             f"{r.peak_frequency_hz:.1f}", r.zone] for r in results]
    lines = [f"{machine.name}: sensitivity at {args.speed_rpm:.0f} rpm, "
             f"{freqs[0]:g}-{freqs[-1]:g} Hz ({freqs.size} frequencies)",
             _table(rows, ["bearing", "axis", "peak |S|", "peak [dB]", "at [Hz]",
                           "ISO 14839-3 zone"])]

    def body(rec):
        files = []
        for r in results:
            files += _write(r, out, f"sensitivity_{r.bearing}_{r.axis}", recording=rec)
        return files

    return lines, _with_rrd(out, "sensitivity", machine, body)


RUNNERS = {
    "campbell": run_campbell,
    "eigenloci": lambda *a: run_campbell(*a, eigenloci=True),
    "unbalance": run_unbalance,
    "static": run_static,
    "rootlocus": run_rootlocus,
    "sensitivity": run_sensitivity,
}


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        machine = Machine.from_yaml(args.machine)
    except MachineError as exc:
        print(f"error: bad machine file: {_one_line(exc)}", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else Path("out") / args.command
    try:
        lines, files = RUNNERS[args.command](machine, args, parser, out)
    except (MachineError, ValueError) as exc:
        print(f"error: {args.command}: {_one_line(exc)}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    print("Wrote " + ", ".join(str(f) for f in files))
    return 0


if __name__ == "__main__":
    sys.exit(main())
