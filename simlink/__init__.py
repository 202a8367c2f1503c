"""The simulator-link contract: what `coax-sim` and `coax-autopilot` must agree on, defined once.

Why a package of its own: the simulator (`vehicle_sim`) and the flight software (`autopilot`) run
as two processes that talk MAVLink over UDP, and both must agree on the ports, the message
mapping, the channel map and its normalization, the frame conversion and the wire codec. Putting
that contract here lets each side import it without importing the other: dependencies point one
way, `autopilot → simlink ← vehicle_sim`, and this package imports neither (docs/architecture.md).

Modules, one job each:

- `ports`: the SITL ports and MAVLink system id of instance N (`Endpoints`), bind errors;
- `home`: the ``--home LAT,LON,ALT`` origin both processes are given;
- `frames`: NWU/FLU ↔ NED/FRD, Euler ↔ quaternion, rotations, `wrap_pi`;
- `channels`: the HIL_ACTUATOR_CONTROLS channel map, flags, component ids and the
  physical ↔ normalized actuator commands;
- `codec`: a fast MAVLink 2 frame codec (pymavlink's layouts and CRC, cached packers);
- `measurement`: simulator → autopilot (HIL_SENSOR, ODOMETRY, BATTERY_STATUS);
- `actuation`: autopilot → simulator (HIL_ACTUATOR_CONTROLS, HEARTBEAT);
- `events`: simulator events told on the link (a crash, as a STATUSTEXT);
- `realtime`: process tuning for the serving loops of both sides (GC, CPU pinning, SCHED_FIFO).
"""
