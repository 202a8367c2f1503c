"""What every `coax-gcs` command shares: the one-line error, output helpers, the connection."""

from __future__ import annotations

import argparse
import json
import math
from typing import NoReturn

from gcs_tools.client import GcsError, VehicleClient

PROG = "coax-gcs"


class CliError(RuntimeError):
    """A failure to report as one line."""


class OneLineParser(argparse.ArgumentParser):
    """An argparse parser whose usage errors are one line, as every other error of the CLI
    (argparse prints the whole usage first: 6 to 15 lines); exit code 2 as argparse's."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def fmt3(v, unit: str = "", nd: int = 2) -> str:
    if v is None:
        return "—"
    return "(" + ", ".join("nan" if math.isnan(x) else f"{x:+.{nd}f}" for x in v) + f"){unit}"


def print_json(obj) -> None:
    def clean(o):
        if isinstance(o, float) and not math.isfinite(o):
            return None
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        return o

    print(json.dumps(clean(obj), indent=2))


def open_client(a: argparse.Namespace) -> VehicleClient:
    key = None
    if getattr(a, "signing_key", None):
        from simlink.signing import SigningError, load_key_file, sign_client

        try:
            key = load_key_file(a.signing_key)
        except SigningError as e:
            raise GcsError(str(e)) from None
    c = VehicleClient(a.connect, a.sysid, timeout=a.timeout)
    if key is not None:
        sign_client(c.mav, key)  # MAVLink 2 signing of everything we send
    c.connect()
    return c
