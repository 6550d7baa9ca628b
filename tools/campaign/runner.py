"""Campaign runs on Dask: each run its own process, one sitl + autopilot pair pinned to one core.

A task (tools.campaign.spec.Campaign.runs) goes to a Dask worker (a
``distributed.LocalCluster`` with one single-threaded worker per core, or an
existing cluster); the worker starts ``python -m tools.campaign.runner TASK``,
pinned to the worker's core, which runs the scenario (its ground station, sitl
and autopilot inherit the core) and prints its row as one JSON line. The run
process is its own process group and dies with its worker (PR_SET_PDEATHSIG),
so a run past its time limit, a lost worker or a stopped campaign leaves no
sitl or autopilot behind. A run that crashes or passes its limit is a failed
row with the tail of its log; the campaign goes on.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path

from .spec import builtin_scenarios

LOG_TAIL_LINES = 20
_PR_SET_PDEATHSIG = 1
_PR_SET_CHILD_SUBREAPER = 36


# -- one run, in its own process ----------------------------------------------------------
def reproduce_command(task: dict) -> str:
    """The `auv run` command line that runs this one run alone."""
    cmd = ["auv", "run", "--scenario", task["scenario"], "--seed", str(task["seed"])]
    if task.get("perturb"):                      # SEED:SCALE with SEED the run's seed: auv run --perturb SCALE
        cmd += ["--perturb", task["perturb"].partition(":")[2] or "1"]
    if task.get("current"):
        cmd += ["--current", task["current"]]
    for name, value in task["params"].items():
        cmd += ["--param", f"{name}={value:g}"]
    if task.get("tlog"):
        cmd += ["--tlog", task["tlog"]]
    return shlex.join(cmd + ["--json"])


def execute(task: dict) -> dict:
    """Run the task's scenario in this process; (figures, criteria, failures, ok) as plain data."""
    builtin = builtin_scenarios().get(task["scenario"])
    if builtin is not None:
        kwargs = {"seed": task["seed"], "tlog": task.get("tlog"), "params": dict(task["params"]),
                  "perturb": task.get("perturb")}
        if task.get("current"):
            kwargs["current_ned_m_s"] = tuple(float(c) for c in task["current"].split(","))
        result = builtin(**kwargs)
        failed = set(result.get("failed", []))
        criteria = {name: {"value": c["value"], "max": c["max"], "ok": name not in failed}
                    for name, c in result.get("criteria", {}).items()}
        criteria["waypoints_reached"] = {"value": result["waypoints_reached"], "min": result["waypoints_total"],
                                         "ok": "waypoints" not in failed}
        failures = [f"{name} failed" for name in sorted(failed)]
    else:
        from ..scenario import load_scenario, resolve, run_scenario

        sc = load_scenario(resolve(task["scenario"]))
        result = run_scenario(sc.path, tlog=task.get("tlog"), seed=task["seed"], perturb=task.get("perturb"),
                              params=dict(task["params"]), current=task.get("current"))
        criteria = {}
        for crit, verdict in zip(sc.criteria, result["criteria"], strict=False):
            name = crit.figure if crit.figure not in criteria else f"{crit.figure}_line{crit.line}"
            observed = verdict.get("max" if crit.max is not None else "min", math.nan)
            criteria[name] = {"value": observed, "ok": verdict["ok"],
                              **({"max": crit.max} if crit.max is not None else {}),
                              **({"min": crit.min} if crit.min is not None else {})}
        failures = list(result.get("failures", []))
    figures = {k: float(v) for k, v in result.items()
               if isinstance(v, (int, float)) and not isinstance(v, bool) and k != "wall_time_s"}
    figures.update({name: float(c["value"]) if c["value"] is not None else math.nan for name, c in criteria.items()})
    plant = drawn_plant(task["tlog"]) if task.get("perturb") and task.get("tlog") else None
    return {"figures": figures, "criteria": criteria, "failures": failures, "ok": bool(result.get("ok")),
            "plant": plant}


