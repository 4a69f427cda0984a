"""The node's main loop: one thread runs the ticks and releases each message at its wall time
(a burst per chunk overflows best-effort subscribers' queues); wake-ups are at least
``release_period`` s apart, ticks add none. No ROS: the caller passes the publishing function.
Why: docs/node.md, "Pacing"."""

import bisect
import collections
import threading
import time

import numpy as np

from bolt_vib_ros.sim.interface import SPECS

#: Default shortest sleep in s between wake-ups: sim_node's ``release_period`` default.
GRANULARITY = SPECS['release_period'].default
#: Most items published at one wake-up beyond those that came due since the previous one
#: (while less than :data:`MAX_LATE` s late): a backlog after a stall drains gradually.
MAX_BATCH = 8
#: Items that came due within this many s before a wake-up (and after the previous one)
#: are published in any case, so a thread slowed down by a loaded machine keeps up.
FRESH_WINDOW = 0.02
#: Items this late (s) are published at once, however many (a backlog never grows).
MAX_LATE = 0.2
#: Longest sleep in s of the thread (how soon it sees :meth:`MainLoop.stop`).
MAX_SLEEP = 0.01


class MainLoop:
    """Queued batches (due wall times, items, tag) and the thread that runs the ticks and calls
    ``publish(tag, items)`` on their slices in order (:meth:`start`, or :meth:`set_tick` and
    :meth:`step`); ``on_error()`` runs inside the ``except`` of a failed publish."""

    def __init__(self, publish, clock=time.perf_counter, on_error=None,
                 granularity=GRANULARITY):
        #: Shortest wall time in s between two wake-ups (changeable while it runs).
        self.granularity = float(granularity)
        self._publish = publish
        self._clock = clock
        self._on_error = on_error
        self._queue = collections.deque()       # [dues (list), items, tag, next index]
        self._lock = threading.RLock()
        self._stopped = False
        self._thread = self._tick = self._schedule = self._last_release = None

    def put(self, dues, items, tag=None):
        """Queue ``items`` to be published at the wall times ``dues`` (s, non-decreasing)."""
        if len(items) == 0:
            return
        with self._lock:
            self._queue.append([np.asarray(dues, dtype=float).tolist(), items, tag, 0])

    @property
    def pending(self):
        """Items queued and not yet published."""
        with self._lock:
            return sum(len(b[1]) - b[3] for b in self._queue)

    def release_due(self, now):
        """Publish the items due at ``now``: those due since the last call (:data:`FRESH_WINDOW`
        s at most) plus :data:`MAX_BATCH`, and all over :data:`MAX_LATE` s late; return the
        next due time."""
        with self._lock:
            q = self._queue
            since = now - FRESH_WINDOW
            if self._last_release is not None:
                since = max(since, self._last_release)
            self._last_release = now
            budget = MAX_BATCH
            for dues, _, _, i in q:             # what came due since the previous call
                k = bisect.bisect_right(dues, now, i)
                budget += k - bisect.bisect_right(dues, since, i, k)
                if k < len(dues):
                    break
            while q:
                dues, items, tag, i = q[0]
                k = bisect.bisect_right(dues, now, i)
                if k - i > budget:
                    k = max(i + budget, bisect.bisect_right(dues, now - MAX_LATE, i))
                if k > i:
                    self._publish(tag, items[i:k])
                    budget -= k - i
                if k < len(items):
                    q[0][3] = k
                    break
                q.popleft()
                if budget <= 0:
                    break
            return self.next_due()

    def flush(self):
        """Publish everything queued now (pause, shutdown)."""
        with self._lock:
            while self._queue:
                dues, items, tag, i = self._queue.popleft()
                self._publish(tag, items[i:])

    def set_tick(self, tick, tick_period):
        """Have :meth:`step` call ``tick()`` every ``tick_period`` s (wall), from now."""
        self._tick = tick
        self._schedule = TickSchedule(tick_period, self._clock())

    def start(self, tick, tick_period):
        """Start the thread and the ticks (see :meth:`set_tick`)."""
        self.set_tick(tick, tick_period)
        self._thread = threading.Thread(target=self._run, name='bolt_sim main loop',
                                        daemon=True)
        self._thread.start()

    def step(self):
        """One wake-up: the items due, then the tick if due within :attr:`granularity` s;
        returns the next wake-up's wall time (next item due, not before :attr:`granularity`
        s from now, not after the next tick)."""
        start = self._clock()
        granularity = self.granularity
        nxt = self._release()
        if self._schedule.due(start + granularity):
            self._tick()                        # the caller's: catches its own errors
            nxt = self.next_due()
        wake = start + MAX_SLEEP if nxt is None else max(nxt, start + granularity)
        return min(wake, self._schedule.next)

    def next_due(self):
        """Wall time in s of the next item due, ``None`` if none is queued."""
        with self._lock:
            if not self._queue:
                return None
            dues, _, _, i = self._queue[0]
            return dues[i]

    def _release(self):
        try:
            return self.release_due(self._clock())
        except Exception:    # surfaced by the caller's on_error
            with self._lock:
                self._queue.clear()
            if self._on_error is not None:
                self._on_error()
            return None

    def _run(self):
        while not self._stopped:
            wait = self.step() - self._clock()
            if wait > 0.0:
                time.sleep(min(wait, MAX_SLEEP))

    def stop(self):
        """Stop the thread (what is still queued is dropped); waits for a tick in progress."""
        with self._lock:
            self._stopped = True
            self._queue.clear()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)


class TickSchedule:
    """Tick times on the grid ``start + k period`` (wall s); a late tick skips the grid
    points it missed (the pacer catches the simulation up, not the tick count)."""

    def __init__(self, period, start):
        self.period = float(period)
        #: Wall time of the next tick.
        self.next = float(start)

    def due(self, now):
        """Whether a tick is due at ``now`` (then the next one is scheduled)."""
        if now < self.next:
            return False
        self.next += self.period
        if self.next <= now:
            self.next += self.period * (int((now - self.next) / self.period) + 1)
        return True
