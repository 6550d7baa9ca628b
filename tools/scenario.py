"""HIL scenarios as files: one YAML file says what to fly and what counts as a pass.

``run_scenario(path) -> dict`` starts sitl and the autopilot with
tools.harness.Rig (lockstep, free loopback ports), optionally through
tools.udpproxy link impairments, performs the ground-station actions at their
simulated times, judges the run from sitl's ground truth and returns the
figures with an ``ok`` flag. ``auv run --scenario FILE`` and pytest run the
same files. Scenarios live in ``params/scenarios/``.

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

import argparse
import json
import math
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .harness import REPO, Rig, RigOptions
from .simtime import START_HELD, SimClock
from .udpproxy import Impairment, UdpProxy

SCENARIO_DIR = REPO / "params" / "scenarios"

# ArduSub custom-mode numbers (docs/ARCHITECTURE.md).
MODES = {"STABILIZE": 0, "ACRO": 1, "ALT_HOLD": 2, "DEPTH_HOLD": 2, "AUTO": 3, "GUIDED": 4, "CIRCLE": 7,
         "SURFACE": 9, "POSHOLD": 16, "MANUAL": 19}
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
    kind: str                 # arm | mode | param | command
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


class _Reader:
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
    r = _Reader(path)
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
        sc.extra = _plain(r.mapping(doc["experiment"], "experiment", r.line_of(doc, "experiment")))
    if "actions" in doc:
        actions = doc["actions"]
        if not isinstance(actions, list):
            r.fail(r.line_of(doc, "actions"), "actions must be a list")
        last = 0.0
        for item in actions:
            line = getattr(item, "line", getattr(actions, "line", 0))
            a = r.mapping(item, "an action", line, {"at_s", "arm", "mode", "param", "command", "expect"})
            kinds = [k for k in ("arm", "mode", "param", "command") if k in a]
            if len(kinds) != 1:
                r.fail(line, "an action needs exactly one of arm, mode, param, command")
            if "at_s" not in a:
                r.fail(line, "an action needs at_s (simulated seconds)")
            at = float(r.number(a, "at_s", "action", minimum=0.0))
            if at < last:
                r.fail(r.line_of(a, "at_s"), f"actions must be in time order ({at:g} s after {last:g} s)")
            last = at
            kind = kinds[0]
            value = a[kind]
            vline = r.line_of(a, kind)
            if kind == "arm":
                if not isinstance(value, bool):
                    r.fail(vline, "arm must be true or false")
            elif kind == "mode":
                if isinstance(value, str):
                    if value.upper() not in MODES:
                        r.fail(vline, f"unknown mode {value!r} (known: {', '.join(MODES)})")
                    value = MODES[value.upper()]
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
                if kind == "param":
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
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    return SCENARIO_DIR / f"{name_or_path}.yaml"


# -- running --------------------------------------------------------------------
class ProxiedRig(Rig):
    """A Rig whose autopilot reaches sitl and/or the ground station through UdpProxy impairments."""

    def __init__(self, options: RigOptions, sim_link: tuple | None = None, gcs_link: tuple | None = None,
                 proxy_seed: int = 0, max_wall_s: float = 600.0):
        super().__init__(options)
        self.sim_proxy = self.gcs_proxy = None
        if sim_link is not None:
            self.sim_proxy = UdpProxy(("127.0.0.1", 0), ("127.0.0.1", self.sim_port), sim_link[0], sim_link[1],
                                      seed=proxy_seed, max_wall_s=max_wall_s)
        if gcs_link is not None:
            # up: autopilot -> ground station (telemetry, acks); down: ground station -> autopilot (commands)
            self.gcs_proxy = UdpProxy(("127.0.0.1", 0), ("127.0.0.1", self.gcs.port), gcs_link[0], gcs_link[1],
                                      seed=proxy_seed + 1, max_wall_s=max_wall_s)

    def _python(self, module: str, args: list[str]):
        if module == "autopilot":
            args = list(args)
            for flag, proxy in (("--sim", self.sim_proxy), ("--gcs", self.gcs_proxy)):
                if proxy is not None:
                    i = args.index(flag)
                    args[i + 1] = f"127.0.0.1:{proxy.port}"
        return super()._python(module, args)

    def start(self) -> ProxiedRig:
        for p in (self.sim_proxy, self.gcs_proxy):
            if p is not None:
                p.start()
        return super().start()

    def stop(self) -> None:
        super().stop()
        for p in (self.sim_proxy, self.gcs_proxy):
            if p is not None:
                p.close()

    def link_stats(self) -> dict:
        return {name: p.stats() for name, p in (("sim", self.sim_proxy), ("gcs", self.gcs_proxy)) if p is not None}


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def _figure_values(crit: Criterion, truth: list, stats: dict) -> list[float]:
    if crit.figure == "lockstep_timeouts":
        return [float(stats.get("lockstep_timeouts", math.nan))]
    if crit.figure == "sim_time_s":
        return [truth[-1][0] if truth else 0.0]
    window = [s for s in truth if crit.after_s - 1e-9 <= s[0] <= crit.before_s + 1e-9]
    if crit.figure == "depth_m":
        return [d for _, d, _ in window]
    if crit.figure == "depth_error_m":
        return [abs(d - crit.target) for _, d, _ in window]
    if crit.figure == "heading_deg":
        return [math.degrees(y) % 360.0 for _, _, y in window]
    return [abs(_wrap_deg(math.degrees(y) - crit.target)) for _, _, y in window]   # heading_error_deg


def judge(crit: Criterion, truth: list, stats: dict) -> dict:
    values = _figure_values(crit, truth, stats)
    out = {"criterion": crit.describe(), "line": crit.line, "samples": len(values)}
    if not values or any(math.isnan(v) for v in values):
        out.update(ok=False, why="no samples in the window")
        return out
    lo, hi = min(values), max(values)
    out.update(min=lo, max=hi)
    ok = (crit.min is None or lo >= crit.min) and (crit.max is None or hi <= crit.max)
    out["ok"] = bool(ok)
    return out


def _param_set(gcs, name: str, value: float, timeout_s: float = 3.0, retries: int = 5) -> tuple[bool, str]:
    """PARAM_SET as REAL32, retried until a PARAM_VALUE with that name (and value) comes back."""
    from pymavlink.dialects.v20 import common as mavlink

    from .gcs import AUTOPILOT_COMPONENT, LinkTimeout

    for _ in range(retries):
        gcs.send(gcs.mav.param_set_encode(1, AUTOPILOT_COMPONENT, name.encode(), float(value),
                                          mavlink.MAV_PARAM_TYPE_REAL32))
        try:
            pv = gcs.wait_message("PARAM_VALUE", timeout_s / retries,
                                  condition=lambda m: m.param_id.rstrip("\x00") == name)
        except LinkTimeout:
            continue
        if abs(pv.param_value - value) <= 1e-6 * max(1.0, abs(value)):
            return True, f"{name} = {pv.param_value:g}"
        return False, f"{name} refused, still {pv.param_value:g}"
    return False, f"no PARAM_VALUE for {name}"


def param_set(gcs, name: str, value: float, timeout_s: float = 3.0, retries: int = 5) -> tuple[bool, str]:
    """PARAM_SET over ``gcs`` (a tools.gcs.GroundStation), retried; (accepted, text)."""
    return _param_set(gcs, name, value, timeout_s, retries)


def param_get(gcs, name: str, timeout_s: float = 3.0, retries: int = 5) -> float | None:
    """PARAM_REQUEST_READ by name, retried; the value, or None when nothing answered."""
    from .gcs import AUTOPILOT_COMPONENT, LinkTimeout

    for _ in range(retries):
        gcs.send(gcs.mav.param_request_read_encode(1, AUTOPILOT_COMPONENT, name.encode(), -1))
        try:
            return gcs.wait_message("PARAM_VALUE", timeout_s / retries,
                                    condition=lambda m: m.param_id.rstrip("\x00") == name).param_value
        except LinkTimeout:
            continue
    return None


def upload_mission(gcs, items: list, timeout_s: float = 20.0, silence_s: float = 0.5) -> int | None:
    """Upload MISSION_ITEM_INT messages (seq 0..n-1) the way MAVSDK does: MISSION_COUNT, then
    answer every MISSION_REQUEST_INT, until MISSION_ACK. Through a lossy link the vehicle
    re-requests what it missed; the client resends the count (or the last item) after
    ``silence_s`` without an answer. Returns the ack's MAV_MISSION_RESULT, or None on timeout."""
    from .gcs import AUTOPILOT_COMPONENT

    state = {"ack": None, "request": None}

    def grab(m):
        if m.get_srcComponent() != AUTOPILOT_COMPONENT:
            return
        if m.get_type() == "MISSION_ACK" and m.mission_type == 0:
            state["ack"] = m.type
        elif m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and m.mission_type == 0:
            state["request"] = m.seq

    gcs.handlers.append(grab)
    try:
        deadline = time.monotonic() + timeout_s
        last_sent = None
        started = False
        quiet_since = time.monotonic()
        while time.monotonic() < deadline:
            if state["ack"] is not None:
                return state["ack"]
            seq, state["request"] = state["request"], None
            if seq is not None and 0 <= seq < len(items):
                started = True
                gcs.send(items[seq])
                last_sent = items[seq]
                quiet_since = time.monotonic()
            elif time.monotonic() - quiet_since > silence_s:
                # Nothing heard: the count (or our last item, or its ack) was lost.
                if not started:
                    gcs.send(gcs.mav.mission_count_encode(1, AUTOPILOT_COMPONENT, len(items), 0))
                elif last_sent is not None:
                    gcs.send(last_sent)              # a duplicate makes the vehicle repeat its request / ack
                quiet_since = time.monotonic()
            gcs.poll(0.02)
        return None
    finally:
        gcs.handlers.remove(grab)


