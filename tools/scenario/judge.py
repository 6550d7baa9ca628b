"""Judging a scenario run: its ``pass:`` criteria on sitl's ground truth, and its ``judge:`` function.

Ground truth is what the rig records from sitl's monitor link: (time_s, depth_m, yaw_rad) samples;
``lockstep_timeouts`` comes from sitl's closing statistics.
"""

from __future__ import annotations

import importlib
import math

from .schema import Criterion, Scenario, ScenarioError


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def figure_values(crit: Criterion, truth: list, stats: dict) -> list[float]:
    """The samples of the criterion's figure inside its window."""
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


def verdict(crit: Criterion, truth: list, stats: dict) -> dict:
    """One criterion's verdict: ok, the figure's min and max in the window (or why there are none)."""
    values = figure_values(crit, truth, stats)
    out = {"criterion": crit.describe(), "line": crit.line, "samples": len(values)}
    if not values or any(math.isnan(v) for v in values):
        out.update(ok=False, why="no samples in the window")
        return out
    lo, hi = min(values), max(values)
    out.update(min=lo, max=hi)
    ok = (crit.min is None or lo >= crit.min) and (crit.max is None or hi <= crit.max)
    out["ok"] = bool(ok)
    return out


def failure_text(v: dict) -> str:
    """A failed verdict as the run's failure line."""
    why = v.get("why") or f"min {v['min']:.4g}, max {v['max']:.4g}"
    return f"line {v['line']}: {v['criterion']} failed ({why})"


def judge_function(sc: Scenario):
    """The scenario's ``judge:`` (module.function), imported; None when it names none."""
    if sc.judge is None:
        return None
    module, _, fn = sc.judge.rpartition(".")
    try:
        return getattr(importlib.import_module(module), fn)
    except (ImportError, AttributeError) as exc:
        raise ScenarioError(f"{sc.path}: judge {sc.judge!r}: {exc}") from None
