"""Lockstep runs of the model and controller nodes (real processes, loopback, own domain)
against the offline simulation and the analysis of the same sampled loop."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")

import ros_harness as rh  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

import amb_analysis as aa  # noqa: E402
from amb_analysis.simulate import simulate  # noqa: E402
from amb_model.machine import Machine  # noqa: E402

DT = 1e-4


def _first_of_each(records: list) -> list:
    """Drop the start-up handshake's repeats: only sample 0 may repeat, identically."""
    out, seen = [], {}
    for k, value in records:
        if k in seen:
            assert k == 0 and value == seen[k], f"sample {k} repeated with other data"
            continue
        seen[k] = value
        out.append((k, value))
    return out


def lockstep_run(tmp_path, n_steps: int, model_params: dict, dt: float = DT,
                 machine=rh.MACHINE):
    """Model + controller in lockstep for ``n_steps`` samples of ``machine``; returns the
    recorded (k, positions) and (k, currents), sample-ordered."""
    dom = rh.new_domain_id()
    env = rh.ros_env(tmp_path, dom)
    probe = rh.Probe(dom)
    sensors = probe.record(JointState, "/amb/sensors",
                           keep=lambda m: (rh.stamp_index(m.header.stamp, dt), list(m.position)))
    currents = probe.record(JointState, "/amb/currents",
                            keep=lambda m: (rh.stamp_index(m.header.stamp, dt), list(m.effort)))
    params = {"machine": str(machine), "mode": "lockstep", "dt": dt, "max_steps": n_steps,
              "min_subscribers": 2, **model_params}
    ctrl = rh.NodeProcess("amb_controller.controller_node",
                          {"machine": str(machine), "dt": dt}, tmp_path, env)
    try:  # the whole run may take less than discovery: see the controller before starting
        probe.wait_for_publisher("/amb/currents", watch=(ctrl,))
    except (TimeoutError, RuntimeError) as exc:
        ctrl.stop()
        probe.close()
        raise AssertionError(f"{exc}\n--- controller\n{ctrl.output()}") from None
    model = rh.NodeProcess("amb_model.model_node", params, tmp_path, env)
    try:
        probe.spin_until(lambda: (len({k for k, _ in sensors}) >= n_steps
                                  and len({k for k, _ in currents}) >= n_steps),
                         timeout=240, what=f"{n_steps} lockstep samples", watch=(model, ctrl))
    except (TimeoutError, RuntimeError) as exc:
        raise AssertionError(f"{exc} (got {len({k for k, _ in sensors})} samples, "
                             f"{len({k for k, _ in currents})} answers)\n--- model\n"
                             f"{model.output()}\n--- controller\n{ctrl.output()}") from None
    finally:
        codes = model.stop(), ctrl.stop()
        probe.close()
    assert codes == (0, 0), (model.output(), ctrl.output())
    sensors, currents = _first_of_each(sensors), _first_of_each(currents)
    ks = [k for k, _ in sensors]
    assert ks == list(range(n_steps)), "every sample once, in order"
    assert [k for k, _ in currents] == ks, "every sample answered once, with its stamp"
    return np.array([p for _, p in sensors]), np.array([u for _, u in currents])


def test_lockstep_run_equals_offline_simulation_sample_by_sample(tmp_path):
    """Nonlinear actuator, one sample of input delay, run-up, seeded noise, off-centre
    start: the distributed loop is the offline loop of the same cores to round-off."""
    n = 1000
    opts = dict(initial_offset=[1.0e-4, -0.5e-4], initial_speed=0.0, speed=800.0,
                acceleration=4000.0, actuator_law="nonlinear", input_delay_steps=1,
                sensor_noise=2e-7, noise_seed=7)
    y, u = lockstep_run(tmp_path, n, opts)
    m = Machine.from_yaml(rh.MACHINE)
    sim = simulate(m, DT, n, initial_offset=complex(*opts["initial_offset"]), speed=0.0,
                   target_speed=800.0, acceleration=4000.0, actuator_law="nonlinear",
                   input_delay_steps=1, sensor_noise=2e-7, seed=7)
    dy = np.abs(y - sim.positions[:n]).max()
    du = np.abs(u - sim.currents[:n]).max()
    print(f"lockstep vs offline over {n} samples: max |dy| = {dy:.3e} m "
          f"(signal {np.abs(y).max():.2e} m), max |du| = {du:.3e} A")
    assert dy <= 1e-12 * np.abs(y).max()
    assert du <= 1e-12 * np.abs(u).max()