def mission_count(gcs, timeout_s: float = 5.0, retries: int = 5) -> int | None:
    """MISSION_REQUEST_LIST -> MISSION_COUNT.count (the download is then cancelled with an ack)."""
    from pymavlink.dialects.v20 import common as mavlink

    from .gcs import AUTOPILOT_COMPONENT, LinkTimeout

    for _ in range(retries):
        gcs.send(gcs.mav.mission_request_list_encode(1, AUTOPILOT_COMPONENT, 0))
        try:
            n = gcs.wait_message("MISSION_COUNT", timeout_s / retries).count
        except LinkTimeout:
            continue
        gcs.send(gcs.mav.mission_ack_encode(1, AUTOPILOT_COMPONENT, mavlink.MAV_MISSION_OPERATION_CANCELLED, 0))
        return n
    return None


def waypoints(n: int, depth_m: float = 5.0, lat_deg: float = 63.44, lon_deg: float = 10.40, mav=None) -> list:
    """n NAV_WAYPOINT MISSION_ITEM_INT messages 10 m apart northwards, at depth_m."""
    from pymavlink.dialects.v20 import common as mavlink

    return [mavlink.MAVLink_mission_item_int_message(
        1, 1, seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_NAV_WAYPOINT, int(seq == 0), 1,
        0.0, 2.0, 0.0, math.nan, int(round((lat_deg + seq * 9e-5) * 1e7)), int(round(lon_deg * 1e7)), -depth_m, 0)
        for seq in range(n)]


