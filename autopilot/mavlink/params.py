"""The parameter protocol: PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET → PARAM_VALUE.

Why everything is REAL32: QGroundControl and MAVSDK decode integer parameters bytewise while
MAVProxy casts them; declaring every value MAV_PARAM_TYPE_REAL32 (an int param 3 is sent as 3.0)
is read the same way by all three (docs/mavlink.md). The exception, `INT32_WIRE`, is what a ground
station's own code sets as an integer: MAVSDK's ``set_param_int`` refuses a REAL32 answer
(WRONG_TYPE), and MAVSDK-Python's failure-injection example sets SYS_FAILURE_EN so, as PX4's
INT32; those are sent INT32, bytewise (the PARAM_ENCODE_BYTEWISE capability). A PARAM_SET of
any integer type is decoded bytewise. Indices are the registry's definition
order, so a ground station can re-request a missing one by index.

A list request is streamed a few values per poll (bounded work per control tick). A set outside
the allowed range is refused: the old value is echoed back in PARAM_VALUE (which is how the
protocol says "no") and a STATUSTEXT names the range. Accepted sets are saved to the parameter
file (the registry's atomic save) so they survive a restart; the save runs on a worker thread so
an fsync never stalls a control tick.

A set is answered when its save is done, not before: the new value takes effect at once, but its
PARAM_VALUE goes out only when the file holds it. A save that fails (a full disk: OSError) is
answered as a refusal: the value goes back to the last saved one, PARAM_VALUE carries that old
value and a STATUSTEXT says why (docs/safety.md#crash-safety), so no ground station is told a
value is kept that the next start would not have.
"""

from __future__ import annotations

import hashlib
import logging
import math
import struct
import threading
from collections import deque
from pathlib import Path
from typing import Any

import yaml
from pymavlink.dialects.v20 import development as mavlink

from autopilot.params import ParamError, ParamRegistry, param_mapping

from .links import Link, Peer
from .outbox import Outbox
from .statustext import StatusTextService
from .storage import CorruptFile, quarantine, remove_stale_temps, write_atomic

log = logging.getLogger(__name__)

REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
INT32 = mavlink.MAV_PARAM_TYPE_INT32
#: parameters sent as INT32 (module doc): PX4's integer parameters MAVSDK sets with set_param_int
INT32_WIRE = frozenset({"SYS_FAILURE_EN"})
#: integer MAV_PARAM_TYPE → struct format of its bytes in param_value (bytewise encoding)
_BYTEWISE = {mavlink.MAV_PARAM_TYPE_UINT8: "<B3x", mavlink.MAV_PARAM_TYPE_INT8: "<b3x",
             mavlink.MAV_PARAM_TYPE_UINT16: "<H2x", mavlink.MAV_PARAM_TYPE_INT16: "<h2x",
             mavlink.MAV_PARAM_TYPE_UINT32: "<I", INT32: "<i"}


def decode_bytewise(value: float, param_type: int) -> float:
    """param_value as sent by a bytewise ground station: an integer type's bytes in the float."""
    fmt = _BYTEWISE.get(param_type)
    if fmt is None:
        return value
    return float(struct.unpack(fmt, struct.pack("<f", value))[0])


def encode_int32(value: float) -> float:
    """An integer value as INT32 bytewise (the float whose bytes are the int32's)."""
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]
#: single-value answers queued at most (reads, echoes, change broadcasts)
MAX_PENDING = 512


def _param_id(raw) -> str:
    """PARAM_* param_id: char[16], NUL-padded, not NUL-terminated when 16 long."""
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]


