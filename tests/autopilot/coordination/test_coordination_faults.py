"""Fault diagnosis of the coordination layer (autopilot/coordination/faults.py)."""

import dataclasses
import math
import random
from pathlib import Path

import pytest
import yaml

from autopilot.control.allocation import Allocator, load_frame
from autopilot.coordination.faults import (
    _TIMED,
    FAULTS,
    PARAMS,
    Action,
    FaultInputs,
    FaultMonitor,
    load_nominal_model,
    sent_wrench,
)
from autopilot.navigation.navigator import NavHealth, SensorHealth
from autopilot.params import ParamRegistry
from tools.harness import REPO

VEHICLE = REPO / "params" / "vehicles" / "arctic.yaml"      # the plant: sitl's side of a closed loop
FRAME = REPO / "params" / "frames" / "arctic.yaml"          # the autopilot's own description
DT = 0.02   # the 50 Hz loop


def sensor(healthy=True, frozen=False, present=True):
    return SensorHealth(present=present, healthy=healthy, test_ratio=0.1, fused=10, rejected=0, pre_rejected=0,
                        frozen=frozen)


def health(t=0.0, **changes):
    h = NavHealth(time_s=t, initialised=True, good_to_control=True, gyro=sensor(), accel=sensor(), mag=sensor(),
                  pressure=sensor(), dvl=sensor(), gps=sensor(healthy=False), dvl_bottom_lock=True,
                  origin_set=True, pos_horiz_sd_m=0.5, pos_vert_sd_m=0.05, vel_sd_m_s=0.01, heading_sd_rad=0.01,
                  gps_realigns=0, dvl_realigns=0, preprocess={})
    return dataclasses.replace(h, **changes)


def registry(**values):
    reg = ParamRegistry(PARAMS)
    for name, value in values.items():
        reg.set(name, value)
    return reg


def inputs(t, nav=None, **kw):
    kw.setdefault("depth_m", 10.0)
    kw.setdefault("armed", True)
    return FaultInputs(time_s=t, wall_time_s=kw.pop("wall", t), nav=nav if nav is not None else health(t), **kw)


def drive(mon, t0, t1, make):
    """Call update every cycle on [t0, t1); return [(t, event)]."""
    out = []
    n = int(round((t1 - t0) / DT))
    for k in range(n):
        t = t0 + k * DT
        out += [(t, e) for e in mon.update(make(t))]
    return out


NAV_FAULTS = [
    ("depth_sensor", dict(pressure=sensor(healthy=False), good_to_control=False)),
    ("depth_sensor", dict(pressure=sensor(frozen=True))),
    ("imu", dict(gyro=sensor(healthy=False))),
    ("imu", dict(accel=sensor(frozen=True))),
    ("compass", dict(mag=sensor(healthy=False))),
    ("compass", dict(mag=sensor(frozen=True))),
    ("dvl", dict(dvl=sensor(healthy=False), dvl_bottom_lock=False)),
    ("ekf", dict(good_to_control=False)),
]


@pytest.mark.parametrize("fault,bad", NAV_FAULTS)
def test_nav_fault_fires_within_a_second_and_clears_with_hysteresis(fault, bad):
    mon = FaultMonitor(registry())
    assert drive(mon, 0.0, 5.0, lambda t: inputs(t)) == []
    events = drive(mon, 5.0, 8.0, lambda t: inputs(t, health(t, **bad)))
    onsets = [(t, e) for t, e in events if e.onset]
    assert fault in [e.fault for _, e in onsets]
    t_on, ev = next((t, e) for t, e in onsets if e.fault == fault)
    if fault in _TIMED:
        # navigation's flags are already timed (NAV_TOUT_*, NAV_FRZ_*): no second debounce
        assert t_on == 5.0 and ev.latency_s == 0.0
    else:
        assert 5.0 + 0.5 - 1e-9 <= t_on <= 6.0          # persistence respected, detected within 1 s
    assert ev.action == Action(int(mon.params[FAULTS[fault][0]]))
    assert fault in mon.active and len(ev.text) <= 50 and ev.text.startswith("Failsafe")
    # healthy again: still active for FS_CLEAR_S (2 s), cleared after
    events = drive(mon, 8.0, 9.9, lambda t: inputs(t))
    assert not [e for _, e in events if e.fault == fault] and fault in mon.active
    events = drive(mon, 9.9, 10.5, lambda t: inputs(t))
    clears = [(t, e) for t, e in events if e.fault == fault]
    assert len(clears) == 1 and not clears[0][1].onset and fault not in mon.active
    assert clears[0][0] >= 10.0 - 1e-9


