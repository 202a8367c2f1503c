# Constant 3 m/s north wind with seeded turbulence (Dryden-form, L = 50 m, V = 5 m/s, τ = 10 s)
# acting through quadratic drag (drag_coeff c = 0.025 N·s²/m²), plus a noisy IMU.
name: wind_gust
seed: 7
drag_coeff: 0.025
initial:
  pos: [0.0, 0.0, 1.0]
sensors:
  imu: {accel_noise: 0.05, gyro_noise: 0.003, gyro_bias_sigma: 0.005}
disturbances:
  - {type: wind, velocity: [3.0, 0.0, 0.0], t_start: 5.0}
  - {type: gust, sigma: [1.0, 1.0, 0.3], length_scale: 50.0, airspeed: 5.0, t_start: 5.0}
