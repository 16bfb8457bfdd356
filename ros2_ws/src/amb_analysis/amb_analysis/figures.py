"""Report figures (PNG) of the analysis results, drawn with matplotlib's Agg canvas.

Each function builds its own :class:`matplotlib.figure.Figure` (no pyplot, no global
state), writes ``path`` and returns it as a :class:`~pathlib.Path`. Conventions of a
rotordynamics report: whirl in Hz against speed in rpm, forward whirl solid, backward
dashed, controller modes grey, decay rate ``-Re s`` positive = stable.

Whatever the axis limits, every figure of eigenvalues shows the least-damped mode and any
unstable one (the axes grow to hold them), on linear axes; legends sit outside the data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .iso14839 import SENSITIVITY_ZONES, UNSTABLE
from .sensitivity import with_peak
from .tables import damping_text
from .units import RPM_PER_RAD_S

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


def _must_show(result) -> list[int]:
    """The least-damped mode and every mode unstable somewhere in the sweep."""
    return sorted({result.least_damped_mode, *result.unstable_modes})


def _shown_modes(result, max_whirl_hz: float) -> list[int]:
    must = set(_must_show(result))
    return [j for j in range(len(result.kind))
            if np.min(np.abs(result.whirl_hz[:, j])) <= max_whirl_hz or j in must]


def _mode_style(kind: str, colour_index: int) -> dict:
    style = {"linestyle": "--" if kind.startswith("backward") else "-"}
    if "controller" in kind:
        style.update(color=_CONTROLLER, linewidth=0.9)
    else:
        style.update(color=_COLOURS[colour_index % len(_COLOURS)], linewidth=1.6)
    return style


def _direction_parts(result, j: int, style: dict) -> list[tuple[np.ndarray, dict]]:
    """Where mode ``j`` is drawn with which style: the whole sweep in its own style, or,
    when its orbit changes direction along the sweep (anisotropic supports), the forward
    stretches solid and the backward ones dashed (each stretch with its end points, so
    the line stays continuous)."""
    n = result.speeds.size
    direction = result.orbit_direction()
    if direction is None or "controller" in result.kind[j] or result.kind[j].startswith("real"):
        return [(np.ones(n, dtype=bool), style)]
    if not (np.any(direction[:, j] > 0) and np.any(direction[:, j] < 0)):
        return [(np.ones(n, dtype=bool), style)]
    back = direction[:, j] < 0
    parts = []
    for mask, dash in ((~back, "-"), (back, "--")):
        grown = mask.copy()
        grown[1:] |= mask[:-1]
        grown[:-1] |= mask[1:]
        parts.append((grown, {**style, "linestyle": dash}))
    return parts


def _mode_label(result, j: int) -> str:
    """``FW 48 Hz (mode 3)``; a mode that does not oscillate at the first speed is
    ``real, decay 123 1/s (mode 3)``. With anisotropic supports the direction is the
    mode's over most of the sweep (at rest its orbit may be a straight line), and
    ``FW/BW`` when it changes along the sweep."""
    kind = result.kind_at(0, j)
    if kind.startswith("real"):
        return f"real, decay {result.decay[0, j]:.3g} 1/s (mode {j})"
    direction = {"forward": "FW", "backward": "BW"}[kind.split()[0]]
    along = result.orbit_direction()
    if along is not None:
        mixed = np.any(along[:, j] > 0) and np.any(along[:, j] < 0)
        direction = "FW/BW" if mixed else \
            {"forward": "FW", "backward": "BW"}[result.kind[j].split()[0]]
    return f"{direction} {abs(result.whirl_hz[0, j]):.0f} Hz (mode {j})"


def _outside_legend(ax, handles, labels, **kw) -> None:
    """Legend to the right of the axes, never over the data."""
    ax.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0, **kw)


def _controller_handle() -> Line2D:
    return Line2D([], [], color=_CONTROLLER, linewidth=0.9)


def plot_campbell(result, path: str | Path, max_whirl_hz: float | None = None) -> Path:
    """PNG of :func:`campbell_figure`."""
    return _save(campbell_figure(result, max_whirl_hz), path)


def campbell_figure(result, max_whirl_hz: float | None = None) -> Figure:
    """Campbell diagram (|Im s| / 2 pi against rpm, 1x line, numbered critical speeds of
    the modes below the critical damping ratio) above the decay rates -Re s on a linear
    axis that always holds the least decay (negative: unstable, shaded). The whirl axis
    grows past ``max_whirl_hz`` to hold the least-damped mode and any unstable one."""
    limit = _default_max_whirl_hz(result) if max_whirl_hz is None else float(max_whirl_hz)
    rpm = result.speeds * RPM_PER_RAD_S
    shown = _shown_modes(result, limit)
    must = _must_show(result)
    normal = [j for j in shown if np.min(np.abs(result.whirl_hz[:, j])) <= limit]
    highest = max((float(np.abs(result.whirl_hz[:, j]).max()) for j in normal), default=0.0)
    top = min(limit, max(1.45 * highest, 1.1 * rpm[-1] / 60.0, 1.0))
    # a must-show mode far above the others gets a band of its own above the diagram
    # (a broken axis) instead of squashing the critical-speed region
    far = [j for j in must if np.min(np.abs(result.whirl_hz[:, j])) > top]
    near_top = max((float(np.abs(result.whirl_hz[:, j]).max()) for j in must if j not in far),
                   default=0.0)
    top = max(top, 1.08 * near_top)
    if far:
        fig, axes = _figure(10.0, 9.5, 3, 1, sharex=True, height_ratios=[1, 3, 2])
        fax, ax, dax = axes[0, 0], axes[1, 0], axes[2, 0]
    else:
        fig, axes = _figure(10.0, 8.5, 2, 1, sharex=True, height_ratios=[3, 2])
        fax, ax, dax = None, axes[0, 0], axes[1, 0]
    for a, label in ((fax, "whirl (far band)"), (ax, "whirl"), (dax, "decay")):
        if a is not None:
            a.set_label(label)  # names for readers of the Figure (the tests)
    colour_index: dict[float, int] = {}
    handles, labels = [], []
    for j in shown:
        kind = result.kind[j]
        key = round(abs(result.whirl_hz[0, j]), 0)
        if "controller" not in kind:
            # forward and backward of one shape share a colour: pair them by rest frequency
            colour_index.setdefault(key, len(colour_index))
        style = _mode_style(kind, colour_index.get(key, 0))
        line = None  # the legend's handle: the first stretch drawn
        for part, part_style in _direction_parts(result, j, style):
            whirl = np.where(part, np.abs(result.whirl_hz[:, j]), np.nan)
            (drawn,) = ax.plot(rpm, whirl, **part_style)
            line = line or drawn
            if fax is not None and j in far:
                fax.plot(rpm, whirl, **part_style)
            dax.plot(rpm, np.where(part, result.decay[:, j], np.nan), **part_style)
        if "controller" not in kind:
            handles.append(line)
            labels.append(_mode_label(result, j))
    if any("controller" in result.kind[j] for j in shown):
        handles.append(_controller_handle())
        labels.append("controller modes")
    (one_x,) = ax.plot(rpm, rpm / 60.0, color="k", linewidth=1.0, linestyle=":")
    handles.append(one_x)
    labels.append("1x")
    # the least-damped mode, wherever it is
    j0 = result.least_damped_mode
    i0 = int(np.argmin(result.decay[:, j0]))
    (ld,) = (fax if j0 in far else ax).plot(rpm[i0], abs(result.whirl_hz[i0, j0]), "X",
                                            color="#a02020", markersize=8, zorder=5)
    handles.append(ld)
    labels.append(f"least damped: mode {j0}, decay {result.decay[i0, j0]:.3g} 1/s "
                  f"at {rpm[i0]:.0f} rpm")
    crossings = result.crossings()
    crit = [r for r in crossings if r["critical"]]
    for n, r in enumerate(crit, start=1):
        c = r["speed_rpm"]
        (mk,) = ax.plot(c, c / 60.0, "o", color="#d62728", markersize=7,
                        markerfacecolor="none", markeredgewidth=1.8, zorder=4)
        # numbers alternate above and below the 1x line: neighbours never share a side
        ax.annotate(str(n), (c, c / 60.0), xytext=(-12, 6) if n % 2 else (6, -12),
                    textcoords="offset points", fontsize=8, color="#d62728",
                    fontweight="bold")
        handles.append(mk)
        labels.append(f"{n}: {c:.0f} rpm, mode {r['mode']}, ζ {damping_text(r['damping_ratio'])}")
    from .campbell import CRITICAL_DAMPING_RATIO

    skipped = len(crossings) - len(crit)
    if skipped:
        handles.append(Line2D([], [], linestyle="none"))
        labels.append(f"({skipped} crossing(s) with ζ ≥ {CRITICAL_DAMPING_RATIO:g}:\n"
                      " well damped, not critical, API 684)")
    ax.set_ylim(0, top)
    ax.set_xlim(rpm[0], rpm[-1])
    ax.set_ylabel("whirl frequency |Im s| / 2π [Hz]")
    verdict = "STABLE" if np.all(result.stable) else (
        f"UNSTABLE (modes {', '.join(map(str, result.unstable_modes))})")
    title = (f"Campbell diagram, {result.machine_name}: {verdict}\nforward solid, "
             f"backward dashed; critical speeds: 1x crossings with ζ < "
             f"{CRITICAL_DAMPING_RATIO:g}")
    if fax is not None:
        w = np.abs(result.whirl_hz[:, far])
        span = max(float(w.max() - w.min()), 0.02 * float(w.max()))
        fax.set_ylim(float(w.min()) - 0.3 * span, float(w.max()) + 0.3 * span)
        fax.set_title(title + "\n(top band: least-damped/unstable modes far above, "
                      "broken axis)", fontsize=10)
        fax.grid(True, alpha=0.3)
        fax.set_ylabel("[Hz]")
    else:
        ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    _outside_legend(ax, handles, labels)
    # decay: linear, scaled to the mechanical modes, always holding the least decay
    mech = [j for j in shown if "controller" not in result.kind[j]] or shown
    lo = float(result.decay[:, shown].min())
    hi = float(result.decay[:, mech].max())
    hi = max(hi, 0.0) * 1.1 or 1.0
    bottom = min(lo - 0.08 * (hi - lo), -0.06 * hi)
    dax.set_ylim(bottom, hi)
    dax.axhline(0.0, color="k", linewidth=0.8)
    dax.axhspan(bottom, 0, color="#f9d0d0", alpha=0.6, zorder=0)
    dax.plot(rpm[i0], result.decay[i0, j0], "X", color="#a02020", markersize=8, zorder=5)
    dax.annotate(f"least decay {result.decay[i0, j0]:.3g} 1/s (mode {j0})",
                 (rpm[i0], result.decay[i0, j0]), xytext=(8, 8), textcoords="offset points",
                 fontsize=8, color="#a02020")
    dax.text(0.99, 0.03, "unstable (decay < 0)", transform=dax.transAxes, ha="right",
             fontsize=8, color="#a02020")
    off = [j for j in shown if result.decay[:, j].min() > hi]
    note = (f"; {len(off)} controller/heavily damped modes above the axis (up to "
            f"{result.decay[:, off].max():.3g} 1/s)" if off else "")
    dax.set_ylabel("decay rate −Re s [1/s]")
    dax.set_xlabel("spin speed [rpm]")
    dax.set_title("Decay rate, linear" + note, fontsize=9)
    dax.grid(True, alpha=0.3)
    return fig


def _s_plane(ax, title: str) -> None:
    """Linear s-plane axes: Re s = 0 line and the unstable half-plane shaded."""
    xmin, xmax = ax.get_xlim()
    ax.axvline(0.0, color="k", linewidth=1.2)
    if xmax > 0:
        ax.axvspan(0.0, xmax, color="#f9d0d0", alpha=0.5, zorder=0)
    ax.set_xlim(xmin, xmax)
    ax.set_xlabel("Re s [1/s]")
    ax.set_ylabel("Im s / 2π [Hz]")
    ax.set_title(title, fontsize=9)
    ax.grid(True, alpha=0.3)


def _zoom_modes(eigenvalues: np.ndarray, kinds, must: list[int]) -> list[int]:
    """Lightly damped mechanical modes (median damping ratio below the critical one) and
    the modes that must show: the rigid-body and flexible region of the paper's Fig. 5."""
    from .campbell import CRITICAL_DAMPING_RATIO

    zeta = -eigenvalues.real / np.maximum(np.abs(eigenvalues), 1e-300)
    light = [j for j, k in enumerate(kinds) if "controller" not in k
             and np.median(zeta[:, j]) < CRITICAL_DAMPING_RATIO]
    return sorted(set(light) | set(must))


