"""Control laws on the simulated Arctic AUV (seed 001 sections 6-7): overshoot,
2 % settling time, IAE and control effort of the fixed PID, the self-tuning
PID and the predictive PID on a heading and a depth step series, on the
nominal vehicle and with the yaw inertia and yaw damping both changed by
+/-30 % (a vehicle-file variant: N_r, N_rr, I_z and N_rdot scaled; tau stays,
the yaw gain K changes by 1/(1 +/- 0.3)). The adaptive laws should hold their
figures across the variants; the fixed PID should not.

    python -m tools.bench.control [--json] [--quick]     or     auv bench control [--json]

A benchmark, not a test (CI does not run it): about 15 lockstep runs of
300-400 simulated seconds, 5-10 minutes on a loaded 2-core machine. Figures are
per-step means over the judged steps (tools.experiments.judge_steps on each
run's .tlog; heading from the vehicle's own ATTITUDE, depth from its
GLOBAL_POSITION_INT). Heading IAE in deg s, depth IAE in m s; effort in
control unit s. No targets: the result is the table (``ok`` is always true).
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
HEADING_LAWS = {"fixed": 0, "selftuning": 1, "predictive": 2}
DEPTH_LAWS = {"fixed": 0, "selftuning": 1}
VARIANTS = {"nominal": 1.0, "yaw+30%": 1.3, "yaw-30%": 0.7}


def vehicle_variant(factor: float, directory: Path) -> str:
    """arctic.yaml with yaw inertia (I_z, N_rdot) and yaw damping (N_r, N_rr) times ``factor``."""
    doc = yaml.safe_load(VEHICLE.read_text())
    if factor != 1.0:
        rb, hd = doc["rigid_body"], doc["hydrodynamics"]
        rb["inertia_kg_m2"][2] *= factor
        hd["added_mass"]["N_rdot"] *= factor
        hd["linear_damping"]["N_r"] *= factor
        hd["quadratic_damping"]["N_rr"] *= factor
        doc["name"] = f"arctic-yaw{factor:g}"
    p = directory / f"arctic-yaw{factor:g}.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return str(p)


def heading_scenario(vehicle: str, law: int, quick: bool) -> dict:
    warm = [(20, 243.0), (50, 223.0), (80, 203.0), (110, 223.0)]
    steps = [(150, 243.0), (210, 223.0), (270, 203.0), (330, 223.0)]
    if quick:
        steps = steps[:2]
    end = steps[-1][0] + 60
    return {
        "name": f"bench-heading-law{law}", "vehicle": vehicle, "duration_s": end, "seed": 0,
        "initial": {"depth_m": 5.0, "heading_deg": 223.0}, "sitl_args": ["--current", "0.2,0.1,0"],
        "params": {"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 223.0, "HDG_LAW": law, **HEADING_PD},
        "actions": [{"at_s": 0, "command": {"id": 511, "params": [251, 100000]}},
                    {"at_s": 0, "arm": True}, {"at_s": 0, "mode": "ALT_HOLD"}]
                   + [{"at_s": t, "param": {"DH_HEADING_DEG": h}} for t, h in warm + steps],
        "judge": "tools.experiments.judge_steps",
        "experiment": {"loop": "heading", "judged_after_s": 145},
        "pass": [{"sim_time_s": {"min": end - 0.1}}],
    }


def depth_scenario(vehicle: str, law: int, quick: bool) -> dict:
    warm = [(20, 5.2), (45, 4.8), (70, 5.0)]
    steps = [(100, 5.2), (140, 5.0), (180, 4.8), (220, 5.0)]      # 0.2 m: DEP_KP 600 x 0.2 < 160 N
    if quick:
        steps = steps[:2]
    end = steps[-1][0] + 40
    return {
        "name": f"bench-depth-law{law}", "vehicle": vehicle, "duration_s": end, "seed": 0,
        "initial": {"depth_m": 5.0, "heading_deg": 100.0},
        "params": {"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 100.0, "DEP_LAW": law},
        "actions": [{"at_s": 0, "command": {"id": 511, "params": [251, 100000]}},
                    {"at_s": 0, "command": {"id": 511, "params": [33, 50000]}},
                    {"at_s": 0, "arm": True}, {"at_s": 0, "mode": "ALT_HOLD"}]
                   + [{"at_s": t, "param": {"DH_DEPTH_M": d}} for t, d in warm + steps],
        "judge": "tools.experiments.judge_steps",
        "experiment": {"loop": "depth", "judged_after_s": 95},
        "pass": [{"sim_time_s": {"min": end - 0.1}}],
    }


def _run(doc: dict, directory: Path) -> dict:
    from tools.scenario import run_scenario

    p = directory / f"{doc['name']}.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    res = run_scenario(p)
    keys = ("overshoot_pct", "settling_s", "iae", "effort", "saturated", "law_share")
    row = {k: res.get(k) for k in keys}
    for k, v in row.items():
        if isinstance(v, float) and not math.isfinite(v):
            row[k] = None              # never settled (or no figure): null in the JSON
    return {"ok": res["ok"], "failures": res["failures"], **row}


def run(quick: bool = False) -> dict:
    rows = []
    with tempfile.TemporaryDirectory(prefix="auv-bench-control-") as d:
        d = Path(d)
        for variant, factor in VARIANTS.items():
            vehicle = vehicle_variant(factor, d)
            for name, law in HEADING_LAWS.items():
                rows.append({"loop": "heading", "variant": variant, "law": name,
                             **_run(heading_scenario(vehicle, law, quick), d)})
            if factor == 1.0:          # the yaw variants do not touch the depth loop
                for name, law in DEPTH_LAWS.items():
                    rows.append({"loop": "depth", "variant": variant, "law": name,
                                 **_run(depth_scenario(vehicle, law, quick), d)})
    spread = {}
    for law in HEADING_LAWS:
        v = [r["iae"] for r in rows if r["loop"] == "heading" and r["law"] == law and r["iae"] is not None]
        if v and min(v) > 0:
            spread[law] = max(v) / min(v)          # IAE max/min across the yaw variants
    return {"rows": rows, "heading_iae_spread": spread, "ok": True}


def _f(v, fmt):
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def print_human(result: dict, out=sys.stdout) -> None:
    print(f"{'loop':<8} {'variant':<9} {'law':<11} {'overshoot %':>11} {'settle 2% s':>11} {'IAE':>9} "
          f"{'effort':>9} {'sat':>4}  law share (fixed/st/pp)  run", file=out)
    for r in result["rows"]:
        sh = r.get("law_share") or {}
        share = "/".join(f"{sh.get(k, 0):.2f}" for k in ("fixed", "selftuning", "predictive"))
        print(f"{r['loop']:<8} {r['variant']:<9} {r['law']:<11} {_f(r['overshoot_pct'], '11.2f')} "
              f"{_f(r['settling_s'], '11.1f')} {_f(r['iae'], '9.2f')} {_f(r['effort'], '9.0f')} "
              f"{'yes' if r['saturated'] else 'no':>4}  {share:<24} {'ok' if r['ok'] else 'FAILED: ' + '; '.join(r['failures'])}",
              file=out)
    for law, s in result["heading_iae_spread"].items():
        print(f"heading IAE max/min over the yaw variants, {law}: {s:.2f}", file=out)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    result = run(quick="--quick" in argv)
    print_human(result)
    if "--json" in argv:
        print(json.dumps(result, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
