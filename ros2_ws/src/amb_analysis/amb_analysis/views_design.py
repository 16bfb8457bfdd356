"""The design views in rerun (rerun-sdk 0.41): mode shapes, loop transfer, compliance,
critical speed map.

Entity paths:

===============================================  ==========================================
``mode_shapes/shape_NN``                         static LineStrips3D: (z, Re U, Im U) [m, -]
``mode_shapes/shape_NN/nodes``                   static Points3D at the nodes
``mode_shapes/axis``                             static LineStrips3D, the undeflected axis
``mode_shapes/bearings``, ``.../disks``          static Points3D on the axis, labelled
``loop/<bearing>/<axis>/<C|P|L>/magnitude_db``   20 log10 |.| against ``frequency_hz``
``loop/<bearing>/<axis>/<C|P|L>/phase_deg``      arg [deg] against ``frequency_hz``
``loop/<bearing>/<axis>/nyquist``                static LineStrips2D (Re L, Im L), |L| <= 10
``compliance/<bearing>/magnitude_um_per_n``      |G| [µm/N] against ``frequency_hz``
``critical_speed_map/mode_N``                    static LineStrips2D (log10 k, log10 rpm)
``critical_speed_map/k_eq/<bearing>``            static LineStrips2D (log10 Re K_eq, log10 rpm)
===============================================  ==========================================

``frequency_hz`` is a sequence timeline of the frequency rounded to whole Hz (first of each).
A mode shape's 3D line is the whirling rotor at t = 0: z along the shaft [m] scaled so the
rotor is 1 long, x = Re U and y = Im U (unit max), so a forward mode reads as a helix.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

_PALETTE = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
            [140, 86, 75], [227, 119, 194], [188, 189, 34], [23, 190, 207]]


def _series(path: str, hz: np.ndarray, values: np.ndarray, name: str, colour,
            recording) -> None:
    seq = np.rint(np.asarray(hz, dtype=float)).astype(np.int64)
    _, keep = np.unique(seq, return_index=True)
    keep = np.sort(keep)
    v = np.asarray(values, dtype=float)[keep]
    ok = np.isfinite(v)
    rr.log(path, rr.SeriesLines(names=name, colors=colour), static=True, recording=recording)
    rr.send_columns(path, indexes=[rr.TimeColumn("frequency_hz", sequence=seq[keep][ok])],
                    columns=rr.Scalars.columns(scalars=v[ok]), recording=recording)


def log_mode_shapes(result, recording=None) -> None:
    z = result.layout.positions
    span = float(z[-1] - z[0]) or 1.0
    zs = (z - z[0]) / span
    rr.log("mode_shapes/axis", rr.LineStrips3D([np.column_stack([zs, 0 * zs, 0 * zs])],
                                                colors=[0, 0, 0]), static=True,
           recording=recording)
    bz = [zs[a] for _, a, _ in result.layout.bearings]
    if bz:
        rr.log("mode_shapes/bearings",
               rr.Points3D(np.column_stack([bz, np.zeros(len(bz)), np.zeros(len(bz))]),
                           labels=[f"AMB {n}" for n, _, _ in result.layout.bearings],
                           colors=[148, 103, 189], radii=0.015), static=True,
               recording=recording)
    dz = [zs[n] for n in result.layout.disk_nodes]
    if dz:
        rr.log("mode_shapes/disks",
               rr.Points3D(np.column_stack([dz, np.zeros(len(dz)), np.zeros(len(dz))]),
                           colors=[140, 86, 75], radii=0.02), static=True, recording=recording)
    for i, u in enumerate(result.shapes):
        pts = np.column_stack([zs, 0.2 * u.real, 0.2 * u.imag])
        colour = _PALETTE[i % len(_PALETTE)]
        rr.log(f"mode_shapes/shape_{i:02d}",
               rr.LineStrips3D([pts], colors=colour, labels=result.labels[i]), static=True,
               recording=recording)
        rr.log(f"mode_shapes/shape_{i:02d}/nodes", rr.Points3D(pts, colors=colour, radii=0.006),
               static=True, recording=recording)


def log_loop_transfer(result, recording=None) -> None:
    base = f"loop/{result.bearing}/{result.axis}"
    for k, name in enumerate(("C", "P", "L")):
        v = getattr(result, name)
        _series(f"{base}/{name}/magnitude_db", result.frequencies_hz, 20 * np.log10(np.abs(v)),
                f"|{name}| [dB]", _PALETTE[k], recording)
        _series(f"{base}/{name}/phase_deg", result.frequencies_hz,
                np.degrees(np.unwrap(np.angle(v))), f"arg {name} [deg]", _PALETTE[k], recording)
    L = result.L[np.abs(result.L) <= 10.0]
    if L.size > 1:
        rr.log(f"{base}/nyquist", rr.LineStrips2D([np.column_stack([L.real, L.imag])],
                                                  colors=_PALETTE[0], labels="L(jω), |L| ≤ 10"),
               static=True, recording=recording)


def log_compliance(result, recording=None) -> None:
    for j, b in enumerate(result.bearings):
        _series(f"compliance/{b}/magnitude_um_per_n", result.frequencies_hz,
                np.abs(result.G[:, j]) * 1e6, f"|x/F| bearing {b} [µm/N]",
                _PALETTE[j % len(_PALETTE)], recording)


def log_critical_speed_map(result, recording=None) -> None:
    lk = np.log10(result.stiffness)
    for n in range(result.critical_speeds.shape[1]):
        line = result.critical_speeds_rpm[:, n]
        ok = np.isfinite(line)
        if ok.sum() > 1:
            rr.log(f"critical_speed_map/mode_{n + 1}",
                   rr.LineStrips2D([np.column_stack([lk[ok], np.log10(line[ok])])],
                                   colors=[0, 0, 0], labels=f"mode {n + 1}"),
                   static=True, recording=recording)
    rpm = result.overlay_speeds * 30 / np.pi
    for b, name in enumerate(result.bearings):
        re = result.K_eq[:, b].real
        ok = np.isfinite(re) & (re > 0)
        if ok.sum() > 1:
            rr.log(f"critical_speed_map/k_eq/{name}",
                   rr.LineStrips2D([np.column_stack([np.log10(re[ok]), np.log10(rpm[ok])])],
                                   colors=_PALETTE[(b + 1) % len(_PALETTE)],
                                   labels=f"Re K_eq bearing {name}"),
                   static=True, recording=recording)
