"""The parameter registry: one table of every tunable value the autopilot has.

Each module declares its parameters beside the code that uses them, as a list
of ``ParamDef`` (ArduPilot's AP_Param idea); the program collects them into
one ``ParamRegistry``. YAML files under params/ only override defaults. A
value outside its range, of the wrong type or not finite is refused with a
``ParamError`` that says why, and the stored value is left as it was.

Names are at most 16 characters (MAVLink's PARAM_VALUE.param_id limit).

Files (all errors name the file and line):
- defaults: ``load_yaml_defaults`` reads a YAML mapping ``NAME: value`` and makes
  those values the defaults (params/*.yaml only override what the code declares);
- the user's changes: ``ParamStore`` keeps the values that differ from the
  defaults in a separate ``NAME VALUE`` file, written atomically (temp file,
  fsync, rename, fsync of the directory), so a crash leaves the old file or the
  new one, never half of one;
- import/export: ``read_param_file`` / ``import_param_file`` /
  ``export_param_file`` speak the ``.param`` format of MAVProxy and Mission
  Planner (``NAME VALUE`` or ``NAME,VALUE``, ``#`` comments) and read QGC's
  tab-separated ``.params`` lines (``sysid compid NAME VALUE TYPE``).
"""

from __future__ import annotations

import math
import os
import struct
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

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
        # Defaults as overridden by params/*.yaml: "changed" means "differs from these".
        self._defaults = dict(self._values)
        self._listeners: list[Callable[[str, float], None]] = []
        self._checks: dict[str, Callable[[float], str | None]] = {}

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
        why = self._checks[name](stored) if name in self._checks else None
        if why:
            raise ParamError(why)
        if stored != self._values[name]:
            self._values[name] = stored
            for listener in self._listeners:
                listener(name, stored)
        return stored

    def default(self, name: str) -> float:
        """The current default of ``name`` (the declared one, or the YAML override)."""
        self.definition(name)
        return self._defaults[name]

    def set_defaults(self, defaults: dict, source: str = "") -> None:
        """Make a mapping NAME -> value the new defaults (checked first, all or nothing).

        A parameter whose value still equals its old default follows the new
        default; one the user has changed keeps its value.
        """
        checked = self._check_all(defaults, source)
        for name, value in checked.items():
            follows = same_on_wire(self._values[name], self._defaults[name])
            self._defaults[name] = value
            if follows:
                self.set(name, value)

    def changed(self) -> dict[str, float]:
        """Values that differ from their defaults as MAVLink's REAL32 sees them, in index order."""
        return {n: self._values[n] for n in self._names
                if not same_on_wire(self._values[n], self._defaults[n])}

    def reset(self) -> None:
        """Every parameter back to its default (PREFLIGHT_STORAGE param1=2)."""
        for name in self._names:
            self.set(name, self._defaults[name])

    def snapshot(self) -> dict[str, float]:
        """All values, in index order."""
        return {n: self._values[n] for n in self._names}

    def _check_all(self, values: dict, source: str = "") -> dict[str, float]:
        checked = {}
        for name, value in values.items():
            try:
                checked[str(name)] = self.definition(str(name)).check(value)
            except ParamError as exc:
                raise ParamError(f"{source}: {exc}" if source else str(exc)) from None
        return checked

    def add_check(self, name: str, check: Callable[[float], str | None]) -> None:
        """A check of ``name`` beyond its range that only the vehicle can make (a law this frame cannot fly):
        ``check(value)`` gives why the value is refused, or None."""
        self.definition(name)
        self._checks[name] = check

    def on_change(self, listener: Callable[[str, float], None]) -> None:
        """Call ``listener(name, value)`` after every accepted change."""
        self._listeners.append(listener)

    def load_overrides(self, overrides: dict, source: str = "") -> None:
        """Apply a mapping NAME -> value; every entry is checked before any is applied."""
        for name, value in self._check_all(overrides, source).items():
            self.set(name, value)


