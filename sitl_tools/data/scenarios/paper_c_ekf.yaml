# The paper's case c (paper_c.yaml) on the EKF. Reading of "case c's noise as sensor noise"
# (docs/estimation.md#scenarios): the position and velocity noise (σ 0.1 m, 0.1 m/s) become the
# GPS receiver's white noise (no correlated part), the rate noise (σ 0.01 rad/s per 1 kHz
# sample) the gyro's white noise; the attitude noise has no sensor of its own (attitude is
# estimated), so it is not applied. IMU otherwise, mag and baro: the `realistic` suite.
name: paper_c_ekf
description: "case c on the EKF: GPS σ 0.1 m / 0.1 m/s white, gyro σ 0.01 rad/s; FTDO, ΔJ = 0.5 J"
duration: 60.0
seed: 1
mismatch: {inertia_scale: 1.5}
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.3]
sensors:
  suite: realistic
  imu: {gyro_noise_density: 3.16e-4}  # σ = N √f = 0.01 rad/s at 1 kHz
  gps: {profile: standard, white_h: 0.1, white_v: 0.1, gm_h: 0.0, gm_v: 0.0, vel_h: 0.1, vel_v: 0.1}
disturbances:
  - {type: paper_force, reading: normalized, onsets: [10.0, 30.0, 40.0], amplitude: [1.0, 1.0, 1.0], omega: 0.1, start: absolute}
  - {type: paper_moment, reading: normalized, onsets: [10.0, 10.0, 10.0], amplitude: [0.3, 0.3, 0.5], omega: 0.1, start: absolute}
estimator: {type: ekf, params: {EKF2_HGT_REF: 1}}  # the GPS is the height reference
controller: {name: ftdo, rate_hz: 500}
reference: {type: setpoint, pos: [1.0, 1.0, 1.0], yaw: 0.0}
metrics: {window: [15.0, 60.0], settle_band: 0.05}
