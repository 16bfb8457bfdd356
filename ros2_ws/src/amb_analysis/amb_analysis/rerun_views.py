"""Logging analysis results to rerun (rerun-sdk 0.41).

A plot's x axis is the active timeline, so curves against speed or frequency get a
timeline of their own:

- ``spin_speed_rpm``: a *sequence* timeline holding the spin speed rounded to whole rpm
  (rerun timelines are integer sequences, durations or timestamps; a duration would be
  shown as seconds). Sweeps with two points inside one rpm keep only the first.
- ``frequency_hz``: a sequence timeline of the frequency rounded to whole Hz; on a
  logarithmic grid the points that share one Hz at the low end keep only the first.
- ``gain_permille``: the root-locus gain factor x 1000 (max Re s against gain).

Curves go in with one ``send_columns`` call per entity. Entity paths:

=========================================  ==========================================
``campbell/whirl_hz/mode_NN``              Im s / 2 pi [Hz] against ``spin_speed_rpm``
``campbell/decay/mode_NN``                 -Re s [1/s] against ``spin_speed_rpm``
``campbell/whirl_hz/one_x``                the 1x line, rpm / 60 [Hz]
``campbell/critical_speeds``               static Points2D (rpm, Hz) on the 1x line
``eigen_loci/mode_NN``                     static LineStrips2D + Points2D (Re s, Im s / 2 pi)
``eigen_loci/stability_boundary``          static LineStrips2D, Re s = 0
``root_locus/mode_NN``                     static LineStrips2D + Points2D (Re s, Im s / 2 pi)
``root_locus/unity_gain``                  static Points2D at gain factor 1
``root_locus/max_real``                    max Re s [1/s] against ``gain_permille``
``unbalance/amplitude_um/node_NN``         |Z| [um] against ``spin_speed_rpm``
``unbalance/current_a/<bearing>``          |i_c| [A] against ``spin_speed_rpm``
``static/deflection/x``, ``.../y``         static LineStrips2D (z [mm], deflection [um])
``sensitivity/<bearing>/<axis>/magnitude_db``  20 log10 |S| against ``frequency_hz``
``sensitivity/<bearing>/<axis>/zone_<L>``  ISO 14839-3 zone limits, same timeline
=========================================  ==========================================

Loci live in a 2D space view: the axes are the s-plane, Re s [1/s] across and
Im s / 2 pi [Hz] along the second axis (rerun draws 2D views with y down, so forward
whirl appears below the axis; the logged numbers are the true values).

``recording`` is an :class:`rerun.RecordingStream`, or ``None`` for the global one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from .iso14839 import SENSITIVITY_ZONES
from .units import RPM_PER_RAD_S

#: Per-mode colours (tab10) for mechanical modes; controller modes are grey.
_PALETTE = np.array([
    [31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
    [140, 86, 75], [227, 119, 194], [188, 189, 34], [23, 190, 207], [127, 127, 127],
], dtype=np.uint8)
_GREY = np.array([160, 160, 160], dtype=np.uint8)


def recording_to_file(path: str | Path, application_id: str = "amb_analysis",
                      default_blueprint=None) -> rr.RecordingStream:
    """A new recording that streams to the .rrd file ``path``.

    Call ``recording.disconnect()`` when done: it flushes and closes the file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    recording = rr.RecordingStream(application_id)
    recording.save(path, default_blueprint=default_blueprint)
    return recording


def mode_entity(prefix: str, j: int) -> str:
    return f"{prefix}/mode_{j:02d}"


