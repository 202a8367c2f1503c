"""What one streamed MAVLink message costs to send: packing (pymavlink's `pack` against
`autopilot.mavlink.links.frame_v2`, the same bytes) and the `sendto` system call (to a bound
socket and to a closed port, as a GCS link with nobody listening), by CPU time (thread_time),
medians of alternated rounds. docs/benchmarks.md, "Ten vehicles at real time".

    python bench/gcs_send.py --rounds 7
"""

from __future__ import annotations

import argparse
import socket
import statistics
import time

from pymavlink.dialects.v20 import development as M

from autopilot.mavlink.links import frame_v2


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rounds", type=int, default=7)
    p.add_argument("--n", type=int, default=2000)
    a = p.parse_args()
    mav = M.MAVLink(None, 1, 1)
    msgs = [M.MAVLink_attitude_message(1234, 0.1, -0.2, 0.3, 0.01, 0.0, 0.02),
            M.MAVLink_global_position_int_message(1, 473977420, 85455940, 488000, 2000, 1, 2, 3, 9000),
            M.MAVLink_debug_vect_message(b"DELTA1", 1234, 0.1, 0.2, 0.3),
            M.MAVLink_highres_imu_message(1, 0.1, 0.2, -9.8, 0.01, 0.02, 0.03, 0.2, 0.0, 0.4,
                                          1013.0, 0.0, 0.0, 20.0, 0x1FFF, 0)]
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.bind(("127.0.0.1", 0))
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    rx.setblocking(False)
    gone = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gone.bind(("127.0.0.1", 0))
    closed = gone.getsockname()
    gone.close()
    frame = frame_v2(msgs[0], 0, 1, 1)

    def pack_pymavlink() -> None:
        for m in msgs:
            m.pack(mav)

    def pack_frame_v2() -> None:
        for m in msgs:
            frame_v2(m, 0, 1, 1)

    def send(addr):
        def f() -> None:
            for _ in range(4):
                try:
                    tx.sendto(frame, addr)
                except OSError:
                    pass
        return f

    cases = {"pack: pymavlink": pack_pymavlink, "pack: frame_v2": pack_frame_v2,
             "sendto: a bound socket": send(rx.getsockname()), "sendto: a closed port": send(closed)}
    got: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(a.rounds):
        for name, f in cases.items():
            t = time.thread_time()
            for _ in range(a.n):
                f()
            got[name].append((time.thread_time() - t) / (4 * a.n) * 1e6)
            while True:  # drain what the bound socket received
                try:
                    rx.recv(65535)
                except BlockingIOError:
                    break
    import os
    print(f"µs of CPU per message, medians of {a.rounds} rounds (load {os.getloadavg()[0]:.1f}):")
    med = {k: statistics.median(v) for k, v in got.items()}
    for k, v in med.items():
        print(f"  {v:7.2f}  {k}")
    print(f"  frame_v2 / pymavlink: {med['pack: frame_v2'] / med['pack: pymavlink']:.2f}")


if __name__ == "__main__":
    main()
