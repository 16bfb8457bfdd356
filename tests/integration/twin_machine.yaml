# Small test machine for the twin tests (until config/machines/rig_two_bearing.yaml lands):
# a short stiff steel shaft with a disk in the middle on two identical AMBs.
# Actuator {K, i0, c}: ki = 4 K i0 / c^2 = 80 N/A, ks = 4 K i0^2 / c^3 = 3.2e5 N/m.
# Net DC stiffness ki ka kc ksens - ks = 80 * 1.25 * 1.0 * 1e4 - 3.2e5 = 6.8e5 N/m ~ 2.1 ks.
name: twin_test_rig
materials:
  steel: {E: 2.11e11, nu: 0.3, rho: 7810}
rotor:
  beam_theory: timoshenko
  elements:
    - {length: 0.30, od: 0.040, material: steel, n: 6}
  masses:
    - {node: 2, m: 2.0, jp: 0.004, jt: 0.0025}   # off-centre: a translation excites both rigid modes
magnetic_bearings:
  - name: A
    actuator_node: 1
    sensor_node: 1
    actuator: {K: 2.5e-6, i0: 2.0, c: 5.0e-4, max_current: 1.8}
    sensor: {gain: 1.0e4, tau: 3.0e-5}
    amplifier: {gain: 1.25, tau: 1.5e-4}
    controller:
      pid: {kc: 1.0, ti: 0.05, td: 1.0e-3, tau_d: 1.0e-4}
    clearance: 2.5e-4
  - name: B
    actuator_node: 5
    sensor_node: 5
    actuator: {K: 2.5e-6, i0: 2.0, c: 5.0e-4, max_current: 1.8}
    sensor: {gain: 1.0e4, tau: 3.0e-5}
    amplifier: {gain: 1.25, tau: 1.5e-4}
    controller:
      pid: {kc: 1.0, ti: 0.05, td: 1.0e-3, tau_d: 1.0e-4}
    clearance: 2.5e-4
unbalance:
  - {node: 2, me: 2.0e-5, phase: 0.0}
gravity: true
model:
  guyan: true
  n_modes: 2                 # rigid-body modes only: the bending modes (1.6, 4 kHz, undamped) are destabilised by the loop phase lag
twin:
  dt: 1.0e-4                 # s: the nodes' default sample period (their dt = 0)
