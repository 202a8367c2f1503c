# A waypoint mission on the EKF (realistic sensors, RTK GPS) with the receiver losing its fix
# for 10 s while flying the second leg: the vehicle dead-reckons on the IMU and the barometer,
# the position is reset to the GPS when it returns (guidance shifts by the reported step), and
# the mission finishes. `gps_outage_long` in tests/sitl shows a longer outage landing it.
name: gps_outage
description: "square mission at 1.5 m on the EKF, RTK GPS lost for 10 s (20–30 s)"
duration: 60.0
seed: 5
initial:
  pos: [0.0, 0.0, 1.0]
sensors: {suite: realistic, gps: rtk}
failures:
  - {type: gps_loss, t_start: 20.0, duration: 10.0}
estimator: {type: ekf, params: {EKF2_HGT_REF: 1}}  # the GPS is the height reference
controller: {name: ftdo, rate_hz: 500}
reference:
  type: waypoints
  points: [[0.0, 0.0, 1.5], [3.0, 0.0, 1.5], [3.0, 3.0, 1.5], [0.0, 3.0, 1.5], [0.0, 0.0, 1.5]]
  hold_s: 4.0
  limits: {v_xy: 0.5, a_xy: 0.5, j_max: 2.0}
metrics: {window: [5.0, 60.0], settle_band: 0.1}