def _unique_sequence(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer sequence of rounded ``values`` and the indices kept (first of each)."""
    seq = np.rint(np.asarray(values, dtype=float)).astype(np.int64)
    _, keep = np.unique(seq, return_index=True)
    keep = np.sort(keep)
    return seq[keep], keep


def _colour(kind: str, j: int) -> np.ndarray:
    return _GREY if "controller" in kind else _PALETTE[j % len(_PALETTE)]


def _series(path: str, timeline: str, index: np.ndarray, values: np.ndarray, name: str,
            colour, recording) -> None:
    rr.log(path, rr.SeriesLines(names=name, colors=colour), static=True, recording=recording)
    rr.send_columns(path, indexes=[rr.TimeColumn(timeline, sequence=index)],
                    columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)),
                    recording=recording)


def _label(kind: str, j: int) -> str:
    return f"mode {j} ({kind})"


def log_campbell(result, recording=None) -> None:
    """Whirl [Hz] and decay [1/s] of every tracked mode on ``spin_speed_rpm``."""
    rpm, keep = _unique_sequence(result.speeds * RPM_PER_RAD_S)
    whirl, decay = result.whirl_hz[keep], result.decay[keep]
    for j, kind in enumerate(result.kind):
        colour = _colour(kind, j)
        _series(mode_entity("campbell/whirl_hz", j), "spin_speed_rpm", rpm, whirl[:, j],
                _label(kind, j), colour, recording)
        _series(mode_entity("campbell/decay", j), "spin_speed_rpm", rpm, decay[:, j],
                _label(kind, j), colour, recording)
    _series("campbell/whirl_hz/one_x", "spin_speed_rpm", rpm, rpm / 60.0, "1x", [0, 0, 0],
            recording)
    crit = result.critical_speeds * RPM_PER_RAD_S
    if crit.size:
        rr.log("campbell/critical_speeds",
               rr.Points2D(np.column_stack([crit, crit / 60.0]), radii=-4.0,
                           labels=[f"{c:.0f} rpm" for c in crit], colors=[214, 39, 40]),
               static=True, recording=recording)


def _loci(prefix: str, eigenvalues: np.ndarray, kinds, recording, labels=None) -> None:
    for j, kind in enumerate(kinds):
        s = eigenvalues[:, j]
        xy = np.column_stack([s.real, s.imag / (2 * np.pi)])
        colour = _colour(kind, j)
        path = mode_entity(prefix, j)
        rr.log(path, rr.LineStrips2D([xy], colors=colour, labels=_label(kind, j)),
               rr.Points2D(xy, colors=colour, radii=-2.0,
                           labels=labels if labels is not None else None),
               static=True, recording=recording)


def _boundary(prefix: str, eigenvalues: np.ndarray, recording) -> None:
    ymax = float(np.abs(eigenvalues.imag).max() / (2 * np.pi)) or 1.0
    rr.log(f"{prefix}/stability_boundary",
           rr.LineStrips2D([[[0.0, -ymax], [0.0, ymax]]], colors=[0, 0, 0],
                           labels="Re s = 0"),
           static=True, recording=recording)


def log_eigen_loci(result, recording=None) -> None:
    """Velocity eigen loci: per mode a strip (Re s [1/s], Im s / 2 pi [Hz]) over speed."""
    _loci("eigen_loci", result.eigenvalues, result.kind, recording)
    _boundary("eigen_loci", result.eigenvalues, recording)


def log_root_locus(result, recording=None) -> None:
    """Root locus: per mode a strip in the s-plane along the gain factor, the unity-gain
    points, and max Re s against ``gain_permille``."""
    _loci("root_locus", result.eigenvalues, result.kind, recording)
    _boundary("root_locus", result.eigenvalues, recording)
    g = result.gains
    if g[0] <= 1.0 <= g[-1]:
        s1 = np.array([np.interp(1.0, g, result.eigenvalues[:, j].real)
                       + 1j * np.interp(1.0, g, result.eigenvalues[:, j].imag)
                       for j in range(result.eigenvalues.shape[1])])
        rr.log("root_locus/unity_gain",
               rr.Points2D(np.column_stack([s1.real, s1.imag / (2 * np.pi)]), radii=-4.0,
                           colors=[0, 0, 0]),
               static=True, recording=recording)
    seq, keep = _unique_sequence(g * 1000.0)
    _series("root_locus/max_real", "gain_permille", seq, result.max_real[keep],
            "max Re s [1/s]", [214, 39, 40], recording)


def log_unbalance_response(result, recording=None) -> None:
    """0-peak amplitude [um] per node (the orbit's major semi-axis) and 0-peak current
    [A] per bearing on ``spin_speed_rpm``."""
    rpm, keep = _unique_sequence(result.speeds * RPM_PER_RAD_S)
    amp = result.amplitude[keep] * 1e6
    for j, node in enumerate(result.nodes):
        _series(f"unbalance/amplitude_um/node_{node:02d}", "spin_speed_rpm", rpm, amp[:, j],
                f"node {node}", _PALETTE[j % len(_PALETTE)], recording)
    current = result.current_amplitude[keep]
    for j, name in enumerate(result.bearings):
        _series(f"unbalance/current_a/{name}", "spin_speed_rpm", rpm, current[:, j],
                f"bearing {name} current", _PALETTE[j % len(_PALETTE)], recording)


def log_static_response(result, recording=None) -> None:
    """Static deflection along the shaft: strips (z [mm], x or y [um])."""
    z = result.positions * 1e3
    for axis, values, colour in (("x", result.displacement.real, [31, 119, 180]),
                                 ("y", result.displacement.imag, [214, 39, 40])):
        xy = np.column_stack([z, values * 1e6])
        rr.log(f"static/deflection/{axis}",
               rr.LineStrips2D([xy], colors=colour, labels=f"{axis} [um]"),
               rr.Points2D(xy, colors=colour, radii=-3.0),
               static=True, recording=recording)


def log_sensitivity(result, recording=None) -> None:
    """20 log10 |S| and the ISO 14839-3 zone limits on ``frequency_hz`` (whole Hz: each
    point the largest |S| within its Hz, the refined peak included, so the view reaches
    the peak the figure and the summary give)."""
    from .sensitivity import with_peak

    f, db = with_peak(result.frequencies_hz, result.magnitude_db, result.peak_frequency_hz,
                      20 * np.log10(result.peak))
    seq = np.rint(f).astype(np.int64)  # the grid is sorted, so each Hz is one run
    starts = np.flatnonzero(np.r_[True, seq[1:] != seq[:-1]])
    hz, db = seq[starts], np.maximum.reduceat(db, starts)
    base = f"sensitivity/{result.bearing}/{result.axis}"
    _series(f"{base}/magnitude_db", "frequency_hz", hz, db,
            f"|S| bearing {result.bearing}.{result.axis} [dB]", [31, 119, 180], recording)
    for limit, letter in SENSITIVITY_ZONES:
        _series(f"{base}/zone_{letter}", "frequency_hz", hz,
                np.full(hz.size, 20 * np.log10(limit)), f"zone {letter} limit ({limit:g})",
                [150, 150, 150], recording)
