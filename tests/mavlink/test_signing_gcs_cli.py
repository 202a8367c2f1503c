"""coax-gcs --signing-key: the CLI signs what it sends, so a signing vehicle obeys it; without the
key the same command is refused with the vehicle's reason."""

from __future__ import annotations

import hashlib
import time

from support.mavlink_harness import Vehicle

from gcs_tools.cli import main

KEY = hashlib.sha256(b"cli key").digest()


def test_coax_gcs_signing_key_arms_a_signing_vehicle(tmp_path, capsys):
    keyfile = tmp_path / "gcs.key"
    keyfile.write_text(KEY.hex() + "\n")
    v = Vehicle(tmp_path, [None], signing_key=KEY).start()
    url = f"udpout:127.0.0.1:{v.ports[0]}"
    try:
        with v.lock:
            v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
        assert main(["--connect", url, "--timeout", "5", "arm"]) != 0
        err = capsys.readouterr().err
        assert "DENIED" in err or "denied" in err.lower()
        assert not v.parts.core.armed
        assert main(["--connect", url, "--timeout", "5", "--signing-key", str(keyfile), "arm"]) == 0
        end = time.monotonic() + 2
        while not v.parts.core.armed and time.monotonic() < end:
            time.sleep(0.02)
        assert v.parts.core.armed
        assert v.services.signing.stats.signed_ok > 0
        assert main(["--connect", url, "--signing-key", str(tmp_path / "none"), "status"]) != 0
        assert "none" in capsys.readouterr().err
    finally:
        v.stop()
