"""The shell loop (autopilot/shell.py) around a stand-in Autopilot: the sim link read first, the
ground-station budget, the idle heartbeat and services in lockstep, link loss said once, the
parameters saved at the end. The sockets are a local socketpair that select() watches."""

from __future__ import annotations

import socket
import time
from types import SimpleNamespace

from autopilot_stubs import FakeSimLink, registry

from autopilot import shell
from autopilot.links.simlink import SimEndpoint


def _app(frames_seen=0, lockstep=True, exhausted=False, stop_after=3):
    sock_a, sock_b = socket.socketpair()
    sim_link = SimEndpoint(FakeSimLink(), time.monotonic() - 5.0)     # the last frame came 5 s ago
    received = ["HIL_SENSOR"]
    said = []
    gcs = SimpleNamespace(link=SimpleNamespace(sock=sock_b), said=said, receive=lambda msg: None,
                          statustext=lambda severity, text: said.append(text),
                          send_heartbeat=lambda: said.append("HEARTBEAT"))
    app = SimpleNamespace(
        scheduler=SimpleNamespace(period_s=0.02), sim=SimpleNamespace(sock=sock_a),
        dispatcher=SimpleNamespace(reboot_requested=False, shutdown_requested=False), sim_link=sim_link,
        lockstep=lockstep, gcs_intake=SimpleNamespace(exhausted=exhausted, serviced=[]), params=registry(),
        inbox=SimpleNamespace(frames=frames_seen, take=lambda msg: msg == "HIL_SENSOR"), gcs=gcs,
        frames=[], services_runs=[], param_store=SimpleNamespace(dirty=True, saved=0, flushed=0))
    app.sim.receive = lambda max_datagrams: [received.pop()] if received else []
    app.on_frame = lambda: app.frames.append(1)
    app.services = app.services_runs.append
    app.gcs_intake.service = lambda handle, now_s: app.gcs_intake.serviced.append(handle)
    app.param_store.save = lambda params: setattr(app.param_store, "saved", app.param_store.saved + 1)
    app.param_store.flush = lambda: setattr(app.param_store, "flushed", app.param_store.flushed + 1)
    passes = []
    return app, lambda: passes.append(1) or len(passes) > stop_after


def test_service_links_reads_the_sim_first_then_the_ground_station_budget():
    app, _ = _app()
    shell.service_links(app)
    assert app.frames == [1] and app.gcs_intake.serviced == [app.gcs.receive]
    app, _ = _app(exhausted=True)
    shell.service_links(app)
    assert app.gcs_intake.serviced == []                       # a spent budget leaves input in the socket


def test_lockstep_without_frames_keeps_heartbeat_and_services_and_saves_at_the_end():
    app, stop = _app(frames_seen=0)
    shell.run(app, stop)
    assert len(app.sim_link.link.sent) == 1 and app.sim_link.link.sent[0].get_type() == "HEARTBEAT"   # hello
    assert len(app.services_runs) == 3 and app.gcs.said == ["HEARTBEAT"]
    assert not app.sim_link.lost                                # frames never flowed: nothing was lost
    assert (app.param_store.saved, app.param_store.flushed) == (1, 1)


def test_a_silent_sim_link_is_said_lost_once():
    app, stop = _app(frames_seen=1)
    app.sim.receive = lambda max_datagrams: []
    shell.run(app, stop)
    assert app.gcs.said.count("Sim link lost") == 1 and app.sim_link.timeouts == 1


def test_a_reboot_request_ends_the_loop():
    app, _ = _app()
    app.dispatcher.reboot_requested = True
    shell.run(app, lambda: False)
    assert app.sim_link.link.sent == [] and app.param_store.flushed == 1
