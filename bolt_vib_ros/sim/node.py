"""ROS 2 node ``bolt_sim``: the virtual bolt running in (scaled) real time.

Interface reference: ``docs/node.md``. The node integrates the Basava-Hess single-bolt
model (:mod:`bolt_vib_ros.core`) in chunks paced by the wall clock and publishes,
header-stamped in simulated time, ``clamp_force`` (WrenchStamped, force.z = F_c in N),
``bolt_twist`` (JointState), ``contact_forces`` (Vector3Stamped), ``/diagnostics`` and
``/clock``. With ``excitation = topic`` it follows ``base_accel`` samples.

This module is the wiring; the parts live in :mod:`bolt_vib_ros.node`. One tick (on the
release thread): the pacer says how many steps are due, the input follower (topic) or the
sine gives the base over those steps, the core advances one chunk, the outputs encode its
samples, the releaser publishes them at their wall times and the diagnostics window
counts it.

Run with ``ros2 run bolt_vib_ros sim_node`` or ``python -m bolt_vib_ros.sim.node``
(``--help`` prints the parameters and topics).
"""

import functools
import sys
import threading
import time

from rclpy.node import Node
from diagnostic_msgs.msg import DiagnosticArray
from std_srvs.srv import SetBool, Trigger

from bolt_vib_ros.core.base_input import DROP_REASONS
from bolt_vib_ros.core.simulate import Simulator
from bolt_vib_ros.sim import diagnostics
from bolt_vib_ros.ros import process
from bolt_vib_ros.sim.changes import Change
from bolt_vib_ros.sim.input import (INPUT_DEPTH, MAX_INPUT_BACKLOG,  # noqa: F401
                                              InputFollower, parse_input)
from bolt_vib_ros.sim.interface import BRIDGE, NODE_SPECS, usage, validate  # noqa: F401
from bolt_vib_ros.sim.outputs import set_stamp
from bolt_vib_ros.sim.pacer import BURST_TICK_PERIOD, TICK_PERIOD, Pacer
from bolt_vib_ros.sim.publishing import NO_EVENTS, Publishing
from bolt_vib_ros.sim.run import Run, decimation, warm
from bolt_vib_ros.ros.params import LockedParameters, locked
from bolt_vib_ros.ros.wire import PUBLISH_QOS, DrainedGroup, diagnostic_status, drain, sensor_qos

#: Default node name.
NODE_NAME = 'bolt_sim'
INPUT_QOS = sensor_qos(INPUT_DEPTH)
_INPUT_KEYS = diagnostics.input_keys(DROP_REASONS.values())


