"""The twin demo's summary and verdict (pure: from the plan, the run's data and the
recorders' accounts; no ROS import)."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from amb_analysis.run_plan import RPM, Plan
from amb_analysis.tables import critical_speed_lines, mode_table, stability_verdict

from .demo_client import ANALYSES, Peak


@dataclass
class Run:
    """What a demo run started and saw."""

    nodes: list = field(default_factory=list)  # supervisor.NodeProcess
    client: object | None = None  # demo_client.DemoClient
    t_start: float = 0.0
    t_first: float | None = None
    t_end: float | None = None
    codes: dict[str, int | None] = field(default_factory=dict)
    recorded: dict[str, int] | None = None  # orbit rows per bearing read back from the .rrd
    recorders: dict[str, dict] = field(default_factory=dict)  # name -> its account
    problems: list[str] = field(default_factory=list)


def _um(x: float) -> str:
    return f"{x * 1e6:.1f}"


def _table(rows: list[list[str]], header: list[str], indent: str = "    ") -> list[str]:
    cells = [header] + rows
    w = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w[i]) if i == 0 else c.rjust(w[i]) for i, c in enumerate(r))
             for r in cells]
    lines.insert(1, "  ".join("-" * x for x in w))
    return [indent + line for line in lines]


def recording_line(name: str, acc: dict | None, plan: Plan) -> str:
    """One recorder's account: samples recorded / expected, gaps, the first gap."""
    if acc is None:
        return f"{name}: no account (the recorder wrote no summary)"
    text = f"{name}: {acc['stored']}/{plan.steps} samples recorded, "
    gap = acc.get("first_gap")
    if not acc["missing"]:
        text += "0 lost, no gap"
    else:
        dt = acc.get("dt_ns") or round(plan.dt * 1e9)
        text += (f"{acc['missing']} lost in {acc['gaps']} gaps (the first: {gap['missing']} "
                 f"after sample {round(gap['after_ns'] / dt)})")
    first = acc.get("first_ns")
    if first:
        text += f"; first sample stored: {round(first / round(plan.dt * 1e9))}"
    return text


def read_account(path: Path) -> dict | None:
    """A recorder's JSON account, None if absent or unreadable."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def recording_problems(name: str, acc: dict | None, plan: Plan) -> list[str]:
    """What is wrong with one recorder's account of a run of ``plan.steps`` samples."""
    if acc is None:
        return [f"{name} wrote no account of its recording"]
    dt = round(plan.dt * 1e9)
    out = []
    if acc["missing"]:
        gap = acc["first_gap"]
        out.append(f"{name} lost {acc['missing']} samples in {acc['gaps']} gaps (the first "
                   f"{gap['missing']} after sample {round(gap['after_ns'] / dt)})")
    if acc.get("first_ns") not in (0, None):
        out.append(f"{name} missed the first {round(acc['first_ns'] / dt)} samples")
    if acc.get("restarts"):
        out.append(f"{name} saw the model start again from sample 0 "
                   f"{acc['restarts']} times")
    if acc["stored"] < plan.steps:
        out.append(f"{name} recorded {acc['stored']} samples, expected {plan.steps}")
    return out


def verdict(plan: Plan, run: Run, rrd: Path) -> list[str]:
    """Every reason the run is not a success (empty: OK): a failed analysis, a step taken
    without its answer, a fault the model reported, a touchdown, a recording gap or a short
    recording."""
    c = run.client
    out = []
    if any(not d.get("success") for d in c.results.values()):
        out.append("an analysis failed")
    key, unanswered = c.step_policy_counts()
    if unanswered:
        out.append(f"the model stepped {unanswered} samples without their answer ({key})")
    for text in c.faults:
        out.append(f"the model reported a fault: {text}")
    touched = {b: n for b, n in sorted(c.touchdown.items()) if n}
    if touched:
        out.append("the rotor touched the auxiliary bearing (" + ", ".join(
            f"{b}: {n} samples" for b, n in touched.items()) + ")")
    for name, acc in sorted(run.recorders.items()):
        out += recording_problems(name, acc, plan)
    if run.recorded is None:
        out.append(f"no recording at {rrd}")
    elif set(run.recorded) != set(plan.clearance) or min(run.recorded.values()) < plan.steps:
        out.append(f"the recording {rrd} has {run.recorded} orbit samples, expected "
                   f"{plan.steps} per bearing")
    return out


