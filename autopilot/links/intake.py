"""Socket input within a per-cycle budget, so that a flood costs messages, never the loop.

As ArduPilot services its links inside a scheduler task with a time budget:
each cycle the autopilot reads its sim link first, then the ground-station
socket for at most ``GCS_RX_US`` microseconds and ``GCS_RX_MAX`` messages.

- Reading is cheap (a datagram copied out of the socket), parsing and
  handling are not (tens of microseconds a message), so each pass first
  drains the socket into one short queue per sender (at most
  ``GCS_RX_QUEUE`` datagrams each; beyond that the datagram is dropped and
  counted), for at most half of what is left of the budget, then parses and
  handles the queues in turn, one datagram per sender, until the budget is
  spent. A flood from one sender fills its own queue; another ground
  station's PARAM_REQUEST_READ still waits at most one turn.
- What the budget did not reach waits in the socket or its queue for the
  next cycle; what overflows the kernel's receive buffer is dropped by the
  kernel and counted (``kernel_drops``, from /proc/net/udp).
- The sim socket needs none of this: it is connected to sitl
  (``MavlinkUdp.accept_only_output``), so the kernel drops whatever anyone
  else sends it, and sitl sends one datagram a frame.

``ReplyBudget`` is a token bucket for replies that a request would otherwise
multiply (mission and command replies, STATUSTEXT about refusals).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping

from autopilot.params import ParamDef

PARAMS = [
    ParamDef("GCS_RX_MAX", 100, 1, 10000, "", "ground-station messages handled per cycle (the rest wait)", is_int=True),
    ParamDef("GCS_RX_US", 3000, 100, 50000, "us", "time per cycle for reading and handling ground-station input"),
    ParamDef("GCS_RX_QUEUE", 64, 1, 4096, "", "datagrams kept waiting per sender; more are dropped and counted",
             is_int=True),
    ParamDef("GCS_PEER_TMO_S", 30.0, 1.0, 3600.0, "s", "a learned ground station silent this long is forgotten"),
    ParamDef("GCS_REPLY_RATE", 200.0, 1.0, 10000.0, "1/s", "mission and command replies per second (burst: a "
             "quarter second's worth); requests beyond are dropped unanswered and counted"),
    ParamDef("GCS_TEXT_RATE", 2.0, 0.1, 100.0, "1/s", "STATUSTEXT about refused requests per second (burst 5); "
             "the rest are counted and summarised"),
]

Handler = Callable[[object], None]


class ReplyBudget:
    """Token buckets: ``allow(now_s, sender)`` is True for at most ``rate()`` a second per sender, after
    a burst, so one sender's flood spends its own budget, not another ground station's."""

    MAX_SENDERS = 64                         # least recently heard forgotten first

    def __init__(self, rate: Callable[[], float], burst_s: float = 0.25, min_burst: float = 5.0):
        self.rate = rate
        self.burst_s = burst_s
        self.min_burst = min_burst
        self._buckets: dict = {}             # sender -> [tokens, last_s]
        self.refused = 0

    def allow(self, now_s: float, sender=None) -> bool:
        rate = self.rate()
        cap = max(self.min_burst, rate * self.burst_s)
        bucket = self._buckets.pop(sender, None)
        if bucket is None:
            bucket = [cap, now_s]
            if len(self._buckets) >= self.MAX_SENDERS:
                del self._buckets[next(iter(self._buckets))]
        bucket[0] = min(cap, bucket[0] + max(0.0, now_s - bucket[1]) * rate)
        bucket[1] = now_s
        self._buckets[sender] = bucket       # re-inserted: the dict's order is least recently heard first
        if bucket[0] >= 1.0:
            bucket[0] -= 1.0
            return True
        self.refused += 1
        return False


class Intake:
    """One socket's input, handled within a per-cycle budget of time and messages (see the module)."""

    def __init__(self, link, params: Mapping[str, float], timer_us=None):
        self.link = link
        self.params = params
        self.timer_us = timer_us or (lambda: time.perf_counter() * 1e6)
        self.queues: dict = {}              # sender address -> deque of datagrams
        self._spent_us = 0.0
        self._spent_msgs = 0
        self.handled = 0                    # messages handed to the handler
        self.dropped = 0                    # datagrams dropped from a full sender queue
        self.exhausted_cycles = 0           # cycles whose budget ran out with input waiting
        self._counted_exhausted = False

    def new_cycle(self) -> None:
        self._spent_us = 0.0
        self._spent_msgs = 0
        self._counted_exhausted = False

    @property
    def exhausted(self) -> bool:
        return (self._spent_msgs >= self.params["GCS_RX_MAX"] or self._spent_us >= self.params["GCS_RX_US"])

    @property
    def waiting(self) -> int:
        return sum(len(q) for q in self.queues.values())

    @property
    def drops(self) -> int:
        """Everything dropped unread: a full sender queue, or the kernel's full receive buffer."""
        return self.dropped + self.link.kernel_drops

    def service(self, handle: Handler, now_s: float | None = None) -> None:
        """Read and handle what this cycle's budget allows."""
        now_s = time.monotonic() if now_s is None else now_s
        clock = self.timer_us
        start = clock()
        max_msgs = self.params["GCS_RX_MAX"]
        budget_us = self.params["GCS_RX_US"]
        drain_end = start + 0.5 * (budget_us - self._spent_us)
        queue_len = int(self.params["GCS_RX_QUEUE"])
        link, queues = self.link, self.queues
        item = link.recv_datagram()
        while item is not None:
            data, addr = item
            q = queues.get(addr)
            if q is None:
                q = queues[addr] = deque()
            if len(q) < queue_len:
                q.append(data)
            else:
                self.dropped += 1
            if clock() >= drain_end:
                break
            item = link.recv_datagram()
        spent0 = self._spent_us
        while queues and self._spent_msgs < max_msgs and self._spent_us < budget_us:
            for addr in list(queues):          # one datagram per sender in turn
                q = queues[addr]
                data = q.popleft()
                if not q:
                    del queues[addr]
                for msg in link.parse(data, addr, now_s):
                    self._spent_msgs += 1
                    self.handled += 1
                    handle(msg)
                self._spent_us = spent0 + clock() - start
                if self._spent_msgs >= max_msgs or self._spent_us >= budget_us:
                    break
        self._spent_us = spent0 + clock() - start
        if queues and self.exhausted and not self._counted_exhausted:
            self.exhausted_cycles += 1
            self._counted_exhausted = True

    def stats(self) -> dict:
        return {"handled": self.handled, "dropped": self.dropped, "kernel_drops": self.link.kernel_drops,
                "waiting": self.waiting, "exhausted_cycles": self.exhausted_cycles}