class ParamSaver:
    """Saves the registry to its file off the control thread, coalescing bursts of sets."""

    def __init__(self, registry: ParamRegistry, path: Path | None) -> None:
        self.registry = registry
        self.path = path
        self._lock = threading.Lock()
        self._pending = threading.Event()
        self._stop = False
        self.saves = 0
        self.errors = 0
        # generations: request() numbers each request; a finished save covers every request
        # made before it started (the values are read then): done = (generation, error or None)
        # (a lock of their own: request() must never wait for a save's fsync)
        self._gen_lock = threading.Lock()
        self._requested = 0
        self._done: tuple[int, str | None] = (0, None)
        self._thread: threading.Thread | None = None
        if path is not None:
            self._thread = threading.Thread(target=self._run, name="param-saver", daemon=True)
            self._thread.start()

    def request(self) -> int:
        """Ask for a save; the generation that answers it (see `outcome`)."""
        with self._gen_lock:
            self._requested += 1
            gen = self._requested
        if self.path is not None:
            self._pending.set()
        return gen

    def outcome(self) -> tuple[int, str | None]:
        """(the last generation a finished save covered, its error text or None if stored)."""
        with self._gen_lock:
            return self._done

    def save_now(self) -> None:
        """Save synchronously (PREFLIGHT_STORAGE, shutdown): the values that differ from their
        defaults (as PX4), as sealed YAML written atomically (storage.write_atomic)."""
        if self.path is None:
            raise ParamError("no parameter file configured")
        with self._lock:
            with self._gen_lock:
                gen = self._requested  # before the values are read: covers requests ≤ gen
            try:
                write_atomic(self.path, seal_yaml(self.registry.changed_values()))
            except Exception as e:
                with self._gen_lock:
                    self._done = (gen, f"{getattr(e, 'strerror', None) or e}")
                raise
            self.saves += 1
            with self._gen_lock:
                self._done = (gen, None)

    def _run(self) -> None:
        while True:
            self._pending.wait()
            if self._stop:
                return
            self._pending.clear()
            try:
                self.save_now()
            except Exception:  # disk full etc.: say so, keep flying
                self.errors += 1
                log.exception("saving parameters to %s failed", self.path)

    def close(self) -> None:
        """Flush a pending save and stop the worker."""
        if self._thread is None:
            return
        if self._pending.is_set():
            self._pending.clear()
            try:
                self.save_now()
            except Exception:
                log.exception("final parameter save failed")
        self._stop = True
        self._pending.set()
        self._thread.join(timeout=2.0)
        self._thread = None