# --------------------------------------------------------------------------- wire helpers

def to_real32(value: float) -> float:
    """``value`` rounded to IEEE single precision, as PARAM_VALUE carries it."""
    return struct.unpack("<f", struct.pack("<f", float(value)))[0]


def same_on_wire(a: float, b: float) -> bool:
    """True if ``a`` and ``b`` are the same REAL32 (what a GCS can tell apart)."""
    return to_real32(a) == to_real32(b)


def from_real32(value: float) -> float:
    """The shortest decimal that a REAL32 from the wire stands for (0.1f -> 0.1).

    A GCS that sets 0.1 sends 0.100000001490116; storing the short decimal
    keeps files readable and keeps a value set to its default equal to it.
    """
    if not math.isfinite(value):
        return float(value)
    r32 = to_real32(value)
    for digits in range(1, 10):
        candidate = float(f"{r32:.{digits}g}")
        if to_real32(candidate) == r32:
            return candidate
    return r32


# --------------------------------------------------------------------------- files

def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Replace ``path`` by ``text`` so that a crash leaves the old file or the new one.

    Write a temp file in the same directory, fsync it, rename it over the
    target (atomic on POSIX), then fsync the directory so the rename itself
    is durable.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


class BackgroundWriter:
    """Writes the latest text handed to it with ``atomic_write_text``, on its own thread: an fsync
    can take 10-200 ms on a busy disk, which must not stop the control loop. A newer text replaces
    one not yet written (the file only ever needs the latest)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.written = 0
        self.errors = 0
        self._cond = threading.Condition()
        self._pending: str | None = None
        self._busy = False
        threading.Thread(target=self._run, name="param-writer", daemon=True).start()

    def submit(self, text: str) -> None:
        with self._cond:
            self._pending = text
            self._cond.notify_all()

    def flush(self, timeout_s: float = 10.0) -> bool:
        """Wait until everything submitted is on disk; False if that took longer than ``timeout_s``."""
        with self._cond:
            return self._cond.wait_for(lambda: self._pending is None and not self._busy, timeout_s)

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._pending is not None)
                text, self._pending, self._busy = self._pending, None, True
            try:
                atomic_write_text(self.path, text)
                self.written += 1
            except OSError:
                self.errors += 1
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()


def load_yaml_defaults(registry: ParamRegistry, path: str | os.PathLike) -> dict[str, float]:
    """Read a YAML mapping ``NAME: value`` and make it ``registry``'s defaults.

    Every entry is checked before any is applied; an unknown name, a repeated
    name or a bad value raises ParamError naming ``file:line``. Returns the
    checked mapping.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    loader = yaml.SafeLoader(text)
    try:
        try:
            root = loader.get_single_node()
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f"{path}:{mark.line + 1}" if mark is not None else str(path)
            raise ParamError(f"{where}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
        if root is None:
            return {}
        if not isinstance(root, yaml.MappingNode):
            raise ParamError(f"{path}:{root.start_mark.line + 1}: expected a mapping NAME: value")
        checked: dict[str, float] = {}
        for key_node, value_node in root.value:
            line = key_node.start_mark.line + 1
            if not isinstance(key_node, yaml.ScalarNode):
                raise ParamError(f"{path}:{line}: a parameter name must be a plain word")
            name = str(key_node.value)
            if name in checked:
                raise ParamError(f"{path}:{line}: {name} given twice")
            if not isinstance(value_node, yaml.ScalarNode):
                raise ParamError(f"{path}:{line}: {name}: value must be a number")
            value = loader.construct_object(value_node, deep=True)
            if isinstance(value, str):
                raise ParamError(f"{path}:{line}: {name}: {value!r} is not a number")
            try:
                checked[name] = registry.definition(name).check(value)
            except ParamError as exc:
                raise ParamError(f"{path}:{line}: {exc}") from None
    finally:
        loader.dispose()
    registry.set_defaults(checked)
    return checked


@dataclass(frozen=True)
class ParamLine:
    """One entry of a .param file."""

    line: int
    name: str
    value: float


def parse_param_text(text: str, source: str = "<text>") -> list[ParamLine]:
    """Parse the ``NAME VALUE`` format; raise ParamError naming ``source:line``.

    Accepts MAVProxy/Mission Planner lines (``NAME VALUE``, ``NAME,VALUE``,
    trailing ``# comment``) and QGC ``.params`` lines
    (``sysid compid NAME VALUE TYPE``, tab separated).
    """
    out: list[ParamLine] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        if len(fields) == 5 and fields[0].isdigit() and fields[1].isdigit():
            fields = fields[2:4]                      # QGC: sysid compid name value type
        if len(fields) != 2:
            raise ParamError(f"{source}:{lineno}: expected 'NAME VALUE', got {raw.strip()!r}")
        name, text_value = fields
        try:
            value = float(text_value)
        except ValueError:
            raise ParamError(f"{source}:{lineno}: {name}: {text_value!r} is not a number") from None
        if not math.isfinite(value):
            raise ParamError(f"{source}:{lineno}: {name}: {text_value} is not finite")
        out.append(ParamLine(lineno, name, value))
    return out


def format_param_text(values: dict[str, float], header: str = "") -> str:
    """Write values in the ``NAME VALUE`` format (exact: integers plainly, floats by repr)."""
    lines = [f"# {h}" for h in header.splitlines()] if header else []
    for name, value in values.items():
        text = str(int(value)) if float(value).is_integer() and abs(value) < 2**53 else repr(float(value))
        lines.append(f"{name:<16} {text}")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class ImportResult:
    applied: dict[str, float]
    unknown: list[str] = field(default_factory=list)   # names this vehicle does not have
    unknown_values: dict[str, float] = field(default_factory=dict)


def read_param_file(registry: ParamRegistry, path: str | os.PathLike,
                    unknown_ok: bool = True) -> ImportResult:
    """Parse and check a .param file against ``registry`` without applying it.

    Bad syntax or a bad value raises ParamError naming ``file:line``. A name
    the registry lacks is listed in ``unknown`` (a file saved from another
    vehicle has many) or, with ``unknown_ok=False``, is an error.
    """
    entries = parse_param_text(Path(path).read_text(encoding="utf-8"), str(path))
    applied: dict[str, float] = {}
    unknown: list[str] = []
    unknown_values: dict[str, float] = {}
    for entry in entries:
        if entry.name not in registry:
            if not unknown_ok:
                raise ParamError(f"{path}:{entry.line}: unknown parameter {entry.name}")
            unknown.append(entry.name)
            unknown_values[entry.name] = entry.value
            continue
        try:
            applied[entry.name] = registry.definition(entry.name).check(entry.value)
        except ParamError as exc:
            raise ParamError(f"{path}:{entry.line}: {exc}") from None
    return ImportResult(applied, unknown, unknown_values)


def import_param_file(registry: ParamRegistry, path: str | os.PathLike,
                      unknown_ok: bool = True) -> ImportResult:
    """``read_param_file`` then apply every value (nothing is applied if any line is bad)."""
    result = read_param_file(registry, path, unknown_ok)
    for name, value in result.applied.items():
        registry.set(name, value)
    return result


def export_param_file(registry: ParamRegistry, path: str | os.PathLike,
                      only_changed: bool = False) -> None:
    """Write every value (or only those differing from the defaults), atomically."""
    values = registry.changed() if only_changed else registry.snapshot()
    atomic_write_text(path, format_param_text(values, "auvpilot parameters (NAME VALUE)"))


class ParamStore:
    """The user's parameter changes, kept in their own ``NAME VALUE`` file.

    Only values that differ from the defaults are saved, so a new default in
    a later release reaches users who never touched that parameter.
    ``attach`` + ``tick(now_s)`` save automatically a short while after the
    last change (one write for a burst of PARAM_SETs).

    A user file that does not parse is never overwritten silently: ``load``
    raises ParamError naming the line, and the next ``save`` first renames the
    bad file to ``<name>.corrupt`` (``.corrupt1``...) and returns that path so
    the caller can report it. A name this build does not know (a parameter a
    later release renamed or removed, or one from a newer release) does not
    make the file bad: it is listed in ``unknown``, not applied, and written
    back by every save, so going back to the release that has it loses nothing.
    """

    def __init__(self, path: str | os.PathLike, save_delay_s: float = 0.5, background: bool = False):
        self.path = Path(path)
        self.save_delay_s = save_delay_s
        # background: ``tick``'s saves are written by a BackgroundWriter (``save`` stays synchronous).
        self._writer = BackgroundWriter(self.path) if background else None
        self.load_error: ParamError | None = None
        self.unknown: dict[str, float] = {}         # kept from the file, for the release that has them
        self._dirty_since_s: float | None = None
        self._dirty = False

    def load(self, registry: ParamRegistry, reset: bool = False) -> dict[str, float]:
        """Apply the saved changes (all or nothing); a missing file is no changes.

        ``reset``: first put every parameter back to its default, so the
        registry ends up exactly as the file says (only once the file parsed).
        """
        if not self.path.exists():
            self.load_error = None
            if reset:
                registry.reset()
            return {}
        try:
            result = read_param_file(registry, self.path, unknown_ok=True)
        except ParamError as exc:
            self.load_error = exc
            raise
        self.load_error = None
        self.unknown = dict(result.unknown_values)
        if reset:
            registry.reset()
        for name, value in result.applied.items():
            registry.set(name, value)
        self._dirty = False
        return result.applied

    def save(self, registry: ParamRegistry) -> Path | None:
        """Write the changed values atomically; returns the backup path of a corrupt file kept aside."""
        self.flush()                         # a background write still under way must not land after this
        backup = None
        if self.load_error is not None and self.path.exists():
            backup = self._free_backup_name()
            os.replace(self.path, backup)
        atomic_write_text(self.path, self._text(registry))
        self.load_error = None
        self._dirty = False
        self._dirty_since_s = None
        return backup

    def _text(self, registry: ParamRegistry) -> str:
        values = {**registry.changed(), **self.unknown}
        return format_param_text(values, "auvpilot: user parameter changes (differences from the defaults)")

    def flush(self) -> None:
        """Wait for a background save to reach the disk."""
        if self._writer is not None:
            self._writer.flush()

    def attach(self, registry: ParamRegistry) -> None:
        """Mark the store dirty on every accepted change (call after ``load``)."""
        self._registry = registry
        registry.on_change(lambda _name, _value: self._mark_dirty())

    def _mark_dirty(self) -> None:
        self._dirty = True

    @property
    def dirty(self) -> bool:
        return self._dirty

    def tick(self, now_s: float) -> Path | None:
        """Save once ``save_delay_s`` has passed since changes were first seen; returns ``save``'s result."""
        if not self._dirty:
            self._dirty_since_s = None
            return None
        if self._dirty_since_s is None:
            self._dirty_since_s = now_s
        if now_s - self._dirty_since_s >= self.save_delay_s:
            if self._writer is None or self.load_error is not None:
                return self.save(self._registry)     # a bad file is first kept aside, in this thread
            self._writer.submit(self._text(self._registry))
            self._dirty = False
            self._dirty_since_s = None
        return None

    def _free_backup_name(self) -> Path:
        candidate = self.path.with_name(self.path.name + ".corrupt")
        n = 1
        while candidate.exists():
            candidate = self.path.with_name(f"{self.path.name}.corrupt{n}")
            n += 1
        return candidate
