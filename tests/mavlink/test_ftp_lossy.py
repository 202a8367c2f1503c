"""MAVLink FTP through the seeded lossy relay (gcs_tools/lossy_relay.py) at 20 % loss both
ways, with duplicates, reordering and jitter: the metadata files and a 30 kB file arrive whole,
by burst read and by ReadFile, the client resending what got no answer."""

from __future__ import annotations

import lzma
import random

from support.ftp_client import FtpClient
from support.mavlink_harness import GcsClient, Vehicle

from autopilot.mavlink import Endpoint
from autopilot.mavlink.ftp_files import ServedRoot
from autopilot.mavlink.metadata import crc32_mavlink
from gcs_tools.lossy_relay import Impairment, LossyRelay

LOSSY = Impairment(loss=0.2, dup=0.03, reorder=0.05, delay_s=0.002, jitter_s=0.004)


def test_ftp_delivers_whole_files_through_20pct_loss(tmp_path):
    served = tmp_path / "served"
    served.mkdir()
    blob = random.Random(3).randbytes(30_000)
    (served / "blob.bin").write_bytes(blob)
    c = GcsClient()
    v = Vehicle(tmp_path, [], extra=[Endpoint("lossy", ("127.0.0.1", 0), None)],
                ftp_roots=[ServedRoot("files", served)], metadata_dir=tmp_path / "meta")
    relay = LossyRelay(("127.0.0.1", v.ports[0]), LOSSY, seed=19, listen=("127.0.0.1", 0)).start()
    c.vehicle = relay.address
    v.start()
    try:
        c.heartbeat()
        f = FtpClient(c, timeout=0.25, retries=60)
        meta = v.services.metadata
        assert f.read("/metadata/general.json") == meta.general
        packed = f.read("/metadata/parameters.json.xz")
        assert packed == (tmp_path / "meta" / "parameters.json.xz").read_bytes()
        assert crc32_mavlink(lzma.decompress(packed)) == meta.parameters_crc
        assert f.read("/files/blob.bin") == blob
        assert f.read("/metadata/general.json", burst=False) == meta.general  # ReadFile only
        assert f.list("/files") == ["Fblob.bin\t30000"]
        down, up = relay.stats["down"], relay.stats["up"]
        assert down.dropped > 20 and up.dropped + down.dropped > 30, (down, up)
        assert f.retransmissions > 0
        print(f"through 20 % loss: {down.dropped} answers and {up.dropped} requests dropped, "
              f"{f.retransmissions} requests resent, "
              f"{v.services.ftp.stats.retransmissions} answered from the cache")
    finally:
        relay.close()
        c.close()
        v.stop()
