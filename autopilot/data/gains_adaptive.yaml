# Baseline: adaptive backstepping (reconstruction of Drouot et al. 2014, ref. [24]).
# ASSUMPTION: adaptation gains, leakage and bounds.
K1: [1.0, 1.0, 1.0]
K2: [1.0, 1.0, 1.0]
K3: [1.0, 1.0, 1.0]
K4: [1.0, 1.0, 1.0]
adapt_g_trans: [0.5, 0.5, 0.5]   # γt (larger γt or γr oscillate with ΔJ = 0.5 J)
adapt_g_rot: [0.5, 0.5, 0.5]     # γr
adapt_leak: 0.01                 # ε, σ-modification
adapt_max_trans: 5.0             # |ϑ̂1,i| ≤ [m/s²]
adapt_max_rot: 50.0              # |ϑ̂2,i| ≤ [rad/s²]
filter_wn: 10.0
filter_zeta: 1.0
tilt_max: 0.5
min_vert_acc: 0.5
exact_mixer: false
combined_tilt: false
dt_nominal: 0.002
dt_max: 0.05
bumpless_tau: 0.5
