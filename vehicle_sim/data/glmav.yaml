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
# Simulated sensors: the figures of the `realistic` suite (a scenario's `sensors.suite`;
# vehicle_sim.sensor_config). Sources in docs/model.md#sensors; each can be turned off there.
sensors:
  imu:                         # ICM-42688-P class MEMS IMU, sampled at the physics rate
    accel_noise_density: 6.9e-4  # [m/s²/√Hz] (70 µg/√Hz, datasheet)
    gyro_noise_density: 4.9e-5   # [rad/s/√Hz] (0.0028 °/s/√Hz, datasheet)
    accel_bias_sigma: 0.196      # turn-on bias σ [m/s²] (±20 mg zero-g offset)
    gyro_bias_sigma: 0.0087      # [rad/s] (±0.5 °/s zero-rate offset)
    accel_bias_walk: 6.0e-3      # bias random walk [m/s²/√s] (RotorS ADIS16448 default)
    gyro_bias_walk: 3.9e-5       # [rad/s/√s] (RotorS ADIS16448 default)
    accel_vibration: 0.0         # 1/rev vibration amplitude at Ω_max [m/s²] (off; e.g. 2.0)
    gyro_vibration: 0.0          # [rad/s] (off; e.g. 0.05)
    accel_range: 156.9           # full scale ±16 g [m/s²]
    gyro_range: 34.9             # full scale ±2000 °/s [rad/s]
  mag:                         # LIS3MDL class magnetometer
    rate_hz: 100
    declination_deg: 3.0       # Earth field at the default home (Zurich), rounded WMM values
    inclination_deg: 63.5
    intensity: 0.48            # [gauss]
    noise: 0.003               # σ per axis [gauss] (≈ 3.2 mgauss RMS, datasheet, ±4 gauss range)
    hard_iron: [0.0, 0.0, 0.0] # residual offset after calibration [gauss, body FLU] (off)
  baro:                        # MS5611 class barometer
    rate_hz: 50
    noise: 1.2                 # σ [Pa] (0.012 mbar RMS at OSR 4096, datasheet; ≈ 10 cm)
    drift: 0.2                 # random walk of the offset [Pa/√s] (ours: ≈ 0.4 m over 10 min)
    ground_effect_height: 0.0  # [m] (off; e.g. 0.5: downwash below half a metre)
    ground_effect_dp: 0.0      # [Pa] at z = 0, hover thrust (off; e.g. 4 ≈ 0.33 m low)
  gps:
    profile: standard          # the realistic suite's default receiver
    rate_hz: 10
    latency: 0.11              # [s] (PX4's EKF2_GPS_DELAY default: 110 ms)
    profiles:
      rtk:                     # RTK fixed (u-blox F9P class): σ ≈ 1 cm horizontal, 2 cm vertical
        white_h: 0.005
        white_v: 0.01
        gm_h: 0.008
        gm_v: 0.015
        gm_tau: 60.0
        vel_h: 0.02
        vel_v: 0.03
        fix_type: 6
        sats: 24
      standard:                # single-frequency GNSS (u-blox M8/M9 class): σ ≈ 0.7 m horizontal
        white_h: 0.3
        white_v: 0.5
        gm_h: 0.6
        gm_v: 1.0
        gm_tau: 120.0
        vel_h: 0.1
        vel_v: 0.15
        fix_type: 3
        sats: 14
      field:                   # M8-class single-frequency GNSS as its datasheet states it (docs/model.md#field-sensors)
        white_h: 0.4           # per-axis σ 2.12 m total = 2.5 m CEP / 1.1774 (u-blox NEO-M8 datasheet: 2.5 m CEP)
        white_v: 0.7
        gm_h: 2.085            # √(2.123² − 0.4²): the correlated part of the 2.5 m CEP
        gm_v: 3.5              # vertical ≈ 1.7 × horizontal (ours: no vertical figure in the datasheet)
        gm_tau: 60.0           # [s] (PX4 sitl_gazebo gps_plugin, gps_corellation_time default)
        vel_h: 0.05            # [m/s] (NEO-M8 datasheet: velocity accuracy 0.05 m/s)
        vel_v: 0.1             # (ours: 2 × horizontal)
        fix_type: 3
        sats: 14
        multipath_rate: 0.0083 # bursts per second: one in 2 min (ours)
        multipath_sigma: 3.0   # [m] per horizontal axis (ours: metres, as reflected signals give)
        multipath_duration: 5.0  # mean [s] (ours: seconds long)
        jitter: 0.02           # latency ± 20 ms (ours)
      field_rtk:               # RTK (u-blox ZED-F9P class) with float/fix transitions and dropouts
        white_h: 0.005
        white_v: 0.01
        gm_h: 0.008
        gm_v: 0.015
        gm_tau: 60.0
        vel_h: 0.02
        vel_v: 0.03
        fix_type: 6
        sats: 24
        rtk_float_rate: 0.0056   # fixed → float once in 3 min (ours)
        rtk_float_duration: 10.0 # mean [s] (ZED-F9P datasheet: RTK convergence time < 10 s)
        rtk_float_h: 0.25        # float solution σ per horizontal axis [m] (ours: decimetres)
        rtk_dropout_rate: 0.0017 # no fix once in 10 min (ours)
        rtk_dropout_duration: 3.0  # mean [s] (ours)
        jitter: 0.02
  field:                       # the `field` suite's overlay on the figures above (docs/model.md#field-sensors)
    imu:
      accel_scale_sigma: 0.005   # scale-factor error σ (ICM-42688-P datasheet: ±0.5 % sensitivity tolerance)
      gyro_scale_sigma: 0.005    # (ICM-42688-P datasheet: ±0.5 %)
      accel_cross_sigma: 0.01    # cross-axis / misalignment σ per term (datasheet cross-axis ±1 % class)
      gyro_cross_sigma: 0.01
      accel_vibration: 1.0       # 1/rev tone amplitude at Ω_max [m/s²] (ours)
      gyro_vibration: 0.02       # [rad/s] (ours)
      accel_vibration_bb: 4.0    # broadband σ at Ω_max [m/s²]: ≈ 1.8 at hover (ArduPilot "Measuring Vibration": below 30 m/s² acceptable)
      gyro_vibration_bb: 0.04    # [rad/s] (ours)
      vibration_bandwidth: 150.0 # [Hz] airframe response (ours), generated at the physics rate
    mag:
      hard_iron: [0.02, -0.015, 0.01]  # residual after calibration [gauss] (ours)
      soft_iron: [1.03, 0.02, -0.01, 0.02, 0.98, 0.015, -0.01, 0.015, 1.01]  # W (ours; ArduPilot COMPASS_DIA/ODI ranges)
      current_coeff: [0.002, -0.001, 0.0055]  # [gauss/A]: 5 % of the field at hover (4.1 A), 18 % at full power (ArduPilot compassmot: < 30 % acceptable)
    baro:
      pcoef_x: -0.15           # Δp / ½ρV² along body x (PX4 EKF2_PCOEF_XP, ArduPilot BARO1_WCF_FWD: ratio in [−1, 1]; ours)
      pcoef_y: -0.15
      pcoef_z: 0.1
      propwash_dp: -4.0        # [Pa] at hover thrust: the altitude reads ≈ 0.33 m high (ours)
