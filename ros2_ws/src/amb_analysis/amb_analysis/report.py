"""The design-audit report of a machine: one self-contained HTML page.

:func:`design_report` runs the analyses an AMB design review asks for and
:func:`write_report` writes ``report.html`` (figures embedded as base64 PNG, no external
file, no script from elsewhere) and ``report.json`` (the same verdicts and numbers).
Verdicts come first, in this order: stability of the closed loop over the sweep, API 617
separation margins and clearance use (needs the operating range), ISO 14839-3 zones of
the sensitivity peaks, ISO 14839-2 zones of the unbalance orbits. An unstable loop gets
"unstable" in place of every zone and pass.

Sweep: 0 to ``max(20 000 rpm, 1.3 n_mcs)`` (past API 617's largest 26 % margin above the
operating range), 61 speeds for the eigenvalues and 201 for the responses.
"""

from __future__ import annotations

import base64
import html
import io
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from amb_model.machine import Machine
from amb_model.plausibility import plausibility_warnings
from amb_model.rotor_properties import bearing_span, rotor_length, rotor_mass

from . import export
from .api617 import Api617Audit, api617
from .campbell import CRITICAL_DAMPING_RATIO, Campbell, campbell, eigen_loci
from .iso14839 import UNSTABLE
from .response import UnbalanceResponse, unbalance_response
from .sensitivity import Sensitivity, sensitivity, sensitivity_axes
from .tables import critical_speed_lines, damping_text, stability_verdict
from .units import RPM, RPM_PER_RAD_S

N_EIGEN_SPEEDS = 61
N_RESPONSE_SPEEDS = 201
FREQUENCIES_HZ = np.logspace(0.0, np.log10(5000.0), 1200)


@dataclass
class DesignReport:
    """Everything the page shows; ``verdicts`` rows are (check, verdict, detail)."""

    machine: Machine
    operating_range_rpm: tuple[float, float] | None
    campbell: Campbell
    eigen_loci: Any
    unbalance: UnbalanceResponse | None
    sensitivities: list[Sensitivity]
    audit: Api617Audit | None
    warnings: list[str]
    verdicts: list[tuple[str, str, str]] = field(default_factory=list)

    @property
    def stable(self) -> bool:
        return bool(np.all(self.campbell.stable))

    def summary(self) -> dict[str, Any]:
        m = self.machine
        return {
            "machine": m.name,
            "stable": self.stable,
            "verdicts": [{"check": c, "verdict": v, "detail": d} for c, v, d in self.verdicts],
            "rotor_mass_kg": rotor_mass(m), "rotor_length_m": rotor_length(m),
            "bearing_span_m": bearing_span(m),
            "operating_range_rpm": list(self.operating_range_rpm)
            if self.operating_range_rpm else None,
            "plausibility_warnings": self.warnings,
            "campbell": self.campbell.summary(),
            "sensitivity": [s.summary() for s in self.sensitivities],
            "api617": self.audit.summary() if self.audit else None,
        }


def design_report(machine: Machine, operating_range_rpm: tuple[float, float] | None = None,
                  progress=None) -> DesignReport:
    """Run the analyses of the report (see the module docstring)."""
    top = max(20000.0, 1.3 * operating_range_rpm[1]) if operating_range_rpm else 20000.0
    eig_speeds = np.linspace(0.0, top, N_EIGEN_SPEEDS) * RPM
    resp_speeds = np.linspace(0.0, top, N_RESPONSE_SPEEDS) * RPM
    c = campbell(machine, eig_speeds, progress=progress)
    loci = eigen_loci(machine, eig_speeds)
    unb = None
    audit = None
    if machine.unbalance:
        nodes = sorted({b.sensor_node for b in machine.magnetic_bearings}
                       | {u.node for u in machine.unbalance})
        unb = unbalance_response(machine, resp_speeds, nodes)
        if operating_range_rpm and machine.magnetic_bearings:
            audit = api617(machine, resp_speeds, operating_range_rpm)
    sens_speeds = [0.0] + ([operating_range_rpm[1] * RPM] if operating_range_rpm else [])
    sens = [sensitivity(machine, b.name, FREQUENCIES_HZ, speed=w, axis=axis)
            for w in sens_speeds for b in machine.magnetic_bearings
            for axis in sensitivity_axes(machine)]
    rep = DesignReport(machine, operating_range_rpm, c, loci, unb, sens, audit,
                       plausibility_warnings(machine))
    rep.verdicts = _verdicts(rep)
    return rep