def drawn_plant(tlog) -> dict:
    """The plant sitl drew (--perturb), as it logged it: its NAMED_VALUE_FLOAT messages in the tlog."""
    from ..gcs import SITL_COMPONENT
    from ..tlog import tlog_messages

    return {m.name: m.value for m in tlog_messages(tlog, "NAMED_VALUE_FLOAT")
            if m.get_srcComponent() == SITL_COMPONENT}


def _child_main(argv: list[str]) -> int:
    """``python -m tools.campaign.runner TASK_JSON``: one run; its result as the last stdout line."""
    task = json.loads(argv[0])
    # SIGTERM (the time limit, the worker gone) unwinds the run so its rig stops sitl and autopilot.
    signal.signal(signal.SIGTERM, lambda signum, _: sys.exit(128 + signum))
    try:
        out = execute(task)
    except Exception as exc:  # noqa: BLE001 - whatever stops a run is that run's row, not the campaign's end
        traceback.print_exc()
        out = {"figures": {}, "criteria": {}, "failures": [f"{type(exc).__name__}: {exc}"], "ok": False}
    print(json.dumps(out, default=str), flush=True)
    return 0


def _in_child(core: int | None):
    """Before exec in the run process: its own process group, death with its parent, its core."""
    def setup():
        os.setpgid(0, 0)
        try:
            import ctypes
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        except (OSError, AttributeError):
            pass
        if core is not None:
            os.sched_setaffinity(0, {core})
    return setup


def _kill_group(proc: subprocess.Popen, grace_s: float = 15.0) -> None:
    for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            continue
        try:                                      # the run is gone; anything left in its group goes too
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        return


def run_task(task: dict, core: int | None = None) -> dict:
    """One run as its own process (pinned to ``core``), bounded by its time limit; its table row."""
    limit_s = float(task.get("time_limit_s") or 1800.0)
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "tools.campaign.runner", json.dumps(task)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_in_child(core))  # noqa: PLW1509 - PR_SET_PDEATHSIG has no other way in
    status = None
    try:
        stdout, stderr = proc.communicate(timeout=limit_s)
    except subprocess.TimeoutExpired:
        status = "timeout"
        _kill_group(proc)
        stdout, stderr = proc.communicate()
    except BaseException:
        _kill_group(proc, grace_s=10.0)
        raise
    wall = time.monotonic() - t0
    out = None
    for line in reversed(stdout.strip().splitlines()):
        try:
            out = json.loads(line)
            break
        except ValueError:
            continue
    if out is None:
        status = status or "crashed"
        out = {"figures": {}, "criteria": {}, "ok": False,
               "failures": [f"time limit {limit_s:g} s passed" if status == "timeout"
                            else f"run process exited with status {proc.returncode} and no result"]}
    elif status is None:
        status = "passed" if out["ok"] else "failed"
    tail = [*stderr.strip().splitlines()[-LOG_TAIL_LINES:], *out["failures"][-LOG_TAIL_LINES:]]
    row = make_row(task, out, status, wall, "\n".join(tail) if status != "passed" else "")
    row["core"] = core
    return row


def make_row(task: dict, out: dict, status: str, wall_time_s: float, log_tail: str) -> dict:
    row = {"campaign": task["campaign"], "run_id": task["run_id"], "cell": task["cell"],
           "scenario": task["scenario"], "seed": task["seed"], "plant": task["plant"],
           "perturb": task.get("perturb") or "",
           "drawn_plant": json.dumps(out.get("plant")) if out.get("plant") else "",
           "current": task.get("current") or "", "params": json.dumps(task["params"], sort_keys=True),
           **{name: float(v) for name, v in task["params"].items()},
           "status": status, "ok": status == "passed", "wall_time_s": wall_time_s,
           "tlog": task.get("tlog") or "", "command": reproduce_command(task), "log_tail": log_tail,
           "criteria": json.dumps({n: {k: v for k, v in c.items() if k in ("min", "max")}
                                   for n, c in out["criteria"].items()}, sort_keys=True)}
    for name, value in out["figures"].items():
        row.setdefault(name, value)
    for name, c in out["criteria"].items():
        row[f"{name}_ok"] = bool(c["ok"])
    return row


