"""`coax-gcs relay` as a process: it relays UDP both ways and prints its counters on Ctrl-C
(the relay itself is tested in-process in tests/mavlink/test_lossy_relay.py)."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys

from support.udp_echo import Echo


def _ctrl_c_as_in_a_terminal() -> None:
    """In the child before exec: SIGINT at its default and unblocked, as a terminal gives it (a
    child inherits an ignored or blocked signal from the test process: seen in the full suite,
    where the relay never saw its Ctrl-C, while it passes alone)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_coax_gcs_relay_subcommand_runs_and_reports(tmp_path):
    """`coax-gcs relay` (the same code as `python -m gcs_tools.lossy_relay`): relays, then
    prints its counters on Ctrl-C."""
    echo = Echo()
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    p = subprocess.Popen([sys.executable, "-m", "gcs_tools.cli", "relay", "--listen",
                          f"127.0.0.1:{port}", "--target", f"127.0.0.1:{echo.addr[1]}",
                          "--loss", "0", "--stats-every", "0"], stdout=subprocess.PIPE, text=True,
                         preexec_fn=_ctrl_c_as_in_a_terminal)
    try:
        assert "relay 127.0.0.1" in p.stdout.readline()
        c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        c.settimeout(2)
        c.sendto(b"hello", ("127.0.0.1", port))
        assert c.recvfrom(100)[0] == b"re:hello"
        c.close()
        p.send_signal(signal.SIGINT)
        out = p.communicate(timeout=30)[0]  # a cap that fails clearly, not a deadline
        assert "up: 1 in, 0 dropped" in out and p.returncode == 0
    finally:
        if p.poll() is None:
            p.kill()
        echo.close()
