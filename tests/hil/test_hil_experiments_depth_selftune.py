"""The depth loop's online identification in flight, in the paper's units (cm, K = 0.0042 cm/s
per unit): it must become valid and hand the loop to the self-tuning PID. Shortened from the
benchmark's depth series (tools/bench/control.py): three warm-up steps under the fixed PID,
then two 0.2 m steps, judged after 95 s."""

from __future__ import annotations

from pathlib import Path

import yaml

from tools.bench.control import VEHICLE, depth_scenario
from tools.scenario import run_scenario


def test_depth_identification_becomes_valid_and_the_self_tuning_law_holds(tmp_path):
    # Over sensor seeds, not one: the identification's validity comes and goes with the noise's
    # realisation (seeds 0-7: self-tuning share 0.33, 1, 1, 1, 1, 0.71, 0.79, 1; docs/EXPERIMENTS.md).
    shares = []
    for seed in (0, 1, 2):
        doc = depth_scenario(str(VEHICLE), 1, quick=True)          # 180 s
        doc["seed"] = seed
        p = Path(tmp_path) / f"depth-selftune-{seed}.yaml"
        p.write_text(yaml.safe_dump(doc, sort_keys=False))
        res = run_scenario(p, wall_timeout_s=600)
        assert res["ok"], res["failures"]
        share = res["law_share"]["selftuning"]
        assert share > 0.25, (seed, res["law_share"])               # valid, and it took the loop
        assert len(res["steps"]) == 2
        if share >= 0.8:                                            # the self-tuning law's own steps
            for s in res["steps"]:
                assert s["overshoot_pct"] < 6.0 and s["steady_error_deg"] < 0.01, (seed, s)   # (m) 0-2.5 %, 1 mm
        shares.append(share)
    assert sum(shares) / len(shares) > 0.6, shares                  # measured 0.78


def test_the_control_bench_reports_the_mean_and_the_worst_draw():
    from tools.bench.control import _aggregate

    runs = [{"ok": True, "failures": [], "saturated": False, "law_share": {"fixed": 1.0},
             "overshoot_pct": o, "settling_s": s, "iae": 10.0, "effort": 5.0} for o, s in ((1.0, 20.0), (3.0, None))]
    row = _aggregate(runs)
    assert row["overshoot_pct"] == 2.0 and row["overshoot_pct_worst"] == 3.0
    assert row["settling_s"] == 20.0 and row["settling_s_worst"] == float("inf")   # one draw never settled
    assert row["draws"] == 2 and row["law_share"]["fixed"] == 1.0
