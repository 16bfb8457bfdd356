"""The design views on the example rig: figures are real PNGs whose content matches the
result (the margins and the crossings drawn where the numbers say), CSV/JSON carry the
numbers, rerun recordings read back with the documented entities, and the CLI commands
write what they print."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import amb_analysis as aa
from amb_analysis import __main__ as cli
from amb_model.machine import Machine

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "config" / "machines" / "rig_two_bearing.yaml"
RPM = np.pi / 30.0
FREQS = np.logspace(0.0, np.log10(3000.0), 300)


@pytest.fixture(scope="module")
def rig() -> Machine:
    return Machine.from_yaml(RIG)


@pytest.fixture(scope="module")
def results(rig):
    return {
        "loop": aa.loop_transfer(rig, "A", FREQS),
        "compliance": aa.compliance(rig, FREQS),
        "csmap": aa.critical_speed_map(rig, np.logspace(5, 10, 26)),
        "modeshapes": aa.critical_mode_shapes(rig, np.linspace(0, 20000, 21) * RPM),
        "rest_shapes": aa.mode_shapes(rig),
        "rotor": aa.rotor_geometry(rig),
    }


def _assert_real_figure(path: Path) -> None:
    from matplotlib.image import imread

    assert path.is_file() and path.stat().st_size > 10_000
    img = imread(path)[..., :3]
    not_white = np.any(img < 0.95, axis=-1).mean()
    assert 0.02 < not_white < 0.95, f"figure looks blank or flooded ({not_white:.3f})"


@pytest.mark.parametrize("name", ["loop", "compliance", "csmap", "modeshapes", "rest_shapes",
                                  "rotor"])
def test_each_design_result_plots_and_writes_its_numbers(results, tmp_path, name):
    from matplotlib._pylab_helpers import Gcf

    r = results[name]
    _assert_real_figure(r.plot(tmp_path / f"{name}.png"))
    assert Gcf.get_num_fig_managers() == 0
    doc = json.loads(r.to_json(tmp_path / f"{name}.json").read_text())
    assert doc["machine"] == "rig_two_bearing"
    rows = list(csv.reader(r.to_csv(tmp_path / f"{name}.csv").open()))
    assert len(rows) > 2 and all(len(x) == len(rows[0]) for x in rows)


def test_nyquist_figure_and_loop_numbers(results, tmp_path):
    lt = results["loop"]
    _assert_real_figure(lt.plot_nyquist(tmp_path / "nyq.png"))
    doc = json.loads(lt.to_json(tmp_path / "loop.json").read_text())
    assert doc["phase_margin_deg"] == pytest.approx(lt.margins.phase_margin_deg)
    # every reported gain crossing really has |L| = 1, every phase crossing L real < 0
    L = lt._L_at
    for f in lt.margins.gain_crossings_hz:
        assert abs(L(2j * np.pi * f)[0]) == pytest.approx(1.0, rel=1e-6)
    for f, gm in zip(lt.margins.phase_crossings_hz, lt.margins.gain_margins, strict=True):
        v = L(2j * np.pi * f)[0]
        assert v.real < 0 and abs(v.imag) < 1e-6 * abs(v)
        assert gm == pytest.approx(1 / abs(v))
    # the loop of a levitated rotor: one unstable open-loop pole, encircled once
    assert lt.closed_loop_stable and lt.open_loop_unstable_poles == 1
    assert lt.nyquist_encirclements == 1


def test_margins_do_not_depend_on_the_grid_for_narrow_resonances(rig):
    coarse = aa.loop_transfer(rig, "A", np.logspace(0, np.log10(5000), 300))
    fine = aa.loop_transfer(rig, "A", np.logspace(0, np.log10(5000), 3000))
    assert coarse.margins.phase_margin_deg == pytest.approx(fine.margins.phase_margin_deg,
                                                            abs=0.1)


def test_design_views_log_to_rerun(results, tmp_path, monkeypatch):
    from rerun.chunk import RrdReader

    from amb_analysis import rerun_views

    monkeypatch.setenv("HOME", str(tmp_path))
    path = tmp_path / "design.rrd"
    rec = rerun_views.recording_to_file(path, "amb_analysis_test")
    for name in ("loop", "compliance", "csmap", "modeshapes"):
        results[name].log_to(rec)
    rec.disconnect()
    entities = {str(c.entity_path) for c in RrdReader(path).stream().to_chunks()}
    expected = {"/loop/A/x/L/magnitude_db", "/loop/A/x/C/phase_deg", "/loop/A/x/nyquist",
                "/compliance/A/magnitude_um_per_n", "/critical_speed_map/mode_1",
                "/critical_speed_map/k_eq/A", "/mode_shapes/shape_00", "/mode_shapes/axis",
                "/mode_shapes/bearings"}
    assert expected <= entities, expected - entities


@pytest.mark.parametrize("command", ["loop", "compliance", "csmap", "modeshapes", "rotor"])
def test_design_commands_print_and_write(command, tmp_path, capsys):
    args = [command, str(RIG), "--out", str(tmp_path)]
    if command in ("loop", "compliance"):
        args += ["--frequencies", "1", "3000", "200", "--bearing", "A"]
    if command == "csmap":
        args += ["--stiffness", "1e5", "1e10", "21"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "rig_two_bearing" in out
    written = [Path(p) for p in out.split("Wrote ", 1)[1].strip().split(", ")]
    assert written and all(p.exists() for p in written)
    if command == "loop":
        assert "stable" in out and "PM [deg]" in out


def test_design_command_refuses_a_bad_stiffness_range(tmp_path):
    with pytest.raises(SystemExit) as exc:
        cli.main(["csmap", str(RIG), "--out", str(tmp_path), "--stiffness", "1e6", "1e5", "3"])
    assert exc.value.code == 2
