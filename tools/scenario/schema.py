"""The scenario file: parsed and checked here, before anything runs.

Schema (every key but ``duration_s`` optional; unknown keys are errors)::

    name: dive-hold
    description: free text
    vehicle: arctic                 # a name under params/vehicles/ or a YAML path
    duration_s: 90                  # simulated seconds
    seed: 0                         # sitl's sensor noise seed (and the proxies'); run_scenario(seed=) overrides it
    perturb: 3:1                    # sitl --perturb SEED[:SCALE] (a drawn plant), or none (the default)
    initial: {depth_m: 0.0, heading_deg: 0.0}
    params: {DH_DEPTH_M: 5.0}       # autopilot --param overrides at start
    faults: faults.yaml             # sitl --faults FILE (path relative to this file) or an inline list
    link:                           # optional impairments (tools.udpproxy.Impairment fields)
      sim: {loss: 0.2}              #   on the sim link, both directions; or {up: {...}, down: {...}}
      gcs: {loss: 0.2}              #   on the ground-station link
      sitl_timeout_s: 0.02          #   sitl's lockstep reply timeout (wall s), default sitl's own
    actions:                        # in time order; each runs once ground truth reaches at_s
      - {at_s: 0, arm: true}        #   arm (waits for the pre-arm checks) / false disarms
      - {at_s: 0, mode: ALT_HOLD}   #   a name (ArduSub numbering) or a number
      - {at_s: 30, param: {DH_DEPTH_M: 8.0}}             # PARAM_SET, confirmed by PARAM_VALUE
      - {at_s: 40, command: {id: 400, params: [0]}, expect: ACCEPTED}
      - {at_s: 50, gcs_heartbeat: false}   #   the ground station stops (true: resumes) its 1 Hz heartbeat
    sitl_args: ["--current", "0.2,0,0"]   # extra auv-sitl options (currents)
    judge: tools.experiments.judge_ident   # module.function(scenario, result, tlog) -> dict:
                                    #   figures merged into the result; its "ok" (and "failures") count.
                                    #   A judged run always records a tlog (a temporary one if none is asked for).
    pass:                           # every criterion must hold
      - depth_error_m: {target: 5.0, max: 0.2, after_s: 60}
      - heading_error_deg: {target: 90.0, max: 3.0, after_s: 60}
      - depth_m: {min: -0.5, max: 5.5}                   # over the window (after_s / before_s)
      - heading_deg: {min: 80, max: 100, after_s: 60}
      - lockstep_timeouts: {max: 0}
      - sim_time_s: {min: 89.9}

``arm``, ``mode`` and ``command`` actions expect MAV_RESULT_ACCEPTED unless
``expect`` names another result; a wrong result fails the run. A file that is
wrong names its line: ``dive.yaml:12: unknown key 'dpeth_m' in initial``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..files import SCENARIO_DIR, shipped
from ..mavclient import mode_number
from ..udpproxy import Impairment

# The MAV_RESULT an action may ``expect``, by name.
RESULTS = {"ACCEPTED": 0, "TEMPORARILY_REJECTED": 1, "DENIED": 2, "UNSUPPORTED": 3, "FAILED": 4,
           "IN_PROGRESS": 5, "CANCELLED": 6}
FIGURES = {"depth_error_m", "heading_error_deg", "depth_m", "heading_deg", "lockstep_timeouts", "sim_time_s"}


class ScenarioError(ValueError):
    """A scenario file that is wrong; the message names the file and line."""


# -- loading with line numbers --------------------------------------------------
class _Map(dict):
    line = 0
    key_lines: dict


class _List(list):
    line = 0


class _Loader(yaml.SafeLoader):
    pass


def _construct_map(loader, node):
    loader.flatten_mapping(node)
    out = _Map()
    out.line = node.start_mark.line + 1
    out.key_lines = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key == "perturb" and isinstance(value_node, yaml.ScalarNode):
            out[key] = value_node.value          # raw text: YAML 1.1 would read 3:1 as the base-60 number 181
        else:
            out[key] = loader.construct_object(value_node, deep=True)
        out.key_lines[key] = key_node.start_mark.line + 1
    return out


def _construct_list(loader, node):
    out = _List(loader.construct_object(n, deep=True) for n in node.value)
    out.line = node.start_mark.line + 1
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_map)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_list)


@dataclass
class Action:
    at_s: float
    kind: str                 # arm | mode | param | command | gcs_heartbeat
    value: object
    expect: int | None
    line: int


@dataclass
class Criterion:
    figure: str
    min: float | None = None
    max: float | None = None
    target: float | None = None
    after_s: float = 0.0
    before_s: float = math.inf
    line: int = 0

    def describe(self) -> str:
        parts = [self.figure]
        if self.target is not None:
            parts.append(f"target {self.target:g}")
        if self.min is not None:
            parts.append(f">= {self.min:g}")
        if self.max is not None:
            parts.append(f"<= {self.max:g}")
        if self.after_s > 0 or self.before_s < math.inf:
            parts.append(f"in [{self.after_s:g}, {self.before_s:g}] s")
        return " ".join(parts)


@dataclass
class Scenario:
    path: Path
    name: str
    duration_s: float
    description: str = ""
    vehicle: str = "arctic"
    seed: int = 0
    perturb: str | None = None       # sitl --perturb SEED[:SCALE]
    initial_depth_m: float = 0.0
    initial_heading_deg: float = 0.0
    params: dict = field(default_factory=dict)
    faults: object = None            # a Path or an inline list
    sim_link: tuple | None = None    # (up, down) Impairments
    gcs_link: tuple | None = None
    sitl_timeout_s: float | None = None
    actions: list = field(default_factory=list)
    criteria: list = field(default_factory=list)
    sitl_args: list = field(default_factory=list)
    judge: str | None = None
    extra: dict = field(default_factory=dict)      # the ``experiment:`` mapping, for the judge



class Reader:
    """Checks values of a line-numbered YAML document; every refusal names the file and line."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, line: int, message: str):
        raise ScenarioError(f"{self.path}:{line}: {message}")

    def line_of(self, mapping, key) -> int:
        return getattr(mapping, "key_lines", {}).get(key, getattr(mapping, "line", 0))

    def mapping(self, value, where: str, line: int, allowed: set | None = None) -> dict:
        if not isinstance(value, dict):
            self.fail(line, f"{where} must be a mapping")
        if allowed is not None:
            for key in value:
                if key not in allowed:
                    self.fail(self.line_of(value, key), f"unknown key {key!r} in {where} "
                                                        f"(expected one of {', '.join(sorted(allowed))})")
        return value

    def number(self, mapping, key, where: str, minimum: float | None = None, integer: bool = False) -> float:
        v = mapping[key]
        line = self.line_of(mapping, key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
            self.fail(line, f"{where}.{key} must be {'an integer' if integer else 'a number'}, got {v!r}")
        if not math.isfinite(v):
            self.fail(line, f"{where}.{key} must be finite")
        if minimum is not None and v < minimum:
            self.fail(line, f"{where}.{key} must be >= {minimum:g}, got {v!r}")
        return v

    def impairments(self, value, where: str, line: int) -> tuple:
        fields = {"loss", "delay_ms", "jitter_ms", "dup", "reorder"}
        m = self.mapping(value, where, line, fields | {"up", "down"})
        if "up" in m or "down" in m:
            if set(m) - {"up", "down"}:
                self.fail(line, f"{where}: give either up/down or the impairment fields, not both")
            return tuple(self.impairment(m.get(d, {}), f"{where}.{d}", self.line_of(m, d)) for d in ("up", "down"))
        imp = self.impairment(m, where, line)
        return imp, imp

    def impairment(self, value, where: str, line: int) -> Impairment:
        m = self.mapping(value, where, line, {"loss", "delay_ms", "jitter_ms", "dup", "reorder"})
        kw = {k: float(self.number(m, k, where, minimum=0.0)) for k in m}
        try:
            return Impairment(**kw)
        except ValueError as exc:
            self.fail(line, f"{where}: {exc}")



def load_yaml_lines(path: Path):
    """A YAML file whose mappings and lists know their lines (campaign files use it too)."""
    try:
        return yaml.load(path.read_text(), Loader=_Loader)
    except OSError as exc:
        raise ScenarioError(f"{path}: {exc.strerror}") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        raise ScenarioError(f"{path}:{mark.line + 1 if mark else 0}: {exc.problem or exc}") from None


def load_scenario(path) -> Scenario:
    """Parse and check a scenario file; raises ScenarioError naming the bad line."""
    path = Path(path)
    r = Reader(path)
    doc = load_yaml_lines(path)
    top = {"name", "description", "vehicle", "duration_s", "seed", "perturb", "initial", "params", "faults", "link",
           "actions", "pass", "sitl_args", "judge", "experiment"}
    r.mapping(doc, "the scenario", 1, top)
    if "duration_s" not in doc:
        r.fail(doc.line, "duration_s is required")
    sc = Scenario(path=path, name=str(doc.get("name", path.stem)),
                  duration_s=float(r.number(doc, "duration_s", "scenario", minimum=0.1)),
                  description=str(doc.get("description", "")))
    if "vehicle" in doc:
        if not isinstance(doc["vehicle"], str):
            r.fail(r.line_of(doc, "vehicle"), "vehicle must be a name or a path")
        sc.vehicle = doc["vehicle"]
        if sc.vehicle.endswith((".yaml", ".yml")) and not Path(sc.vehicle).is_absolute():
            sc.vehicle = str((path.parent / sc.vehicle).resolve())
    if "seed" in doc:
        sc.seed = int(r.number(doc, "seed", "scenario", minimum=0, integer=True))
    if "perturb" in doc:
        try:
            sc.perturb = check_perturb(doc["perturb"])
        except ValueError as exc:
            r.fail(r.line_of(doc, "perturb"), f"perturb: {exc}")
    if "initial" in doc:
        ini = r.mapping(doc["initial"], "initial", r.line_of(doc, "initial"), {"depth_m", "heading_deg"})
        if "depth_m" in ini:
            sc.initial_depth_m = float(r.number(ini, "depth_m", "initial", minimum=0.0))
        if "heading_deg" in ini:
            sc.initial_heading_deg = float(r.number(ini, "heading_deg", "initial"))
    if "params" in doc:
        params = r.mapping(doc["params"], "params", r.line_of(doc, "params"))
        for name in params:
            if not isinstance(name, str) or not 0 < len(name) <= 16:
                r.fail(r.line_of(params, name), f"parameter name {name!r} must be 1-16 characters")
            r.number(params, name, "params")
        sc.params = dict(params)
    if "faults" in doc:
        f, line = doc["faults"], r.line_of(doc, "faults")
        if isinstance(f, str):
            fp = (path.parent / f).resolve()
            if not fp.is_file():
                r.fail(line, f"faults file {f!r} not found (relative to {path.parent})")
            sc.faults = fp
        elif isinstance(f, list):
            sc.faults = f
        else:
            r.fail(line, "faults must be a file name or a list")
    if "link" in doc:
        link = r.mapping(doc["link"], "link", r.line_of(doc, "link"), {"sim", "gcs", "sitl_timeout_s"})
        if "sim" in link:
            sc.sim_link = r.impairments(link["sim"], "link.sim", r.line_of(link, "sim"))
        if "gcs" in link:
            sc.gcs_link = r.impairments(link["gcs"], "link.gcs", r.line_of(link, "gcs"))
        if "sitl_timeout_s" in link:
            sc.sitl_timeout_s = float(r.number(link, "sitl_timeout_s", "link", minimum=0.001))
    if "sitl_args" in doc:
        sa = doc["sitl_args"]
        if not isinstance(sa, list) or not all(isinstance(a, (str, int, float)) and not isinstance(a, bool)
                                               for a in sa):
            r.fail(r.line_of(doc, "sitl_args"), "sitl_args must be a list of strings")
        sc.sitl_args = [str(a) for a in sa]
    if "judge" in doc:
        j = doc["judge"]
        if not isinstance(j, str) or "." not in j:
            r.fail(r.line_of(doc, "judge"), "judge must be module.function")
        sc.judge = j
    if "experiment" in doc:
        sc.extra = plain(r.mapping(doc["experiment"], "experiment", r.line_of(doc, "experiment")))
    if "actions" in doc:
        actions = doc["actions"]
        if not isinstance(actions, list):
            r.fail(r.line_of(doc, "actions"), "actions must be a list")
        last = 0.0
        for item in actions:
            line = getattr(item, "line", getattr(actions, "line", 0))
            a = r.mapping(item, "an action", line, {"at_s", "arm", "mode", "param", "command", "gcs_heartbeat",
                                                    "expect"})
            kinds = [k for k in ("arm", "mode", "param", "command", "gcs_heartbeat") if k in a]
            if len(kinds) != 1:
                r.fail(line, "an action needs exactly one of arm, mode, param, command, gcs_heartbeat")
            if "at_s" not in a:
                r.fail(line, "an action needs at_s (simulated seconds)")
            at = float(r.number(a, "at_s", "action", minimum=0.0))
            if at < last:
                r.fail(r.line_of(a, "at_s"), f"actions must be in time order ({at:g} s after {last:g} s)")
            last = at
            kind = kinds[0]
            value = a[kind]
            vline = r.line_of(a, kind)
            if kind in ("arm", "gcs_heartbeat"):
                if not isinstance(value, bool):
                    r.fail(vline, f"{kind} must be true or false")
            elif kind == "mode":
                if isinstance(value, str):
                    try:
                        value = mode_number(value)
                    except ValueError as exc:
                        r.fail(vline, str(exc))
                elif isinstance(value, bool) or not isinstance(value, int) or value < 0:
                    r.fail(vline, "mode must be a name or a non-negative number")
            elif kind == "param":
                pm = r.mapping(value, "param", vline)
                if len(pm) < 1:
                    r.fail(vline, "param needs NAME: VALUE")
                for name in pm:
                    if not isinstance(name, str) or not 0 < len(name) <= 16:
                        r.fail(r.line_of(pm, name), f"parameter name {name!r} must be 1-16 characters")
                    r.number(pm, name, "param")
                value = dict(pm)
            else:
                cm = r.mapping(value, "command", vline, {"id", "params"})
                if "id" not in cm:
                    r.fail(vline, "command needs id (a MAV_CMD number)")
                cid = int(r.number(cm, "id", "command", minimum=0, integer=True))
                ps = cm.get("params", [])
                if not isinstance(ps, list) or len(ps) > 7 or not all(
                        isinstance(p, (int, float)) and not isinstance(p, bool) for p in ps):
                    r.fail(r.line_of(cm, "params"), "command params must be a list of up to 7 numbers")
                value = (cid, [float(p) for p in ps])
            expect = None
            if "expect" in a:
                if kind in ("param", "gcs_heartbeat"):
                    r.fail(r.line_of(a, "expect"), "expect applies to arm, mode and command")
                e = a["expect"]
                if isinstance(e, str) and e.upper() in RESULTS:
                    expect = RESULTS[e.upper()]
                elif isinstance(e, int) and not isinstance(e, bool):
                    expect = e
                else:
                    r.fail(r.line_of(a, "expect"), f"expect must be one of {', '.join(RESULTS)}")
            elif kind != "param":
                expect = RESULTS["ACCEPTED"]
            sc.actions.append(Action(at, kind, value, expect, line))
    if "pass" in doc:
        crits = doc["pass"]
        if not isinstance(crits, list):
            r.fail(r.line_of(doc, "pass"), "pass must be a list of criteria")
        for item in crits:
            line = getattr(item, "line", crits.line)
            c = r.mapping(item, "a criterion", line, FIGURES)
            if len(c) != 1:
                r.fail(line, "a criterion names one figure")
            figure = next(iter(c))
            cline = r.line_of(c, figure)
            spec = r.mapping(c[figure], figure, cline, {"min", "max", "target", "after_s", "before_s"})
            crit = Criterion(figure, line=cline)
            for key in spec:
                setattr(crit, key, float(r.number(spec, key, figure)))
            if crit.min is None and crit.max is None:
                r.fail(cline, f"{figure} needs min or max")
            if figure in ("depth_error_m", "heading_error_deg") and crit.target is None:
                r.fail(cline, f"{figure} needs a target")
            if figure not in ("depth_error_m", "heading_error_deg") and crit.target is not None:
                r.fail(cline, f"{figure} takes no target")
            sc.criteria.append(crit)
    return sc


def check_perturb(value) -> str | None:
    """A ``perturb`` value (``SEED[:SCALE]``, an integer SEED, or none) as sitl's --perturb text, or None."""
    from sitl.perturb import parse_perturb

    if value is None or (isinstance(value, str) and value.strip().lower() == "none"):
        return None
    if isinstance(value, bool):
        raise ValueError(f"{value!r} is not SEED[:SCALE] or none")
    seed, scale = parse_perturb(str(value))
    return f"{seed}:{scale:g}"


def resolve(name_or_path) -> Path:
    """A scenario path, or a name under params/scenarios/ (``dive-hold``)."""
    return shipped(name_or_path, SCENARIO_DIR, (".yaml",))


def plain(obj):
    """A line-numbered YAML value as plain dicts and lists (for yaml.safe_dump and the judges)."""
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [plain(v) for v in obj]
    return obj
