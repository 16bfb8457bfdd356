"""The orbit viewer's recording layout (amb_analysis.orbit_layout, no ROS): traces hold the
last rotations of samples, the recording carries the blueprint, the clearance circles and
the units, and a one-second run of the demo's size is a few hundred chunks, not thousands.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from amb_analysis import orbit_layout as ol

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import orbit_recording  # noqa: E402


def test_a_trace_is_the_last_rotations_of_samples():
    tr = ol.OrbitTraces(rotations=3.0, period=0.01, min_window=0.001, max_window=0.5,
                        max_points=10_000)
    tr.speed = 2 * np.pi * 100.0  # 100 rev/s: 3 rotations = 30 ms
    t = np.arange(0, 0.2, 1e-4)
    xy = {"A": np.column_stack([t, -t])}
    times, strips = tr.add(t[:1000], {"A": xy["A"][:1000]})
    times2, strips2 = tr.add(t[1000:], {"A": xy["A"][1000:]})  # across a batch boundary
    times, strips = np.concatenate([times, times2]), strips["A"] + strips2["A"]
    np.testing.assert_allclose(np.diff(times), 0.01, atol=1e-9)
    for ts, s in zip(times, strips, strict=True):
        expect = t[(t > ts - 0.03) & (t <= ts)]  # the documented window
        np.testing.assert_allclose(s[:, 0], expect, atol=1e-12)  # x holds the time here
        np.testing.assert_allclose(s[:, 1], -expect, atol=1e-12)


def test_a_trace_window_is_clipped_and_decimated():
    tr = ol.OrbitTraces(rotations=5, min_window=0.005, max_window=0.1, max_points=50)
    assert tr.window() == 0.1  # at rest
    tr.speed = 1e6
    assert tr.window() == 0.005
    tr.speed = 2 * np.pi * 100
    assert tr.window() == pytest.approx(0.05)
    t = np.arange(0, 0.2, 1e-5)
    _, strips = tr.add(t, {"B": np.column_stack([t, t])})
    assert max(len(s) for s in strips["B"]) <= 50
    assert strips["B"][-1][-1, 0] == t[t <= strips["B"][-1][-1, 0]][-1]  # newest sample kept


def test_blueprint_fixes_each_orbit_view_to_its_clearance():
    views = ol.orbit_views(["A", "B"], {"A": 250.0})
    assert views == [("orbit A [µm], clearance 250 µm", ["orbit_trace/A", "clearance/A"], 275.0),
                     ("orbit B [µm], no clearance given", ["orbit_trace/B", "clearance/B"],
                      pytest.approx(330.0))]  # no clearance known: range_um
    import rerun.blueprint as rrb

    assert isinstance(ol.orbit_blueprint(["A", "B"], {"A": 250.0}), rrb.Blueprint)


def test_web_viewer_url_opens_the_local_stream():
    url = ol.web_viewer_url(9090, 9876)
    assert url == "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy"


def test_a_one_second_demo_recording_is_few_chunks_with_layout(tmp_path, monkeypatch):
    from rerun.chunk import RrdReader

    monkeypatch.setenv("HOME", str(tmp_path))
    after = orbit_recording.write(tmp_path / "after.rrd", 5000, traces=True)
    chunks = list(RrdReader(after).stream().to_chunks())
    entities = {str(c.entity_path) for c in chunks}
    assert {"/orbit/A", "/orbit_trace/A", "/clearance/A", "/current/A.x", "/displacement/B.y",
            "/speed_rpm"} <= entities
    # ten batches of 0.1 s, 15 entities (4 + 4 scalars, 2 points, 2 traces, speed ...)
    assert len(chunks) <= 200, len(chunks)
    rows = {}
    for c in chunks:
        if not c.is_static:
            rows[str(c.entity_path)] = rows.get(str(c.entity_path), 0) + c.num_rows
    assert rows["/orbit/A"] == orbit_recording.N  # every sample kept
    assert rows["/orbit_trace/A"] == 100  # one trace per 10 ms
    # the names carry units, the circle has the clearance radius
    for c in chunks:
        if str(c.entity_path) == "/clearance/A":
            strip = np.array(c.to_record_batch().column("LineStrips2D:strips").to_pylist()[0][0])
            np.testing.assert_allclose(np.hypot(strip[:, 0], strip[:, 1]), 250.0, rtol=1e-6)
        if str(c.entity_path) == "/displacement/A.x" and c.is_static:
            assert c.to_record_batch().column("SeriesLines:names").to_pylist() == [["A.x [µm]"]]
    # static names and circles come before the samples
    first_temporal = next(i for i, c in enumerate(chunks) if not c.is_static
                          and str(c.entity_path) != "/__properties")
    assert any(str(c.entity_path) == "/clearance/A" for c in chunks[:first_temporal])
    before = orbit_recording.write(tmp_path / "before.rrd", 30, traces=False)
    n_before = sum(1 for _ in RrdReader(before).stream().to_chunks())
    print(f"chunks: before {n_before}, after {len(chunks)}")
    assert n_before > 20 * len(chunks)
