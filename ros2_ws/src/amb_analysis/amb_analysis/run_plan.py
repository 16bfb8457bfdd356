"""Planning a twin run (pure, no ROS): the run-up and the sample period of a machine.

:func:`make_plan`: the Campbell diagram at rest gives the rigid-body modes (forward modes
whose whirl lies below the first free-free bending frequency) and a sweep their critical
speeds; the run-up goes from rest to ``TOP_FACTOR`` x the highest of them; the sample
period is the largest of :data:`DT_CANDIDATES` for which the sampled loop
(:class:`amb_analysis.sampled_loop.SampledLoop`) keeps at least half the continuous
loop's least decay rate over the run-up speeds; the lift-off lasts until every closed-loop
mode at rest has decayed to 1 % (at most until half the first critical speed). Speeds in
rad/s, times in s, offsets in m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from amb_model.machine import Machine, MachineError

from .campbell import Campbell, campbell
from .demo import free_free, natural_frequencies_hz
from .sampled_loop import SampledLoop

RPM = math.pi / 30.0  # rad/s per rpm
DT_CANDIDATES = (1e-4, 5e-5, 4e-5, 2.5e-5, 2e-5, 1.25e-5, 1e-5)  # s, largest first
OFFSET_SHARE = 0.4  # initial offset as a share of the smallest clearance
TOP_FACTOR = 1.3  # run-up target over the highest rigid-body critical speed
RUNUP_SHARE = 0.9  # share of the run spent accelerating; the rest dwells at the top


@dataclass
class Plan:
    """A planned lockstep run of ``steps`` samples at ``dt`` on ``machine``."""

    machine: Machine
    path: Path
    campbell: Campbell
    bending_hz: float  # first free-free bending frequency
    rigid_modes: list[int]  # Campbell columns of the forward rigid-body modes
    rigid_critical: list[float]  # rad/s
    top: float  # rad/s
    dt: float
    dt_decay: float  # least decay rate of the sampled loop over 0..top [1/s]
    continuous_decay: float  # least decay rate of the continuous loop over 0..top
    steps: int
    acceleration: float  # rad/s^2
    offset: tuple[float, float]  # m
    clearance: dict[str, float] = field(default_factory=dict)

    settle: float = 0.0  # s, lift-off: see make_plan

    @property
    def lift_steps(self) -> int:
        """Samples of the lift-off (the first settling time); the run-up after them."""
        return min(math.ceil(self.settle / self.dt), self.steps)

    def speed_at(self, k: int) -> float:
        return min(k * self.dt * self.acceleration, self.top)


def rigid_body_modes(result: Campbell, bending_hz: float) -> list[int]:
    """Forward mechanical modes whose whirl at rest is below the first free-free bending
    frequency: the rotor moving as a rigid body on its bearings."""
    return [r["mode"] for r in result.mode_table(0)
            if r["kind"] == "forward mechanical" and 0 < r["whirl_hz"] < bending_hz]


def least_decay_sampled(machine: Machine, speeds: np.ndarray, dt: float) -> float:
    """Least decay rate [1/s] of the sampled loop at ``dt`` [s] over ``speeds`` [rad/s]
    (negative: unstable somewhere)."""
    worst = math.inf
    loop = SampledLoop(machine, dt)  # built once for all speeds
    for w in speeds:
        s = loop.eigenvalues(float(w))
        s = s[np.isfinite(s)]
        worst = min(worst, float(-s.real.max()))
    return worst


def make_plan(path: Path, steps: int,
              candidates: tuple[float, ...] = DT_CANDIDATES) -> Plan:
    """Plan a run of ``steps`` samples on the machine file ``path``; the sample period is
    the first of ``candidates`` [s] (largest first) that keeps the sampled loop stable
    enough. MachineError names what stops the plan."""
    if steps < 1:
        raise ValueError(f"steps: need at least 1 sample, got {steps}")
    machine = Machine.from_yaml(path)
    if not machine.magnetic_bearings:
        raise MachineError(f"{path}: no magnetic bearings, nothing to levitate")
    f_ff, _ = natural_frequencies_hz(free_free(machine))
    bending_hz = float(f_ff[0]) if f_ff.size else math.inf
    at_rest = campbell(machine, [0.0])
    rigid = rigid_body_modes(at_rest, bending_hz)
    if not rigid:
        raise MachineError(f"{machine.name}: no rigid-body mode below the first bending "
                           f"frequency {bending_hz:.0f} Hz")
    highest = max(at_rest.whirl[0, j] for j in rigid)  # rad/s
    # the forward whirl of a rigid mode stiffens with speed: sweep well past it
    result = campbell(machine, np.linspace(0.0, 3.0 * highest, 151))
    if result.backward_share is not None:
        # anisotropic supports: which columns a sweep keeps can depend on its range, so
        # the rigid modes are numbered in the sweep the plan keeps
        rigid = rigid_body_modes(result, bending_hz)
    # every 1x crossing of a rigid mode, the well-damped ones too (they set the run-up)
    crit = [r["speed"] for r in result.crossings() if r["mode"] in rigid]
    if not crit:
        raise MachineError(f"{machine.name}: the rigid-body modes cross no 1x line up to "
                           f"{3 * highest / RPM:.0f} rpm")
    top = TOP_FACTOR * max(crit)
    speeds = np.linspace(0.0, top, 9)
    cont = float(campbell(machine, speeds).decay.min())
    dt = decay = None
    for candidate in candidates:
        decay = least_decay_sampled(machine, speeds, candidate)
        if decay > 0 and decay >= 0.5 * cont:
            dt = candidate
            break
    if dt is None:
        raise MachineError(f"{machine.name}: the sampled loop is not stable enough at any "
                           f"dt in {candidates} (least decay {decay:.3g} 1/s at "
                           f"{candidates[-1]} s)")
    # lift-off: until every closed-loop mode at rest has decayed to 1 %, but no longer than
    # the run-up takes to half the first critical speed; the run-up peak comes after it
    acc = top / (RUNUP_SHARE * steps * dt)
    slowest = float(at_rest.decay[0].min())
    settle = min(math.log(100.0) / slowest if slowest > 0 else math.inf, 0.5 * min(crit) / acc)
    clearance = {b.name: float(b.clearance) for b in machine.magnetic_bearings}
    offset = (0.0, -OFFSET_SHARE * min(clearance.values()))  # resting low, as gravity has it
    return Plan(machine, path, result, bending_hz, rigid, crit, top, dt, decay, cont, steps,
                acc, offset, clearance, settle)


def describe_plan(p: Plan) -> list[str]:
    """The plan as the twin demo prints it."""
    crit = ", ".join(f"{c / RPM:.0f}" for c in p.rigid_critical)
    t = p.steps * p.dt
    return [
        f"== twin demo: {p.machine.name} ({p.path})",
        "  rigid-body critical speeds (Campbell; modes below the first free-free bending "
        + (f"mode, {p.bending_hz:.0f} Hz" if math.isfinite(p.bending_hz)
           else "mode, none in the model") + f"): {crit} rpm",
        f"  sample period {p.dt * 1e6:g} us: sampled loop least decay {p.dt_decay:.3g} 1/s "
        f"over 0-{p.top / RPM:.0f} rpm (continuous loop {p.continuous_decay:.3g} 1/s)",
        f"  run: lockstep, {p.steps} samples = {t:.3g} s of rotor time; start "
        f"({p.offset[0] * 1e6:.0f}, {p.offset[1] * 1e6:.0f}) um "
        f"({OFFSET_SHARE:.0%} of the clearance), run-up 0 -> {p.top / RPM:.0f} rpm at "
        f"{p.acceleration:.4g} rad/s^2, then dwell",
    ]
