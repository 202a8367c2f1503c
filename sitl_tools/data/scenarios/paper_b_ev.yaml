# The paper's case b (paper_b.yaml) flown on the onboard EKF with external vision only, as in a
# motion-capture room: no GPS; the EKF fuses the simulator's state sample as the mocap's pose
# (EKF2_EV_CTRL = 11: horizontal and vertical position, yaw; velocity not fused) besides the IMU,
# magnetometer (not fused while vision yaw is) and barometer (docs/estimation.md#external-vision).
# The mocap figures are those of a typical camera system (an assumption, not a measured one):
# 100 Hz, 20 ms from exposure to the autopilot, position σ 1 mm, attitude σ 0.1° (1.75 mrad);
# the EKF is told the same (EKF2_EV_DELAY 20 ms, EKF2_EVP_NOISE 1 mm, EKF2_EVA_NOISE 1.75 mrad,
# at least PX4's floors). The accelerometer is calibrated as in paper_b_ekf. GPS aiding off
# (EKF2_GPS_CTRL = 0, as PX4 is set up indoors): its delay does not set the fusion horizon, the
# vision's does.
name: paper_b_ev
description: "case b on the EKF with external vision only (mocap 100 Hz, 1 mm / 0.1°, 20 ms); FTDO, ΔJ = 0.5 J, set-point [1, 1, 1]"
duration: 60.0
seed: 1
mismatch: {inertia_scale: 1.5}
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.3]
sensors:
  suite: realistic
  gps: off
  imu: {accel_bias_sigma: 0.0196}
  state: {rate_hz: 100.0, delay: 0.02, noise: {pos: 0.001, vel: 0.01, euler: 0.00175, rates: 0.0}}
disturbances:
  - {type: paper_force, reading: normalized, onsets: [10.0, 30.0, 40.0], amplitude: [1.0, 1.0, 1.0], omega: 0.1, start: absolute}
  - {type: paper_moment, reading: normalized, onsets: [10.0, 10.0, 10.0], amplitude: [0.3, 0.3, 0.5], omega: 0.1, start: absolute}
estimator:
  type: ekf
  params: {EKF2_ABIAS_INIT: 0.02, EKF2_EV_CTRL: 11, EKF2_EV_DELAY: 20.0, EKF2_EVP_NOISE: 0.001,
           EKF2_EVA_NOISE: 0.00175, EKF2_GPS_CTRL: 0}
controller: {name: ftdo, rate_hz: 500}
reference: {type: setpoint, pos: [1.0, 1.0, 1.0], yaw: 0.0}
metrics: {window: [15.0, 60.0], settle_band: 0.05}
