"""Component metadata read the way QGroundControl reads it (docs/mavlink.md#component-metadata):
REQUEST_MESSAGE COMPONENT_METADATA → the mftp:// URI and CRC of the general file → FTP read →
CRC check → JSON → the parameter file's URI and CRC → FTP read → xz → CRC → JSON, which must
have the structure of the MAVLink parameter-metadata schema and list every registry parameter
with the registry's range."""

from __future__ import annotations

import json
import lzma
import re

import pytest
from support.ftp_client import FtpClient
from support.mavlink_harness import M, connect

from autopilot.mavlink.component_messages import (
    MAVLINK_MSG_ID_COMPONENT_INFORMATION,
    MAVLINK_MSG_ID_COMPONENT_METADATA,
)
from autopilot.mavlink.metadata import crc32_mavlink
from autopilot.mavlink.params import INT32_WIRE
from autopilot.params import ParamType

# The schemas' rules (mavlink/component_metadata/general.schema.json, parameter.schema.json):
# key → JSON type; required keys; no other keys (additionalProperties false).
GENERAL_KEYS = {"version": int, "vendorName": str, "modelName": str, "firmwareVersion": str,
                "hardwareVersion": str, "metadataTypes": list}
GENERAL_REQUIRED = {"version", "metadataTypes"}
TYPE_KEYS = {"type": int, "uri": str, "fileCrc": int, "uriFallback": str, "fileCrcFallback": int,
             "translationUri": str, "translationUriFallback": str}
TYPE_REQUIRED = {"type", "uri"}
PARAM_FILE_KEYS = {"version": int, "translation": dict, "parameters": list}
PARAM_KEYS = {"name": str, "type": str, "shortDesc": str, "longDesc": str, "units": str,
              "default": (int, float), "decimalPlaces": int, "min": (int, float),
              "max": (int, float), "increment": (int, float), "rebootRequired": bool,
              "group": str, "category": str, "volatile": bool, "values": list, "bitmask": list}
PARAM_REQUIRED = {"name", "type"}
PARAM_TYPES = {"Uint8", "Int8", "Uint16", "Int16", "Uint32", "Int32", "Float"}
NAME_RE = re.compile(r"^[.\-a-zA-Z0-9_{}]{1,16}$")
VERSION_RE = re.compile(r"^\d+\.\d+\.\d+(\.\d+)?$")


def check_object(obj, keys: dict, required: set, where: str) -> None:
    assert isinstance(obj, dict), where
    assert required <= obj.keys(), f"{where}: missing {required - obj.keys()}"
    assert obj.keys() <= keys.keys(), f"{where}: not in the schema: {obj.keys() - keys.keys()}"
    for k, v in obj.items():
        assert isinstance(v, keys[k]) and not (keys[k] is int and isinstance(v, bool)), (where, k)


def mftp_path(uri: str) -> tuple[int, str]:
    """QGC's and MAVSDK's parse of ``mftp://[;comp=N]PATH``."""
    m = re.fullmatch(r"mftp://(?:\[;comp=(\d+)\])?(/.*)", uri)
    assert m is not None, uri
    return int(m.group(1) or 1), m.group(2)


def request(c, msgid: int, name: str):
    ack = c.command_long(M.MAV_CMD_REQUEST_MESSAGE, msgid)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    msg = c.recv(name, 3)
    assert msg is not None
    return msg


@pytest.fixture
def vehicle(tmp_path):
    v, (c,) = connect(tmp_path, metadata_dir=tmp_path / "metadata-1")
    assert c.recv("HEARTBEAT", 5) is not None
    yield v, c
    c.close()
    v.stop()


def test_qgc_reads_the_parameter_metadata(vehicle, tmp_path):
    v, c = vehicle
    meta = request(c, MAVLINK_MSG_ID_COMPONENT_METADATA, "COMPONENT_METADATA")
    comp, path = mftp_path(meta.uri)
    assert comp == 1 and path == "/metadata/general.json"
    ftp = FtpClient(c)
    general_raw = ftp.read(path)
    assert crc32_mavlink(general_raw) == meta.file_crc
    assert general_raw == (tmp_path / "metadata-1" / "general.json").read_bytes()
    general = json.loads(general_raw)
    check_object(general, GENERAL_KEYS, GENERAL_REQUIRED, "general")
    assert general["version"] >= 1 and VERSION_RE.match(general["firmwareVersion"])
    for t in general["metadataTypes"]:
        check_object(t, TYPE_KEYS, TYPE_REQUIRED, "metadataTypes[]")
    (ptype,) = [t for t in general["metadataTypes"] if t["type"] == 1]  # COMP_METADATA_TYPE_PARAMETER
    comp, ppath = mftp_path(ptype["uri"])
    assert comp == 1 and ppath.endswith(".json.xz")
    compressed = ftp.read(ppath)
    assert compressed == (tmp_path / "metadata-1" / "parameters.json.xz").read_bytes()
    raw = lzma.decompress(compressed)
    assert crc32_mavlink(raw) == ptype["fileCrc"]
    doc = json.loads(raw)
    check_object(doc, PARAM_FILE_KEYS, {"version", "parameters"}, "parameter file")
    assert doc["version"] == 1  # what QGroundControl's CompInfoParam accepts

    registry = v.parts.registry
    entries = {}
    for e in doc["parameters"]:
        check_object(e, PARAM_KEYS, PARAM_REQUIRED, e.get("name", "?"))
        assert NAME_RE.match(e["name"]) and e["type"] in PARAM_TYPES
        for item in e.get("values", []):
            assert isinstance(item["value"], (int, float)) and isinstance(item["description"], str)
        entries[e["name"]] = e
    assert list(entries) == registry.names()  # every parameter, in index order, once
    for p in registry:
        e = entries[p.name]
        # the type it travels as: REAL32, but PX4's INT32 ones MAVSDK sets as integers
        assert e["type"] == ("Int32" if p.name in INT32_WIRE else "Float")
        assert e["default"] == pytest.approx(float(p.default))
        assert e["shortDesc"] == p.description and p.description in e["longDesc"]
        assert e.get("units", "") == p.unit
        assert e["rebootRequired"] == p.reboot_required and e["group"]
        if p.type is ParamType.ENUM:
            assert {i["value"]: i["description"] for i in e["values"]} == dict(p.choices)
            assert (e["min"], e["max"]) == (min(p.choices), max(p.choices))
        elif p.type is ParamType.BOOL:
            assert [i["value"] for i in e["values"]] == [0, 1]
        else:
            assert e.get("min") == p.min and e.get("max") == p.max, p.name
    print(f"metadata: general {len(general_raw)} B, parameters {len(raw)} B "
          f"({len(compressed)} B xz), {len(entries)} parameters")


def test_older_ground_stations_get_component_information(vehicle):
    v, c = vehicle
    info = request(c, MAVLINK_MSG_ID_COMPONENT_INFORMATION, "COMPONENT_INFORMATION")
    assert info.general_metadata_uri == v.services.metadata.uri
    assert info.general_metadata_file_crc == v.services.metadata.general_crc
    assert info.peripherals_metadata_uri == ""


def test_metadata_files_are_regenerated_identically(tmp_path):
    """The same registry gives the same bytes (a GCS caches by CRC)."""
    from autopilot.app import build_autopilot
    from autopilot.mavlink.metadata import parameter_json

    a, b = (parameter_json(build_autopilot().registry) for _ in range(2))
    assert a == b
