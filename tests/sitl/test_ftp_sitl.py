"""MAVProxy's ``ftp`` module (non-interactive) against ``coax-sitl`` over UDP: ``ftp list`` of
the root and of the metadata folder, ``ftp get`` of the general and the parameter metadata
files, byte for byte equal to the files the vehicle holds (docs/mavlink.md#ftp)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from support.sitl_support import Proc, gcs_port_args, pick_instance, sitl_endpoints, stop_all


def start_sitl(tmp: Path, n: int) -> Proc:
    """coax-sitl at real time, its state (./coax-state: the metadata files) and logs in `tmp`."""
    p = Proc(["-m", "sitl_tools.sitl", "--speed", "1.0", "--instance", str(n), *gcs_port_args(n),
              "--log-dir", str(tmp / "logs")], str(tmp / "sitl.log"), cwd=str(tmp))
    p.wait_text("GCS link", 30)
    return p


def test_mavproxy_ftp_list_and_get_the_metadata(tmp_path):
    exe = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))
    if not os.path.exists(exe):
        pytest.skip("MAVProxy not installed")
    n = pick_instance(66)
    ep = sitl_endpoints(n)
    held = tmp_path / "coax-state" / f"metadata-{ep.sysid}"
    got = {name: tmp_path / f"got-{name}" for name in ("general.json", "parameters.json.xz")}
    sitl = start_sitl(tmp_path, n)
    mp = None
    try:
        mp = subprocess.Popen(
            [sys.executable, exe, f"--master=udpin:0.0.0.0:{ep.gcs_remote}",
             f"--target-system={ep.sysid}", "--target-component=1",
             f"--state-basedir={tmp_path / 'mp'}", "--default-modules=ftp"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={**os.environ, "HOME": str(tmp_path)}, cwd=str(tmp_path))
        lines: list[str] = []

        def read() -> None:
            for line in iter(mp.stdout.readline, ""):
                lines.append(line)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()

        def wait_out(needle: str, timeout: float, since: int = 0) -> bool:
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                if any(needle in ln for ln in lines[since:]):
                    return True
                time.sleep(0.2)
            return False

        # udpin: MAVProxy can send only once it has heard the vehicle
        assert wait_out(f"Detected vehicle {ep.sysid}:1", 30), "".join(lines)[-3000:]
        for cmd in ["ftp list /", "ftp list /metadata"] + [
                f"ftp get /metadata/{name} {path}" for name, path in got.items()]:
            since = len(lines)
            mp.stdin.write(cmd + "\n")
            mp.stdin.flush()
            done = "Total size" if cmd.startswith("ftp list") else f"to {cmd.split()[-1]}"
            assert wait_out(done, 60, since), "".join(lines)[-3000:]
        mp.stdin.close()
        try:
            mp.wait(timeout=10)
        except subprocess.TimeoutExpired:
            mp.kill()
        reader.join(5)
        out = "".join(lines)
        for name, path in got.items():
            assert path.exists(), out[-3000:]
            assert path.read_bytes() == (held / name).read_bytes(), name  # byte for byte
        assert " D metadata" in out, out[-3000:]
        for name in got:
            size = (held / name).stat().st_size
            assert f"   {name}\t{size}" in out, out[-3000:]
            assert f"Wrote {size} bytes to {got[name]}" in out, out[-3000:]
    finally:
        if mp is not None and mp.poll() is None:
            mp.kill()
        stop_all(sitl)
