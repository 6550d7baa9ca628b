"""Campaigns (auv sweep, auv run --seeds): the spec, the table, and real runs on a real Dask cluster.

The HIL campaigns fly a 12 s dive so CI stays small; docs/CAMPAIGNS.md has the long ones.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from tools.campaign import cli
from tools.campaign.runner import processes
from tools.campaign.spec import load_campaign, parse_seeds, perturb_for
from tools.campaign.table import Journal, summarize
from tools.harness import REPO

AUV = [sys.executable, "-m", "tools.cli"]

SHORT_DIVE = """\
name: short-dive
duration_s: 12
params: {DH_DEPTH_M: 2.0, DH_HEADING_DEG: 30.0}
actions:
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
  - {at_s: 4, param: {DH_HEADING_DEG: 60.0}}
pass:
  - depth_m: {min: -0.5, max: 3.0}
  - heading_error_deg: {target: 60.0, max: 90.0, after_s: 6}
  - sim_time_s: {min: 11.9}
"""


@pytest.fixture
def dive(tmp_path) -> Path:
    path = tmp_path / "short-dive.yaml"
    path.write_text(SHORT_DIVE)
    return path


def write_spec(tmp_path, text: str) -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(text)
    return path


def sweep(*args, timeout=600, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([*AUV, "sweep", *map(str, args)], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO, check=False, **kw)


def last_json(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


# -- the spec: refused before anything runs, naming the line --------------------------------
@pytest.mark.parametrize("body, line, words", [
    ("scenario: no-such-scenario\nseeds: 0-1\n", 1, "unknown scenario 'no-such-scenario'"),
    ("scenario: DIVE\nseeds: 0-1\nparams:\n  HDG_KQ: [1, 2]\n", 4, "unknown parameter 'HDG_KQ'"),
    ("scenario: DIVE\nseeds: 0-1\nparams:\n  HDG_KP: [5, 7.9, 1e9]\n", 4, "outside"),
    ("scenario: DIVE\nseeds: 0-1\nwind: [1]\n", 3, "unknown key 'wind'"),
    ("scenario: DIVE\nseeds: 5-2\n", 2, "reversed"),
    ("scenario: DIVE\nseeds: 0-1\nplant: [none, sometimes]\n", 3, "plant 'sometimes'"),
    ("scenario: DIVE\nseeds: 0-1\nplant: [draw, draw:-1]\n", 3, "SCALE must be finite and >= 0"),
    ("scenario: DIVE\nseeds: 0-1\ncurrent: ['0,0.3']\n", 3, "N,E,D"),
])
def test_bad_spec_is_refused_naming_its_line(tmp_path, dive, capsys, body, line, words):
    spec = write_spec(tmp_path, body.replace("DIVE", str(dive)))
    out = tmp_path / "out"
    assert cli.main([str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{spec}:{line}:" in err and words in err
    assert not (out / "runs.jsonl").exists()


def test_axes_expand_to_cells_and_seeds(tmp_path, dive):
    spec = write_spec(tmp_path, f"scenario: {dive}\nseeds: [3, 4]\nparams:\n  HDG_KP: [5, 7.9, 10]\n"
                                "current: ['0,0.3,0', '0,0,0']\n")
    c = load_campaign(spec)
    runs = c.runs()
    assert len(c.cells()) == 6 and len(runs) == 12
    assert len({r["run_id"] for r in runs}) == 12
    assert {r["params"]["HDG_KP"] for r in runs} == {5.0, 7.9, 10.0}
    assert [r["run_id"] for r in load_campaign(spec).runs()] == [r["run_id"] for r in runs]   # stable: --resume
    assert parse_seeds("0-19") == list(range(20))
    assert perturb_for("draw", 7) == "7:1" and perturb_for("draw:0.5", 7) == "7:0.5"
    assert perturb_for("none", 7) is None


def test_summary_per_cell_takes_the_failing_side():
    crit = json.dumps({"err_m": {"max": 1.0}, "speed": {"min": 0.5}})
    rows = [{"cell": "a", "ok": v < 1.0, "err_m": v, "speed": s, "criteria": crit}
            for v, s in ((0.1, 0.9), (0.2, 0.8), (1.5, 0.4))] + \
           [{"cell": "b", "ok": True, "err_m": 0.3, "speed": 1.0, "criteria": crit}]
    a, b = summarize(rows)
    assert (a["runs"], a["passed"], b["runs"]) == (3, 2, 1)
    assert a["pass_rate"] == pytest.approx(2 / 3)
    assert a["err_m_mean"] == pytest.approx(0.6) and a["err_m_worst"] == 1.5
    assert a["speed_worst"] == 0.4 and a["speed_p95"] < 0.8          # the low side for a minimum
    assert b["err_m_p95"] == 0.3


# -- real campaigns ---------------------------------------------------------------------------
def test_small_campaign_on_a_local_cluster(tmp_path, dive):
    """2 seeds x 2 heading set-points through a LocalCluster: a row per run, a summary per cell,
    plots, CSV; then --resume runs only what is missing."""
    spec = write_spec(tmp_path, f"name: ci\nscenario: {dive}\nseeds: 0-1\nparams:\n  DH_HEADING_DEG: [30, 90]\n")
    out = tmp_path / "out"
    r = sweep(spec, "--out", out, "--json", "--csv", "--plot", "--workers", "2")
    assert r.returncode == 0, r.stdout + r.stderr
    summary = last_json(r.stdout)
    assert summary["runs"] == 4 and summary["passed"] == 4
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert sorted((row["seed"], row["DH_HEADING_DEG"]) for row in rows) == [(0, 30), (0, 90), (1, 30), (1, 90)]
    cores = set(os.sched_getaffinity(0))
    for row in rows:
        assert row["campaign"] == "ci" and row["status"] == "passed" and row["heading_error_deg_ok"]
        assert Path(row["tlog"]).stat().st_size > 0 and row["wall_time_s"] > 0
        assert row["command"].startswith(f"auv run --scenario {dive} --seed {row['seed']}")
        assert f"--param DH_HEADING_DEG={row['DH_HEADING_DEG']:g}" in row["command"]
        assert row["core"] in cores
    # The parameter reached the autopilot: the vehicle turns towards 60 deg from two different headings.
    by_cell = {c["cell"]: c for c in summary["cells"]}
    assert set(by_cell) == {f"short-dive DH_HEADING_DEG={v}" for v in (30, 90)}
    assert all(c["runs"] == 2 and c["pass_rate"] == 1.0 for c in by_cell.values())
    h30 = [row["final_heading_deg"] for row in rows if row["DH_HEADING_DEG"] == 30]
    h90 = [row["final_heading_deg"] for row in rows if row["DH_HEADING_DEG"] == 90]
    assert max(h30) < min(h90)
    assert (out / "results.csv").read_text().count("\n") == 5
    assert {p.name for p in out.glob("*.png")} == {"depth_m.png", "heading_error_deg.png", "sim_time_s.png"}

    # Without --resume an existing campaign is not overwritten.
    again = sweep(spec, "--out", out)
    assert again.returncode == 2 and "--resume" in again.stderr
    # Drop one finished row: --resume runs exactly that one again.
    journal = Journal(out)
    kept = journal.rows()[:3]
    journal.path.write_text("".join(json.dumps(row) + "\n" for row in kept))
    r = sweep(spec, "--out", out, "--json", "--resume", "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert last_json(r.stdout)["runs"] == 4
    rows = journal.rows()
    assert len(rows) == 4 and rows[:3] == kept


def test_crash_and_time_limit_are_failed_rows_and_the_campaign_goes_on(tmp_path, dive):
    crash = tmp_path / "crash.yaml"                    # sitl refuses to start: a physics rate it cannot step
    crash.write_text(SHORT_DIVE.replace("name: short-dive", "name: crash\nsitl_args: ['--physics-rate', '75']"))
    slow = tmp_path / "slow.yaml"                      # 50000 simulated seconds cannot finish in a 25 s limit
    slow.write_text(SHORT_DIVE.replace("duration_s: 12", "duration_s: 50000").replace("name: short-dive", "name: slow"))
    spec = write_spec(tmp_path, f"scenario: [{crash}, {slow}, {dive}]\nseeds: 0\ntime_limit_s: 25\n")
    out = tmp_path / "out"
    r = sweep(spec, "--out", out, "--json")
    assert r.returncode == 1, r.stdout + r.stderr
    rows = {Path(row["scenario"]).stem: row for row in pq.read_table(out / "results.parquet").to_pylist()}
    assert rows["short-dive"]["status"] == "passed"
    assert rows["crash"]["status"] == "failed" and "physics rate" in rows["crash"]["log_tail"]
    assert rows["slow"]["status"] == "timeout" and "time limit 25 s" in rows["slow"]["log_tail"]
    assert last_json(r.stdout)["passed"] == 1


def _session_processes(sid: int) -> list[str]:
    return [p["cmdline"] for p in processes() if p["sid"] == sid]


def test_ctrl_c_stops_cleanly_leaving_no_process_and_the_finished_rows(tmp_path, dive):
    long = tmp_path / "long.yaml"
    long.write_text(SHORT_DIVE.replace("duration_s: 12", "duration_s: 3000"))
    spec = write_spec(tmp_path, f"scenario: {long}\nseeds: 0-3\n")
    out = tmp_path / "out"
    p = subprocess.Popen([*AUV, "sweep", str(spec), "--out", str(out), "--json"], cwd=REPO, text=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not sum("-m sitl" in c for c in _session_processes(p.pid)) >= 2:
            assert time.monotonic() < deadline, "the runs did not start"
            assert p.poll() is None, p.stderr.read()
            time.sleep(0.5)
        os.kill(p.pid, signal.SIGINT)                  # the main process only: it must stop the rest itself
        stdout, stderr = p.communicate(timeout=90)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 130, stderr
    assert _session_processes(p.pid) == []
    assert last_json(stdout)["interrupted"] is True
    assert Journal(out).rows() == []                   # nothing finished, nothing half-written


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_campaign_on_a_real_dask_scheduler_and_worker(tmp_path, dive):
    port = _free_tcp_port()
    bin_dir = Path(sys.executable).parent
    procs = [subprocess.Popen([str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([str(bin_dir / "dask"), "worker", f"tcp://127.0.0.1:{port}", "--host",
                                       "127.0.0.1", "--nworkers", "1", "--nthreads", "1", "--name", "0",
                                       "--no-dashboard"], cwd=REPO,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        spec = write_spec(tmp_path, f"scenario: {dive}\nseeds: 0-1\n")
        r = sweep(spec, "--out", tmp_path / "out", "--json", "--scheduler", f"tcp://127.0.0.1:{port}")
        assert r.returncode == 0, r.stdout + r.stderr
        assert last_json(r.stdout)["passed"] == 2
        rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
        assert {row["seed"] for row in rows} == {0, 1}
        assert {row["core"] for row in rows} == {min(os.sched_getaffinity(0))}   # the worker named 0
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


def test_unreachable_scheduler_is_a_clear_error(tmp_path, dive):
    spec = write_spec(tmp_path, f"scenario: {dive}\nseeds: 0\n")
    r = sweep(spec, "--out", tmp_path / "out", "--scheduler", f"tcp://127.0.0.1:{_free_tcp_port()}", timeout=120)
    assert r.returncode == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:" in r.stderr
    assert "Traceback" not in r.stderr


def test_auv_run_seeds_on_drawn_plants_prints_the_distribution(tmp_path, dive):
    r = subprocess.run([*AUV, "run", "--scenario", str(dive), "--seeds", "0-1", "--perturb", "--param", "HDG_KP=30",
                        "--out", str(tmp_path / "out"), "--json"], capture_output=True, text=True, cwd=REPO,
                       timeout=600, check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    s = last_json(r.stdout)
    assert (s["runs"], s["passed"], s["pass_rate"], s["plant"]) == (2, 2, 1.0, "draw")
    for name in ("depth_m", "heading_error_deg"):
        assert s[f"{name}_mean"] <= s[f"{name}_p95"] <= s[f"{name}_worst"]
    rows = sorted(pq.read_table(tmp_path / "out" / "results.parquet").to_pylist(), key=lambda row: row["seed"])
    assert {row["HDG_KP"] for row in rows} == {30.0}
    assert [row["perturb"] for row in rows] == ["0:1", "1:1"]          # run seed N flies plant draw N
    draws = [json.loads(row["drawn_plant"]) for row in rows]
    assert draws[0] and draws[0].keys() == draws[1].keys() and draws[0] != draws[1]
    assert all("--perturb 1" in row["command"] for row in rows)
    bad = subprocess.run([*AUV, "run", "--scenario", str(dive), "--seeds", "3-1"], capture_output=True, text=True,
                         cwd=REPO, timeout=120, check=False)
    assert bad.returncode == 2 and "reversed" in bad.stderr
