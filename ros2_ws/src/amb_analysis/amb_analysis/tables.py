"""Text tables and one-line verdicts of the results, as the command line and the demo
print them. The stability verdict comes first: every other number of an unstable loop
is read in its light."""

from __future__ import annotations

import numpy as np

from .campbell import CRITICAL_DAMPING_RATIO
from .stability import MARGINAL
from .units import RPM_PER_RAD_S


def damping_text(zeta: float) -> str:
    """A damping ratio as a table shows it: three decimals, or two significant digits
    below 0.01 (a lightly damped mode at 2.9e-4 must not read as 0.000, undamped);
    within the stability verdict's round-off (``|zeta| <= MARGINAL``) it is 0.000,
    marginal, as the verdict says (not -6e-15, which would read as unstable)."""
    if abs(zeta) <= MARGINAL:
        return "0.000"
    return f"{zeta:.3f}" if abs(zeta) >= 0.01 else f"{zeta:.2g}"


def table(rows: list[list], header: list[str]) -> str:
    """Columns padded to width; numeric columns right-aligned."""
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
    return table(
        [[r["mode"], r["kind"], f"{round(r['whirl_hz'], 1) + 0.0:.1f}",
          f"{round(r['whirl_rpm']) + 0.0:.0f}",
          f"{r['decay']:.4g}", damping_text(r["damping_ratio"])] for r in rows],
        ["mode", "kind", "whirl [Hz]", "whirl [rpm]", "decay [1/s]", "damping [-]"],
    )


def stability_verdict(result) -> str:
    """One line: stable over the sweep (and the least-damped mode), or where and which
    mode goes unstable first."""
    rpm = result.speeds * RPM_PER_RAD_S
    span = f"{rpm[0]:.0f}-{rpm[-1]:.0f} rpm"
    decay = result.decay
    if np.all(result.stable):
        i, j = np.unravel_index(np.argmin(decay), decay.shape)
        marginal = (" - undamped modes, decay 0 up to round-off: marginal"
                    if decay[i, j] <= 0 else "")
        return (f"STABLE over {span}: least decay {decay[i, j]:.3g} 1/s "
                f"(mode {j}, {result.kind_at(i, j)}, {abs(result.whirl_hz[i, j]):.0f} Hz "
                f"at {rpm[i]:.0f} rpm{marginal})")
    i = int(np.flatnonzero(~result.stable)[0])
    j = int(np.argmin(decay[i]))
    worst = np.unravel_index(np.argmin(decay), decay.shape)
    return (f"UNSTABLE at {rpm[i]:.0f} rpm (first of {span}): mode {j} "
            f"({result.kind_at(i, j)}, {abs(result.whirl_hz[i, j]):.0f} Hz) decay "
            f"{decay[i, j]:.3g} 1/s; least decay {decay[worst]:.3g} 1/s at "
            f"{rpm[worst[0]]:.0f} rpm; unstable modes {result.unstable_modes}")


def critical_speed_lines(result) -> str:
    """The critical speeds (1x crossings of modes with damping ratio below the API 684
    threshold) and how many well-damped crossings were left out."""
    rows = result.crossings()
    crit = [r for r in rows if r["critical"]]
    rule = f"damping ratio < {CRITICAL_DAMPING_RATIO:g}, API 684"
    left_out = len(rows) - len(crit)
    tail = (f"; {left_out} crossing(s) of well-damped modes (zeta >= "
            f"{CRITICAL_DAMPING_RATIO:g}) not critical" if left_out else "")
    if not crit:
        return f"Critical speeds ({rule}): none in the sweep{tail}"
    parts = [f"{r['speed_rpm']:.0f} rpm (mode {r['mode']}, zeta {damping_text(r['damping_ratio'])})"
             for r in crit]
    return f"Critical speeds ({rule}): " + ", ".join(parts) + tail


def point_verdict(stable: bool, least_decay: float, where: str) -> str:
    """One line for a result at one speed."""
    word = "STABLE" if stable else "UNSTABLE"
    return f"Stability at {where}: {word} (least decay {least_decay:.3g} 1/s)"


def sweep_verdict(stable: np.ndarray, least_decay: np.ndarray, speeds: np.ndarray) -> str:
    """One line for a result over a speed sweep [rad/s]."""
    rpm = np.asarray(speeds) * RPM_PER_RAD_S
    span = f"{rpm[0]:.0f}-{rpm[-1]:.0f} rpm"
    i = int(np.argmin(least_decay))
    if np.all(stable):
        return (f"Stability: STABLE over {span} (least decay {least_decay[i]:.3g} 1/s at "
                f"{rpm[i]:.0f} rpm)")
    bad = rpm[~np.asarray(stable)]
    return (f"Stability: UNSTABLE at {bad.size} of {rpm.size} speeds ({bad[0]:.0f}-"
            f"{bad[-1]:.0f} rpm; least decay {least_decay[i]:.3g} 1/s at {rpm[i]:.0f} rpm): "
            "the response there is a formal steady state the machine never reaches")
