# Aggressive helix near the actuator limits: radius 2 m at ω = 1.2 rad/s (2.4 m/s, centripetal
# 2.9 m/s², ≈ 16° tilt) climbing 0.1 m/s, phased in over 4 s, with the case b disturbances and ΔJ.
# The swashplate (|δ| ≤ 0.26 rad) and the rotor-speed range (§9 limits) are close to saturation.
name: helix_limits
description: "aggressive helix r = 2 m, ω = 1.2 rad/s near the actuator limits, case b disturbances"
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
