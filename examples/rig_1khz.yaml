# A 1 kHz rig for the realtime twin: the small two-bearing test rig (a 0.3 m steel shaft,
# here with a 1 kg disk off-centre) with a lower bias (i0 = 0.8 A: ki = 32 N/A,
# ks = 5.1e4 N/m) and a slow PID, so that its sampled loop stays damped at dt = 1 ms with
# the realtime model's one sample of computation delay, and still with one or two samples
# more (answers that miss their tick): least damping ratio 0.24, 0.16 and 0.14 for 1, 2
# and 3 samples of delay at 1 ms, 0.37 at 0.2 ms with 1
# (amb_analysis.sampled_loop.discrete_eigenvalues(..., mode="realtime")). Gravity needs
# about 0.6 A per bearing. Used by `make demo`'s realtime leg and benchmarks/twin_speed.py.
name: rig_1khz
materials:
  steel: {E: 2.11e11, nu: 0.3, rho: 7810}
rotor:
  beam_theory: timoshenko
  elements:
    - {length: 0.30, od: 0.040, material: steel, n: 6}
  masses:
    - {node: 2, m: 1.0, jp: 0.002, jt: 0.00125}   # off-centre: a translation excites both rigid modes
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
