"""Link loss: depth hold with both links dropping datagrams in both directions.

Commands are retried through the lossy ground-station link; the lockstep sim link
times out and goes on (sitl --timeout). A loss rate is survived when the mode and
the parameter were set and the depth held within 0.2 m over the last 10 s.
"""

from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import common as mavlink

MAX_DEPTH_ERROR_M = 0.2
REQUIRED_LOSS = 0.2            # the bar: 20 % each way on both links must be survived


def loss_survival(rates=(0.1, 0.2, 0.3), hold_s: float = 45.0, seed: int = 0) -> list[dict]:
    """Depth hold through loss on both links, both directions: commands retried through the GCS link,
    lockstep timeouts on the sim link; judged over the last 10 s of ``hold_s`` in ALT_HOLD. The
    vehicle starts at the held depth: the dive from the surface would take most of the hold, and the
    hold through loss is what is judged."""
    from tools.harness import ProxiedRig, RigOptions
    from tools.mavclient import NoVehicle, Refused
    from tools.udpproxy import Impairment

    rows = []
    for rate in rates:
        imp = Impairment(loss=rate)
        opts = RigOptions(seed=seed, params={"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 90.0},
                          sitl_args=["--timeout", "0.005", "--depth", "5.0", "--heading", "90"])
        rig = ProxiedRig(opts, (imp, imp), (imp, imp), proxy_seed=seed)
        row = {"loss": rate}
        try:
            with rig:
                rig.gcs.wait_autopilot(60)
                deadline = time.monotonic() + 60
                while rig.gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=10, retries=20) != 0:
                    if time.monotonic() > deadline:
                        raise TimeoutError("never armed")
                    rig.gcs.poll(0.05)
                mode = rig.gcs.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2,
                                       timeout_s=10, retries=20)
                t_mode = rig.sim_time_s()
                try:
                    with rig.gcs.client() as c:
                        c.param_set("DH_HEADING_DEG", 90.0, timeout_s=10, retries=20)
                    param_ok = True
                except (NoVehicle, Refused):
                    param_ok = False
                rig.run_until(t_mode + hold_s, wall_timeout_s=300)
                rig.stop()
                stats = rig.child_json("sitl")
            late = [abs(d - 5.0) for t, d, _ in rig.truth if t >= t_mode + hold_s - 10.0]
            row.update(mode_ack=mode, param_set_ok=param_ok, lockstep_timeouts=stats.get("lockstep_timeouts"),
                       depth_error_max_m=max(late) if late else math.nan)
            row["ok"] = bool(mode == 0 and param_ok and late and row["depth_error_max_m"] <= MAX_DEPTH_ERROR_M)
        except Exception as exc:  # noqa: BLE001 - a rate that fails is a figure, not a crash
            row.update(ok=False, error=f"{type(exc).__name__}: {exc}")
        rows.append(row)
    return rows


def loss_failures(rows: list[dict]) -> list[str]:
    return [f"loss {r['loss']:.0%}: {r.get('error') or 'not survived'}" for r in rows
            if r["loss"] <= REQUIRED_LOSS and not r.get("ok")]