class ParamService:
    """Serves one ParamRegistry over MAVLink."""

    def __init__(
        self,
        registry: ParamRegistry,
        outbox: Outbox,
        text: StatusTextService,
        param_file: Path | None = None,
        per_poll: int = 4,
    ) -> None:
        self.registry = registry
        self.out = outbox
        self.text = text
        self.saver = ParamSaver(registry, param_file)
        self.per_poll = per_poll
        # pending list streams: (link, peer, next index)
        self._streams: deque[list] = deque()
        # bounded: a flood of reads cannot grow memory (the oldest requests are dropped)
        self._pending_one: deque[tuple[Link, Peer | None, int]] = deque(maxlen=MAX_PENDING)
        self.refused = 0
        self.handlers = {
            "PARAM_REQUEST_LIST": self._on_list,
            "PARAM_REQUEST_READ": self._on_read,
            "PARAM_SET": self._on_set,
        }
        # A change from anywhere (file load, another GCS, a callback) is announced to everyone.
        registry.on_change(None, self._changed)
        self._quiet = False
        # sets whose save is not yet done: name → (last saved value, asker link, peer, generation)
        self._unsaved: dict[str, tuple[Any, Link, Peer, int]] = {}
        self._holding: str | None = None  # the name being set: its broadcast waits for the save
        self._seen_done = 0
        self.save_failures = 0
        self.problem: str | None = None
        if param_file is not None:
            remove_stale_temps(param_file)
        if param_file is not None and param_file.exists():
            self._restore(param_file)

    def _restore(self, path: Path) -> None:
        """Values saved by an earlier run. A damaged file (unparsable, bad seal, truncated) is
        moved aside with one message and every parameter keeps its default: never half a set.
        A single bad entry in a sound file (e.g. a range changed since) is skipped with a warning."""
        try:
            values = load_sealed_yaml(path)
        except CorruptFile as e:
            aside = quarantine(path)
            self.problem = f"{e}; moved to {aside.name}; parameters at their defaults"
            log.error("%s", self.problem)
            self.text.error(self.problem)
            return
        staged: dict = {}
        for name, raw in values.items():
            if name not in self.registry:
                self.text.warning(f"{path}: key {name!r}: unknown parameter (skipped)")
                continue
            try:
                staged[name] = self.registry.spec(name).coerce(raw)
            except ParamError as e:
                self.text.warning(f"{path}: key {name!r}: {e} (skipped)")
        for name, val in staged.items():
            self.registry.set(name, val)
        log.info("parameters loaded from %s", path)

    # ------------------------------------------------------------------ encoding
    def value_msg(self, index: int):
        p = self.registry.by_index(index)
        v = self.registry.get_float(p.name)
        int_wire = p.name in INT32_WIRE
        return mavlink.MAVLink_param_value_message(
            p.name.encode("ascii"),
            encode_int32(v) if int_wire else v,
            INT32 if int_wire else REAL32,
            len(self.registry),
            index,
        )

    # ------------------------------------------------------------------ handlers
    def _on_list(self, link: Link, peer: Peer, msg) -> None:
        # A repeated request from the same peer restarts its stream (QGC retries on timeout).
        self._streams = deque(s for s in self._streams if not (s[0] is link and s[1] is peer))
        self._streams.append([link, peer, 0])

    def _on_read(self, link: Link, peer: Peer, msg) -> None:
        idx = msg.param_index
        if idx < 0:
            name = _param_id(msg.param_id)
            if name not in self.registry:
                self.refused += 1
                self.text.refusal("param read", f"Param read: unknown parameter {name!r}")
                return
            idx = self.registry.index_of(name)
        elif idx >= len(self.registry):
            self.refused += 1
            self.text.refusal("param read",
                              f"Param read: index {idx} out of range 0..{len(self.registry) - 1}")
            return
        self._pending_one.append((link, peer, idx))

    def _on_set(self, link: Link, peer: Peer, msg) -> None:
        name = _param_id(msg.param_id)
        if name not in self.registry:
            self.refused += 1
            self.text.warning(f"Param set refused: unknown parameter {name!r}")
            return
        idx = self.registry.index_of(name)
        value = decode_bytewise(msg.param_value, msg.param_type)
        try:
            if not math.isfinite(value):
                rng = self.registry.spec(name).range_text()
                raise ParamError(f"{name}: value {value} is not finite; allowed {rng}")
            p = self.registry.spec(name)
            old = self.registry.get(name)
            # Values travel as float32: accept the float32 neighbour of a range bound.
            self._holding = name if self.saver.path is not None else None
            try:
                new = self.registry.set(name, _snap_to_range(value, p.min, p.max))
            finally:
                self._holding = None
        except ParamError as e:
            self.refused += 1
            self.text.warning(f"Param set refused: {e}")
            # The protocol's "no": echo the unchanged value to the asker.
            self._pending_one.append((link, peer, idx))
            return
        if new != old:
            gen = self.saver.request()  # the change is broadcast by _changed, or after the save
            if self.saver.path is not None:
                prev = self._unsaved.get(name)
                self._unsaved[name] = (prev[0] if prev else old, link, peer, gen)
            elif name in INT32_WIRE:
                self._second_copy(link, peer, idx)
        elif name not in self._unsaved:  # (a repeat while the save runs is answered by it)
            self._pending_one.append((link, peer, idx))

    def _second_copy(self, link: Link, peer: Peer, idx: int) -> None:
        """A second PARAM_VALUE to the asker after the broadcast: MAVSDK takes the first as its
        set's answer and tells its subscribers (the failure plugin's SYS_FAILURE_EN) only of
        another."""
        self._pending_one.append((link, peer, idx))

    def echo(self, link: Link, peer: Peer, raw_id) -> None:
        """Send a parameter's current value to one peer (the protocol's "no" to a PARAM_SET)."""
        name = _param_id(raw_id)
        if name in self.registry:
            self._pending_one.append((link, peer, self.registry.index_of(name)))

    def _changed(self, name: str, old, new) -> None:
        if name == self._holding:
            return  # a PARAM_SET's own change: announced when its save is done (_saves_done)
        if not self._quiet:
            self._pending_one.append((None, None, self.registry.index_of(name)))  # type: ignore[arg-type]

    # ------------------------------------------------------------------ poll
    def _saves_done(self) -> None:
        """Answer the sets a finished save covered: stored → broadcast the new value; failed →
        back to the last saved value (broadcast, so the asker gets the old value) + STATUSTEXT."""
        gen, err = self.saver.outcome()
        if gen <= self._seen_done:
            return
        self._seen_done = gen
        done = [(n, u) for n, u in self._unsaved.items() if u[3] <= gen]
        for name, _ in done:
            del self._unsaved[name]
        if err is None:
            for name, (_saved, link, peer, _gen) in done:
                idx = self.registry.index_of(name)
                self._pending_one.append((None, None, idx))  # type: ignore[arg-type]
                if name in INT32_WIRE:
                    self._second_copy(link, peer, idx)
            return
        self.save_failures += 1
        for name, (saved, _link, _peer, _gen) in done:
            try:
                self.registry.set(name, saved)  # broadcast by _changed: the protocol's "no"
            except ParamError:
                log.exception("restoring %s failed", name)
        names = ", ".join(n for n, _ in done)
        what = f"Param set refused: {names} not saved" if names else "Parameters not saved"
        self.text.error(f"{what}: {err}" + ("; old value kept" if names else ""))

    def poll(self) -> None:
        self._saves_done()
        budget = self.per_poll
        sent_to: set = set()
        while self._pending_one and budget > 0:
            link, peer, idx = self._pending_one.popleft()
            key = (id(link), id(peer), idx)
            if key in sent_to:
                continue
            sent_to.add(key)
            m = self.value_msg(idx)
            if link is None:
                self.out.broadcast(m)
            else:
                self.out.reply(link, peer, m)
            budget -= 1
        while self._streams and budget > 0:
            s = self._streams[0]
            link, peer, idx = s
            self.out.reply(link, peer, self.value_msg(idx))
            budget -= 1
            s[2] += 1
            if s[2] >= len(self.registry):
                self._streams.popleft()

    # ------------------------------------------------------------------ storage
    def storage(self, action: int) -> tuple[int, str]:
        """MAV_CMD_PREFLIGHT_STORAGE param1: 0 = read from file, 1 = write to file, 2 = defaults."""
        try:
            if action == 0:
                if self.saver.path is None or not self.saver.path.exists():
                    return mavlink.MAV_RESULT_FAILED, "no saved parameter file"
                self.registry.load(self.saver.path, strict=False)
                return mavlink.MAV_RESULT_ACCEPTED, f"parameters loaded from {self.saver.path}"
            if action == 1:
                self.saver.save_now()
                return mavlink.MAV_RESULT_ACCEPTED, f"parameters saved to {self.saver.path}"
            if action == 2:
                self.registry.reset_all()
                self.saver.request()
                return mavlink.MAV_RESULT_ACCEPTED, "parameters reset to defaults"
        except (ParamError, OSError) as e:
            return mavlink.MAV_RESULT_FAILED, str(e)
        return mavlink.MAV_RESULT_DENIED, f"PREFLIGHT_STORAGE param1={action}: 0 read, 1 write, 2 defaults"

    def close(self) -> None:
        self.saver.close()


