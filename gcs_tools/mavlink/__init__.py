"""The ground station's MAVLink microservices, one module each (as `autopilot.mavlink` is on the
vehicle side): `connection` (the link, the receive loop, the waits), `telemetry`, `commands`,
`params`, `missions`, `offboard`, `simulator` (the simulator's own component), `errors`.
`gcs_tools.client.VehicleClient` composes them.

MAVLink 2 from the first import on: set before any module here imports pymavlink (signing and
the extension fields need it).
"""

import os

os.environ.setdefault("MAVLINK20", "1")
