"""The orbit recording in rerun's web viewer, as a person sees it: headless Chromium opens
a one-second recording of the demo's size (benchmarks/orbit_recording.py) in the web
viewer the rerun wheel ships, from a file on a local HTTP server and as a live stream
through the URL the orbit viewer prints. What it proves: the blueprint lays the recording
out (orbit views with the clearance circle at a fixed scale, the traces on screen), and
the live URL opens the stream, not rerun's welcome page.

How long the viewer takes to show the end of the run (the last orbit, 60 µm in a 250 µm
clearance, drawn at that size) is measured and printed, not asserted: it depends on the
machine's load, and Chromium renders in software here. The suite watches for it 15 s after
the layout showed; AMB_WEB_VIEWER_WAIT=300 measures it on a slow machine. Chromium runs
with every host name but 127.0.0.1 unresolvable; the outside hosts the page tried are
printed and must be among the few the rerun 0.41 web viewer is known to try (fonts,
update check, telemetry).

Skips without Chromium, except on CI (CI=true), where it fails.
"""

from __future__ import annotations

import functools
import io
import os
import socket
import subprocess
import sys
import threading
import time
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest
from headless_chromium import Chromium, chromium_binary

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import orbit_recording  # noqa: E402

KNOWN_OUTSIDE = {"fonts.googleapis.com", "fonts.gstatic.com", "api.github.com", "tel.rerun.io",
                 "app.rerun.io"}
TRACE_A = np.array([31, 119, 180]) / 255  # orbit_layout colour of the first bearing
CIRCLE = np.array([120, 120, 120]) / 255
SCREENSHOTS = os.environ.get("AMB_SCREENSHOTS")  # a folder to keep the screenshots in


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Files(SimpleHTTPRequestHandler):
    def end_headers(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")  # the viewer is on another port
        super().end_headers()

    def log_message(self, *args) -> None:
        pass


def _near(img: np.ndarray, colour: np.ndarray, tol: float = 0.06) -> np.ndarray:
    return np.all(np.abs(img - colour) < tol, axis=-1)


def last_orbit_ratio(img: np.ndarray) -> float | None:
    """Width of bearing A's trace over the width of its clearance circle, in the orbit
    view on the left (None when either is not on screen)."""
    h, w = img.shape[:2]
    left = img[: h // 2, : int(0.4 * w)]  # orbit A: the upper left view
    circle = np.argwhere(_near(left, CIRCLE))
    trace = np.argwhere(_near(left, TRACE_A, 0.12))
    if len(circle) < 200 or len(trace) < 50:
        return None
    cw = circle[:, 1].max() - circle[:, 1].min()
    tw = trace[:, 1].max() - trace[:, 1].min()
    return float(tw / cw)


@pytest.fixture
def chromium():
    if chromium_binary() is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is missing on CI (.ci/run installs it)")
        pytest.skip("chromium not installed (apt-get install chromium)")


def _wait_for_port(port: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:  # the server is up when it accepts a connection
        try:
            socket.create_connection(("127.0.0.1", port), 1).close()
            return
        except OSError:
            time.sleep(0.5)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port}")


def _rerun_server(grpc: int, web: int) -> subprocess.Popen:
    """The servers as the orbit viewer starts them (loopback, analytics off)."""
    from amb_analysis.orbit_viewer import rerun_binary, viewer_env

    server = subprocess.Popen(
        [rerun_binary(), "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc),
         "--web-viewer-port", str(web)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=viewer_env())
    _wait_for_port(web)
    _wait_for_port(grpc)
    return server


# s the suite waits for the layout, then for the end of the run once the layout showed
# (AMB_WEB_VIEWER_WAIT longer, to measure how long the end takes on a slow machine)
LAYOUT_BUDGET = 90.0
END_WAIT = float(os.environ.get("AMB_WEB_VIEWER_WAIT", "15"))


def _watch_until_the_end(url: str, label: str, budget: float = LAYOUT_BUDGET
                         ) -> tuple[float | None, set[str]]:
    """Open ``url``; screenshot until bearing A's last orbit (60 µm in a 250 µm
    clearance) is on screen, or ``budget`` seconds pass without the layout, or
    ``END_WAIT`` seconds pass after it showed. Asserts that the layout (circle and trace)
    showed; returns when the end showed (None: not within the wait) and the outside hosts
    the page tried."""
    from matplotlib.image import imread

    expected = 60.0 / 250.0
    shots, seen, t_end, t_layout = [], None, None, None
    try:
        with Chromium() as c:
            t0 = time.monotonic()
            c.open(url)
            while time.monotonic() - t0 < (budget if t_layout is None
                                           else t_layout + END_WAIT):
                c.pump(2.0)
                png = c.screenshot()
                dt = time.monotonic() - t0
                shots.append((dt, png))
                seen = last_orbit_ratio(imread(io.BytesIO(png))[..., :3])
                if seen is not None and t_layout is None:
                    t_layout = dt
                if seen is not None and abs(seen - expected) < 0.05 * expected:
                    t_end = dt
                    break
            outside = {u.split("/")[2].split(":")[0] for u in c.requests if "//" in u}
    finally:
        if SCREENSHOTS:
            Path(SCREENSHOTS).mkdir(parents=True, exist_ok=True)
            for dt, png in shots:
                (Path(SCREENSHOTS) / f"{label}_{dt:05.1f}s.png").write_bytes(png)
    print(f"{label}: layout on screen after {t_layout} s, end of the run after {t_end} s "
          f"(None: not within {END_WAIT:g} s of the layout; load average "
          f"{os.getloadavg()[0]:.1f}); outside hosts "
          f"tried (unresolvable here): {sorted(outside - {'127.0.0.1'})}")
    assert t_layout is not None, "no orbit view with its clearance circle and trace showed"
    return t_end, outside - {"127.0.0.1"}


def test_the_demo_recording_opens_laid_out_at_its_end(chromium, tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    rrd = orbit_recording.write(tmp_path / "demo_like.rrd", 5000, traces=True)
    web, grpc, files = _free_port(), _free_port(), _free_port()
    httpd = ThreadingHTTPServer(("127.0.0.1", files), functools.partial(_Files,
                                                                        directory=tmp_path))
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    server = _rerun_server(grpc, web)
    try:
        _, outside = _watch_until_the_end(
            f"http://127.0.0.1:{web}/?url=http://127.0.0.1:{files}/{rrd.name}", "file")
    finally:
        server.terminate()
        server.wait(timeout=10)
        httpd.shutdown()
    assert outside <= KNOWN_OUTSIDE, outside


def test_the_printed_url_opens_the_live_stream(chromium, tmp_path, monkeypatch):
    """What orbit_viewer does in web mode: stream to the local server, print
    web_viewer_url; that URL shows the data (not rerun's welcome page)."""
    import rerun as rr

    from amb_analysis.orbit_layout import web_viewer_url

    monkeypatch.setenv("HOME", str(tmp_path))
    web, grpc = _free_port(), _free_port()
    server = _rerun_server(grpc, web)
    rec = rr.RecordingStream("amb_orbits")
    try:
        rec.connect_grpc(f"rerun+http://127.0.0.1:{grpc}/proxy")
        orbit_recording.log_all(rec, 5000)
        rec.flush(timeout_sec=30.0)
        _, outside = _watch_until_the_end(web_viewer_url(web, grpc), "live")
    finally:
        rec.disconnect()
        server.terminate()
        server.wait(timeout=10)
    assert outside <= KNOWN_OUTSIDE, outside
