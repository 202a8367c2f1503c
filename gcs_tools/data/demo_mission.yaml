# The built-in mission of `coax-sitl demo` (our YAML mission form, see gcs_tools.missionfiles):
# take off to 2 m, fly a 3 m square at 1 m/s holding 2 s at each corner, come back, land.
# Positions are metres north/east of the origin (where the vehicle starts), altitudes above it.
# The demo switches the paper's disturbance profiles on when item 2 (the first corner) begins.
# demo_mission.plan / .waypoints are the same mission around the SITL's default home
# (47.397742, 8.545594, 488 m), written by gcs_tools.missionfiles (tests check they match).
name: coax demo square
items:
  - {type: takeoff, alt: 2.0}
  - {type: speed, value: 1.0}
  - {type: waypoint, north: 3.0, east: 0.0, alt: 2.0, hold: 2.0}
  - {type: waypoint, north: 3.0, east: 3.0, alt: 2.0, hold: 2.0}
  - {type: waypoint, north: 0.0, east: 3.0, alt: 2.5, hold: 2.0}
  - {type: waypoint, north: 0.0, east: 0.0, alt: 2.0, hold: 4.0}
  - {type: land}
