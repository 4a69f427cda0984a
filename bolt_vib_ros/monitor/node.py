"""ROS 2 node ``bolt_monitor``: watches a clamp-force stream and raises the alarm.

Feeds the chosen wrench component of every sample on ``topic`` to
:class:`~bolt_vib_ros.monitor.core.MonitorCore` and publishes its verdict on
``/diagnostics`` (at ``diagnostics_rate`` and at once on a level change, which is logged)
and one ``~/summary`` per window; ``~/reset`` forgets the reference and the history.
Reference: docs/monitor.md. Run with ``ros2 run bolt_vib_ros monitor``.
"""

import struct
import sys
import time

from rclpy.serialization import deserialize_message
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from std_srvs.srv import Trigger

from bolt_vib_ros.monitor.core import ERROR, LEVEL_NAMES, OK, MonitorCore
from bolt_vib_ros.monitor.interface import COMPONENTS, MonitorSettings
from bolt_vib_ros.ros.table_node import TableNode, change_text, locked, main_for
from bolt_vib_ros.ros.wire import (
    PUBLISH_QOS, diagnostic_status, drain, read_header, sensor_qos, stamp_ns, time_msg)

#: Depth of the best-effort input subscription (1 s at 1 kHz).
INPUT_DEPTH = 1000
INPUT_QOS = sensor_qos(INPUT_DEPTH)

_WRENCH = struct.Struct('<6d')        # force.x, .y, .z, torque.x, .y, .z


def parse_wrench(data):
    """Stamp (ns), frame_id and the 6 wrench components of one serialized WrenchStamped.

    Read straight from little-endian CDR (XCDR1: doubles 8-byte aligned, XCDR2: 4-byte),
    as sim_node does for base_accel; anything else goes through ``deserialize_message``.
    """
    try:
        header = read_header(data)
        if header is not None:
            ns, frame, off, _ = header
            return ns, frame.decode('utf-8', 'replace'), _WRENCH.unpack_from(data, off)
    except struct.error:
        pass
    msg = deserialize_message(data, WrenchStamped)
    f, tq = msg.wrench.force, msg.wrench.torque
    return stamp_ns(msg.header.stamp), msg.header.frame_id, (f.x, f.y, f.z, tq.x, tq.y, tq.z)


