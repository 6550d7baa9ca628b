"""The active mission, persisted so it survives an autopilot restart.

The file is QGC WPL 110 (the format MAVProxy's ``wp load``/``wp save`` and
Mission Planner use), written atomically (temp file, fsync, rename, fsync of
the directory), with floats written exactly so a mission reloads bit for bit.
A file that does not parse raises MissionFileError naming the line.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from autopilot.mission.items import MissionItem, is_home_item, result_name
from autopilot.params import atomic_write_text

WPL_HEADER = "QGC WPL 110"


class MissionFileError(ValueError):
    """A mission file that cannot be read; the message names the file and line."""


def _num(value: float) -> str:
    if math.isfinite(value) and float(value).is_integer() and abs(value) < 2**53:
        return str(int(value))
    return repr(float(value))


def format_wpl(items: Iterable[MissionItem]) -> str:
    """QGC WPL 110 text: seq current frame command p1 p2 p3 p4 lat lon alt autocontinue."""
    lines = [WPL_HEADER]
    for it in items:
        lines.append("\t".join([str(it.seq), str(it.current), str(it.frame), str(it.command),
                                _num(it.param1), _num(it.param2), _num(it.param3), _num(it.param4),
                                _num(it.x), _num(it.y), _num(it.z), str(it.autocontinue)]))
    return "\n".join(lines) + "\n"


def parse_wpl(text: str, source: str = "<text>",
              validate: Callable[[MissionItem], int] | None = None) -> list[MissionItem]:
    """Parse QGC WPL 110; raise MissionFileError naming ``source:line``.

    With ``validate`` (item -> MAV_MISSION_RESULT), an item it refuses is an
    error naming its line and the result.
    """
    lines = text.splitlines()
    if not lines or not lines[0].strip().startswith("QGC WPL 110"):
        raise MissionFileError(f"{source}:1: expected the header '{WPL_HEADER}'")
    items = []
    for lineno, raw in enumerate(lines[1:], start=2):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        fields = raw.split()
        if len(fields) != 12:
            raise MissionFileError(f"{source}:{lineno}: expected 12 fields, got {len(fields)}")
        try:
            seq, current, frame, command = (int(f) for f in fields[:4])
            autocontinue = int(fields[11])
            p1, p2, p3, p4, x, y, z = (float(f) for f in fields[4:11])
        except ValueError as exc:
            raise MissionFileError(f"{source}:{lineno}: {exc}") from None
        if seq != len(items):
            raise MissionFileError(f"{source}:{lineno}: seq {seq}, expected {len(items)}")
        item = MissionItem(seq, frame, command, current, autocontinue, p1, p2, p3, p4, x, y, z)
        item = MissionItem.from_msg(_AsMsg(item))      # fold _INT frames as an upload would
        if validate is not None:
            result = validate(item)
            if result != mavlink.MAV_MISSION_ACCEPTED:
                raise MissionFileError(f"{source}:{lineno}: item {seq} refused: {result_name(result)}")
        items.append(item)
    return items


class _AsMsg:
    """Lets ``MissionItem.from_msg`` read an item as if it were a MISSION_ITEM."""

    def __init__(self, item: MissionItem):
        self.__dict__.update(item.__dict__)

    @staticmethod
    def get_type() -> str:
        return "MISSION_ITEM"


def read_wpl(path: str | os.PathLike,
             validate: Callable[[MissionItem], int] | None = None) -> list[MissionItem]:
    path = Path(path)
    return parse_wpl(path.read_text(encoding="utf-8"), str(path), validate)


def write_wpl(path: str | os.PathLike, items: Iterable[MissionItem]) -> None:
    atomic_write_text(path, format_wpl(items))


class MissionStore:
    """The active mission (mission_type 0) and its current item.

    ``replace`` swaps a complete, validated list in at once; it is the only
    way an upload changes the active mission, so a failed upload never
    touches it. ``version`` counts replacements and clears (MISSION_CURRENT's
    mission_id and the executor use it to notice a new mission).
    """

    def __init__(self, path: str | os.PathLike | None = None):
        self.path = Path(path) if path is not None else None
        self._items: tuple[MissionItem, ...] = ()
        self.current_seq = 0
        self.version = 0

    # ---------------------------------------------------------------- reading
    @property
    def items(self) -> tuple[MissionItem, ...]:
        return self._items

    @property
    def count(self) -> int:
        return len(self._items)

    @property
    def has_home(self) -> bool:
        """Seq 0 is the ArduPilot-style home entry (stored, not flown)."""
        return bool(self._items) and is_home_item(self._items[0])

    @property
    def first_seq(self) -> int:
        """The first item to fly: 1 after a home entry, else 0."""
        return 1 if self.has_home else 0

    def __len__(self) -> int:
        return len(self._items)

    # --------------------------------------------------------------- changing
    def replace(self, items: Sequence[MissionItem]) -> None:
        """Make ``items`` (numbered 0..n-1, already validated) the active mission and save it."""
        items = tuple(items)
        for i, item in enumerate(items):
            if item.seq != i:
                raise ValueError(f"item {i} has seq {item.seq}")
        if self.path is not None:
            write_wpl(self.path, items)      # a failed write leaves the old mission, in memory and on disk
        self._items = items
        self.version += 1
        self.current_seq = self.first_seq if items else 0

    def clear(self) -> None:
        self.replace(())

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` current; the home entry maps to the first item to fly. False if out of range."""
        if not 0 <= seq < len(self._items):
            return False
        self.current_seq = max(seq, self.first_seq)
        return True

    # ------------------------------------------------------------ persistence
    def load(self, validate: Callable[[MissionItem], int] | None = None) -> int:
        """Read the mission file if there is one; returns the item count.

        Raises MissionFileError naming the line (and leaves the store empty)
        if the file does not parse or ``validate`` refuses an item.
        """
        if self.path is None or not self.path.exists():
            return 0
        items = read_wpl(self.path, validate)
        self._items = tuple(items)
        self.version += 1
        self.current_seq = self.first_seq if items else 0
        return len(items)
