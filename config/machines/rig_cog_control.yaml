# The rig of rig_two_bearing.yaml under translation/tilt ("centre of gravity") control,
# with gravity-biased actuators: one law per axis over both bearings instead of a PID per
# bearing, and a bias current of 3.0 A in y (2.5 A in x), so the y axis has another ki and
# ks than x (the model of q and conj(q)). The sensors' mean is the rotor's translation at
# mid-span, their half difference its tilt times half the sensor span (the rig is
# symmetric about the disk); each has its own PID channel, and the output matrix turns
# the two channel outputs back into commands of the two amplifiers. With the same PID in
# both channels the law is exactly the per-bearing PID of rig_two_bearing.yaml (Q P = I).
#
# Tuned apart: a softer translation channel with more lead (kc 1.5, td 0.7 ms) and a
# stiffer tilt channel (kc 2.0). At rest the cylindrical mode whirls at 79.6 Hz in x and
# 81.2 Hz in y with damping ratios 0.22 and 0.25 (87.3 Hz, 0.18 for the per-bearing PID
# of rig_two_bearing.yaml), the conical mode at 178.7 and 188.1 Hz with 0.40 and 0.46
# (159.4 Hz, 0.38); stable 0..20 000 rpm and in the sampled loop at twin.dt; sensitivity
# peak 3.30 in x and 3.36 in y (zone B). SI units (docs/machine_file.md, "Controllers").
name: rig_cog_control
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
    actuator:                                              # biased harder in y (gravity)
      x: {K: 3.04e-6, i0: 2.5, c: 4.5e-4, max_current: 3.0}  # ki 150 N/A, ks 8.3e5 N/m
      y: {K: 3.04e-6, i0: 3.0, c: 4.5e-4, max_current: 3.0}  # ki 180 N/A, ks 1.2e6 N/m
    sensor: {gain: 1.0e4, tau: 2.0e-5}                     # 10 V/mm, 8 kHz
    amplifier: {gain: 1.0, tau: 6.0e-5}                     # 1 A/V, 2.7 kHz
    clearance: 2.5e-4
  - name: B
    actuator_node: 10
    sensor_node: 11
    actuator:                                              # biased harder in y (gravity)
      x: {K: 3.04e-6, i0: 2.5, c: 4.5e-4, max_current: 3.0}  # ki 150 N/A, ks 8.3e5 N/m
      y: {K: 3.04e-6, i0: 3.0, c: 4.5e-4, max_current: 3.0}  # ki 180 N/A, ks 1.2e6 N/m
    sensor: {gain: 1.0e4, tau: 2.0e-5}
    amplifier: {gain: 1.0, tau: 6.0e-5}
    clearance: 2.5e-4
controllers:                                         # translation/tilt ("COG") control
  - name: cog_x
    inputs: [A.x, B.x]                               # sensor voltages [V]
    outputs: [A.x, B.x]                              # amplifier commands [V]
    input_matrix: [[0.5, 0.5], [-0.5, 0.5]]          # translation (mean), tilt (half difference)
    channels:
      - pid: {kc: 1.5, ti: 0.1, td: 7.0e-4, tau_d: 8.0e-5, form: parallel}   # translation
      - pid: {kc: 2.0, ti: 0.1, td: 6.0e-4, tau_d: 8.0e-5, form: parallel}   # tilt
    output_matrix: [[1.0, -1.0], [1.0, 1.0]]         # A = t - r, B = t + r
  - name: cog_y                                      # the same law on the y axes
    inputs: [A.y, B.y]
    outputs: [A.y, B.y]
    input_matrix: [[0.5, 0.5], [-0.5, 0.5]]
    channels:
      - pid: {kc: 1.5, ti: 0.1, td: 7.0e-4, tau_d: 8.0e-5, form: parallel}
      - pid: {kc: 2.0, ti: 0.1, td: 6.0e-4, tau_d: 8.0e-5, form: parallel}
    output_matrix: [[1.0, -1.0], [1.0, 1.0]]
unbalance:
  - {node: 6, me: 3.45e-5, phase: 0.0}                     # 10 um eccentricity of the disk (G 6.3 at ~6000 rpm)
gravity: true
model:
  guyan: true
  n_modes: 8
twin:
  dt: 2.0e-5                 # s: the sampled loop of this controller is unstable at 1e-4 s
