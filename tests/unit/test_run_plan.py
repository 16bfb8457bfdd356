"""The twin run's planning: sample period, rigid-body critical speeds, run-up (pure)."""

from pathlib import Path

import numpy as np
import pytest

import amb_analysis as aa
from amb_analysis.run_plan import (
    DT_CANDIDATES,
    OFFSET_SHARE,
    RUNUP_SHARE,
    TOP_FACTOR,
    describe_plan,
    make_plan,
)
from amb_model.machine import MachineError

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "config" / "machines" / "rig_two_bearing.yaml"


def _least_decay(machine, speeds, dt):
    return min(float(-np.real(s[np.isfinite(s)]).max())
               for s in (aa.discrete_eigenvalues(machine, float(w), dt) for w in speeds))


@pytest.fixture(scope="module")
def rig_plan():
    return make_plan(RIG, 50_000)


def test_rig_sample_period_is_the_largest_candidate_that_keeps_half_the_decay(rig_plan):
    p = rig_plan
    speeds = np.linspace(0.0, p.top, 9)
    assert p.dt == 2e-5  # README: 30 us and above lose the first bending mode
    ok = _least_decay(p.machine, speeds, p.dt)
    assert ok == pytest.approx(p.dt_decay, rel=1e-9) and ok >= 0.5 * p.continuous_decay
    larger = DT_CANDIDATES[DT_CANDIDATES.index(p.dt) - 1]
    assert _least_decay(p.machine, speeds, larger) < 0.5 * p.continuous_decay


def test_rig_critical_speeds_are_one_x_crossings_of_rigid_body_modes(rig_plan):
    p = rig_plan
    assert len(p.rigid_critical) == 2
    assert np.round(np.array(p.rigid_critical) * 30 / np.pi) == pytest.approx([5237, 9890],
                                                                               abs=1)
    for w in p.rigid_critical:  # a forward whirl equals the spin speed there (0.5 %)
        c = aa.campbell(p.machine, [w])
        assert np.min(np.abs(c.whirl[0] - w)) < 5e-3 * w
    assert p.top == pytest.approx(TOP_FACTOR * max(p.rigid_critical))
    assert p.acceleration * RUNUP_SHARE * p.steps * p.dt == pytest.approx(p.top)
    assert p.offset == (0.0, pytest.approx(-OFFSET_SHARE * min(p.clearance.values())))
    assert 0 < p.lift_steps < p.steps
    assert p.speed_at(p.steps) == p.top and p.speed_at(0) == 0.0
    text = "\n".join(describe_plan(p))
    assert "5237, 9890 rpm" in text and "sample period 20 us" in text


def test_no_stable_candidate_and_bad_steps_are_refused_with_a_reason():
    with pytest.raises(MachineError, match="not stable enough at any dt"):
        make_plan(RIG, 1000, candidates=(1e-3,))
    with pytest.raises(ValueError, match="steps"):
        make_plan(RIG, 0)


def test_the_rigid_modes_of_an_anisotropic_machine_are_numbered_in_the_plans_own_sweep(
        tmp_path):
    """With a support that differs in x and y, which columns a Campbell sweep keeps can
    depend on its range: the plan numbers the rigid-body modes in the very sweep it keeps
    (and the twin demo's summary prints), each a forward mechanical mode below bending,
    and every one of them crosses 1x (both lines of the split translational pair)."""
    import yaml

    d = yaml.safe_load(RIG.read_text())
    d["supports"] = [*d.get("supports", []), {"node": 6, "kxx": 2.0e5, "kyy": 5.0e4,
                                              "kxy": 3.0e4, "cxx": 40.0, "cyy": 10.0}]
    path = tmp_path / "rig_seal.yaml"
    path.write_text(yaml.safe_dump(d))
    plan = make_plan(path, 4000)
    table = {r["mode"]: r for r in plan.campbell.mode_table(0)}
    assert len(plan.rigid_modes) == 3
    for j in plan.rigid_modes:
        assert table[j]["kind"] == "forward mechanical"
        assert 0 < table[j]["whirl_hz"] < plan.bending_hz
    crossed = {r["mode"] for r in plan.campbell.crossings()}
    assert set(plan.rigid_modes) <= crossed
    assert len(plan.rigid_critical) == 3
