"""Stability first: every result knows whether its loop is stable, an unstable loop gets no
ISO 14839 zone, the command line says so first and ``--fail-unstable`` exits 3; the ISO
zone tables; critical speeds only for lightly damped modes; mode numbers shared between
analyses; one file name per result; plausibility warnings for a mistyped machine.

The unstable machine is the example rig with its loop gain at 0.3 of nominal: the root
locus of the rig at rest puts the stability limit at a gain factor of 0.395 (below it the
bearings' negative stiffness ks wins), so 0.3 is unstable at every speed.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import amb_analysis as aa
from amb_analysis import iso14839
from amb_analysis.units import RPM
from amb_model.machine import Machine, MachineError
from amb_model.plausibility import plausibility_warnings

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "config" / "machines" / "rig_two_bearing.yaml"
FREQS = np.logspace(0.0, np.log10(3000.0), 300)


def _scaled_gain(text: str, factor: float) -> str:
    return text.replace("kc: 1.7", f"kc: {1.7 * factor:g}")


@pytest.fixture(scope="module")
def rig() -> Machine:
    return Machine.from_yaml(RIG)


@pytest.fixture(scope="module")
def unstable_yaml(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("unstable") / "weak.yaml"
    path.write_text(_scaled_gain(RIG.read_text(), 0.3).replace("name: rig_two_bearing",
                                                                "name: weak_rig"))
    return path


@pytest.fixture(scope="module")
def weak(unstable_yaml) -> Machine:
    return Machine.from_yaml(unstable_yaml)


# --------------------------------------------------------------------------- zones

def test_zone_tables_have_one_order_and_their_limits():
    assert iso14839.SENSITIVITY_ZONES == ((3.0, "A"), (4.0, "B"), (5.0, "C"))
    assert [iso14839.sensitivity_zone(p) for p in (2.99, 3.0, 3.99, 4.0, 4.99, 5.0, 9.0)] == \
        list("ABBCCDD")
    assert iso14839.sensitivity_zone(1.5, stable=False) == "unstable"
    c = 250e-6
    assert [iso14839.displacement_zone(f * c, c) for f in (0.29, 0.3, 0.39, 0.45, 0.5)] == \
        list("ABBCD")
    assert iso14839.displacement_zone(1e-9, c, stable=False) == "unstable"
    with pytest.raises(ValueError, match="non-finite"):
        iso14839.sensitivity_zone(float("nan"))
    assert aa.iso_zone is iso14839.sensitivity_zone


# --------------------------------------------------------------------------- verdicts

def test_stable_rig_results_all_say_stable(rig):
    speeds = np.linspace(0.0, 20000.0, 11) * RPM
    c = aa.campbell(rig, speeds)
    assert c.stable.all() and c.least_decay.min() > 0
    u = aa.unbalance_response(rig, speeds, [6])
    assert u.stable.all() and u.stable.shape == speeds.shape
    np.testing.assert_allclose(u.least_decay, c.least_decay, rtol=1e-6)
    s = aa.sensitivity(rig, "A", FREQS)
    assert s.stable and s.zone in "AB" and s.least_decay > 0
    assert aa.static_response(rig).stable
    assert aa.root_locus(rig, 0.0, np.linspace(0.5, 2.0, 7)).stable_at_unity is True


def test_unstable_loop_gets_no_zone_and_every_result_knows(weak):
    speeds = np.linspace(0.0, 20000.0, 6) * RPM
    c = aa.campbell(weak, speeds)
    assert not c.stable.any()
    assert c.unstable_modes and c.least_damped_mode in c.unstable_modes
    assert c.least_decay.max() < 0
    s = aa.sensitivity(weak, "A", FREQS)
    assert not s.stable
    assert s.zone == "unstable"  # never a letter, though the peak is finite
    assert np.isfinite(s.peak)
    assert s.summary()["zone"] == "unstable" and s.summary()["stable"] is False
    u = aa.unbalance_response(weak, speeds, [6])
    assert not u.stable.any() and u.summary()["stable_everywhere"] is False
    assert not aa.static_response(weak).stable
    rl = aa.root_locus(weak, 0.0, np.linspace(0.5, 2.0, 7))
    assert rl.stable_at_unity is False


def _env(tmp_path):
    home = tmp_path / "home"
    home.mkdir(exist_ok=True)
    return {**os.environ, "HOME": str(home), "MPLBACKEND": "Agg",
            "PYTHONPATH": os.pathsep.join(str(ROOT / "ros2_ws" / "src" / p) for p in
                                          ("amb_model", "amb_controller", "amb_analysis"))}


def _cli(tmp_path, *args):
    return subprocess.run([sys.executable, "-m", "amb_analysis", *map(str, args)],
                          env=_env(tmp_path), capture_output=True, text=True, timeout=300,
                          cwd=ROOT)


def test_cli_sensitivity_of_an_unstable_loop_says_unstable_first_and_exits_3(
        unstable_yaml, tmp_path):
    args = ["sensitivity", unstable_yaml, "--bearing", "A", "--frequencies", 1, 3000, 200,
            "--out", tmp_path / "o"]
    proc = _cli(tmp_path, *args)
    assert proc.returncode == 0, proc.stderr  # without the flag: a report, not a failure
    lines = proc.stdout.splitlines()
    assert "UNSTABLE" in lines[1] and "no ISO 14839-3 zone" in lines[1]
    row = next(line for line in lines if line.startswith("A "))
    assert "unstable" in row and " A " not in row[1:] and "zone A" not in proc.stdout
    proc = _cli(tmp_path, *args, "--fail-unstable")
    assert proc.returncode == 3
    assert "unstable (--fail-unstable)" in proc.stderr


def test_cli_fail_unstable_passes_a_stable_loop(tmp_path):
    proc = _cli(tmp_path, "campbell", RIG, "--speeds", 0, 10000, 3, "--fail-unstable",
                "--out", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[1].startswith("Stability: STABLE")


def test_cli_campbell_of_an_unstable_loop_exits_3_with_the_verdict_first(
        unstable_yaml, tmp_path):
    proc = _cli(tmp_path, "campbell", unstable_yaml, "--speeds", 0, 10000, 3,
                "--fail-unstable", "--out", tmp_path / "o")
    assert proc.returncode == 3
    assert proc.stdout.splitlines()[1].startswith("Stability: UNSTABLE at 0 rpm")


# --------------------------------------------------------------------------- critical speeds

def test_overdamped_modes_are_not_critical_speeds(rig):
    c = aa.campbell(rig, np.linspace(0.0, 20000.0, 41) * RPM)
    rows = c.crossings()
    assert any(not r["critical"] for r in rows)  # the rig's conical mode, zeta 0.375
    for r in rows:
        assert r["critical"] == (r["damping_ratio"] < aa.CRITICAL_DAMPING_RATIO)
    assert np.all(c.critical_speed_damping < aa.CRITICAL_DAMPING_RATIO)
    assert c.critical_speeds.size == sum(r["critical"] for r in rows)
    # the cylindrical rigid-body mode (zeta 0.178) is the rig's one critical speed
    assert c.critical_speeds / RPM == pytest.approx([5237.0], abs=5.0)


def test_paper_motor_controller_crossings_are_left_out():
    m = Machine.from_yaml(ROOT / "config" / "machines" / "five_axis_motor.yaml")
    c = aa.campbell(m, np.linspace(0.0, 20000.0, 41) * RPM)
    ctrl = [r for r in c.crossings() if "controller" in r["kind"]]
    assert ctrl and all(r["damping_ratio"] > 0.9 for r in ctrl)  # the 0.999 modes
    assert not set(c.critical_speed_modes) & {r["mode"] for r in ctrl}


def test_real_poles_are_labelled_real_in_the_mode_table(rig):
    c = aa.campbell(rig, np.linspace(0.0, 10000.0, 3) * RPM)
    for row in c.mode_table(0):
        s = c.eigenvalues[0, row["mode"]]
        if abs(s.imag) <= 1e-3 * abs(s):
            assert row["kind"].startswith("real"), row
        else:
            assert not row["kind"].startswith("real"), row


def test_mode_numbers_agree_between_campbell_and_root_locus(rig):
    c = aa.campbell(rig, np.linspace(0.0, 10000.0, 5) * RPM)
    rl = aa.root_locus(rig, 0.0, np.linspace(0.5, 1.5, 11))
    i = int(np.argmin(np.abs(rl.gains - 1.0)))
    np.testing.assert_allclose(rl.eigenvalues[i], c.eigenvalues[0], rtol=1e-6, atol=1e-6)


# --------------------------------------------------------------------------- file names

def test_one_file_stem_per_result_for_cli_node_and_library(rig, tmp_path):
    speeds = np.linspace(0.0, 5000.0, 3) * RPM
    cases = [(aa.campbell(rig, speeds), "campbell"),
             (aa.eigen_loci(rig, speeds), "eigen_loci"),
             (aa.root_locus(rig, 0.0, [0.5, 1.0]), "root_locus"),
             (aa.unbalance_response(rig, speeds, [6]), "unbalance_response"),
             (aa.static_response(rig), "static_response"),
             (aa.sensitivity(rig, "B", FREQS, axis="y"), "sensitivity_B_y")]
    for result, stem in cases:
        assert aa.file_stem(result) == stem
    files = aa.write_result(cases[3][0], tmp_path)
    assert [f.name for f in files] == [f"unbalance_response.{e}" for e in
                                       ("csv", "json", "png", "rrd")]
    with pytest.raises(ValueError, match="no output file name"):
        aa.file_stem(object())


# --------------------------------------------------------------------------- plausibility

def test_a_clean_machine_file_has_no_plausibility_warning(rig):
    assert plausibility_warnings(rig) == []
    assert plausibility_warnings(Machine.from_yaml(
        ROOT / "config" / "machines" / "five_axis_motor.yaml")) == []


def test_mm_typed_for_m_is_refused_or_warned_about(rig):
    """A rig in mm is refused by the schema's bounds (an od of 40 m); a rotor scaled into
    the bounds but longer than 50 m loads with a warning that names the likely typo."""
    data = rig.model_dump()
    for e in data["rotor"]["elements"]:
        e["length"] *= 1000.0
        e["od"] *= 1000.0
        e["id"] *= 1000.0
    with pytest.raises(MachineError, match=r"rotor.elements\[0\].od: must be <= 10"):
        Machine.from_dict(data)
    data = rig.model_dump()
    for e in data["rotor"]["elements"]:
        e["length"] *= 150.0  # lengths far too long, diameters in m
    warnings = plausibility_warnings(Machine.from_dict(data))
    assert any("rotor length" in w and "in mm" in w for w in warnings), warnings


def test_light_rotor_and_shared_node_are_warned_about_and_a_wide_clearance_refused(rig):
    data = rig.model_dump()
    data["materials"]["steel"]["rho"] = 7.81  # g/cm^3
    data["rotor"]["masses"] = []
    data["magnetic_bearings"][1]["actuator_node"] = data["magnetic_bearings"][0]["actuator_node"]
    data["magnetic_bearings"][1]["shares_actuator_node"] = "a test of the warning"
    text = "\n".join(plausibility_warnings(Machine.from_dict(data)))
    assert "below 10 g" in text
    assert "2 magnetic bearings act on node" in text
    assert "rho" in text
    data["magnetic_bearings"][0]["clearance"] = 0.01  # 10 mm: mm typed as m, wider than the gap
    with pytest.raises(MachineError, match="smaller than the magnetic air gap"):
        Machine.from_dict(data)


def test_every_cli_command_prints_plausibility_warnings_on_stderr(tmp_path):
    bad = tmp_path / "light.yaml"
    bad.write_text(RIG.read_text().replace("rho: 7810", "rho: 7.81"))
    proc = _cli(tmp_path, "static", bad, "--out", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    assert "warning:" in proc.stderr and "rho" in proc.stderr, proc.stderr


def test_round_off_of_undamped_modes_is_marginal_not_unstable():
    from amb_analysis.stability import growing

    # an undamped bending mode of an unreduced model: Re s ~ +5e-8 at |s| = 7.8e6 1/s
    assert not growing(4.8e-8 + 7.8e6j)
    assert not growing(-1.0 + 100j)
    # the paper motor's instability: growth 0.098 1/s at |s| = 2 pi 1811 Hz
    assert growing(0.098 + 2j * np.pi * 1811)
    assert growing(1e-6 + 0j)  # a slowly growing real pole


def test_a_lightly_damped_mode_never_reads_as_undamped(rig):
    """The rig's 2354 Hz mode at rest decays at 4.28 1/s: zeta = 2.9e-4, shown as 0.000
    (undamped) before. Tables, report and figure labels show two significant digits
    below 0.01, three decimals above, and an unstable mode's sign."""
    from amb_analysis.tables import damping_text, mode_table

    assert [damping_text(z) for z in (0.178, 0.01, 0.0029, 0.00029, -0.0012, 0.0, -6e-15,
                                      2e-9)] == \
        ["0.178", "0.010", "0.0029", "0.00029", "-0.0012", "0.000", "0.000", "2e-09"]
    rows = aa.campbell(rig, [0.0]).mode_table(0)
    light = [r for r in rows if 0 < r["damping_ratio"] < 0.001]
    assert light, "the rig has a mode below zeta 0.001 at rest"
    text = mode_table(rows)
    for r in light:
        shown = damping_text(r["damping_ratio"])
        assert float(shown) > 0 and abs(float(shown) / r["damping_ratio"] - 1) < 0.05
        assert shown in text
