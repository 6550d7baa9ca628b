"""A MAVLink 2 endpoint on one UDP socket.

It sends every message to its configured outputs (``udpout`` peers such as
MAVProxy on 14550 and MAVSDK on 14540) and to every peer that has sent it a
packet, so replies go back where requests came from (a bounded table whose
silent entries expire). Whatever fails to parse is dropped and counted;
nothing a peer sends can raise out of ``receive`` or ``parse``. Datagrams the
kernel dropped on a full receive buffer are counted too (``kernel_drops``).

Optional MAVLink 2 signing (``setup_signing``): outgoing packets are signed;
incoming ones must carry a valid signature, except unsigned HEARTBEATs, which
are admitted so that an unsigned ground station can watch (it is learned as a
peer and gets telemetry) but never command. Refused packets are counted
(``signing_stats``). See docs/ROBUSTNESS.md.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import socket
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

MAX_LEARNED_PEERS = 16
PEER_EXPIRY_S = 30.0                  # a learned peer silent this long is forgotten (GCS_PEER_TMO_S)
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


def _proc_udp_drops(inode: str, default: int) -> int:
    try:
        with open("/proc/net/udp") as fh:
            for line in fh:
                fields = line.split()
                if len(fields) > 12 and fields[9] == inode:
                    return int(fields[12])
    except OSError:
        pass
    return default                      # not Linux: unknown, keep the last figure


class AddressError(argparse.ArgumentTypeError, ValueError):
    """Not HOST:PORT (a ValueError; argparse shows its text for a ``type=parse_address`` option)."""


def parse_address(text: str) -> tuple[str, int]:
    """HOST:PORT (or :PORT, host 127.0.0.1) -> (host, port): the autopilot's one address parser."""
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise AddressError(f"{text!r} is not HOST:PORT") from None
    if not 0 <= number <= 65535:
        raise AddressError(f"{text!r}: port {number} is not 0..65535")
    return host or "127.0.0.1", number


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
        self.wire = None              # a simwire.Codec: its messages parsed without pymavlink's byte-wise parser
        self.bad_packets = 0
        self.send_errors = 0          # datagrams a peer could not take (ICMP unreachable: nobody listening)
        self.received = 0
        self.signing = False
        self.peer_expiry_s = PEER_EXPIRY_S
        self._last_heard: dict = {}   # learned peer -> when last heard (monotonic s)
        self.peers_expired = 0
        self.peers_refused = 0        # new peers turned away while the table was full of live ones
        self._rx_view = memoryview(bytearray(65536))
        self._inode = str(os.fstat(self.sock.fileno()).st_ino)
        self._kernel_drops = 0
        self._drops_read_s = -math.inf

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

    def recv_datagram(self):
        """One waiting datagram as (bytes, address), or None."""
        try:
            n, addr = self.sock.recvfrom_into(self._rx_view)
        except OSError:          # nothing waiting, or an ICMP error reported on a later call
            return None
        return bytes(self._rx_view[:n]), addr

    @property
    def kernel_drops(self) -> int:
        """Datagrams the kernel dropped on this socket's full receive buffer (Linux: the ``drops``
        column of /proc/net/udp; read at most every 0.5 s, it costs a file read)."""
        now = time.monotonic()
        if now - self._drops_read_s >= 0.5:
            self._drops_read_s = now
            self._kernel_drops = _proc_udp_drops(self._inode, self._kernel_drops)
        return self._kernel_drops

    def receive(self, max_datagrams: int | None = None) -> list:
        """The messages waiting in the socket (up to ``max_datagrams`` datagrams; the rest wait)."""
        out = []
        n = 0
        while (max_datagrams is None or n < max_datagrams) and \
                (item := self.recv_datagram()) is not None:
            out.extend(self.parse(*item))
            n += 1
        return out

    def accept_only_output(self) -> None:
        """Connect the socket to its one output (the sim link to sitl): the kernel then drops any
        datagram from another address, so nobody else can fill its receive buffer."""
        if len(self.outputs) != 1:
            raise ValueError("accept_only_output needs exactly one output")
        self.sock.connect(self.outputs[0])

    def parse(self, data: bytes, addr, now_s: float | None = None) -> list:
        """The messages of one datagram; bad frames are counted. MAVLink over UDP never splits a
        frame across datagrams, so the parser starts afresh on each: a truncated frame from one
        sender can never swallow the next sender's bytes."""
        mav = self.mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = mavlink.HEADER_LEN_V1 + 2
        mav.have_prefix_error = False
        if not self.signing:
            self._learn(addr, now_s)
        out = []
        try:
            msgs = (mav.parse_buffer(data) if self.wire is None else self.wire.parse(data)) or []
        except Exception:                      # pymavlink can raise on hostile bytes
            self.bad_packets += 1
            return out
        for m in msgs:
            kind = m.get_type()
            if kind == "BAD_DATA":
                self.bad_packets += 1
            else:
                if self.signing and not kind.startswith("UNKNOWN"):
                    self._learn(addr, now_s)    # signed (or an admitted heartbeat): a real peer
                self.received += 1
                out.append(m)
        return out

    def _learn(self, addr, now_s: float | None = None) -> None:
        """Reply to whoever talks to us: a bounded table, entries silent for ``peer_expiry_s`` expire."""
        now_s = time.monotonic() if now_s is None else now_s
        if addr in self._last_heard:
            self._last_heard[addr] = now_s
            return
        if addr in self.outputs:
            return
        if len(self._last_heard) >= MAX_LEARNED_PEERS:
            self.expire_peers(now_s)
            if len(self._last_heard) >= MAX_LEARNED_PEERS:
                self.peers_refused += 1
                return
        self._last_heard[addr] = now_s
        self.peers.append(addr)

    def expire_peers(self, now_s: float) -> None:
        old = [a for a, t in self._last_heard.items() if now_s - t > self.peer_expiry_s]
        for addr in old:
            del self._last_heard[addr]
            self.peers.remove(addr)
        self.peers_expired += len(old)
