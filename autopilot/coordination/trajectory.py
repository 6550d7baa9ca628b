"""GUIDED trajectory streams flown by seed 002's law on a surge/pitch/yaw vehicle (TRJ_LAW).

A frame whose actuators give a surge force, a pitch moment and a yaw moment and nothing on sway or
heave (seed 002's torpedo) can fly seed 002's predefined-time law (TRJ_LAW 1), the same without its
RBF term (3) or the fixed-time comparison (2) (control/predefined_time.py): the law turns the GUIDED
reference (position and velocity, guidance/offboard.py) into tau_u, tau_q, tau_r, which go through
the allocator in place of the project's loops. TRJ_LAW 0 leaves GUIDED to the project's loops.

Refused: TRJ_LAW > 0 on any other frame (PARAM_SET answered with the unchanged value and a
STATUSTEXT). The Arctic AUV has sway and heave thrust: the law's decoupling treats those axes as
unactuated, and its own loops track the trajectory with them directly. A surface vessel has no
pitch moment. With TRJ_LAW 0, GUIDED on the torpedo is refused at the mode change (no sway), and
TRJ_LAW cannot be set to 0 while the torpedo flies GUIDED.

The law's clock starts when a reference starts (a stream's first set-point, the entry's hold);
what the actuators give (after their limits) is fed back to the disturbance observer.
"""

from __future__ import annotations

import numpy as np

from ..control.predefined_time import (
    NONE,
    SEED002,
    ActuatedModel,
    DisturbanceObserver,
    Gains,
    TrackingReference,
    TrackingState,
    TrajectoryTracker,
)
from ..vehicle import NominalModel

GRAVITY_M_S2 = 9.81
M_MARGIN = 1.1                  # the law's m above the largest of M_a (seed 002 eq. 44: m > m2)


def can_fly(capability) -> bool:
    """Surge force, pitch and yaw moments, no sway or heave force (X Y Z K M N capability)."""
    return capability[0] > 0.0 and capability[4] > 0.0 and capability[5] > 0.0 \
        and capability[1] <= 0.0 and capability[2] <= 0.0


def actuated_model(model: NominalModel) -> ActuatedModel:
    """Seed 002's actuated subsystem (M_a, C_a, D_a, G_a) from the vehicle's nominal model."""
    surge, yaw, pitch = model.axes[0], model.axes[2], model.pitch
    m, added = model.mass_kg, model.added
    return ActuatedModel((surge.inertia, pitch.inertia, yaw.inertia), (surge.linear, pitch.linear, yaw.linear),
                         (surge.quadratic, pitch.quadratic, yaw.quadratic), m + added[1], m + added[2], m + added[0],
                         m * GRAVITY_M_S2 * model.bg_m)


class TrajectoryPilot:
    """Owns the selected law; ``update`` each cycle of a GUIDED reference -> the wrench (X Y Z K M N)."""

    def __init__(self, params, model: NominalModel):
        self.params = params
        self.model = actuated_model(model)
        self.m_kg = M_MARGIN * max(self.model.inertia)
        self.tracker: TrajectoryTracker | None = None
        self.start_s: float | None = None
        self.last = None                              # the last TrackingOutput, for telemetry

    def selected(self) -> int:
        return int(self.params["TRJ_LAW"])

    def stop(self) -> None:
        """No reference this cycle: the next one starts the law afresh."""
        self.tracker, self.start_s, self.last = None, None, None

    def update(self, nav, ref, dt_s: float) -> tuple[float, ...]:
        """The wrench for ``ref`` (guidance/offboard.TrajectoryReference) from the navigation state ``nav``."""
        law = self.selected()
        if self.tracker is None or self.tracker.law != law:
            gains = Gains.from_params(self.params, self.m_kg)
            observer = DisturbanceObserver(self.model, self.params["TRJ_OBS_TC"]) if law == SEED002 else None
            self.tracker = TrajectoryTracker(law, gains, observer)
            self.start_s = nav.time_s
        n, e = ref.ne_m
        vn, ve = ref.velocity_ne_m_s
        state = TrackingState(tuple(nav.position_ned_m[:2]) + (nav.depth_m,), nav.pitch_rad, nav.yaw_rad,
                              tuple(nav.velocity_body_m_s), nav.body_rate_rad_s[1], nav.body_rate_rad_s[2])
        out = self.tracker.update(nav.time_s - self.start_s, state,
                                  TrackingReference((n, e, ref.depth_m), (vn, ve, ref.depth_rate_m_s)), dt_s)
        self.last = out
        tau_u, tau_q, tau_r = (float(x) for x in out.tau)
        return (tau_u, 0.0, 0.0, 0.0, tau_q, tau_r)

    def applied(self, wrench) -> None:
        """What the actuators were told (after the allocator's limits)."""
        if self.tracker is not None:
            self.tracker.applied(np.array([wrench[0], wrench[4], wrench[5]]))

    def named_values(self) -> dict[str, float]:
        """The RBF estimate f_NN (seed 002 Fig. 6) and the adaptive l0..l2 (Fig. 7) while a law flies."""
        if self.last is None or self.selected() == NONE:
            return {}
        f = self.last.f_nn
        out = {"TRJ_FU": float(f[0]), "TRJ_FQ": float(f[1]), "TRJ_FR": float(f[2])}
        out.update({f"TRJ_L{i}": float(v) for i, v in enumerate(self.tracker.adaptive.l_hat)})
        return out
