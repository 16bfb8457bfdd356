"""Design figures (PNG, matplotlib Agg, no pyplot): rotor drawing, mode shapes, Bode and
Nyquist plots of a bearing loop, compliance and the undamped critical speed map.

Like :mod:`amb_analysis.figures`, each function builds its own figure, writes ``path``
and returns it. Non-finite values are never drawn as data (they are masked out).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

RPM_PER_RAD_S = 30.0 / np.pi
DPI = 150
COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#bcbd22", "#17becf"]
BEARING = "#9467bd"
SENSOR = "#2ca02c"
DISK = "#8c564b"
DASHES = ["-", "--", "-.", ":"]


def _figure(width: float, height: float, rows: int = 1, cols: int = 1, **kw):
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False, **kw)


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def _finite(*arrays):
    ok = np.ones(np.shape(arrays[0]), dtype=bool)
    for a in arrays:
        ok &= np.isfinite(a)
    return ok


# ----------------------------------------------------------------------------- rotor


def draw_rotor(ax, geometry, node_numbers: bool = True) -> None:
    """Shaft sections (grey, bore white), disks, bearing actuators, sensors and supports,
    in mm along z (across) and radius (up)."""
    s = geometry.sections * 1e3
    rmax = float(s[:, 2].max()) / 2
    for z0, z1, od, id_ in s:
        for sign in (1, -1):
            lo, hi = sorted((sign * id_ / 2, sign * od / 2))
            ax.add_patch(Rectangle((z0, lo), z1 - z0, hi - lo, facecolor="#b8b8b8",
                                   edgecolor="#404040", linewidth=0.8))
    length = geometry.length * 1e3
    w = 0.012 * length
    for _, z, m, _, _ in geometry.disks:
        ax.add_patch(Rectangle((z * 1e3 - w / 2, -2.2 * rmax), w, 4.4 * rmax, facecolor=DISK,
                               edgecolor="k", linewidth=0.6, alpha=0.85))
        ax.annotate(f"{m:g} kg", (z * 1e3, 2.3 * rmax), ha="center", va="bottom", fontsize=7,
                    color=DISK)
    for name, _, za, _, zs, _ in geometry.bearings:
        for sign in (1, -1):
            y0 = sign * 1.15 * rmax
            ax.add_patch(Rectangle((za * 1e3 - 1.5 * w, y0 if sign > 0 else y0 - 0.6 * rmax),
                                   3 * w, 0.6 * rmax, facecolor="white", edgecolor=BEARING,
                                   hatch="////", linewidth=1.0, zorder=3))
        ax.annotate(f"AMB {name}", (za * 1e3, -2.35 * rmax), ha="center", va="top",
                    fontsize=8, color=BEARING)
        ax.add_patch(Polygon([[zs * 1e3, -1.05 * rmax], [zs * 1e3 - w, -1.6 * rmax],
                              [zs * 1e3 + w, -1.6 * rmax]], closed=True, facecolor=SENSOR,
                             edgecolor="k", linewidth=0.5))
    for _, z in geometry.supports:
        ax.plot([z * 1e3], [-1.1 * rmax], marker="s", color="k", markersize=7)
    if node_numbers:
        for n, z in enumerate(geometry.positions * 1e3):
            ax.plot([z, z], [-0.08 * rmax, 0.08 * rmax], color="k", linewidth=0.6)
            ax.annotate(str(n), (z, 1.02 * rmax if n % 2 == 0 else 1.45 * rmax), ha="center",
                        va="bottom", fontsize=6, color="#303030")
    ax.axhline(0.0, color="k", linewidth=0.5, linestyle="-.")
    ax.set_xlim(-0.03 * length, 1.03 * length)
    ax.set_ylim(-3.0 * rmax, 3.0 * rmax)


def plot_rotor(geometry, path: str | Path) -> Path:
    """The rotor drawing with a legend of the symbols."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig, axes = _figure(10.0, 4.2)
    ax = axes[0, 0]
    draw_rotor(ax, geometry)
    ax.set_xlabel("axial position z [mm]")
    ax.set_ylabel("radius [mm]")
    ax.set_title(f"Rotor {geometry.machine_name}: length {geometry.length * 1e3:.0f} mm, "
                 f"mass {geometry.total_mass:.2f} kg, bearing span "
                 f"{geometry.bearing_span * 1e3:.0f} mm (node numbers above the shaft)",
                 fontsize=9)
    handles = [Patch(facecolor="#b8b8b8", edgecolor="#404040", label="shaft (od/id)"),
               Patch(facecolor=DISK, label="disk / mass"),
               Patch(facecolor="none", edgecolor=BEARING, hatch="////", label="AMB actuator"),
               Line2D([], [], marker="^", linestyle="", color=SENSOR, label="sensor"),
               Line2D([], [], marker="s", linestyle="", color="k", label="passive support")]
    ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18),
              ncol=5, frameon=False)
    return _save(fig, path)