def _perform(rig: Rig, action: Action, clock: SimClock) -> tuple[bool, str]:
    from pymavlink.dialects.v20 import common as mavlink

    from .gcs import LinkTimeout

    gcs = rig.gcs
    try:
        if action.kind == "arm":
            if action.value and action.expect == RESULTS["ACCEPTED"]:
                clock.arm_when_ready()
                result = RESULTS["ACCEPTED"]
            else:
                result = gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if action.value else 0.0)
        elif action.kind == "mode":
            result = gcs.set_mode(action.value)
        elif action.kind == "command":
            cid, ps = action.value
            result = gcs.command(cid, *ps)
        else:
            msgs = []
            ok = True
            for name, value in action.value.items():
                good, text = _param_set(gcs, name, value)
                ok &= good
                msgs.append(text)
            return ok, "; ".join(msgs)
    except (LinkTimeout, TimeoutError) as exc:
        return False, str(exc)
    ok = result == action.expect
    names = {v: k for k, v in RESULTS.items()}
    return ok, f"result {names.get(result, result)}" + ("" if ok else f", expected {names.get(action.expect)}")


def _sitl_has_faults_option() -> bool:
    from sitl.cli import build_parser

    return any("--faults" in a.option_strings for a in build_parser()._actions)


def run_scenario(path, tlog=None, wall_timeout_s: float | None = None, *, seed: int | None = None,
                 perturb: str | None = None, params: dict | None = None, current: str | None = None) -> dict:
    """Run one scenario file end to end; returns its figures, criteria and ``ok``.

    ``seed`` (sensor noise) and ``perturb`` (sitl's plant draw, ``SEED[:SCALE]``) override the file's,
    ``params`` is merged over the file's ``params:``, ``current`` ("N,E,D" m/s) is sitl's sea current.

    Raises ScenarioError for a bad file; a run that fails (an action refused,
    a criterion missed, the simulation stalled) returns ``ok: False`` with the reason.
    """
    sc = load_scenario(resolve(path))
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ScenarioError(f"seed {seed!r} must be a non-negative integer")
        sc.seed = seed
    if perturb is not None:
        try:
            sc.perturb = check_perturb(perturb)
        except ValueError as exc:
            raise ScenarioError(f"perturb: {exc}") from None
    sc.params.update(params or {})
    sitl_args = ["--depth", str(sc.initial_depth_m), "--heading", str(sc.initial_heading_deg), *sc.sitl_args]
    if current is not None:
        sitl_args += ["--current", current]
    if sc.sitl_timeout_s is not None:
        sitl_args += ["--timeout", str(sc.sitl_timeout_s)]
    if sc.perturb is not None:
        sitl_args += ["--perturb", sc.perturb]
    tmp = None
    if sc.faults is not None:
        if not _sitl_has_faults_option():
            raise ScenarioError(f"{sc.path}: this sitl has no --faults option (fault schedules need branch sitl)")
        fault_file = sc.faults
        if isinstance(sc.faults, list):
            tmp = tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False)
            yaml.safe_dump(_plain(sc.faults), tmp)
            tmp.close()
            fault_file = tmp.name
        sitl_args += ["--faults", str(fault_file)]
    judge_fn = None
    tlog_tmp = None
    if sc.judge is not None:
        import importlib

        module, _, fn = sc.judge.rpartition(".")
        try:
            judge_fn = getattr(importlib.import_module(module), fn)
        except (ImportError, AttributeError) as exc:
            raise ScenarioError(f"{sc.path}: judge {sc.judge!r}: {exc}") from None
        if tlog is None:
            tlog_tmp = tempfile.TemporaryDirectory(prefix="auv-judge-")
            tlog = str(Path(tlog_tmp.name) / "run.tlog")
    options = RigOptions(vehicle=sc.vehicle, duration_s=sc.duration_s, seed=sc.seed, params=dict(sc.params),
                         sitl_args=sitl_args, tlog=tlog)
    options.sitl_args += START_HELD                # actions on simulated time (tools/simtime.py)
    rig = ProxiedRig(options, sc.sim_link, sc.gcs_link, proxy_seed=sc.seed)
    clock = SimClock(rig)
    wall_timeout_s = wall_timeout_s or max(120.0, sc.duration_s * 3)
    done, failures = [], []
    stats: dict = {}
    t_wall = time.monotonic()
    try:
        with rig:
            rig.gcs.wait_autopilot(60.0)           # a loaded machine starts the autopilot slowly
            for action in sc.actions:
                clock.hold_at(action.at_s, wall_timeout_s=wall_timeout_s)
                ok, text = _perform(rig, action, clock)
                done.append({"at_s": action.at_s, "done_at_s": clock.held_s, "kind": action.kind, "ok": ok, "result": text,
                             "line": action.line})
                if not ok:
                    failures.append(f"line {action.line}: {action.kind} failed: {text}")
            clock.release()
            rig.run_until(sc.duration_s, wall_timeout_s=wall_timeout_s)
            stats = rig.wait_sitl(timeout_s=wall_timeout_s)
    except (TimeoutError, OSError, RuntimeError) as exc:
        failures.append(f"run: {exc}")
        rig.stop()
        tail = rig.stderr().strip().splitlines()[-6:]
        failures += [f"  {line}" for line in tail]
    finally:
        if tmp is not None:
            Path(tmp.name).unlink(missing_ok=True)
    truth = rig.truth
    verdicts = [judge(c, truth, stats) for c in sc.criteria]
    failures += [f"line {v['line']}: {v['criterion']} failed ({v.get('why') or 'min %.4g, max %.4g' % (v['min'], v['max'])})"
                 for v in verdicts if not v["ok"]]
    final = truth[-1] if truth else (0.0, math.nan, math.nan)
    judged: dict = {}
    if judge_fn is not None:
        try:
            if not failures:
                judged = judge_fn(sc, {"truth": truth, "sitl": stats, "statustexts": list(rig.gcs.statustexts)}, tlog)
                if not judged.get("ok", False):
                    failures += [f"judge: {f}" for f in judged.get("failures", [])] or ["judge: not ok"]
        finally:
            if tlog_tmp is not None:
                tlog_tmp.cleanup()
    out = {
        "scenario": sc.name,
        "path": str(sc.path),
        "seed": sc.seed,
        "perturb": sc.perturb,
        "sim_time_s": final[0],
        "wall_time_s": time.monotonic() - t_wall,
        "final_depth_m": final[1],
        "final_heading_deg": math.degrees(final[2]) % 360.0 if math.isfinite(final[2]) else math.nan,
        "lockstep_timeouts": stats.get("lockstep_timeouts", -1),
        "sitl": stats,
        "link": rig.link_stats(),
        "actions": done,
        "criteria": verdicts,
        "failures": failures,
        "ok": not failures and bool(stats),
    }
    out.update({k: v for k, v in judged.items() if k not in ("ok", "failures")})
    return out