def _limits(values: np.ndarray, pad: float = 0.08, include_zero: bool = True):
    lo, hi = float(values.min()), float(values.max())
    if include_zero:
        lo, hi = min(lo, 0.0), max(hi, 0.0)
    span = hi - lo or max(abs(hi), 1.0)
    return lo - pad * span, hi + pad * span


def _loci_panels(fig, axes, eigenvalues, kinds, colour_values, cmap, norm, must, shown,
                 zoom_limit_hz: float, label_modes=True):
    """Full view (every shown mode, the must-show ones included) and a zoom on the lightly
    damped mechanical modes whose whirl starts below ``zoom_limit_hz``, both linear;
    returns the scatter and the zoomed modes."""
    full, zoom = axes
    low = np.abs(eigenvalues.imag).min(axis=0) / (2 * np.pi) <= zoom_limit_hz
    zoom_modes = [j for j in _zoom_modes(eigenvalues, kinds, []) if j in shown and low[j]] \
        or must
    scatter = None
    for ax in (full, zoom):
        for j in shown if ax is full else zoom_modes:
            s = eigenvalues[:, j]
            kind = kinds[j]
            colour = _CONTROLLER if "controller" in kind else "#404040"
            ax.plot(s.real, s.imag / (2 * np.pi), linewidth=0.8, alpha=0.8, color=colour,
                    linestyle="--" if kind.startswith("backward") else "-")
            scatter = ax.scatter(s.real, s.imag / (2 * np.pi), c=colour_values, cmap=cmap,
                                 norm=norm, s=12, zorder=3, edgecolors="none")
            if label_modes and ("controller" not in kind or j in must):
                k = int(np.argmax(s.real))
                ax.annotate(f"{j}", (s.real[k], s.imag[k] / (2 * np.pi)), xytext=(3, 3),
                            textcoords="offset points", fontsize=7)
        for j in must:
            s = eigenvalues[:, j]
            k = int(np.argmax(s.real))
            ax.plot(s.real[k], s.imag[k] / (2 * np.pi), "X", color="#a02020", markersize=8,
                    zorder=5)
    sel = eigenvalues[:, shown]
    full.set_xlim(*_limits(sel.real))
    full.set_ylim(*_limits(sel.imag / (2 * np.pi)))
    zs = eigenvalues[:, zoom_modes]
    x0, x1 = _limits(zs.real, pad=0.15)
    x1 = max(x1, 0.1 * abs(x0))  # always some of the unstable half-plane
    zoom.set_xlim(x0, x1)
    zoom.set_ylim(*_limits(zs.imag / (2 * np.pi), pad=0.08))
    return scatter, zoom_modes


