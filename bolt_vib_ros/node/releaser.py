"""Publishes each sample at its own wall time instead of in the burst of its chunk.

The simulation runs in chunks of one timer tick (10 ms of wall time): publishing a chunk's
samples at once gives a subscriber with sensor-data QoS (best effort, keep last 5) bursts
of 10 messages per topic it cannot hold, and it loses a third of them. The releaser keeps
the chunk's samples in a queue and a thread of its own publishes each at
``wall_of(t) + delay`` (the pacer's mapping of simulated to wall time, plus one tick), so
they leave one by one, 1 / publish_rate apart in wall time (at real_time_factor 1), with
a constant latency of one tick. A thread wake-up costs a few microseconds, an executor
cycle a few hundred, hence a thread rather than a faster timer.

The thread sleeps at least :data:`GRANULARITY` s between wake-ups: at real_time_factor r and
publish_rate R it publishes about ``r R GRANULARITY`` samples per topic at once (2 at the
defaults), at most :data:`MAX_BATCH` unless they are more than :data:`MAX_LATE` s late.

No ROS here: the caller passes the publishing function.
"""

import collections
import threading
import time

import numpy as np

#: Shortest sleep in s of the release thread between publishing.
GRANULARITY = 0.002
#: Most items published at one wake-up while they are less than :data:`MAX_LATE` s late:
#: after a stall (the process was not scheduled) the backlog drains at up to this many
#: items per wake-up instead of in one burst.
MAX_BATCH = 8
#: Items this late (s) are published at once, however many (a backlog never grows).
MAX_LATE = 0.2


class Releaser:
    """A queue of batches (due wall times, items, tag) and the thread that publishes them.

    :param publish: ``publish(tag, items)`` publishes a slice of one batch's items, in order.
    :param clock: wall clock in s (``time.perf_counter``).
    :param start: start the thread (False: call :meth:`release_due` yourself).
    :param on_error: called (inside the ``except`` block) when ``publish`` raises.
    """

    def __init__(self, publish, clock=time.perf_counter, start=True, on_error=None):
        self._publish = publish
        self._clock = clock
        self._on_error = on_error
        self._queue = collections.deque()       # [dues (ndarray), items, tag, next index]
        self._cond = threading.Condition()
        self._stopped = False
        self._thread = None
        #: Largest number of items published at one wake-up, since start.
        self.max_batch = 0
        #: Errors raised by ``publish`` (the last one kept in :attr:`last_error`).
        self.errors = 0
        self.last_error = None
        if start:
            self._thread = threading.Thread(target=self._run, name='bolt_sim releaser',
                                            daemon=True)
            self._thread.start()

    def put(self, dues, items, tag=None):
        """Queue ``items`` to be published at the wall times ``dues`` (s, non-decreasing)."""
        if len(items) == 0:
            return
        with self._cond:
            self._queue.append([np.asarray(dues, dtype=float), items, tag, 0])
            self._cond.notify()

    @property
    def pending(self):
        """Items queued and not yet published."""
        with self._cond:
            return sum(len(b[1]) - b[3] for b in self._queue)

    def release_due(self, now):
        """Publish the items due at ``now`` (at most :data:`MAX_BATCH` unless late).

        :returns: the wall time of the next due item, or ``None`` if the queue is empty.
        """
        with self._cond:
            budget = MAX_BATCH
            done = 0
            q = self._queue
            while q:
                dues, items, tag, i = q[0]
                k = int(np.searchsorted(dues, now, side='right'))
                late = int(np.searchsorted(dues, now - MAX_LATE, side='right'))
                k = max(min(k, i + budget), late)
                if k > i:
                    self._publish(tag, items[i:k])
                    done += k - i
                    budget -= k - i
                if k < len(items):
                    q[0][3] = k
                    break
                q.popleft()
                if budget <= 0:
                    break
            self.max_batch = max(self.max_batch, done)
            if not q:
                return None
            return float(q[0][0][q[0][3]])

    def flush(self):
        """Publish everything queued now (pause, shutdown)."""
        with self._cond:
            while self._queue:
                dues, items, tag, i = self._queue.popleft()
                self._publish(tag, items[i:])

    def _run(self):
        while True:
            with self._cond:
                while not self._queue and not self._stopped:
                    self._cond.wait()
                if self._stopped:
                    return
            try:
                nxt = self.release_due(self._clock())
            except Exception as exc:    # counted, and surfaced by the caller's on_error
                self.errors += 1
                self.last_error = exc
                with self._cond:
                    self._queue.clear()
                if self._on_error is not None:
                    self._on_error()
                nxt = None
            if nxt is not None:
                time.sleep(min(max(GRANULARITY, nxt - self._clock()), 0.05))

    def stop(self):
        """Stop the thread (what is still queued is dropped)."""
        with self._cond:
            self._stopped = True
            self._queue.clear()
            self._cond.notify()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
