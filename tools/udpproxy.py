"""A loopback UDP proxy that impairs a link: loss, delay, duplication, reordering.

Put it between two MAVLink endpoints. Clients send to ``listen``; each client
address gets its own upstream socket (a small NAT), which forwards to
``target``, and whatever the target sends back on that socket goes to that
client. So the autopilot's ``--sim`` can point at the proxy (target: sitl's
sim port) and its ``--gcs`` too (target: the ground station's port).

Each direction has its own impairment and its own seeded random stream, so
the decisions are a function of the seed and of the order of datagrams in
that direction: the same run with the same seed drops the same datagrams.
Per datagram, in this order: drop with probability ``loss``; else hold it
for ``delay_ms`` (+ uniform ``jitter_ms``); with probability ``reorder``
hold it back until the next datagram of that direction has gone (or 50 ms
pass); with probability ``dup`` send it twice.

Bounded: it stops by itself after ``max_datagrams`` received or
``max_wall_s`` seconds (or ``idle_s`` without traffic, when set), and it
counts everything it did (``stats()``).

    from tools.udpproxy import UdpProxy, Impairment
    with UdpProxy(("127.0.0.1", 0), ("127.0.0.1", sitl_port), up=Impairment(loss=0.2), seed=1) as proxy:
        ... point the autopilot at proxy.address ...

    python -m tools.udpproxy --listen 127.0.0.1:P --target 127.0.0.1:Q --loss 0.2 --delay-ms 5 \\
        --dup 0.01 --reorder 0.01 --seed N [--max-wall-s 600] [--json]

``up`` is client -> target, ``down`` is target -> client. On the command
line a rate may be given as ``UP,DOWN`` (``--loss 0.2,0``).
"""

from __future__ import annotations

import argparse
import heapq
import json
import random
import select
import socket
import sys
import threading
import time
from dataclasses import asdict, dataclass, field

MAX_CLIENTS = 16
REORDER_HOLD_MAX_S = 0.05


def _check_loopback(addr: tuple[str, int]) -> None:
    if not addr[0].startswith("127."):
        raise ValueError(f"{addr[0]}: only loopback addresses (127.0.0.0/8) are allowed")


