"""Scenario files (tools/scenario/): the shipped dive-hold, bad files, failing criteria."""

import json
import subprocess
import sys
import textwrap

import pytest

from tools.files import SCENARIO_DIR
from tools.harness import REPO
from tools.scenario import ScenarioError, load_scenario, run_scenario


def test_dive_hold_scenario_passes(tmp_path):
    result = run_scenario("dive-hold", tlog=tmp_path / "dive.tlog")
    assert result["ok"], result["failures"]
    assert result["sim_time_s"] == pytest.approx(90.0, abs=0.1)
    assert [a["kind"] for a in result["actions"]] == ["arm", "mode"] and all(a["ok"] for a in result["actions"])
    by_name = {v["criterion"].split()[0]: v for v in result["criteria"]}
    assert by_name["depth_error_m"]["max"] <= 0.2 and by_name["depth_error_m"]["samples"] >= 290
    assert by_name["heading_error_deg"]["max"] <= 3.0
    assert result["lockstep_timeouts"] == 0
    assert (tmp_path / "dive.tlog").stat().st_size > 10_000


def _write(tmp_path, text: str):
    p = tmp_path / "s.yaml"
    p.write_text(textwrap.dedent(text).lstrip())
    return p


BAD = [
    ("duration_s: 10\ninitial: {dpeth_m: 3}\n", 2, "unknown key 'dpeth_m'"),
    ("duration_s: 10\nactions:\n  - {at_s: 0, mode: WARP}\n", 3, "unknown mode 'WARP'"),
    ("duration_s: 10\nactions:\n  - {at_s: 5, arm: true}\n  - {at_s: 1, arm: false}\n", 4, "time order"),
    ("duration_s: 10\npass:\n  - depth_error_m: {max: 0.2}\n", 3, "needs a target"),
    ("duration_s: 10\npass:\n  - speed_m_s: {max: 1}\n", 3, "unknown key 'speed_m_s'"),
    ("duration_s: 10\nparams:\n  A_VERY_LONG_PARAMETER_NAME: 1\n", 3, "1-16 characters"),
    ("duration_s: 10\nlink:\n  sim: {loss: 1.5}\n", 3, "probability"),
    ("duration_s: ten\n", 1, "must be a number"),
    ("seed: 1\n", 1, "duration_s is required"),
    ("duration_s: 10\nactions:\n  - {at_s: 0, arm: true, mode: 2}\n", 3, "exactly one of"),
    ("duration_s: 10\nfaults: missing.yaml\n", 2, "not found"),
    ("duration_s: 10\ninitial: {depth_m: [1\n", 3, ""),
    ("duration_s: 10\nactions:\n  - {at_s: 0, gcs_heartbeat: 1}\n", 3, "gcs_heartbeat must be true or false"),
    ("duration_s: 10\nactions:\n  - {at_s: 0, gcs_heartbeat: false, expect: DENIED}\n", 3, "expect applies to"),
]


@pytest.mark.parametrize("text,line,why", BAD)
def test_a_bad_file_names_its_line(tmp_path, text, line, why):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(p)
    assert f"s.yaml:{line}:" in str(exc.value) and why in str(exc.value)


def test_every_shipped_scenario_loads():
    files = sorted(SCENARIO_DIR.glob("*.yaml"))
    assert any(f.stem == "dive-hold" for f in files)
    for f in files:
        sc = load_scenario(f)
        assert sc.criteria and sc.duration_s > 0


def test_a_missed_criterion_and_a_refused_action_fail_the_run(tmp_path):
    p = _write(tmp_path, """
        name: must-fail
        duration_s: 4
        actions:
          - {at_s: 0.5, mode: 99, expect: DENIED}
          - {at_s: 1, command: {id: 400, params: [3]}}
          - {at_s: 1.5, param: {DH_DEPTH_M: 4.0}}
          - {at_s: 2, param: {DH_DEPTH_M: 999}}
        pass:
          - depth_m: {min: 3.0}
          - sim_time_s: {min: 3.9}
        """)
    result = run_scenario(p)
    assert result["ok"] is False
    acts = result["actions"]
    assert acts[0]["ok"] and "DENIED" in acts[0]["result"]           # refused, as expected
    assert not acts[1]["ok"] and "DENIED" in acts[1]["result"]       # arm with param1 3: refused, expected accepted
    assert acts[2]["ok"] and "DH_DEPTH_M = 4" in acts[2]["result"]     # PARAM_SET confirmed by PARAM_VALUE
    assert not acts[3]["ok"] and "refused" in acts[3]["result"]       # out of range: unchanged value back
    assert [v["ok"] for v in result["criteria"]] == [False, True]
    assert any("line 9" in f for f in result["failures"]) and any("line 5" in f for f in result["failures"])
    assert any("line 7" in f for f in result["failures"])


def test_command_line_prints_json_last_and_exits_by_verdict(tmp_path):
    p = _write(tmp_path, """
        duration_s: 3
        pass:
          - sim_time_s: {min: 2.9}
        """)
    out = subprocess.run([sys.executable, "-m", "tools.scenario", str(p), "--json"], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["ok"] is True and out.returncode == 0
    bad = _write(tmp_path, "duration_s: 3\nbogus: 1\n")
    out = subprocess.run([sys.executable, "-m", "tools.scenario", str(bad)], cwd=REPO, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and "s.yaml:2:" in out.stderr
