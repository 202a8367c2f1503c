"""vehicle_sim.peer_gate: the simulator serves one autopilot; strangers wait until it is gone."""

from __future__ import annotations

import pytest

from vehicle_sim.peer_gate import MAX_NAMED, PeerGate, Verdict

AP = ("127.0.0.1", 40000)
EVIL = ("127.0.0.1", 40001)


def test_first_speaker_is_served_and_a_stranger_is_ignored_while_it_speaks():
    g = PeerGate(gone_after_s=2.0)
    assert g.admit(AP, 0.0) is Verdict.FIRST
    for k in range(100):
        assert g.admit(EVIL, 0.01 * k) is Verdict.STRANGER
        assert g.admit(AP, 0.01 * k) is Verdict.PEER
    assert g.peer == AP and g.ignored == 100


def test_a_silent_peer_is_gone_after_the_timeout_and_the_next_speaker_takes_over():
    g = PeerGate(gone_after_s=2.0)
    g.admit(AP, 0.0)
    assert g.admit(EVIL, 1.99) is Verdict.STRANGER
    assert g.admit(EVIL, 2.0) is Verdict.TAKEOVER
    assert g.peer == EVIL
    assert g.admit(AP, 2.1) is Verdict.STRANGER  # now the old one waits


def test_any_datagram_from_the_peer_keeps_it_alive():
    g = PeerGate(gone_after_s=1.0)
    g.admit(AP, 0.0)
    g.heard(AP, 0.9)
    g.heard(EVIL, 1.5)  # a stranger's datagram does not
    assert g.admit(EVIL, 1.8) is Verdict.STRANGER


def test_strangers_are_named_once_and_summed_up_at_most_every_summary_period():
    g = PeerGate(gone_after_s=2.0, summary_s=10.0)
    g.admit(AP, 0.0)
    named = 0
    for k in range(1000):
        t = 0.001 * k
        g.admit(AP, t)
        g.admit(EVIL, t)
        named += g.name_stranger(EVIL)
    assert named == 1
    assert g.summary_due(0.999) == 0  # the first one was named: the summary waits 10 s
    assert g.summary_due(10.0) == 1000
    assert g.summary_due(10.5) == 0
    others = [("127.0.0.1", 50000 + k) for k in range(2 * MAX_NAMED)]
    assert sum(g.name_stranger(a) for a in others) == MAX_NAMED - 1  # bounded memory and lines


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_timeout_is_refused(bad):
    with pytest.raises(ValueError, match="peer-timeout"):
        PeerGate(gone_after_s=bad)


def test_a_named_autopilot_is_the_only_one_ever_served():
    g = PeerGate(gone_after_s=1.0, only=AP)
    assert g.admit(EVIL, 0.0) is Verdict.STRANGER  # no start-up race
    assert g.peer is None
    assert g.admit(AP, 0.5) is Verdict.FIRST
    assert g.admit(EVIL, 100.0) is Verdict.STRANGER  # not after a silence either
    assert g.admit(AP, 200.0) is Verdict.PEER  # the same autopilot, restarted on its port
