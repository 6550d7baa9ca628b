"""Control laws on the simulated Arctic AUV (seed 001 sections 6-7): overshoot,
2 % settling time, IAE and control effort of the delay-tuned fixed PID (the
defaults in params/autopilot.yaml), the paper's PD, the self-tuning PID and the
predictive PID on a heading step series, and the fixed and self-tuning depth
laws, each flown against plants drawn by sitl (``--perturb N``, N = 0 .. draws-1:
+/-20 % hydrodynamics, +/-10 % thrust, dead time 3.0 +/- 0.5 s, buoyancy 2.7 +/-
1.5 N; docs/PLANT.md section 10). The autopilot flies its own nominal model
(params/frames/arctic.yaml) in every run: no run knows its plant. Each row is
the mean and the worst over the draws, judged on sitl's ground truth
(tools.experiments.judge_steps on HIL_STATE_QUATERNION).

    python -m tools.bench.control [--json] [--quick] [--draws N]   or   auv bench control [--json]

A benchmark, not a test (CI does not run it): 6 laws x N draws (default 5)
lockstep runs of 300-400 simulated seconds, tens of minutes on a loaded 2-core
machine. Heading IAE in deg s, depth IAE in m s; effort in control unit s. No
targets: the result is the table (``ok`` is always true).
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

import yaml

from sitl.files import VEHICLE_DIR

VEHICLE = VEHICLE_DIR / "arctic.yaml"
# The paper's PD in HDG_* / DEP_* SI units (params/scenarios/ident-*.yaml).
HEADING_PD = {"HDG_KP": 11.238, "HDG_KD": 22.476, "HDG_KI": 0.0}
# law name -> (HDG_LAW, parameters over the defaults); "fixed" is the delay-tuned default PID.
HEADING_LAWS = {"fixed": (0, {}), "paper-pd": (0, HEADING_PD), "selftuning": (1, HEADING_PD),
                "predictive": (2, HEADING_PD)}
DEPTH_LAWS = {"fixed": 0, "selftuning": 1}
FIGURES = ("overshoot_pct", "settling_s", "iae", "effort")


def _step_scenario(loop: str, vehicle: str, law: int, steps: list, end_s: float, judged_after_s: float,
                   heading_deg: float, params: dict, streams: list, sitl_args: list) -> dict:
    """A set-point step series in ALT_HOLD as a scenario document: warm-up and judged steps of
    ``DH_HEADING_DEG`` or ``DH_DEPTH_M``, the loop's telemetry streamed (MAV_CMD_SET_MESSAGE_INTERVAL)."""
    name = "DH_HEADING_DEG" if loop == "heading" else "DH_DEPTH_M"
    return {
        "name": f"bench-{loop}-law{law}", "vehicle": vehicle, "duration_s": end_s, "seed": 0,
        "initial": {"depth_m": 5.0, "heading_deg": heading_deg}, "sitl_args": sitl_args,
        "params": {"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": heading_deg, **params},
        "actions": [{"at_s": 0, "command": {"id": 511, "params": [msg_id, interval_us]}}
                    for msg_id, interval_us in streams]
                   + [{"at_s": 0, "arm": True}, {"at_s": 0, "mode": "ALT_HOLD"}]
                   + [{"at_s": t, "param": {name: v}} for t, v in steps],
        "judge": "tools.experiments.judge_steps",
        "experiment": {"loop": loop, "judged_after_s": judged_after_s},
        "pass": [{"sim_time_s": {"min": end_s - 0.1}}],
    }


def heading_scenario(vehicle: str, law: int, quick: bool, params: dict | None = None) -> dict:
    warm = [(20, 243.0), (50, 223.0), (80, 203.0), (110, 223.0)]
    steps = [(150, 243.0), (210, 223.0), (270, 203.0), (330, 223.0)]
    if quick:
        steps = steps[:2]
    return _step_scenario("heading", vehicle, law, warm + steps, steps[-1][0] + 60, 145, 223.0,
                          {"HDG_LAW": law, **(params or {})}, [(251, 100000)], ["--current", "0.2,0.1,0"])


