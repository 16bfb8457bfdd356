# Robust stability of the test rig (config/machines/rig_two_bearing.yaml) under component
# tolerances: each sensor's gain +-10 %, each amplifier's bandwidth +-20 % (a tolerance on
# 1/tau), the disk mass +-5 %; 1000 Monte-Carlo samples, uniform. Per sample: the least
# decay rate of the closed loop over 0-20 000 rpm (21 speeds) and the sensitivity peak
# and ISO 14839-3 zone of both bearings at rest.
#
#   python -m amb_analysis study examples/rig_robust_stability.yaml --out out/rig_robust
#
# (--scheduler tcp://host:8786 runs it on a cluster; --samples 100 for a quick look.)
machine: ../config/machines/rig_two_bearing.yaml
analysis: [least_decay, sensitivity]
speeds_rpm: [0, 20000, 21]
sensitivity: {frequencies_hz: [1, 5000, 400], speed_rpm: 0}
samples: 1000
seed: 1
parameters:
  - {path: "magnetic_bearings[*].sensor.gain", tolerance: 0.10}
  - {path: "magnetic_bearings[*].amplifier.tau", tolerance: 0.20, reciprocal: true}
  - {path: "rotor.masses[1].m", tolerance: 0.05}
