"""Component metadata: the parameter documentation a ground station shows, served over FTP.

Why: QGroundControl's parameter editor shows a vehicle's parameters as bare names and numbers
unless the vehicle serves component metadata (PX4 does). The chain, as QGC and MAVSDK walk it
(docs/mavlink.md#component-metadata): REQUEST_MESSAGE COMPONENT_METADATA (397; or the older
COMPONENT_INFORMATION, 395) → the ``mftp://`` URI and CRC of the *general* metadata file → FTP
read → its ``metadataTypes`` name the *parameter* metadata file (URI and CRC) → FTP read →
JSON with every parameter's name, type, default, range, units, descriptions, group.

Both files are generated at start-up from the parameter registry, the same source as
docs/parameters.md, so they cannot drift from what the vehicle accepts. They are written only
when their content changed (a start needs no write: a full disk or a read-only state directory
must not keep a vehicle on the ground); if they cannot be written there they are served from a
private directory in memory (``/dev/shm``, else the system's temporary directory), with one
warning, and only if that fails too the vehicle answers without metadata (docs/safety.md). They follow the
MAVLink component-metadata schemas (``general.schema.json``, ``parameter.schema.json``)
except where QGroundControl is stricter: the parameter file's ``version`` is 1 (QGC refuses
any other; the schema's newest revision asks for ≥ 2). The parameter file is served
xz-compressed (the schema allows ``.xz``); its ``fileCrc`` is that of the JSON text before
compression, as PX4 computes it. Every value travels as REAL32 (params.py), so every ``type``
is ``Float`` but those of ``params.INT32_WIRE`` (``Int32``); integers, enums and booleans get ``decimalPlaces`` 0 and ``values``.
"""

from __future__ import annotations

import json
import logging
import lzma
import math
import os
import tempfile
import zlib
from pathlib import Path

from autopilot.params import Param, ParamRegistry, ParamType

from .component_messages import (
    MAVLINK_MSG_ID_COMPONENT_INFORMATION,
    MAVLINK_MSG_ID_COMPONENT_METADATA,
    ComponentInformationMessage,
    ComponentMetadataMessage,
)
from .ftp_files import ServedRoot
from .params import INT32_WIRE
from .telemetry import TelemetryService

log = logging.getLogger(__name__)

ROOT_NAME = "metadata"
GENERAL_FILE = "general.json"
PARAMETER_FILE = "parameters.json.xz"
COMP_METADATA_TYPE_GENERAL = 0
COMP_METADATA_TYPE_PARAMETER = 1

#: parameter name prefix → the group a ground station shows (docs/parameters.md)
GROUPS = {
    "MPC": "Position control", "MIS": "Mission", "COM": "Commander", "LND": "Land detector",
    "NAV": "Navigation", "GF": "Geofence", "BAT": "Battery", "CTL": "Controller",
    "PID": "PID controller", "OFB": "Offboard", "RTL": "Return", "FS": "Failsafe",
}


def _write(path: Path, data: bytes) -> bool:
    """Replace ``path`` by a rename (a reader sees the old file or the new one), unless it
    already holds ``data``; True if written. No fsync: the files are checked at every start."""
    try:
        if path.read_bytes() == data:
            return False
    except OSError:
        pass
    tmp = path.with_name(f".{path.name}.tmp")  # hidden: never served (ftp_files.py)
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    return True


def _memory_dir() -> tempfile.TemporaryDirectory:
    """A private directory for files that could not be stored: in memory where there is one."""
    shm = "/dev/shm"
    where = shm if os.path.isdir(shm) and os.access(shm, os.W_OK) else None
    return tempfile.TemporaryDirectory(prefix="coax-metadata-", dir=where)


def crc32_mavlink(data: bytes, crc: int = 0) -> int:
    """MAVLink's CRC-32 of component metadata files: the reflected 0xEDB88320 polynomial,
    starting at 0 with no final inversion (PX4's and QGroundControl's). zlib's CRC-32 is the
    same polynomial with both inversions, undone here: zlib inverts ``crc`` on entry and the
    result on exit."""
    return zlib.crc32(data, crc ^ 0xFFFFFFFF) ^ 0xFFFFFFFF


def _decimals(*values: float) -> int:
    """Decimal places that show every value exactly (2..6)."""
    best = 2
    for v in values:
        for d in range(2, 7):
            if math.isclose(round(v, d), v, rel_tol=0, abs_tol=1e-12):
                break
        best = max(best, d)
    return best


