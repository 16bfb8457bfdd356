"""Report figures (PNG) of the analysis results, drawn with matplotlib's Agg canvas.

Each function builds its own :class:`matplotlib.figure.Figure` (no pyplot, no global
state), writes ``path`` and returns it as a :class:`~pathlib.Path`. Conventions of a
rotordynamics report: whirl in Hz against speed in rpm, forward whirl solid, backward
dashed, controller modes grey, decay rate ``-Re s`` positive = stable.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

RPM_PER_RAD_S = 30.0 / np.pi
DPI = 150
_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
            "#bcbd22", "#17becf"]
_CONTROLLER = "#a0a0a0"
_DASHES = ["-", "--", "-.", ":"]
_ZONE_COLOURS = {"A": "#d9f2d9", "B": "#fff5cc", "C": "#ffe0c2", "D": "#f9d0d0"}


def _figure(width: float, height: float, rows: int = 1, cols: int = 1, **kw):
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def _default_max_whirl_hz(result) -> float:
    """Three times the top spin frequency, and at least the first mechanical modes."""
    top = float(np.max(np.abs(result.speeds))) / (2 * np.pi)
    mech = [np.min(np.abs(result.whirl_hz[:, j])) for j, k in enumerate(result.kind)
            if "mechanical" in k and not k.startswith("real")]
    floor = sorted(mech)[min(3, len(mech) - 1)] * 1.2 if mech else 0.0
    return max(3.0 * top, floor, 1.0)


def _shown_modes(result, max_whirl_hz: float) -> list[int]:
    return [j for j in range(len(result.kind))
            if np.min(np.abs(result.whirl_hz[:, j])) <= max_whirl_hz]


def _mode_style(kind: str, colour_index: int) -> dict:
    style = {"linestyle": "--" if kind.startswith("backward") else "-"}
    if "controller" in kind:
        style.update(color=_CONTROLLER, linewidth=0.9)
    else:
        style.update(color=_COLOURS[colour_index % len(_COLOURS)], linewidth=1.6)
    return style


def _mode_label(result, j: int) -> str:
    kind = result.kind[j]
    f0 = abs(result.whirl_hz[0, j])
    direction = {"forward": "FW", "backward": "BW", "real": "real"}[kind.split()[0]]
    return f"{direction} {f0:.0f} Hz (mode {j})"


def _legend(ax, handles_controller: bool, **kw) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles_controller:
        from matplotlib.lines import Line2D

        handles.append(Line2D([], [], color=_CONTROLLER, linewidth=0.9))
        labels.append("controller modes")
    ax.legend(handles, labels, fontsize=7, **kw)


def plot_campbell(result, path: str | Path, max_whirl_hz: float | None = None) -> Path:
    """Campbell diagram (|Im s| / 2 pi against rpm, 1x line, critical speeds) above the
    decay rates -Re s on a symlog axis."""
    limit = _default_max_whirl_hz(result) if max_whirl_hz is None else float(max_whirl_hz)
    rpm = result.speeds * RPM_PER_RAD_S
    fig, axes = _figure(8.0, 8.0, 2, 1, sharex=True, height_ratios=[3, 2])
    ax, dax = axes[0, 0], axes[1, 0]
    shown = _shown_modes(result, limit)
    colour_index = {}
    for j in shown:
        kind = result.kind[j]
        if "controller" not in kind:
            # forward and backward of one shape share a colour: pair them by rest frequency
            key = round(abs(result.whirl_hz[0, j]), 0)
            colour_index.setdefault(key, len(colour_index))
        style = _mode_style(kind, colour_index.get(round(abs(result.whirl_hz[0, j]), 0), 0))
        label = None if "controller" in kind else _mode_label(result, j)
        ax.plot(rpm, np.abs(result.whirl_hz[:, j]), label=label, **style)
        dax.plot(rpm, result.decay[:, j], **style)
    ax.plot(rpm, rpm / 60.0, color="k", linewidth=1.0, linestyle=":", label="1x")
    crit = result.critical_speeds * RPM_PER_RAD_S
    if crit.size:
        ax.plot(crit, crit / 60.0, "o", color="#d62728", markersize=7, markerfacecolor="none",
                markeredgewidth=1.8, label="critical speeds")
        for c in crit:
            ax.annotate(f"{c:.0f} rpm", (c, c / 60.0), xytext=(6, -12),
                        textcoords="offset points", fontsize=8, color="#d62728")
    highest = max((float(np.abs(result.whirl_hz[:, j]).max()) for j in shown), default=0.0)
    ax.set_ylim(0, min(limit, max(1.45 * highest, 1.1 * rpm[-1] / 60.0, 1.0)))
    ax.set_xlim(rpm[0], rpm[-1])
    ax.set_ylabel("whirl frequency |Im s| / 2π [Hz]")
    ax.set_title(f"Campbell diagram, {result.machine_name}: forward solid, backward dashed")
    ax.grid(True, alpha=0.3)
    _legend(ax, any("controller" in result.kind[j] for j in shown), loc="upper left", ncol=2)
    dax.set_yscale("symlog", linthresh=10.0)
    dax.axhline(0.0, color="k", linewidth=0.8)
    lo = float(result.decay[:, shown].min()) if shown else 0.0
    hi = float(result.decay[:, shown].max()) if shown else 10.0
    bottom = 3.0 * lo if lo < 0 else -5.0
    dax.set_ylim(bottom, 2.0 * max(hi, 10.0))
    dax.axhspan(bottom, 0, color="#f9d0d0", alpha=0.6, zorder=0)
    dax.text(0.99, 0.03, "unstable", transform=dax.transAxes, ha="right", fontsize=8,
             color="#a02020")
    dax.set_ylabel("decay rate −Re s [1/s]")
    dax.set_xlabel("spin speed [rpm]")
    dax.set_title("Decay rate (symlog scale: linear below 10 1/s, so the heavily damped "
                  "controller modes do not squash the rest)", fontsize=9)
    dax.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def _s_plane(ax, note: str) -> None:
    ax.set_xscale("symlog", linthresh=10.0)
    ax.axvline(0.0, color="k", linewidth=1.2)
    xmin, xmax = ax.get_xlim()
    ax.axvspan(0.0, max(xmax, 10.0), color="#f9d0d0", alpha=0.5, zorder=0)
    ax.set_xlim(xmin, max(xmax, 10.0))
    ax.text(0.99, 0.02, "Re s > 0: unstable", transform=ax.transAxes, ha="right",
            fontsize=8, color="#a02020")
    ax.set_xlabel(f"Re s [1/s] ({note})")
    ax.set_ylabel("Im s / 2π [Hz]")
    ax.grid(True, which="both", alpha=0.3)


def plot_eigen_loci(result, path: str | Path, max_whirl_hz: float | None = None) -> Path:
    """Velocity eigen loci: Im s / 2 pi against Re s per mode, spin speed by colour."""
    limit = _default_max_whirl_hz(result) if max_whirl_hz is None else float(max_whirl_hz)
    rpm = result.speeds * RPM_PER_RAD_S
    fig, axes = _figure(8.0, 6.5)
    ax = axes[0, 0]
    norm = Normalize(rpm.min(), rpm.max() if rpm.max() > rpm.min() else rpm.min() + 1)
    scatter = None
    shown = _shown_modes(result, limit)
    for j in shown:
        s = result.eigenvalues[:, j]
        kind = result.kind[j]
        style = _mode_style(kind, j)
        style["color"] = _CONTROLLER if "controller" in kind else "#404040"
        ax.plot(s.real, s.imag / (2 * np.pi), linewidth=0.8, alpha=0.8,
                linestyle=style["linestyle"], color=style["color"])
        scatter = ax.scatter(s.real, s.imag / (2 * np.pi), c=rpm, cmap="viridis", norm=norm,
                             s=14, zorder=3, edgecolors="none")
        if "controller" not in kind:
            ax.annotate(f"mode {j}", (s.real[0], s.imag[0] / (2 * np.pi)), xytext=(4, 4),
                        textcoords="offset points", fontsize=7)
    top = max((float(np.abs(result.whirl_hz[:, j]).max()) for j in shown), default=limit)
    ax.set_ylim(-1.15 * top, 1.15 * top)
    _s_plane(ax, "symlog")
    ax.set_title(f"Velocity eigen loci, {result.machine_name}: "
                 f"{rpm[0]:.0f}–{rpm[-1]:.0f} rpm, Im s > 0 forward whirl")
    if scatter is not None:
        fig.colorbar(scatter, ax=ax, label="spin speed [rpm]")
    return _save(fig, path)


def plot_root_locus(result, path: str | Path) -> Path:
    """Root locus against the loop-gain factor (s-plane, unity gain marked) and max Re s
    against the factor with the stability limits annotated."""
    g = result.gains
    fig, axes = _figure(8.0, 9.0, 2, 1, height_ratios=[3, 2])
    ax, max_ax = axes[0, 0], axes[1, 0]
    norm = Normalize(g.min(), g.max() if g.max() > g.min() else g.min() + 1)
    whirl = np.abs(result.eigenvalues.imag) / (2 * np.pi)
    mech = [j for j, k in enumerate(result.kind) if "controller" not in k]
    limit = 1.3 * float(np.sort(whirl[:, mech].min(axis=0))[min(5, len(mech) - 1)]) if mech \
        else float(whirl.max())
    scatter = None
    unity = g[0] <= 1.0 <= g[-1]
    for j, kind in enumerate(result.kind):
        s = result.eigenvalues[:, j]
        if whirl[:, j].min() > limit:
            continue
        colour = _CONTROLLER if "controller" in kind else "#404040"
        ax.plot(s.real, s.imag / (2 * np.pi), color=colour, linewidth=0.8)
        scatter = ax.scatter(s.real, s.imag / (2 * np.pi), c=g, cmap="plasma", norm=norm, s=12,
                             zorder=3, edgecolors="none")
        if unity:
            s1 = np.interp(1.0, g, s.real) + 1j * np.interp(1.0, g, s.imag)
            ax.plot(s1.real, s1.imag / (2 * np.pi), "*", color="k", markersize=9, zorder=4,
                    label="unity gain" if j == 0 else None)
    ax.set_ylim(-limit, limit)
    _s_plane(ax, "symlog")
    ax.set_title(f"Root locus, {result.machine_name} at {result.speed * RPM_PER_RAD_S:.0f} rpm: "
                 f"loop gain × {g[0]:g} … {g[-1]:g}")
    if unity:
        ax.legend(fontsize=8, loc="upper left")
    if scatter is not None:
        fig.colorbar(scatter, ax=ax, label="loop gain factor")
    max_ax.plot(g, result.max_real, color="#d62728", linewidth=1.6)
    max_ax.axhline(0.0, color="k", linewidth=0.8)
    max_ax.set_yscale("symlog", linthresh=10.0)
    for lim in result.stability_limits():
        max_ax.axvline(lim, color="#d62728", linestyle="--", linewidth=1.0)
        max_ax.annotate(f"stability limit\ngain × {lim:.3g}", (lim, 0.0), xytext=(5, 12),
                        textcoords="offset points", fontsize=8, color="#d62728")
    if unity:
        max_ax.axvline(1.0, color="k", linestyle=":", linewidth=1.0)
        max_ax.annotate("unity gain", (1.0, 0.0), xytext=(5, -22), textcoords="offset points",
                        fontsize=8)
    max_ax.set_xlabel("loop gain factor [-]")
    max_ax.set_ylabel("max Re s [1/s] (symlog)")
    max_ax.set_title("Largest real part: below 0 the loop is stable", fontsize=9)
    max_ax.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def plot_unbalance_response(result, path: str | Path, critical_speeds_rpm=None) -> Path:
    """Unbalance response amplitude |Z| (log scale) per node against rpm, control current
    amplitude per bearing below; ``critical_speeds_rpm`` drawn as vertical lines."""
    rpm = result.speeds * RPM_PER_RAD_S
    fig, axes = _figure(8.0, 7.5, 2, 1, sharex=True, height_ratios=[3, 2])
    ax, iax = axes[0, 0], axes[1, 0]
    positive = rpm > 0 if np.any(rpm > 0) else np.ones_like(rpm, dtype=bool)
    for j, node in enumerate(result.nodes):
        ax.semilogy(rpm[positive], result.amplitude[positive, j] * 1e6,
                    color=_COLOURS[j % len(_COLOURS)], linestyle=_DASHES[j % len(_DASHES)],
                    linewidth=1.5, label=f"node {node}")
    for j, name in enumerate(result.bearings):
        iax.plot(rpm, np.abs(result.current[:, j]), color=_COLOURS[j % len(_COLOURS)],
                 linestyle=_DASHES[j % len(_DASHES)], linewidth=1.5, label=f"bearing {name}")
    for peak in result.peaks():
        ax.plot(peak["speed_rpm"], peak["amplitude_m"] * 1e6, "v", color="k", markersize=5)
    for c in np.atleast_1d(critical_speeds_rpm if critical_speeds_rpm is not None else []):
        for a in (ax, iax):
            a.axvline(c, color="#d62728", linestyle="--", linewidth=0.9)
        ax.annotate(f"{c:.0f} rpm", (c, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(3, -12), textcoords="offset points", fontsize=8, color="#d62728")
    ax.set_ylabel("amplitude |Z| [µm]")
    ax.set_title(f"Unbalance response, {result.machine_name} (▼ peak per node)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    iax.set_xlim(rpm[0], rpm[-1])
    iax.set_xlabel("spin speed [rpm]")
    iax.set_ylabel("control current |i_c| [A]")
    iax.grid(True, alpha=0.3)
    if result.bearings:
        iax.legend(fontsize=8, loc="upper left")
    return _save(fig, path)


def plot_static_response(result, path: str | Path) -> Path:
    """Static deflection x and y along the shaft against axial position."""
    z = result.positions * 1e3
    fig, axes = _figure(8.0, 4.5)
    ax = axes[0, 0]
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.plot(z, result.displacement.real * 1e6, "o-", color="#1f77b4", markersize=4,
            label="x")
    ax.plot(z, result.displacement.imag * 1e6, "s-", color="#d62728", markersize=4,
            label="y (gravity along −y)")
    currents = ", ".join(f"{b}: {abs(complex(i)):.3f} A" for b, i in
                         zip(result.bearings, result.current, strict=True))
    ax.set_title(f"Static deflection, {result.machine_name} at "
                 f"{result.speed * RPM_PER_RAD_S:.0f} rpm"
                 + (f"\nstatic control current {currents}" if currents else ""), fontsize=10)
    ax.set_xlabel("axial position z [mm]")
    ax.set_ylabel("deflection [µm]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_sensitivity(result, path: str | Path) -> Path:
    """|S| in dB against frequency (log), ISO 14839-3 zones shaded, peak marked."""
    from .sensitivity import ZONE_LIMITS

    f = result.frequencies_hz
    db = result.magnitude_db
    fig, axes = _figure(8.0, 4.8)
    ax = axes[0, 0]
    peak_db = 20 * np.log10(result.peak)
    top = max(float(db.max()), peak_db, 20 * np.log10(5.0)) + 3.0
    bottom = min(float(db.min()), -20.0) - 3.0
    edges = [bottom] + [20 * np.log10(lim) for lim, _ in ZONE_LIMITS] + [top]
    for (lo, hi), letter in zip(zip(edges[:-1], edges[1:], strict=True), "ABCD",
                                strict=True):
        ax.axhspan(lo, hi, color=_ZONE_COLOURS[letter], zorder=0)
        ax.text(1.005, (max(lo, bottom) + hi) / 2 if letter == "A" else (lo + hi) / 2,
                f"zone {letter}", transform=ax.get_yaxis_transform(), fontsize=8,
                va="center", ha="left")
    ax.semilogx(f, db, color="#1f77b4", linewidth=1.6, label="|S|")
    ax.plot(result.peak_frequency_hz, peak_db, "o", color="#d62728", markersize=7)
    ax.annotate(f"peak {result.peak:.2f} ({peak_db:.1f} dB)\nat {result.peak_frequency_hz:.0f} Hz,"
                f" zone {result.zone}", (result.peak_frequency_hz, peak_db), xytext=(-130, 12),
                textcoords="offset points", fontsize=8, color="#d62728",
                arrowprops={"arrowstyle": "-", "color": "#d62728", "linewidth": 0.8})
    ax.set_ylim(bottom, top)
    ax.set_xlim(f[0], f[-1])
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|S| [dB]")
    ax.set_title(f"Sensitivity S = 1/(1+L), bearing {result.bearing}.{result.axis}, "
                 f"{result.machine_name} at {result.speed * RPM_PER_RAD_S:.0f} rpm "
                 f"(ISO 14839-3: A < 9.5 dB, B < 12 dB, C < 14 dB)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    return _save(fig, path)
