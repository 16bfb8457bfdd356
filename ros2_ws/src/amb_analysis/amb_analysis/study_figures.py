"""Figures of a design study: stability map over two grid parameters, a line over one,
histograms and scatter plots for a Monte-Carlo sample. Failed variants are marked, never
plotted as values; only finite numbers are drawn."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .iso14839 import SENSITIVITY_ZONES as ZONE_LIMITS


def _metric(study, metric: str | None) -> str:
    t = study.table
    if metric is not None:
        if metric not in t:
            raise ValueError(f"metric: no column {metric!r} in the study table")
        return metric
    if "least_decay" in t:
        return "least_decay"
    numeric = [c for c in t.columns if c not in ("variant", *study.parameters)
               and t[c].dtype.kind == "f"]
    if not numeric:
        raise ValueError("plot: the study has no numeric result column")
    return numeric[0]


def _label(metric: str) -> str:
    return {"least_decay": "least decay rate -Re s [1/s]"}.get(metric, metric)


def plot_study(study, path: str | Path, metric: str | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    metric = _metric(study, metric)
    if study.kind == "grid" and len(study.parameters) == 2:
        fig = _stability_map(plt, study, metric)
    elif study.kind == "grid" and len(study.parameters) == 1:
        fig = _line(plt, study, metric)
    else:
        fig = _histograms(plt, study, metric)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _ok(study):
    t = study.table
    return t[t["error"].isna()]


def _stability_map(plt, study, metric: str):
    t = study.table
    px, py = study.parameters
    xs, ys = np.unique(t[px].to_numpy(float)), np.unique(t[py].to_numpy(float))
    Z = np.full((ys.size, xs.size), np.nan)
    failed = []
    failed_rows = t["error"].notna().to_numpy()
    X, Y, V = t[px].to_numpy(float), t[py].to_numpy(float), t[metric].to_numpy(float)
    for k in range(len(t)):
        if failed_rows[k]:
            failed.append((X[k], Y[k]))
        elif np.isfinite(V[k]):
            Z[np.searchsorted(ys, Y[k]), np.searchsorted(xs, X[k])] = V[k]
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    masked = np.ma.masked_invalid(Z)
    if metric == "least_decay" and masked.count():
        # red unstable, green stable, whatever the two ranges: the norm's centre is 0
        from matplotlib.colors import TwoSlopeNorm

        lo, hi = float(masked.min()), float(masked.max())
        span = max(abs(lo), abs(hi), 1e-12)
        norm = TwoSlopeNorm(vcenter=0.0, vmin=min(lo, -1e-3 * span), vmax=max(hi, 1e-3 * span))
        mesh = ax.pcolormesh(xs, ys, masked, cmap="RdYlGn", norm=norm, shading="nearest")
    else:
        mesh = ax.pcolormesh(xs, ys, masked, cmap="viridis", shading="nearest")
    fig.colorbar(mesh, ax=ax, label=_label(metric))
    if metric == "least_decay" and masked.count() and xs.size > 1 and ys.size > 1 \
            and masked.min() < 0 < masked.max():
        cs = ax.contour(xs, ys, masked, levels=[0.0], colors="k", linewidths=1.5)
        ax.clabel(cs, fmt={0.0: "stability limit"}, fontsize=8)
    if failed:
        fx, fy = zip(*failed, strict=True)
        ax.plot(fx, fy, "kx", ms=9, label=f"failed variant ({len(failed)})")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel(px)
    ax.set_ylabel(py)
    title = f"{study.machine_name}: {_label(metric)}"
    if "stable" in study.table:
        ok = _ok(study)
        title += f"\nstable in {int(ok['stable'].astype(bool).sum())} of {len(ok)} variants"
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def _line(plt, study, metric: str):
    ok = _ok(study)
    (p,) = study.parameters
    x, y = ok[p].to_numpy(float), ok[metric].to_numpy(float)
    keep = np.isfinite(x) & np.isfinite(y)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(x[keep], y[keep], "o-")
    if metric == "least_decay":
        ax.axhline(0.0, color="r", lw=1, label="stability limit")
        ax.legend()
    ax.set_xlabel(p)
    ax.set_ylabel(_label(metric))
    ax.set_title(f"{study.machine_name}: {len(ok)} of {len(study.table)} variants ran",
                 fontsize=10)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def _histograms(plt, study, metric: str):
    ok = _ok(study)
    outcomes = [metric] + [c for c in ok.columns if c.startswith("sensitivity_peak_")
                           and not c.startswith("sensitivity_peak_hz_")]
    params = list(study.parameters)
    ncols = max(len(outcomes), min(len(params), 5))
    fig, axes = plt.subplots(2, ncols, figsize=(3.4 * ncols, 6.4), squeeze=False)
    for k, c in enumerate(outcomes):
        ax = axes[0, k]
        v = ok[c].to_numpy(float)
        v = v[np.isfinite(v)]
        ax.hist(v, bins=40, color="tab:blue", alpha=0.8)
        if c == "least_decay":
            ax.axvline(0.0, color="r", lw=1.2, label="stability limit")
            n_stable = int(ok["stable"].astype(bool).sum()) if "stable" in ok else int(
                np.sum(v > 0))
            ax.set_title(f"stable: {n_stable} of {len(ok)} "
                         f"({100 * n_stable / max(len(ok), 1):.1f} %)", fontsize=9)
        else:
            letters = [z for _, z in ZONE_LIMITS] + ["D"]
            for k_zone, (limit, letter) in enumerate(ZONE_LIMITS):
                if v.size and v.min() * 0.9 <= limit <= v.max() * 1.1:
                    ax.axvline(limit, color="r", lw=1, ls="--")
                    ax.text(limit, ax.get_ylim()[1] * 0.92, f"{letter}|{letters[k_zone + 1]}",
                            color="r", fontsize=8, ha="center",
                            bbox={"fc": "white", "ec": "none", "pad": 1})
            ax.set_title(f"peak |S|, max {v.max():.3g}" if v.size else "no data", fontsize=9)
        ax.set_xlabel(_label(c), fontsize=8)
        ax.set_ylabel("variants")
    for k in range(len(outcomes), ncols):
        axes[0, k].axis("off")
    y = ok[metric].to_numpy(float)
    for k in range(ncols):
        ax = axes[1, k]
        if k >= len(params):
            ax.axis("off")
            continue
        x = ok[params[k]].to_numpy(float)
        keep = np.isfinite(x) & np.isfinite(y)
        ax.plot(x[keep], y[keep], ".", ms=3, alpha=0.6)
        if metric == "least_decay":
            ax.axhline(0.0, color="r", lw=1)
        ax.set_xlabel(params[k], fontsize=7)
        ax.set_ylabel(_label(metric), fontsize=8)
    if len(params) > ncols:
        axes[1, -1].set_title(f"(+{len(params) - ncols} more parameters in the table)",
                              fontsize=7)
    failed = len(study.table) - len(ok)
    fig.suptitle(f"{study.machine_name}: Monte Carlo, {len(study.table)} samples"
                 + (f", {failed} failed" if failed else ""), fontsize=11)
    fig.tight_layout()
    return fig
