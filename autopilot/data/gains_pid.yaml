# Baseline: cascaded PID (position P → velocity PID → attitude P → rate PID), PX4 structure.
# ASSUMPTION: gains tuned for the 0.41 kg coaxial with our actuators (docs/model.md#actuators-ours).
pos_p: [1.0, 1.0, 1.0]       # [1/s]
vel_max: 2.0                 # [m/s]
vel_p: [2.0, 2.0, 3.0]       # [1/s]
vel_i: [0.8, 0.8, 1.5]       # [1/s²]
vel_d: [0.0, 0.0, 0.0]
vel_i_max: 3.0               # [m/s²]
att_p: [5.0, 5.0, 3.0]       # [1/s]
rate_p: [15.0, 15.0, 8.0]    # [1/s] → rad/s² per rad/s
rate_i: [10.0, 10.0, 5.0]    # [1/s²]
rate_d: [0.0, 0.0, 0.0]
rate_i_max: 50.0             # [rad/s²]
d_lpf_tau: 0.02              # [s]
tilt_max: 0.5
min_vert_acc: 0.5
exact_mixer: false
combined_tilt: false
dt_nominal: 0.002
dt_max: 0.05
bumpless_tau: 0.5
