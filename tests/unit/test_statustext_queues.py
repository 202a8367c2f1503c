"""The STATUSTEXT queues (autopilot/mavlink/statustext.py): the vehicle's own events are never
dropped or delayed for answers to requests, a flood of lesser lines is coalesced or dropped
first and counted, and a refusal of one kind is said at most once a second."""

from __future__ import annotations

from pymavlink.dialects.v20 import development as M

from autopilot.mavlink import statustext as st
from autopilot.mavlink.outbox import Outbox


class _Collect(Outbox):
    def __init__(self) -> None:
        super().__init__([])
        self.sent: list = []

    def broadcast(self, msg) -> None:
        self.sent.append(msg)


def _drain(svc: st.StatusTextService, out: _Collect) -> list[str]:
    while svc.pending():
        svc.poll()
    return [m.text for m in out.sent]


def test_events_go_first_and_survive_a_flood_of_warnings_and_infos():
    out = _Collect()
    svc = st.StatusTextService(out)
    for i in range(500):  # answers to a flood of bad requests, each line different
        svc.warning(f"Param read: unknown parameter 'X{i}'")
        svc.info(f"chatter {i}")
    svc.event(M.MAV_SEVERITY_INFO, "Mode Hold")
    svc.event(M.MAV_SEVERITY_WARNING, "Failsafe: GCS link lost")
    svc.event(M.MAV_SEVERITY_INFO, "Mode Return")
    texts = _drain(svc, out)
    assert texts[:3] == ["Mode Hold", "Failsafe: GCS link lost", "Mode Return"]
    assert svc.dropped_by_tier[st.URGENT] == 0
    assert svc.dropped_by_tier[st.WARN] == 500 - st.MAX_QUEUE // 2
    assert svc.dropped_by_tier[st.LOW] == 500 - st.MAX_QUEUE // 2
    # the warnings kept are the newest ones, and they go before the infos
    warn = [t for t in texts if t.startswith("Param read")]
    assert warn[-1] == "Param read: unknown parameter 'X499'"
    assert texts.index(warn[-1]) < texts.index("chatter 499")


def test_critical_is_urgent_and_a_repeated_line_is_coalesced_but_order_kept():
    out = _Collect()
    svc = st.StatusTextService(out)
    for _ in range(50):
        svc.info("same line")
    svc.say(M.MAV_SEVERITY_CRITICAL, "Blind descent: on the ground")
    svc.event(M.MAV_SEVERITY_INFO, "Mode Hold")
    svc.event(M.MAV_SEVERITY_INFO, "Mode Position")
    svc.event(M.MAV_SEVERITY_INFO, "Mode Hold")  # not the last one waiting: kept
    texts = _drain(svc, out)
    assert texts == ["Blind descent: on the ground", "Mode Hold", "Mode Position", "Mode Hold",
                     "same line"]
    assert svc.coalesced == 49


def test_a_refusal_kind_is_said_at_most_once_a_second():
    out = _Collect()
    svc = st.StatusTextService(out)
    now = [100.0]
    svc.clock = lambda: now[0]
    for i in range(1000):
        now[0] = 100.0 + i * 0.002  # 2 s of requests, 500 a second
        svc.refusal("param read", f"Param read: unknown parameter 'X{i}'")
        svc.refusal("log data", f"Log {i} does not exist")
    texts = _drain(svc, out)
    params = [t for t in texts if t.startswith("Param read")]
    logs = [t for t in texts if t.startswith("Log")]
    assert len(params) == 2 and len(logs) == 2, texts
    assert params[1].endswith("(+499 more)"), params
    assert svc.refusals_quiet == 2 * (1000 - 2)
    # the flood stops: once its second is over, the quiet rest is said, once
    svc.poll()  # 0.998 s after the last one said: not yet
    assert not [t for t in _drain(svc, out)[len(texts):] if "more refused" in t]
    now[0] += 0.1
    svc.poll()
    tail = [t for t in _drain(svc, out)[len(texts):] if "more refused" in t]
    assert sorted(tail) == ["log data: 499 more refused", "param read: 499 more refused"], tail
    now[0] += 5.0
    svc.poll()
    assert len([t for t in _drain(svc, out) if "more refused" in t]) == 2
