"""Ground-station actions on simulated time, so a run is the same run every time.

A ground station's command reaches the autopilot on whichever lockstep frame
is being processed when it arrives: wall-clock luck. Here the rig's sitl
starts held (``auv-sitl --hold 0``); ``hold_at(t)`` asks sitl, over its monitor
link, to stand still at the first frame at or after ``t`` (MAV_CMD_DO_PAUSE_CONTINUE,
acknowledged when the clock stands there). The action is performed and
acknowledged by the autopilot while nothing moves, so it takes effect on that
frame whatever the machine's load; ``release()`` lets the clock run. Lockstep
order on loopback also means that when the hold is acknowledged the ground
station has already received everything the autopilot said before ``t``, so a
decision taken on what it heard ("origin set", "refused to arm") is the same in
every run.
"""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import common as mavlink

from .gcs import SITL_COMPONENT

PAUSE = mavlink.MAV_CMD_DO_PAUSE_CONTINUE
START_HELD = ["--hold", "0"]           # the sitl options of a rig driven by SimClock


class SimClock:
    def __init__(self, rig):
        self.rig = rig
        self.held_s: float | None = None

    def _send(self, pause: bool, t_s: float = 0.0) -> None:
        gcs = self.rig.gcs
        gcs.send(gcs.mav.command_long_encode(1, SITL_COMPONENT, PAUSE, 0, 0.0 if pause else 1.0, t_s,
                                             0, 0, 0, 0, 0), component=SITL_COMPONENT)

    def hold_at(self, t_s: float, wall_timeout_s: float = 120.0) -> float:
        """Run the simulation to the first frame at or after ``t_s`` and hold it there; the held time (s)."""
        gcs, target_ms = self.rig.gcs, round(t_s * 1000)
        held = []

        def grab(m):
            if (m.get_type() == "COMMAND_ACK" and m.get_srcComponent() == SITL_COMPONENT and m.command == PAUSE
                    and m.result == mavlink.MAV_RESULT_ACCEPTED and m.result_param2 >= target_ms):
                held.append(m.result_param2)

        gcs.handlers.append(grab)
        try:
            deadline = time.monotonic() + wall_timeout_s
            sent = -1e9
            while not held:
                now = time.monotonic()
                if now > deadline:
                    raise TimeoutError(f"sitl did not hold at {t_s:g} s within {wall_timeout_s:g} s")
                if self.rig.sitl.poll() is not None:
                    raise RuntimeError(f"sitl ended before the hold at {t_s:g} s")
                if SITL_COMPONENT in gcs.peers and now - sent > 2.0:
                    self._send(True, t_s)               # again if nothing came back: idempotent
                    sent = now
                gcs.poll(0.05)
        finally:
            gcs.handlers.remove(grab)
        self.held_s = held[0] / 1000.0
        return self.held_s

    def release(self) -> None:
        """Let the clock run freely (until the next hold_at)."""
        if SITL_COMPONENT in self.rig.gcs.peers:
            self._send(False)
        self.held_s = None

    def arm_when_ready(self, step_s: float = 0.5, limit_s: float = 120.0) -> None:
        """Arm, retried every ``step_s`` of simulated time while the pre-arm checks refuse (held each time)."""
        gcs = self.rig.gcs
        gcs.wait_autopilot(60.0)
        t0 = self.held_s if self.held_s is not None else self.hold_at(0.0)
        while gcs.arm() != mavlink.MAV_RESULT_ACCEPTED:
            if self.held_s - t0 > limit_s:
                raise TimeoutError("the autopilot refused to arm: " + "; ".join(gcs.statustexts[-3:]))
            self.hold_at(self.held_s + step_s)
