"""Sensor faults (the failure type ``sensor_fault``): the IMU, magnetometer, barometer and battery
monitor outputs as a failing sensor would hand them to the autopilot.

Why at the output, not in the sensor models: a broken sensor does not change the physics or the
models' noise streams, only what reaches the flight controller, so the same run with and without
the fault is the same flight up to the onset. `SensorFaults.apply` is called once per exchange
by the link (`vehicle_sim.link_core`) with the failures' `sensor_active` table.

| mode | IMU (accel, gyro) | magnetometer, barometer | battery |
|---|---|---|---|
| ``off`` | NaN, its HIL_SENSOR ``fields_updated`` bits cleared | no new sample (bits cleared) | reads 0 V, 0 A, 0 % (disconnected) |
| ``stuck`` | the value at the onset, repeated | the value at the onset, as new samples (the GPS: its fix at the onset, as new fixes) | — |
| ``wrong`` | + `magnitude` along `WRONG_DIR` | mag + `magnitude` gauss along `WRONG_DIR`; baro altitude + `magnitude` m (pressure to match) | the gauge reads `magnitude` × the charge, the voltage 10 % low |
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

Vec3 = tuple[float, float, float]
NAN3: Vec3 = (math.nan, math.nan, math.nan)
#: the wrong reading's default size per sensor: m/s², rad/s, gauss, m, fraction of the charge
WRONG_DEFAULT = {"accel": 3.0, "gyro": 0.3, "mag": 0.4, "baro": 20.0, "battery": 0.1, "gps": 0.0}
#: the direction (body FLU) of a wrong IMU / magnetometer reading: the accelerometer reads a
#: climb, the gyro a yaw rate (the heading drifts: the magnetometer's innovations see it), the
#: magnetometer a hard-iron offset that turns its heading
WRONG_DIR: dict[str, Vec3] = {"accel": (0.0, 0.0, 1.0), "gyro": (0.0, 0.0, 1.0),
                              "mag": (math.sqrt(0.5), -math.sqrt(0.5), 0.0)}
ACCEL_BITS = 0x7  # HIL_SENSOR_UPDATED_FLAGS (simlink.measurement.ACCEL_GYRO_BITS = both)
GYRO_BITS = 0x38


def _plus(v: Vec3, d: Vec3, k: float) -> Vec3:
    return (v[0] + k * d[0], v[1] + k * d[1], v[2] + k * d[2])


class FaultyAux:
    """The magnetometer / barometer / GPS readout (`simlink.measurement.AuxReadout`) under faults."""

    def __init__(self, aux: Any, faults: SensorFaults, active: dict[str, tuple[str, float]]) -> None:
        self._aux = aux
        m = active.get("mag")
        b = active.get("baro")
        f = faults
        self.gps = aux.gps
        self.gps_seq = aux.gps_seq
        if "gps" in active and aux.gps is not None:  # (stuck: the only GPS sensor fault)
            self.gps = faults.hold("gps", dataclasses.replace(aux.gps))
        self.mag, self.mag_seq = aux.mag, aux.mag_seq
        if m is not None:
            mode, k = m
            held = f.hold("mag", (aux.mag, aux.mag_seq))
            if mode == "off":
                self.mag, self.mag_seq = held  # no new sample since the onset
            elif mode == "stuck":
                self.mag = held[0]
            else:
                self.mag = _plus(aux.mag, WRONG_DIR["mag"], k)
        self.baro_pressure, self.baro_temp, self.baro_alt = aux.baro_pressure, aux.baro_temp, aux.baro_alt
        self.baro_seq = aux.baro_seq
        if b is not None:
            mode, k = b
            held = f.hold("baro", ((aux.baro_pressure, aux.baro_temp, aux.baro_alt), aux.baro_seq))
            if mode == "off":
                self.baro_seq = held[1]
                self.baro_pressure, self.baro_temp, self.baro_alt = held[0]
            elif mode == "stuck":
                self.baro_pressure, self.baro_temp, self.baro_alt = held[0]
            else:  # the pressure of an altitude k metres higher (ISA lapse near this altitude)
                self.baro_alt = aux.baro_alt + k
                self.baro_pressure = aux.baro_pressure * math.exp(-k / 8434.0)


class FaultyBattery:
    """The battery monitor's reading (what `MeasurementEncoder.battery_frame` reads) under a fault."""

    def __init__(self, bat: Any, mode: str, k: float) -> None:
        self.consumed_mah, self.consumed_wh = bat.consumed_mah, bat.consumed_wh
        if mode == "off":  # disconnected: nothing measured
            self.voltage = self.current = self.charge = 0.0
        else:  # a faulty gauge / a failing cell: reads nearly empty
            self.voltage, self.current = 0.9 * bat.voltage, bat.current
            self.charge = max(0.0, min(1.0, k * bat.charge))


class SensorFaults:
    """Holds the stuck values of one run and applies the active faults per exchange."""

    def __init__(self) -> None:
        # sensor → its output at the fault's onset (with its sample counter for mag / baro)
        self._held: dict[str, Any] = {}

    @property
    def active(self) -> bool:
        """Some value is held (a stuck or off fault was applied and not yet seen restored)."""
        return bool(self._held)

    def hold(self, sensor: str, now: Any) -> Any:
        """The value kept from the fault's onset (`now` the first time it is asked)."""
        h = self._held.get(sensor)
        if h is None:
            h = self._held[sensor] = now
        return h

    def apply(self, active: dict[str, tuple[str, float]], accel: Vec3, gyro: Vec3, aux: Any,
              battery: Any) -> tuple[Vec3, Vec3, int, Any, Any]:
        """(accel, gyro, the IMU's fields_updated bits, aux readout, battery) as sent."""
        for s in [s for s in self._held if s not in active]:
            del self._held[s]  # restored: a later fault holds its own onset
        bits = ACCEL_BITS | GYRO_BITS
        for name, b in (("accel", ACCEL_BITS), ("gyro", GYRO_BITS)):
            fault = active.get(name)
            if fault is None:
                continue
            mode, k = fault
            v = accel if name == "accel" else gyro
            if mode == "off":
                v, bits = NAN3, bits & ~b
            elif mode == "stuck":
                v = self.hold(name, v)
            else:
                v = _plus(v, WRONG_DIR[name], k)
            if name == "accel":
                accel = v
            else:
                gyro = v
        if aux is not None and ("mag" in active or "baro" in active or "gps" in active):
            aux = FaultyAux(aux, self, active)
        bf = active.get("battery")
        if battery is not None and bf is not None:
            battery = FaultyBattery(battery, bf[0], bf[1])
        return accel, gyro, bits, aux, battery
