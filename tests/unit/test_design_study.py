"""Design studies: parameter paths, grid and Monte-Carlo variants, rows equal to direct
analyses of the modified machines, failed variants as rows, a dask LocalCluster run,
Parquet/CSV/PNG output and the CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import amb_analysis as aa
from amb_analysis import design_study, parameter_paths
from amb_analysis.__main__ import main
from amb_model.machine import Machine, MachineError

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "config" / "machines" / "rig_two_bearing.yaml"
RPM = np.pi / 30
SPEEDS = np.linspace(0.0, 20000 * RPM, 5)
FREQS = np.logspace(0, np.log10(5000), 150)


@pytest.fixture(scope="module")
def rig() -> Machine:
    return Machine.from_yaml(RIG)


# ------------------------------------------------------------------ parameter paths

def test_paths_parse_expand_and_set(rig):
    assert parameter_paths.parse("magnetic_bearings[*].controller.pid.kc") == (
        "magnetic_bearings", "*", "controller", "pid", "kc")
    data = rig.model_dump()
    assert parameter_paths.expand(data, "magnetic_bearings[*].sensor.gain") == [
        "magnetic_bearings[0].sensor.gain", "magnetic_bearings[1].sensor.gain"]
    assert parameter_paths.get(data, "rotor.masses[1].m") == 3.45
    new = parameter_paths.set_values(data, {"rotor.masses[1].m": 4.0})
    assert new["rotor"]["masses"][1]["m"] == 4.0 and data["rotor"]["masses"][1]["m"] == 3.45
    for bad, msg in [("rotor.masses[7].m", "has 3 entries"), ("rotor.mass.m", "no 'mass'"),
                     ("rotor..m", "empty name"), ("rotor.masses[x]", "unexpected"),
                     ("[0].m", "must follow a name"), ("rotor.", "ends without")]:
        with pytest.raises(ValueError, match=msg):
            parameter_paths.expand(data, bad)


def test_nominal_must_be_a_number(rig):
    with pytest.raises(ValueError, match="not a number"):
        aa.study(rig, aa.Tolerance("magnetic_bearings[0].name", 0.1), samples=2,
                 scheduler="sync")


def test_monte_carlo_draws_are_within_tolerance_and_reproducible(rig):
    base = rig.model_dump()
    params = [aa.Tolerance("magnetic_bearings[*].sensor.gain", 0.1),
              aa.Tolerance("magnetic_bearings[*].amplifier.tau", 0.2, reciprocal=True),
              aa.Tolerance("rotor.masses[1].m", 0.05, per_element=False)]
    a, kind, cols = design_study.variants(base, params, samples=400, seed=3)
    b, _, _ = design_study.variants(base, params, samples=400, seed=3)
    assert kind == "monte_carlo" and a == b and len(a) == 400
    assert cols == ["magnetic_bearings[0].sensor.gain", "magnetic_bearings[1].sensor.gain",
                    "magnetic_bearings[0].amplifier.tau", "magnetic_bearings[1].amplifier.tau",
                    "rotor.masses[1].m"]
    g0 = np.array([v["magnetic_bearings[0].sensor.gain"] for v in a]) / 1e4
    g1 = np.array([v["magnetic_bearings[1].sensor.gain"] for v in a]) / 1e4
    assert 0.9 <= g0.min() < 0.92 and 1.08 < g0.max() <= 1.1
    assert not np.allclose(g0, g1)  # each sensor its own draw
    bw = 6e-5 / np.array([v["magnetic_bearings[0].amplifier.tau"] for v in a])  # bandwidth
    assert 0.8 <= bw.min() < 0.83 and 1.17 < bw.max() <= 1.2


def test_grid_and_monte_carlo_do_not_mix(rig):
    with pytest.raises(ValueError, match="do not mix"):
        aa.study(rig, [aa.Grid("rotor.masses[1].m", (3.0, 4.0)),
                       aa.Tolerance("magnetic_bearings[*].sensor.gain", 0.1)], scheduler="sync")


# ------------------------------------------------------------------ results

def test_two_by_two_grid_equals_four_direct_calls(rig):
    kc, mass = (1.5, 1.9), (3.2, 3.7)
    result = aa.study(rig, [aa.Grid("magnetic_bearings[*].controller.pid.kc", kc),
                            aa.Grid("rotor.masses[1].m", mass)],
                      ["least_decay", "sensitivity", "critical_speeds"], speeds=SPEEDS,
                      frequencies_hz=FREQS, scheduler="sync")
    t = result.table
    assert len(t) == 4 and result.kind == "grid" and result.grid_shape == (2, 2)
    assert t["error"].isna().all()
    for _, row in t.iterrows():
        data = rig.model_dump()
        for b in data["magnetic_bearings"]:
            b["controller"]["pid"]["kc"] = row["magnetic_bearings[*].controller.pid.kc"]
        data["rotor"]["masses"][1]["m"] = row["rotor.masses[1].m"]
        m = Machine.from_dict(data)
        camp = aa.campbell(m, SPEEDS)
        # least decay straight from the eigenvalues of A_CL at each speed
        decay = np.array([(-aa.eigenvalues(m, w).real).min() for w in SPEEDS])
        assert row["least_decay"] == pytest.approx(decay.min(), rel=1e-9, abs=1e-9)
        assert row["least_decay"] == pytest.approx(camp.decay.min(), rel=1e-8, abs=1e-8)
        assert row["stable"] == bool(np.all(camp.stable))
        for b in ("A", "B"):
            s = aa.sensitivity(m, b, FREQS)
            assert row[f"sensitivity_peak_{b}"] == pytest.approx(s.peak, rel=1e-12)
            assert row[f"sensitivity_zone_{b}"] == s.zone
        crit = camp.critical_speeds / RPM
        assert row["n_critical_speeds"] == crit.size
        for k in range(min(crit.size, 3)):
            assert row[f"critical_speed_{k + 1}_rpm"] == pytest.approx(crit[k], rel=1e-12)
    # the two kc values give different least decays: the parameter really changed
    assert t["least_decay"].nunique() == 4


def test_bad_variant_is_a_row_with_its_machine_error(rig):
    result = aa.study(rig, aa.Grid("magnetic_bearings[*].controller.pid.kc", (-1.0, 1.7)),
                      speeds=SPEEDS, scheduler="sync")
    t = result.table
    assert len(t) == 2 and len(result.failed) == 1
    bad = t.iloc[0]
    data = rig.model_dump()
    for b in data["magnetic_bearings"]:
        b["controller"]["pid"]["kc"] = -1.0
    with pytest.raises(MachineError) as exc:
        Machine.from_dict(data)
    assert bad["error"] == f"MachineError: {' '.join(str(exc.value).split())}"
    assert "magnetic_bearings[0].controller.pid.kc" in bad["error"]
    assert pd.isna(bad["least_decay"])
    assert bool(t.iloc[1]["stable"]) and pd.isna(t.iloc[1]["error"])


def test_a_failing_analysis_is_a_row_too(rig):
    def boom(machine):
        if machine.rotor.masses[1].m > 3.5:
            raise RuntimeError("singular somewhere")
        return {"mass": machine.rotor.masses[1].m}

    result = aa.study(rig, aa.Grid("rotor.masses[1].m", (3.0, 4.0)), boom, scheduler="sync")
    assert list(result.table["mass"].iloc[:1]) == [3.0]
    assert result.table["error"].iloc[1] == "RuntimeError: singular somewhere"


def test_local_cluster_run_equals_the_plain_loop(rig, tmp_path):
    from distributed import Client

    params = [aa.Tolerance("magnetic_bearings[*].sensor.gain", 0.1),
              aa.Tolerance("rotor.masses[1].m", 0.05)]
    ref = aa.study(rig, params, samples=12, seed=5, speeds=SPEEDS, scheduler="sync")
    calls = []
    with design_study.local_cluster(workers=1, processes=False) as cluster, \
            Client(cluster) as client:
        addresses = [cluster.scheduler.address, *client.scheduler_info()["workers"]]
        assert len(addresses) == 2
        assert all(a.startswith("tcp://127.0.0.1:") for a in addresses), addresses
        # no dashboard; the scheduler's and workers' HTTP servers (health, metrics) on
        # loopback only
        http = [cluster.scheduler.http_server, *(w.http_server for w in cluster.workers.values())]
        bound = [sock.getsockname()[0] for h in http for sock in h._sockets.values()]
        assert bound and set(bound) == {"127.0.0.1"}, bound
        got = aa.study(rig, params, samples=12, seed=5, speeds=SPEEDS, client=client,
                       batch_size=5, progress=lambda i, n: calls.append((i, n)))
    pd.testing.assert_frame_equal(got.table, ref.table)
    assert [c[0] for c in calls] == sorted(c[0] for c in calls) and calls[-1] == (12, 12)
    assert len(calls) == 3  # batches of 5, 5, 2
    files = [got.to_parquet(tmp_path / "s.parquet"), got.to_csv(tmp_path / "s.csv"),
             got.plot(tmp_path / "s.png")]
    assert all(f.stat().st_size > 0 for f in files)
    pd.testing.assert_frame_equal(pd.read_parquet(files[0]), got.table)
    csv = pd.read_csv(files[1])
    np.testing.assert_allclose(csv["least_decay"], got.table["least_decay"], rtol=1e-12)


def test_plots_grid_map_and_line(rig, tmp_path):
    two = aa.study(rig, [aa.Grid("magnetic_bearings[*].controller.pid.kc", (0.3, 1.0, 1.7)),
                         aa.Grid("magnetic_bearings[*].controller.pid.td", (0.0, 3e-4, 6e-4))],
                   speeds=SPEEDS, scheduler="sync")
    assert two.summary()["variants"] == 9
    assert two.plot(tmp_path / "map.png").stat().st_size > 10_000
    one = aa.study(rig, aa.Grid("rotor.masses[1].m", (3.0, 3.5, 4.0)), speeds=SPEEDS,
                   scheduler="sync")
    assert one.plot(tmp_path / "line.png").stat().st_size > 5_000


def test_cli_study_file(tmp_path, capsys):
    study = tmp_path / "s.yaml"
    study.write_text(
        f"machine: {RIG}\n"
        "analysis: [least_decay]\nspeeds_rpm: [0, 20000, 5]\nsamples: 6\nseed: 2\n"
        "parameters:\n"
        "  - {path: 'magnetic_bearings[*].sensor.gain', tolerance: 0.1}\n"
        "  - {path: 'magnetic_bearings[*].amplifier.tau', tolerance: 0.2, reciprocal: true}\n")
    out = tmp_path / "out"
    assert main(["study", str(study), "--scheduler", "sync", "--out", str(out)]) == 0
    text = capsys.readouterr()
    assert "monte carlo study, 6 variants" in text.out and "Stable: 6 of 6" in text.out
    assert "study: variants:" in text.err and "6/6" in text.err
    t = pd.read_parquet(out / "study.parquet")
    assert len(t) == 6 and (out / "study.csv").exists() and (out / "study.png").exists()

    bad = tmp_path / "bad.yaml"
    bad.write_text(f"machine: {RIG}\nparameters:\n  - {{path: 'rotor.masses[1].m'}}\n")
    assert main(["study", str(bad), "--scheduler", "sync", "--out", str(out)]) == 2
    assert "exactly one of" in capsys.readouterr().err
    missing = tmp_path / "missing.yaml"
    missing.write_text(f"machine: {RIG}\nsamples: 2\n"
                       "parameters:\n  - {path: 'rotor.masses[9].m', tolerance: 0.1}\n")
    assert main(["study", str(missing), "--scheduler", "sync", "--out", str(out)]) == 2
    assert "has 3 entries" in capsys.readouterr().err
