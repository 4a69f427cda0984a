"""ROS 2 node ``bolt_sim``: the virtual bolt running in (scaled) real time (docs/node.md).

The wiring of the parts. One tick, on the main loop's thread: the pacer says how many steps
are due, the run advances the core over them, the outputs encode the samples, the main loop
releases them at their wall times; the executor serves services, parameters and diagnostics.
"""

import functools
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from std_srvs.srv import SetBool, Trigger

from bolt_vib_ros.core.simulate import Simulator
from bolt_vib_ros.ros.table_node import TableNode, locked, main_for
from bolt_vib_ros.ros.wire import (PUBLISH_QOS, SAMPLE_QOS, diagnostic_status, drain,
                                   sensor_qos, time_msg)
from bolt_vib_ros.sim import diagnostics, interface
from bolt_vib_ros.sim.input import INPUT_DEPTH, INPUT_TYPES
from bolt_vib_ros.sim.interface import NODE_SPECS, SimSettings  # noqa: F401
from bolt_vib_ros.sim.loop import MainLoop
from bolt_vib_ros.sim.outputs import CHANNELS, NO_EVENTS, Outputs
from bolt_vib_ros.sim.pacer import TICK_PERIOD, Pacer
from bolt_vib_ros.sim.run import Change, Run, decimation, warm


