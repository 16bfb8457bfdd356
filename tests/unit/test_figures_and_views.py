"""Report figures, rerun recordings and CSV/JSON files of every analysis result, on the
example rig (config/machines/rig_two_bearing.yaml).

What they prove: each figure is a real, non-blank PNG and leaves no pyplot state; each
.rrd reads back with ``rerun.chunk.RrdReader`` and holds the documented entity paths with
one row per sweep point on the documented timeline; CSV and JSON carry the numbers of
the result exactly (to the printed precision of floats).
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

import amb_analysis as aa
from amb_analysis import rerun_views
from amb_model.machine import Machine

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "config" / "machines" / "rig_two_bearing.yaml"
RPM = np.pi / 30.0
SPEEDS = np.linspace(0.0, 20000.0, 21) * RPM  # whole rpm: one timeline row per speed
GAINS = np.linspace(0.2, 3.0, 29)
FREQS = np.logspace(0.0, np.log10(3000.0), 300)


@pytest.fixture(scope="module")
def rig() -> Machine:
    return Machine.from_yaml(RIG)


@pytest.fixture(scope="module")
def results(rig):
    return {
        "campbell": aa.campbell(rig, SPEEDS),
        "eigen_loci": aa.eigen_loci(rig, SPEEDS),
        "root_locus": aa.root_locus(rig, 0.0, GAINS),
        "unbalance": aa.unbalance_response(rig, SPEEDS, [1, 6, 11]),
        "static": aa.static_response(rig),
        "sensitivity": aa.sensitivity(rig, "A", FREQS),
    }


@pytest.fixture
def home(tmp_path, monkeypatch):
    """rerun must not write to the user's config."""
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    (tmp_path / "home").mkdir()
    return tmp_path


NAMES = ["campbell", "eigen_loci", "root_locus", "unbalance", "static", "sensitivity"]


# --------------------------------------------------------------------------- figures

def _assert_real_figure(path: Path) -> None:
    from matplotlib.image import imread

    assert path.is_file() and path.stat().st_size > 10_000
    img = imread(path)
    assert img.ndim == 3 and img.shape[0] > 400 and img.shape[1] > 600
    rgb = img[..., :3]
    not_white = np.any(rgb < 0.95, axis=-1).mean()
    assert 0.02 < not_white < 0.95, f"figure looks blank or flooded ({not_white:.3f})"
    q = (rgb[::2, ::2] * 255).astype(np.uint32)
    colours = np.unique(q[..., 0] << 16 | q[..., 1] << 8 | q[..., 2])
    assert colours.size > 50  # lines, text, shading


@pytest.mark.parametrize("name", NAMES)
def test_each_result_plots_a_non_blank_png_without_pyplot_state(results, tmp_path, name):
    from matplotlib._pylab_helpers import Gcf

    path = results[name].plot(tmp_path / "sub" / f"{name}.png")
    assert path == tmp_path / "sub" / f"{name}.png"
    _assert_real_figure(path)
    assert Gcf.get_num_fig_managers() == 0


def test_campbell_figure_takes_a_whirl_limit_and_unbalance_figure_critical_speeds(
        results, tmp_path):
    from amb_analysis.figures import plot_unbalance_response

    c = results["campbell"]
    _assert_real_figure(c.plot(tmp_path / "c.png", max_whirl_hz=200.0))
    _assert_real_figure(plot_unbalance_response(results["unbalance"], tmp_path / "u.png",
                                                critical_speeds_rpm=c.critical_speeds / RPM))


# --------------------------------------------------------------------------- rerun

def _read_rrd(path: Path) -> tuple[dict[str, int], dict[str, set], dict[str, list]]:
    """Rows per temporal entity, its timelines, and its scalar values (in log order)."""
    from rerun.chunk import RrdReader

    rows, timelines, scalars = defaultdict(int), defaultdict(set), defaultdict(list)
    for chunk in RrdReader(path).stream().to_chunks():
        entity = chunk.entity_path
        timelines[entity] |= set(chunk.timeline_names)
        if chunk.is_static:
            rows.setdefault(entity, 0)
            continue
        rows[entity] += chunk.num_rows
        batch = chunk.to_record_batch()
        if "Scalars:scalars" in batch.schema.names:
            scalars[entity] += [v[0] for v in batch.column("Scalars:scalars").to_pylist()]
    return dict(rows), dict(timelines), dict(scalars)


def _log(result, path: Path) -> Path:
    rec = rerun_views.recording_to_file(path, "amb_analysis_test")
    result.log_to(rec)
    rec.disconnect()
    return path


