"""A UDP echo target for the relay tests."""

from __future__ import annotations

import socket
import threading


class Echo:
    """A UDP target that answers every datagram with b"re:" + datagram and records arrivals."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.got: list[bytes] = []
        self.sources: set = set()
        self._stop = False
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    @property
    def addr(self):
        return self.sock.getsockname()

    def _run(self) -> None:
        while not self._stop:
            try:
                data, a = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            except OSError:
                return
            self.got.append(data)
            self.sources.add(a)
            self.sock.sendto(b"re:" + data, a)

    def close(self) -> None:
        self._stop = True
        self._t.join(2)
        self.sock.close()