class BoltSimNode(TableNode):
    """The virtual bolt node (see the module docstring and ``docs/node.md``); its tick period
    is :data:`TICK_PERIOD`, read at construction so that a bench may set it."""

    SETTINGS = SimSettings
    GUARDS = interface.GUARDS
    NODE_NAME, PROG, MODULE = 'bolt_sim', 'sim_node', 'bolt_vib_ros.sim.node'
    ABOUT = ('The virtual bolt: the Basava-Hess single-bolt assembly model integrated in '
             '(scaled)', 'real time, publishing clamp force, bolt twist and contact forces '
             '(SI units).')
    INTERFACE = (
        'published topics (relative to the namespace; reliable, keep last 1000):',
        *(f'  {c.topic:<16} {c.msg_type.__module__.split(".")[0]}/{c.msg_type.__name__}: '
          f'{c.doc}' for c in CHANNELS),
        '  /diagnostics     diagnostic_msgs/DiagnosticArray: one status named by the fully '
        'qualified node name (/<ns>/bolt_sim): contact, stick and slip fractions, '
        'real-time factor, input state',
        '  /clock           rosgraph_msgs/Clock: simulated time (publish_clock, clock_rate)',
        'subscribed (excitation: topic): base_accel  geometry_msgs/AccelStamped or '
        'sensor_msgs/Imu (input_type, input_axis), m/s^2',
        'services: ~/reset (std_srvs/Trigger), ~/pause (std_srvs/SetBool)')
    REFERENCE = 'docs/node.md of bolt_vib_ros (interface, parameters, diagnostics keys).'

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        s = self.settings
        model = s.model()
        warm(model, s.dt, s.input_highpass)
        now = time.perf_counter()
        #: The run: simulator, pacer, input follower, run state and diagnostics window.
        self.run = Run(Simulator(model, s.dt), Pacer(TICK_PERIOD, now), now)
        #: The simulator (core); read its ``time``, ``params``, ``dt``, ``counters``.
        self.sim = self.run.sim
        self.pacer = self.run.pacer
        #: Header stamp (ns, node clock) of simulated time 0.
        self.start_stamp_ns = self.get_clock().now().nanoseconds
        #: Errors of the node's own code in a callback (the first logged with a traceback).
        self.errors = diagnostics.InternalErrors(self.get_logger().error)
        create = functools.partial(self.create_publisher, event_callbacks=NO_EVENTS)
        self.outputs = Outputs(create, SAMPLE_QOS, clock_rate=s.clock_rate)
        self.outputs.enable_clock(s.publish_clock)
        #: The main loop: the thread that runs the ticks and releases their messages.
        self.loop = MainLoop(self.outputs.publish_items,
                             on_error=functools.partial(self.errors.record, 'publishing'),
                             granularity=s.release_period)
        self._pub_diag = create(DiagnosticArray, '/diagnostics', PUBLISH_QOS)
        self._input_sub = None          # drained by the tick only: one thread, in order
        #: Integration steps per published sample.
        self.decimation = decimation(s.publish_rate, s.dt)
        if s.excitation == 'topic':
            self._start_input()
        self.run.set_excitation(s, s.profile(), 0.0)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.loop.start(self._tick, TICK_PERIOD)
        self._timers = []
        self._make_timers()
        self.get_logger().info(diagnostics.start_line(s, s.dt, self.decimation))

    @property
    def input(self):
        """The base_accel follower (``None`` unless ``excitation`` is ``topic``)."""
        return self.run.input

    @property
    def state(self):
        """A copy of the model state now (STATE layout)."""
        with self._lock:
            return self.sim.state.copy()

    #: Whether ``~/pause`` holds the simulation, whether it diverged (until ``~/reset``
    #: or a parameter change).
    paused = property(lambda self: self.run.paused)
    diverged = property(lambda self: self.run.diverged)

    def apply(self, old, changed):
        """Apply an accepted change: model, input, base, decimation, pacing, timers, /clock."""
        new = self.settings
        change = Change(old, new, changed)
        base_before = self.run.base_now()
        was_diverged = self.diverged            # a change restarts a diverged run
        if change.input == 'start':
            self._start_input()
        elif change.input == 'stop':
            self._stop_input()
        self.run.set_excitation(new, new.profile(), base_before[0])
        if self.run.apply(change, new.model(), new.dt, base_before, time.perf_counter()):
            self._reset_done('parameter change')
        if change.does('decimation'):
            self.decimation = decimation(new.publish_rate, self.sim.dt)
        if change.does('timers'):
            self._make_timers()
        if change.does('clock'):
            self.outputs.clock_grid.set_rate(new.clock_rate, self.sim.time)
            self.outputs.enable_clock(new.publish_clock)
        if change.does('release'):
            self.loop.granularity = new.release_period
        self.get_logger().info(change.log_line(diverged=was_diverged))

    def _make_timers(self):
        for timer in self._timers:
            self.destroy_timer(timer)
        s = self.settings
        self._timers = [self.create_timer(1.0 / s.diagnostics_rate, self._publish_diagnostics)]
        if s.status_period > 0:
            self._timers.append(self.create_timer(s.status_period, self._log_status))

    def _start_input(self):
        self.run.start_input(self.settings, self.get_logger(), time.perf_counter())
        if self._input_sub is None:
            self._input_sub = self.drained_subscription(
                INPUT_TYPES[self.settings.input_type], 'base_accel', sensor_qos(INPUT_DEPTH))

    def _stop_input(self):
        if self._input_sub is not None:
            self.destroy_subscription(self._input_sub)
        self._input_sub = self.run.input = None

    def _take_input(self, data):
        try:
            self.run.take_input(data, self.start_stamp_ns, time.perf_counter())
        except Exception:
            self.errors.record('base_accel intake')

    @locked
    def _tick(self):
        """Advance one chunk, paced by the wall clock, and queue its messages."""
        try:
            started = time.perf_counter()
            if self._input_sub is not None:         # every queued base_accel message
                drain(self._input_sub, self._take_input, INPUT_DEPTH)
            s = self.settings
            tick = self.run.tick(started, s.real_time_factor, self.decimation)
            if tick is None:
                return
            if tick.diverged:       # once: the run holds until a reset
                self.get_logger().error(diagnostics.divergence_line(
                    tick.t_before, tick.t_after, self.sim.params, self.sim.dt))
                return
            for times, items, tag in self.outputs.messages(tick, s, self.start_stamp_ns,
                                                           self.sim.params.r_p):
                self.loop.put(self.pacer.release_times(times, s.real_time_factor, started),
                              items, tag)
            self.run.account(time.perf_counter() - started, tick.steps)
        except Exception:
            self.errors.record('the simulation tick')

    def destroy_node(self):
        """Stop the main loop, then destroy the node."""
        self.loop.stop()
        return super().destroy_node()

    @locked
    def reset(self, why='~/reset'):
        """Restart pre-loaded at the current base (clears a divergence); return what was done."""
        self.run.reset(time.perf_counter(), *self.run.base_now())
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
        self.run.pause(bool(request.data), time.perf_counter())
        if self.paused:
            self.loop.flush()           # what was integrated before the pause goes out
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        self.get_logger().info(f'simulation {response.message} at t = {self.sim.time:.6f} s')
        return response

    def diagnostics_status(self):
        """The DiagnosticStatus of the window since the last report (a new one starts), named
        by the fully qualified node name (bolts in namespaces apart), hardware_id
        ``bolt_vib_ros/<frame_id>``."""
        with self._lock:
            s = self.settings
            level, message, pairs = diagnostics.report(self.run.snapshot(
                time.perf_counter(), target_rtf=s.real_time_factor,
                samples_published=self.outputs.sent[0], published_until=self.outputs.sent[1],
                excitation=s.excitation,
                internal_errors=self.errors.count, input_timeout=s.input_timeout))
        return diagnostic_status(level, self.get_fully_qualified_name(), message,
                                 f'bolt_vib_ros/{s.frame_id}', pairs)

    @locked
    def _publish_diagnostics(self):
        msg = DiagnosticArray(status=[self.diagnostics_status()])
        msg.header.stamp = time_msg(self.start_stamp_ns + int(round(self.sim.time * 1e9)))
        msg.header.frame_id = self.settings.frame_id
        self._pub_diag.publish(msg)

    @locked
    def _log_status(self):
        self.get_logger().info(self.run.status_line(time.perf_counter(),
                                                    self.settings.real_time_factor))


main = main_for(BoltSimNode)

if __name__ == '__main__':
    sys.exit(main())
