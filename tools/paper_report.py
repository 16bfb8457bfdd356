"""`make paper`: the paper's numerical example on config/machines/five_axis_motor.yaml.

Writes docs/paper/: README.md (report, the Fig. 3 mode tables inside it), PNG figures
(Campbell + decay of Fig. 4, eigen loci of Fig. 5, unbalance response of Fig. 6,
retained-modes study). Reads the YAML only; the calibration is tools/calibrate_paper.py.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import linear_sum_assignment  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import calibrate_paper as cp  # noqa: E402

import amb_analysis as aa  # noqa: E402
from amb_model.machine import Machine  # noqa: E402

OUT = ROOT / "docs" / "paper"
RPM = np.pi / 30.0
DPI = 110
WORK_RPM = 40_000.0
F_INTEREST_HZ = 1000.0  # modes of interest: |whirl| below this (covers the 2nd flexible)


def fig_campbell(c, path):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    rpm = c.speeds / RPM
    for j, k in enumerate(c.kind):
        w = c.whirl[:, j] * 30 / np.pi
        if not (np.abs(w) < 70_000).any():
            continue
        style = "-" if k.startswith("forward") else "--"
        col = "C3" if "controller" in k else ("C0" if k.startswith("forward") else "C2")
        a1.plot(rpm, w, style, color=col, lw=1.2)
        if "controller" not in k and np.abs(c.decay[:, j]).max() < 200:
            a2.plot(rpm, c.decay[:, j], style, color=col, lw=1.2)
    a1.plot(rpm, rpm, "k:", lw=1, label="1x")
    for s in c.critical_speeds:
        a1.axvline(s / RPM, color="0.8", lw=0.6)
    a1.set_ylim(-70_000, 70_000)
    a1.set_ylabel("whirl Im s [rpm]  (+ forward, - backward)")
    a1.set_title("Campbell diagram, n_modes = 5 (paper Fig. 4); red: controller modes")
    a2.axhline(0, color="k", lw=0.6)
    a2.set_ylabel("decay rate -Re s [1/s]")
    a2.set_xlabel("spin speed [rpm]")
    a2.set_title("decay rates (controller modes out of scale, as in the paper)")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig_loci(loci, path):
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.5))
    for i, sp in enumerate(loci.speeds):
        s = loci.eigenvalues[i]
        for ax in (a1, a2):
            col = plt.cm.viridis(i / max(len(loci.speeds) - 1, 1))
            ax.plot(s.real, s.imag, "o", ms=3, color=col,
                    label=f"{sp:.0f} rad/s" if ax is a1 else None)
    a1.set_xlim(-25_000, 500)
    a1.set_ylim(-7_000, 7_000)
    a1.set_title("velocity eigen loci (Fig. 5), 0-5000 rad/s step 1000")
    a2.set_xlim(-60, 10)
    a2.set_ylim(-7_000, 7_000)
    a2.set_title("zoom on the lightly damped modes")
    for ax in (a1, a2):
        ax.axvline(0, color="k", lw=0.6)
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("Im s [rad/s]")
    a1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig_unbalance(r, path, labels):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for j, lab in enumerate(labels):
        ax.semilogy(r.speeds / RPM, r.amplitude[:, j], label=lab)
    ax.set_xlabel("spin speed [rpm]")
    ax.set_ylabel("orbit amplitude [m]")
    ax.set_title("unbalance response, 1 um motor eccentricity (Fig. 6)")
    ax.grid(True, which="both", lw=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def retained_modes(machine, counts, speeds):
    """Max whirl-frequency and decay error of the modes of interest against the full model."""
    ref = {sp: aa.eigenvalues(machine.with_model(n_modes=None), sp) for sp in speeds}
    rows = []
    for n in counts:
        m = machine.with_model(n_modes=n)
        ef, ed, edrel, unstable = 0.0, 0.0, 0.0, False
        for sp in speeds:
            r = ref[sp]
            # lightly damped whirling modes (rigid-body and flexible, forward and backward);
            # the over-damped controller poles are compared in the mode table instead
            r = r[(np.abs(r.imag) < 2 * np.pi * F_INTEREST_HZ)
                  & (np.abs(r.imag) > 2 * np.pi * 20) & (-r.real < 0.5 * np.abs(r.imag))]
            s = aa.eigenvalues(m, sp)
            unstable |= bool(s.real.max() >= 0 and
                             (np.abs(s[s.real >= 0].imag) < 2 * np.pi * F_INTEREST_HZ).any())
            cost = np.abs(r[:, None] - s[None, :])
            ri, ci = linear_sum_assignment(cost)
            for a, b in zip(r[ri], s[ci], strict=True):
                ef = max(ef, abs(b.imag - a.imag) / abs(a.imag))
                ed = max(ed, abs(b.real - a.real))
                edrel = max(edrel, abs(b.real - a.real) / max(abs(a.real), 1e-9))
        rows.append((n, 100 * ef, ed, 100 * edrel, unstable))
    return rows


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(prog="python tools/paper_report.py",
                            description=__doc__.split("\n\n")[0]).parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    m = Machine.from_yaml(ROOT / "config" / "machines" / "five_axis_motor.yaml")
    full = m.with_model(n_modes=None)
    m5 = m.with_model(n_modes=5)
    vals_full = cp.metrics(full)
    vals_5 = cp.metrics(m5)

    # Fig. 4
    c5 = aa.campbell(m5, np.linspace(0, 60_000 * RPM, 241))
    fig_campbell(c5, OUT / "fig4_campbell.png")
    # Fig. 5
    loci = aa.eigen_loci(m5, np.arange(0.0, 5001.0, 1000.0))
    fig_loci(loci, OUT / "fig5_eigen_loci.png")
    # Fig. 6
    r = aa.unbalance_response(full, np.linspace(100 * RPM, 60_000 * RPM, 600), [6, 15])
    fig_unbalance(r, OUT / "fig6_unbalance.png",
                  ["motor centre, node 6 (paper node 7)", "sensor B, node 15 (paper node 16)"])
    # retained modes
    counts = list(range(3, 13))
    rows = retained_modes(m, counts, np.linspace(0, WORK_RPM * RPM, 9))
    fig, ax = plt.subplots(figsize=(6, 4))
    ns = [x[0] for x in rows]
    ax.semilogy(ns, [max(x[1], 1e-8) for x in rows], "o-", label="max whirl error [%]")
    ax.semilogy(ns, [max(x[3], 1e-8) for x in rows], "s-", label="max decay error [%]")
    ax.set_xlabel("retained modes n_modes")
    ax.set_title(f"retained modes vs full model, 0-{WORK_RPM:.0f} rpm, "
                 f"|f| < {F_INTEREST_HZ:.0f} Hz")
    ax.grid(True, which="both", lw=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "retained_modes.png", dpi=DPI)
    plt.close(fig)

    peaks = r.peaks()
    table = cp.residual_table(vals_full)
    n_ok = sum(row[7] for row in table)
    L = []
    L += ["# The paper's numerical example, reproduced on a reconstructed machine", "",
          "Generated by `make paper` (`tools/paper_report.py`) from "
          "`config/machines/five_axis_motor.yaml`. Nothing here needs running to be read.", "",
          "**The geometry is a reconstruction.** The paper publishes only results for its "
          "motor (22 beam elements, 3 masses, 2 radial AMBs, 46 DOFs Guyan-reduced to 23, PID "
          "per axis); its geometry and gains are not given. The YAML is a plausible motor "
          "rotor (steel shaft, laminated motor core lumped as a mass with no stiffness, AMB "
          "lamination stacks, thrust disk, coupling hub; sensors outboard of the actuators) "
          "whose free parameters were *fitted* to the paper's numbers by "
          "`tools/calibrate_paper.py` (see [calibration.md](calibration.md)). So agreement in "
          "the mode table and Table I **follows from the fit**; the Campbell curves between "
          "the fitted points, the eigen loci, the unbalance response, the backward modes, "
          "the stability over speed and the retained-modes result are **predictions** of the "
          "reconstructed model, comparable with the paper only qualitatively.", "",
          (f"**Calibration: {n_ok} of {len(table)} published numbers within tolerance** "
           "(residual table in [calibration.md](calibration.md))"
           + ("." if n_ok == len(table) else
              "; rows of the mode table below that miss their tolerance are not reproduced: "
              + ", ".join(f"`{row[0]}`" for row in table if not row[7]) + ".")
           + " The fit is the loop (PID per bearing, tau_s = tau_a tied, lead ratio >= 1.5) "
           "plus the layout's free inertia data; with 20 parameters for 18 numbers meeting "
           "them is expected once the model class allows it, so this agreement shows only "
           "that the paper's numbers are consistent with a plausible machine of this type. "
           "Not fitted, hence predictions: the Campbell curves between the fitted points, "
           "the backward modes, stability over 0-40 000 rpm (only constrained to hold at 5 "
           "speeds of the full model), the eigen loci, the unbalance response (Fig. 6) and "
           "the retained-modes study below (n_modes = 3..12 against the full 23-mode model)."),
          "",
          "## How the paper's numbers are read", "",
          "- Fig. 3 (b: open loop, free-free; c: with PID) lists per mode the **critical "
          "speed**: the spin speed where that mode's forward whirl equals the spin speed, so "
          "'rpm of a mode' = its whirl frequency there, in rpm. Its decay rate is taken at "
          "that speed.",
          "- Table I ('numerical') is the whirl frequency Im s / 2 pi **at standstill**. "
          "Hence 47.9 Hz (2874 rpm) at rest vs 2990 rpm (49.8 Hz) at the critical speed: the "
          "difference is the gyroscopic stiffening of the forward whirl (+4 %, +6 %, +3 %, "
          "+7 % for the four modes in the paper).",
          "- The controller modes (7290/7350 rpm, decay 20 930 1/s) are read as one heavily "
          "damped complex pair per rigid-body shape (cylindrical, conical): with the sensor and "
          "amplifier lags tied, tau_s = tau_a = tau, each loop gives (tau s + 1)^2 + L_hf = 0 "
          "near s = -1/tau, so s = (-1 +- j sqrt(L_hf)) / tau: the decay is 1/tau and the whirl "
          "is set by the high-frequency loop gain. With tau_s != tau_a by more than a few % the "
          "pair splits into two real poles, which is why the calibration ties them.",
          "- Material damping: the paper neglects it. Here a small rotating (internal) damping "
          f"C_r = beta K_shaft, beta = {cp.ROTATING_DAMPING:g} s, is kept so that the bending "
          "modes above the loop bandwidth (which the sensor/amplifier lags leave with negative "
          "loop damping) and the ~20 Guyan modes above 4 kHz are stable at 0-40 000 rpm. It "
          "does no work on a forward mode at its critical speed (whirl = spin), so every "
          "decay rate of the mode table is unaffected by it, and the higher critical speeds "
          "keep the negative decay rates the paper mentions.",
          "- Unbalance: me = m_core x 1 um at the motor centre, node 6 (0-based) = the "
          "paper's node 7 (1-based, Fig. 6 caption; the text's 'node 5' is taken as a slip). "
          "Right-hand sensor: node 15 (0-based) = paper node 16.", "",
          "## Fig. 3: mode table", "",
          "| mode | paper | model, full (23 modes) | model, n_modes = 5 | unit |",
          "|---|---|---|---|---|"]
    for key, target, unit, _tol, desc in cp.TARGETS:
        L.append(f"| {desc} | {target:.5g} | {vals_full.get(key, np.nan):.5g} | "
                 f"{vals_5.get(key, np.nan):.5g} | {unit} |")
    L += ["", "## Table I: standstill frequencies (Hz)", "",
          "| | 1 | 2 | 3 | 4 |", "|---|---|---|---|---|",
          "| experimental (paper) | 57 | (merged with 1) | 420 | 884 |",
          "| numerical (paper) | 47.9 | 60.8 | 419 | 855 |",
          "| this model (full) | " + " | ".join(f"{vals_full[k]:.1f}" for k in
                                               ("rest_r1", "rest_r2", "rest_f1", "rest_f2")) + " |",
          "", "As in the paper the two rigid-body modes lie close (here too their peaks merge "
          "in the response at the sensor, Fig. 6); the model, like the paper's, sits below the "
          "hammer test on the 4th frequency (855 vs 884 Hz) - the fit targets the paper's "
          "numbers, not the experiment.", "",
          "## Fig. 4: Campbell diagram and decay rates (n_modes = 5)", "",
          "![Campbell](fig4_campbell.png)", "",
          "Critical speeds found (rpm): "
          + ", ".join(f"{x / RPM:.0f}" for x in c5.critical_speeds if x / RPM < 60_000) + ".",
          f" Stable over 0-60 000 rpm with 5 modes: {bool(c5.stable.all())}; "
          f"minimum decay rate {c5.decay.min():.3g} 1/s.", "",
          "## Fig. 5: velocity eigen loci (0-5000 rad/s, step 1000)", "",
          "![eigen loci](fig5_eigen_loci.png)", "",
          "Forward (Im s > 0) and backward branches are not mirror images; the difference "
          "is small (weak gyroscopic effect), as the paper notes.", "",
          "## Fig. 6: unbalance response", "", "![unbalance](fig6_unbalance.png)", ""]
    for pk in peaks:
        L.append(f"- node {pk['node']}: peak {pk['amplitude_m']:.3g} m at "
                 f"{pk['speed_rpm']:.0f} rpm")
    L += ["", "## Retained modes", "",
          f"Closed-loop eigenvalues with n_modes = 3..12 against the full model (23 modes), "
          f"at 9 speeds over 0-{WORK_RPM:.0f} rpm, modes with |whirl| < {F_INTEREST_HZ:.0f} Hz "
          "and damping ratio < 0.45 (rigid-body and first two flexible modes, forward and "
          "backward), matched one to one.", "",
          "| n_modes | max whirl error % | max decay error 1/s | max decay error % | "
          "unstable mode < 1 kHz |", "|---|---|---|---|---|"]
    for n, ef, ed, edr, un in rows:
        L.append(f"| {n} | {ef:.3g} | {ed:.3g} | {edr:.3g} | {un} |")
    L += ["", "![retained modes](retained_modes.png)", ""]
    (OUT / "README.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))
    return 0


if __name__ == "__main__":
    sys.exit(main())
