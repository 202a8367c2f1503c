# The autopilot's model of its vehicle: the nominal parameters the controller and the mixer are
# built on (a real autopilot has these as its own parameters; it never reads the simulator's
# files). The coaxial-rotor UAV of the paper, Table 1 (docs/model.md#parameters-table-1-of-the-paper),
# with our actuator limits (docs/model.md#actuators-ours). Units SI. Rotor 1 = upper, rotor 2 =
# lower (swashplate). Same schema as the simulator's vehicle file (`--vehicle` takes either); the
# values equal those of vehicle_sim/data/glmav.yaml (tests/unit/test_airframe_data.py checks it), and
# the simulator's plant-only keys (sigma_sign, lags, rate limits) are not here.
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
actuators:
  omega_min: 50.0         # Ω_min, armed idle [rad/s]
  omega_max: 340.0        # Ω_max [rad/s]
  delta_max: 0.26         # swashplate tilt limit per axis [rad] (15°)