def test_campbell_rrd_has_one_whirl_and_decay_series_per_mode_on_spin_speed_rpm(
        results, home):
    c = results["campbell"]
    rows, timelines, scalars = _read_rrd(_log(c, home / "campbell.rrd"))
    n, k = c.eigenvalues.shape
    for j in range(k):
        for quantity, values in (("whirl_hz", c.whirl_hz), ("decay", c.decay)):
            entity = f"/campbell/{quantity}/mode_{j:02d}"
            assert rows[entity] == n
            assert timelines[entity] == {"spin_speed_rpm"}
            np.testing.assert_allclose(scalars[entity], values[:, j], rtol=1e-12, atol=1e-12)
    assert rows["/campbell/whirl_hz/one_x"] == n
    assert "/campbell/critical_speeds" in rows  # static markers on the 1x line


def test_loci_rrds_hold_a_strip_per_mode_and_the_stability_boundary(results, home):
    for name, prefix in (("eigen_loci", "eigen_loci"), ("root_locus", "root_locus")):
        result = results[name]
        rows, _, _ = _read_rrd(_log(result, home / f"{name}.rrd"))
        for j in range(result.eigenvalues.shape[1]):
            assert f"/{prefix}/mode_{j:02d}" in rows
        assert f"/{prefix}/stability_boundary" in rows
    rows, timelines, scalars = _read_rrd(home / "root_locus.rrd")
    assert rows["/root_locus/max_real"] == GAINS.size
    assert timelines["/root_locus/max_real"] == {"gain_permille"}
    np.testing.assert_allclose(scalars["/root_locus/max_real"], results["root_locus"].max_real)
    assert "/root_locus/unity_gain" in rows


def test_unbalance_and_static_rrds_hold_amplitude_per_node_and_the_deflection_line(
        results, home):
    u = results["unbalance"]
    rows, timelines, scalars = _read_rrd(_log(u, home / "unbalance.rrd"))
    for j, node in enumerate(u.nodes):
        entity = f"/unbalance/amplitude_um/node_{node:02d}"
        assert rows[entity] == SPEEDS.size and timelines[entity] == {"spin_speed_rpm"}
        np.testing.assert_allclose(scalars[entity], u.amplitude[:, j] * 1e6, rtol=1e-12)
    for name in u.bearings:
        assert rows[f"/unbalance/current_a/{name}"] == SPEEDS.size
    rows, _, _ = _read_rrd(_log(results["static"], home / "static.rrd"))
    assert {"/static/deflection/x", "/static/deflection/y"} <= set(rows)


def test_sensitivity_rrd_is_on_a_whole_hz_frequency_timeline(results, home):
    s = results["sensitivity"]
    rows, timelines, scalars = _read_rrd(_log(s, home / "sensitivity.rrd"))
    entity = "/sensitivity/A/x/magnitude_db"
    # log grid: the low end shares whole Hz; the refined peak is one more point unless
    # its Hz is on the grid already
    unique_hz = np.unique(np.rint(np.r_[FREQS, s.peak_frequency_hz])).size
    assert rows[entity] == unique_hz and timelines[entity] == {"frequency_hz"}
    peak_db = 20 * np.log10(s.peak)
    assert peak_db > s.magnitude_db.max()  # the grid misses the top of the resonance
    assert max(scalars[entity]) == pytest.approx(peak_db, rel=1e-12)  # the view reaches it
    for letter in "ABC":
        assert rows[f"/sensitivity/A/x/zone_{letter}"] == unique_hz


def test_the_sensitivity_curve_is_drawn_through_its_refined_peak():
    from amb_analysis.sensitivity import with_peak

    f, db = np.array([1.0, 10.0, 100.0]), np.array([0.0, 3.0, 1.0])
    g, d = with_peak(f, db, 20.0, 6.0)
    assert g.tolist() == [1.0, 10.0, 20.0, 100.0] and d.tolist() == [0.0, 3.0, 6.0, 1.0]
    g, d = with_peak(f, db, 10.0, 3.0)  # a peak on the grid: nothing added
    assert g is f and d is db


@pytest.mark.parametrize("where", ["low", "high"])
def test_the_sensitivity_labels_stay_in_the_figure_and_clear_of_each_other(results, where):
    """The zone names sit on a right-hand axis inside the layout; the peak's label goes on
    the side of the peak with room for it (left of a peak in the right part), inside the
    axes, over no zone name (it used to run past the right spine into them)."""
    import dataclasses

    from amb_analysis.figures import sensitivity_figure

    r = results["sensitivity"]
    f = r.frequencies_hz
    k = 3 if where == "low" else len(f) - 4
    r = dataclasses.replace(r, S=np.where(np.arange(len(f)) == k, 3.0, r.S),
                            peak=3.0, peak_frequency_hz=float(f[k]))
    fig = sensitivity_figure(r)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    zones = [t for a in ax.child_axes for t in a.get_yticklabels() if t.get_text()]
    assert [t.get_text() for t in zones] == ["zone A", "zone B", "zone C", "zone D"]
    (label,) = [c for c in ax.get_children() if type(c).__name__ == "Annotation"]
    box = label.get_window_extent(renderer)
    page = fig.bbox
    for t in [*zones, label]:
        b = t.get_window_extent(renderer)
        assert page.x0 <= b.x0 and b.x1 <= page.x1 and page.y0 <= b.y0 and b.y1 <= page.y1
    inside = ax.get_window_extent(renderer)
    assert inside.x0 <= box.x0 and box.x1 <= inside.x1, (where, box, inside)
    assert not any(box.overlaps(t.get_window_extent(renderer)) for t in zones)
    peak_x = ax.transData.transform((r.peak_frequency_hz, 0.0))[0]
    assert (box.x1 < peak_x) if where == "high" else (box.x0 > peak_x)