def _verdicts(rep: DesignReport) -> list[tuple[str, str, str]]:
    c = rep.campbell
    rows = [("Stability of the closed loop", "PASS" if rep.stable else "FAIL",
             stability_verdict(c))]
    if rep.audit is None:
        why = ("no operating range given (--operating-range N_MIN N_MCS)"
               if rep.operating_range_rpm is None else "no unbalance or no magnetic bearing")
        rows.append(("API 617 separation margins", "NOT ASSESSED", why))
        rows.append(("API 617 vibration limit", "NOT ASSESSED", why))
        rows.append(("API 617 clearance use (75 %)", "NOT ASSESSED", why))
    else:
        a = rep.audit
        if not a.stable_everywhere:
            rows.append(("API 617 separation margins", "FAIL", "loop unstable: no margin"))
        else:
            bad = [r for r in a.criticals if not r["passes"]]
            rows.append(("API 617 separation margins", "PASS" if not bad else "FAIL",
                         f"{len(a.criticals)} critical speed(s), {len(bad)} failing"))
        ok = all(b["vibration_passes"] for b in a.bearings)
        rows.append(("API 617 vibration limit", "PASS" if ok else "FAIL", ", ".join(
            f"{b['bearing']} {b['scaled_pp_in_range_m'] * 1e6:.3g} um p-p" for b in a.bearings)
            + f" under Ua in the range; limit {a.bearings[0]['vibration_limit_pp_m'] * 1e6:.3g}"
            " um p-p" if a.bearings else "no bearing"))
        uses = [b for b in a.bearings if b["clearance_use"] is not None]
        if not uses:
            rows.append(("API 617 clearance use (75 %)", "NOT ASSESSED",
                         "no bearing defines its auxiliary-bearing clearance"))
        else:
            ok = all(b["clearance_passes"] for b in uses)
            rows.append(("API 617 clearance use (75 %)", "PASS" if ok else "FAIL",
                         ", ".join(f"{b['bearing']} {100 * b['clearance_use']:.1f} %"
                                   for b in uses) + " of the clearance under Ua"))
    zones = [s.zone for s in rep.sensitivities]
    if zones:
        if UNSTABLE in zones:
            v = "FAIL"
        elif all(z in "AB" for z in zones):
            v = "PASS"
        else:
            v = "FAIL"
        rows.append(("ISO 14839-3 sensitivity zones", v, ", ".join(
            f"{s.bearing}.{s.axis} at {s.speed * RPM_PER_RAD_S:.0f} rpm: {s.zone}"
            for s in rep.sensitivities) + " (A or B required for continuous operation)"))
    if rep.audit is not None:
        z = [(b["bearing"], b["iso14839_2_zone"]) for b in rep.audit.bearings
             if b["iso14839_2_zone"] is not None]
        if z:
            ok = all(zz in ("A", "B") for _, zz in z)
            rows.append(("ISO 14839-2 unbalance orbits", "PASS" if ok else "FAIL",
                         ", ".join(f"{n}: zone {zz}" for n, zz in z)
                         + " (machine-file unbalance, operating range)"))
        else:
            rows.append(("ISO 14839-2 unbalance orbits", "NOT ASSESSED",
                         "no auxiliary-bearing clearance in the machine file"))
    else:
        rows.append(("ISO 14839-2 unbalance orbits", "NOT ASSESSED",
                     "needs the operating range and the clearances"))
    return rows


def _png(plot, result, **kw) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        path = plot(result, Path(tmp) / "f.png", **kw)
        return base64.b64encode(path.read_bytes()).decode("ascii")


