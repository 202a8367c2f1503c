# Baseline: backstepping + linear extended-state observers (ref. [1]). ASSUMPTION: bandwidths.
K1: [1.0, 1.0, 1.0]
K2: [1.0, 1.0, 1.0]
K3: [1.0, 1.0, 1.0]
K4: [1.0, 1.0, 1.0]
eso_w_trans: [8.0, 8.0, 8.0]   # ω0 of the translational ESO [rad/s] (β1 = 2ω0, β2 = ω0²)
eso_w_rot: [20.0, 20.0, 20.0]   # ω0 of the rotational ESO [rad/s]
filter_wn: 10.0
filter_zeta: 1.0
tilt_max: 0.5
min_vert_acc: 0.5
exact_mixer: false
combined_tilt: false
dt_nominal: 0.002
dt_max: 0.05
bumpless_tau: 0.5