def depth_scenario(vehicle: str, law: int, quick: bool) -> dict:
    warm = [(20, 5.2), (45, 4.8), (70, 5.0)]
    steps = [(100, 5.2), (140, 5.0), (180, 4.8), (220, 5.0)]      # 0.2 m: DEP_KP 600 x 0.2 < 160 N
    if quick:
        steps = steps[:2]
    return _step_scenario("depth", vehicle, law, warm + steps, steps[-1][0] + 40, 95, 100.0,
                          {"DEP_LAW": law}, [(251, 100000), (33, 50000)], [])


def _run(doc: dict, directory: Path, draw: int) -> dict:
    from tools.scenario import run_scenario

    p = directory / f"{doc['name']}.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    res = run_scenario(p, perturb=f"{draw}:1")
    keys = (*FIGURES, "saturated", "law_share")
    row = {k: res.get(k) for k in keys}
    for k, v in row.items():
        if isinstance(v, float) and not math.isfinite(v):
            row[k] = None              # never settled (or no figure): null in the JSON
    return {"ok": res["ok"], "failures": res["failures"], **row}


def _aggregate(runs: list[dict]) -> dict:
    """Mean and worst (largest) of each figure over the draws; a figure missing in a run is its worst."""
    out = {"draws": len(runs), "ok": all(r["ok"] for r in runs),
           "failures": [f for r in runs for f in r["failures"]], "saturated": any(r["saturated"] for r in runs)}
    for k in FIGURES:
        v = [r[k] for r in runs if r[k] is not None]
        out[k] = sum(v) / len(v) if v else None
        out[f"{k}_worst"] = (max(v) if len(v) == len(runs) else math.inf) if v else None
    share = [r["law_share"] or {} for r in runs]
    out["law_share"] = {n: sum(s.get(n, 0.0) for s in share) / len(share)
                        for n in ("fixed", "selftuning", "predictive")}
    return out


def run(quick: bool = False, draws: int = 5) -> dict:
    rows = []
    vehicle = "arctic"
    with tempfile.TemporaryDirectory(prefix="auv-bench-control-") as d:
        d = Path(d)
        for name, (law, params) in HEADING_LAWS.items():
            runs = [_run(heading_scenario(vehicle, law, quick, params), d, k) for k in range(draws)]
            rows.append({"loop": "heading", "law": name, **_aggregate(runs)})
        for name, law in DEPTH_LAWS.items():
            runs = [_run(depth_scenario(vehicle, law, quick), d, k) for k in range(draws)]
            rows.append({"loop": "depth", "law": name, **_aggregate(runs)})
    return {"rows": rows, "draws": draws, "ok": True}


def _f(v, fmt):
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def print_human(result: dict, out=sys.stdout) -> None:
    print(f"plants drawn by sitl --perturb 0..{result['draws'] - 1}; mean / worst over the draws, on truth", file=out)
    print(f"{'loop':<8} {'law':<11} {'overshoot %':>15} {'settle 2% s':>15} {'IAE':>15} {'effort':>9} {'sat':>4}"
          f"  law share (fixed/st/pp)  runs", file=out)
    for r in result["rows"]:
        sh = r.get("law_share") or {}
        share = "/".join(f"{sh.get(k, 0):.2f}" for k in ("fixed", "selftuning", "predictive"))

        def pair(k, fmt, r=r):
            return f"{_f(r[k], fmt)} / {_f(r[k + '_worst'], fmt)}"
        print(f"{r['loop']:<8} {r['law']:<11} {pair('overshoot_pct', '.2f'):>15} {pair('settling_s', '.1f'):>15} "
              f"{pair('iae', '.1f'):>15} {_f(r['effort'], '9.0f')} {'yes' if r['saturated'] else 'no':>4}  "
              f"{share:<24} {'ok' if r['ok'] else 'FAILED: ' + '; '.join(r['failures'])}", file=out)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    draws = 5
    if "--draws" in argv:
        i = argv.index("--draws")
        try:
            draws = int(argv[i + 1])
        except (IndexError, ValueError):
            print("bench control: --draws needs a whole number >= 1", file=sys.stderr)
            return 2
        if draws < 1:
            print("bench control: --draws needs a whole number >= 1", file=sys.stderr)
            return 2
    result = run(quick="--quick" in argv, draws=draws)
    print_human(result)
    if "--json" in argv:
        print(json.dumps(result, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