def _figure_html(caption: str, data: str) -> str:
    return (f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _per_axis(coefficients) -> list[str]:
    """ki and ks of a bearing: one value, or "x / y" when they differ by axis."""
    (kix, ksx), (kiy, ksy) = coefficients
    return [f"{a:.4g}" if a == b else f"{a:.4g} / {b:.4g} (x / y)"
            for a, b in ((kix, kiy), (ksx, ksy))]


def _table_html(header: list[str], rows: list[list[Any]], classes=None) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = []
    for k, r in enumerate(rows):
        cls = f' class="{classes[k]}"' if classes and classes[k] else ""
        body.append(f"<tr{cls}>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r)
                    + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _fmt(x, spec: str = ".3g", none: str = "–") -> str:
    return none if x is None else format(x, spec)


_CSS = """
body{font-family:sans-serif;max-width:1100px;margin:1em auto;color:#222}
h1{font-size:1.5em} h2{border-bottom:1px solid #ccc;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0;font-size:.9em}
td,th{border:1px solid #bbb;padding:3px 8px;text-align:left}
th{background:#eee} tr.pass td:nth-child(2){background:#d9f2d9;font-weight:bold}
tr.fail td:nth-child(2){background:#f9d0d0;font-weight:bold}
tr.na td:nth-child(2){background:#eee} .warn{background:#fff5cc;padding:.4em}
figure{margin:1em 0} img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.85em;color:#555}
"""

# Marks the body once every image has decoded: data-images="loaded/total" (used by the
# headless-browser test and harmless otherwise).
_SCRIPT = """
<script>
window.addEventListener('load', function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) {
    var good = imgs[i].complete && imgs[i].naturalWidth > 0;
    imgs[i].setAttribute('data-loaded', good ? 'yes' : 'no');
    if (good) ok++;
  }
  document.body.setAttribute('data-images', ok + '/' + imgs.length);
});
</script>
"""


def render_html(rep: DesignReport) -> str:
    """The report page as one HTML string."""
    from . import figures

    m = rep.machine
    cls = {"PASS": "pass", "FAIL": "fail"}
    parts = [f"<h1>Design audit: {html.escape(m.name)}</h1>", "<h2>Verdicts</h2>",
             _table_html(["check", "verdict", "detail"], [list(v) for v in rep.verdicts],
                         [cls.get(v[1], "na") for v in rep.verdicts])]
    if rep.warnings:
        parts.append('<div class="warn"><b>Plausibility warnings</b> (the machine file may '
                     "be mistyped):<ul>" + "".join(f"<li>{html.escape(w)}</li>"
                                                   for w in rep.warnings) + "</ul></div>")
    parts += ["<h2>Machine</h2>", _table_html(["quantity", "value"], [
        ["rotor mass (shaft and concentrated masses)", f"{rotor_mass(m):.3f} kg"],
        ["rotor length", f"{rotor_length(m) * 1e3:.1f} mm"],
        ["bearing span (outermost actuators)", f"{bearing_span(m) * 1e3:.1f} mm"],
        ["rotor nodes / elements", f"{m.n_nodes} / {m.rotor.n_elements}"],
        ["retained modes (model.n_modes)", str(m.model.n_modes or "all")],
        ["operating range", (f"{rep.operating_range_rpm[0]:.0f}–"
                             f"{rep.operating_range_rpm[1]:.0f} rpm")
         if rep.operating_range_rpm else "not given"]]),
        _table_html(["bearing", "actuator node", "sensor node", "ki [N/A]", "ks [N/m]",
                     "aux. clearance [µm]"],
                    [[b.name, b.actuator_node, b.sensor_node,
                      *_per_axis(b.axis_coefficients),
                      _fmt(b.clearance * 1e6 if b.clearance else None, ".0f")]
                     for b in m.magnetic_bearings])]
    c = rep.campbell
    parts += ["<h2>Stability and critical speeds</h2>",
              f"<p>{html.escape(stability_verdict(c))}</p>",
              f"<p>{html.escape(critical_speed_lines(c))}</p>",
              _table_html(["mode", "kind", "whirl [Hz]", "decay [1/s]", "damping ratio"],
                          [[r["mode"], r["kind"], f"{r['whirl_hz']:.1f}", f"{r['decay']:.4g}",
                            damping_text(r['damping_ratio'])] for r in c.mode_table(0)
                           if "controller" not in r["kind"]][:12]),
              "<p>Closed-loop mechanical modes at rest (controller modes left out). "
              f"Critical speeds are 1x crossings of modes with damping ratio below "
              f"{CRITICAL_DAMPING_RATIO:g} (API 684).</p>",
              _figure_html("Campbell diagram and decay rates", _png(figures.plot_campbell, c)),
              _figure_html("Velocity eigen loci with a zoom on the lightly damped modes",
                           _png(figures.plot_eigen_loci, rep.eigen_loci))]
    if rep.unbalance is not None:
        crit = c.critical_speeds * RPM_PER_RAD_S
        parts += ["<h2>Unbalance response (machine-file unbalance)</h2>",
                  _figure_html("Unbalance response: 0-peak amplitude with clearances, phase, "
                               "control current", _png(figures.plot_unbalance_response,
                                                       rep.unbalance,
                                                       critical_speeds_rpm=crit))]
    parts.append("<h2>API 617</h2>")
    a = rep.audit
    if a is None:
        parts.append("<p>Not assessed: give the operating range "
                     "(<code>--operating-range N_MIN N_MCS</code>).</p>")
    else:
        parts += [f"<p>Unbalance amount Ua = 2 Ur, Ur = 6350 W / N_mc: W = "
                  f"{a.journal_static_load_kg:.3f} kg, N_mc = {a.operating_speed_range_rpm[1]:.0f}"
                  f" rpm, Ua = {a.unbalance_amount * 1e6:.4g} g·mm (= {a.unbalance_amount:.4g}"
                  f" kg m); the machine's unbalance scaled by {a.unbalance_scale:.4g}.</p>",
                  _table_html(["critical speed [rpm]", "mode", "ζ", "AF", "side",
                               "margin [%]", "required [%]", "verdict"],
                              [[f"{r['speed_rpm']:.0f}", r["mode"],
                                damping_text(r['damping_ratio']),
                                _fmt(r["amplification_factor"], ".2f"), r["side"],
                                f"{r['separation_margin_pct']:.1f}",
                                f"{r['required_margin_pct']:.1f}", r["verdict"]]
                               for r in a.criticals]),
                  _table_html(["bearing", "static load [kg]", "p-p under Ua in range [µm]",
                               "vibration limit p-p [µm]", "peak under Ua [µm]",
                               "75 % clearance [µm]", "clearance use", "verdict"],
                              [[b["bearing"], f"{b['static_load_kg']:.3f}",
                                f"{b['scaled_pp_in_range_m'] * 1e6:.3g}",
                                f"{b['vibration_limit_pp_m'] * 1e6:.3g}",
                                f"{b['scaled_peak_m'] * 1e6:.3g}",
                                _fmt(b["limit_m"] * 1e6 if b["limit_m"] else None, ".0f"),
                                _fmt(100 * b["clearance_use"] if b["clearance_use"] is not None
                                     else None, ".1f") + " %",
                                {True: "pass", False: "fail", None: "–"}[
                                    b["clearance_passes"] if b["vibration_passes"] else False]]
                               for b in a.bearings]),
                  _figure_html("API 617: response to Ua against 75 % of the clearances, "
                               "required margins", _png(figures.plot_api617, a))]
    parts += ["<h2>ISO 14839-3: sensitivity</h2>",
              _table_html(["bearing", "speed [rpm]", "stable", "peak |S|", "peak [dB]",
                           "at [Hz]", "zone"],
                          [[f"{s.bearing}.{s.axis}", f"{s.speed * RPM_PER_RAD_S:.0f}",
                            "yes" if s.stable else "NO", f"{s.peak:.2f}",
                            f"{20 * np.log10(s.peak):.1f}", f"{s.peak_frequency_hz:.0f}",
                            s.zone] for s in rep.sensitivities])]
    for s in rep.sensitivities[:2]:
        parts.append(_figure_html(f"Sensitivity {s.bearing}.{s.axis} at "
                                  f"{s.speed * RPM_PER_RAD_S:.0f} rpm",
                                  _png(figures.plot_sensitivity, s)))
    if a is not None:
        parts += ["<h2>ISO 14839-2: unbalance orbits</h2>",
                  _table_html(["bearing", "largest orbit in the range, 0-peak [µm]",
                               "clearance [µm]", "ratio", "zone"],
                              [[b["bearing"], f"{b['iso14839_2_displacement_m'] * 1e6:.3g}",
                                _fmt(b["clearance_m"] * 1e6 if b["clearance_m"] else None, ".0f"),
                                _fmt(b["iso14839_2_displacement_m"] / b["clearance_m"]
                                     if b["clearance_m"] else None, ".3f"),
                                _fmt(b["iso14839_2_zone"], "s")] for b in a.bearings]),
                  "<p>Zones: A &lt; 0.3, B &lt; 0.4, C &lt; 0.5 of the auxiliary-bearing "
                  "clearance, D above.</p>"]
    page = "\n".join(parts)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>Design audit: {html.escape(m.name)}</title><style>{_CSS}</style>"
            f"</head><body>\n{page}\n{_SCRIPT}</body></html>\n")


def write_report(rep: DesignReport, out: str | Path) -> list[Path]:
    """``out/report.html`` and ``out/report.json``; returns both paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    page = out / "report.html"
    doc = export.write_json(out / "report.json", rep.summary())
    buf = io.StringIO(render_html(rep))
    page.write_text(buf.getvalue(), encoding="utf-8")
    return [page, doc]