@pytest.mark.parametrize("fault,bad", [(f, b) for f, b in NAV_FAULTS if f not in _TIMED])
def test_a_short_glitch_does_not_fire(fault, bad):
    mon = FaultMonitor(registry())
    drive(mon, 0.0, 5.0, lambda t: inputs(t))
    for _ in range(5):   # 0.2 s bad, 0.3 s good, repeated: never 0.5 s in a row
        events = drive(mon, 5.0, 5.2, lambda t: inputs(t, health(t, **bad)))
        events += drive(mon, 5.2, 5.5, lambda t: inputs(t))
        assert not [e for _, e in events if e.fault == fault]
    assert not mon.active


def test_action_follows_its_parameter():
    mon = FaultMonitor(registry(FS_DEPTH_ACTION=3))
    ev = [e for _, e in drive(mon, 0.0, 2.0, lambda t: inputs(t, health(t, pressure=sensor(frozen=True))))]
    assert [e.action for e in ev if e.fault == "depth_sensor"] == [Action.HOLD]
    assert mon.worst_action() == Action.HOLD
    mon.params.set("FS_DEPTH_ACTION", 4)            # a change applies to the active fault at once
    assert mon.worst_action() == Action.SURFACE
    mon.params.set("FS_DEPTH_ACTION", 0)            # disabled: cleared at the next cycle
    ev = mon.update(inputs(2.0, health(2.0, pressure=sensor(frozen=True))))
    assert [(e.fault, e.onset) for e in ev] == [("depth_sensor", False)]
    assert mon.worst_action() == Action.DISABLED
    assert drive(mon, 2.02, 4.0, lambda t: inputs(t, health(t, pressure=sensor(frozen=True)))) == []


def test_a_surface_vessel_ignores_its_pressure_sensor_and_the_depth_limit():
    stuck = lambda t: inputs(t, health(t, pressure=sensor(frozen=True)), depth_m=150.0)   # noqa: E731
    assert {e.fault for _, e in drive(FaultMonitor(registry()), 0.0, 2.0, stuck)} == {"depth_sensor", "depth_limit"}
    assert drive(FaultMonitor(registry(), surface_vessel=True), 0.0, 2.0, stuck) == []


def test_defaults_follow_the_brief():
    reg = registry()
    assert reg["FS_DEPTH_ACTION"] == Action.CUT_THRUST and reg["FS_DMAX_ACTION"] == Action.SURFACE
    assert reg["FS_DVL_ACTION"] == Action.WARN and reg["FS_THR_ACTION"] == Action.SURFACE
    assert reg["FS_EKF_ACTION"] in (Action.HOLD, Action.SURFACE) and reg["FS_GCS_ENABLE"] in (1, 3)
    assert reg["FS_DEPTH_MAX"] == 100.0 and reg["FS_PERSIST_S"] == 0.5
    assert all(len(d.name) <= 16 for d in PARAMS)
    assert {FAULTS[f][0] for f in FAULTS} <= set(reg.names())


def test_parameters_are_in_the_autopilot_registry_once():
    from autopilot.app import all_param_defs
    reg = ParamRegistry(all_param_defs())           # raises on a duplicate name
    assert all(d.name in reg for d in PARAMS)


def test_dvl_and_ekf_only_after_they_were_good():
    mon = FaultMonitor(registry())
    never = health(0.0, dvl=sensor(healthy=False), dvl_bottom_lock=False, good_to_control=False)
    assert drive(mon, 0.0, 5.0, lambda t: inputs(t, dataclasses.replace(never, time_s=t))) == []
    assert mon.update(inputs(5.0, None)) == []      # navigation not initialised: nothing to judge


def test_depth_limit_at_fs_depth_max():
    mon = FaultMonitor(registry())
    assert drive(mon, 0.0, 3.0, lambda t: inputs(t, depth_m=99.8)) == []
    ev = drive(mon, 3.0, 4.0, lambda t: inputs(t, depth_m=100.3))
    (t_on, e), = ev
    assert e.fault == "depth_limit" and e.action == Action.SURFACE and 3.5 - 1e-9 <= t_on <= 4.0
    assert "100.3m" in e.text and len(e.text) <= 50
    mon = FaultMonitor(registry(FS_DEPTH_MAX=50.0))
    assert [e.fault for _, e in drive(mon, 0.0, 1.0, lambda t: inputs(t, depth_m=60.0))] == ["depth_limit"]


