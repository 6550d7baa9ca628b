"""The manoeuvring predictor (autopilot/guidance/predictor.py) and what uses it: guidance on the state
one thrust delay ahead, MISSION_ITEM_REACHED when the vehicle is there, the path-following heading loop."""

import math

import numpy as np
import pytest

from autopilot.control.allocation import Allocator, load_frame
from autopilot.coordination.faults import load_nominal_model, sent_wrench
from autopilot.guidance.executor import CurrentChanged, ItemReached, MissionExecutor, NavInput
from autopilot.guidance.predictor import HorizontalState, ManoeuvringPredictor
from autopilot.mission.items import MissionItem
from tools.harness import REPO

VEHICLE = REPO / "params" / "vehicles" / "arctic.yaml"
DT = 0.02


def wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def sitl_run(commands_at, duration_s, current=(0.0, 0.3, 0.0)):
    """sitl's plant and thrusters (3 s delay on the horizontal ones) driven by ``commands_at(t)``;
    yields (t, truth HorizontalState, the wrench the commands stand for) every 20 ms."""
    from sitl.dynamics import Plant, initial_state
    from sitl.environment import Environment
    from sitl.thrusters import ThrusterBank
    from sitl.vehicle import load_vehicle

    env = Environment(current_ned_m_s=np.array(current, float))
    vehicle = load_vehicle(VEHICLE, env)
    plant, bank = Plant(vehicle, env), ThrusterBank(vehicle)
    alloc = Allocator(load_frame(VEHICLE))
    x = list(map(float, initial_state((0.0, 0.0, 10.0))))
    x[7:9] = [0.0, current[1]]                              # adrift with the current, heading north
    for frame in range(int(round(duration_s / DT))):
        t = frame * DT
        commands = commands_at(t)
        q = x[3:7]
        yaw = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        yield t, HorizontalState(x[0], x[1], yaw, x[7], x[8], x[12]), sent_wrench(alloc, commands)
        for _ in range(2):                                   # physics at 100 Hz
            x = plant.step(x, bank.step(commands), 0.01)


def test_the_prediction_is_the_vehicle_one_delay_later_in_a_current():
    """Commands in flight (a surge demand, then a turn) against sitl's plant: the predictor sees the
    vehicle 3.1 s ahead to centimetres and a fraction of a degree, where the state now is metres
    and tens of degrees off."""
    model = load_nominal_model(VEHICLE)
    pred = ManoeuvringPredictor.from_nominal(model)
    assert pred.delay_s == pytest.approx(3.1)              # 3 s dead time + 0.1 s rotor lag
    alloc = Allocator(load_frame(VEHICLE))

    def commands_at(t):
        yaw_nm = 15.0 if 20.0 <= t < 26.0 else (-10.0 if 26.0 <= t < 30.0 else 0.0)
        return alloc.allocate((40.0, 0.0, 0.0, 0.0, 0.0, yaw_nm))[0]

    truth, predictions = {}, {}
    for t, state, wrench in sitl_run(commands_at, 45.0):
        key = round(t / DT)
        truth[key] = state
        if t >= 15.0:
            predictions[key + round(pred.delay_s / DT)] = (pred.predict(t, state, (0.0, 0.3)), state)
        pred.record(t, wrench[0], wrench[1], wrench[5])
    pos, yaw, yaw_now = [], [], []
    for key, (p, now) in predictions.items():
        if key in truth:
            tr = truth[key]
            pos.append(math.hypot(p.north_m - tr.north_m, p.east_m - tr.east_m))
            yaw.append(abs(wrap(p.yaw_rad - tr.yaw_rad)))
            yaw_now.append(abs(wrap(now.yaw_rad - tr.yaw_rad)))
    assert len(pos) > 1000
    assert max(pos) < 0.1
    assert math.degrees(max(yaw)) < 1.0
    assert math.degrees(max(yaw_now)) > 20.0               # what guidance without the predictor acts on


def test_commands_count_by_their_mean_not_by_a_sample():
    """Commands alternating each cycle (a loop chattering) predict what their mean predicts: a sample
    per integration step would weigh one cycle's command as if held for the whole step."""
    model = load_nominal_model(VEHICLE)
    chatter, mean = ManoeuvringPredictor.from_nominal(model), ManoeuvringPredictor.from_nominal(model)
    for k in range(300):
        t = k * DT
        chatter.record(t, 0.0, 0.0, 60.0 if k % 2 else -40.0)
        mean.record(t, 0.0, 0.0, 10.0)
    start = HorizontalState(0.0, 0.0, 0.0, 0.5, 0.0, 0.0)
    a, b = chatter.predict(6.0, start), mean.predict(6.0, start)
    assert abs(b.r_rad_s) > 0.05                             # the mean moment turns the vehicle
    # (a step is not a whole number of cycles: a few per cent is the part-cycle at each end)
    assert a.r_rad_s == pytest.approx(b.r_rad_s, rel=0.05)
    assert a.yaw_rad == pytest.approx(b.yaw_rad, abs=math.radians(1.0))