def _plain(obj):
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_plain(v) for v in obj]
    return obj


def print_human(result: dict, out=sys.stdout) -> None:
    verdict = "PASS" if result["ok"] else "FAIL"
    print(f"{verdict} {result['scenario']}: {result['sim_time_s']:.1f} s simulated in {result['wall_time_s']:.1f} s; "
          f"final depth {result['final_depth_m']:.3f} m, heading {result['final_heading_deg']:.2f} deg; "
          f"{result['lockstep_timeouts']} lockstep timeouts", file=out)
    for a in result["actions"]:
        print(f"  action line {a['line']}: {a['kind']} at {a['done_at_s']:.1f} s: {a['result']}", file=out)
    for v in result["criteria"]:
        span = f"min {v['min']:.4g}, max {v['max']:.4g}" if "min" in v else v.get("why", "")
        print(f"  {'ok  ' if v['ok'] else 'FAIL'} line {v['line']}: {v['criterion']}: {span}", file=out)
    for line in result.get("figures_text", []):
        print(f"  {line}", file=out)
    for f in result["failures"]:
        print(f"  failure: {f}", file=out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.scenario", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", help="a scenario file, or a name under params/scenarios/")
    p.add_argument("--tlog", default=None)
    p.add_argument("--json", action="store_true")
    p.add_argument("--seed", type=int, default=None, help="sensor noise seed (overrides the file's seed:)")
    p.add_argument("--perturb", default=None, metavar="SEED[:SCALE]",
                   help="sitl's plant draw (overrides the file's perturb:)")
    p.add_argument("--current", default=None, metavar="N,E,D", help="sea current (m/s)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    args = p.parse_args(argv)
    try:
        from .campaign.cli import parse_params
        from .campaign.spec import SpecError

        try:
            params = parse_params(args.param)
        except SpecError as exc:
            raise ScenarioError(str(exc)) from None
        result = run_scenario(args.scenario, tlog=args.tlog, seed=args.seed, perturb=args.perturb,
                              params=params, current=args.current)
    except ScenarioError as exc:
        print(f"scenario: {exc}", file=sys.stderr)
        return 2
    print_human(result)
    if args.json:
        print(json.dumps(result, default=str))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
