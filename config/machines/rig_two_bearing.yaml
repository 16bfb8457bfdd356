# Small AMB test rig: a 0.56 m steel shaft, Ø 40 mm, with a central disk, held by two
# radial magnetic bearings near the ends. Each sensor sits 40 mm outboard of its
# actuator (slightly non-collocated). SI units (docs/machine_file.md).
#
# Actuator (eq. 7): ki = 4 K i0 / c^2 = 150 N/A, ks = 4 K i0^2 / c^3 = 8.3e5 N/m.
# Loop (i_c = ka * C(s) * ksens * y, all gains positive restores):
#   DC stiffness ki ka kc ksens = 150 * 1 * 1.7 * 1e4 = 2.55e6 N/m, about 3 x ks,
#   so the net bearing stiffness is ~1.7e6 N/m; the derivative (td = 0.6 ms) adds the
#   phase lead around the rigid-body modes (~90 and 170 Hz) up to the loop crossover
#   (~300 Hz). The fast amplifier (2.7 kHz) and the derivative pole at 2 kHz keep net
#   phase lead at the second free-free bending mode (1.34 kHz), which the sensor sees on
#   the same side of its node as the actuator: with the 1 kHz amplifier of a larger
#   machine that mode goes unstable (spill-over). Checked: stable 0..25 000 rpm, least
#   damped mode the third bending mode (2.35 kHz, decay ~4 1/s, no structural damping
#   modelled); sensitivity peak 3.27 (zone B) at 1351 Hz at both bearings, set by the lightly
#   damped second bending mode (a coarse frequency grid misses it and shows ~2.1).
name: rig_two_bearing
materials:
  steel: {E: 2.11e11, nu: 0.3, rho: 7810}
rotor:
  beam_theory: timoshenko
  elements:                                          # nodes 0..12, length 0.56 m
    - {length: 0.020, od: 0.040, material: steel}          # 0-1: shaft end, sensor A at node 1
    - {length: 0.040, od: 0.040, material: steel}          # 1-2: actuator A at node 2
    - {length: 0.220, od: 0.040, material: steel, n: 4}    # 2-6: disk at node 6 (z = 0.28 m)
    - {length: 0.220, od: 0.040, material: steel, n: 4}    # 6-10: actuator B at node 10
    - {length: 0.040, od: 0.040, material: steel}          # 10-11: sensor B at node 11
    - {length: 0.020, od: 0.040, material: steel}          # 11-12: shaft end
  masses:
    - {node: 2, m: 0.60, jp: 2.0e-4, jt: 1.5e-4}           # AMB A rotor laminations
    - {node: 6, m: 3.45, jp: 9.7e-3, jt: 5.0e-3}           # disk Ø 150 mm x 25 mm
    - {node: 10, m: 0.60, jp: 2.0e-4, jt: 1.5e-4}          # AMB B rotor laminations
magnetic_bearings:
  - name: A
    actuator_node: 2
    sensor_node: 1
    actuator: {K: 3.04e-6, i0: 2.5, c: 4.5e-4, max_current: 3.0}
    sensor: {gain: 1.0e4, tau: 2.0e-5}                     # 10 V/mm, 8 kHz
    amplifier: {gain: 1.0, tau: 6.0e-5}                     # 1 A/V, 2.7 kHz
    controller:
      pid: {kc: 1.7, ti: 0.1, td: 6.0e-4, tau_d: 8.0e-5, form: parallel}
    clearance: 2.5e-4
  - name: B
    actuator_node: 10
    sensor_node: 11
    actuator: {K: 3.04e-6, i0: 2.5, c: 4.5e-4, max_current: 3.0}
    sensor: {gain: 1.0e4, tau: 2.0e-5}
    amplifier: {gain: 1.0, tau: 6.0e-5}
    controller:
      pid: {kc: 1.7, ti: 0.1, td: 6.0e-4, tau_d: 8.0e-5, form: parallel}
    clearance: 2.5e-4
unbalance:
  - {node: 6, me: 3.45e-5, phase: 0.0}                     # 10 um eccentricity of the disk (G 6.3 at ~6000 rpm)
gravity: true
model:
  guyan: true
  n_modes: 8
twin:
  dt: 2.0e-5                 # s: the sampled loop of this controller is unstable at 1e-4 s