def plot_eigen_loci(result, path: str | Path, max_whirl_hz: float | None = None) -> Path:
    """PNG of :func:`eigen_loci_figure`."""
    return _save(eigen_loci_figure(result, max_whirl_hz), path)


def eigen_loci_figure(result, max_whirl_hz: float | None = None) -> Figure:
    """Velocity eigen loci: Im s / 2 pi against Re s per mode, spin speed by colour, on
    linear axes: every shown mode on the left, a zoom on the lightly damped (rigid-body
    and flexible) modes on the right (the paper's Fig. 5 layout). X marks the least-damped
    point of the least-damped mode and of any unstable one."""
    limit = _default_max_whirl_hz(result) if max_whirl_hz is None else float(max_whirl_hz)
    rpm = result.speeds * RPM_PER_RAD_S
    fig, axes = _figure(12.0, 6.0, 1, 2)
    norm = Normalize(rpm.min(), rpm.max() if rpm.max() > rpm.min() else rpm.min() + 1)
    shown = _shown_modes(result, limit)
    must = _must_show(result)
    axes[0, 0].set_label("loci")
    axes[0, 1].set_label("zoom")
    scatter, _ = _loci_panels(fig, (axes[0, 0], axes[0, 1]), result.eigenvalues, result.kind,
                              rpm, "viridis", norm, must, shown, limit)
    verdict = "stable" if np.all(result.stable) else "UNSTABLE"
    _s_plane(axes[0, 0], f"Velocity eigen loci, {result.machine_name}, {rpm[0]:.0f}–"
                         f"{rpm[-1]:.0f} rpm ({verdict}); Im s > 0 forward; numbers: modes")
    _s_plane(axes[0, 1], "Zoom: lightly damped mechanical modes (X: least-damped / unstable)")
    if scatter is not None:
        fig.colorbar(scatter, ax=axes[0, 1], label="spin speed [rpm]")
    return fig


