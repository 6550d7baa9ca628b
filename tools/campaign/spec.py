"""The campaign file: a product of axes, checked before anything runs.

::

    name: lawnmower-heading-gains     # the campaign id (default: the file's stem)
    scenario: lawnmower               # or a list; a name (built in or under params/scenarios/) or a YAML path
    seeds: 0-19                       # "A-B", one integer, or a list of integers (sensor noise seeds)
    plant: none                       # or a list of: none | draw | draw:SCALE
                                      #   draw: run seed N flies plant draw N (auv-sitl --perturb N:SCALE)
    current: ["0,0.3,0"]              # optional list of sea currents N,E,D (m/s); absent: the scenario's own
    params:                           # autopilot parameters: one value or a list of values each
      HDG_KP: [5, 7.9, 10]
    time_limit_s: 1800                # wall seconds per run before it is stopped and recorded as failed

A grid cell is one combination of every axis but the seed; the seeds are the
cell's repeats. A wrong file names its line: ``sweep.yaml:6: unknown parameter
'HDG_KQ'``; a value outside a parameter's declared range likewise.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..scenario.schema import Reader, ScenarioError, load_scenario, load_yaml_lines, resolve

KEYS = {"name", "scenario", "seeds", "plant", "current", "params", "time_limit_s"}
DEFAULT_TIME_LIMIT_S = 1800.0
_RANGE = re.compile(r"^\s*(\d+)\s*-\s*(\d+)\s*$")
_PLANT = re.compile(r"^(none|draw(:[0-9.eE+-]+)?)$")


class SpecError(ValueError):
    """A campaign that cannot run; the message names the file and line."""


def builtin_scenarios() -> dict:
    """Scenarios run by code (tools/scenarios_lawnmower.py) rather than by a YAML file."""
    from ..scenarios_lawnmower import SCENARIOS
    return SCENARIOS


def parse_seeds(value) -> list[int]:
    """``"0-19"``, ``7`` or ``[1, 4]`` -> the seeds; ValueError for an empty or reversed range."""
    if isinstance(value, int) and not isinstance(value, bool):
        seeds = [value]
    elif isinstance(value, str) and _RANGE.match(value):
        a, b = (int(x) for x in _RANGE.match(value).groups())
        if b < a:
            raise ValueError(f"seed range {value!r} is reversed")
        seeds = list(range(a, b + 1))
    elif isinstance(value, list) and value and all(isinstance(s, int) and not isinstance(s, bool) for s in value):
        seeds = list(value)
    else:
        raise ValueError(f"seeds must be A-B, an integer or a non-empty list of integers, got {value!r}")
    if any(s < 0 for s in seeds):
        raise ValueError("seeds must be >= 0")
    if len(set(seeds)) != len(seeds):
        raise ValueError("a seed is listed twice")
    return seeds


def perturb_for(plant: str, seed: int) -> str | None:
    """The auv-sitl --perturb value of a plant axis value for run seed ``seed`` (None: the nominal plant)."""
    if plant == "none":
        return None
    return f"{seed}:{plant[5:] or '1'}"


def sitl_has_option(flag: str) -> bool:
    from sitl.cli import build_parser
    return any(flag in a.option_strings for a in build_parser()._actions)


def param_defs() -> dict:
    """The autopilot's declared parameters (name -> ParamDef): names and ranges to check a campaign against.
    Only the declarations are read; the autopilot program is never started in this process."""
    from autopilot.app import all_param_defs
    return {d.name: d for d in all_param_defs()}


@dataclass
class Campaign:
    name: str
    scenarios: list[str]
    seeds: list[int]
    plants: list[str] = field(default_factory=lambda: ["none"])
    currents: list = field(default_factory=lambda: [None])
    params: dict = field(default_factory=dict)          # name -> list of values
    time_limit_s: float = DEFAULT_TIME_LIMIT_S
    path: Path | None = None

    def cells(self) -> list[dict]:
        """Every combination of the axes but the seed, in a stable order."""
        names = list(self.params)
        out = []
        for scenario, plant, current, *values in itertools.product(
                self.scenarios, self.plants, self.currents, *(self.params[n] for n in names)):
            out.append({"scenario": scenario, "plant": plant, "current": current,
                        "params": dict(zip(names, values, strict=True))})
        return out

    def runs(self) -> list[dict]:
        """One task per run: what tools.campaign.runner needs, JSON-plain."""
        tasks = []
        for seed, cell in itertools.product(self.seeds, self.cells()):   # seed-major: every cell early
            task = {**cell, "campaign": self.name, "seed": seed, "cell": cell_label(cell),
                    "perturb": perturb_for(cell["plant"], seed), "time_limit_s": self.time_limit_s}
            task["run_id"] = run_id(task)
            tasks.append(task)
        return tasks


def cell_label(cell: dict) -> str:
    parts = [Path(cell["scenario"]).stem]
    if cell["plant"] != "none":
        parts.append(f"plant={cell['plant']}")
    if cell["current"] is not None:
        parts.append(f"current={cell['current']}")
    parts += [f"{k}={v:g}" for k, v in cell["params"].items()]
    return " ".join(parts)


def run_id(task: dict) -> str:
    """Stable across invocations (``--resume`` finds finished runs by it)."""
    key = json.dumps({k: task[k] for k in ("scenario", "seed", "plant", "current", "params")}, sort_keys=True)
    return f"{Path(task['scenario']).stem}-s{task['seed']}-{hashlib.sha1(key.encode()).hexdigest()[:8]}"


def check_scenario(name: str, where: str) -> None:
    """Refuse (ScenarioError) a scenario that is neither built in nor a valid scenario file."""
    if name in builtin_scenarios():
        return
    path = resolve(name)
    if not path.is_file():
        known = sorted([*builtin_scenarios(), *(p.stem for p in path.parent.glob("*.yaml"))])
        raise ScenarioError(f"{where}: unknown scenario {name!r} (known: {', '.join(known)})")
    load_scenario(path)


def check_param(name, value, where: str, defs: dict) -> float:
    if name not in defs:
        raise ValueError(f"{where}: unknown parameter {name!r}")
    try:
        return defs[name].check(value)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_campaign(path) -> Campaign:
    """Parse and check a campaign file; SpecError names the bad line. Nothing runs."""
    path = Path(path)
    try:
        return _campaign(path, Reader(path), load_yaml_lines(path))
    except ScenarioError as exc:
        raise SpecError(str(exc)) from None


def _campaign(path: Path, r: Reader, doc) -> Campaign:
    r.mapping(doc, "the campaign", 1, KEYS)
    for key in ("scenario", "seeds"):
        if key not in doc:
            r.fail(doc.line, f"{key} is required")
    c = Campaign(name=str(doc.get("name", path.stem)), scenarios=[], seeds=[], path=path)
    line = r.line_of(doc, "scenario")
    scenarios = doc["scenario"] if isinstance(doc["scenario"], list) else [doc["scenario"]]
    for s in scenarios:
        if not isinstance(s, str):
            r.fail(line, f"a scenario is a name or a path, got {s!r}")
        ref = s
        if s.endswith((".yaml", ".yml")) and not Path(s).is_absolute():
            ref = str((path.parent / s).resolve())
        check_scenario(ref, f"{path}:{line}")
        c.scenarios.append(ref)
    try:
        c.seeds = parse_seeds(doc["seeds"])
    except ValueError as exc:
        r.fail(r.line_of(doc, "seeds"), str(exc))
    if "plant" in doc:
        line = r.line_of(doc, "plant")
        plants = doc["plant"] if isinstance(doc["plant"], list) else [doc["plant"]]
        c.plants = []
        for p in plants:
            p = "none" if p is None else str(p)
            if not _PLANT.match(p):
                r.fail(line, f"plant {p!r}: expected none, draw or draw:SCALE")
            if p != "none" and sitl_has_option("--perturb"):
                from sitl.perturb import parse_perturb
                try:
                    parse_perturb(perturb_for(p, 0))
                except ValueError as exc:
                    r.fail(line, f"plant {p!r}: {exc}")
            c.plants.append(p)
        if any(p != "none" for p in c.plants) and not sitl_has_option("--perturb"):
            r.fail(line, "this sitl has no --perturb option (plant draws); only plant: none can run")
    if "current" in doc:
        line = r.line_of(doc, "current")
        currents = doc["current"] if isinstance(doc["current"], list) else [doc["current"]]
        c.currents = []
        for cur in currents:
            parts = str(cur).split(",")
            try:
                vec = [float(x) for x in parts]
            except ValueError:
                vec = []
            if len(vec) != 3 or not all(math.isfinite(v) for v in vec):
                r.fail(line, f"current {cur!r}: expected N,E,D in m/s")
            c.currents.append(",".join(f"{v:g}" for v in vec))
    if "params" in doc:
        pm = r.mapping(doc["params"], "params", r.line_of(doc, "params"))
        defs = param_defs()
        for name, values in pm.items():
            line = r.line_of(pm, name)
            values = values if isinstance(values, list) else [values]
            if not values:
                r.fail(line, f"{name}: no values")
            try:
                c.params[name] = [check_param(name, v, f"{path}:{line}", defs) for v in values]
            except ValueError as exc:
                raise SpecError(str(exc)) from None
    if "time_limit_s" in doc:
        c.time_limit_s = float(r.number(doc, "time_limit_s", "campaign", minimum=1.0))
    return c