def test_gcs_timeout_only_armed_and_after_a_first_heartbeat():
    reg = registry(FS_GCS_ENABLE=3, FS_GCS_TIMEOUT=5.0)
    # never heard: no failsafe however long
    mon = FaultMonitor(reg)
    assert drive(mon, 0.0, 20.0, lambda t: inputs(t, gcs_last_heartbeat_wall_s=None)) == []
    # heard once at wall 100 s, disarmed: no failsafe
    mon = FaultMonitor(reg)
    assert drive(mon, 0.0, 20.0, lambda t: inputs(t, wall=100.0 + t, armed=False,
                                                  gcs_last_heartbeat_wall_s=100.0)) == []
    # armed: lost as soon as the heartbeat is FS_GCS_TIMEOUT old (wall time), whatever the sim time does
    mon = FaultMonitor(reg)
    ev = drive(mon, 0.0, 10.0, lambda t: inputs(1.0, wall=100.0 + t, gcs_last_heartbeat_wall_s=100.0))
    (t_on, e), = ev
    assert e.fault == "gcs" and e.action == Action.HOLD and 5.0 < t_on <= 5.0 + DT + 1e-9
    assert e.latency_s == 0.0
    # heartbeats again at 1 Hz: cleared after the hysteresis
    ev = drive(mon, 10.0, 13.0, lambda t: inputs(1.0, wall=100.0 + t, gcs_last_heartbeat_wall_s=100.0 + math.floor(t)))
    assert [(e.fault, e.onset) for _, e in ev] == [("gcs", False)]


def test_sim_link_lost_on_the_wall_clock():
    mon = FaultMonitor(registry(FS_SIM_ACTION=5))
    # lockstep without frames: sim time stands still, the shell keeps calling from its idle loop
    ev = drive(mon, 0.0, 2.0, lambda t: inputs(7.0, wall=50.0 + t, sim_link_lost=True))
    assert [(e.fault, e.action) for _, e in ev] == [("sim_link", Action.CUT_THRUST)]


def test_worst_action_picks_the_most_severe():
    mon = FaultMonitor(registry())
    bad = dict(dvl=sensor(healthy=False), dvl_bottom_lock=False, pressure=sensor(frozen=True))
    drive(mon, 0.0, 1.0, lambda t: inputs(t))
    drive(mon, 1.0, 3.0, lambda t: inputs(t, health(t, **bad), depth_m=101.0))
    assert set(mon.active) == {"dvl", "depth_sensor", "depth_limit"}
    assert mon.worst_action() == Action.CUT_THRUST
    bad.pop("pressure")                             # the depth sensor recovers: surface is the worst left
    drive(mon, 3.0, 6.0, lambda t: inputs(t, health(t, **bad), depth_m=101.0))
    assert set(mon.active) == {"dvl", "depth_limit"} and mon.worst_action() == Action.SURFACE
    rep = mon.report()
    assert rep["counts"]["depth_sensor"] == 1 and rep["counts"]["gcs"] == 0
    assert rep["latency_s"]["depth_limit"] == pytest.approx(0.5, abs=0.03)
    assert rep["latency_s"]["depth_sensor"] == 0.0 and rep["latency_s"]["dvl"] == 0.0


def test_imu_spike_is_reported_once_and_clears():
    mon = FaultMonitor(registry())

    def counts(spikes):
        return {"gyro": {"accepted": 100, "range": 0, "frozen": 0, "spike": spikes, "step": 0},
                "accel": {"accepted": 100, "range": 0, "frozen": 0, "spike": 0, "step": 0}}
    assert drive(mon, 0.0, 2.0, lambda t: inputs(t, health(t, preprocess=counts(0)))) == []
    ev = drive(mon, 2.0, 5.0, lambda t: inputs(t, health(t, preprocess=counts(2))))   # two samples refused at 2 s
    assert [(t, e.fault, e.onset) for t, e in ev] == [(2.0, "imu_spike", True),
                                                     (pytest.approx(4.03, abs=0.02), "imu_spike", False)]
    assert ev[0][1].action == Action.WARN and ev[0][1].text == "Failsafe: IMU spike (warn)"
    assert "imu" not in mon.active                  # the samples were refused: the IMU itself is fine


