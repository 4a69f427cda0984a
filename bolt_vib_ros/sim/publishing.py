"""The publishing side of sim_node: the sample topics, ``/clock``, and when each message
leaves.

With ``spread`` the release thread (:mod:`.releaser`) runs the ticks and publishes each
message at its own wall time (the pacer's mapping of simulated to wall time plus the release
margin); without, an executor timer ticks and a tick's messages leave at once (the old way,
kept for ``bolt_vib_ros.bench.node``).
"""

import functools

import numpy as np
from rclpy.event_handler import PublisherEventCallbacks
from rosgraph_msgs.msg import Clock

from bolt_vib_ros.core.layouts import SAMPLE
from bolt_vib_ros.sim.outputs import ClockGrid, Outputs, clock_messages
from bolt_vib_ros.sim.loop import Releaser
from bolt_vib_ros.ros.wire import PUBLISH_QOS, SAMPLE_QOS

#: No QoS event handlers on the publishers: each is one more entity in every executor wait
#: (rclpy builds the wait set in Python), and the node's reliable, volatile publishers are
#: compatible with every subscriber but a transient-local one.
NO_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)


class Publishing:
    """Publishers of :data:`~.outputs.CHANNELS` and ``/clock``, and the release thread.

    :param node: the node that owns the publishers (and the tick timer without spread).
    :param pacer: the run's :class:`~.pacer.Pacer` (release times).
    :param clock_rate: ``/clock`` ticks per simulated second.
    :param spread: publish each message at its own wall time on the release thread.
    :param on_error: ``on_error()`` inside the ``except`` block of a failed publish.
    :param release_period: shortest wall time in s between the release thread's wake-ups.
    """

    def __init__(self, node, pacer, clock_rate, spread, on_error, release_period=None):
        self.pacer = pacer
        self.outputs = Outputs(functools.partial(node.create_publisher,
                                                 event_callbacks=NO_EVENTS), SAMPLE_QOS)
        self._pub_clock = node.create_publisher(Clock, '/clock', PUBLISH_QOS,
                                                event_callbacks=NO_EVENTS)
        self.clock_grid = ClockGrid(clock_rate)
        #: The release thread (``None`` without spread).
        self.releaser = None
        if spread:
            self.releaser = Releaser(self.publish_items, start=False, on_error=on_error)
            self.set_release_period(release_period)
        self.tick_timer = None

    def start(self, node, tick, period):
        """Run ``tick()`` every ``period`` s: on the release thread, or an executor timer."""
        if self.releaser is None:
            self.tick_timer = node.create_timer(period, tick)
        else:
            self.releaser.start(tick, period)

    def send(self, tick, values, start_stamp_ns, r_p, now):
        """Queue (or publish at once) one tick's samples and ``/clock`` ticks.

        :param tick: the run's tick (``samples`` in the SAMPLE layout, ``t_before``,
            ``t_after`` in s of simulated time).
        :param values: the node's parameter values (frame_id, real_time_factor,
            publish_clock).
        :param start_stamp_ns: header stamp (ns) of simulated time 0.
        :param r_p: pitch radius in m (displacement -> twist angle).
        :param now: wall time (s, ``time.perf_counter``) the tick started.
        """
        rtf = values['real_time_factor']
        if tick.samples.shape[0]:
            items = self.outputs.encode(tick.samples.tolist(), start_stamp_ns,
                                        values['frame_id'], 1.0 / r_p)
            self._release(tick.samples[:, SAMPLE.t], items, 'samples', rtf, now)
        if values['publish_clock']:
            msgs = clock_messages(self.clock_grid, tick.t_before, tick.t_after, start_stamp_ns)
            self._release(np.full(len(msgs), tick.t_after), msgs, None, rtf, now)

    def _release(self, times, items, tag, rtf, now):
        if self.releaser is None:
            self.publish_items(tag, items)
        else:
            self.releaser.put(self.pacer.release_times(np.asarray(times), rtf, now), items,
                              tag)

    def publish_items(self, tag, items):
        """Publish encoded samples (``tag`` 'samples', :meth:`.Outputs.encode`) or Clock
        messages (``None``)."""
        if tag is None:
            for msg in items:
                self._pub_clock.publish(msg)
        else:
            self.outputs.send(items)

    def set_release_period(self, seconds):
        """Shortest wall time in s between the release thread's wake-ups (``None``: the
        releaser's default); no effect without spread."""
        if self.releaser is not None and seconds is not None:
            self.releaser.granularity = float(seconds)

    def flush(self):
        """Publish what is queued now (a pause: what was integrated before it goes out)."""
        if self.releaser is not None:
            self.releaser.flush()

    def stop(self):
        """Stop the release thread."""
        if self.releaser is not None:
            self.releaser.stop()
