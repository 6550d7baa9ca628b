"""The parameter registry: one table of every tunable value the autopilot has.

Each module declares its parameters beside the code that uses them, as a list
of ``ParamDef`` (ArduPilot's AP_Param idea); the program collects them into
one ``ParamRegistry``. YAML files under params/ only override defaults. A
value outside its range, of the wrong type or not finite is refused with a
``ParamError`` that says why, and the stored value is left as it was.

Names are at most 16 characters (MAVLink's PARAM_VALUE.param_id limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable

PARAM_NAME_MAX = 16


class ParamError(ValueError):
    """A parameter name, value or file that cannot be accepted."""


@dataclass(frozen=True)
class ParamDef:
    name: str
    default: float
    min: float
    max: float
    units: str = ""
    description: str = ""
    is_int: bool = False
    reboot_required: bool = False

    def __post_init__(self) -> None:
        if not self.name or len(self.name) > PARAM_NAME_MAX:
            raise ParamError(f"parameter name {self.name!r} must be 1-{PARAM_NAME_MAX} characters")
        if not (self.min <= self.default <= self.max):
            raise ParamError(f"{self.name}: default {self.default} outside [{self.min}, {self.max}]")

    def check(self, value: float) -> float:
        """Return ``value`` coerced to this parameter's type, or raise ParamError."""
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ParamError(f"{self.name}: {value!r} is not a number") from None
        if not math.isfinite(value):
            raise ParamError(f"{self.name}: {value} is not finite")
        if self.is_int:
            if value != round(value):
                raise ParamError(f"{self.name}: {value} is not an integer")
            value = float(round(value))
        if not (self.min <= value <= self.max):
            raise ParamError(f"{self.name}: {value:g} outside [{self.min:g}, {self.max:g}] {self.units}".rstrip())
        return value


class ParamRegistry:
    """Values of declared parameters, in declaration order (the MAVLink index)."""

    def __init__(self, defs: Iterable[ParamDef]):
        self._defs: dict[str, ParamDef] = {}
        for d in defs:
            if d.name in self._defs:
                raise ParamError(f"parameter {d.name} declared twice")
            self._defs[d.name] = d
        self._names = list(self._defs)
        self._values = {n: float(d.default) for n, d in self._defs.items()}
        self._listeners: list[Callable[[str, float], None]] = []

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: str) -> bool:
        return name in self._defs

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def names(self) -> list[str]:
        return list(self._names)

    def index(self, name: str) -> int:
        return self._names.index(name)

    def name_at(self, index: int) -> str:
        if not 0 <= index < len(self._names):
            raise ParamError(f"parameter index {index} outside 0..{len(self._names) - 1}")
        return self._names[index]

    def definition(self, name: str) -> ParamDef:
        try:
            return self._defs[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def set(self, name: str, value: float) -> float:
        """Set ``name`` after its checks; return the stored value. Raises ParamError."""
        stored = self.definition(name).check(value)
        if stored != self._values[name]:
            self._values[name] = stored
            for listener in self._listeners:
                listener(name, stored)
        return stored

    def on_change(self, listener: Callable[[str, float], None]) -> None:
        """Call ``listener(name, value)`` after every accepted change."""
        self._listeners.append(listener)

    def load_overrides(self, overrides: dict, source: str = "") -> None:
        """Apply a mapping NAME -> value; every entry is checked before any is applied."""
        checked = {}
        for name, value in overrides.items():
            try:
                checked[name] = self.definition(str(name)).check(value)
            except ParamError as exc:
                raise ParamError(f"{source}: {exc}" if source else str(exc)) from None
        for name, value in checked.items():
            self.set(name, value)
