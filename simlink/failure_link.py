"""The simulator component's "inject failure" command, as both ends of the link know it: the
command number, the component and the failure types (param1). The simulator implements it
(`vehicle_sim.failure_command`, where the parameters are described); `coax-gcs disturb failure`
and the autopilot's MAV_CMD_INJECT_FAILURE (`autopilot.mavlink.failure_inject`) send it: one
mechanism for both.
"""

from __future__ import annotations

SIM_COMPID = 191  # MAV_COMP_ID_ONBOARD_COMPUTER: the simulator's component on its port
FAILURE_COMMAND = 31011  # MAV_CMD_USER_2

# param1 of the command: 0 clears (param3: the type to clear), 1..10 inject
(CLEAR, ROTOR_EFFICIENCY, SERVO_STUCK, SERVO_SLOW, MEAS_DROPOUT, MEAS_FROZEN, MEAS_BIAS, MEAS_NOISE,
 GPS_LOSS, GPS_DEGRADE, SENSOR_FAULT) = range(11)

#: param1 → the simulator's failure type name (index 0 is the clear command)
TYPE_OF_KIND = ("clear", "rotor_efficiency", "servo_stuck", "servo_slow", "meas_dropout",
                "meas_frozen", "meas_bias", "meas_noise", "gps_loss", "gps_degrade", "sensor_fault")

# SENSOR_FAULT's param2 (the sensor) and param3 (the mode); a clear of type SENSOR_FAULT takes
# the sensor in param4 (NaN: every sensor fault)
SENSORS = ("accel", "gyro", "mag", "baro", "battery", "gps")  # param2 = 1..6
SENSOR_ACCEL, SENSOR_GYRO, SENSOR_MAG, SENSOR_BARO, SENSOR_BATTERY, SENSOR_GPS = range(1, 7)
SENSOR_MODES = ("off", "stuck", "wrong")  # param3 = 1..3
MODE_OFF, MODE_STUCK, MODE_WRONG = range(1, 4)