def plot_root_locus(result, path: str | Path) -> Path:
    """PNG of :func:`root_locus_figure`."""
    return _save(root_locus_figure(result), path)


def root_locus_figure(result) -> Figure:
    """Root locus against the loop-gain factor on linear axes (every mode, and a zoom on
    the lightly damped ones; unity gain starred) and max Re s against the factor with the
    stability limits annotated."""
    g = result.gains
    fig = Figure(figsize=(12.0, 9.0), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, height_ratios=[3, 2])
    full, zoom = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
    max_ax = fig.add_subplot(grid[1, :])
    for a, label in ((full, "loci"), (zoom, "zoom"), (max_ax, "max_real")):
        a.set_label(label)
    norm = Normalize(g.min(), g.max() if g.max() > g.min() else g.min() + 1)
    whirl = np.abs(result.eigenvalues.imag) / (2 * np.pi)
    mech = [j for j, k in enumerate(result.kind) if "controller" not in k]
    limit = 1.3 * float(np.sort(whirl[:, mech].min(axis=0))[min(5, len(mech) - 1)]) if mech \
        else float(whirl.max())
    decay = -result.eigenvalues.real
    least = int(np.unravel_index(np.argmin(decay), decay.shape)[1])
    unity = g[0] <= 1.0 <= g[-1]
    at1 = None
    if unity:
        at1 = np.array([np.interp(1.0, g, c.real) + 1j * np.interp(1.0, g, c.imag)
                        for c in result.eigenvalues.T])
        must = sorted({int(np.argmax(at1.real)), least})
    else:
        must = [least]
    shown = sorted({j for j in range(len(result.kind)) if whirl[:, j].min() <= limit}
                   | set(must))
    scatter, zoom_modes = _loci_panels(fig, (full, zoom), result.eigenvalues, result.kind, g,
                                       "plasma", norm, must, shown, limit)
    if at1 is not None:
        for ax, modes in ((full, shown), (zoom, zoom_modes)):
            ax.plot(at1[modes].real, at1[modes].imag / (2 * np.pi), "*", color="k",
                    markersize=9, zorder=4, label="unity gain")
            if ax is full:
                ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.12))
    verdict = {True: "stable at unity gain", False: "UNSTABLE at unity gain",
               None: "unity gain outside the range"}[result.stable_at_unity]
    _s_plane(full, f"Root locus, {result.machine_name} at {result.speed * RPM_PER_RAD_S:.0f}"
                   f" rpm: loop gain × {g[0]:g} … {g[-1]:g} ({verdict})")
    _s_plane(zoom, "Zoom: lightly damped modes (X: least-damped)")
    if scatter is not None:
        fig.colorbar(scatter, ax=zoom, label="loop gain factor")
    max_ax.plot(g, result.max_real, color="#d62728", linewidth=1.6)
    max_ax.axhline(0.0, color="k", linewidth=0.8)
    lo, hi = _limits(result.max_real)
    max_ax.set_ylim(lo, hi)
    if hi > 0:
        max_ax.axhspan(0.0, hi, color="#f9d0d0", alpha=0.5, zorder=0)
    for lim in result.stability_limits():
        max_ax.axvline(lim, color="#d62728", linestyle="--", linewidth=1.0)
        max_ax.annotate(f"stability limit\ngain × {lim:.3g}", (lim, 0.0), xytext=(5, 12),
                        textcoords="offset points", fontsize=8, color="#d62728")
    if unity:
        max_ax.axvline(1.0, color="k", linestyle=":", linewidth=1.0)
        max_ax.annotate("unity gain", (1.0, 0.0), xytext=(5, -22), textcoords="offset points",
                        fontsize=8)
    max_ax.set_xlim(g[0], g[-1])
    max_ax.set_xlabel("loop gain factor [-]")
    max_ax.set_ylabel("max Re s [1/s]")
    max_ax.set_title("Largest real part: below 0 the loop is stable (shaded: unstable)",
                     fontsize=9)
    max_ax.grid(True, alpha=0.3)
    return fig