class BoltMonitorNode(TableNode):
    """The loosening monitor (see the module docstring and ``docs/monitor.md``)."""

    SETTINGS = MonitorSettings
    NODE_NAME, PROG, MODULE = 'bolt_monitor', 'monitor', 'bolt_vib_ros.monitor.node'
    ABOUT = ('The loosening monitor: windowed mean, change against a reference, least-squares',
             'trend and projected time to the alarm threshold of a clamp-force stream.')
    INTERFACE = (
        'subscribed (sensor-data QoS): topic (parameter, default clamp_force)  '
        'geometry_msgs/WrenchStamped, N',
        'published: /diagnostics  diagnostic_msgs/DiagnosticArray: one status '
        "'<node>: <watched topic>' (e.g. '/bolt_monitor: /clamp_force'), hardware_id the "
        'watched topic, level OK / WARN / ERROR / STALE',
        '           ~/summary     geometry_msgs/Vector3Stamped per window: x mean clamp force '
        '(N), y trend (N/s), z change (%)',
        'services: ~/reset (std_srvs/Trigger)')
    REFERENCE = 'docs/monitor.md of bolt_vib_ros (interface, parameters, diagnostics keys).'

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        s = self.settings
        self.core = MonitorCore(s)
        self._frame_id = ''
        self._published_level = None
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', PUBLISH_QOS)
        self._pub_summary = self.create_publisher(Vector3Stamped, '~/summary', PUBLISH_QOS)
        self._subscribe()
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._timer = None
        self._make_timer()
        self.get_logger().info(
            f'bolt_monitor started: watching {self.watched_topic} ({s.component}), windows '
            f'{s.window:g} s, trend over {s.trend_windows} windows, reference '
            + (f'{s.reference:g} N' if s.reference > 0 else 'first settled window')
            + f'; WARN at -{s.warn_loss_pct:g} % or +{s.tighten_warn_pct:g} %'
            + (f' or alarm within {s.horizon:g} s' if s.horizon > 0 else '')
            + f', ERROR at -{s.error_loss_pct:g} % (dead band {s.hysteresis:g} %), STALE '
            f'after {s.stale_timeout:g} s')

    @property
    def watched_topic(self):
        """The fully resolved name of the watched topic."""
        return self._sub.topic_name

    # ------------------------------------------------------------------ parameters

    def apply(self, old, changed):
        """Apply an accepted change: the core, the subscription, the timer."""
        new = self.settings
        restarted = self.core.configure(new)
        if new.topic != old.topic:
            self.destroy_subscription(self._sub)
            self._subscribe()
        if new.diagnostics_rate != old.diagnostics_rate:
            self._make_timer()
        self.get_logger().info(change_text(old, new, changed)
                               + ('; history and reference restarted' if restarted else ''))

    # ------------------------------------------------------------------ input

    def _subscribe(self):
        self._sub = self.create_subscription(WrenchStamped, self.settings.topic,
                                             self._on_input, INPUT_QOS, raw=True)

    @locked
    def _on_input(self, data):
        """Take this message and every other one queued (one per wait cycle is too slow)."""
        self._take(data)
        drain(self._sub, self._take, INPUT_DEPTH)

    def _take(self, data):
        ns, frame, wrench = parse_wrench(data)
        value = wrench[COMPONENTS.index(self.settings.component)]
        wrong = value == 0.0 and any(wrench)     # the force is in another field
        verdict = self.core.push(ns, value, time.monotonic(), wrong_field=wrong)
        self._frame_id = frame
        if verdict is not None:
            self._publish_summary(verdict)
            if verdict.level != self._published_level:
                self._publish_diagnostics()

    # ------------------------------------------------------------------ outputs

    def _publish_summary(self, verdict):
        msg = Vector3Stamped()
        msg.header.stamp = time_msg(verdict.stamp_ns)
        msg.header.frame_id = self._frame_id
        msg.vector.x = verdict.window.mean
        msg.vector.y = verdict.trend.slope
        msg.vector.z = verdict.change_pct
        self._pub_summary.publish(msg)

    def diagnostics_status(self):
        """DiagnosticStatus of the current verdict (STALE if the input stopped)."""
        v, topic = self.core.status(time.monotonic()), self.watched_topic
        # Named '<node>: <topic>': unique on /diagnostics, also for two monitors of one topic.
        return v, diagnostic_status(
            v.level, f'{self.get_fully_qualified_name()}: {topic}', v.message, topic,
            [('topic', topic), ('component', self.settings.component), *v.values])

    @locked
    def _publish_diagnostics(self):
        verdict, status = self.diagnostics_status()
        msg = DiagnosticArray()
        msg.header.stamp = (time_msg(verdict.stamp_ns) if verdict.stamp_ns
                            else self.get_clock().now().to_msg())
        msg.header.frame_id = self._frame_id
        msg.status = [status]
        self._pub_diag.publish(msg)
        if verdict.level != self._published_level:
            self._published_level = verdict.level
            stamp = f' (stamp {verdict.stamp_ns * 1e-9:.3f} s)' if verdict.stamp_ns else ''
            line = f'{self.watched_topic}: {LEVEL_NAMES[verdict.level]}{stamp}: {verdict.message}'
            # One call site per severity (rclpy refuses a second severity at one site).
            log = self.get_logger()
            if verdict.level == OK:
                log.info(line)
            elif verdict.level == ERROR:
                log.error(line)
            else:
                log.warning(line)

    def _make_timer(self):
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._timer = self.create_timer(1.0 / self.settings.diagnostics_rate,
                                        self._publish_diagnostics)

    # ------------------------------------------------------------------ services

    @locked
    def _on_reset(self, request, response):
        self.core.reset()
        response.success = True
        response.message = (f'{self.watched_topic}: reference and history forgotten; reference '
                            'from ' + ('the parameter' if self.core.reference is not None
                                       else 'the next settled window'))
        self.get_logger().info(response.message)
        return response


main = main_for(BoltMonitorNode)

if __name__ == '__main__':
    sys.exit(main())