def test_navigation_that_stops_moving_is_an_imu_fault():
    # Frames arrive without gyro or accel: the navigator's clock stands still (so do its timeouts).
    mon = FaultMonitor(registry())
    assert drive(mon, 0.0, 2.0, lambda t: inputs(t, health(t - 0.1), frame_time_s=t)) == []
    ev = drive(mon, 2.0, 3.0, lambda t: inputs(t, health(2.0), frame_time_s=t))
    (t_on, e), = ev
    assert e.fault == "imu" and 2.3 < t_on <= 2.3 + DT + 1e-9
    # no frames at all (the sim link stopped): that is the sim_link fault, not the IMU's
    mon = FaultMonitor(registry())
    assert drive(mon, 0.0, 3.0, lambda t: inputs(t, health(0.5), frame_time_s=0.5)) == []


# --------------------------------------------------------------------------- thruster residual

def test_model_loader_reads_the_vehicle_file():
    m = load_nominal_model(FRAME)
    surge, heave, yaw = m.axes
    import yaml
    hy = yaml.safe_load(FRAME.read_text())["hydrodynamics"]
    assert heave.inertia == pytest.approx(280.0 - hy["added_mass"]["Z_wdot"])
    assert yaw.inertia == pytest.approx(101.73 - hy["added_mass"]["N_rdot"])
    assert heave.linear == hy["linear_damping"]["Z_w"] and yaw.quadratic == hy["quadratic_damping"]["N_rr"]
    assert heave.restoring == -2.7 and m.delays_s == (3.0, 0.0, 3.0)    # the horizontal thrusters' dead time
    assert heave.capability == pytest.approx(120.0) and m.thruster_tau_s == pytest.approx(0.1)
    with pytest.raises(ValueError):
        load_nominal_model(Path(__file__))


def test_sent_wrench_is_what_the_thrusters_were_told():
    alloc = Allocator(load_frame(FRAME))
    demand = (30.0, -10.0, 40.0, 0.0, 0.0, 5.0)
    cmds, limited = alloc.allocate(demand)
    assert not limited and sent_wrench(alloc, cmds) == pytest.approx(demand, abs=1e-9)
    cmds, limited = alloc.allocate((0.0, 0.0, 400.0, 0.0, 0.0, 0.0))
    assert limited and sent_wrench(alloc, cmds)[2] == pytest.approx(160.0)


FRAMES = REPO / "params" / "frames"


def test_moment_actuators_give_moment_capability_not_force():
    """The torpedo's tau_q, tau_r and the ship's tau_r are pure moments (kind: moment): the thruster
    check's yaw axis has their capability and heave none (read as forces, yaw had 0 and heave 500 N)."""
    surge, heave, yaw = load_nominal_model(FRAMES / "torpedo.yaml").axes
    assert surge.capability == pytest.approx(300.0)          # min(500 forward, 300 reverse)
    assert yaw.capability == pytest.approx(500.0)            # tau_r: min(700, 500) N m
    assert heave.capability == 0.0
    ship = load_nominal_model(FRAMES / "ship.yaml")
    assert ship.axes[2].capability == pytest.approx(1.0e6) and ship.axes[1].capability == 0.0
    # the same meaning as allocation's: each axis's capability is what the allocator's columns give
    alloc = Allocator(load_frame(FRAMES / "torpedo.yaml"))
    assert alloc.wrench([0.0, 0.0, 1.0]) == pytest.approx((0, 0, 0, 0, 0, 700.0))


def _old_delayed_command(hist, delays, t, cmd):
    """The fault monitor's delay line as it was (a scan of the history): the reference of _DelayLine."""
    if not hist or t > hist[-1][0]:
        hist.append((t, cmd))
    while len(hist) > 1 and hist[1][0] <= t - max(delays) - 1e-9:
        hist.popleft()
    out = []
    for j, delay in enumerate(delays):
        value = math.nan
        for ts, c in reversed(hist):
            if ts <= t - delay + 1e-9:
                value = c[j]
                break
        out.append(value)
    return tuple(out)


def test_delay_line_gives_what_the_history_scan_gave():
    from collections import deque

    from autopilot.coordination.faults import _DelayLine
    rng = random.Random(3)
    for delays in ((3.0, 0.0, 3.0), (0.0, 0.0, 0.0), (0.5, 1.7, 0.02)):
        line, hist, t = _DelayLine(delays), deque(), 0.0
        for k in range(3000):
            # 50 Hz with jitter, repeated stamps (idle lockstep calls), gaps, and once a step back
            t += rng.choice((0.02, 0.02, 0.021, 0.0, 0.5)) if k != 1500 else -0.7
            cmd = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1))
            new, old = line(t, cmd), _old_delayed_command(hist, delays, t, cmd)
            assert new == pytest.approx(old, nan_ok=True), (k, t)


