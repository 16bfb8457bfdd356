"""The command line (``python -m amb_analysis``) and the demo, run as a user runs them, on
the example rig; and the example rig itself meets its design brief.

The subprocesses get PYTHONPATH to the three package sources and a scratch HOME (rerun
writes nothing to the user's config).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "config" / "machines" / "rig_two_bearing.yaml"
PACKAGES = ("amb_model", "amb_controller", "amb_analysis")
RPM = np.pi / 30.0


@pytest.fixture(scope="module")
def mpl_config(tmp_path_factory):
    """One matplotlib font cache for the module (a fresh HOME would rebuild it per run)."""
    return tmp_path_factory.mktemp("mplconfig")


@pytest.fixture
def env(tmp_path, mpl_config):
    home = tmp_path / "home"
    home.mkdir()
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(str(ROOT / "ros2_ws" / "src" / p) for p in PACKAGES),
        "HOME": str(home),
        "MPLBACKEND": "Agg",
        "MPLCONFIGDIR": str(mpl_config),
    }


def run(env, *args, module="amb_analysis", timeout=120):
    return subprocess.run([sys.executable, "-m", module, *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


# command, extra arguments, file stems written, text the table must show
CASES = [
    ("campbell", ["--speeds", 0, 20000, 21], ["campbell"],
     ["Modes at 0 rpm", "forward mechanical", "Critical speeds (damping ratio < 0.2",
      "STABLE over 0-20000 rpm"]),
    ("eigenloci", ["--speeds", 0, 20000, 11], ["eigen_loci"], ["tracked modes", "Stability:"]),
    ("unbalance", ["--speeds", 0, 20000, 41, "--nodes", 1, 6, 11], ["unbalance_response"],
     ["peak |Z| 0-peak [um]", "Peak control current", "Critical speeds:",
      "Stability: STABLE over 0-20000 rpm"]),
    ("static", [], ["static_response"], ["static deflection", "Bearing A: sensor displacement",
                                          "Stability at 0 rpm: STABLE"]),
    ("rootlocus", ["--gains", 0.2, 2.0, 19], ["root_locus"],
     ["Stability limits", "At unity gain: STABLE"]),
    ("sensitivity", ["--bearing", "A", "--frequencies", 1, 3000, 400],
     ["sensitivity_A_x"], ["ISO 14839-3 zone", "peak |S|", "Stability at 0 rpm: STABLE"]),
]


@pytest.mark.parametrize(("command", "extra", "stems", "shows"), CASES,
                         ids=[c[0] for c in CASES])
def test_each_command_prints_a_table_and_writes_csv_json_png_and_rrd(
        env, tmp_path, command, extra, stems, shows):
    out = tmp_path / "out"
    proc = run(env, command, RIG, *extra, "--out", out)
    assert proc.returncode == 0, proc.stderr
    for text in shows:
        assert text in proc.stdout, proc.stdout
    # the stability verdict comes before the tables
    assert "STABLE" in proc.stdout.splitlines()[1] or "stable" in proc.stdout.splitlines()[1]
    for stem in stems:
        for ext in ("csv", "json", "png", "rrd"):
            path = out / f"{stem}.{ext}"
            assert path.is_file() and path.stat().st_size > 0, path
    assert not any((Path(env["HOME"])).rglob("*rerun*")), "rerun wrote to HOME"


def test_sweeps_report_progress_on_stderr_and_default_output_folder(env, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    proc = subprocess.run([sys.executable, "-m", "amb_analysis", "campbell", str(RIG),
                           "--speeds", "0", "10000", "5"], env=env, capture_output=True,
                          text=True, timeout=120, cwd=work)
    assert proc.returncode == 0, proc.stderr
    assert "campbell: speeds: 5/5" in proc.stderr
    assert (work / "out" / "campbell" / "campbell.json").is_file()
    doc = json.loads((work / "out" / "campbell" / "campbell.json").read_text())
    assert doc["speeds_rpm"] == [0.0, 10000.0]


def test_bad_machine_file_exits_2_naming_the_field(env, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(RIG.read_text().replace("tau: 2.0e-5", "tau: -2.0e-5", 1))
    proc = run(env, "campbell", bad, "--out", tmp_path / "o")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "magnetic_bearings[0].sensor.tau" in lines[0] and "must be >= 0" in lines[0]
    assert not (tmp_path / "o").exists()


def test_missing_or_unknown_key_machine_file_exits_2(env, tmp_path):
    proc = run(env, "static", tmp_path / "nope.yaml")
    assert proc.returncode == 2 and "cannot read machine file" in proc.stderr
    bad = tmp_path / "extra.yaml"
    bad.write_text(RIG.read_text() + "\nwobble: 1\n")
    proc = run(env, "static", bad)
    assert proc.returncode == 2 and "wobble: unknown key" in proc.stderr


@pytest.mark.parametrize(("args", "message"), [
    (["campbell", "--speeds", 0, 100, -3], "N must be a positive integer"),
    (["campbell", "--speeds", 100, 0, 3], "STOP must be >= START"),
    (["sensitivity", "--frequencies", 0, 100, 10], "0 < FMIN < FMAX"),
    (["unbalance", "--nodes", 99], "node 99 does not exist"),
    (["sensitivity", "--bearing", "Z"], "no bearing named 'Z'"),
    (["wobble"], "invalid choice"),
])
def test_bad_arguments_exit_2_with_a_message(tmp_path, capsys, monkeypatch, args, message):
    from amb_analysis.__main__ import main

    monkeypatch.setenv("HOME", str(tmp_path))
    command, *rest = args
    try:
        code = main([command, str(RIG), *map(str, rest), "--out", str(tmp_path / "o")])
    except SystemExit as exc:  # argparse
        code = exc.code
    assert code == 2
    assert message in capsys.readouterr().err.strip().splitlines()[-1]


def test_demo_summarises_every_machine_and_skips_a_broken_file(env, tmp_path):
    folder = tmp_path / "machines"
    folder.mkdir()
    (folder / "rig.yaml").write_text(RIG.read_text())
    (folder / "broken.yaml").write_text("name: broken\n")
    proc = run(env, folder, module="amb_analysis.demo")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for text in ["== rig_two_bearing", "nodes: 13", "rotor mass", "free-free:",
                 "on passive supports", "closed loop at rest", "STABLE over 0-20000 rpm",
                 "Critical speeds (", "sensitivity A.x", "sensitivity B.x", "zone",
                 "broken.yaml: skipped"]:
        assert text in out, out


def test_demo_runs_on_the_shipped_machine_folder(env):
    proc = run(env, "config/machines", module="amb_analysis.demo")
    assert proc.returncode == 0, proc.stderr
    assert "rig_two_bearing" in proc.stdout
    # the COG rig: gravity-biased actuators, so both axes and the straight orbits at rest
    cog = proc.stdout.split("== rig_cog_control")[1].split("\n== ")[0]
    for text in ("STABLE over 0-20000 rpm", "sensitivity A.x at rest: zone B",
                 "sensitivity A.y at rest: zone B", "at rest each orbit is a straight line"):
        assert text in cog, cog


# --------------------------------------------------------------------------- the rig

def test_example_rig_is_stable_to_20000_rpm_with_sensitivity_in_zone_a_or_b():
    import amb_analysis as aa
    from amb_model.machine import Machine

    rig = Machine.from_yaml(RIG)
    for b in rig.magnetic_bearings:
        ki, ks = b.actuator.coefficients
        k_dc = ki * b.amplifier.gain * b.controller.pid.kc * b.sensor.gain
        assert 2.0 < k_dc / ks < 4.0  # net DC stiffness clearly positive
    c = aa.campbell(rig, np.linspace(0.0, 20000.0, 41) * RPM)
    assert np.all(c.stable), c.summary()
    freqs = np.logspace(0.0, np.log10(5000.0), 3000)
    for speed in (0.0, 20000 * RPM):
        for b in rig.magnetic_bearings:
            assert aa.sensitivity(rig, b.name, freqs, speed=speed).zone in ("A", "B")
    # the rigid-body modes are well damped by the derivative action (zeta > 0.1)
    rows = [r for r in c.mode_table(0) if r["kind"] == "forward mechanical"]
    assert rows[0]["damping_ratio"] > 0.1 and rows[1]["damping_ratio"] > 0.1