HEADER = "# coaxpilot parameters (sealed: the last line is the SHA-256 of the lines above)\n"
TRAILER = "# sha256 "


def seal_yaml(values: dict) -> str:
    """Parameter file text: header, YAML mapping, then ``# sha256 <hex>`` over the rest."""
    body = HEADER + yaml.safe_dump(values, sort_keys=False)
    return body + TRAILER + hashlib.sha256(body.encode("utf-8")).hexdigest() + "\n"


def stored_value(path: Path, name: str) -> Any:
    """The value parameter `name` has in the parameter file `path`, before any service loads it
    (None if the file or the entry is absent, or the file is damaged: the parameter service
    reports that when it loads the file). For what is read at start-up, e.g. EST_TYPE."""
    if not path.exists():
        return None
    try:
        return load_sealed_yaml(path).get(name)
    except CorruptFile:
        return None


def load_sealed_yaml(path: Path) -> dict:
    """The mapping of a parameter file, or CorruptFile. A file with our header must end in a
    matching seal (so a truncated one is caught); a file without it (hand-written, or from an
    older version) must parse as a mapping."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise CorruptFile(f"{path}: cannot read ({getattr(e, 'strerror', None) or e})") from None
    if not text.strip():
        raise CorruptFile(f"{path}: empty parameter file")
    body, _, last = text.rstrip("\n").rpartition("\n")
    if text.startswith(HEADER[:30]) or last.startswith(TRAILER):
        body += "\n"
        if not last.startswith(TRAILER):
            raise CorruptFile(f"{path}: parameter file truncated (no seal line)")
        if last[len(TRAILER):].strip() != hashlib.sha256(body.encode("utf-8")).hexdigest():
            raise CorruptFile(f"{path}: parameter file damaged (checksum mismatch)")
        text = body
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise CorruptFile(f"{path}: not valid YAML ({str(e).splitlines()[0]})") from None
    mapping = param_mapping(data)
    if mapping is None:
        raise CorruptFile(f"{path}: expected a mapping of parameter names to values")
    return mapping


def _snap_to_range(value: float, lo: float | None, hi: float | None) -> float:
    """Undo float32 rounding at a bound (e.g. 0.1 arrives as 0.10000000149)."""
    for b in (lo, hi):
        if b is not None and abs(value - b) <= 1e-6 * max(1.0, abs(b)):
            return float(b)
    return value
