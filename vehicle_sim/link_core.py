"""The simulator's end of one lockstep exchange, transport-free: controls in, measurement out.

`SimLinkCore` is what `coax-sim` (`vehicle_sim.server`, on a UDP socket) and the one-process
loop (`sitl_tools.inprocess`) run per exchange; it is its own small module so that the compiled
build compiles it (setup.py) without the server's command line, sockets and logging.
"""

from __future__ import annotations

from simlink.actuation import ActuatorDecoder, ActuatorFrame
from simlink.events import crash_statustext
from simlink.home import DEFAULT_HOME
from simlink.measurement import MeasurementEncoder
from vehicle_sim.sensor_faults import SensorFaults
from vehicle_sim.simulator import Simulator

DEFAULT_EXCHANGE_HZ = 500.0


class SimLinkCore:
    """Simulator + lockstep bookkeeping + encoding: bytes in (controls), bytes out (measurement)."""

    def __init__(self, sim: Simulator, exchange_hz: float = DEFAULT_EXCHANGE_HZ, sysid: int = 1,
                 home_alt: float = DEFAULT_HOME[2], home: tuple[float, float, float] | None = None) -> None:
        phys = sim.cfg.physics_rate_hz
        ratio = phys / exchange_hz if exchange_hz > 0 else 0.0
        if exchange_hz <= 0 or ratio < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(
                f"exchange rate {exchange_hz:g} Hz must divide the physics rate {phys:g} Hz")
        self.sim = sim
        self.steps = int(round(ratio))  # physics steps per exchange
        self.sysid = sysid
        # the simulated world's place on Earth (GPS, barometer): `home`, or the default
        # latitude and longitude at `home_alt`
        where = home if home is not None else (DEFAULT_HOME[0], DEFAULT_HOME[1], home_alt)
        sim.set_home(where)
        self.encoder = MeasurementEncoder(sysid, where[2])
        self.decoder = ActuatorDecoder()
        self.time_usec = int(round(sim.t * 1e6))
        self.exchanges = 0
        self.crash_told = False  # the crash STATUSTEXT went out (once, simlink.events)
        self.faults = SensorFaults()  # the sensor faults' held values (failure type sensor_fault)

    @property
    def t(self) -> float:
        return self.sim.t

    def measurement(self, force_state: bool = False) -> bytes:
        """The datagram for the pending time (HIL_SENSOR + ODOMETRY when new or forced)."""
        sim = self.sim
        imu = sim.imu
        active = sim.failures.sensor_active
        if active:  # a sensor fault (vehicle_sim.sensor_faults): its output as it fails
            accel, gyro, bits, aux, bat = self.faults.apply(active, imu.accel, imu.gyro,
                                                            sim.sensor_readout(), sim.battery)
            data = self.encoder.encode(self.time_usec, sim.measurement, accel, gyro, sim.pos[2],
                                       force_state, bat, aux, bits)
        else:
            if self.faults.active:
                self.faults.apply(active, imu.accel, imu.gyro, None, None)  # forget the held
            data = self.encoder.encode(self.time_usec, sim.measurement, imu.accel, imu.gyro,
                                       sim.pos[2], force_state, sim.battery, sim.sensor_readout())
        if not self.crash_told:
            ct = sim.crash_t
            if ct is not None:  # a crash: told once, after the exchange's own messages
                self.crash_told = True
                data += crash_statustext(self.sysid, ct, sim.crash)
        return data

    def apply(self, frame: ActuatorFrame) -> bool:
        """Step to the next exchange if `frame` answers the pending time; False if stale."""
        if frame.time_usec != self.time_usec:
            return False
        u0, u1, u2, u3 = frame.u
        sim = self.sim
        sim.step_held(u0, u1, u2, u3, frame.armed, self.steps)  # commands held (ZOH)
        self.time_usec = int(round(sim.t * 1e6))
        self.exchanges += 1
        return True

    def exchange(self, data: bytes) -> bytes | None:
        """In-memory transport: controls datagram in → next measurement datagram (None if stale)."""
        frame, _hb = self.decoder.decode(data)
        if frame is None or not self.apply(frame):
            return None
        return self.measurement()
