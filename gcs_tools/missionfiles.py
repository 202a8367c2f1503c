"""Mission files: QGroundControl ``.plan``, ``QGC WPL 110`` ``.waypoints`` and our small YAML form.

All three read into a `MissionFile` (plan items, plus fence and rally for ``.plan``) of
`gcs_tools.client.WireItem`, ready for the mission protocol; all three can be written back (what
``coax-gcs mission download FILE`` does, the format chosen by the extension). A file that cannot be
flown raises `MissionFileError` whose text names the file and the line (text formats) or the key
path (JSON / YAML) and says what is wrong.

Conventions (documented in the README):

- ``.plan``: only ``SimpleItem`` entries (QGC's survey/corridor "ComplexItem"s are refused by
  name); ``null`` params are NaN; a DO_JUMP's param1 in the file is the target's ``doJumpId`` and
  is turned into that item's 0-based sequence number. ``plannedHomePosition`` is kept (written
  back on download), not uploaded: the vehicle's home is where it arms (PX4 convention).
- ``.waypoints``: line 0 is home when it is a NAV_WAYPOINT in frame 0 (MAV_FRAME_GLOBAL), which is
  how QGroundControl and Mission Planner write the file; that line is dropped and every DO_JUMP
  target shifted down by one.
- YAML (ours): ``items`` is a list of ``{type: ...}`` mappings, positions either local
  (``north``/``east`` metres from the origin, ``alt`` metres above it → MAV_FRAME_LOCAL_NED) or
  global (``lat``/``lon`` degrees, ``alt`` metres above home → GLOBAL_RELATIVE_ALT_INT)::

      items:
        - {type: takeoff, alt: 2}
        - {type: waypoint, north: 3, east: 0, alt: 2, hold: 1, radius: 0.3, yaw: 90}
        - {type: speed, value: 1.5}
        - {type: loiter, time: 4}
        - {type: land}          # or {type: rtl}
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

import yaml
from pymavlink.dialects.v20 import common as M

from gcs_tools.client import GLOBAL_FRAMES, WireItem

PLAN, FENCE, RALLY = M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY
NAN = math.nan
# files carry the float-era frame numbers (QGC and Mission Planner write 3, not 6)
_FILE_FRAME = {M.MAV_FRAME_GLOBAL_INT: M.MAV_FRAME_GLOBAL,
               M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
               M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: M.MAV_FRAME_GLOBAL_TERRAIN_ALT}
FORMATS = (".plan", ".waypoints", ".yaml", ".yml")


class MissionFileError(ValueError):
    """Bad mission file; str() is one line naming the file and where."""


@dataclass
class MissionFile:
    items: list[WireItem] = field(default_factory=list)
    fence: list[WireItem] = field(default_factory=list)
    rally: list[WireItem] = field(default_factory=list)
    home: tuple[float, float, float] | None = None  # planned home (lat, lon, alt AMSL)
    path: str = ""


def _err(path: str, where: str, what: str) -> MissionFileError:
    return MissionFileError(f"{path}: {where}: {what}")


def load(path: str) -> MissionFile:
    """Read a mission file; the extension picks the format (.plan, .waypoints, .yaml/.yml)."""
    ext = os.path.splitext(path)[1].lower()
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as e:
        raise MissionFileError(f"{path}: cannot read: {e.strerror}") from None
    if ext == ".plan":
        mf = parse_plan(text, path)
    elif ext == ".waypoints" or text.startswith("QGC WPL"):
        mf = parse_wpl(text, path)
    elif ext in (".yaml", ".yml"):
        mf = parse_yaml(text, path)
    else:
        raise MissionFileError(f"{path}: unknown mission file type {ext or '(none)'!r}; "
                               f"expected one of {', '.join(FORMATS)}")
    if not mf.items:
        raise MissionFileError(f"{path}: the file has no mission items")
    mf.path = path
    return mf


# ------------------------------------------------------------------------------------------ .plan
def _num(v: Any, path: str, where: str) -> float:
    if v is None:
        return NAN
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _err(path, where, f"expected a number or null, got {v!r}")
    return float(v)


def parse_plan(text: str, path: str = "<plan>") -> MissionFile:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise MissionFileError(f"{path}: line {e.lineno}: not valid JSON: {e.msg}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise _err(path, "fileType", 'must be "Plan" (a QGroundControl .plan file)')
    mis = doc.get("mission")
    if not isinstance(mis, dict):
        raise _err(path, "mission", "missing or not an object")
    mf = MissionFile()
    home = mis.get("plannedHomePosition")
    if isinstance(home, list) and len(home) == 3:
        mf.home = tuple(_num(v, path, "mission.plannedHomePosition") for v in home)  # type: ignore[assignment]
    raw = mis.get("items")
    if not isinstance(raw, list):
        raise _err(path, "mission.items", "missing or not a list")
    jump_ids: dict[int, int] = {}
    for i, it in enumerate(raw):
        where = f"mission.items[{i}]"
        if not isinstance(it, dict):
            raise _err(path, where, "not an object")
        typ = it.get("type")
        if typ != "SimpleItem":
            raise _err(path, where, f"type {typ!r} is not supported (only SimpleItem; "
                       "complex survey/corridor items must be converted in QGroundControl)")
        for key in ("command", "frame", "params"):
            if key not in it:
                raise _err(path, f"{where}.{key}", "missing")
        cmd, frame = it["command"], it["frame"]
        if not isinstance(cmd, int) or not isinstance(frame, int):
            raise _err(path, where, "command and frame must be integers")
        if cmd not in M.enums["MAV_CMD"]:
            raise _err(path, f"{where}.command", f"unknown MAV_CMD {cmd}")
        params = it["params"]
        if not isinstance(params, list) or len(params) != 7:
            raise _err(path, f"{where}.params", "must be a list of 7 values")
        p = [_num(v, path, f"{where}.params[{k}]") for k, v in enumerate(params)]
        if "doJumpId" in it and isinstance(it["doJumpId"], int):
            jump_ids[it["doJumpId"]] = len(mf.items)
        mf.items.append(WireItem(frame, cmd, *p[:4], x=p[4], y=p[5], z=p[6],
                                 autocontinue=1 if it.get("autoContinue", True) else 0))
    for i, w in enumerate(mf.items):
        if w.command == M.MAV_CMD_DO_JUMP:
            target = int(w.param1) if math.isfinite(w.param1) else -1
            if target not in jump_ids:
                raise _err(path, f"mission.items[{i}].params[0]",
                           f"DO_JUMP to doJumpId {w.param1:g}, which no item has")
            w.param1 = float(jump_ids[target])
    mf.fence = _plan_fence(doc.get("geoFence"), path)
    mf.rally = _plan_rally(doc.get("rallyPoints"), path)
    return mf


def _latlon(v: Any, path: str, where: str) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) >= 2):
        raise _err(path, where, "expected [lat, lon]")
    lat, lon = _num(v[0], path, where), _num(v[1], path, where)
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise _err(path, where, f"lat {lat} / lon {lon} out of range")
    return lat, lon


def _plan_fence(gf: Any, path: str) -> list[WireItem]:
    out: list[WireItem] = []
    if not isinstance(gf, dict):
        return out
    for i, poly in enumerate(gf.get("polygons") or []):
        where = f"geoFence.polygons[{i}]"
        pts = poly.get("polygon") if isinstance(poly, dict) else None
        if not isinstance(pts, list) or len(pts) < 3:
            raise _err(path, where, "a polygon needs at least 3 vertices")
        cmd = (M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if poly.get("inclusion", True)
               else M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
        for k, pt in enumerate(pts):
            lat, lon = _latlon(pt, path, f"{where}.polygon[{k}]")
            out.append(WireItem(M.MAV_FRAME_GLOBAL, cmd, float(len(pts)), x=lat, y=lon,
                                mission_type=FENCE))
    for i, c in enumerate(gf.get("circles") or []):
        where = f"geoFence.circles[{i}]"
        circ = c.get("circle") if isinstance(c, dict) else None
        if not isinstance(circ, dict):
            raise _err(path, where, "expected {circle: {center, radius}, inclusion}")
        lat, lon = _latlon(circ.get("center"), path, f"{where}.circle.center")
        r = _num(circ.get("radius"), path, f"{where}.circle.radius")
        cmd = (M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if c.get("inclusion", True)
               else M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)
        out.append(WireItem(M.MAV_FRAME_GLOBAL, cmd, r, x=lat, y=lon, mission_type=FENCE))
    return out


def _plan_rally(rp: Any, path: str) -> list[WireItem]:
    out: list[WireItem] = []
    if not isinstance(rp, dict):
        return out
    for i, pt in enumerate(rp.get("points") or []):
        where = f"rallyPoints.points[{i}]"
        lat, lon = _latlon(pt, path, where)
        alt = _num(pt[2], path, where) if len(pt) > 2 else 0.0
        out.append(WireItem(M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_RALLY_POINT,
                            x=lat, y=lon, z=alt, mission_type=RALLY))
    return out


def write_plan(mf: MissionFile) -> str:
    def nn(v: float) -> float | None:
        return None if math.isnan(v) else v

    items = []
    for i, w in enumerate(mf.items):
        p1 = w.param1 + 1 if w.command == M.MAV_CMD_DO_JUMP else w.param1
        items.append({"type": "SimpleItem", "command": w.command,
                      "frame": _FILE_FRAME.get(w.frame, w.frame),
                      "params": [nn(v) for v in (p1, w.param2, w.param3, w.param4, w.x, w.y, w.z)],
                      "autoContinue": bool(w.autocontinue), "doJumpId": i + 1})
    polygons: list[dict] = []
    circles: list[dict] = []
    k = 0
    while k < len(mf.fence):
        w = mf.fence[k]
        if w.command in (M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION):
            circles.append({"circle": {"center": [w.x, w.y], "radius": w.param1},
                            "inclusion": w.command == M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                            "version": 1})
            k += 1
            continue
        n = max(int(w.param1), 1)
        pts = mf.fence[k:k + n]
        polygons.append({"polygon": [[p.x, p.y] for p in pts], "version": 1,
                         "inclusion": w.command == M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION})
        k += n
    home = list(mf.home) if mf.home else [0.0, 0.0, 0.0]
    doc = {
        "fileType": "Plan", "version": 1, "groundStation": "coax-gcs",
        "mission": {"version": 2, "firmwareType": 0, "vehicleType": 3, "cruiseSpeed": 2,
                    "hoverSpeed": 2, "plannedHomePosition": home, "items": items},
        "geoFence": {"version": 2, "polygons": polygons, "circles": circles},
        "rallyPoints": {"version": 2, "points": [[w.x, w.y, w.z] for w in mf.rally]},
    }
    return json.dumps(doc, indent=4) + "\n"


# ------------------------------------------------------------------------------------- .waypoints
def parse_wpl(text: str, path: str = "<waypoints>") -> MissionFile:
    lines = text.splitlines()
    if not lines or not lines[0].strip().startswith("QGC WPL 110"):
        raise _err(path, "line 1", "expected the header 'QGC WPL 110'")
    rows: list[tuple[int, int, WireItem]] = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        f = line.split("\t") if "\t" in line else line.split()
        if len(f) != 12:
            raise _err(path, f"line {n}", f"expected 12 tab-separated fields (seq current frame "
                       f"command p1 p2 p3 p4 x y z autocontinue), got {len(f)}")
        try:
            seq, cur, frame, cmd = (int(v) for v in f[:4])
            vals = [float(v) for v in f[4:11]]
            auto = int(float(f[11]))
        except ValueError as e:
            raise _err(path, f"line {n}", f"not a number: {e}") from None
        if cmd not in M.enums["MAV_CMD"]:
            raise _err(path, f"line {n}", f"unknown MAV_CMD {cmd}")
        if seq != len(rows):
            raise _err(path, f"line {n}", f"sequence number {seq}, expected {len(rows)}")
        rows.append((n, seq, WireItem(frame, cmd, *vals[:4], x=vals[4], y=vals[5], z=vals[6],
                                      autocontinue=auto, current=cur)))
    mf = MissionFile()
    shift = 0
    if rows and rows[0][2].frame == M.MAV_FRAME_GLOBAL and rows[0][2].command == M.MAV_CMD_NAV_WAYPOINT:
        h = rows.pop(0)[2]
        mf.home = (h.x, h.y, h.z)
        shift = 1
    for n, _seq, w in rows:
        w.current = 0
        if w.command == M.MAV_CMD_DO_JUMP:
            t = int(w.param1) - shift
            if not 0 <= t < len(rows):
                raise _err(path, f"line {n}", f"DO_JUMP to item {w.param1:g}, which does not exist")
            w.param1 = float(t)
        mf.items.append(w)
    return mf


def write_wpl(mf: MissionFile) -> str:
    out = ["QGC WPL 110"]
    h = mf.home or (0.0, 0.0, 0.0)

    def fmt(v: float) -> str:
        return "nan" if math.isnan(v) else repr(float(v))

    out.append("\t".join(["0", "1", "0", "16", "0", "0", "0", "0", fmt(h[0]), fmt(h[1]),
                          fmt(h[2]), "1"]))
    for i, w in enumerate(mf.items, start=1):
        p1 = w.param1 + 1 if w.command == M.MAV_CMD_DO_JUMP else w.param1
        out.append("\t".join([str(i), "0", str(_FILE_FRAME.get(w.frame, w.frame)), str(w.command),
                              *(fmt(v) for v in (p1, w.param2, w.param3, w.param4, w.x, w.y, w.z)),
                              str(w.autocontinue)]))
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------------------------- YAML
_YAML_TYPES = ("takeoff", "waypoint", "loiter", "speed", "land", "rtl")


class _Item:
    """A YAML item mapping with key checks that name `items[i].key`."""

    def __init__(self, d: dict, path: str, where: str) -> None:
        self.d, self.path, self.where = d, path, where

    def num(self, key: str, default: float | None = None, lo: float = -math.inf,
            hi: float = math.inf) -> float:
        v = self.d.get(key, default)
        if v is None:
            if default is None and key in self.d:
                return NAN
            raise _err(self.path, f"{self.where}.{key}", "missing")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise _err(self.path, f"{self.where}.{key}", f"expected a finite number, got {v!r}")
        if not lo <= v <= hi:
            raise _err(self.path, f"{self.where}.{key}", f"{v:g} outside [{lo:g}, {hi:g}]")
        return float(v)

    def reject_unknown(self, allowed: set[str]) -> None:
        bad = sorted(set(self.d) - allowed)
        if bad:
            raise _err(self.path, f"{self.where}.{bad[0]}",
                       f"unknown key; allowed: {', '.join(sorted(allowed))}")


def _position(it: _Item) -> tuple[int, float, float]:
    """(frame, x, y) from north/east (local) or lat/lon (global)."""
    has_local = "north" in it.d or "east" in it.d
    has_global = "lat" in it.d or "lon" in it.d
    if has_local and has_global:
        raise _err(it.path, it.where, "give north/east or lat/lon, not both")
    if has_global:
        return (M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, it.num("lat", lo=-90, hi=90),
                it.num("lon", lo=-180, hi=180))
    return M.MAV_FRAME_LOCAL_NED, it.num("north", 0.0, -1e4, 1e4), it.num("east", 0.0, -1e4, 1e4)


def _z(frame: int, alt: float) -> float:
    """LOCAL_NED z is metres down; the global relative frame's z is metres up."""
    return -alt if frame == M.MAV_FRAME_LOCAL_NED else alt


