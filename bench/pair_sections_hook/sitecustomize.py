"""Loaded by `bench/pair_sections.py`'s children (this folder on PYTHONPATH): times the sections
of each process's loop by CPU time (time.thread_time) and writes them to $PAIR_SECTIONS_OUT/ROLE.json.

The autopilot: `AutopilotApp.run` (app.py, never compiled) is replaced by a copy of its loop
with a CPU clock around each call. The simulator: `SimServer.serve` (server.py, never compiled)
runs on a proxy of its `SimLinkCore` (compiled: wrapped, never patched) and of its socket. What
the simulator's sections do not cover is its loop's own code and its wait for the release time.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import json
import os
import signal
import sys
import time

OUT = os.environ.get("PAIR_SECTIONS_OUT", "")
T = time.thread_time
acc: dict[str, float] = {}
count: dict[str, int] = {}
window = {"reset": False}  # SIGUSR1: the measured window starts now (sections cleared)


def _on_usr1(*_) -> None:
    acc.clear()
    window["reset"] = True


def _add(name: str, dt: float) -> None:
    acc[name] = acc.get(name, 0.0) + dt


def _dump(role: str, extra: dict) -> None:
    if OUT:
        with open(os.path.join(OUT, f"{role}.json"), "w") as fh:
            json.dump({"sections": acc, "count": count, **extra}, fh)


def _timed(name: str, fn):
    def wrapper(*a, **k):
        t = T()
        try:
            return fn(*a, **k)
        finally:
            _add(name, T() - t)
    return wrapper


def _time_services(gcs) -> None:
    """Parts of gcs.service, each timed as "  gcs: PART" (instance attributes: pure Python)."""
    svc = gcs.services
    for part in ("identity", "missions", "telemetry", "params", "ftp", "logs", "failures", "text"):
        obj = getattr(svc, part, None)
        if obj is not None and hasattr(obj, "poll"):
            obj.poll = _timed(f"  gcs: {part}.poll", obj.poll)
    svc.vehicle = _timed("  gcs: vehicle snapshot", svc.vehicle)
    svc._update_comm_counters = _timed("  gcs: counters", svc._update_comm_counters)
    for ln in svc.links:
        ln.receive = _timed("  gcs: links' receive", ln.receive)
        ln.send = _timed("  gcs: links' send (pack, sendto, tlog)", ln.send)


def _patch_autopilot(mod) -> None:
    App = mod.AutopilotApp

    def run(self) -> int:
        signal.signal(signal.SIGUSR1, _on_usr1)
        if self.gcs is not None and os.environ.get("PAIR_SECTIONS_GCS"):
            _time_services(self.gcs)
        core, link, flog, gcs = self.parts.core, self.link, self.flightlog, self.gcs
        perf = time.perf_counter
        receive, send = link.receive, link.send_controls
        on_measurement, after_tick = core.on_measurement, core.after_tick
        link.announce()
        pace = core.period_usec * 1e-6 / self.speed if self.speed > 0 else 0.0
        expect_at = None
        c_start, t_first, t_now = T(), None, 0.0
        prof = None
        if os.environ.get("PAIR_SECTIONS_CPROFILE"):  # cProfile of gcs.service, by CPU time
            import cProfile
            prof = cProfile.Profile(T)
        n = 0
        while not self.stopping:
            a = T()
            m = receive(0.5, expect_at)
            b = T()
            _add("receive (wait, spin, decode)", b - a)
            if m is None:
                if gcs is not None:
                    gcs.service(perf())
                flog.flush()
                continue
            w0 = perf()
            if pace:
                expect_at = (expect_at + pace) if expect_at is not None and w0 - expect_at < pace else w0 + pace
            if window["reset"]:
                window["reset"] = False
                t_first, n, c_start = m.time_usec * 1e-6, 0, T()
                if prof is not None:
                    prof.clear()
            if t_first is None:
                t_first = m.time_usec * 1e-6
            u0, u1, u2, u3, armed = on_measurement(m, w0)
            c = T()
            _add("on_measurement (estimator, commander, control)", c - b)
            send(m.time_usec, u0, u1, u2, u3, armed)
            d = T()
            _add("send_controls", d - c)
            row = after_tick(perf())
            if row is not None:
                flog.on_tick(row, armed, w0)
            e = T()
            _add("after_tick + flight log", e - d)
            if gcs is not None:
                if prof is not None:
                    prof.enable()
                    gcs.service(w0)
                    prof.disable()
                else:
                    gcs.service(w0)
            f = T()
            _add("gcs.service (MAVLink links)", f - e)
            n += 1
            t_now = m.time_usec * 1e-6
        flog.close()
        count["exchanges"] = n
        if prof is not None:
            prof.dump_stats(os.path.join(OUT, "gcs.prof"))
        _dump("autopilot", {"cpu_total": T() - c_start,
                            "sim_s": t_now - (t_first or 0.0)})
        return 0

    App.run = run


class _CoreProxy:
    """SimLinkCore's calls that serve() makes, each timed (the compiled object is wrapped)."""

    def __init__(self, core) -> None:
        self._c = core
        self.sim, self.sysid = core.sim, core.sysid
        dec = core.decoder

        class _Dec:
            @staticmethod
            def decode(data):
                a = T()
                r = dec.decode(data)
                _add("decode controls", T() - a)
                return r
        self.decoder = _Dec()

    @property
    def t(self) -> float:
        return self._c.t

    def apply(self, frame) -> bool:
        a = T()
        r = self._c.apply(frame)
        _add("apply (physics steps)", T() - a)
        return r

    def measurement(self, force_state: bool = False) -> bytes:
        a = T()
        r = self._c.measurement(force_state)
        _add("measurement (sensors read + encode)", T() - a)
        return r


class _SockProxy:
    def __init__(self, sock) -> None:
        self._s = sock

    def recvfrom(self, n, flags=0):
        a = T()
        try:
            return self._s.recvfrom(n, flags)
        finally:
            _add("recvfrom", T() - a)

    def sendto(self, data, addr):
        a = T()
        try:
            return self._s.sendto(data, addr)
        finally:
            _add("sendto", T() - a)

    def __getattr__(self, k):
        return getattr(self._s, k)

    def fileno(self):
        return self._s.fileno()


def _patch_sim(mod) -> None:
    Srv = mod.SimServer
    serve = Srv.serve

    def timed_serve(self, duration=None) -> None:
        core = self.core = _CoreProxy(self.core)
        self.sock = _SockProxy(self.sock)
        mark = {"c": T(), "t": core.t}

        def usr1(*_) -> None:
            _on_usr1()
            mark["c"], mark["t"] = T(), core.t
        signal.signal(signal.SIGUSR1, usr1)
        try:
            serve(self, duration)
        finally:
            _dump("sim", {"cpu_total": T() - mark["c"], "sim_s": core.t - mark["t"]})

    Srv.serve = timed_serve


_PATCH = {"autopilot.app": _patch_autopilot, "vehicle_sim.server": _patch_sim}


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name not in _PATCH:
            return None
        sys.meta_path.remove(self)
        try:
            spec = importlib.machinery.PathFinder.find_spec(name, path)
        finally:
            sys.meta_path.insert(0, self)
        if spec is None or spec.loader is None:
            return spec
        loader = spec.loader
        orig = loader.exec_module

        def exec_module(module):
            orig(module)
            _PATCH[name](module)
        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


if OUT:
    sys.meta_path.insert(0, _Finder())
