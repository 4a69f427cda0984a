"""Wall clock against simulated time: how many integration steps one tick runs.
No ROS: times are passed in (``time.perf_counter()`` in the node, a fake clock in tests)."""

import numpy as np

#: Wall period in s of the simulation tick (run by :class:`bolt_vib_ros.sim.loop.MainLoop`,
#: which releases its samples one by one over the next tick); why: docs/node.md, "Pacing".
TICK_PERIOD = 0.005
#: A tick runs at most the wall time since the previous tick plus this many tick periods
#: (times the target factor): a lag is caught up over the next ticks, not in one burst.
CATCH_UP_TICKS = 1.0
#: Wall s a sample is released after one tick past its due time: the slack for a tick that
#: starts or computes late.
RELEASE_MARGIN = 0.005
#: Target wall time in s of one chunk in as-fast-as-possible mode.
FAST_CHUNK_WALL = 0.015
#: Upper bound in s on the wall time of one chunk (kernel and publishing).
MAX_CHUNK_WALL = 0.02
#: Simulated lag (in wall seconds at the target factor) after which pacing gives up
#: catching up and re-anchors (counted as ``pacing_resyncs``).
MAX_LAG_WALL = 0.5


class Pacer:
    """Paces the integration against the wall clock (``now`` in s) at a target real-time
    factor, for ticks every ``tick_period`` wall s."""

    def __init__(self, tick_period=TICK_PERIOD, now=0.0):
        self.tick_period = float(tick_period)
        #: Extra wall s of release latency beyond one tick.
        self.release_margin = RELEASE_MARGIN
        #: Wall s per step (kernel and publishing), adapted from the measured ticks.
        self.step_cost = 1.0e-6
        self.anchor_wall = now
        self.anchor_sim = 0.0
        self.last_tick = now
        #: Times the lag was given up, since start.
        self.resyncs = 0

    def reanchor(self, now, sim_time):
        """Make ``sim_time`` correspond to the wall time ``now`` (pause, waiting, changes)."""
        self.anchor_wall = now
        self.anchor_sim = sim_time

    def release_times(self, sim_times, rtf, now):
        """Wall times in s at which messages of simulated times ``sim_times`` (s, array)
        go out: one tick plus :attr:`release_margin` after they are due at the factor
        ``rtf``; ``now`` for all when ``rtf`` is 0 (as fast as possible)."""
        if rtf > 0.0:
            return (self.anchor_wall + (sim_times - self.anchor_sim) / rtf + self.tick_period
                    + self.release_margin)
        return np.full(len(sim_times), now)

    def due(self, now, sim_time, dt, rtf, quantum=1, waiting_for_input=False):
        """Steps due at wall time ``now`` at the factor ``rtf`` (0: as fast as possible),
        a multiple of ``quantum``; a lag while ``waiting_for_input`` is no resync."""
        elapsed = max(0.0, now - self.last_tick)
        self.last_tick = now
        if rtf > 0.0:
            lag = self.anchor_sim + (now - self.anchor_wall) * rtf - sim_time
            if lag > MAX_LAG_WALL * rtf:
                if not waiting_for_input:
                    self.resyncs += 1
                self.reanchor(now, sim_time)
                lag = min(lag, self.tick_period * rtf)
            n_steps = min(int(lag / dt), int(MAX_CHUNK_WALL / self.step_cost),
                          int((elapsed + CATCH_UP_TICKS * self.tick_period) * rtf / dt))
        else:
            n_steps = max(quantum, int(FAST_CHUNK_WALL / self.step_cost))
        return max(0, n_steps - n_steps % quantum)

    def account(self, spent, steps):
        """Learn the cost per step from a tick that took ``spent`` s for ``steps`` steps."""
        if steps > 0:
            self.step_cost = 0.8 * self.step_cost + 0.2 * (spent / steps)
