# The paper's case b (paper_b.yaml) flown on the onboard EKF instead of the full state: the
# controller sees only what the sensors give (docs/estimation.md). Sensors: the `realistic`
# suite (MEMS IMU with turn-on bias and bias walk, magnetometer, barometer) with the `rtk` GPS
# (σ ≈ 1 cm horizontal, 2 cm vertical, 110 ms latency). The accelerometer is CALIBRATED: a
# residual turn-on offset σ 2 mg instead of the datasheet's uncalibrated ±20 mg (a flight
# controller flies after its accelerometer calibration; in hover the tilt cannot be told from
# an accelerometer offset, 20 mg would be a 1.1° tilt error: docs/estimation.md#observability).
# Everything else as paper_b, so its numbers sit beside paper_b's (`coax-sitl reproduce`).
name: paper_b_ekf
description: "case b on the EKF: realistic IMU/mag/baro, RTK GPS; FTDO, ΔJ = 0.5 J, set-point [1, 1, 1]"
duration: 60.0
seed: 1
mismatch: {inertia_scale: 1.5}
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.3]
sensors:
  suite: realistic
  gps: rtk
  imu: {accel_bias_sigma: 0.0196}
disturbances:
  - {type: paper_force, reading: normalized, onsets: [10.0, 30.0, 40.0], amplitude: [1.0, 1.0, 1.0], omega: 0.1, start: absolute}
  - {type: paper_moment, reading: normalized, onsets: [10.0, 10.0, 10.0], amplitude: [0.3, 0.3, 0.5], omega: 0.1, start: absolute}
estimator:
  type: ekf
  # calibrated accelerometer; RTK height; the RTK tuning over PX4's standard-receiver noise
  # floors (autopilot.estimation.params.RTK_TUNING, docs/estimation.md#ekf2-defaults)
  params: {EKF2_ABIAS_INIT: 0.02, EKF2_HGT_REF: 1, EKF2_GPS_P_NOISE: 0.01, EKF2_GPS_V_NOISE: 0.05}
controller: {name: ftdo, rate_hz: 500}
reference: {type: setpoint, pos: [1.0, 1.0, 1.0], yaw: 0.0}
metrics: {window: [15.0, 60.0], settle_band: 0.05}
