"""A MAVLink 2 endpoint on one UDP socket.

It sends every message to its configured outputs (``udpout`` peers such as
MAVProxy on 14550 and MAVSDK on 14540) and to every peer that has sent it a
packet, so replies go back where requests came from. Whatever fails to parse
is dropped and counted; nothing a peer sends can raise out of ``receive``.

Optional MAVLink 2 signing (``setup_signing``): outgoing packets are signed;
incoming ones must carry a valid signature, except unsigned HEARTBEATs, which
are admitted so that an unsigned ground station can watch (it is learned as a
peer and gets telemetry) but never command. Refused packets are counted
(``signing_stats``). See docs/ROBUSTNESS.md.
"""

from __future__ import annotations

import hashlib
import socket
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

MAX_LEARNED_PEERS = 16
SIGNING_EPOCH_S = 1420070400          # MAVLink 2 signing timestamps count 10 us from 2015-01-01
UNSIGNED_ADMITTED = frozenset({mavlink.MAVLINK_MSG_ID_HEARTBEAT})


def load_signing_key(path) -> bytes:
    """A 32-byte signing key from FILE: exactly 32 bytes are the raw key; anything
    else is a passphrase (surrounding white space stripped) hashed with SHA-256,
    as MAVProxy's ``signing key PASSPHRASE`` does."""
    data = Path(path).read_bytes()
    if len(data) == 32:
        return data
    try:
        text = data.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a 32-byte key nor a text passphrase") from None
    if not text:
        raise ValueError(f"{path}: empty signing key file")
    return hashlib.sha256(text.encode("utf-8")).digest()


def _check_signature_first(mav, msgbuf, src_system: int, src_component: int) -> bool:
    """pymavlink's check_signature, in ArduPilot's order: verify the signature
    before the timestamp is recorded. pymavlink 2.4.50 records the timestamp
    first, so one forged packet with a far-future timestamp would lock the real
    sender of that (link, system, component) out until its clock caught up."""
    signing = mav.signing
    sig = hashlib.sha256(signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
    if sig != bytes(msgbuf[-6:]):
        return False
    timestamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
    key = (msgbuf[-13], src_system, src_component)
    last = signing.stream_timestamps.get(key)
    if last is not None and timestamp <= last:
        return False                                   # a replay, or out of order
    if last is None and timestamp + 6000 * 1000 < signing.timestamp:
        return False                                   # a new stream more than a minute old
    signing.stream_timestamps[key] = timestamp
    signing.timestamp = max(signing.timestamp, timestamp)
    return True


def check_loopback(host: str) -> None:
    if not host.startswith("127."):
        raise ValueError(f"{host}: only loopback addresses (127.0.0.0/8) are allowed")


class MavlinkUdp:
    def __init__(self, bind: tuple[str, int], outputs=(), system_id: int = 1,
                 component_id: int = mavlink.MAV_COMP_ID_AUTOPILOT1):
        check_loopback(bind[0])
        for host, _ in outputs:
            check_loopback(host)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        self.outputs = list(outputs)
        self.peers = list(outputs)
        self.mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True
        self.bad_packets = 0
        self.send_errors = 0          # datagrams a peer could not take (ICMP unreachable: nobody listening)
        self.received = 0
        self.signing = False

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def fileno(self) -> int:
        return self.sock.fileno()

    def setup_signing(self, key: bytes, admit_unsigned=UNSIGNED_ADMITTED, link_id: int = 0) -> None:
        """Sign everything sent; refuse incoming packets without a valid signature
        unless their message id is in ``admit_unsigned``."""
        if len(key) != 32:
            raise ValueError("a MAVLink 2 signing key is 32 bytes")
        admitted = frozenset(admit_unsigned)
        s = self.mav.signing
        s.secret_key = bytes(key)
        s.sign_outgoing = True
        s.link_id = link_id
        s.timestamp = int((max(time.time(), SIGNING_EPOCH_S) - SIGNING_EPOCH_S) * 100_000)
        s.allow_unsigned_callback = lambda mav, msg_id: msg_id in admitted
        self.mav.check_signature = lambda buf, sysid, compid: _check_signature_first(self.mav, buf, sysid, compid)
        self.signing = True

    def signing_stats(self) -> dict:
        s = self.mav.signing
        return {"signing": self.signing, "signed_accepted": s.goodsig_count, "bad_signatures": s.badsig_count,
                "unsigned_admitted": s.unsigned_count, "refused": s.reject_count}

    def send(self, msg) -> bytes:
        data = msg.pack(self.mav)
        self.send_bytes(data)
        return data

    def send_bytes(self, data: bytes, peers=None) -> None:
        """To every peer, or to ``peers`` (some of them)."""
        for peer in self.peers if peers is None else peers:
            try:
                self.sock.sendto(data, peer)
            except OSError:             # an absent peer must not stop the vehicle: count it, go on
                self.send_errors += 1

    def receive(self) -> list:
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                return out
            if not self.signing:
                self._learn(addr)
            try:
                msgs = self.mav.parse_buffer(data) or []
            except Exception:                      # pymavlink can raise on hostile bytes
                self.bad_packets += 1
                self.mav.buf = bytearray()
                self.mav.buf_index = 0
                continue
            for m in msgs:
                kind = m.get_type()
                if kind == "BAD_DATA":
                    self.bad_packets += 1
                else:
                    if self.signing and not kind.startswith("UNKNOWN"):
                        self._learn(addr)           # signed (or an admitted heartbeat): a real peer
                    self.received += 1
                    out.append(m)

    def _learn(self, addr) -> None:
        if addr not in self.peers and len(self.peers) < len(self.outputs) + MAX_LEARNED_PEERS:
            self.peers.append(addr)
