"""``python -m tools.scenario FILE`` (``auv run --scenario FILE``): run one scenario, print its verdict."""

from __future__ import annotations

import argparse
import json
import sys

from .run import run_scenario
from .schema import ScenarioError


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
    p = argparse.ArgumentParser(prog="python -m tools.scenario",
                                description="Run a HIL scenario file: fly it, judge it from ground truth.")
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
        from ..campaign.cli import parse_params
        from ..campaign.spec import SpecError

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
