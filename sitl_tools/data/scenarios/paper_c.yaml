# The paper's case c (Figs. 7–9): case b plus white Gaussian sensor noise (#11): variance 0.01
# (σ 0.1) on position AND velocity, 1e-4 (σ 0.01) on attitude AND body rates, a new sample every
# 1 kHz physics step (held between samples).
# Readings (docs/controller.md#readings-of-the-ambiguities): ΔJ = 0.5 J → plant J_true = 1.5 J,
# controller J (#10); profiles normalized, F̄ext in m/s², Γ̄ext in rad/s² (#8); literal Sine × Step
# onsets x 10 s, y 30 s, z 40 s, moments 10 s, absolute time (#9); ξ(0) = [0, 0, 0.5], ψ(0) = 0.3
# in the air; T = 60 s.
name: paper_c
description: "case c: FTDO, case b plus sensor noise (σ 0.1 pos/vel, 0.01 att/rates, per 1 kHz sample)"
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
reference: {type: setpoint, pos: [1.0, 1.0, 1.0], yaw: 0.0}
metrics: {window: [15.0, 60.0], settle_band: 0.05}
