"""A MAVLink 2 endpoint on one UDP socket.

It sends every message to its configured outputs (``udpout`` peers such as
MAVProxy on 14550 and MAVSDK on 14540) and to every peer that has sent it a
packet, so replies go back where requests came from. Whatever fails to parse
is dropped and counted; nothing a peer sends can raise out of ``receive``.
"""

from __future__ import annotations

import socket

from pymavlink.dialects.v20 import ardupilotmega as mavlink

MAX_LEARNED_PEERS = 16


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
        self.received = 0

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def fileno(self) -> int:
        return self.sock.fileno()

    def send(self, msg) -> bytes:
        data = msg.pack(self.mav)
        self.send_bytes(data)
        return data

    def send_bytes(self, data: bytes) -> None:
        for peer in self.peers:
            try:
                self.sock.sendto(data, peer)
            except OSError:
                pass            # an absent peer (ICMP unreachable) must not stop the vehicle

    def receive(self) -> list:
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                return out
            if addr not in self.peers and len(self.peers) < len(self.outputs) + MAX_LEARNED_PEERS:
                self.peers.append(addr)
            try:
                msgs = self.mav.parse_buffer(data) or []
            except Exception:                      # pymavlink can raise on hostile bytes
                self.bad_packets += 1
                self.mav.buf = bytearray()
                self.mav.buf_index = 0
                continue
            for m in msgs:
                if m.get_type() == "BAD_DATA":
                    self.bad_packets += 1
                else:
                    self.received += 1
                    out.append(m)
