"""The shell loop: the select loop that serves both sockets around one Autopilot.

In lockstep a sim frame is the tick (``Autopilot.on_frame``); in real time the loop ticks the
scheduler on the wall clock and answers with the latest frame's time. Either way the sim link is
read first, then ground-station input within its per-cycle budget (links/intake.py); while no
frames come, the services and the heartbeat keep going on the wall clock.
"""

from __future__ import annotations

import select
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

SIM_RX_MAX = 64           # sim datagrams read per pass (sitl sends one a frame; the socket takes only sitl's)
IDLE_S = 0.1              # lockstep wake-up without frames: sim link loss seen in time


def service_links(app) -> None:
    """The sim link first; then ground-station input within this cycle's budget."""
    now = time.monotonic()                    # the GCS side lives on the wall clock (Autopilot._services)
    for msg in app.sim.receive(max_datagrams=SIM_RX_MAX):
        if app.inbox.take(msg):
            app.on_frame()
    if not app.gcs_intake.exhausted:
        app.gcs_intake.service(app.gcs.receive, now_s=now)


def run(app, stop=lambda: False) -> None:
    """Serve both links until ``stop()`` is true or a reboot / shutdown is asked for; then save."""
    period = app.scheduler.period_s
    next_tick = time.monotonic()
    last_hello = 0.0
    last_idle_heartbeat = 0.0
    sim_only, both = [app.sim.sock], [app.sim.sock, app.gcs.link.sock]
    requests = app.dispatcher
    while not (stop() or requests.reboot_requested or requests.shutdown_requested):
        now_wall = time.monotonic()
        if now_wall - last_hello >= 1.0:
            last_hello = now_wall
            app.sim_link.hello()
        timeout = IDLE_S if app.lockstep else max(0.0, next_tick - now_wall)
        # A spent ground-station budget leaves its input in the socket until the next cycle.
        select.select(sim_only if app.gcs_intake.exhausted else both, [], [], timeout)
        service_links(app)
        if app.sim_link.check_lost(now_wall, app.params["SIM_LINK_TMO_S"], app.inbox.frames > 0):
            app.gcs.statustext(mavlink.MAV_SEVERITY_CRITICAL, "Sim link lost")
        if app.lockstep:
            # With no frames the clock stands still: keep the heartbeat and the services going.
            if app.sim_link.silent_s(now_wall) > IDLE_S:
                app.services(now_wall)
                if now_wall - last_idle_heartbeat >= 1.0:
                    last_idle_heartbeat = now_wall
                    app.gcs.send_heartbeat()
            continue
        if time.monotonic() >= next_tick:
            next_tick += period
            if next_tick < time.monotonic():
                next_tick = time.monotonic() + period
            app.scheduler.tick(app.clock.now())
            if app.inbox.frame_time_usec >= 0:
                app.reply()
    if app.param_store is not None:
        if app.param_store.dirty:
            app.param_store.save(app.params)
        app.param_store.flush()
