"""Where a signing key may come from (docs/safety.md#where-a-signing-key-may-come-from): while
signing is off, an unsigned SETUP_SIGNING is taken only on a link marked trusted; from another
link it is refused, counted and said, and nothing is stored; once signing is on (here from
``--signing-key``), only a signed SETUP_SIGNING changes the key, on any link."""

from __future__ import annotations

import hashlib

from support.mavlink_harness import GcsClient, M, Vehicle

from autopilot.mavlink.signing import now_timestamp, sign_client
from autopilot.mavlink.wiring import trusted_link_names

KEY = hashlib.sha256(b"operator key").digest()
STRANGER_KEY = hashlib.sha256(b"stranger key").digest()
ARM = M.MAV_CMD_COMPONENT_ARM_DISARM


def two_links(tmp_path, **kw):
    """Link gcs0 (trusted, the operator) and gcs1 (untrusted, anyone on the network)."""
    op, stranger = GcsClient(), GcsClient(sysid=77, compid=0)
    v = Vehicle(tmp_path, [op.addr, None], signing_file=tmp_path / "signing.json",
                signing_trusted=("gcs0",), **kw).start()
    op.vehicle = ("127.0.0.1", v.ports[0])
    stranger.vehicle = ("127.0.0.1", v.ports[1])
    assert op.recv("HEARTBEAT", 5) is not None
    stranger.heartbeat()  # the untrusted link learns the stranger as a peer
    assert stranger.recv("HEARTBEAT", 5) is not None
    return v, op, stranger


def setup_signing(c: GcsClient, key: bytes) -> None:
    c.send(M.MAVLink_setup_signing_message(1, 1, key, now_timestamp()))


def test_untrusted_setup_signing_refused_trusted_taken(tmp_path):
    v, op, stranger = two_links(tmp_path)
    st = v.services.signing
    try:
        mark = stranger.mark()
        for _ in range(3):
            setup_signing(stranger, STRANGER_KEY)
        text = stranger.recv_text(lambda t: "SETUP_SIGNING" in t and "refused" in t, 3, since=mark)
        assert text is not None and "77/0" in text and "untrusted" in text
        stranger.collect("HEARTBEAT", 0.3)
        assert st.stats.setup_refused == 3 and st.stats.keys_set == 0
        assert not st.enabled and not (tmp_path / "signing.json").exists()
        # the next unsigned arm is not denied for signing: nothing was locked
        ack = op.command_long(ARM, 0, timeout=2)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED

        setup_signing(op, KEY)  # the same message on the trusted link
        assert op.recv_text(lambda t: "signing on" in t, 3) is not None
        assert st.enabled and st.key == KEY and (tmp_path / "signing.json").exists()
        # with signing on, the stranger's unsigned SETUP_SIGNING is refused as unsigned
        refused0 = st.stats.refused
        setup_signing(stranger, STRANGER_KEY)
        stranger.collect("HEARTBEAT", 0.3)
        assert st.key == KEY and st.stats.refused == refused0 + 1
    finally:
        op.close()
        stranger.close()
        v.stop()


def test_with_a_key_file_only_a_signed_setup_changes_it_on_any_link(tmp_path):
    v, op, stranger = two_links(tmp_path, signing_key=KEY)
    st = v.services.signing
    try:
        assert st.enabled and st.key == KEY
        setup_signing(op, STRANGER_KEY)  # unsigned, even on the trusted link: refused
        op.collect("HEARTBEAT", 0.3)
        assert st.key == KEY and st.stats.refused >= 1
        sign_client(stranger.mav, KEY)  # a key holder on the untrusted link
        stranger.heartbeat()
        new = hashlib.sha256(b"rotated").digest()
        setup_signing(stranger, new)
        assert stranger.recv_text(lambda t: "signing on" in t, 3) is not None
        assert st.key == new and st.stats.setup_refused == 0
    finally:
        op.close()
        stranger.close()
        v.stop()


def test_signing_trusted_names():
    names = ["autopilot GCS link", "autopilot API link", "udpin:127.0.0.1:14600"]
    assert trusted_link_names(["gcs", "udpin:127.0.0.1:14600"], names) == [
        "autopilot GCS link", "udpin:127.0.0.1:14600"]
    assert trusted_link_names([], names) == []


def test_autopilot_cli_rejects_an_unknown_trusted_link(tmp_path, capsys):
    from autopilot.app import main

    assert main(["--no-logs", "--state-dir", str(tmp_path), "--signing-trusted", "radio",
                 "--instance", "38"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--signing-trusted 'radio'" in err[0] and "not a link" in err[0]