def levitates_exactly_as_offline(tmp_path, machine, m: Machine, n: int, seed: int,
                                 label: str) -> tuple[np.ndarray, np.ndarray]:
    """``machine`` (its file; ``m`` read from it) through the nodes in lockstep, released
    off centre under gravity with the nonlinear actuator, a run-up and seeded sensor noise,
    against the offline loop of the same cores: bit for bit (one BLAS thread each), and it
    levitates. Returns the recorded positions and currents."""
    dt = m.twin.dt
    opts = dict(initial_offset=[8.0e-5, -6.0e-5], actuator_law="nonlinear", initial_speed=0.0,
                speed=600.0, acceleration=4000.0, sensor_noise=2e-7, noise_seed=seed)
    y, u = lockstep_run(tmp_path, n, opts, dt=dt, machine=machine)
    sim = simulate(m, dt, n, initial_offset=complex(*opts["initial_offset"]), speed=0.0,
                   target_speed=600.0, acceleration=4000.0, actuator_law="nonlinear",
                   sensor_noise=2e-7, seed=seed)
    dy = np.abs(y - sim.positions[:n]).max()
    du = np.abs(u - sim.currents[:n]).max()
    print(f"{label}, lockstep vs offline over {n} samples: max |dy| = {dy:.3e} m, "
          f"max |du| = {du:.3e} A")
    assert dy == 0.0 and du == 0.0
    # it levitates: the sensors leave the offset towards the centre (gravity sag < offset)
    r0, r1 = (np.hypot(y[k, 0::2], y[k, 1::2]).max() for k in (0, -1))
    assert r1 < 0.5 * r0, (r0, r1)
    return y, u


def test_the_twin_levitates_the_cog_rig_from_an_offset_exactly_as_offline(tmp_path):
    """Translation/tilt control (one law over both bearings per axis) through the nodes:
    the rig of config/machines/rig_cog_control.yaml released off centre under gravity,
    nonlinear actuator, a run-up and seeded sensor noise (which, unlike the offset, tilts
    the rotor: both channels work); the controller node answers both bearings of a sample
    together."""
    machine = rh.REPO / "config" / "machines" / "rig_cog_control.yaml"
    _, u = levitates_exactly_as_offline(tmp_path, machine, Machine.from_yaml(machine), 1500, 3,
                                        "COG rig")
    assert np.abs(u[:, :2] - u[:, 2:]).max() > 1e-3  # the tilt channel drove A and B apart


def _matrix_pencil(signals: np.ndarray, order: int, L: int) -> np.ndarray:
    """z-plane poles of a sum of ``order`` damped exponentials in each column of
    ``signals`` (multi-channel matrix pencil, Hua & Sarkar)."""
    blocks = [np.array([s[i:i + L + 1] for i in range(s.size - L)]) for s in signals.T]
    Y = np.vstack(blocks)
    U, sv, Vh = np.linalg.svd(Y, full_matrices=False)
    V = Vh[:order].conj().T
    V1, V2 = V[:-1], V[1:]
    return np.linalg.eigvals(np.linalg.pinv(V1) @ V2)


def test_free_decay_in_lockstep_has_the_discrete_eigenvalues_of_the_sampled_loop(tmp_path):
    """From an off-centre start at standstill, the decay of the rigid-body modes (and the
    slow integral modes) read off the run equals aa.discrete_eigenvalues(dt, delay)."""
    n, delay, skip = 700, 1, 80
    y, _ = lockstep_run(tmp_path, n, dict(initial_offset=[1.0e-4, 0.5e-4],
                                         input_delay_steps=delay))
    z = np.column_stack([y[skip:, 0] + 1j * y[skip:, 1], y[skip:, 2] + 1j * y[skip:, 3]])
    s_run = np.log(_matrix_pencil(z, order=6, L=200)) / DT
    m = Machine.from_yaml(rh.MACHINE)
    s_ref = aa.discrete_eigenvalues(m, 0.0, DT, delay)
    rigid = [s for s in s_run if abs(s.imag) > 100]
    assert len(rigid) == 4, s_run  # cylindrical and conical, forward and backward
    errs = []
    for s in s_run:
        ref = s_ref[np.argmin(np.abs(s_ref - s))]
        errs.append(abs(s - ref) / abs(ref))
    print("run modes [1/s]:", np.round(np.sort_complex(s_run), 4))
    print(f"max relative distance to aa.discrete_eigenvalues: {max(errs):.2e}")
    assert max(errs) < 1e-6