# Landing gear and crash thresholds: OUR ASSUMPTIONS (docs/model.md#ground-contact-ours).
gear:
  feet:                   # four legs, body FLU [m] from the CoM: footprint half-width 0.1 m, 8 cm below
    - [0.1, 0.1, -0.08]
    - [0.1, -0.1, -0.08]
    - [-0.1, 0.1, -0.08]
    - [-0.1, -0.1, -0.08]
  hull:                   # airframe points that touch only when tipped: rotor tips, the top
    - [0.175, 0.0, 0.05]
    - [-0.175, 0.0, 0.05]
    - [0.0, 0.175, 0.05]
    - [0.0, -0.175, 0.05]
    - [0.0, 0.0, 0.15]
  stiffness: 1000.0       # k per point [N/m] (rests 1.0 mm compressed; 15.7 Hz on four legs)
  damping: 6.0            # c per point [N·s/m] (ζ = c/√(k m) = 0.30 on four legs)
  tangential_stiffness: 1000.0  # stiction anchor spring per point [N/m]
  tangential_damping: 6.0       # [N·s/m]
  mu_static: 0.6          # μs (rubber feet on concrete or dry grass)
  mu_kinetic: 0.4         # μk
  slip_speed: 0.01        # a sliding foot slower than this sticks again [m/s]
  max_step: 0.001         # the contact integrator's longest sub-step [s]
  crash_speed: 3.0        # vertical impact speed reported as a crash [m/s] (a drop from 0.46 m)
  crash_tilt: 0.9         # tilt in contact reported as a tip-over crash [rad] (51.6°: atan(0.1/0.08))
