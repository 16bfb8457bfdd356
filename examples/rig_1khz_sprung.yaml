# The 1 kHz rig (examples/rig_1khz.yaml) on passive spring-dampers at both bearings
# (2e5 N/m, 2000 N s/m each): the magnets' negative stiffness is outweighed, and the loop
# stays damped with up to 20 samples of delay at dt = 1 ms (least damping ratio 0.21,
# 0.18, 0.20, 0.17, 0.11 and 0.06 for 1, 2, 3, 5, 10 and 20 samples;
# amb_analysis.sampled_loop.SampledLoop(machine, 1e-3, delay)). A realtime run of it
# survives a host whose round trip is longer than the period, where rig_1khz runs away:
# benchmarks/twin_soak.py runs it for the 10-minute realtime soak, to measure the twin
# software (memory, counts, no hang) rather than this host's latency.
name: rig_1khz_sprung
materials:
  steel: {E: 2.11e11, nu: 0.3, rho: 7810}
rotor:
  beam_theory: timoshenko
  elements:
    - {length: 0.30, od: 0.040, material: steel, n: 6}
  masses:
    - {node: 2, m: 1.0, jp: 0.002, jt: 0.00125}   # off-centre: a translation excites both rigid modes
supports:                    # passive spring-dampers at the bearing nodes (net of the
  - {node: 1, k: 2.0e5, c: 2000.0}   # magnets' -5.1e4 N/m: stable without control)
  - {node: 5, k: 2.0e5, c: 2000.0}
magnetic_bearings:
  - name: A
    actuator_node: 1
    sensor_node: 1
    actuator: {K: 2.5e-6, i0: 0.8, c: 5.0e-4, max_current: 1.8}
    sensor: {gain: 1.0e4, tau: 3.0e-5}
    amplifier: {gain: 1.25, tau: 1.5e-4}
    controller:
      pid: {kc: 0.15, ti: 0.2, td: 6.0e-3, tau_d: 5.0e-4}
    clearance: 2.5e-4
  - name: B
    actuator_node: 5
    sensor_node: 5
    actuator: {K: 2.5e-6, i0: 0.8, c: 5.0e-4, max_current: 1.8}
    sensor: {gain: 1.0e4, tau: 3.0e-5}
    amplifier: {gain: 1.25, tau: 1.5e-4}
    controller:
      pid: {kc: 0.15, ti: 0.2, td: 6.0e-3, tau_d: 5.0e-4}
    clearance: 2.5e-4
unbalance:
  - {node: 2, me: 2.0e-5, phase: 0.0}
gravity: true
model:
  guyan: true
  n_modes: 2                 # rigid-body modes only: the bending modes (1.6, 4 kHz, undamped) are destabilised by the loop phase lag
twin:
  dt: 1.0e-3                 # s: a 1 kHz digital controller
