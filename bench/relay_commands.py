"""Commands through `coax-gcs relay` at 20 % loss each way: how many fail, and whether a retried
command acts twice.

Setup: ``coax-sitl`` (its own instance, real time) and ``coax-gcs relay --instance N --loss 0.2``
as processes, in front of the vehicle's GCS link; one ground station (gcs_tools.client, the
library under coax-gcs) sends --count commands through the relay, arm and disarm in turn
(COM_DISARM_PRFLT = -1 first: the vehicle stays armed on the ground between them). A command
fails when its client call raises (no ACK after the retries, or the vehicle refused it). Acting
once: the autopilot's own log line ``commander: Armed`` is counted and must be --count / 2 (a
retry whose first copy the vehicle took finds it armed and is answered without arming again).
The relay's counters (its exit line) give the loss it really applied.

    python bench/relay_commands.py [--count 1000] [--instance 130] [--seed 7]
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time

from gcs_tools.client import VehicleClient
from simlink.ports import endpoints

PY = sys.executable
TEST_GCS_PORT = 24550  # the GCS link's remote, off PX4's map (as the SITL tests do)


def free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--instance", type=int, default=130)
    ap.add_argument("--loss", type=float, default=0.2)
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args(argv)
    n = a.instance
    ep = endpoints(n)
    d = tempfile.mkdtemp(prefix="relay_commands_")
    sitl_log = open(os.path.join(d, "sitl.log"), "wb")
    sitl = subprocess.Popen([PY, "-m", "sitl_tools.sitl", "--instance", str(n), "--gcs-port",
                             str(TEST_GCS_PORT + n), "--log-level", "INFO", "--log-dir",
                             os.path.join(d, "logs")], stdout=sitl_log, stderr=subprocess.STDOUT,
                            cwd=d)
    listen = free_port()
    relay = subprocess.Popen([PY, "-m", "gcs_tools.cli", "--instance", str(n), "relay", "--listen",
                              f"127.0.0.1:{listen}", "--loss", str(a.loss), "--seed", str(a.seed),
                              "--stats-every", "0"], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, cwd=d)
    failed: list[str] = []
    t0 = time.monotonic()
    try:
        with VehicleClient(f"udpout:127.0.0.1:{listen}", ep.sysid, timeout=10) as c:
            c.connect(90.0)
            c.wait_ready_to_arm(90.0)
            c.param_set("COM_DISARM_PRFLT", -1.0)
            t0 = time.monotonic()
            for i in range(a.count):
                try:
                    (c.arm if i % 2 == 0 else c.disarm)()
                except Exception as e:  # noqa: BLE001 - every failure is counted and said
                    failed.append(f"command {i}: {e}")
            wall = time.monotonic() - t0
    finally:
        relay.send_signal(signal.SIGINT)
        out = relay.communicate(timeout=10)[0]
        sitl.send_signal(signal.SIGINT)
        try:
            sitl.wait(15)
        except subprocess.TimeoutExpired:
            sitl.kill()
        sitl_log.close()
    log = open(os.path.join(d, "sitl.log"), encoding="utf-8", errors="replace").read()
    arms = len(re.findall(r"commander: Armed$", log, re.M))
    drops = re.findall(r"(up|down): (\d+) in, (\d+) dropped", out)
    print(f"{a.count} commands through coax-gcs relay at {a.loss:.0%} loss each way: "
          f"{len(failed)} failed; the vehicle armed {arms} times for {(a.count + 1) // 2} arm "
          f"commands; {wall:.0f} s wall ({1e3 * wall / a.count:.0f} ms a command)")
    for way, rx, dropped in drops:
        print(f"  relay {way}: {dropped} of {rx} datagrams dropped ({int(dropped) / max(1, int(rx)):.1%})")
    for f in failed[:10]:
        print("  " + f)
    return 0 if not failed and arms == (a.count + 1) // 2 else 1


if __name__ == "__main__":
    sys.exit(main())