# ----------------------------------------------------------------------------- mode shapes


def plot_mode_shapes(result, path: str | Path) -> Path:
    """One panel per shape: Re U (solid) and Im U (dashed) along the rotor, bearing
    actuators (purple lines), sensors (green triangles) and disks (brown lines)."""
    k = result.shapes.shape[0]
    fig, axes = _figure(8.0, 1.2 + 1.9 * max(k, 1), max(k, 1), 1, sharex=True)
    z = result.layout.positions * 1e3
    for i in range(max(k, 1)):
        ax = axes[i, 0]
        ax.axhline(0.0, color="k", linewidth=0.6)
        for node in result.layout.disk_nodes:
            ax.axvline(z[node], color=DISK, linewidth=2.0, alpha=0.5)
        for name, a, s in result.layout.bearings:
            ax.axvline(z[a], color=BEARING, linewidth=1.2, linestyle="-")
            ax.plot(z[s], 0.0, marker="^", color=SENSOR, markersize=7)
            if i == 0:
                ax.annotate(name, (z[a], 1.02), xycoords=("data", "axes fraction"),
                            ha="center", va="bottom", fontsize=8, color=BEARING)
        if k == 0:
            ax.text(0.5, 0.5, "no shapes (no critical speed in the sweep)",
                    transform=ax.transAxes, ha="center")
            continue
        u = result.shapes[i]
        ax.plot(z, u.real, "o-", color=COLOURS[i % len(COLOURS)], markersize=3,
                label="x at t = 0 (Re U)")
        ax.plot(z, u.imag, "--", color=COLOURS[i % len(COLOURS)], linewidth=1.0,
                label="quarter period later (Im U)")
        ax.set_ylim(-1.15, 1.15)
        ax.set_ylabel("deflection [-]")
        s = result.eigenvalues[i]
        ax.set_title(f"{result.labels[i]}: s = {s.real:.3g} {'+' if s.imag >= 0 else '-'} "
                     f"j {abs(s.imag):.4g} 1/s", fontsize=9)
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7, loc="lower right")
    axes[-1, 0].set_xlabel("axial position z [mm] (purple: AMB actuator, ▲ sensor, "
                           "brown: disk)")
    fig.suptitle(f"Mode shapes, {result.machine_name} (normalised to max |U| = 1)",
                 fontsize=10)
    return _save(fig, path)


# ----------------------------------------------------------------------------- loop


def _db(x: np.ndarray) -> np.ndarray:
    return 20 * np.log10(np.abs(x))


def _phase(x: np.ndarray) -> np.ndarray:
    p = np.degrees(np.unwrap(np.angle(x)))
    return p