def test_unbalance_orbit_at_constant_speed_matches_the_unbalance_response(tmp_path):
    """After the transients (slowest mode -30.6 1/s: 0.35 s), the measured orbit at each
    sensor is Z e^{j W t} of aa.unbalance_response through the sensor lag; the sampled loop
    differs from the continuous one by O(W dt) (first order in dt, checked offline:
    3.8 %, 1.9 %, 1.0 % of max |Z| at dt = 100, 50, 25 us)."""
    dt, w = 1e-4, 1000.0
    n = int(0.35 / dt)
    y, _ = lockstep_run(tmp_path, n, dict(initial_speed=w, speed=w), dt=dt)
    m = Machine.from_yaml(rh.MACHINE)
    r = aa.unbalance_response(m, [w], nodes=[b.sensor_node for b in m.magnetic_bearings])
    k = np.arange(n - int(2 * 2 * np.pi / w / dt), n)  # the last two revolutions
    scale = np.abs(r.sensor_displacement[0]).max()
    errs = []
    for j, b in enumerate(m.magnetic_bearings):
        pred = r.sensor_displacement[0, j] / (1 + 1j * w * b.sensor.tau) * np.exp(1j * w * k * dt)
        meas = y[k, 2 * j] + 1j * y[k, 2 * j + 1]
        errs.append(np.abs(meas - pred).max() / scale)
        print(f"bearing {b.name}: |Z| = {abs(r.sensor_displacement[0, j]):.3e} m, "
              f"max orbit error / max |Z| = {errs[-1]:.3%}")
    assert max(errs) < 0.05  # W dt / 2


def per_axis_machine_file(tmp_path) -> tuple[str, Machine]:
    """The rig, gravity-biased in y (another bias current there), bearing A with another
    PID and another amplifier gain on its y axis, and bearing B, with another sensor gain
    on y, under one law over both of its axes with a small cross term between them: laws,
    amplifiers and sensors that differ in x and y, and a law that mixes them."""
    import yaml

    d = Machine.from_yaml(rh.MACHINE).model_dump(exclude_unset=True)
    for b in d["magnetic_bearings"]:
        b["actuator"] = {"x": b["actuator"], "y": {**b["actuator"], "i0": 3.0}}
    a, b = d["magnetic_bearings"]
    pid = a["controller"]["pid"]
    a["controller"] = {"x": {"pid": pid}, "y": {"pid": {**pid, "kc": 2.2}}}
    a["amplifier"] = {"x": a["amplifier"], "y": {**a["amplifier"], "gain": 1.2}}
    b.pop("controller")
    b["sensor"] = {"x": b["sensor"], "y": {**b["sensor"], "gain": 1.2 * b["sensor"]["gain"]}}
    d["controllers"] = [{"name": "B_both", "inputs": ["B.x", "B.y"], "outputs": ["B.x", "B.y"],
                         "input_matrix": [[1.0, 0.0], [0.0, 1.0]],
                         "channels": [{"pid": pid}, {"pid": pid}],
                         "output_matrix": [[1.0, 0.05], [-0.05, 1.0]]}]
    path = tmp_path / "rig_per_axis_laws.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return str(path), Machine.from_yaml(path)


def test_the_twin_runs_laws_that_differ_in_x_and_y_exactly_as_offline(tmp_path):
    """Per-axis and cross-coupled laws through the nodes (the controller node steps them on
    the axis signals), released off centre under gravity with the nonlinear actuator and
    a run-up: the offline loop of the same cores, bit for bit."""
    from amb_model.control_laws import machine_laws

    machine, m = per_axis_machine_file(tmp_path)
    assert [law.name for law in machine_laws(m) if law.on_axes] == ["A.x", "A.y", "B_both"]
    levitates_exactly_as_offline(tmp_path, machine, m, 1500, 5, "per-axis laws")
