"""The simulator component's "inject disturbance" command as both ends know it: the command
number, the component and the kinds (param1). The simulator implements it
(`vehicle_sim.injection`, where the parameters are described); ``coax-gcs disturb`` and the
SITL demo send it. The "inject failure" command is `simlink.failure_link`.
"""

from __future__ import annotations

from simlink.failure_link import FAILURE_COMMAND, SIM_COMPID

CMD_DISTURB = 31010  # MAV_CMD_USER_1
CMD_FAILURE = FAILURE_COMMAND  # 31011, MAV_CMD_USER_2

# param1 of the command
OFF, FORCE_STEP, TORQUE_STEP, FORCE_SINE, TORQUE_SINE, WIND, GUST, PAPER_FORCE, PAPER_MOMENT = range(9)
KIND_NAMES = ("off", "force step", "torque step", "force sine", "torque sine", "wind", "gust",
              "paper force", "paper moment")

__all__ = ["CMD_DISTURB", "CMD_FAILURE", "FORCE_SINE", "FORCE_STEP", "GUST", "KIND_NAMES", "OFF",
           "PAPER_FORCE", "PAPER_MOMENT", "SIM_COMPID", "TORQUE_SINE", "TORQUE_STEP", "WIND"]
