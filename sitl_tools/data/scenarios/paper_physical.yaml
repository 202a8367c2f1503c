# Stress case: the profiles read literally in N and N·m ('physical', #8). The 0.3/0.3/0.5 N·m
# moments are 6–8× what the swashplate can ever produce at hover (docs/model.md#disturbances):
# EXPECTED TO SATURATE AND DIVERGE shortly after the 10 s onset, with any controller. Kept to show
# the infeasibility.
# Readings (docs/controller.md#readings-of-the-ambiguities): ΔJ = 0.5 J → plant J_true = 1.5 J,
# controller J (#10); literal Sine × Step onsets x 10 s, y 30 s, z 40 s, moments 10 s, absolute
# time (#9); ξ(0) = [0, 0, 0.5], ψ(0) = 0.3 in the air; T = 60 s.
name: paper_physical
description: "stress: physical reading (F in N, Γ in N·m), expected to saturate and diverge"
duration: 60.0
seed: 1
mismatch: {inertia_scale: 1.5}
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.3]
disturbances:
  - {type: paper_force, reading: physical, onsets: [10.0, 30.0, 40.0], amplitude: [1.0, 1.0, 1.0], omega: 0.1, start: absolute}
  - {type: paper_moment, reading: physical, onsets: [10.0, 10.0, 10.0], amplitude: [0.3, 0.3, 0.5], omega: 0.1, start: absolute}
controller: {name: ftdo, rate_hz: 500}
reference: {type: setpoint, pos: [1.0, 1.0, 1.0], yaw: 0.0}
metrics: {window: [15.0, 60.0], settle_band: 0.05}
