"""Running a scenario: the rig, the ground-station actions on simulated time, the result.

``run_scenario(path) -> dict`` starts sitl and the autopilot with tools.harness.Rig (lockstep,
free loopback ports), optionally through tools.udpproxy link impairments, performs the actions at
their simulated times (tools/simtime.py) with the ground-station client (tools/mavclient.py),
judges the run (tools/scenario/judge.py) and returns the figures with an ``ok`` flag.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import yaml
from pymavlink.dialects.v20 import common as mavlink

from ..harness import ChildExited, ProxiedRig, Rig, RigOptions
from ..mavclient import NoVehicle, Refused
from ..simtime import START_HELD, SimClock
from . import judge
from .schema import RESULTS, Action, ScenarioError, check_perturb, load_scenario, plain, resolve


def perform(rig: Rig, action: Action, clock: SimClock) -> tuple[bool, str]:
    """One action through the ground-station client: (as expected, what happened)."""
    if action.kind == "gcs_heartbeat":
        rig.gcs.heartbeat = bool(action.value)               # a lost (or restored) ground station
        return True, "heartbeat " + ("on" if action.value else "off")
    try:
        with rig.gcs.client() as client:
            if action.kind == "arm":
                if action.value and action.expect == RESULTS["ACCEPTED"]:
                    clock.arm_when_ready()
                    result = RESULTS["ACCEPTED"]
                else:
                    result = client.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if action.value else 0.0)
            elif action.kind == "mode":
                result = client.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                        action.value)
            elif action.kind == "command":
                cid, ps = action.value
                result = client.command(cid, *ps)
            else:
                ok, texts = True, []
                for name, value in action.value.items():
                    try:
                        texts.append(f"{name} = {client.param_set(name, value, timeout_s=3.0, retries=5):g}")
                    except Refused as exc:
                        ok = False
                        texts.append(str(exc))
                return ok, "; ".join(texts)
    except (NoVehicle, TimeoutError) as exc:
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
            yaml.safe_dump(plain(sc.faults), tmp)
            tmp.close()
            fault_file = tmp.name
        sitl_args += ["--faults", str(fault_file)]
    judge_fn = judge.judge_function(sc)
    tlog_tmp = None
    if judge_fn is not None and tlog is None:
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
                ok, text = perform(rig, action, clock)
                done.append({"at_s": action.at_s, "done_at_s": clock.held_s, "kind": action.kind, "ok": ok,
                             "result": text, "line": action.line})
                if not ok:
                    failures.append(f"line {action.line}: {action.kind} failed: {text}")
            clock.release()
            rig.run_until(sc.duration_s, wall_timeout_s=wall_timeout_s)
            stats = rig.wait_sitl(timeout_s=wall_timeout_s)
    except (TimeoutError, OSError, RuntimeError) as exc:
        failures.append(f"run: {exc}")
        rig.stop()
        if not isinstance(exc, ChildExited):             # that one names the child and its stderr already
            tail = rig.stderr().strip().splitlines()[-6:]
            failures += [f"  {line}" for line in tail]
    finally:
        if tmp is not None:
            Path(tmp.name).unlink(missing_ok=True)
    truth = rig.truth
    verdicts = [judge.verdict(c, truth, stats) for c in sc.criteria]
    failures += [judge.failure_text(v) for v in verdicts if not v["ok"]]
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
