# The paper's controller: backstepping + finite-time disturbance observers.
# Table 2 of Mokhtari et al. (2017) unless marked ASSUMPTION. Units SI.
K1: [1.0, 1.0, 1.0]       # Table 2: K_i = diag(1, 1, 1), i = 1..4
K2: [1.0, 1.0, 1.0]
K3: [1.0, 1.0, 1.0]
K4: [1.0, 1.0, 1.0]
lambda0: [1.0, 1.0, 1.0]  # Table 2: λ0 = λ2 = [1, 1, 1]
lambda1: [0.6, 0.6, 0.6]  # Table 2: λ1 = λ3 = [0.6, 0.6, 0.6]
lambda2: [1.0, 1.0, 1.0]
lambda3: [0.6, 0.6, 0.6]
sigma1: 0.6               # Table 2; σ2 = 2σ1 − 1 = 0.2
filter_wn: 10.0           # command filter for ηd, η̇d, η̈d [rad/s] (ASSUMPTION, docs/controller.md)
filter_zeta: 1.0
tilt_max: 0.5             # |φd|, |θd| limit [rad]; 0 = off (ASSUMPTION, docs/controller.md)
min_vert_acc: 0.5         # floor on μz + g [m/s²] (thrust never points down)
exact_mixer: false        # Remark 1 small-angle inverse; true = asin form
combined_tilt: false      # also limit √(δcx² + δcy²) ≤ δ_max
dt_nominal: 0.002         # first tick after reset [s] (500 Hz)
dt_max: 0.05              # largest dt integrated in one tick [s]
bumpless_tau: 0.5         # decay of the offset that hides a gain change [s]
