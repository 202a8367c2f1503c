# Backstepping without disturbance observer (the paper's case a): ϑ1 = ϑ2 = 0.
# Same law and defaults as gains_ftdo.yaml minus the observer. Units SI.
K1: [1.0, 1.0, 1.0]       # Table 2
K2: [1.0, 1.0, 1.0]
K3: [1.0, 1.0, 1.0]
K4: [1.0, 1.0, 1.0]
filter_wn: 10.0           # command filter for ηd, η̇d, η̈d [rad/s] (ASSUMPTION, docs/controller.md)
filter_zeta: 1.0
tilt_max: 0.5             # |φd|, |θd| limit [rad]; 0 = off (ASSUMPTION, docs/controller.md)
min_vert_acc: 0.5         # floor on μz + g [m/s²] (thrust never points down)
exact_mixer: false        # Remark 1 small-angle inverse; true = asin form
combined_tilt: false      # also limit √(δcx² + δcy²) ≤ δ_max
dt_nominal: 0.002         # first tick after reset [s] (500 Hz)
dt_max: 0.05              # largest dt integrated in one tick [s]
bumpless_tau: 0.5         # decay of the offset that hides a gain change [s]