def plot_bode(result, path: str | Path) -> Path:
    """Magnitude [dB] and phase [deg] of C, P and L; margins of L marked."""
    f = result.frequencies_hz
    fig, axes = _figure(8.0, 7.0, 2, 1, sharex=True)
    mag, ph = axes[0, 0], axes[1, 0]
    styles = {"C": ("#2ca02c", "--", "controller C"), "P": ("#ff7f0e", ":", "plant P"),
              "L": ("#1f77b4", "-", "open loop L = C P")}
    for name, (colour, ls, label) in styles.items():
        v = getattr(result, name)
        ok = _finite(v.real, v.imag) & (np.abs(v) > 0)
        mag.semilogx(f[ok], _db(v[ok]), color=colour, linestyle=ls, linewidth=1.5,
                     label=label)
        p = _phase(v[ok])
        # show L's phase in (-360, 0] at the crossover so margins read directly
        if name == "L":
            from .loop_transfer import _phase_deg

            p = p - 360.0 * np.round((p - _phase_deg(v[ok])) / 360.0)
        ph.semilogx(f[ok], p, color=colour, linestyle=ls, linewidth=1.5, label=label)
    mag.axhline(0.0, color="k", linewidth=0.8)
    ph.axhline(-180.0, color="k", linewidth=0.8)
    m = result.margins
    for fc, pm, arg in zip(m.gain_crossings_hz, m.phase_margins_deg, m.crossing_phases_deg,
                           strict=True):
        mag.plot(fc, 0.0, "o", color="#d62728", markersize=5)
        ph.plot(fc, arg, "o", color="#d62728", markersize=5)
        if pm == m.phase_margin_deg:
            ph.annotate(f"smallest PM {pm:.1f}° at {fc:.0f} Hz", (fc, arg),
                        xytext=(-150, -28), textcoords="offset points", fontsize=8,
                        color="#d62728", arrowprops={"arrowstyle": "-", "color": "#d62728"})
    for fc, gm in zip(m.phase_crossings_hz, m.gain_margins, strict=True):
        mag.plot(fc, -_db(np.array(gm)), "s", color="#9467bd")
        mag.annotate(f"GM ×{gm:.2g} at {fc:.0f} Hz", (fc, -_db(np.array(gm))), xytext=(5, -12),
                     textcoords="offset points", fontsize=7, color="#9467bd")
    mag.set_ylabel("magnitude [dB]")
    verdict = "stable" if result.closed_loop_stable else "UNSTABLE"
    mag.set_title(f"Loop of bearing {result.bearing}.{result.axis}, {result.machine_name} at "
                  f"{result.speed * RPM_PER_RAD_S:.0f} rpm (broken at the amplifier input, "
                  f"closed loop {verdict})", fontsize=9)
    mag.grid(True, which="both", alpha=0.3)
    mag.legend(fontsize=8, loc="upper right")
    ph.set_ylabel("phase [deg]")
    ph.set_xlabel("frequency [Hz]")
    ph.set_title(f"phase margin {m.phase_margin_deg:.1f}°, gain margins ×"
                 f"{m.lower_gain_margin:.3g} (down) / ×{m.upper_gain_margin:.3g} (up)",
                 fontsize=9)
    ph.grid(True, which="both", alpha=0.3)
    ph.set_xlim(f[0], f[-1])
    return _save(fig, path)


def plot_nyquist(result, path: str | Path) -> Path:
    """L(j w) for w > 0 (solid) and w < 0 (dashed, the mirror), the critical point -1 and
    the unit circle; left the whole curve on a compressed radius, right a zoom on -1."""
    L = result.L[_finite(result.L.real, result.L.imag)]
    fig, axes = _figure(11.0, 5.2, 1, 2)
    big, zoom = axes[0, 0], axes[0, 1]
    # left: radius compressed as log10(1 + |L|), angle kept
    r = np.log10(1.0 + np.abs(L))
    w = r * np.exp(1j * np.angle(L))
    for ax, data, title in ((big, w, "radius log10(1 + |L|)"), (zoom, L, "zoom on -1")):
        ax.plot(data.real, data.imag, color="#1f77b4", linewidth=1.4, label="ω > 0")
        ax.plot(data.real, -data.imag, color="#1f77b4", linewidth=0.9, linestyle="--",
                label="ω < 0")
        ax.set_aspect("equal", adjustable="datalim" if ax is big else "box")
        ax.grid(True, alpha=0.3)
        ax.set_title(title, fontsize=9)
        ax.axhline(0.0, color="k", linewidth=0.6)
        ax.axvline(0.0, color="k", linewidth=0.6)
    t = np.linspace(0, 2 * np.pi, 200)
    zoom.plot(np.cos(t), np.sin(t), color="#a0a0a0", linewidth=0.8, label="|L| = 1")
    crit = np.log10(2.0)
    big.plot(-crit, 0.0, "+", color="#d62728", markersize=12, markeredgewidth=2)
    zoom.plot(-1.0, 0.0, "+", color="#d62728", markersize=12, markeredgewidth=2,
              label="-1")
    zoom.set_xlim(-3.0, 1.5)
    zoom.set_ylim(-2.2, 2.2)
    zoom.legend(fontsize=8, loc="upper right")
    big.set_xlabel("Re")
    big.set_ylabel("Im")
    zoom.set_xlabel("Re L")
    zoom.set_ylabel("Im L")
    m = result.margins
    fig.suptitle(f"Nyquist plot of L, bearing {result.bearing}.{result.axis}, "
                 f"{result.machine_name} at {result.speed * RPM_PER_RAD_S:.0f} rpm: "
                 f"{result.nyquist_encirclements} counter-clockwise encirclements of -1, "
                 f"{result.open_loop_unstable_poles} open-loop unstable poles "
                 f"(closed loop {'stable' if result.closed_loop_stable else 'UNSTABLE'}); "
                 f"PM {m.phase_margin_deg:.1f}°", fontsize=9)
    return _save(fig, path)


# ----------------------------------------------------------------------------- compliance


