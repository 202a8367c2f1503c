"""Simulated coaxial-rotor vehicle: physics, actuators, environment, sensors, simulator link.

Internal frame (physics and control): world NWU (x north, y west, z up), body FLU
(x forward, y left, z up). The paper's equations are written with z up; NWU/FLU makes the
conversion to MAVLink's NED/FRD a pure sign flip (see `simlink.frames`).
This package never imports `autopilot`; what it shares with it (the simulator link) is in
`simlink`.

Modules: `schema` (config validation), `vehicle` (Table 1 + actuator limits), `rotor` (eqs. 2–3,
hover trim), `rigid_body` (eq. 4 with a quaternion, RK4), `euler_model` (the paper's Euler form,
test oracle), `actuators` (lags, limits), `disturbances` (schedule), `sensors`,
`rng` (seeded streams), `sim_config` (the simulator config of a scenario file), `simulator` (`Simulator`), `demo`.
"""
