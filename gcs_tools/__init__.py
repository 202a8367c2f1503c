"""The ground station: the `coax-gcs` CLI, the MAVLink vehicle client, mission files, the lossy
relay, Offboard trajectories and flight-log plots. The SITL tooling is in `sitl_tools`."""
