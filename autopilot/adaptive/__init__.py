"""The adaptive layer of seed 001 (Fig. 5): online identification, validity, residual buoyancy.

Identification works in "model units" (heading in degrees, K in deg/s per
control unit as the paper reports it; depth in metres): see models.py.
Modules: rls (recursive estimators), online (the per-loop identifier the
autopilot runs), thrust_delay (the horizontal thrust's dead time
for guidance's predictor), buoyancy, layer (the task the scheduler calls), batch
(offline fits for `auv ident`; it pulls in scipy.optimize, so the flight
program does not import it).
"""


def all_params():
    """Every ParamDef the adaptive layer declares (ID_*)."""
    from . import buoyancy, online, thrust_delay
    return list(online.PARAMS) + list(buoyancy.PARAMS) + list(thrust_delay.PARAMS)
