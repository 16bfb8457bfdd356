"""Every command a user runs answers ``--help`` with its usage and exits 0 without doing
its work: the nodes list each parameter (no node starts, nothing is written), the demo
tour and the paper tools print their usage (the paper tools used to rerun the
calibration and rewrite docs/paper on ``--help``)."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from amb_model.node_main import wants_help

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "ros2_ws" / "src"
NODES = ("amb_model.model_node", "amb_controller.controller_node",
         "amb_analysis.analysis_node", "amb_analysis.orbit_viewer", "amb_bringup.bag_recorder")


def _run(tmp_path, *args):
    env = {**os.environ, "HOME": str(tmp_path), "MPLBACKEND": "Agg",
           "PYTHONPATH": os.pathsep.join(str(p) for p in sorted(SRC.iterdir()) if p.is_dir()),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": "93"}
    return subprocess.run([sys.executable, *args], env=env, cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)


def test_help_comes_before_the_ros_arguments_only():
    assert wants_help(["--help"]) and wants_help(["-h", "--ros-args", "-p", "a:=1"])
    assert not wants_help([]) and not wants_help(["--ros-args", "-p", "help:=--help"])
    assert not wants_help(["--ros-args", "--help"])  # rclpy's own, after --ros-args


@pytest.mark.parametrize("module", NODES)
def test_a_node_prints_its_parameters_and_does_not_start(tmp_path, module):
    pytest.importorskip("rclpy")
    r = _run(tmp_path, "-m", module, "--help")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"usage: python -m {module} --ros-args"), r.stdout[:200]
    parameters = importlib.import_module(module).PARAMETERS
    lines = r.stdout.splitlines()
    for name, (default, text, *_) in parameters.items():
        line = next((ln for ln in lines if ln.split()[:1] == [name]), None)
        assert line is not None, f"{name} missing from --help"
        assert repr(default) in line and text in line, line
    assert "[INFO]" not in r.stdout + r.stderr and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [["-m", "amb_analysis.demo", "--help"],
                                  ["tools/paper_report.py", "--help"],
                                  ["tools/calibrate_paper.py", "--help"]])
def test_the_tools_print_their_usage_and_exit_0(tmp_path, args):
    args = [str(ROOT / a) if a.startswith("tools/") else a for a in args]
    before = {p: p.stat().st_mtime_ns for p in (ROOT / "docs" / "paper").iterdir()}
    r = _run(tmp_path, *args)
    assert r.returncode == 0 and r.stdout.startswith("usage: "), r.stdout[:300] + r.stderr
    assert {p: p.stat().st_mtime_ns for p in (ROOT / "docs" / "paper").iterdir()} == before


def test_the_demo_tour_refuses_a_folder_that_does_not_exist(tmp_path):
    r = _run(tmp_path, "-m", "amb_analysis.demo", str(tmp_path / "nowhere"))
    assert r.returncode == 2 and "nowhere: not a folder" in r.stderr, r.stderr