def plot_compliance(result, path: str | Path) -> Path:
    """|G| [µm/N] (log-log) and phase of the closed-loop compliance at each bearing."""
    f = result.frequencies_hz
    fig, axes = _figure(8.0, 6.5, 2, 1, sharex=True, height_ratios=[3, 2])
    mag, ph = axes[0, 0], axes[1, 0]
    for j, b in enumerate(result.bearings):
        g = result.G[:, j]
        ok = _finite(g.real, g.imag) & (np.abs(g) > 0)
        c = COLOURS[j % len(COLOURS)]
        ls = DASHES[j % len(DASHES)]
        mag.loglog(f[ok], np.abs(g[ok]) * 1e6, color=c, linestyle=ls, linewidth=1.5,
                   label=f"bearing {b}")
        ph.semilogx(f[ok], np.degrees(np.angle(g[ok])), color=c, linestyle=ls, linewidth=1.2)
    lines = []
    for p in result.peaks():
        j = result.bearings.index(p["bearing"])
        mag.plot(p["peak_frequency_hz"], p["peak_compliance_m_per_n"] * 1e6, "v",
                 color=COLOURS[j % len(COLOURS)], markersize=7)
        lines.append(f"{p['bearing']}: peak {p['peak_compliance_m_per_n'] * 1e6:.3g} µm/N at "
                     f"{p['peak_frequency_hz']:.0f} Hz (min |K_dyn| "
                     f"{p['min_dynamic_stiffness_n_per_m']:.3g} N/m)")
    mag.text(0.99, 0.97, "\n".join(lines), transform=mag.transAxes, ha="right", va="top",
             fontsize=7, bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "#c0c0c0"})
    mag.set_ylabel("compliance |x / F| [µm/N]")
    mag.set_title(f"Closed-loop compliance at the bearings, {result.machine_name}, "
                  f"{result.axis} axis at {result.speed * RPM_PER_RAD_S:.0f} rpm\n"
                  "(force at the actuator node, displacement at the sensor; ▼ peak)",
                  fontsize=9)
    mag.grid(True, which="both", alpha=0.3)
    mag.legend(fontsize=8, loc="lower left")
    ph.set_ylabel("phase [deg]")
    ph.set_xlabel("frequency [Hz]")
    ph.set_ylim(-180, 180)
    ph.grid(True, which="both", alpha=0.3)
    ph.set_xlim(f[0], f[-1])
    return _save(fig, path)


# ----------------------------------------------------------------------------- map


def plot_critical_speed_map(result, path: str | Path) -> Path:
    """Critical speeds [rpm] against bearing stiffness [N/m] (log-log), each bearing's
    Re K_eq(j w) against w in rpm overlaid, their intersections marked."""
    fig, axes = _figure(8.0, 6.5)
    ax = axes[0, 0]
    k = result.stiffness
    crit = result.critical_speeds_rpm
    for n in range(crit.shape[1]):
        ok = np.isfinite(crit[:, n])
        ax.loglog(k[ok], crit[ok, n], color="k", linewidth=1.4,
                  label="undamped critical speeds" if n == 0 else None)
        if ok.any():
            i = int(np.flatnonzero(ok)[-1])
            ax.annotate(f"mode {n + 1}", (k[i], crit[i, n]), xytext=(-40, 4),
                        textcoords="offset points", fontsize=7)
    rpm = result.overlay_speeds * RPM_PER_RAD_S
    for b, name in enumerate(result.bearings):
        re = result.K_eq[:, b].real
        ok = np.isfinite(re) & (re > 0)
        ax.loglog(re[ok], rpm[ok], color=COLOURS[(b + 1) % len(COLOURS)], linewidth=1.6,
                  linestyle=DASHES[1 + b % 3], label=f"Re K_eq(jω), bearing {name}")
    hits = result.intersections()
    for h in hits:
        b = result.bearings.index(h["bearing"])
        ax.plot(h["stiffness_n_per_m"], h["speed_rpm"], "o", markerfacecolor="none",
                color=COLOURS[(b + 1) % len(COLOURS)], markersize=8, markeredgewidth=1.6)
        ax.annotate(f"{h['speed_rpm']:.0f} rpm", (h["stiffness_n_per_m"], h["speed_rpm"]),
                    xytext=(6, -10), textcoords="offset points", fontsize=7)
    finite = crit[np.isfinite(crit)]
    if finite.size:
        ax.set_ylim(0.5 * finite.min(), 2.0 * finite.max())
    ax.set_xlim(k[0], k[-1])
    ax.set_xlabel("bearing stiffness [N/m] (every bearing alike)")
    ax.set_ylabel("critical speed / frequency [rpm]")
    ax.set_title(f"Undamped critical speed map (API 684), {result.machine_name}, with the "
                 "bearings' closed-loop stiffness", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    return _save(fig, path)
