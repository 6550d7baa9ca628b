"""Names of the adaptive layer's NAMED_VALUE_FLOAT streams (at most 10 characters each).

The autopilot streams the loops' control quantities under ``U_HDG`` and
``U_DEP`` (control units: what the identification needs as its input, after
the law and before allocation), and ``tools/ident.py`` reads them back from a
.tlog. ``estimate_values`` gives the identifier's live figures under short
names for the same stream.
"""

from __future__ import annotations

from .online import IdentEstimate

U_HDG = "U_HDG"    # heading-loop control quantity (the paper's units)
U_DEP = "U_DEP"    # depth-loop control quantity


def estimate_values(est: IdentEstimate, loop_letter: str) -> dict[str, float]:
    """NAMED_VALUE_FLOAT name -> value for one identifier, e.g. loop_letter 'H' gives IDH_K, IDH_TAU..."""
    if len(loop_letter) != 1:
        raise ValueError(f"loop letter must be one character, got {loop_letter!r}")
    p = "ID" + loop_letter.upper()
    return {p + "_K": est.K, p + "_TAU": est.tau_s, p + "_D": float(est.delay_steps),
            p + "_RES": est.residual_var, p + "_VAL": 1.0 if est.valid else 0.0}