def summary_lines(plan: Plan, run: Run, out: Path) -> list[str]:
    c = run.client
    res = c.results if c else {}
    lines = ["", f"== summary: {plan.machine.name}"]
    # modes
    rows = plan.campbell.mode_table(0)
    mech = [r for r in rows if "controller" not in r["kind"]][:6]
    lines.append("  closed-loop modes at rest (lowest mechanical; rigid-body: "
                 + ", ".join(str(j) for j in plan.rigid_modes) + "):")
    lines += ["    " + t for t in mode_table(mech).splitlines()]
    # critical speeds and stability
    camp = res.get("campbell", {})
    if camp.get("success"):
        crit = camp["summary"]["critical_speeds_rpm"]
        text = ", ".join(f"{x:.0f}" for x in crit) or "none"
        lines.append(f"  critical speeds (analysis node): {text} rpm; rigid-body: "
                     + ", ".join(f"{x / RPM:.0f}" for x in plan.rigid_critical) + " rpm")
        camp_json = next((f for f in camp.get("files", []) if f.endswith(".json")), None)
        if camp_json:
            try:
                doc = json.loads(Path(camp_json).read_text())
                span = doc["speeds_rpm"]
                lines.append(f"  stability (analysis node): "
                             f"{'STABLE' if doc['stable_everywhere'] else 'UNSTABLE'} over "
                             f"{span[0]:.0f}-{span[1]:.0f} rpm, least decay "
                             f"{doc['min_decay']:.3g} 1/s")
            except (OSError, KeyError, ValueError):
                pass
    else:
        lines.append(f"  {critical_speed_lines(plan.campbell)} "
                     f"(offline; analysis node: {camp.get('error', 'no answer')})")
    lines.append(f"  stability (offline): {stability_verdict(plan.campbell)}")
    lines.append(f"  sampled loop at dt {plan.dt * 1e6:g} us: least decay "
                 f"{plan.dt_decay:.3g} 1/s over 0-{plan.top / RPM:.0f} rpm")
    rl = res.get("root_locus", {})
    if rl.get("success"):
        lim = rl["summary"]["stability_limits"]
        lines.append("  root locus at rest: loop gain factors where stability changes: "
                     + (", ".join(f"{g:.3g}" for g in lim) or "none in the range"))
    # sensitivity
    sens = res.get("sensitivity", {})
    if sens.get("success"):
        lines.append("  sensitivity (ISO 14839-3): " + "; ".join(
            f"{b} peak {v['peak']:.2f} at {v['peak_frequency_hz']:.0f} Hz, zone {v['zone']}"
            for b, v in sens["summary"].items()))
    unb = res.get("unbalance_response", {})
    if unb.get("success"):
        lines.append("  unbalance response peaks: " + "; ".join(
            f"node {p['node']} {_um(p['amplitude_m'])} um at {p['speed_rpm']:.0f} rpm"
            for p in unb["summary"]["peaks"]))
    st = res.get("static_response", {})
    if st.get("success"):
        lines.append(f"  static response: largest displacement "
                     f"{st['summary']['max_displacement_m'] * 1e6:.3f} um")
    el = res.get("eigen_loci", {})
    if el.get("success"):
        lines.append(f"  eigen loci: {el['summary']['n_modes']} closed-loop modes tracked")
    failed = [f"{n}: {d.get('error', '?')}" for n, d in res.items() if not d.get("success")]
    missing = [n for n in ANALYSES if n not in res]
    # run
    if c is not None:
        span = (run.t_end or time.monotonic()) - (run.t_first or time.monotonic())
        cur = c.currents
        key, unanswered = c.step_policy_counts()
        lines.append(f"  run: {c.samples}/{plan.steps} samples ({c.samples * plan.dt:.3g} s "
                     f"rotor time) in {span:.1f} s wall "
                     f"({c.samples / max(span, 1e-9):.0f} samples/s); late "
                     f"{cur.get('late', '?')}, missing {cur.get('missing', '?')}"
                     + (f", unanswered steps {unanswered}" if key == "unanswered_steps"
                        else ""))
        for text in c.faults:
            lines.append(f"  FAULT reported by the model: {text}")
        rows = []
        for b, cl in plan.clearance.items():
            lift = c.peaks["lift"].get(b, Peak())
            peak = c.peaks["run"].get(b, Peak())
            zl = c.zone["lift"].get(b, ("-", 0.0))[0]
            zr = c.zone["run"].get(b, ("-", 0.0))[0]
            rows.append([b, _um(cl), f"{_um(lift.radius)} ({lift.radius / cl:.0%})", zl,
                         f"{_um(peak.radius)} ({peak.radius / cl:.1%})",
                         f"{plan.speed_at(peak.sample) / RPM:.0f}" if peak.sample >= 0 else "-",
                         zr, str(c.touchdown.get(b, 0))])
        lines.append(f"  peak orbit vs clearance (lift-off: the first {plan.settle * 1e3:.0f} ms,"
                     f" up to {plan.speed_at(plan.lift_steps) / RPM:.0f} rpm; zones from "
                     f"/diagnostics):")
        lines += _table(rows, ["bearing", "clearance [um]", "lift-off peak [um]", "zone",
                               "run-up peak [um]", "at [rpm]", "zone", "touchdown"])
    # recordings
    lines.append("  recordings (each recorder's own account of /amb/sensors):")
    for name, acc in sorted(run.recorders.items()):
        lines.append("    " + recording_line(name, acc, plan))
    # files
    rrd = out / "demo.rrd"
    if run.recorded is not None:
        lines.append(f"  orbits: {rrd} ("
                     + ", ".join(f"{b}: {n} samples" for b, n in sorted(run.recorded.items()))
                     + ")")
    n_files = sum(len(d.get("files", [])) for d in res.values())
    lines.append(f"  analyses: {len(res) - len(failed)}/{len(ANALYSES)} answered, "
                 f"{n_files} files in {out / 'analysis'}")
    for text in failed:
        lines.append(f"  analysis FAILED: {text}")
    if missing:
        lines.append(f"  analyses not answered: {', '.join(missing)}")
    return lines
