"""The accepted plan, fence and rally lists on disk (one sealed JSON file), and a save in progress.

Why its own module: the mission protocol (missions.py) answers an upload only when its save is
done (docs/safety.md#crash-safety); this is the storage half of that, with `PendingSave` the
record the writer thread completes.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from pymavlink.dialects.v20 import development as mavlink

from autopilot.commander.mission import MissionItem

from .links import Link, Peer
from .storage import (
    BackgroundWriter,
    CorruptFile,
    load_sealed,
    quarantine,
    remove_stale_temps,
    seal,
)

log = logging.getLogger(__name__)
M = mavlink

MAX_ITEMS = 500
PLAN, FENCE, RALLY = M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY


@dataclass
class PendingSave:
    """A finished upload (``types`` one type, ``items`` the list) or a clear (``items`` None)
    whose lists are being written; the writer thread sets ``error`` and then ``done``."""

    link: Link
    peer: Peer
    mission_type: int  # as asked (MAV_MISSION_TYPE_ALL for a clear of all)
    types: list[int]
    items: list[MissionItem] | None
    error: str | None = None
    done: bool = False

    def finished(self, error: str | None) -> None:
        self.error = error
        self.done = True


class MissionStore:
    """The accepted plan, fence and rally lists, persisted as one JSON file."""

    def __init__(self, path: Path | None, writer: BackgroundWriter | None) -> None:
        self.path = path
        self.writer = writer
        self.lists: dict[int, list[MissionItem]] = {PLAN: [], FENCE: [], RALLY: []}
        self.problem: str | None = None

    def load(self) -> dict[int, list[MissionItem]]:
        """All three lists from the file, or none of them: a damaged file is moved aside
        (``problem`` says so once) and the vehicle starts with no plan, fence or rally."""
        self.problem: str | None = None
        if self.path is None:
            return self.lists
        remove_stale_temps(self.path)
        if not self.path.exists():
            return self.lists
        try:
            data = load_sealed(self.path, legacy_ok=True)
            if not isinstance(data, dict):
                raise CorruptFile(f"{self.path}: expected a mapping")
            staged: dict[int, list[MissionItem]] = {}
            for key, t in (("mission", PLAN), ("fence", FENCE), ("rally", RALLY)):
                raw = data.get(key, [])
                if not isinstance(raw, list) or len(raw) > MAX_ITEMS:
                    raise CorruptFile(f"{self.path}: {key!r} must be a list of ≤ {MAX_ITEMS} items")
                items = [MissionItem(**d) for d in raw]
                if [i.seq for i in items] != list(range(len(items))):
                    raise CorruptFile(f"{self.path}: {key!r} items are not numbered 0..{len(items) - 1}")
                staged[t] = items
        except (CorruptFile, ValueError, TypeError) as e:
            aside = quarantine(self.path)
            self.problem = (f"saved missions unreadable ({e}); file moved to {aside.name}; "
                            "starting with no mission, fence or rally")
            log.error("%s", self.problem)
            return self.lists
        self.lists.update(staged)
        return self.lists

    @property
    def persistent(self) -> bool:
        return self.path is not None and self.writer is not None

    def set(self, mission_type: int, items: list[MissionItem]) -> None:
        self.lists[mission_type] = list(items)
        self.save()

    def save(self, lists: dict[int, list[MissionItem]] | None = None,
             on_done: Callable[[str | None], None] | None = None) -> None:
        """Write ``lists`` (default: the lists in force) on the writer thread; ``on_done``
        hears the result (storage.BackgroundWriter)."""
        if self.path is None or self.writer is None:
            return
        lists = self.lists if lists is None else lists
        data = {
            name: [asdict(i) for i in lists[t]]
            for t, name in ((PLAN, "mission"), (FENCE, "fence"), (RALLY, "rally"))
        }
        self.writer.write(self.path, seal(data), on_done)
