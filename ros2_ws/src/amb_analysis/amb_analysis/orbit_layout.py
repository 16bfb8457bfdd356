"""What the orbit viewer records and how rerun lays it out (rerun-sdk 0.41, no ROS here).

Entities, all on the timeline ``time`` (the sample stamp):

======================================  ===============================================
``orbit/<bearing>``                     Points2D (x, y) [µm], every sample (the raw record)
``orbit_trace/<bearing>``               LineStrips2D [µm]: the last ``rotations`` turns of
                                        samples (at least ``min_window``, at most
                                        ``max_window`` seconds), one strip every ``period``
``clearance/<bearing>``                 static LineStrips2D, the auxiliary-bearing
                                        clearance circle [µm] (when the machine is known)
``displacement/<bearing>.<axis>``       Scalars [µm]
``current/<bearing>.<axis>``            Scalars [A], control current from ``/amb/currents``
``speed_rpm``                           Scalars [rpm]
======================================  ===============================================

The blueprint (:func:`orbit_blueprint`), sent with every recording: per bearing a 2D view of
its trace and clearance circle with a fixed scale (1.1 times the clearance, or
``range_um``), then the displacements [µm], control currents [A] and speed [rpm] as time
series; the time cursor follows the newest sample. Data go in with ``send_columns`` (one
chunk per call and entity): the caller decides how large each batch is, and so how many
chunks a recording holds."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

RPM_PER_RAD_S = 30.0 / np.pi
_COLOURS = [[31, 119, 180], [214, 39, 40], [44, 160, 44], [255, 127, 14], [148, 103, 189],
            [140, 86, 75]]


def bearings_of(names: list[str]) -> list[str]:
    """Bearing names in message order from axis names ``A.x, A.y, B.x, ...``."""
    out: list[str] = []
    for n in names:
        b = n.rsplit(".", 1)[0]
        if b not in out:
            out.append(b)
    return out


def orbit_views(bearings: list[str], clearance_um: dict[str, float] | None = None,
                range_um: float = 300.0) -> list[tuple[str, list[str], float]]:
    """(name, entities, half width [µm]) of each bearing's orbit view: fixed to 1.1 x its
    clearance, else to ``range_um``."""
    clearance_um = clearance_um or {}

    def name(b: str) -> str:
        c = clearance_um.get(b)
        return f"orbit {b} [µm], " + (f"clearance {c:.0f} µm" if c else "no clearance given")

    return [(name(b), [f"orbit_trace/{b}", f"clearance/{b}"],
             1.1 * clearance_um.get(b, range_um)) for b in bearings]


def orbit_blueprint(bearings: list[str], clearance_um: dict[str, float] | None = None,
                    range_um: float = 300.0) -> rrb.Blueprint:
    """The layout: orbit views (:func:`orbit_views`) beside the displacement, current and
    speed plots."""
    orbits = [rrb.Spatial2DView(name=name, origin="/", contents=contents,
                                visual_bounds=rrb.VisualBounds2D(x_range=[-r, r],
                                                                 y_range=[-r, r]))
              for name, contents, r in orbit_views(bearings, clearance_um, range_um)]
    plots = rrb.Vertical(
        rrb.TimeSeriesView(name="displacement at the sensors [µm]", origin="displacement"),
        rrb.TimeSeriesView(name="control current [A]", origin="current"),
        rrb.TimeSeriesView(name="spin speed [rpm]", origin="speed_rpm"),
    )
    # "following": the time cursor stays on the newest sample, so a finished recording
    # opens at its end (not played from the start) and a live one shows the present
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(*orbits), plots, column_shares=[1, 2]),
                         rrb.BlueprintPanel(state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(state="collapsed", timeline="time",
                                       play_state="following"))


def log_static(rec: rr.RecordingStream, names: list[str],
               clearance_um: dict[str, float] | None = None) -> None:
    """Series names and colours with their units, and the clearance circles."""
    for j, n in enumerate(names):
        c = _COLOURS[j % len(_COLOURS)]
        rec.log(f"displacement/{n}", rr.SeriesLines(names=f"{n} [µm]", colors=c), static=True)
        rec.log(f"current/{n}", rr.SeriesLines(names=f"{n} [A]", colors=c), static=True)
    rec.log("speed_rpm", rr.SeriesLines(names="speed [rpm]", colors=[0, 0, 0]), static=True)
    t = np.linspace(0, 2 * np.pi, 181)
    for b, r in (clearance_um or {}).items():
        rec.log(f"clearance/{b}",
                rr.LineStrips2D([np.column_stack([r * np.cos(t), r * np.sin(t)])],
                                colors=[120, 120, 120]),  # no label: it would hide the orbit
                static=True)
    # rec.log goes through rerun's batcher, send_columns does not: flush, so the names and
    # circles come first in the file and a viewer has them before the samples
    rec.flush(timeout_sec=5.0)


class OrbitTraces:
    """Recent samples of each bearing, cut into line strips of the last few rotations.

    The strip at time ``ts`` holds the samples with ``ts - window < t <= ts``.

    ``rotations`` turns at the current spin speed make one strip, clipped to
    [``min_window``, ``max_window``] seconds (at rest: ``max_window``); one strip every
    ``period`` seconds of sample time, each with at most ``max_points`` points.
    """

    def __init__(self, rotations: float = 5.0, period: float = 0.01, min_window: float = 0.005,
                 max_window: float = 0.1, max_points: int = 400) -> None:
        self.rotations, self.period = float(rotations), float(period)
        self.min_window, self.max_window = float(min_window), float(max_window)
        self.max_points = int(max_points)
        self.speed = 0.0  # rad/s, set by the caller as speed messages arrive
        self._t = np.empty(0)
        self._xy: dict[str, np.ndarray] = {}
        self._t0: float | None = None
        self._k = 0  # strip k at t0 + k period (no summed round-off)

    def window(self) -> float:
        """Seconds of samples in one strip at the current speed."""
        if abs(self.speed) <= 0:
            return self.max_window
        return float(np.clip(self.rotations * 2 * np.pi / abs(self.speed), self.min_window,
                             self.max_window))

    def add(self, t: np.ndarray, xy: dict[str, np.ndarray]
            ) -> tuple[np.ndarray, dict[str, list[np.ndarray]]]:
        """Append samples (``xy[b]``: (n, 2) µm); return the strip times and strips."""
        if t.size == 0:
            return np.empty(0), {b: [] for b in xy}
        self._t = np.concatenate([self._t, t])
        for b, v in xy.items():
            self._xy[b] = np.concatenate([self._xy.get(b, np.empty((0, 2))), v])
        if self._t0 is None:
            self._t0 = float(t[0])
        times = []
        while (ts := self._t0 + self._k * self.period) <= self._t[-1]:
            times.append(ts)
            self._k += 1
        w = self.window()
        strips: dict[str, list[np.ndarray]] = {b: [] for b in xy}
        for ts in times:
            lo, hi = np.searchsorted(self._t, [ts - w, ts], side="right")
            step = max(1, int(np.ceil((hi - lo) / self.max_points)))
            sel = np.arange(hi - 1, lo - 1, -step)[::-1]  # the newest sample always in
            for b in xy:
                strips[b].append(self._xy[b][sel])
        keep = self._t > self._t[-1] - self.max_window - self.period
        self._t = self._t[keep]
        for b in self._xy:
            self._xy[b] = self._xy[b][keep]
        return np.array(times), strips


def log_samples(rec: rr.RecordingStream, names: list[str], t: np.ndarray, v: np.ndarray,
                traces: OrbitTraces | None = None) -> None:
    """One batch of sensor samples (``v`` [m], columns in ``names`` order): displacement
    scalars and orbit points per sample, orbit strips when ``traces`` is given."""
    times = [rr.TimeColumn("time", duration=t)]
    um = v * 1e6
    for j, name in enumerate(names):
        rec.send_columns(f"displacement/{name}", indexes=times,
                         columns=rr.Scalars.columns(scalars=um[:, j]))
    xy = {}
    for b in bearings_of(names):
        ix, iy = names.index(f"{b}.x"), names.index(f"{b}.y")
        xy[b] = np.column_stack([um[:, ix], um[:, iy]])
        rec.send_columns(f"orbit/{b}", indexes=times,
                         columns=rr.Points2D.columns(positions=xy[b],
                                                     radii=np.full(len(t), 0.05)))
    if traces is None:
        return
    ts, strips = traces.add(t, xy)
    if ts.size == 0:
        return
    for j, (b, s) in enumerate(strips.items()):
        rec.send_columns(
            f"orbit_trace/{b}", indexes=[rr.TimeColumn("time", duration=ts)],
            columns=rr.LineStrips2D.columns(
                strips=s, colors=np.tile(_COLOURS[j % len(_COLOURS)], (len(s), 1)),
                radii=np.full(len(s), -1.5)).partition(np.ones(len(s), dtype=int)))


def log_currents(rec: rr.RecordingStream, names: list[str], t: np.ndarray,
                 i: np.ndarray) -> None:
    """One batch of control currents [A], columns in ``names`` order."""
    times = [rr.TimeColumn("time", duration=t)]
    for j, name in enumerate(names):
        rec.send_columns(f"current/{name}", indexes=times,
                         columns=rr.Scalars.columns(scalars=i[:, j]))


def log_speed(rec: rr.RecordingStream, t: np.ndarray, rpm: np.ndarray) -> None:
    rec.send_columns("speed_rpm", indexes=[rr.TimeColumn("time", duration=t)],
                     columns=rr.Scalars.columns(scalars=rpm))


def web_viewer_url(web_port: int, grpc_port: int) -> str:
    """The web viewer address that opens the live stream of the local gRPC server."""
    from urllib.parse import quote

    return (f"http://127.0.0.1:{web_port}/?url="
            + quote(f"rerun+http://127.0.0.1:{grpc_port}/proxy", safe=""))
