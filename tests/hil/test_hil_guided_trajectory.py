"""GUIDED trajectory tracking over MAVLink (issue 17 item 2), both real processes, judged on sitl's truth.

The test is the ground station: it streams SET_POSITION_TARGET_LOCAL_NED at 5 Hz of simulated
time (position, velocity, acceleration, yaw) for a straight line at 0.3 m/s and 5 m depth, slips in
bad set-points that must change nothing, then goes silent: after GUID_TIMEOUT the vehicle holds the
position the reference had reached, says so once, and a new set-point resumes tracking.
"""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.guidance.geo import LocalFrame
from tools.bench.flood import StatsReader
from tools.gcs import SITL_COMPONENT
from tools.harness import Rig, RigOptions

DEPTH_M = 5.0
SPEED_M_S = 0.3
ACCEL_M_S2 = 0.05
RAMP_S = SPEED_M_S / ACCEL_M_S2
TIMEOUT_S = 3.0
BRAKE_M_S2 = 0.1                      # GUID_BRAKE_ACC's default
THRUST_DELAY_S = 3.0                  # horizontal thrust delay (frames/arctic.yaml): the reference coasts that long
DIVE_S, LINE_S, SILENT_S = 40.0, 40.0, 20.0
PERIOD_S = 0.2                        # 5 Hz of simulated time (PX4 asks for 2 Hz or more)
SETTLE_S = 15.0                       # the line's start-up transient, not judged
# Bounds from 8 runs (sensor seeds 0-7, plant draws 3-7; docs/EXPERIMENTS.md): on truth the worst was 0.46 m
# tracking and 0.53 m holding, mostly the navigation's own error; on the autopilot's estimate 0.20 m.
TRACK_BOUND_M = 0.6                   # horizontal tracking error on truth after SETTLE_S
CONTROL_BOUND_M = 0.3                 # the same on the autopilot's estimate: control alone
HOLD_BOUND_M = 0.7                    # distance to the hold point on truth, once stopped
LOST = "GUIDED: set-points lost"
USE_ALL_BUT_YAW_RATE = mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE


def _send(gcs, n, e, d, vn=0.0, ve=0.0, an=0.0, mask=USE_ALL_BUT_YAW_RATE, frame=mavlink.MAV_FRAME_LOCAL_NED,
          target=1):
    gcs.send(gcs.mav.set_position_target_local_ned_encode(0, target, 1, frame, mask, n, e, d, vn, ve, 0.0,
                                                          an, 0.0, 0.0, 0.0, 0.0))


def fly(seed: int = 0, perturb: str | None = None, feed_forward: bool = True) -> dict:
    """One flight (sensor ``seed``, sitl ``--perturb SEED[:SCALE]`` plant draw): truth in the autopilot's NED frame,
    the line, the texts and the autopilot's statistics. ``feed_forward`` False: the line's velocity and
    acceleration are sent as 0 (the peer: a position hold of a moving point)."""
    truth = []                                        # (t_s, lat_deg, lon_deg, depth_m, speed_m_s)
    estimate = []                                     # (t_s, north_m, east_m): the autopilot's own position

    def record(msg):
        if msg.get_type() == "HIL_STATE_QUATERNION" and msg.get_srcComponent() == SITL_COMPONENT:
            truth.append((msg.time_usec * 1e-6, msg.lat * 1e-7, msg.lon * 1e-7, -msg.alt / 1000.0,
                          math.hypot(msg.vx, msg.vy) / 100.0))
        elif msg.get_type() == "LOCAL_POSITION_NED" and truth:
            estimate.append((truth[-1][0], msg.x, msg.y))

    opts = RigOptions(seed=seed, params={"GUID_TIMEOUT": TIMEOUT_S}, autopilot_args=["--stats-json"],
                      sitl_args=["--perturb", perturb] if perturb else [])
    with Rig(opts) as rig:
        gcs = rig.gcs
        gcs.handlers.append(record)
        gcs.wait_autopilot(60.0)
        gcs.wait(lambda: any(t.startswith("Origin set") for t in gcs.statustexts), 60.0, "the origin")
        home = gcs.wait_message("HOME_POSITION", 30.0)
        rig.run_until(rig.sim_time_s() + 10.0, wall_timeout_s=60)     # surface fixes averaged
        rig.arm_when_ready()
        assert gcs.set_mode(4) == mavlink.MAV_RESULT_ACCEPTED
        here = gcs.wait_message("LOCAL_POSITION_NED", 5.0)
        n0, e0 = here.x, here.y

        def stream(until_s, reference, bad=()):
            """Send reference(t) every PERIOD_S of truth time until ``until_s``; bad set-points at their times."""
            bad, sent_s = list(bad), -1.0
            while rig.sim_time_s() < until_s:
                t = rig.sim_time_s()
                if t - sent_s >= PERIOD_S:
                    r = reference(t)
                    _send(gcs, *(r if feed_forward else r[:3]))
                    sent_s = t
                    while bad and bad[0][0] <= t:
                        bad.pop(0)[1]()
                rig.gcs.poll(0.01)
            return sent_s

        t_dive = rig.sim_time_s()
        stream(t_dive + DIVE_S, lambda t: (n0, e0, DEPTH_M))
        t1 = rig.sim_time_s()

        def line(t):
            """From rest at ACCEL_M_S2 to SPEED_M_S, then on at that speed: (n, e, d, vn, ve, an)."""
            tau = t - t1
            if tau < RAMP_S:
                return (n0 + 0.5 * ACCEL_M_S2 * tau * tau, e0, DEPTH_M, ACCEL_M_S2 * tau, 0.0, ACCEL_M_S2)
            return (n0 + SPEED_M_S * (tau - 0.5 * RAMP_S), e0, DEPTH_M, SPEED_M_S, 0.0, 0.0)

        nan_x = float("nan")
        bad = [(t1 + 20.0, lambda: _send(gcs, nan_x, e0, DEPTH_M, SPEED_M_S)),                   # not finite
               (t1 + 21.0, lambda: _send(gcs, n0 - 50.0, e0, DEPTH_M, 5.0)),                     # too fast
               (t1 + 22.0, lambda: _send(gcs, n0 - 50.0, e0, DEPTH_M, target=7)),                # another system
               (t1 + 23.0, lambda: _send(gcs, n0 - 50.0, e0, DEPTH_M, frame=mavlink.MAV_FRAME_GLOBAL)),
               (t1 + 24.0, lambda: _send(gcs, n0 - 50.0, e0, DEPTH_M,                           # x without y
                                         mask=USE_ALL_BUT_YAW_RATE | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE))]
        t_last = stream(t1 + LINE_S, line, bad)
        rig.run_until(t_last + SILENT_S, wall_timeout_s=120)
        texts_silent = list(gcs.statustexts)
        _send(gcs, *line(rig.sim_time_s()))
        rig.run_until(rig.sim_time_s() + 1.0, wall_timeout_s=30)
        stats = StatsReader(rig).snapshot()
        texts = list(gcs.statustexts)
    frame = LocalFrame(home.latitude * 1e-7, home.longitude * 1e-7)
    return {"truth": [(t, *frame.to_ned(lat, lon), d, v) for t, lat, lon, d, v in truth], "estimate": estimate,
            "t1": t1,
            "t_last": t_last, "line": line, "texts_silent": texts_silent, "texts": texts, "stats": stats}