def test_the_speed_log_converges_to_the_speed_the_thrust_holds():
    """The model's surge through the water under a steady 40 N: the drag balance
    X_u u + X_uu u |u| = -40 N, u = 0.31 m/s for the Arctic AUV."""
    pred = ManoeuvringPredictor.from_nominal(load_nominal_model(VEHICLE))
    for k in range(3000):
        pred.record(k * DT, 40.0, 0.0, 0.0)
        u, v = pred.water_velocity(k * DT, 0.0)
    x_u, x_uu = -60.7, -215.0
    assert x_u * u + x_uu * u * abs(u) == pytest.approx(-40.0, abs=0.5)
    assert abs(v) < 1e-9


def waypoint(seq, n_m, e_m, depth_m=10.0):
    # Items in a local frame where lat/lon are metres (to_ned is the identity).
    return MissionItem(seq=seq, frame=3, command=16, x=n_m, y=e_m, z=-depth_m, param2=1.0)


def test_legs_switch_on_the_prediction_and_reached_comes_when_the_vehicle_is_there():
    ex = MissionExecutor(lambda lat, lon: (lat, lon))
    ex.load([waypoint(0, 10.0, 0.0), waypoint(1, 10.0, 10.0)])
    here = NavInput(0.0, 0.0, 0.0, 10.0, 0.0, 0.5, 0.0, ahead_s=3.0)
    ex.start(here)
    events_at = {}
    for k in range(400):
        t = 0.1 * k
        nav = NavInput(t, min(0.05 * k, 10.0), 0.0, 10.0, 0.0, 0.5, 0.0, ahead_s=3.0)
        _, events = ex.update(nav)
        for e in events:
            events_at[e] = t
        if ex.current_seq == 1 and "switched" not in events_at:
            events_at["switched"] = t
    # The predicted position is within 1 m at 9 m: t = 18 s; the report waits the 3 s the prediction is ahead.
    assert events_at["switched"] == pytest.approx(18.0, abs=0.11)
    assert events_at[ItemReached(0)] == pytest.approx(21.0, abs=0.11)
    assert events_at[CurrentChanged(1)] >= events_at[ItemReached(0)]     # in order, as a GCS reads them


def test_reached_at_once_without_a_prediction():
    ex = MissionExecutor(lambda lat, lon: (lat, lon))
    ex.load([waypoint(0, 10.0, 0.0), waypoint(1, 10.0, 10.0)])
    ex.start(NavInput(0.0, 0.0, 0.0, 10.0, 0.0))
    _, events = ex.update(NavInput(1.0, 9.5, 0.0, 10.0, 0.0))
    assert events == [ItemReached(0), CurrentChanged(1)]


def test_a_waypoint_waiting_for_its_depth_counts_once_the_depth_comes_wherever_the_current_put_it():
    """Arrived over the point but not at depth: it holds station there; a current that pushes it
    out of the acceptance radius meanwhile must not keep it from counting once the depth comes."""
    ex = MissionExecutor(lambda lat, lon: (lat, lon))
    ex.load([waypoint(0, 10.0, 0.0), waypoint(1, 30.0, 0.0)])
    ex.start(NavInput(0.0, 0.0, 0.0, 2.0, 0.0))
    _, events = ex.update(NavInput(1.0, 9.8, 0.0, 4.0, 0.0))          # there, 6 m short of its depth
    assert events == []
    _, events = ex.update(NavInput(2.0, 9.8, 2.5, 10.0, 0.0))         # at depth, 2.5 m downstream
    assert ItemReached(0) in events


def test_path_following_closes_the_heading_loop_on_the_predicted_state_bumplessly():
    from types import SimpleNamespace

    from autopilot.app import all_param_defs
    from autopilot.control.layer import ControlLayer
    from autopilot.coordination.modes import Setpoints
    from autopilot.params import ParamRegistry

    reg = ParamRegistry(all_param_defs())
    ctl = ControlLayer(reg, Allocator(load_frame(VEHICLE)))
    nav = SimpleNamespace(time_s=0.0, yaw_rad=0.0, body_rate_rad_s=(0.0, 0.0, 0.0), depth_m=10.0,
                          depth_rate_m_s=0.0, velocity_body_m_s=(0.5, 0.0, 0.0), position_ned_m=(0, 0, 10),
                          velocity_ned_m_s=(0.5, 0.0, 0.0))
    hold = Setpoints(heading_rad=math.radians(10.0))
    for k in range(50):                                      # heading hold on the measured state
        nav.time_s = k * DT
        ctl.update(hold, nav, DT)
    before = ctl.wrench[5]
    assert before > 0.0
    ahead = Setpoints(heading_rad=math.radians(10.0), heading_ahead=(math.radians(10.0), 0.0))
    nav.time_s += DT
    ctl.update(ahead, nav, DT)
    assert ctl.wrench[5] == pytest.approx(before, rel=0.05)  # bumpless onto the predicted state
    settled = ctl.wrench[5]
    # 5 deg short of the set-point predicted, on target now: the loop answers the prediction.
    nav.time_s += DT
    ctl.update(Setpoints(heading_rad=math.radians(10.0), heading_ahead=(math.radians(5.0), 0.0)), nav, DT)
    assert ctl.wrench[5] - settled == pytest.approx(reg["WPNAV_HKP"] * math.radians(5.0), rel=0.05)
    nav.time_s += DT
    ctl.update(hold, nav, DT)                                # back to seed 001's switch: bumpless again
    assert ctl.wrench[5] == pytest.approx(settled + reg["WPNAV_HKP"] * math.radians(5.0), rel=0.1)


