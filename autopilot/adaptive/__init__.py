"""The adaptive layer of seed 001 (Fig. 5): online identification, validity, residual buoyancy.

Identification works in "model units" (heading in degrees, K in deg/s per
control unit as the paper reports it; depth in metres): see models.py.
"""

from .batch import (DelayScan, ModelFit, fit_angle_arx, fit_angle_arx2b, fit_fused_arx, fit_output_error,
                    fit_rate_arx, scan_delays)
from .buoyancy import BuoyancyEstimate, ResidualBuoyancyEstimator, residual_buoyancy
from .models import DEPTH_SCALE, HEADING_SCALE, NOMINAL_DEPTH, NOMINAL_HEADING, LoopModel
from .online import IdentConfig, IdentEstimate, OnlineIdentifier
from .rls import ArmaxEstimator, RecursiveLeastSquares, fuse_regressions
from .telemetry import U_DEP, U_HDG, estimate_values


def all_params():
    """Every ParamDef the adaptive layer declares (ID_*)."""
    from . import buoyancy, online
    return list(online.PARAMS) + list(buoyancy.PARAMS)
