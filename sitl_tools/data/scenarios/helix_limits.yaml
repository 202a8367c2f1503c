# Aggressive helix: radius 2 m at ω = 1.2 rad/s (2.4 m/s, centripetal 2.9 m/s², ≈ 16° tilt)
# climbing 0.1 m/s, phased in over 4 s, with the case b disturbances and ΔJ. Measured with the
# FTDO: tilt up to 0.41 rad against the controller's 0.5 rad tilt guard, lower rotor up to
# ≈ 250 rad/s (73 % of Ω_max = 340); the swashplate stays far below |δ| ≤ 0.26 rad. On this
# vehicle the tilt/thrust budget, not the swashplate, is the binding limit of a fast helix
# (ω = 1.5 already loses 0.5 m of tracking; ω = 1.8 exceeds the tilt guard).
name: helix_limits
description: "aggressive helix r = 2 m, ω = 1.2 rad/s near the tilt guard, case b disturbances"
duration: 60.0
seed: 1
mismatch: {inertia_scale: 1.5}
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.0]
disturbances:
  - {type: paper_force, reading: normalized}
  - {type: paper_moment, reading: normalized}
controller: {name: ftdo, rate_hz: 500}
reference:
  type: helix
  radius: 2.0
  omega: 1.2
  climb: 0.1
  ramp_s: 4.0
  yaw: 0.0
metrics: {window: [15.0, 60.0], settle_band: 0.1}
