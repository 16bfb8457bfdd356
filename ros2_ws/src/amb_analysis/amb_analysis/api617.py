"""Design audit of the unbalance response: API 617 separation margins and unbalance
amount, clearance use at the auxiliary bearings, ISO 14839-2 zones.

Everything is read off the exact closed loop (:func:`~amb_analysis.unbalance_response`,
:func:`~amb_analysis.campbell`); nothing here is a new model. Speeds in rad/s inside,
rpm at the edges (``*_rpm``). Amplitudes are 0-peak (orbit radius |Z|).

- **Critical speeds**: the 1x crossings of the Campbell diagram of modes with damping
  ratio below :data:`~amb_analysis.campbell.CRITICAL_DAMPING_RATIO` (API 684).
- **Amplification factor** (half-power method, API 684): on the unbalance response at the
  response node with the largest peak near the crossing, ``AF = N_c / (N_2 - N_1)``, N_c
  the peak speed and N_1 < N_c < N_2 the speeds where the amplitude is the peak over
  sqrt 2 (each refined on a local dense sweep). No half-power points in the sweep: AF is
  not determined and the largest required margin is assumed (conservative). A mode the
  unbalance does not excite (no peak within 15 % of its crossing): AF = 1 / (2 zeta) from
  the eigenvalue, said so in ``af_method``.
- **Separation margin** from the nearest end of the operating range (n_min, n_mcs):
  ``100 (n_min - N_c) / n_min`` below, ``100 (N_c - n_mcs) / n_mcs`` above, negative inside.
- **Required margin** (API 617): 0 for AF < 2.5 (critically damped), else
  ``min(16, 17 (1 - 1/(AF - 1.5)))`` below the range and
  ``min(26, 10 + 17 (1 - 1/(AF - 1.5)))`` above it (inside: the rule of the nearer end).
  A row passes when AF < 2.5 or the margin is at least the required one.
- **Unbalance amount** (API 617): ``Ua = 2 Ur``, ``Ur = 6350 W / N_mc`` [g mm] with W the
  journal static load [kg] for the first mode: the sum of the bearings' static loads, the
  rotor weight. The machine's own unbalance distribution is scaled to a total of Ua.
- **Vibration limit** (API 617): ``A1 = 25.4 sqrt(12 000 / N_mc)`` um peak-peak, at most
  25.4 um, against the scaled response at each bearing's sensor (peak-peak ``2 |Z|``)
  within the operating range.
- **Clearance use**: the scaled response at each bearing's actuator node (where the
  auxiliary bearing sits) over the whole sweep, against 75 % of that bearing's radial
  clearance (API 617's 75 % of the diametral clearance, compared peak-peak, is the same
  ratio for a circular orbit).
- **ISO 14839-2**: zone of the largest unscaled (machine file) unbalance orbit at each
  bearing's sensor within the operating range, against its clearance (A < 0.3, B < 0.4,
  C < 0.5 of Cmin).

An unstable loop gets no margin, no zone and no pass: every verdict says "unstable".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from amb_model.machine import Machine
from amb_model.rotor_properties import rotor_mass

from . import arguments, export
from .campbell import campbell
from .iso14839 import UNSTABLE, displacement_zone
from .response import unbalance_response
from .units import RPM, RPM_PER_RAD_S

G = 9.80665  # m/s^2, for the static loads in N
#: API 617: AF below this is critically damped (no separation margin required).
AF_CRITICALLY_DAMPED = 2.5
#: API 617: the unbalance response may use this fraction of the clearance.
CLEARANCE_FRACTION = 0.75
_LOCAL_POINTS = 81


def vibration_limit_pp(n_mcs_rpm: float) -> float:
    """API 617 unbalance-response vibration limit [m, peak-peak] at the maximum
    continuous speed ``n_mcs_rpm``: 25.4 um sqrt(12 000 / N_mc), at most 25.4 um."""
    return min(25.4e-6 * math.sqrt(12000.0 / n_mcs_rpm), 25.4e-6)


def required_margin_pct(af: float | None, above: bool) -> float:
    """API 617 separation margin [%] a critical speed with amplification factor ``af``
    needs below (``above=False``) or above the operating range. ``af=None`` (not
    determined): the largest margin (16 or 26 %)."""
    if af is None:
        return 26.0 if above else 16.0
    if af < AF_CRITICALLY_DAMPED:
        return 0.0
    share = 17.0 * (1.0 - 1.0 / (af - 1.5))
    return min(26.0, 10.0 + share) if above else min(16.0, share)


def separation_margin_pct(speed_rpm: float, n_min: float, n_mcs: float) -> tuple[float, bool]:
    """Margin [%] of a critical speed from the nearest end of (n_min, n_mcs) [rpm] and
    whether that end is the upper one. Negative inside the range."""
    below = 100.0 * (n_min - speed_rpm) / n_min if n_min > 0 else -math.inf
    above = 100.0 * (speed_rpm - n_mcs) / n_mcs
    if speed_rpm <= n_min:
        return below, False
    if speed_rpm >= n_mcs:
        return above, True
    # inside: the nearer end (in rpm)
    if speed_rpm - n_min < n_mcs - speed_rpm:
        return below, False
    return above, True


def half_power(speeds: np.ndarray, amplitude: np.ndarray, near: float | None = None,
               window: float = 0.15) -> dict[str, float] | None:
    """Half-power points of a sampled amplitude curve around its peak.

    The peak is the largest local maximum within ``near * (1 +- window)`` (or the global
    maximum), refined by a parabola through its three samples; N_1 and N_2 by linear
    interpolation where the curve crosses peak / sqrt 2. Returns ``{"peak_speed",
    "peak", "n1", "n2", "af"}`` or ``None`` when no interior peak or a half-power point
    is missing."""
    x = np.asarray(speeds, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    inner = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:])) + 1
    if near is not None:
        inner = inner[np.abs(x[inner] - near) <= window * abs(near)]
    if not inner.size:
        return None
    k = int(inner[np.argmax(a[inner])])
    p = np.polyfit(x[k - 1:k + 2] - x[k], a[k - 1:k + 2], 2)
    if p[0] < 0:
        dx = float(np.clip(-p[1] / (2 * p[0]), x[k - 1] - x[k], x[k + 1] - x[k]))
        xp, yp = x[k] + dx, float(np.polyval(p, dx))
    else:
        xp, yp = float(x[k]), float(a[k])
    level = yp / math.sqrt(2.0)
    left = np.flatnonzero(a[:k + 1] < level)
    right = np.flatnonzero(a[k:] < level)
    if not left.size or not right.size:
        return None
    i = int(left[-1])  # a[i] < level <= a[i + 1]
    n1 = x[i] + (level - a[i]) * (x[i + 1] - x[i]) / (a[i + 1] - a[i])
    m = k + int(right[0])  # a[m - 1] >= level > a[m]
    n2 = x[m - 1] + (a[m - 1] - level) * (x[m] - x[m - 1]) / (a[m - 1] - a[m])
    return {"peak_speed": float(xp), "peak": float(yp), "n1": float(n1), "n2": float(n2),
            "af": float(xp / (n2 - n1))}


@dataclass(frozen=True)
class Api617Audit:
    """Result of :func:`api617`. ``criticals``: one dict per critical speed; ``bearings``:
    one dict per magnetic bearing (static load, clearance use, ISO 14839-2 zone)."""

    machine_name: str
    operating_speed_range_rpm: tuple[float, float]
    speeds: np.ndarray  # rad/s, the sweep
    stable: np.ndarray  # per speed of the sweep
    criticals: list[dict[str, Any]]
    unbalance_amount: float  # kg m, API 617 Ua
    unbalance_scale: float  # factor applied to the machine's unbalance to reach Ua
    journal_static_load_kg: float  # W of the first mode
    bearings: list[dict[str, Any]] = field(default_factory=list)
    response: Any = field(default=None, repr=False)  # the unscaled UnbalanceResponse

    @property
    def stable_everywhere(self) -> bool:
        return bool(np.all(self.stable))

    @property
    def passes(self) -> bool:
        """Stable, every critical speed's margin met, clearance use within 75 %, the
        vibration limit met in the operating range."""
        return (self.stable_everywhere and all(r["passes"] for r in self.criticals)
                and all(b["clearance_passes"] is not False for b in self.bearings)
                and all(b["vibration_passes"] for b in self.bearings))

    def summary(self) -> dict[str, Any]:
        return {"machine": self.machine_name, "stable_everywhere": self.stable_everywhere,
                "passes": self.passes,
                "operating_speed_range_rpm": list(self.operating_speed_range_rpm),
                "sweep_rpm": [float(self.speeds[0] * RPM_PER_RAD_S),
                              float(self.speeds[-1] * RPM_PER_RAD_S)],
                "unbalance_amount_kg_m": self.unbalance_amount,
                "unbalance_scale": self.unbalance_scale,
                "journal_static_load_kg": self.journal_static_load_kg,
                "criticals": self.criticals, "bearings": self.bearings}

    def to_json(self, path: str | Path) -> Path:
        return export.write_json(path, {**self.summary(), "speeds": self.speeds,
                                        "stable": self.stable})

    def to_csv(self, path: str | Path) -> Path:
        rows = self.criticals
        cols = ["speed_rpm", "mode", "damping_ratio", "amplification_factor",
                "separation_margin_pct", "required_margin_pct", "passes"]
        data = [[float(r[c]) if r[c] is not None else float("nan") for r in rows]
                for c in cols]
        return export.write_csv(path, cols, [np.asarray(d) for d in data])

    def plot(self, path: str | Path) -> Path:
        from .figures import plot_api617

        return plot_api617(self, path)

    def log_to(self, recording=None) -> None:
        """Nothing to stream: the audit is a table (the figures come from its parts)."""


def _journal_loads(machine: Machine) -> list[float]:
    """Static load of each magnetic bearing [kg]: the rotor weight shared by the lever
    rule between the two outermost bearings (all of it on one bearing if it is the only
    one; the inner ones of three or more carry none in this statically determinate
    estimate)."""
    bearings = machine.magnetic_bearings
    mass = rotor_mass(machine)
    if not bearings:
        return []
    if len(bearings) == 1:
        return [mass]
    z = machine.node_positions
    zc = _centre_of_mass(machine)
    nodes = [b.actuator_node for b in bearings]
    a, b = int(np.argmin([z[n] for n in nodes])), int(np.argmax([z[n] for n in nodes]))
    za, zb = z[nodes[a]], z[nodes[b]]
    loads = [0.0] * len(bearings)
    loads[a] = mass * (zb - zc) / (zb - za)
    loads[b] = mass * (zc - za) / (zb - za)
    return loads


def _centre_of_mass(machine: Machine) -> float:
    z = machine.node_positions
    total, moment, k = 0.0, 0.0, 0
    for e in machine.rotor.elements:
        rho = machine.materials[e.material].rho
        seg = e.length / e.n
        for _ in range(e.n):
            m = math.pi / 4 * (e.od**2 - e.id**2) * seg * rho
            total += m
            moment += m * (z[k] + seg / 2)
            k += 1
    for m in machine.rotor.masses:
        total += m.m
        moment += m.m * z[m.node]
    return moment / total


def _default_nodes(machine: Machine) -> list[int]:
    nodes = {b.sensor_node for b in machine.magnetic_bearings}
    nodes |= {b.actuator_node for b in machine.magnetic_bearings}
    nodes |= {u.node for u in machine.unbalance}
    return sorted(nodes) or list(range(machine.n_nodes))


def api617(machine: Machine, speeds, operating_speed_range_rpm: tuple[float, float],
           nodes=None, progress=None) -> Api617Audit:
    """API 617 / ISO 14839-2 audit of ``machine`` over ``speeds`` [rad/s] (ascending, up
    to at least the trip speed you care about) for the operating range ``(n_min, n_mcs)``
    [rpm]. ``nodes``: response nodes for the amplification factors (default the bearings'
    sensor and actuator nodes and the unbalance nodes). See the module docstring."""
    speeds = arguments.sweep("speeds", speeds, ascending=True)
    n_min, n_mcs = (arguments.value("operating_speed_range_rpm", v)
                    for v in operating_speed_range_rpm)
    if not 0 < n_min <= n_mcs:
        raise ValueError(f"operating_speed_range_rpm: need 0 < n_min <= n_mcs, got "
                         f"({n_min:g}, {n_mcs:g})")
    if not machine.unbalance:
        raise ValueError("api617: the machine file defines no unbalance (its distribution "
                         "is scaled to API 617's Ua)")
    nodes = _default_nodes(machine) if nodes is None else [int(n) for n in nodes]
    bearings = machine.magnetic_bearings
    act = [b.actuator_node for b in bearings]
    all_nodes = list(dict.fromkeys([*nodes, *act]))
    resp = unbalance_response(machine, speeds, all_nodes, progress=progress)
    stable = resp.stable
    loads = _journal_loads(machine)
    w = float(sum(loads)) if loads else rotor_mass(machine)
    ur_g_mm = 6350.0 * w / n_mcs
    ua = 2.0 * ur_g_mm * 1e-6  # g mm -> kg m
    me_total = float(sum(u.me for u in machine.unbalance))
    scale = ua / me_total if me_total > 0 else 0.0
    crit_rows = []
    c = campbell(machine, speeds)
    for r in c.crossings():
        if not r["critical"]:
            continue
        crit_rows.append(_critical_row(machine, resp, all_nodes, nodes, r, n_min, n_mcs,
                                       stable))
    rows_b = []
    in_range = (speeds >= n_min * RPM) & (speeds <= n_mcs * RPM)
    for k, b in enumerate(bearings):
        j = all_nodes.index(b.actuator_node)
        peak_scaled = float(resp.amplitude[:, j].max() * scale)
        sensor = resp.sensor_amplitude[:, k]
        own = float(sensor[in_range].max()) if in_range.any() else float("nan")
        pp = 2.0 * own * scale  # the scaled response, peak-peak, in the operating range
        row = {"bearing": b.name, "actuator_node": b.actuator_node,
               "sensor_node": b.sensor_node, "static_load_kg": loads[k],
               "clearance_m": b.clearance,
               "scaled_peak_m": peak_scaled, "limit_m": None, "clearance_use": None,
               "clearance_passes": None, "iso14839_2_displacement_m": own,
               "iso14839_2_zone": None, "vibration_limit_pp_m": vibration_limit_pp(n_mcs),
               "scaled_pp_in_range_m": pp,
               "vibration_passes": bool(np.all(stable)) and bool(pp <= vibration_limit_pp(n_mcs))}
        if b.clearance is not None:
            row["limit_m"] = CLEARANCE_FRACTION * b.clearance
            row["clearance_use"] = peak_scaled / b.clearance
            row["clearance_passes"] = bool(np.all(stable)) and peak_scaled <= row["limit_m"]
            if np.isfinite(own):
                row["iso14839_2_zone"] = displacement_zone(own, b.clearance,
                                                           stable=bool(np.all(stable)))
        if not np.all(stable):
            row["iso14839_2_zone"] = UNSTABLE
            row["clearance_passes"] = False
        rows_b.append(row)
    return Api617Audit(machine.name, (n_min, n_mcs), speeds, stable, crit_rows, ua, scale, w,
                       rows_b, resp)


def _critical_row(machine, resp, all_nodes, nodes, crossing, n_min, n_mcs, stable):
    speed = crossing["speed"]
    cols = [all_nodes.index(n) for n in nodes]
    best, best_node = None, None
    for j, n in zip(cols, nodes, strict=True):
        hp = half_power(resp.speeds, resp.amplitude[:, j], near=speed)
        if hp is not None and (best is None or hp["peak"] > best["peak"]):
            best, best_node = hp, n
    method = "half-power"
    if best is not None:
        # refine on a local dense sweep across the half-power band
        lo, hi = best["n1"], best["n2"]
        pad = 0.5 * (hi - lo)
        local = np.linspace(max(lo - pad, 0.0), hi + pad, _LOCAL_POINTS)
        fine = unbalance_response(machine, local, [best_node])
        hp = half_power(local, fine.amplitude[:, 0], near=best["peak_speed"], window=0.5)
        if hp is not None:
            best = hp
        af = best["af"]
        peak_rpm = best["peak_speed"] * RPM_PER_RAD_S
    else:
        zeta = crossing["damping_ratio"]
        af = 1.0 / (2.0 * zeta) if zeta > 0 else None
        method = "1/(2 zeta): no response peak near the crossing"
        peak_rpm = crossing["speed_rpm"]
        if zeta <= 0:
            method = "not determined: mode not damped"
    near_peak = peak_rpm if best is not None else crossing["speed_rpm"]
    margin, above = separation_margin_pct(near_peak, n_min, n_mcs)
    required = required_margin_pct(af, above)
    is_stable = bool(np.all(stable))
    passes = is_stable and ((af is not None and af < AF_CRITICALLY_DAMPED)
                            or margin >= required)
    return {"speed_rpm": float(near_peak), "crossing_rpm": crossing["speed_rpm"],
            "mode": crossing["mode"], "kind": crossing["kind"],
            "damping_ratio": crossing["damping_ratio"],
            "amplification_factor": af, "af_method": method,
            "node": best_node, "side": "above" if above else "below",
            "separation_margin_pct": float(margin), "required_margin_pct": float(required),
            "passes": bool(passes), "verdict": ("pass" if passes else "fail") if is_stable
            else UNSTABLE}
