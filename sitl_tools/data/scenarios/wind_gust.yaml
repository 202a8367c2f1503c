# Wind with gusts: a constant 3 m/s north wind from 5 s with seeded Dryden-form turbulence
# (σ 1/1/0.3 m/s, L = 50 m, V = 5 m/s) acting through quadratic drag (c = 0.025 N·s²/m², our
# assumption), a noisy IMU, and a square of waypoints at 1.5 m. Nominal inertia (no ΔJ).
name: wind_gust
description: "3 m/s wind + gusts, square waypoint mission at 1.5 m"
duration: 60.0
seed: 7
drag_coeff: 0.025
initial:
  pos: [0.0, 0.0, 1.0]
sensors:
  imu: {accel_noise: 0.05, gyro_noise: 0.003, gyro_bias_sigma: 0.005}
disturbances:
  - {type: wind, velocity: [3.0, 0.0, 0.0], t_start: 5.0}
  - {type: gust, sigma: [1.0, 1.0, 0.3], length_scale: 50.0, airspeed: 5.0, t_start: 5.0}
controller: {name: ftdo, rate_hz: 500}
reference:
  type: waypoints
  points: [[0.0, 0.0, 1.5], [3.0, 0.0, 1.5], [3.0, 3.0, 1.5], [0.0, 3.0, 1.5], [0.0, 0.0, 1.5]]
  hold_s: 4.0
  limits: {v_xy: 1.0, a_xy: 1.0, j_max: 4.0}
metrics: {window: [5.0, 60.0], settle_band: 0.1}