def _plant_constants(axis):
    """The plant's 1-DOF constants straight from the YAML (not through the module's loader)."""
    doc = yaml.safe_load(VEHICLE.read_text())
    rb, hy = doc["rigid_body"], doc["hydrodynamics"]
    if axis == "heave":
        return (rb["mass_kg"] - hy["added_mass"]["Z_wdot"], hy["linear_damping"]["Z_w"],
                hy["quadratic_damping"]["Z_ww"], -rb["residual_buoyancy_n"], 2)
    if axis == "yaw":
        return (rb["inertia_kg_m2"][2] - hy["added_mass"]["N_rdot"], hy["linear_damping"]["N_r"],
                hy["quadratic_damping"]["N_rr"], 0.0, 5)
    return (rb["mass_kg"] - hy["added_mass"]["X_udot"], hy["linear_damping"]["X_u"],
            hy["quadratic_damping"]["X_uu"], 0.0, 0)


def simulate(axis, duration_s, efficiency=1.0, fault_at_s=0.0, seed=0, params=None, nav_changes=None,
             fin_axes=frozenset()):
    """1-DOF closed loop (PD on position/heading, steps every 20 s) with 0.1 s rotor lag, 8 substeps per
    cycle; velocity noise 3 mm/s, rate noise 0.05 deg/s. Returns (onset times, times the fault was active)."""
    inertia, lin, quad, restoring, idx = _plant_constants(axis)
    # The synthetic 1-DOF plants here have no transport delay.
    mon = FaultMonitor(registry(**(params or {})), dataclasses.replace(load_nominal_model(FRAME), delays_s=(0, 0, 0)),
                       fin_axes=fin_axes)
    rng = random.Random(seed)
    sv, sr = 0.003, math.radians(0.05)
    pos, vel, thrust, cmd = 10.0 if axis == "heave" else 0.0, 0.0, 0.0, 0.0
    sub = 8
    h = DT / sub
    onsets = []
    for k in range(int(round(duration_s / DT))):
        t = k * DT
        eff = efficiency if t >= fault_at_s else 1.0
        for _ in range(sub):
            thrust += (1.0 - math.exp(-h / 0.1)) * (cmd - thrust)
            acc = (eff * thrust + lin * vel + quad * abs(vel) * vel + restoring) / inertia
            vel += h * acc
            pos += h * vel
        t += DT
        nu = [rng.gauss(0.0, sv) for _ in range(3)] + [rng.gauss(0.0, sr) for _ in range(3)]
        nu[idx] += vel
        wrench = [0.0] * 6
        wrench[idx] = cmd
        depth = pos if axis == "heave" else 10.0
        nav = health(t, **(nav_changes or {}))
        for e in mon.update(inputs(t, nav, velocity_body_m_s=tuple(nu[:3]), body_rate_rad_s=tuple(nu[3:]),
                                   wrench=tuple(wrench), depth_m=depth)):
            if e.fault == "thruster" and e.onset:
                onsets.append((t, e))
        step = int(t / 20.0) % 2
        if axis == "heave":
            cmd = max(-120.0, min(120.0, 150.0 * ((14.0 if step else 10.0) - pos) - 400.0 * nu[idx] + 2.7))
        elif axis == "yaw":
            cmd = max(-90.0, min(90.0, 40.0 * ((0.5 if step else -0.5) - pos) - 90.0 * nu[idx]))
        else:   # surge: a speed loop stepping 0.2 <-> 0.5 m/s
            cmd = max(-120.0, min(120.0, 300.0 * ((0.5 if step else 0.2) - nu[idx]) + 60.0))
    return onsets, mon


@pytest.mark.parametrize("axis", ["heave", "yaw"])
@pytest.mark.parametrize("fault_at_s", [20.5, 40.5])   # each early in a step, while the demand is large
def test_half_thrust_is_detected_within_1_2_s(axis, fault_at_s):
    """The monitor flies the nominal model against the plant's constants: 0.84-1.08 s (EXPERIMENTS.md)."""
    onsets, mon = simulate(axis, fault_at_s + 3.0, efficiency=0.5, fault_at_s=fault_at_s)
    assert onsets, mon.report()
    t_on, e = onsets[0]
    assert fault_at_s < t_on <= fault_at_s + 1.2
    assert e.action == Action.SURFACE and axis in e.text and len(e.text) <= 50
    assert mon.ratio[axis] == pytest.approx(-0.5, abs=0.15)


