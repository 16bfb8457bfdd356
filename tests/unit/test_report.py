"""The design-audit report (``python -m amb_analysis report``): a self-contained HTML page
whose verdicts are right, opened in headless Chromium to prove it renders and every image
decodes.

The page carries a small script that, on ``load``, marks each image with
``data-loaded="yes"`` when ``naturalWidth > 0`` and writes ``data-images="ok/total"`` on
the body; Chromium's ``--dump-dom`` prints the DOM after the scripts ran. Without a
``chromium`` binary the browser tests skip, except under CI (``CI=true``), where they fail:
.ci/run installs the Debian package.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from amb_analysis.report import design_report, render_html, write_report
from amb_model.machine import Machine

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "config" / "machines" / "rig_two_bearing.yaml"
RANGE = (7000.0, 12000.0)


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is not installed (CI=true: .ci/run should install it)")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    return exe


def _browser(exe: str, page: Path, profile: Path, *mode: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [exe, "--headless=new", "--no-sandbox", "--disable-gpu",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", "--disable-extensions", f"--user-data-dir={profile}",
         "--virtual-time-budget=5000", *mode, page.as_uri()],
        capture_output=True, text=True, timeout=180)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    rep = design_report(Machine.from_yaml(RIG), RANGE)
    files = write_report(rep, out)
    return rep, files


def test_report_verdicts_come_first_in_order(report):
    rep, _ = report
    checks = [c for c, _, _ in rep.verdicts]
    assert checks[0] == "Stability of the closed loop"
    assert checks == ["Stability of the closed loop", "API 617 separation margins",
                      "API 617 vibration limit", "API 617 clearance use (75 %)",
                      "ISO 14839-3 sensitivity zones",
                      "ISO 14839-2 unbalance orbits"]
    # the rig is stable, clears its critical speed and sits in zones A/B
    assert dict((c, v) for c, v, _ in rep.verdicts) == dict.fromkeys(checks, "PASS")


def test_report_page_is_self_contained_with_the_machine_summary(report):
    rep, (page, doc) = report
    text = page.read_text()
    assert page.name == "report.html" and doc.name == "report.json"
    srcs = re.findall(r'<img[^>]*src="([^"]*)"', text)
    assert len(srcs) >= 6 and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r'(src|href)="(https?:)?//', text)  # nothing fetched from elsewhere
    assert text.index("<h2>Verdicts") < text.index("<h2>Machine") < text.index("<h2>API 617")
    for quantity in ("rotor mass", "rotor length", "bearing span", "10.146 kg"):
        assert quantity in text
    assert "Ua = 2 Ur" in text


def test_report_renders_in_headless_chromium_and_every_image_loads(report, tmp_path):
    exe = chromium()
    _, (page, _) = report
    n_img = len(re.findall(r"<img ", page.read_text()))
    proc = _browser(exe, page, tmp_path / "profile", "--dump-dom")
    assert proc.returncode == 0, proc.stderr[-2000:]
    body = re.search(r"<body[^>]*>", proc.stdout)
    assert body, proc.stdout[:500]
    assert f'data-images="{n_img}/{n_img}"' in body.group(0), body.group(0)
    assert proc.stdout.count('data-loaded="yes"') == n_img
    assert "Design audit: rig_two_bearing" in proc.stdout
    shot = tmp_path / "report.png"
    proc = _browser(exe, page, tmp_path / "profile", "--window-size=1200,2400",
                    f"--screenshot={shot}")
    assert proc.returncode == 0 and shot.is_file(), proc.stderr[-2000:]
    from matplotlib.image import imread

    img = imread(shot)[..., :3]
    assert img.shape[:2] == (2400, 1200)
    assert 0.02 < np.any(img < 0.95, axis=-1).mean() < 0.9  # text, tables, figures


def test_report_of_an_unstable_loop_says_unstable_not_a_zone(tmp_path):
    data = Machine.from_yaml(RIG).model_dump()
    for b in data["magnetic_bearings"]:
        b["controller"]["pid"]["kc"] *= 0.3
    rep = design_report(Machine.from_dict(data), RANGE)
    verdicts = {c: (v, d) for c, v, d in rep.verdicts}
    assert verdicts["Stability of the closed loop"][0] == "FAIL"
    assert verdicts["API 617 separation margins"] == ("FAIL", "loop unstable: no margin")
    assert verdicts["ISO 14839-3 sensitivity zones"][0] == "FAIL"
    assert all(s.zone == "unstable" for s in rep.sensitivities)
    assert not re.search(r"rpm: [ABCD]\b", verdicts["ISO 14839-3 sensitivity zones"][1])
    assert all(b["iso14839_2_zone"] == "unstable" for b in rep.audit.bearings)
    page = render_html(rep)
    assert "UNSTABLE" in page


def test_report_command_writes_the_page_and_exits_3_when_asked(tmp_path):
    env = {**os.environ, "HOME": str(tmp_path), "MPLBACKEND": "Agg",
           "PYTHONPATH": os.pathsep.join(str(ROOT / "ros2_ws" / "src" / p) for p in
                                         ("amb_model", "amb_controller", "amb_analysis"))}
    weak = tmp_path / "weak.yaml"
    weak.write_text(RIG.read_text().replace("kc: 1.7", "kc: 0.51"))
    proc = subprocess.run([sys.executable, "-m", "amb_analysis", "report", str(weak),
                           "--out", str(tmp_path / "o"), "--fail-unstable"], env=env,
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 3, proc.stderr
    assert proc.stdout.splitlines()[1].startswith("Stability of the closed loop: FAIL")
    assert "API 617 separation margins: NOT ASSESSED" in proc.stdout  # no range given
    assert (tmp_path / "o" / "report.html").is_file()
