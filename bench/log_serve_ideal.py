"""A reference vehicle for the log download bench: the fastest a server can answer MAVSDK.

Why: MAVSDK's log_files asks for 128 chunks, waits for them, then asks again, so its rate is
one request per round trip, and most of that round trip is MAVSDK's own (its parse of every
frame) and the machine's scheduling. This process does nothing but answer: a select loop, the
file in memory, each LOG_REQUEST_DATA answered at once with the link codec's frames (12 to a
datagram, as the autopilot sends them), a HEARTBEAT every 0.5 s, no telemetry. Its rate, in
the same run as the autopilot's, is the ceiling the autopilot is measured against
(`bench/log_download.py --ideal`, docs/logs.md).

    python bench/log_serve_ideal.py FILE PORT [SYSID]     # sends to 127.0.0.1:PORT
"""

from __future__ import annotations

import select
import socket
import struct
import sys
import time

from pymavlink.dialects.v20 import development as M

from simlink.codec import FrameCodec

CHUNK = 90
FRAMES_PER_DATAGRAM = 12
_ROW = struct.Struct("<IHB90s")


def serve(data: bytes, peer: tuple[str, int], sysid: int) -> None:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    mav = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
    codec = FrameCodec(M.MAVLink_log_data_message, sysid, 1)
    codec.packer = _ROW
    beat = 0.0
    while True:
        now = time.monotonic()
        if now - beat > 0.5:
            sock.sendto(M.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3).pack(mav), peer)
            beat = now
        if not select.select([sock], [], [], 0.1)[0]:
            continue
        for m in mav.parse_buffer(sock.recv(65535)) or []:
            kind = m.get_type()
            if kind == "LOG_REQUEST_LIST":
                sock.sendto(M.MAVLink_log_entry_message(1, 1, 1, 0, len(data)).pack(mav), peer)
            elif kind == "LOG_REQUEST_DATA" and m.id == 1:
                frames = []
                for ofs in range(m.ofs, min(m.ofs + m.count, len(data)), CHUNK):
                    part = data[ofs:ofs + CHUNK]
                    codec.seq = mav.seq
                    frames.append(codec.pack(ofs, 1, len(part), part))
                    mav.seq = codec.seq
                for i in range(0, len(frames), FRAMES_PER_DATAGRAM):
                    sock.sendto(b"".join(frames[i:i + FRAMES_PER_DATAGRAM]), peer)


if __name__ == "__main__":
    serve(open(sys.argv[1], "rb").read(), ("127.0.0.1", int(sys.argv[2])),
          int(sys.argv[3]) if len(sys.argv) > 3 else 77)