@dataclass(frozen=True)
class Impairment:
    loss: float = 0.0          # probability a datagram is dropped
    delay_ms: float = 0.0      # fixed one-way delay
    jitter_ms: float = 0.0     # plus uniform [0, jitter_ms)
    dup: float = 0.0           # probability a datagram is sent twice
    reorder: float = 0.0       # probability a datagram is held back behind the next one

    def __post_init__(self):
        for name in ("loss", "dup", "reorder"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {v}")
        if self.delay_ms < 0 or self.jitter_ms < 0:
            raise ValueError("delay_ms and jitter_ms must be >= 0")


@dataclass
class DirectionStats:
    received: int = 0
    forwarded: int = 0          # datagrams sent on (duplicates included)
    dropped: int = 0
    undeliverable: int = 0      # sends the destination refused (nobody listening): lost, counted
    duplicated: int = 0
    reordered: int = 0
    delayed: int = 0
    bytes: int = 0


@dataclass
class _Direction:
    imp: Impairment
    rng: random.Random
    stats: DirectionStats = field(default_factory=DirectionStats)
    held: list | None = None    # a reordered datagram waiting for the next one: [release_s, data, sock, dest]


class UdpProxy:
    def __init__(self, listen: tuple[str, int], target: tuple[str, int], up: Impairment = Impairment(),
                 down: Impairment | None = None, seed: int = 0, max_datagrams: int = 10_000_000,
                 max_wall_s: float = 3600.0, idle_s: float | None = None):
        _check_loopback(listen)
        _check_loopback(target)
        self.target = target
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(listen)
        self.sock.setblocking(False)
        self.max_datagrams = max_datagrams
        self.max_wall_s = max_wall_s
        self.idle_s = idle_s
        # Independent streams per direction, so one side's traffic does not shift the other's decisions.
        self.up = _Direction(up, random.Random(f"{seed}:up"))
        self.down = _Direction(down if down is not None else up, random.Random(f"{seed}:down"))
        self._upstream: dict[tuple, socket.socket] = {}     # client address -> its upstream socket
        self._client_of: dict[int, tuple] = {}               # upstream fileno -> client address
        self._queue: list = []                               # (release_s, seq, data, sock, dest)
        self._seq = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.stop_reason = ""
        self.refused_clients = 0

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    @property
    def port(self) -> int:
        return self.address[1]

    # -- control ------------------------------------------------------------
    def start(self) -> UdpProxy:
        self._thread = threading.Thread(target=self.run, name="udpproxy", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None

    def close(self) -> None:
        self.stop()
        for s in [self.sock, *self._upstream.values()]:
            s.close()

    def __enter__(self) -> UdpProxy:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def clients(self) -> list[tuple[str, int]]:
        """The client addresses seen so far (e.g. the autopilot's sim-link socket)."""
        return list(self._upstream)

    def stats(self) -> dict:
        return {"up": asdict(self.up.stats), "down": asdict(self.down.stats), "clients": len(self._upstream),
                "refused_clients": self.refused_clients, "stop_reason": self.stop_reason}

    # -- the loop -----------------------------------------------------------
    def _schedule(self, d: _Direction, data: bytes, sock: socket.socket, dest: tuple, now: float) -> None:
        st, imp, rng = d.stats, d.imp, d.rng
        st.received += 1
        st.bytes += len(data)
        # Draw every decision for every datagram so that the stream stays aligned whatever happens.
        r_loss, r_jit, r_reo, r_dup = rng.random(), rng.random(), rng.random(), rng.random()
        if r_loss < imp.loss:
            st.dropped += 1
            return
        delay_s = (imp.delay_ms + imp.jitter_ms * r_jit) / 1000.0
        if delay_s > 0:
            st.delayed += 1
        release = now + delay_s
        copies = 2 if r_dup < imp.dup else 1
        if copies == 2:
            st.duplicated += 1
        held, d.held = d.held, None
        if r_reo < imp.reorder and held is None:
            st.reordered += 1
            d.held = [release + REORDER_HOLD_MAX_S, data, sock, dest, copies]
        else:
            for _ in range(copies):
                self._push(release, data, sock, dest)
        if held is not None:
            # The held datagram goes right after this one: the pair arrives swapped.
            for _ in range(held[4]):
                self._push(max(release, now), held[1], held[2], held[3])

    def _push(self, release: float, data: bytes, sock: socket.socket, dest: tuple) -> None:
        self._seq += 1
        heapq.heappush(self._queue, (release, self._seq, data, sock, dest))

    def _flush(self, now: float) -> None:
        for d in (self.up, self.down):
            if d.held is not None and d.held[0] <= now:          # nothing came after it: let it go
                _, data, sock, dest, copies = d.held
                d.held = None
                for _ in range(copies):
                    self._push(now, data, sock, dest)
        while self._queue and self._queue[0][0] <= now:
            _, _, data, sock, dest = heapq.heappop(self._queue)
            stats = (self.up if dest == self.target else self.down).stats
            try:
                sock.sendto(data, dest)
                stats.forwarded += 1
            except OSError:                                     # an absent peer: the datagram is lost
                stats.undeliverable += 1

    def _upstream_for(self, client: tuple) -> socket.socket | None:
        s = self._upstream.get(client)
        if s is None:
            if len(self._upstream) >= MAX_CLIENTS:
                self.refused_clients += 1
                return None
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
            self._upstream[client] = s
            self._client_of[s.fileno()] = client
        return s

    def _drain(self, sock: socket.socket, now: float) -> None:
        while self.total_received() < self.max_datagrams:
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return                                          # ICMP unreachable from an earlier send
            if sock is self.sock:
                up = self._upstream_for(addr)
                if up is not None:
                    self._schedule(self.up, data, up, self.target, now)
            else:
                self._schedule(self.down, data, self.sock, self._client_of[sock.fileno()], now)

    def total_received(self) -> int:
        return self.up.stats.received + self.down.stats.received

    def run(self) -> None:
        t0 = last_traffic = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now - t0 >= self.max_wall_s:
                self.stop_reason = "max_wall_s"
                break
            if self.total_received() >= self.max_datagrams:
                self.stop_reason = "max_datagrams"
                break
            if self.idle_s is not None and now - last_traffic >= self.idle_s:
                self.stop_reason = "idle_s"
                break
            wake = [t0 + self.max_wall_s, now + 0.1]
            if self._queue:
                wake.append(self._queue[0][0])
            for d in (self.up, self.down):
                if d.held is not None:
                    wake.append(d.held[0])
            timeout = max(0.0, min(wake) - now)
            socks = [self.sock, *self._upstream.values()]
            ready, _, _ = select.select(socks, [], [], timeout)
            now = time.monotonic()
            before = self.total_received()
            for s in ready:
                self._drain(s, now)
            if self.total_received() != before:
                last_traffic = now
            self._flush(time.monotonic())
        else:
            self.stop_reason = self.stop_reason or "stopped"
        self._flush(float("inf"))                               # what was in flight still arrives


# -- command line ---------------------------------------------------------------
def parse_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (or ``:PORT``, loopback) as a socket address; the tools' one parser of it."""
    host, _, port = text.rpartition(":")
    try:
        return host or "127.0.0.1", int(port)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not HOST:PORT") from None


def _pair(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or UP,DOWN") from None
    if len(values) == 1:
        return values[0], values[0]
    if len(values) == 2:
        return values[0], values[1]
    raise argparse.ArgumentTypeError(f"{text!r}: give one value or UP,DOWN")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m tools.udpproxy", description=__doc__.split("\n\n")[0])
    p.add_argument("--listen", type=parse_address, required=True, help="HOST:PORT clients send to")
    p.add_argument("--target", type=parse_address, required=True, help="HOST:PORT datagrams are forwarded to")
    for name, hint in (("loss", "drop probability"), ("delay-ms", "one-way delay (ms)"),
                       ("jitter-ms", "extra uniform delay (ms)"), ("dup", "duplication probability"),
                       ("reorder", "reordering probability")):
        p.add_argument(f"--{name}", type=_pair, default=(0.0, 0.0), help=f"{hint}; one value or UP,DOWN")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-datagrams", type=int, default=10_000_000)
    p.add_argument("--max-wall-s", type=float, default=3600.0, help="stop after this long (default 3600 s)")
    p.add_argument("--idle-s", type=float, default=None, help="stop after this long without traffic")
    p.add_argument("--json", action="store_true", help="print the counts as one JSON line at exit")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        imps = [Impairment(loss=args.loss[i], delay_ms=args.delay_ms[i], jitter_ms=args.jitter_ms[i],
                           dup=args.dup[i], reorder=args.reorder[i]) for i in (0, 1)]
        proxy = UdpProxy(args.listen, args.target, imps[0], imps[1], seed=args.seed,
                         max_datagrams=args.max_datagrams, max_wall_s=args.max_wall_s, idle_s=args.idle_s)
    except (OSError, ValueError) as exc:
        print(f"udpproxy: {exc}", file=sys.stderr)
        return 2
    print(f"udpproxy: {proxy.address[0]}:{proxy.port} -> {args.target[0]}:{args.target[1]} "
          f"up {imps[0]} down {imps[1]} seed {args.seed}", file=sys.stderr, flush=True)
    import signal
    signal.signal(signal.SIGTERM, lambda *_: proxy._stop.set())
    try:
        proxy.run()
    except KeyboardInterrupt:
        proxy.stop_reason = "interrupted"
    stats = proxy.stats()
    if args.json:
        print(json.dumps(stats), flush=True)
    else:
        print(f"udpproxy: stopped ({stats['stop_reason']}): up {stats['up']} down {stats['down']}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
