# Ten minutes of hover on the EKF with a single-frequency (`standard`) GPS, σ ≈ 0.7 m horizontal
# with a slow correlated part: the estimate must not diverge and the TRUE position stays near
# the hold point (the issue's figure: 95 % within 1.5 m; `horizontal_error_p95_m`).
name: hover_gps
description: "10 min hover at 1 m on the EKF, standard GPS"
duration: 600.0
seed: 3
initial:
  pos: [0.0, 0.0, 1.0]
sensors: {suite: realistic, gps: standard}
estimator: ekf
controller: {name: ftdo, rate_hz: 500}
reference: {type: setpoint, pos: [0.0, 0.0, 1.0], yaw: 0.0}
metrics: {window: [10.0, 600.0], settle_band: 1.5, divergence_m: 20.0}
