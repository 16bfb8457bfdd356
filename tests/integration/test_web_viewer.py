"""The orbit recording in rerun's web viewer, as a person sees it: headless Chromium opens
a one-second recording of the demo's size (benchmarks/orbit_recording.py) from a local
HTTP server in the web viewer the rerun wheel ships, and screenshots are taken until the
end of the run is on screen. What it proves: the blueprint lays the recording out (orbit
views with the clearance circle at a fixed scale, traces, plots), the viewer opens at the
newest sample, and the last orbit is drawn at its true size against the clearance.

Loading time is measured and printed, not asserted (it depends on the machine's load;
Chromium renders in software here). Chromium runs with every host name but 127.0.0.1
unresolvable; the outside hosts the page tried are printed and must be among the few the
rerun 0.41 web viewer is known to try (fonts, update check, telemetry).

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


def test_the_demo_recording_opens_laid_out_at_its_end(chromium, tmp_path, monkeypatch):
    from matplotlib.image import imread
    from rerun_cli import __file__ as cli_file

    monkeypatch.setenv("HOME", str(tmp_path))
    rrd = orbit_recording.write(tmp_path / "demo_like.rrd", 5000, traces=True)
    web, grpc, files = _free_port(), _free_port(), _free_port()
    httpd = ThreadingHTTPServer(("127.0.0.1", files), functools.partial(_Files,
                                                                        directory=tmp_path))
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    server = subprocess.Popen(
        [str(Path(cli_file).parent / "rerun"), "--serve-web", "--bind", "127.0.0.1", "--port",
         str(grpc), "--web-viewer-port", str(web)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env={**os.environ, "CI": "true"})
    url = f"http://127.0.0.1:{web}/?url=http://127.0.0.1:{files}/{rrd.name}"
    expected = 60.0 / 250.0  # last orbit radius over the clearance (benchmarks' signals)
    shots, seen, t_end = [], None, None
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # the server is up when its page answers
            try:
                socket.create_connection(("127.0.0.1", web), 1).close()
                break
            except OSError:
                time.sleep(0.5)
        with Chromium() as c:
            t0 = time.monotonic()
            c.open(url)
            while time.monotonic() - t0 < 420:
                c.pump(2.0)
                png = c.screenshot()
                dt = time.monotonic() - t0
                shots.append((dt, png))
                ratio = last_orbit_ratio(imread(io.BytesIO(png))[..., :3])
                seen = ratio
                if ratio is not None and abs(ratio - expected) < 0.05 * expected:
                    t_end = dt
                    break
            outside = {u.split("/")[2].split(":")[0] for u in c.requests if "//" in u}
            outside -= {"127.0.0.1"}
    finally:
        server.terminate()
        server.wait(timeout=10)
        httpd.shutdown()
        if SCREENSHOTS:
            Path(SCREENSHOTS).mkdir(parents=True, exist_ok=True)
            for dt, png in shots:
                (Path(SCREENSHOTS) / f"web_viewer_{dt:05.1f}s.png").write_bytes(png)
    load = os.getloadavg()[0]
    print(f"web viewer: end of the run on screen after {t_end} s (load average {load:.1f}); "
          f"outside hosts tried (unresolvable here): {sorted(outside)}")
    assert t_end is not None, f"the last orbit never showed (last trace/clearance {seen})"
    assert outside <= KNOWN_OUTSIDE, outside
