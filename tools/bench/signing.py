"""Signing: with MAVLink 2 signing on, unsigned and wrongly signed commands are refused and counted."""

from __future__ import annotations

import hashlib
import tempfile
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink


def unsigned_refusal(attempts: int = 20) -> dict:
    """Signing on: unsigned commands from another station are refused (never acknowledged) and counted,
    while the signed ground station is still answered."""
    from tools.gcs import GroundStation, LinkTimeout
    from tools.harness import Rig, RigOptions

    key = hashlib.sha256(b"auvpilot bench").digest()
    with tempfile.TemporaryDirectory() as tmp:
        keyfile = Path(tmp) / "key"
        keyfile.write_bytes(key)
        rig = Rig(RigOptions(autopilot_args=["--signing-key", str(keyfile), "--stats-json"]))
        acked = 0
        with rig, GroundStation() as intruder:
            m = rig.gcs.mav.signing
            m.secret_key, m.sign_outgoing = key, True
            m.timestamp = int((time.time() - 1420070400) * 100_000)
            m.allow_unsigned_callback = lambda mav, msg_id: True
            rig.gcs.wait_autopilot(60)
            intruder.peers[1] = rig.gcs.peers[1]
            for _ in range(attempts):
                try:
                    intruder.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=0.1, retries=1)
                    acked += 1
                except LinkTimeout:
                    pass
            signed_ok = rig.gcs.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 0) is not None
    signing = rig.child_json("autopilot").get("gcs_signing", {})
    return {"unsigned_sent": attempts, "unsigned_acked": acked, "unsigned_refused": signing.get("refused", 0),
            "signed_command_answered": signed_ok}


def signing_failures(sig: dict) -> list[str]:
    out = []
    if sig["unsigned_acked"]:
        out.append(f"{sig['unsigned_acked']} unsigned commands answered")
    if sig["unsigned_refused"] < sig["unsigned_sent"]:
        out.append(f"only {sig['unsigned_refused']} of {sig['unsigned_sent']} unsigned commands counted as refused")
    if not sig["signed_command_answered"]:
        out.append("the signed ground station was not answered")
    return out