def test_an_axis_a_fin_drives_is_not_judged():
    """A fin's moment depends on the flow's angle at it, which the nominal model lacks (torpedo-fins)."""
    onsets, mon = simulate("yaw", 43.5, efficiency=0.5, fault_at_s=40.5, fin_axes=frozenset({5}))
    assert onsets == [] and "yaw" not in mon.ratio


def test_surge_check_when_enabled():
    still = {"FS_THR_AXES": 7, "FS_THR_CURR": 0.0}     # surge is judgeable only in still water
    onsets, _ = simulate("surge", 24.0, efficiency=0.5, fault_at_s=20.5, params=still)
    assert onsets and 20.5 < onsets[0][0] <= 21.5
    onsets, _ = simulate("surge", 24.0, efficiency=0.5, fault_at_s=20.5, params={"FS_THR_CURR": 0.0})
    assert not onsets                                 # default axes: surge not checked
    onsets, _ = simulate("surge", 24.0, efficiency=0.5, fault_at_s=20.5, params={"FS_THR_AXES": 7})
    assert not onsets   # at 0.2-0.5 m/s a 0.1 m/s current could explain it: no verdict


@pytest.mark.parametrize("axis,seed", [("heave", 1), ("yaw", 2)])
def test_full_thrust_with_noise_does_not_fire_in_600_s(axis, seed):
    onsets, mon = simulate(axis, 600.0, seed=seed)
    assert not onsets, onsets[0]
    assert axis in mon.ratio                           # the check was judging all along, not asleep
    assert mon.report()["counts"]["thruster"] == 0


def test_no_verdict_without_commanded_force():
    # hovering with a dead thruster and nothing commanded: nothing to judge, nothing declared
    mon = FaultMonitor(registry(), dataclasses.replace(load_nominal_model(FRAME), delays_s=(0, 0, 0)))
    ev = drive(mon, 0.0, 30.0, lambda t: inputs(t, velocity_body_m_s=(0.0, 0.0, 0.0),
                                                 body_rate_rad_s=(0.0, 0.0, 0.0), wrench=(0.0,) * 6))
    assert ev == [] and mon.ratio == {}


@pytest.mark.parametrize("nav_changes", [
    dict(good_to_control=False),                                  # navigation not good
    dict(dvl=sensor(healthy=False), vel_sd_m_s=0.05),             # velocity dead-reckoned, loose
])
def test_thruster_check_needs_trustworthy_velocities(nav_changes):
    onsets, mon = simulate("heave", 24.0, efficiency=0.5, fault_at_s=20.5, nav_changes=nav_changes)
    assert not onsets and "heave" not in mon.ratio
    onsets, _ = simulate("heave", 24.0, efficiency=0.5, fault_at_s=20.5,
                         nav_changes=dict(dvl=sensor(healthy=False), vel_sd_m_s=0.01))   # no DVL, still tight
    assert onsets


# --------------------------------------------------------------------------- closed loop on the real plant

