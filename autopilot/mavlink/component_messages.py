"""COMPONENT_METADATA (397) and COMPONENT_INFORMATION (395), which pymavlink 2.4.50 lacks.

Why here: the dialect pymavlink ships has neither message (common.xml dropped the deprecated
395; 397 is missing), yet QGroundControl and MAVSDK ask for them to find the component
metadata (docs/mavlink.md#component-metadata). Each is defined from its MAVLink XML field
list, its CRC_EXTRA computed the way pymavlink's generator computes it (so a frame we pack is
the frame a C or C++ MAVLink library expects: 182 and 0, as in their generated headers), and
registered in the dialect's ``mavlink_map`` so a pymavlink parser (a test's ground station, our
own links) decodes them.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import development as mavlink
from pymavlink.generator.mavcrc import x25crc

M = mavlink
URI_LEN = 100

#: (wire order) name, MAVLink type, array length (0 = scalar)
_COMPONENT_METADATA = (("time_boot_ms", "uint32_t", 0), ("file_crc", "uint32_t", 0),
                       ("uri", "char", URI_LEN))
_COMPONENT_INFORMATION = (
    ("time_boot_ms", "uint32_t", 0), ("general_metadata_file_crc", "uint32_t", 0),
    ("peripherals_metadata_file_crc", "uint32_t", 0), ("general_metadata_uri", "char", URI_LEN),
    ("peripherals_metadata_uri", "char", URI_LEN))
#: the order of the fields in the XML (the constructor's arguments)
_INFORMATION_XML_ORDER = ("time_boot_ms", "general_metadata_file_crc", "general_metadata_uri",
                          "peripherals_metadata_file_crc", "peripherals_metadata_uri")


def crc_extra(name: str, fields) -> int:
    """MAVLink's CRC_EXTRA of a message definition (fields in wire order)."""
    crc = x25crc((name + " ").encode())
    for fname, ftype, n in fields:
        crc.accumulate_str(ftype + " ")
        crc.accumulate_str(fname + " ")
        if n:
            crc.accumulate([n])
    return (crc.crc & 0xFF) ^ (crc.crc >> 8)


def _make(msgid: int, name: str, wire, xml_order) -> type:
    fmt = "<" + "".join(f"{n}s" if t == "char" else "I" for _, t, n in wire)
    wire_names = [f for f, _, _ in wire]
    strings = {f for f, t, _ in wire if t == "char"}

    def __init__(self, *args) -> None:
        M.MAVLink_message.__init__(self, msgid, name)
        self._fieldnames = list(xml_order)
        self._instance_field = None
        self._instance_offset = -1
        for f, v in zip(xml_order, args, strict=True):
            if f in strings:  # as pymavlink's own classes: raw bytes kept, text exposed
                raw = v.encode("ascii") if isinstance(v, str) else bytes(v)
                setattr(self, f"_{f}_raw", raw)
                v = raw.split(b"\0", 1)[0].decode("ascii", errors="replace")
            setattr(self, f, v)

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        vals = [getattr(self, f"_{f}_raw" if f in strings else f) for f in wire_names]
        return self._pack(mav, cls.crc_extra, cls.unpacker.pack(*vals),
                          force_mavlink1=force_mavlink1)

    cls = type(f"MAVLink_{name.lower()}_message", (M.MAVLink_message,), {
        "id": msgid, "msgname": name, "fieldnames": list(xml_order),
        "ordered_fieldnames": wire_names,
        "fieldtypes": [next(t for f, t, _ in wire if f == x) for x in xml_order],
        "fielddisplays_by_name": {}, "fieldenums_by_name": {}, "fieldunits_by_name": {},
        "native_format": bytearray(fmt.encode()),
        "orders": [wire_names.index(x) for x in xml_order],
        "lengths": [1] * len(wire), "array_lengths": [n for _, _, n in wire],
        "crc_extra": crc_extra(name, wire), "unpacker": struct.Struct(fmt),
        "instance_field": None, "instance_offset": -1,
        "__init__": __init__, "pack": pack,
        "__doc__": f"{name} ({msgid}), defined here: see the module doc.",
    })
    return cls


MAVLINK_MSG_ID_COMPONENT_INFORMATION = 395
MAVLINK_MSG_ID_COMPONENT_METADATA = 397
ComponentMetadataMessage = _make(MAVLINK_MSG_ID_COMPONENT_METADATA, "COMPONENT_METADATA",
                                 _COMPONENT_METADATA, [f for f, _, _ in _COMPONENT_METADATA])
ComponentInformationMessage = _make(MAVLINK_MSG_ID_COMPONENT_INFORMATION,
                                    "COMPONENT_INFORMATION", _COMPONENT_INFORMATION,
                                    _INFORMATION_XML_ORDER)
for _cls in (ComponentMetadataMessage, ComponentInformationMessage):
    M.mavlink_map.setdefault(_cls.id, _cls)  # a newer pymavlink's own class wins