def _shade_unstable(ax, rpm: np.ndarray, stable: np.ndarray, label: bool) -> None:
    bad = ~np.asarray(stable, dtype=bool)
    if not bad.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(rpm[a], rpm[b - 1], color="#f9d0d0", alpha=0.7, zorder=0,
                   label="loop unstable" if label and a == edges[0] else None)


def plot_unbalance_response(result, path: str | Path, critical_speeds_rpm=None) -> Path:
    """PNG of :func:`unbalance_figure`."""
    return _save(unbalance_figure(result, critical_speeds_rpm), path)


def unbalance_figure(result, critical_speeds_rpm=None) -> Figure:
    """Unbalance response: 0-peak amplitude |Z| (orbit radius, log scale) per node with
    each bearing's auxiliary-bearing clearance drawn, the phase of Z [deg], and the
    control current amplitude per bearing, against rpm. Speeds where the loop is unstable
    are shaded (the response there is formal). ``critical_speeds_rpm`` drawn as lines."""
    rpm = result.speeds * RPM_PER_RAD_S
    fig, axes = _figure(10.0, 9.5, 3, 1, sharex=True, height_ratios=[3, 2, 2])
    ax, pax, iax = axes[0, 0], axes[1, 0], axes[2, 0]
    for a, label in ((ax, "amplitude"), (pax, "phase"), (iax, "current")):
        a.set_label(label)
    positive = rpm > 0 if np.any(rpm > 0) else np.ones_like(rpm, dtype=bool)
    stable = result.stable
    for j, node in enumerate(result.nodes):
        style = {"color": _COLOURS[j % len(_COLOURS)], "linestyle": _DASHES[j % len(_DASHES)],
                 "linewidth": 1.5}
        ax.semilogy(rpm[positive], result.amplitude[positive, j] * 1e6, label=f"node {node}",
                    **style)
        pax.plot(rpm[positive], result.phase_deg[positive, j], **style)
    for j, name in enumerate(result.bearings):
        iax.plot(rpm, result.current_amplitude[:, j], color=_COLOURS[j % len(_COLOURS)],
                 linestyle=_DASHES[j % len(_DASHES)], linewidth=1.5, label=f"bearing {name}")
    for peak in result.peaks():
        ax.plot(peak["speed_rpm"], peak["amplitude_m"] * 1e6, "v", color="k", markersize=5)
    amp = result.amplitude[positive] * 1e6
    finite = amp[np.isfinite(amp) & (amp > 0)]
    lo = float(finite.min()) if finite.size else 1e-3
    hi = float(finite.max()) if finite.size else 1.0
    for k, (name, c) in enumerate(zip(result.bearings, result.clearances, strict=False)):
        if c is None:
            continue
        ax.axhline(c * 1e6, color="#7f0000", linestyle=_DASHES[k % len(_DASHES)],
                   linewidth=1.2, label=f"clearance {name}: {c * 1e6:.0f} µm")
        hi = max(hi, c * 1e6)
    ax.set_ylim(lo / 2.0, hi * 2.0)
    for c in np.atleast_1d(critical_speeds_rpm if critical_speeds_rpm is not None else []):
        for a in (ax, pax, iax):
            a.axvline(c, color="#d62728", linestyle="--", linewidth=0.9)
        ax.annotate(f"{c:.0f} rpm", (c, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(3, -12), textcoords="offset points", fontsize=8, color="#d62728")
    for k, a in enumerate((ax, pax, iax)):
        _shade_unstable(a, rpm, stable, label=k == 0)
    verdict = "stable at every speed" if np.all(stable) else "UNSTABLE at shaded speeds"
    elliptical = getattr(result, "elliptical", False)
    if elliptical:  # supports that differ in x and y: elliptical orbits
        ax.set_ylabel("0-peak [µm]\n(major semi-axis |Z+| + |Z-|)")
        ax.set_title(f"Unbalance response, {result.machine_name} ({verdict}); elliptical "
                     "orbits: largest 0-peak excursion; ▼ peak per node", fontsize=10)
    else:
        ax.set_ylabel("amplitude |Z|, 0-peak [µm]")
        ax.set_title(f"Unbalance response, {result.machine_name} ({verdict}); |Z| = orbit "
                     "radius = 0-peak (peak-peak = 2|Z|); ▼ peak per node", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    pax.set_ylabel("phase of Z+ [deg]" if elliptical else "phase of Z [deg]")
    pax.set_title("Phase relative to the unbalance (unwrapped; lag negative)", fontsize=9)
    pax.grid(True, alpha=0.3)
    iax.set_xlim(rpm[0], rpm[-1])
    iax.set_xlabel("spin speed [rpm]")
    iax.set_ylabel("control current, 0-peak [A]\n(major semi-axis)" if elliptical
                   else "control current |i_c|, 0-peak [A]")
    iax.grid(True, alpha=0.3)
    if result.bearings:
        iax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return fig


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
    """|S| in dB against frequency (log), ISO 14839-3 zones shaded, peak marked
    (:func:`sensitivity_figure`), saved to ``path``."""
    return _save(sensitivity_figure(result), path)


def sensitivity_figure(result) -> Figure:
    """|S| in dB against frequency (log), ISO 14839-3 zones shaded and named on the right,
    peak marked and labelled on the side with room for it. The peak is refined between
    grid points, so the curve is drawn through it: a sharp resonance the grid steps over
    still reaches its marker. For an unstable loop the zones are not drawn and the figure
    says UNSTABLE: its |S| is no stability margin."""
    f, db = with_peak(result.frequencies_hz, result.magnitude_db, result.peak_frequency_hz,
                      20 * np.log10(result.peak))
    fig, axes = _figure(8.0, 4.8)
    ax = axes[0, 0]
    peak_db = 20 * np.log10(result.peak)
    top = max(float(db.max()), peak_db, 20 * np.log10(5.0)) + 3.0
    bottom = min(float(db.min()), -20.0) - 3.0
    stable = result.zone != UNSTABLE
    edges = [bottom] + [20 * np.log10(lim) for lim, _ in SENSITIVITY_ZONES] + [top]
    if stable:
        for (lo, hi), letter in zip(zip(edges[:-1], edges[1:], strict=True), "ABCD",
                                    strict=True):
            ax.axhspan(lo, hi, color=_ZONE_COLOURS[letter], zorder=0)
        # the zone names as ticks of a right-hand axis: inside the layout, never clipped
        zones = ax.secondary_yaxis("right")
        zones.set_yticks([(lo + hi) / 2 for lo, hi in zip(edges[:-1], edges[1:], strict=True)],
                         [f"zone {letter}" for letter in "ABCD"])
        zones.tick_params(length=0, labelsize=8)
    if not stable:
        ax.set_facecolor("#f9d0d0")
        ax.text(0.5, 0.05, f"UNSTABLE LOOP (least decay {result.least_decay:.3g} 1/s): "
                "no ISO 14839-3 zone", transform=ax.transAxes, ha="center", fontsize=11,
                color="#a02020", fontweight="bold")
    ax.semilogx(f, db, color="#1f77b4", linewidth=1.6, label="|S|")
    ax.plot(result.peak_frequency_hz, peak_db, "o", color="#d62728", markersize=7)
    zone = f"zone {result.zone}" if stable else "unstable loop"
    # the label on the side of the peak with room for it, inside the axes
    left = np.log(result.peak_frequency_hz / f[0]) > 0.6 * np.log(f[-1] / f[0])
    ax.annotate(f"peak {result.peak:.2f} ({peak_db:.1f} dB)\nat {result.peak_frequency_hz:.0f} Hz,"
                f" {zone}", (result.peak_frequency_hz, peak_db),
                xytext=(-14 if left else 14, -34), ha="right" if left else "left",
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
    return fig


def plot_api617(audit, path: str | Path) -> Path:
    """API 617 chart: the response to the API unbalance amount Ua (0-peak) at each
    bearing's actuator node against rpm with 75 % of its clearance, the operating range
    shaded green, each critical speed with the band its required separation margin
    forbids to the operating range (red: fails, grey: passes)."""
    r = audit.response
    rpm = r.speeds * RPM_PER_RAD_S
    n_min, n_mcs = audit.operating_speed_range_rpm
    fig, axes = _figure(10.0, 5.5)
    ax = axes[0, 0]
    ax.axvspan(n_min, n_mcs, color="#d9f2d9", zorder=0, label="operating range")
    positive = rpm > 0 if np.any(rpm > 0) else np.ones_like(rpm, dtype=bool)
    for k, b in enumerate(audit.bearings):
        node = r.nodes.index(_actuator_node(audit, k))
        colour = _COLOURS[k % len(_COLOURS)]
        ax.semilogy(rpm[positive], r.amplitude[positive, node] * audit.unbalance_scale * 1e6,
                    color=colour, linewidth=1.6,
                    label=f"bearing {b['bearing']}: response to Ua (0-peak)")
        if b["limit_m"] is not None:
            ax.axhline(b["limit_m"] * 1e6, color=colour, linestyle="--", linewidth=1.2,
                       label=f"75 % of clearance {b['bearing']}: {b['limit_m'] * 1e6:.0f} µm")
    for n, c in enumerate(audit.criticals, start=1):
        colour = "#a0a0a0" if c["passes"] else "#d62728"
        ax.axvline(c["speed_rpm"], color=colour, linewidth=1.2)
        req = c["required_margin_pct"] / 100.0
        if req > 0:
            edge = c["speed_rpm"] / (1 - req) if c["side"] == "below" else \
                c["speed_rpm"] / (1 + req)
            ax.axvspan(min(edge, c["speed_rpm"]), max(edge, c["speed_rpm"]), color=colour,
                       alpha=0.18, zorder=0)
        af = c["amplification_factor"]
        ax.annotate(f"{n}: {c['speed_rpm']:.0f} rpm\nAF {af:.2f}" if af is not None else
                    f"{n}: {c['speed_rpm']:.0f} rpm\nAF n/a", (c["speed_rpm"], 1.0),
                    xycoords=("data", "axes fraction"), xytext=(3, -24 - 22 * (n % 2)),
                    textcoords="offset points", fontsize=7, color=colour)
    ax.set_xlim(rpm[0], rpm[-1])
    ax.set_xlabel("spin speed [rpm]")
    ax.set_ylabel("amplitude at the actuator, 0-peak [µm]")
    verdict = "PASS" if audit.passes else ("UNSTABLE" if not audit.stable_everywhere
                                           else "FAIL")
    ax.set_title(f"API 617 audit, {audit.machine_name}: {verdict}; Ua = "
                 f"{audit.unbalance_amount * 1e6:.3g} g·mm; shaded around a critical speed: "
                 "its required margin", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return _save(fig, path)


def _actuator_node(audit, k: int) -> int:
    return audit.bearings[k]["actuator_node"]