class BoltSimNode(LockedParameters, Node):
    """The virtual bolt node (see the module docstring and ``docs/node.md``).

    :param tick_period: wall period in s of the simulation tick (default
        :data:`~bolt_vib_ros.sim.pacer.TICK_PERIOD`, ``BURST_TICK_PERIOD`` without spread).
    :param spread: tick and publish each sample at its own wall time on the release thread
        (:mod:`bolt_vib_ros.sim.loop`); ``False``: tick on an executor timer and
        publish a tick's samples at once (the old way, kept for ``bolt_vib_ros.bench.node``).
    """

    def __init__(self, node_name=NODE_NAME, *, tick_period=None, spread=True, **kwargs):
        if tick_period is None:
            tick_period = TICK_PERIOD if spread else BURST_TICK_PERIOD
        #: Guards the simulator and run state: every callback that reads or changes them and
        #: the whole of set_parameters (validation, store, apply) hold it. Re-entrant:
        #: set_parameters() calls the on-set and post-set callbacks.
        self._lock = threading.RLock()
        super().__init__(node_name, **kwargs)
        #: Current parameter values ``{name: value}`` (read-only view for callers).
        self.values = BRIDGE.declare(self)
        model, dt = validate(self.values)
        warm(model, dt, self.values['input_highpass'])
        now = time.perf_counter()
        #: The run: simulator, pacer, run state and diagnostics window.
        self.run = Run(Simulator(model, dt), Pacer(tick_period, now), now)
        #: The simulator (core); read its ``time``, ``params``, ``dt``, ``counters``.
        self.sim = self.run.sim
        self.pacer = self.run.pacer
        #: Header stamp (ns, node clock) of simulated time 0.
        self.start_stamp_ns = self.get_clock().now().nanoseconds
        #: The base_accel follower (``None`` unless ``excitation`` is ``topic``).
        self.input = None
        self._input_sub = None
        #: Errors raised by the node's own code in a callback (logged with a traceback once).
        self.errors = diagnostics.InternalErrors(self.get_logger().error)

        #: The sample topics, /clock and the release thread that runs the ticks.
        self.publishing = Publishing(self, self.pacer, self.values['clock_rate'], spread,
                                     functools.partial(self.errors.record, 'publishing'),
                                     self.values['release_period'])
        #: The input is drained by the tick only (never the executor) when the release
        #: thread ticks: one thread takes from the subscription, in order.
        self._input_group = DrainedGroup() if spread else None
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', PUBLISH_QOS,
                                               event_callbacks=NO_EVENTS)
        #: Integration steps per published sample.
        self.decimation = decimation(self.values['publish_rate'], dt)
        if self.values['excitation'] == 'topic':
            self._start_input()

        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.add_pre_set_parameters_callback(BRIDGE.pre_set)
        self.add_on_set_parameters_callback(self.check_parameters)
        self.add_post_set_parameters_callback(self._post_set)

        self.publishing.start(self, self._tick, tick_period)
        self._diag_timer = self._status_timer = None
        self._make_timers()
        self.get_logger().info(diagnostics.start_line(self.values, dt, self.decimation))

    @property
    def paused(self):
        """Whether ``~/pause`` holds the simulation."""
        return self.run.paused

    @property
    def diverged(self):
        """Whether the integration diverged (until ``~/reset`` or a parameter change)."""
        return self.run.diverged

    # ------------------------------------------------------------------ parameters

    @locked
    def check_parameters(self, parameters):
        """The on-set callback: validate a change (type, range, model consistency and step
        stability); nothing is applied here."""
        return BRIDGE.on_set(self.values, parameters)

    @locked
    def _post_set(self, parameters):
        """Apply an accepted change (called by rclpy after the values are stored)."""
        new, changed = BRIDGE.changed_values(self.values, parameters)
        if not changed:
            return
        change = Change(self.values, new, frozenset(changed))
        model, dt = validate(new)
        base_before = self.run.base_now(self.input)
        was_diverged = self.diverged            # a change restarts a diverged run
        self.values = new
        if change.input == 'start':
            self._start_input(w_hold=base_before[0])
        elif change.input == 'stop':
            self._stop_input()
        if self.run.apply(change, model, dt, base_before, self.input, time.perf_counter()):
            self._reset_done('parameter change')
        if change.does('decimation'):
            self.decimation = decimation(new['publish_rate'], self.sim.dt)
        if change.does('timers'):
            self._make_timers()
        if change.does('clock'):
            self.publishing.clock_grid.set_rate(new['clock_rate'], self.sim.time)
        if change.does('release'):
            self.publishing.set_release_period(new['release_period'])
        self.get_logger().info(change.log_line(diverged=was_diverged))

    def _make_timers(self):
        for timer in (self._diag_timer, self._status_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._diag_timer = self.create_timer(1.0 / self.values['diagnostics_rate'],
                                             self._publish_diagnostics)
        self._status_timer = None
        if self.values['status_period'] > 0:
            self._status_timer = self.create_timer(self.values['status_period'],
                                                   self._log_status)

    # ------------------------------------------------------------------ input

    def _start_input(self, w_hold=0.0):
        self.input = InputFollower(self.values, self.get_logger(), time.perf_counter(), w_hold)
        if self._input_sub is None:
            self._input_sub = self.create_subscription(
                self.input.msg_type, 'base_accel', self._on_input, INPUT_QOS, raw=True,
                callback_group=self._input_group)

    def _stop_input(self):
        if self._input_sub is not None:
            self.destroy_subscription(self._input_sub)
        self._input_sub = None
        self.input = None

    @locked
    def _on_input(self, msg):
        self._take_input(msg)
        self._drain_input()

    def _drain_input(self):
        """Take every queued base_accel message at once."""
        if self._input_sub is not None:
            drain(self._input_sub, self._take_input, INPUT_DEPTH)

    def _take_input(self, data):
        if self.input is None:
            return
        try:
            self.run.take_input(self.input, data, self.start_stamp_ns, time.perf_counter())
        except Exception:
            self.errors.record('base_accel intake')

    # ------------------------------------------------------------------ simulation

    @locked
    def _tick(self):
        """Advance one chunk, paced by the wall clock, and publish its samples."""
        try:
            self._advance()
        except Exception:
            self.errors.record('the simulation tick')

    def _advance(self):
        started = time.perf_counter()
        self._drain_input()
        tick = self.run.tick(started, self.values['real_time_factor'], self.decimation,
                             self.input)
        if tick is None:
            return
        if tick.diverged:       # once: the run holds until a reset
            self.get_logger().error(diagnostics.divergence_line(
                tick.t_before, tick.t_after, self.sim.params, self.sim.dt))
            return
        self.publishing.send(tick, self.values, self.start_stamp_ns, self.sim.params.r_p,
                             started)
        self.run.account(time.perf_counter() - started, tick.steps)

    def destroy_node(self):
        """Stop the release thread, then destroy the node."""
        self.publishing.stop()
        return super().destroy_node()

    # ------------------------------------------------------------------ services

    @locked
    def reset(self, why='~/reset'):
        """Restart from the pre-loaded state at the current base (clears a divergence);
        return what was done."""
        self.run.reset(time.perf_counter(), *self.run.base_now(self.input))
        return self._reset_done(why)

    def _reset_done(self, why):
        p, t = self.sim.params.preload, self.sim.time
        self.get_logger().info(f'reset ({why}): pre-loaded state P = {p:g} N at t = {t:.6f} s')
        return f'restarted from the pre-loaded state (P = {p:g} N) at t = {t:.6f} s'

    def _on_reset(self, request, response):
        response.message = self.reset('~/reset')
        response.success = True
        return response

    @locked
    def _on_pause(self, request, response):
        self.run.pause(bool(request.data), time.perf_counter(), self.input)
        if self.paused:
            self.publishing.flush()           # what was integrated before the pause goes out
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        self.get_logger().info(f'simulation {response.message} at t = {self.sim.time:.6f} s')
        return response

    # ------------------------------------------------------------------ diagnostics

    def diagnostics_status(self):
        """Build the DiagnosticStatus of the window since the last report (and restart it)."""
        with self._lock:
            v = self.values
            level, message, pairs = diagnostics.report(self.run.snapshot(
                time.perf_counter(), self.input, target_rtf=v['real_time_factor'],
                samples_published=self.publishing.outputs.published, excitation=v['excitation'],
                internal_errors=self.errors.count, input_timeout=v['input_timeout']),
                _INPUT_KEYS)
        return diagnostic_status(level, self.get_name(), message,
                                 f"bolt_vib_ros/{v['frame_id']}", pairs)

    @locked
    def _publish_diagnostics(self):
        msg = DiagnosticArray()
        set_stamp(msg.header.stamp, self.start_stamp_ns + int(round(self.sim.time * 1e9)))
        msg.header.frame_id = self.values['frame_id']
        msg.status = [self.diagnostics_status()]
        self._pub_diag.publish(msg)

    @locked
    def _log_status(self):
        self.get_logger().info(self.run.status_line(
            time.perf_counter(), self.values['real_time_factor'], self.input))


def main(args=None, node_factory=BoltSimNode):
    """Entry point of ``sim_node`` (see :func:`bolt_vib_ros.ros.process.run`): Ctrl-C and
    SIGTERM exit 0, also repeated; invalid start-up parameters exit 2; ``--help``."""
    return process.run(node_factory, args, NODE_NAME, usage)


if __name__ == '__main__':
    sys.exit(main())
