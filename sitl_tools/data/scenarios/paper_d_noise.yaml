# The paper's case d with noise (Fig. 10c): paper_d plus the case c sensor noise.
# Readings (docs/controller.md#readings-of-the-ambiguities): ΔJ = 0.5 J → plant J_true = 1.5 J,
# controller J (#10); profiles normalized, F̄ext in m/s², Γ̄ext in rad/s² (#8); literal Sine × Step
# onsets x 10 s, y 30 s, z 40 s, moments 10 s, absolute time (#9); ξ(0) = [0, 0, 0.5], ψ(0) = 0.3
# in the air; T = 60 s.
name: paper_d_noise
description: "case d with noise: FTDO, aggressive helix, case c sensor noise"
duration: 60.0
seed: 1
mismatch: {inertia_scale: 1.5}
sensors:
  state: {noise: paper_c}
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.3]
disturbances:
  - {type: paper_force, reading: normalized, onsets: [10.0, 30.0, 40.0], amplitude: [1.0, 1.0, 1.0], omega: 0.1, start: absolute}
  - {type: paper_moment, reading: normalized, onsets: [10.0, 10.0, 10.0], amplitude: [0.3, 0.3, 0.5], omega: 0.1, start: absolute}
controller: {name: ftdo, rate_hz: 500}
reference:
  type: helix
  radius: 1.0
  omega: 1.0
  climb: 0.05
  ramp_s: 0.0
  yaw: {psi0: 0.3, amplitude: 0.5, omega: 0.5}
metrics: {window: [15.0, 60.0], settle_band: 0.05}