def test_global_recording_is_used_when_none_is_given(results, home):
    import rerun as rr

    rr.init("amb_analysis_test_global")
    rr.save(home / "global.rrd")
    results["static"].log_to(None)
    rr.disconnect()
    rows, _, _ = _read_rrd(home / "global.rrd")
    assert "/static/deflection/x" in rows


# --------------------------------------------------------------------------- CSV / JSON

def _csv(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        data = np.array([[float(x) for x in row] for row in reader])
    return {h: data[:, i] for i, h in enumerate(header)}


def _complex(doc) -> np.ndarray:
    return np.vectorize(lambda z: complex(z["re"], z["im"]), otypes=[complex])(
        np.array(doc, dtype=object))


def test_campbell_csv_and_json_round_trip(results, tmp_path):
    c = results["campbell"]
    table = _csv(c.to_csv(tmp_path / "c.csv"))
    np.testing.assert_array_equal(table["speed_rad_s"], c.speeds)
    np.testing.assert_allclose(table["speed_rpm"], c.speeds / RPM)
    for j in range(c.eigenvalues.shape[1]):
        np.testing.assert_array_equal(table[f"s_{j}_re"] + 1j * table[f"s_{j}_im"],
                                      c.eigenvalues[:, j])
    doc = json.loads(c.to_json(tmp_path / "c.json").read_text())
    np.testing.assert_array_equal(_complex(doc["eigenvalues"]), c.eigenvalues)
    np.testing.assert_array_equal(doc["speeds"], c.speeds)
    assert doc["kind"] == list(c.kind)
    np.testing.assert_allclose(doc["critical_speeds_rpm"], c.critical_speeds / RPM)
    assert doc["stable_everywhere"] is True


def test_response_sensitivity_and_root_locus_files_round_trip(results, tmp_path):
    u = results["unbalance"]
    table = _csv(u.to_csv(tmp_path / "u.csv"))
    for j, node in enumerate(u.nodes):
        np.testing.assert_array_equal(table[f"node{node}_amp_m"], u.amplitude[:, j])
    doc = json.loads(u.to_json(tmp_path / "u.json").read_text())
    np.testing.assert_array_equal(_complex(doc["displacement"]), u.displacement)
    assert doc["nodes"] == list(u.nodes)

    st = results["static"]
    table = _csv(st.to_csv(tmp_path / "s.csv"))
    np.testing.assert_array_equal(table["x_m"] + 1j * table["y_m"], st.displacement)
    np.testing.assert_array_equal(table["z_m"], st.positions)

    s = results["sensitivity"]
    table = _csv(s.to_csv(tmp_path / "se.csv"))
    np.testing.assert_array_equal(table["S_re"] + 1j * table["S_im"], s.S)
    doc = json.loads(s.to_json(tmp_path / "se.json").read_text())
    assert doc["peak"] == s.peak and doc["zone"] == s.zone

    r = results["root_locus"]
    doc = json.loads(r.to_json(tmp_path / "r.json").read_text())
    np.testing.assert_array_equal(doc["gain_values"], r.gains)
    np.testing.assert_array_equal(_complex(doc["eigenvalues"]), r.eigenvalues)
    np.testing.assert_allclose(doc["stability_limits"], r.stability_limits())


# --------------------------------------------------------------------------- helpers

def test_rounded_timeline_keeps_the_first_point_of_each_whole_unit():
    seq, keep = rerun_views._unique_sequence(np.array([0.2, 0.4, 1.0, 1.6, 2.4, 10.0]))
    assert seq.tolist() == [0, 1, 2, 10]
    assert keep.tolist() == [0, 2, 3, 5]


def test_recording_to_file_creates_the_folder_and_a_readable_rrd(home):
    import rerun as rr

    path = home / "deep" / "er" / "x.rrd"
    rec = rerun_views.recording_to_file(path, "amb_analysis_test")
    rr.send_columns("a", indexes=[rr.TimeColumn("spin_speed_rpm", sequence=[0, 1, 2])],
                    columns=rr.Scalars.columns(scalars=[1.0, 2.0, 3.0]), recording=rec)
    rec.disconnect()
    rows, _, scalars = _read_rrd(path)
    assert rows["/a"] == 3 and scalars["/a"] == [1.0, 2.0, 3.0]


# --------------------------------------------------------------------------- figure content

def _axes(fig, label):
    (ax,) = [a for a in fig.axes if a.get_label() == label]
    return ax


def _line_with(ax, y: np.ndarray):
    """The plotted line whose y data is ``y`` (to 1e-9), or None."""
    for line in ax.get_lines():
        data = np.asarray(line.get_ydata(), dtype=float)
        if data.shape == y.shape and np.allclose(data, y, rtol=1e-9, atol=1e-12):
            return line
    return None


def _inside(ax, y: float) -> bool:
    lo, hi = ax.get_ylim()
    return lo <= y <= hi


@pytest.fixture(scope="module")
def paper_campbell():
    """The paper's motor with its 5 retained modes: one mode is unstable at 60 000 rpm
    (least decay -0.098 1/s)."""
    m = Machine.from_yaml(ROOT / "config" / "machines" / "five_axis_motor.yaml")
    return aa.campbell(m, np.linspace(0.0, 60000.0, 121) * RPM)


def test_campbell_figure_shows_the_unstable_and_least_damped_mode(paper_campbell):
    from amb_analysis.figures import campbell_figure

    c = paper_campbell
    j = c.least_damped_mode
    assert j in c.unstable_modes and c.decay[:, j].min() == pytest.approx(-0.098, abs=2e-3)
    fig = campbell_figure(c, max_whirl_hz=300.0)  # a limit below the unstable mode's whirl
    decay = _axes(fig, "decay")
    assert _line_with(decay, c.decay[:, j]) is not None
    assert _inside(decay, c.decay[:, j].min())  # the negative decay is on the axis
    assert decay.get_ylim()[0] < c.decay[:, j].min() < 0
    whirl_axes = [a for a in fig.axes if a.get_label().startswith("whirl")]
    held = [a for a in whirl_axes if _line_with(a, np.abs(c.whirl_hz[:, j])) is not None]
    w = np.abs(c.whirl_hz[:, j])
    # the band above the diagram (broken axis) holds it whole
    assert any(_inside(a, w.min()) and _inside(a, w.max()) for a in held)
    # the legend sits outside the data: its box lies right of the whirl axes
    fig.canvas.draw()
    ax = _axes(fig, "whirl")
    legend = ax.get_legend().get_window_extent()
    assert legend.x0 >= ax.get_window_extent().x1


def test_campbell_figure_lists_only_lightly_damped_critical_speeds(paper_campbell):
    from amb_analysis.figures import campbell_figure

    c = paper_campbell
    fig = campbell_figure(c)
    ax = _axes(fig, "whirl")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    listed = [t for t in labels if " rpm, mode " in t and "ζ" in t]
    assert len(listed) == c.critical_speeds.size
    for text, zeta in zip(listed, c.critical_speed_damping, strict=True):
        assert float(text.rsplit("ζ", 1)[1]) == pytest.approx(zeta, abs=6e-4)
        assert zeta < aa.CRITICAL_DAMPING_RATIO
    assert not any("controller" in t for t in listed)


def test_unbalance_figure_has_phase_and_clearance_and_states_0_peak(results):
    from amb_analysis.figures import unbalance_figure

    u = results["unbalance"]
    fig = unbalance_figure(u)
    amp, phase = _axes(fig, "amplitude"), _axes(fig, "phase")
    positive = u.speeds > 0
    assert _line_with(phase, u.phase_deg[positive, 0]) is not None
    assert "0-peak" in amp.get_ylabel() and "phase" in phase.get_ylabel()
    for c in u.clearances:
        assert _line_with(amp, np.array([c * 1e6, c * 1e6])) is not None
        assert _inside(amp, c * 1e6)


def test_loci_figures_are_linear_with_a_zoom_holding_the_least_damped_mode(results):
    from amb_analysis.figures import eigen_loci_figure, root_locus_figure

    loci = results["eigen_loci"]
    fig = eigen_loci_figure(loci)
    for label in ("loci", "zoom"):
        ax = _axes(fig, label)
        assert ax.get_xscale() == "linear" and ax.get_yscale() == "linear"
    full = _axes(fig, "loci")
    j = loci.least_damped_mode
    s = loci.eigenvalues[:, j]
    lo, hi = full.get_xlim()
    assert lo <= s.real.min() and s.real.max() <= hi
    zoom = _axes(fig, "zoom")
    assert np.diff(zoom.get_xlim())[0] < 0.1 * np.diff(full.get_xlim())[0]
    fig = root_locus_figure(results["root_locus"])
    assert all(_axes(fig, k).get_yscale() == "linear" for k in ("loci", "zoom", "max_real"))