def survey_setpoints(t):
    """Depth, heading and speed steps every 30 s (the closed-loop tests' default schedule)."""
    from autopilot.coordination.modes import Setpoints
    seg = int(t // 30) % 5
    return Setpoints(depth_m=[5.0, 10.0, 10.0, 20.0, 20.0][seg], heading_rad=math.radians([0, 0, 90, 90, -60][seg]),
                     surge_speed_m_s=[None, 0.3, 0.5, None, 0.6][seg])


def closed_loop(duration_s, current=(0.0, 0.0, 0.0), fail=None, fail_at_s=math.inf, seed=0,
                setpoints=survey_setpoints, start_depth_m=2.0, defaults=None, arm_after_s=2.0, vehicle=VEHICLE):
    """sitl's plant, thrusters and sensors with the autopilot's navigator, control layer and monitor,
    in process (lockstep at 50 Hz, physics at 100 Hz), flying ``setpoints(t)`` once armed (navigation
    good to control, after ``arm_after_s``). ``defaults`` overrides parameter defaults (the fixed laws
    by default, which this check was tuned on). Returns the fault onsets (t, event) and the monitor."""
    import numpy as np

    from autopilot.app import all_param_defs
    from autopilot.cli import PARAMS_DIR
    from autopilot.control import layer as control_layer
    from autopilot.navigation import NavConfig, Navigator
    from autopilot.params import load_yaml_defaults
    from sitl.dynamics import Plant, initial_state, step
    from sitl.environment import Environment
    from sitl.sensors import SensorSuite
    from sitl.thrusters import ThrusterBank
    from sitl.vehicle import load_vehicle

    env = Environment(current_ned_m_s=np.array(current, float))
    vehicle = load_vehicle(vehicle, env)
    plant, bank, sensors = Plant(vehicle, env), ThrusterBank(vehicle), SensorSuite(vehicle.sensors, env, seed)
    reg = ParamRegistry(all_param_defs())
    load_yaml_defaults(reg, PARAMS_DIR / "autopilot.yaml")    # as the autopilot starts (the EKF's IMU model)
    reg.set_defaults({"HDG_LAW": 0, "DEP_LAW": 0, **(defaults or {})})
    nav = Navigator(NavConfig.from_params(reg))
    ctl = control_layer.ControlLayer(reg, Allocator(load_frame(FRAME)))
    mon = FaultMonitor(reg, load_nominal_model(FRAME))
    x = list(map(float, initial_state((0.0, 0.0, start_depth_m))))
    tau, commands, onsets, armed = [0.0] * 6, [0.0] * 6, [], False
    for frame in range(int(round(duration_s / DT))):
        t = frame * DT
        if fail is not None and t >= fail_at_s:
            bank.set_fault_efficiency(fail, 0.0)
        fs = sensors.sample(t, x, lambda x=x, tau=tau: plant.derivative(x, tau)[7:13])
        if fs.gyro_rad_s is not None:
            nav.predict(t, fs.gyro_rad_s, fs.accel_m_s2)
        if fs.mag_gauss is not None:
            nav.update_magnetometer(fs.mag_gauss)
        if fs.abs_pressure_hpa is not None:
            nav.update_pressure(fs.abs_pressure_hpa * 100.0)
        if fs.dvl_new:
            nav.update_dvl(fs.dvl_velocity_m_s, fs.dvl_variance_m2_s2, fs.dvl_bottom_lock)
        if nav.initialised:
            h, st = nav.health, nav.state
            armed = armed or (h.good_to_control and t > arm_after_s)
            onsets += [(t, e) for e in mon.update(FaultInputs(
                time_s=t, wall_time_s=t, nav=h, depth_m=st.depth_m, armed=armed,
                wrench=sent_wrench(ctl.allocator, commands), wrench_limited=ctl.limited,
                velocity_body_m_s=st.velocity_body_m_s, body_rate_rad_s=st.body_rate_rad_s,
                roll_rad=st.roll_rad, pitch_rad=st.pitch_rad)) if e.onset]
            if armed:
                commands = ctl.update(setpoints(t), st, DT)
        for _ in range(2):
            tau = bank.step(commands)
            x = step(plant, x, tau, 0.01)
    return onsets, mon


def test_closed_loop_vertical_thruster_loss_is_detected_within_a_second():
    onsets, mon = closed_loop(33.0, fail=4, fail_at_s=30.5)       # vert_fwd dies as the dive to 10 m starts
    assert [e.fault for _, e in onsets] == ["thruster"], [e.text for _, e in onsets]
    t_on, e = onsets[0]
    assert 30.5 < t_on <= 31.5 and "heave" in e.text
    assert mon.ratio["heave"] == pytest.approx(-0.5, abs=0.1)


def test_closed_loop_in_a_current_does_not_fire():
    onsets, mon = closed_loop(150.0, current=(0.1, 0.05, 0.0))    # dive, cruise at 0.3-0.6 m/s, turns
    assert not onsets, [e.text for _, e in onsets]
    # Heave is judged on the way; the yaw demands of heading gains tuned for the 3 s dead time
    # stay under FS_THR_MIN of the yaw capability, so yaw goes unjudged here (docs/FAULTS.md).
    assert "heave" in mon.ratio


def hold_5m(t):
    from autopilot.coordination.modes import Setpoints
    return Setpoints(depth_m=5.0, heading_rad=0.0)


def test_a_vertical_current_needs_its_own_bound():
    # 5 cm/s of upwelling is 58 N of heave drag the model cannot see (Z_w): with the calm-water
    # default it reads as a heave thruster fault, and FS_THR_CURR_V bounds it away.
    onsets, _ = closed_loop(20.0, current=(0.0, 0.0, -0.05), setpoints=hold_5m)
    assert [e.fault for _, e in onsets] == ["thruster"] and "heave" in onsets[0][1].text
    onsets, mon = closed_loop(20.0, current=(0.0, 0.0, -0.05), setpoints=hold_5m,
                              defaults={"FS_THR_CURR_V": 0.075})
    assert not onsets, [e.text for _, e in onsets]
    assert abs(mon.ratio["heave"]) > 0.3        # judged, and beyond FS_THR_THRESH: only the bound keeps it quiet


def turn_back(t):
    """North at 0.5 m/s, then a turn back at speed at 60 s (the under-ice transect's end)."""
    from autopilot.coordination.modes import Setpoints
    return Setpoints(depth_m=10.0, heading_rad=0.0 if t < 60.0 else math.pi * 0.999, surge_speed_m_s=0.5)


STILL_WATER = {"FS_THR_CURR": 0.0, "FS_THR_AXES": 7}   # the under-ice scenario's check: no current bound


def test_a_turn_back_at_speed_is_not_a_yaw_fault():
    # The frame's added masses (a solid spheroid, Y_vdot -239.9) make a Munk moment six times the
    # plant's; the frame leaves them out of its Coriolis terms (added_mass_coriolis false) and so
    # does the check. With them in, this turn read "thruster yaw -44%" at 65 s, as the under-ice run
    # of seed 2 did in its turn back ("yaw -45%").
    onsets, mon = closed_loop(90.0, setpoints=turn_back, defaults=STILL_WATER, start_depth_m=10.0)
    assert not onsets, [e.text for _, e in onsets]
    assert {"surge", "yaw"} <= set(mon.ratio)              # both judged (none was before the first fix)


def test_a_plant_whose_thrust_comes_late_is_not_a_thruster_fault(tmp_path):
    # A drawn plant's horizontal dead time is 3.0 +/- 0.5 s where the frame says 3.0 (plant draw 3 of
    # the lawnmower: 3.41 s, whose survey ended in "thruster yaw +76%" at the surface). FS_THR_DLY_S
    # bounds a command delivered that much later; without the bound the same flight is a thruster fault
    # (surge, as it sets off).
    doc = yaml.safe_load(VEHICLE.read_text())
    for t in doc["thrusters"]:
        t["delay_s"] = 3.45 if t["delay_s"] > 0 else t["delay_s"]
    late = tmp_path / "arctic-late.yaml"
    late.write_text(yaml.safe_dump(doc, sort_keys=False))
    run = dict(setpoints=turn_back, start_depth_m=10.0, vehicle=str(late))
    onsets, mon = closed_loop(75.0, defaults=STILL_WATER, **run)
    assert not onsets, [e.text for _, e in onsets]
    assert "yaw" in mon.ratio                                # judged
    onsets, _ = closed_loop(75.0, defaults={**STILL_WATER, "FS_THR_DLY_S": 0.0}, **run)
    assert [e.fault for _, e in onsets] == ["thruster"], [e.text for _, e in onsets]


def test_a_main_lost_at_the_turn_back_is_seen_in_surge():
    onsets, mon = closed_loop(64.0, setpoints=turn_back, defaults=STILL_WATER, start_depth_m=10.0,
                              fail=0, fail_at_s=61.0)      # main_port, as the turn begins
    assert [e.fault for _, e in onsets] == ["thruster"], [e.text for _, e in onsets]
    t_on, e = onsets[0]
    assert 61.0 < t_on <= 62.2 and "surge" in e.text
    assert mon.ratio["surge"] == pytest.approx(-0.5, abs=0.1)


def test_undecidable_cycles_do_not_count_toward_persistence_or_hysteresis():
    from autopilot.coordination.faults import _Debounce
    d = _Debounce()
    assert d.step(True, 0.0, 0.5, 2.0) is None
    assert all(d.step(None, k * DT, 0.5, 2.0) is None for k in range(1, 100))   # 2 s without a verdict
    assert d.step(True, 2.0, 0.5, 2.0) is None and not d.active                  # only 0.02 s judged bad
    changes = [(k * DT, d.step(True, k * DT, 0.5, 2.0)) for k in range(101, 130)]
    t_on = next(t for t, c in changes if c == "onset")
    assert t_on == pytest.approx(2.48, abs=0.03)
    d.step(False, 3.0, 0.5, 2.0)
    assert all(d.step(None, 3.0 + k * DT, 0.5, 2.0) is None for k in range(1, 500)) and d.active
