# Coaxial-rotor UAV of the paper, Table 1 (Mokhtari et al. 2017, after Drouot et al. 2014).
# Units SI. Rotor 1 = upper (no swashplate), rotor 2 = lower (swashplate δcx, δcy).
name: glmav
body:
  mass: 0.41            # m [kg]
  g: 9.81               # [m/s²]
  inertia: [1.383e-3, 1.383e-3, 2.72e-4]   # Jx, Jy, Jz [kg·m²]
rotor:
  d: 0.0676             # CoG to lower-rotor hub [m]
  kappa_alpha: 3.6835e-5  # κα, upper-rotor thrust coefficient [N·s²/rad²]
  kappa_beta: 3.7760e-5   # κβ, lower-rotor thrust coefficient [N·s²/rad²]
  gamma1: 1.4765e-6       # γ1, upper-rotor drag-torque coefficient [N·m·s²/rad²]
  gamma2: 1.3266e-6       # γ2, lower-rotor drag-torque coefficient [N·m·s²/rad²]
  sigma_sign: 1           # Σ = sigma_sign·(1/d)·sk(e3); +1 = the paper's sign (docs/model.md)
# Actuator model and limits: OUR ASSUMPTIONS (docs/model.md#actuators-ours), not the paper's.
actuators:
  omega_min: 50.0         # [rad/s] (keeps the δ mapping finite)
  omega_max: 340.0        # [rad/s] (thrust/weight ≈ 2.0 yaw-balanced)
  motor_tau: 0.05         # first-order rotor-speed lag [s]
  delta_max: 0.26         # swashplate tilt limit per axis [rad] (15°)
  servo_tau: 0.03         # swashplate servo first-order lag [s]
  servo_rate_max: 5.0     # swashplate rate limit [rad/s]