# -- many runs ------------------------------------------------------------------------------
def _worker_core() -> int | None:
    """The core of this Dask worker: LocalCluster names its workers 0..n-1 (so may `dask worker --name K`)."""
    from distributed import get_worker

    try:
        index = int(get_worker().name)
    except (TypeError, ValueError):
        return None
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    return cores[index % len(cores)] if cores else None


def run_on_worker(task: dict) -> dict:
    return run_task(task, _worker_core())


class SchedulerUnreachable(RuntimeError):
    pass


def local_core_count() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def open_client(scheduler: str | None, workers: int | None):
    """A Dask client: to ``scheduler`` (tcp://HOST:PORT) or to a new LocalCluster, one worker per core."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachable(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    cluster = LocalCluster(n_workers=workers or local_core_count(), threads_per_worker=1, processes=True,
                           dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},  # HTTP: a free port
                           silence_logs=logging.CRITICAL, host="127.0.0.1")
    return Client(cluster), cluster


def run_campaign(tasks: list[dict], on_row, scheduler: str | None = None, workers: int | None = None) -> None:
    """Run ``tasks`` on Dask; ``on_row(row)`` for each as it finishes (in completion order).
    KeyboardInterrupt cancels what is left and stops the cluster before it propagates."""
    from distributed import as_completed

    client, cluster = open_client(scheduler, workers)
    futures = {}
    try:
        for task in tasks:
            futures[client.submit(run_on_worker, task, pure=False, retries=0)] = task
        for fut in as_completed(list(futures)):
            task = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - the worker died under the run: a crashed row
                row = make_row(task, {"figures": {}, "criteria": {}, "failures": []}, "crashed", math.nan,
                               f"worker lost: {type(exc).__name__}: {exc}")
            on_row(row)
    finally:
        client.cancel(list(futures), force=True)
        client.close()
        if cluster is not None:
            cluster.close()


def run_plain(tasks: list[dict], on_row, core: int | None = None) -> None:
    """The same runs in a plain loop in this process, no Dask (the benchmark's baseline)."""
    for task in tasks:
        on_row(run_task(task, core))


# -- leaving nothing behind -------------------------------------------------------------------
def become_subreaper() -> None:
    """Orphaned descendants (a run whose worker died) come back to this process, to be reaped."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_CHILD_SUBREAPER, 1)
    except (OSError, AttributeError):
        pass


def processes() -> list[dict]:
    """Every process in /proc that is not a zombie: pid, ppid, session id and command line."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()       # state ppid pgrp session ...
        if fields[0] != "Z":
            out.append({"pid": int(entry.name), "ppid": int(fields[1]), "sid": int(fields[3]), "cmdline": cmdline})
    return out


def reap_descendants(grace_s: float = 20.0) -> None:
    """Wait for every child process to end (SIGTERM after ``grace_s``, then SIGKILL) and reap it."""
    if not Path("/proc").is_dir():
        return
    t0 = time.monotonic()
    sent = None
    while True:
        try:
            while os.waitpid(-1, os.WNOHANG)[0]:        # reap the zombies among our children
                pass
        except ChildProcessError:
            pass
        kids = [p["pid"] for p in processes() if p["ppid"] == os.getpid()]
        if not kids:
            return
        elapsed = time.monotonic() - t0
        sig = signal.SIGKILL if elapsed > grace_s + 5 else signal.SIGTERM if elapsed > grace_s else None
        if sig is not None and sig != sent:
            sent = sig
            for pid in kids:
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    pass
        time.sleep(0.1)


if __name__ == "__main__":
    sys.exit(_child_main(sys.argv[1:]))