def parse_yaml(text: str, path: str = "<yaml>") -> MissionFile:
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "YAML"
        raise MissionFileError(f"{path}: {where}: not valid YAML: "
                               f"{getattr(e, 'problem', None) or e}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("items"), list):
        raise _err(path, "items", "missing: the file must be a mapping with an 'items' list")
    unknown = sorted(set(doc) - {"items", "name", "description", "home"})
    if unknown:
        raise _err(path, unknown[0], "unknown key; allowed: items, name, description, home")
    mf = MissionFile()
    if doc.get("home") is not None:
        h = doc["home"]
        if not (isinstance(h, list) and len(h) == 3):
            raise _err(path, "home", "expected [lat, lon, alt]")
        mf.home = tuple(_num(v, path, "home") for v in h)  # type: ignore[assignment]
    last_alt: float | None = None
    for i, raw in enumerate(doc["items"]):
        where = f"items[{i}]"
        if not isinstance(raw, dict) or "type" not in raw:
            raise _err(path, where, "each item must be a mapping with a 'type'")
        typ = raw["type"]
        it = _Item(raw, path, where)
        if typ not in _YAML_TYPES:
            raise _err(path, f"{where}.type", f"{typ!r} is not one of {', '.join(_YAML_TYPES)}")
        if typ == "takeoff":
            it.reject_unknown({"type", "alt", "yaw"})
            yaw = it.num("yaw", lo=-360, hi=360) if "yaw" in raw else NAN
            last_alt = it.num("alt", lo=0.1, hi=120)
            mf.items.append(WireItem(M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF,
                                     param4=yaw, x=0.0, y=0.0, z=last_alt))
        elif typ == "waypoint":
            it.reject_unknown({"type", "north", "east", "lat", "lon", "alt", "hold", "radius", "yaw"})
            frame, x, y = _position(it)
            alt = last_alt = it.num("alt", lo=0.1, hi=120)
            yaw = it.num("yaw", lo=-360, hi=360) if "yaw" in raw else NAN
            mf.items.append(WireItem(frame, M.MAV_CMD_NAV_WAYPOINT,
                                     it.num("hold", 0.0, 0.0, 3600), it.num("radius", 0.0, 0.0, 100),
                                     0.0, yaw, x=x, y=y, z=_z(frame, alt)))
        elif typ == "loiter":
            it.reject_unknown({"type", "time", "north", "east", "lat", "lon", "alt"})
            if any(k in raw for k in ("north", "east", "lat", "lon")):
                frame, x, y = _position(it)
                alt = it.num("alt", lo=0.1, hi=120)
                z = _z(frame, alt)
            else:  # here: lat/lon 0/0 = where it is, at `alt` or the last item's altitude
                frame, x, y = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0.0, 0.0
                z = it.num("alt", last_alt if last_alt is not None else None, 0.1, 120)
            mf.items.append(WireItem(frame, M.MAV_CMD_NAV_LOITER_TIME,
                                     it.num("time", lo=0.0, hi=3600), x=x, y=y, z=z))
        elif typ == "speed":
            it.reject_unknown({"type", "value"})
            mf.items.append(WireItem(M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 1.0,
                                     it.num("value", lo=0.05, hi=20), -1.0))
        elif typ == "land":
            it.reject_unknown({"type", "north", "east", "lat", "lon"})
            mf.items.append(WireItem(M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_LAND,
                                     param4=NAN, z=0.0))
        else:
            it.reject_unknown({"type"})
            mf.items.append(WireItem(M.MAV_FRAME_MISSION, M.MAV_CMD_NAV_RETURN_TO_LAUNCH))
    return mf


def write_yaml(mf: MissionFile) -> str:
    """Our YAML when every item maps onto it; otherwise a raw list of MISSION_ITEM_INT fields."""
    items: list[dict] = []
    for w in mf.items:
        items.append(_to_yaml_item(w))
    doc: dict[str, Any] = {"items": items}
    if mf.home:
        doc["home"] = list(mf.home)
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def _to_yaml_item(w: WireItem) -> dict:
    c = w.command
    local = w.frame == M.MAV_FRAME_LOCAL_NED
    rel = w.frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
    if c == M.MAV_CMD_NAV_TAKEOFF and (rel or local):
        d: dict[str, Any] = {"type": "takeoff", "alt": abs(w.z)}
        if math.isfinite(w.param4):
            d["yaw"] = w.param4
        return d
    if c == M.MAV_CMD_NAV_WAYPOINT and (rel or local):
        d = {"type": "waypoint"}
        d.update({"north": w.x, "east": w.y} if local else {"lat": w.x, "lon": w.y})
        d["alt"] = -w.z if local else w.z
        if w.param1:
            d["hold"] = w.param1
        if w.param2:
            d["radius"] = w.param2
        if math.isfinite(w.param4):
            d["yaw"] = w.param4
        return d
    if c == M.MAV_CMD_NAV_LOITER_TIME and (rel or local) and (w.x, w.y) == (0.0, 0.0):
        return {"type": "loiter", "time": w.param1}
    if c == M.MAV_CMD_DO_CHANGE_SPEED:
        return {"type": "speed", "value": w.param2}
    if c == M.MAV_CMD_NAV_LAND:
        return {"type": "land"}
    if c == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return {"type": "rtl"}
    raise MissionFileError(f"item {c} (frame {w.frame}) has no YAML form; save as .plan or "
                           ".waypoints")


def save(mf: MissionFile, path: str) -> None:
    ext = os.path.splitext(path)[1].lower()
    if ext == ".plan":
        text = write_plan(mf)
    elif ext == ".waypoints":
        text = write_wpl(mf)
    elif ext in (".yaml", ".yml"):
        text = write_yaml(mf)
    else:
        raise MissionFileError(f"{path}: unknown mission file type {ext or '(none)'!r}; "
                               f"expected one of {', '.join(FORMATS)}")
    tmp = path + ".tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as e:
        raise MissionFileError(f"{path}: cannot write: {e.strerror}") from None


def is_global(w: WireItem) -> bool:
    return w.frame in GLOBAL_FRAMES


def to_global(mf: MissionFile, home: tuple[float, float, float]) -> MissionFile:
    """The same mission with every local (LOCAL_NED) item placed around `home` (lat, lon, alt
    AMSL) in GLOBAL_RELATIVE_ALT_INT: what QGroundControl and Mission Planner can display."""
    from simlink.geo import GeoOrigin

    org = GeoOrigin(*home)
    out = MissionFile(fence=list(mf.fence), rally=list(mf.rally), home=home, path=mf.path)
    for w in mf.items:
        if w.frame == M.MAV_FRAME_LOCAL_NED:
            lat, lon, _ = org.ned_to_global(w.x, w.y, 0.0)
            w = WireItem(M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, w.command, w.param1, w.param2,
                         w.param3, w.param4, lat, lon, -w.z, w.autocontinue, 0, w.mission_type)
        out.items.append(w)
    return out
