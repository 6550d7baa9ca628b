"""The ground-station link: a 1000-item mission up and down and a full
parameter download, over loopback, against a real autopilot process.

sitl and the autopilot run in real time (tools.harness.Rig), as on a
vehicle, where the targets apply; the same figures in lockstep, where both
share one core that sitl keeps busy, are reported beside them. The client
is tools.mavclient (MISSION_COUNT / MISSION_REQUEST_INT / MISSION_ITEM_INT,
PARAM_REQUEST_LIST), listening on a --gcs output of its own. Each figure is
the best of ``repeats`` wall-clock runs (the machine's noise only ever adds).
Targets: < 1 s for the mission each way, < 0.3 s for the parameters.

    python -m tools.bench.link [--json]      or      auv bench link [--json]
"""

from __future__ import annotations

import json
import sys
import time

from tools.harness import Rig, RigOptions, free_udp_port
from tools.mavclient import MavutilLink, VehicleClient, mission_item

MISSION_ITEMS = 1000
TARGET_MISSION_S = 1.0
TARGET_PARAMS_S = 0.3
ORIGIN = (63.44, 10.40)


def grid_mission(n: int) -> list:
    """Home, then n - 1 waypoints on a 10 m grid at 5 m depth."""
    items = [mission_item(0, 16, ORIGIN[0], ORIGIN[1], 0.0, frame=0, current=1)]
    for i in range(1, n):
        items.append(mission_item(i, 16, ORIGIN[0] + (i // 30) * 9e-5, ORIGIN[1] + (i % 30) * 2e-4, -5.0))
    return items


def measure(repeats: int = 3, items: int = MISSION_ITEMS, realtime: bool = True) -> dict:
    """One Rig: best-of-``repeats`` figures in real time or lockstep."""
    port = free_udp_port()
    mission = grid_mission(items)
    up, down, params = [], [], []
    count = 0
    with Rig(RigOptions(autopilot_args=["--gcs", f"127.0.0.1:{port}"],
                        params={"MIS_MAX_ITEMS": max(items, 700)}, realtime=realtime)) as rig:
        rig.gcs.wait_autopilot(15)
        link = MavutilLink(f"udpin:127.0.0.1:{port}")
        try:
            client = VehicleClient(link, timeout_s=15)
            client.wait_heartbeat(15)
            for _ in range(repeats):
                rig.gcs.poll(0)
                t0 = time.perf_counter()
                client.mission_upload(mission)
                up.append(time.perf_counter() - t0)
                rig.gcs.poll(0)
                t0 = time.perf_counter()
                got = client.mission_download()
                down.append(time.perf_counter() - t0)
                if len(got) != items or any(abs(g.x - m.x) > 1e-7 or abs(g.y - m.y) > 1e-7
                                            for g, m in zip(got, mission)):
                    raise RuntimeError("the mission came back different")
                rig.gcs.poll(0)
                t0 = time.perf_counter()
                values = client.param_list(timeout_s=10)
                params.append(time.perf_counter() - t0)
                count = len(values)
        finally:
            link.close()
    result = {
        "mode": "real time" if realtime else "lockstep",
        "mission_items": items,
        "mission_upload_1000_s": min(up),
        "mission_download_1000_s": min(down),
        "param_download_s": min(params),
        "param_count": count,
        "mission_upload_runs_s": up,
        "mission_download_runs_s": down,
        "param_download_runs_s": params,
        "target_mission_s": TARGET_MISSION_S,
        "target_params_s": TARGET_PARAMS_S,
    }
    result["ok"] = bool(min(up) < TARGET_MISSION_S and min(down) < TARGET_MISSION_S and min(params) < TARGET_PARAMS_S)
    return result


def run(repeats: int = 3, items: int = MISSION_ITEMS, lockstep_too: bool = True) -> dict:
    """The figures with both processes in real time (how a vehicle runs: the targets apply), and
    the same in lockstep under ``lockstep`` (one core shared with a sitl that never idles)."""
    result = measure(repeats, items, realtime=True)
    if lockstep_too:
        ls = measure(repeats, items, realtime=False)
        result["lockstep"] = {k: ls[k] for k in ("mission_upload_1000_s", "mission_download_1000_s",
                                                 "param_download_s", "param_count")}
    return result


def print_human(result: dict, out=sys.stdout) -> None:
    n = result["mission_items"]
    print(f"mission of {n} items: upload {result['mission_upload_1000_s'] * 1e3:.0f} ms, download "
          f"{result['mission_download_1000_s'] * 1e3:.0f} ms (target < {result['target_mission_s'] * 1e3:.0f} ms each; "
          f"{n / result['mission_upload_1000_s']:.0f} / {n / result['mission_download_1000_s']:.0f} items/s)", file=out)
    print(f"parameters: {result['param_count']} in {result['param_download_s'] * 1e3:.0f} ms "
          f"(target < {result['target_params_s'] * 1e3:.0f} ms)", file=out)
    ls = result.get("lockstep")
    if ls:
        print(f"lockstep (sitl and autopilot on one busy core): "
              f"mission upload {ls['mission_upload_1000_s'] * 1e3:.0f} ms, "
              f"download {ls['mission_download_1000_s'] * 1e3:.0f} ms, "
              f"parameters {ls['param_download_s'] * 1e3:.0f} ms",
              file=out)
    print(("PASS" if result["ok"] else "FAIL") + " (targets judged in real time)", file=out)


if __name__ == "__main__":
    res = run()
    print_human(res, sys.stdout)
    if "--json" in sys.argv[1:]:
        print(json.dumps(res))
    sys.exit(0 if res["ok"] else 1)