def test_in_path_following_the_heading_switch_is_held_on_its_compensated_fixed_law():
    """One delay compensator in AUTO, chosen by seed 001's switch: a predictive law active before
    is switched out (bumplessly), and a valid identification does not bring it back while the path
    PID flies the predicted state (docs/ADAPTIVE.md: it flew the survey worse)."""
    from types import SimpleNamespace

    from autopilot.app import all_param_defs
    from autopilot.control.layer import ControlLayer
    from autopilot.control.supervisor import FIXED, PREDICTIVE
    from autopilot.coordination.modes import Setpoints
    from autopilot.params import ParamRegistry

    reg = ParamRegistry(all_param_defs())
    ctl = ControlLayer(reg, Allocator(load_frame(VEHICLE)))
    nav = SimpleNamespace(time_s=0.0, yaw_rad=0.0, body_rate_rad_s=(0.0, 0.0, 0.0), depth_m=10.0,
                          depth_rate_m_s=0.0, velocity_body_m_s=(0.5, 0.0, 0.0), position_ned_m=(0, 0, 10),
                          velocity_ned_m_s=(0.5, 0.0, 0.0))
    ctl.heading.switch.force(PREDICTIVE, 0.0)
    hold = Setpoints(heading_rad=math.radians(10.0))
    for k in range(50):
        nav.time_s = k * DT
        ctl.update(hold, nav, DT)
    before = ctl.wrench[5]
    nav.time_s += DT
    ctl.update(Setpoints(heading_rad=math.radians(10.0), heading_ahead=(math.radians(10.0), 0.0)), nav, DT)
    sw = ctl.heading.switch
    assert sw.active == FIXED and sw.last_event.reason == "path following"
    assert ctl.heading_fixed.on_path and ctl.wrench[5] == pytest.approx(before, rel=0.05)
    est = SimpleNamespace(valid=True, K=0.0286, tau_s=3.35, delay_s=3.0)
    for k in range(10):
        ctl.heading.apply(est, nav.time_s + k)           # 10 s of a valid identification
    assert sw.active == FIXED


def test_a_delay_set_in_flight_predicts_as_a_predictor_built_with_it():
    """``set_delay`` (the dead time identified in flight, adaptive/thrust_delay.py): with the history
    kept for it, the next prediction is the one a predictor built with that delay gives."""
    model = load_nominal_model(VEHICLE)
    flown, built = ManoeuvringPredictor.from_nominal(model), ManoeuvringPredictor.from_nominal(model)
    built.delay_s = built.history_s = 3.6
    flown.history_s = 5.0
    for k in range(500):
        t = k * DT
        yaw_nm = 20.0 if 4.0 <= t < 6.5 else -5.0
        for p in (flown, built):
            p.record(t, 30.0, 0.0, yaw_nm)
    start = HorizontalState(0.0, 0.0, 0.0, 0.5, 0.0, 0.0)
    before = flown.predict(10.0, start)
    flown.set_delay(3.6)
    after, reference = flown.predict(10.0, start), built.predict(10.0, start)
    assert after.yaw_rad == pytest.approx(reference.yaw_rad, abs=1e-9)
    assert after.north_m == pytest.approx(reference.north_m, abs=1e-9)
    assert after.north_m - before.north_m > 0.1          # half a second more of way made: the delay matters
    with pytest.raises(ValueError):
        flown.set_delay(-1.0)


def test_a_prediction_that_diverges_is_not_flown():
    """Far outside its envelope (a yaw rate of 1e150 rad/s) the model overflows: no state, not inf."""
    pred = ManoeuvringPredictor.from_nominal(load_nominal_model(REPO / "params" / "frames" / "arctic.yaml"))
    for k in range(300):
        pred.record(k * DT, 40.0, 0.0, 5.0)
        pred.water_velocity(k * DT, 0.0)
    assert pred.water_velocity(300 * DT, 0.0)[0] > 0.05                     # a speed, from the thrust
    assert pred.predict(300 * DT, HorizontalState(0.0, 0.0, 0.0, 0.5, 0.0, 0.0)) is not None
    assert pred.predict(300 * DT, HorizontalState(0.0, 0.0, 0.0, 0.5, 1e150, 1e150)) is None
    pred.water_velocity(305 * DT, 1e300)                                # sway grows to ~1e298 m/s,
    assert pred.water_velocity(310 * DT, 1e300) == (0.0, 0.0)           # then overflows: the log starts again
    assert all(map(math.isfinite, pred.water_velocity(311 * DT, 0.0)))