@pytest.fixture(scope="module")
def flight():
    return fly()


def tracking_figures(flight: dict) -> dict:
    """Horizontal tracking error (m) on truth after SETTLE_S, and the hold's distance to its point."""
    t1, t_last, line = flight["t1"], flight["t_last"], flight["line"]
    errors = [math.hypot(n - line(t)[0], e - line(t)[1]) for t, n, e, _, _ in flight["truth"]
              if t1 + SETTLE_S <= t <= t_last]
    n, e = line(t_last + TIMEOUT_S)[:2]
    hold = (n + SPEED_M_S * THRUST_DELAY_S + SPEED_M_S ** 2 / (2 * BRAKE_M_S2), e)
    held = [math.hypot(n - hold[0], e - hold[1]) for t, n, e, _, _ in flight["truth"]
            if t_last + TIMEOUT_S + 10.0 <= t <= t_last + SILENT_S]
    # The same on the autopilot's estimate: what control leaves, without the navigation's error.
    control = [math.hypot(n - line(t)[0], e - line(t)[1]) for t, n, e in flight["estimate"]
               if t1 + SETTLE_S <= t <= t_last]
    return {"track_max_m": max(errors), "track_mean_m": sum(errors) / len(errors), "hold_max_m": max(held),
            "control_track_max_m": max(control)}


def test_a_moving_set_point_is_tracked_on_truth(flight):
    t1, t_last = flight["t1"], flight["t_last"]
    judged = [(t, n, d) for t, n, _, d, _ in flight["truth"] if t1 + SETTLE_S <= t <= t_last]
    assert len(judged) > 10 * (LINE_S - SETTLE_S - 1)
    figures = tracking_figures(flight)
    assert figures["track_max_m"] <= TRACK_BOUND_M, figures
    assert figures["control_track_max_m"] <= CONTROL_BOUND_M, figures
    # The vehicle really moved with it (a position hold of the moving point lags 2.8 m: docs/EXPERIMENTS.md).
    assert judged[-1][1] - judged[0][1] >= 0.9 * SPEED_M_S * (judged[-1][0] - judged[0][0])
    assert max(abs(d - DEPTH_M) for *_, d in judged) <= 0.3


def test_bad_set_points_are_ignored_and_counted(flight):
    ignored = flight["stats"]["guided_setpoints_ignored"]
    assert ignored == {"not finite": 1, "too fast": 1, "target": 1, "frame": 1, "type_mask": 1}, ignored


def test_a_lost_stream_holds_the_last_position_says_so_once_and_resumes(flight):
    t_last = flight["t_last"]
    held = [(d, v) for t, n, e, d, v in flight["truth"] if t_last + TIMEOUT_S + 10.0 <= t <= t_last + SILENT_S]
    assert held
    # Where the reference had reached when the stream was lost, coasted one thrust delay, braked to rest.
    assert tracking_figures(flight)["hold_max_m"] <= HOLD_BOUND_M
    assert max(v for _, v in held) <= 0.05 and max(abs(d - DEPTH_M) for d, _ in held) <= 0.2
    assert sum(t.startswith(LOST) for t in flight["texts_silent"]) == 1, flight["texts_silent"]
    assert flight["stats"]["guided_stream_losses"] == 1
    assert "GUIDED: set-points resumed" in flight["texts"]


if __name__ == "__main__":
    # The distribution in docs/EXPERIMENTS.md: PYTHONPATH=.:tests python tests/hil/test_hil_guided_trajectory.py
    import json

    runs = [(0, None, True), (1, None, True), (2, None, True), *((k, str(k), True) for k in range(3, 8)),
            (0, None, False)]
    for seed, draw, ff in runs:
        f = fly(seed, draw, ff)
        print(json.dumps({"seed": seed, "perturb": draw, "feed_forward": ff, **tracking_figures(f),
                          "lost_texts": sum(t.startswith(LOST) for t in f["texts"]),
                          "ignored": f["stats"]["guided_setpoints_ignored"]}), flush=True)