def parameter_entry(p: Param) -> dict:
    """One parameter as the component-metadata schema describes it."""
    group = GROUPS.get(p.name.split("_", 1)[0], p.name.split("_", 1)[0])
    unit = f" {p.unit}" if p.unit else ""
    e: dict = {"name": p.name, "type": "Int32" if p.name in INT32_WIRE else "Float", "shortDesc": p.description,
               "longDesc": f"{p.description}. Allowed: {p.range_text()}{unit}; default "
                           f"{float(p.default):g}{unit}. (docs/parameters.md)",
               "default": float(p.default), "group": group,
               "rebootRequired": bool(p.reboot_required)}
    if p.unit:
        e["units"] = p.unit
    if p.type is ParamType.ENUM:
        e["values"] = [{"value": k, "description": v} for k, v in p.choices.items()]
        e["min"], e["max"] = float(min(p.choices)), float(max(p.choices))
    elif p.type is ParamType.BOOL:
        e["values"] = [{"value": 0, "description": "Disabled"},
                       {"value": 1, "description": "Enabled"}]
        e["min"], e["max"] = 0.0, 1.0
    else:
        if p.min is not None:
            e["min"] = float(p.min)
        if p.max is not None:
            e["max"] = float(p.max)
    if p.type is ParamType.FLOAT:
        e["decimalPlaces"] = _decimals(float(p.default), *(float(x) for x in (p.min, p.max)
                                                           if x is not None))
    else:
        e["decimalPlaces"] = 0
        e["increment"] = 1.0
    return e


def parameter_json(registry: ParamRegistry) -> bytes:
    doc = {"version": 1, "parameters": [parameter_entry(p) for p in registry]}
    return (json.dumps(doc, indent=1, ensure_ascii=False) + "\n").encode("utf-8")


def mftp_uri(compid: int, name: str) -> str:
    return f"mftp://[;comp={compid}]/{ROOT_NAME}/{name}"


def general_json(compid: int, param_crc: int, firmware: str) -> bytes:
    doc = {"version": 1, "vendorName": "coaxpilot", "modelName": "coaxial-rotor UAV (SITL)",
           "firmwareVersion": firmware,
           "metadataTypes": [{"type": COMP_METADATA_TYPE_PARAMETER,
                              "uri": mftp_uri(compid, PARAMETER_FILE), "fileCrc": param_crc}]}
    return (json.dumps(doc, indent=1) + "\n").encode("utf-8")


class MetadataService:
    """Writes the metadata files, serves them over FTP, answers REQUEST_MESSAGE 397 / 395."""

    def __init__(self, registry: ParamRegistry, telemetry: TelemetryService, compid: int,
                 directory: Path | None = None, firmware: str = "0.1.0") -> None:
        self.parameters = parameter_json(registry)
        self.parameters_xz = lzma.compress(self.parameters, format=lzma.FORMAT_XZ,
                                           check=lzma.CHECK_CRC32)
        self.parameters_crc = crc32_mavlink(self.parameters)
        self.general = general_json(compid, self.parameters_crc, firmware)
        self.general_crc = crc32_mavlink(self.general)
        self._tmp: tempfile.TemporaryDirectory | None = None
        self.written = 0  # files written at this start (0 when they were already there)
        self.problem: str | None = None  # the one warning when the state directory failed
        self.available = True  # False: no files anywhere, COMPONENT_METADATA not announced
        self.directory = self._place(directory)
        self.uri = mftp_uri(compid, GENERAL_FILE)
        self.root = ServedRoot(ROOT_NAME, self.directory)
        self._tm = telemetry
        self.handlers: dict = {}
        if not self.available:
            return
        telemetry.add(MAVLINK_MSG_ID_COMPONENT_METADATA, lambda s, a: ComponentMetadataMessage(
            self._ms(s), self.general_crc, self.uri))
        telemetry.add(MAVLINK_MSG_ID_COMPONENT_INFORMATION,
                      lambda s, a: ComponentInformationMessage(
                          self._ms(s), self.general_crc, self.uri, 0, ""))

    def _store(self, directory: Path) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        self.written += _write(directory / PARAMETER_FILE, self.parameters_xz)
        self.written += _write(directory / GENERAL_FILE, self.general)

    def _place(self, directory: Path | None) -> Path:
        """Where the files are served from: ``directory`` if they are (or can be put) there,
        else a private directory (see module doc)."""
        if directory is not None:
            try:
                self._store(Path(directory))
                return Path(directory)
            except OSError as e:
                self.problem = (f"component metadata not written to {directory} "
                                f"({e.strerror or e}); served from memory")
                log.warning("%s", self.problem)
        try:
            self._tmp = _memory_dir()
            self._store(Path(self._tmp.name))
        except OSError as e:
            self.available = False
            self.problem = f"component metadata not served: {e.strerror or e}"
            log.warning("%s", self.problem)
            return Path(self._tmp.name) if self._tmp is not None else Path(directory or ".")
        return Path(self._tmp.name)

    @staticmethod
    def _ms(snap) -> int:
        return int(snap.t * 1000) & 0xFFFFFFFF

    def close(self) -> None:
        if self._tmp is not None:
            self._tmp.cleanup()
