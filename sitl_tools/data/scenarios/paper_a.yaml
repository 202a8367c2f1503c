# The paper's case a (Fig. 3): the plant of case b flown WITHOUT the observers (ϑ1 = ϑ2 = 0).
# Readings (docs/controller.md#readings-of-the-ambiguities): ΔJ = 0.5 J → plant J_true = 1.5 J,
# controller J (#10); profiles normalized, F̄ext in m/s², Γ̄ext in rad/s² (#8); literal Sine × Step
# onsets x 10 s, y 30 s, z 40 s, moments 10 s, absolute time (#9); ξ(0) = [0, 0, 0.5], ψ(0) = 0.3
# in the air; T = 60 s.
# Set-point ξd = [1, 1, 1], ψd = 0 (#14).
name: paper_a
description: "case a: no observer (backstepping, ϑ = 0), ΔJ = 0.5 J, normalized force + moment profiles"
duration: 60.0
seed: 1
mismatch: {inertia_scale: 1.5}
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.3]
disturbances:
  - {type: paper_force, reading: normalized, onsets: [10.0, 30.0, 40.0], amplitude: [1.0, 1.0, 1.0], omega: 0.1, start: absolute}
  - {type: paper_moment, reading: normalized, onsets: [10.0, 10.0, 10.0], amplitude: [0.3, 0.3, 0.5], omega: 0.1, start: absolute}
controller: {name: none, rate_hz: 500}
reference: {type: setpoint, pos: [1.0, 1.0, 1.0], yaw: 0.0}
metrics: {window: [15.0, 60.0], settle_band: 0.05}
