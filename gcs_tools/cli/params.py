"""`param {list,get,set,save,load}` and the QGC / MAVProxy parameter files."""

from __future__ import annotations

import math
import os

from gcs_tools.cli.common import CliError, open_client, print_json
from gcs_tools.client import GcsError
from gcs_tools.client import M as MAV


def read_param_file(path: str) -> list[tuple[int, str, float]]:
    """QGC (``sysid compid NAME VALUE TYPE``, tab-separated) or MAVProxy (``NAME VALUE``) lines."""
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except OSError as e:
        raise CliError(f"{path}: cannot read: {e.strerror}") from None
    out = []
    for n, line in enumerate(lines, start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        f = s.split("\t") if "\t" in s else s.replace(",", " ").split()
        if len(f) == 5:
            name, val = f[2], f[3]
        elif len(f) == 2:
            name, val = f
        else:
            raise CliError(f"{path}: line {n}: expected 'NAME VALUE' (MAVProxy) or "
                           "'SYSID COMPID NAME VALUE TYPE' (QGroundControl)")
        try:
            v = float(val)
        except ValueError:
            raise CliError(f"{path}: line {n}: {name}: value {val!r} is not a number") from None
        if not math.isfinite(v):
            raise CliError(f"{path}: line {n}: {name}: value {val!r} is not finite")
        out.append((n, name.strip().upper(), v))
    if not out:
        raise CliError(f"{path}: no parameters in the file")
    return out


def write_param_file(path: str, params: dict[str, float], fmt: str, sysid: int) -> None:
    if fmt == "qgc":
        text = [f"# Onboard parameters for Vehicle {sysid}", "#",
                "# # Vehicle-Id Component-Id Name Value Type"]
        text += [f"{sysid}\t1\t{k}\t{v!r}\t{MAV.MAV_PARAM_TYPE_REAL32}" for k, v in params.items()]
    else:
        text = [f"{k:<16} {v!r}" for k, v in params.items()]
    tmp = path + ".tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write("\n".join(text) + "\n")
        os.replace(tmp, path)
    except OSError as e:
        raise CliError(f"{path}: cannot write: {e.strerror}") from None


def cmd_param(a) -> int:
    if a.action == "load":
        if not a.name:
            raise CliError("param load needs a FILE")
        entries = read_param_file(a.name)  # a bad file fails before connecting
    with open_client(a) as c:
        if a.action == "list":
            ps = c.param_list()
            if a.name:
                pat = a.name.upper()
                ps = {k: v for k, v in ps.items() if pat in k}
            if a.json:
                print_json(ps)
            else:
                for k, v in ps.items():
                    print(f"{k:<16} {v:.9g}")
        elif a.action == "get":
            if not a.name:
                raise CliError("param get needs a NAME")
            v = c.param_get(a.name)
            if a.json:
                print_json({a.name.upper(): v})
            else:
                print(f"{a.name.upper()} = {v:.9g}")
        elif a.action == "set":
            if not a.name or a.value is None:
                raise CliError("param set needs NAME VALUE")
            try:
                val = float(a.value)
            except ValueError:
                raise CliError(f"param set {a.name}: {a.value!r} is not a number") from None
            got = c.param_set(a.name, val)
            print(f"{a.name.upper()} = {got:.9g}")
        elif a.action == "save":
            if not a.name:
                raise CliError("param save needs a FILE")
            ps = c.param_list()
            write_param_file(a.name, ps, a.format, c.sysid)
            print(f"saved {len(ps)} parameters to {a.name} ({a.format} format)")
        elif a.action == "load":
            known = c.param_list()
            changed = 0
            for n, name, v in entries:
                if name not in known:
                    raise CliError(f"{a.name}: line {n}: {name}: no such parameter on the vehicle")
                if abs(known[name] - v) <= 1e-6 * max(1.0, abs(v)):
                    continue
                try:
                    c.param_set(name, v)
                except GcsError as e:
                    raise CliError(f"{a.name}: line {n}: {e}") from None
                changed += 1
            print(f"loaded {len(entries)} parameters from {a.name} ({changed} changed)")
    return 0
