"""ROS side of the dashboard: node ``bolt_dashboard``, its buffers and controls.

It reads one bolt's samples (best effort, in bulk by a timer: a slow page never holds the bolt
back) and ``/diagnostics`` (the bolt's status and its monitors'), keeps ``history`` s, and
gives the web server thread :meth:`DashboardNode.snapshot` and the controls (the bolt's
services).
"""

import math
import struct
import sys
import time

import numpy as np
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.srv import SetParameters
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from bolt_vib_ros.core.parameters import ParameterError
from bolt_vib_ros.dashboard import interface
from bolt_vib_ros.dashboard.decimate import minmax
from bolt_vib_ros.dashboard.interface import CONTROLLED, DashboardSettings
from bolt_vib_ros.dashboard.security import is_loopback
from bolt_vib_ros.dashboard.server import DashboardServer
from bolt_vib_ros.ros.table_node import TableNode, main_for
from bolt_vib_ros.ros.wire import DrainedGroup, drain, sensor_qos

NODE_NAME = 'bolt_dashboard'

#: Period (s) of the timer that takes the queued samples of both topics in bulk.
DRAIN_PERIOD = 0.02
#: Queue depth of the sample topics (50 drain periods at 1 kHz).
SAMPLE_DEPTH = 1000
SENSOR_QOS = sensor_qos(SAMPLE_DEPTH)
DIAG_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

LEVEL_TEXT = {DiagnosticStatus.OK: 'OK', DiagnosticStatus.WARN: 'WARN',
              DiagnosticStatus.ERROR: 'ERROR', DiagnosticStatus.STALE: 'STALE'}
#: Keys of the bolt's status the page shows (the rest stays in /diagnostics).
STATUS_KEYS = (
    'simulated_time', 'clamp_force', 'twist', 'real_time_factor', 'real_time_factor_target',
    'preload', 'accel_amplitude', 'frequency', 'excitation', 'paused', 'diverged',
    'input_state', 'thread_mode', 'head_mode', 'base_contact',
    'contact_fraction_thread', 'contact_fraction_head', 'contact_fraction_base',
    'stick_fraction_thread', 'slip_fraction_thread', 'stick_fraction_head',
    'slip_fraction_head', 'publish_rate', 'samples_published')


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


_U32 = struct.Struct('<I')
_HEADER = struct.Struct('<iII')          # stamp.sec, stamp.nanosec, len(frame_id) + 1
_F64 = struct.Struct('<d')


def _align(off, n):
    return (off + n - 1) // n * n


def parse_sample(data, kind):
    """Stamp (ns) and value of one serialized message: ``force.z`` (``kind='clamp_force'``) or
    ``position[0]`` (``'bolt_twist'``, NaN if empty), read straight from little-endian CDR
    (cheaper than a Python message), else deserialized."""
    enc = data[:4]
    align = 8 if enc == b'\x00\x01\x00\x00' else 4 if enc == b'\x00\x07\x00\x00' else 0
    if align:
        body = memoryview(data)[4:]
        try:
            sec, nanosec, n = _HEADER.unpack_from(body, 0)
            off = 12 + n
            stamp = sec * 1_000_000_000 + nanosec
            if kind == 'clamp_force':
                return stamp, _F64.unpack_from(body, _align(off, align) + 16)[0]
            off = _align(off, 4)
            (names,) = _U32.unpack_from(body, off)
            off += 4
            for _ in range(names):
                off = _align(off, 4)
                (n,) = _U32.unpack_from(body, off)
                off += 4 + n
            off = _align(off, 4)
            (count,) = _U32.unpack_from(body, off)
            if count == 0:
                return stamp, math.nan
            return stamp, _F64.unpack_from(body, _align(off + 4, align))[0]
        except struct.error:
            pass
    if kind == 'clamp_force':
        msg = deserialize_message(bytes(data), WrenchStamped)
        return _ns(msg.header.stamp), msg.wrench.force.z
    msg = deserialize_message(bytes(data), JointState)
    return _ns(msg.header.stamp), msg.position[0] if len(msg.position) else math.nan


def parse_samples(messages, kind):
    """Stamps (ns, int64 array) and values (float array) of serialized messages of ``kind``."""
    parsed = [parse_sample(m, kind) for m in messages]
    return (np.fromiter((p[0] for p in parsed), np.int64, len(parsed)),
            np.fromiter((p[1] for p in parsed), np.float64, len(parsed)))


def _unused(data):
    raise RuntimeError('sample subscriptions are read by the drain timer, not the executor')


class Series:
    """Samples of one topic: header stamps (ns) and one value, newest ``history`` s kept."""

    def __init__(self, history):
        self.history_ns = int(history * 1e9)
        self.stamps, self.values = np.zeros(0, dtype=np.int64), np.zeros(0)
        self._new = []                       # (stamps, values) array pairs not merged yet
        self.latest = None                   # (stamp ns, value)
        self.received = 0

    def extend(self, stamps, values):
        """Samples (stamps ns, int64 array, values) in arrival order, under the node's lock: a
        stamp not after the latest kept is dropped; one over 1 s before it (the bolt
        restarted) starts the buffer over."""
        while stamps.size:
            last = self.latest[0] if self.latest is not None else stamps[0] - 1
            before = np.maximum.accumulate(np.concatenate(([last], stamps[:-1])))
            restart = np.flatnonzero(stamps < before - 1_000_000_000)
            end = restart[0] if restart.size else stamps.size
            keep = stamps[:end] > before[:end]
            if keep.any():
                kept_t, kept_v = stamps[:end][keep], values[:end][keep]
                self._new.append((kept_t, kept_v))
                self.latest = (int(kept_t[-1]), float(kept_v[-1]))
                self.received += kept_t.size
            if end == stamps.size:
                return
            self.clear()
            stamps, values = stamps[end:], values[end:]

    def clear(self):
        self.stamps, self.values = self.stamps[:0], self.values[:0]
        self._new.clear()
        self.latest = None

    def merge(self):
        """Move the new samples into the arrays and drop those older than ``history``."""
        if self._new:
            self.stamps = np.concatenate([self.stamps] + [t for t, _ in self._new])
            self.values = np.concatenate([self.values] + [v for _, v in self._new])
            self._new.clear()
        if self.stamps.size:
            cut = np.searchsorted(self.stamps, self.stamps[-1] - self.history_ns)
            if cut:
                self.stamps, self.values = self.stamps[cut:], self.values[cut:]


class DashboardNode(TableNode):
    """Node ``bolt_dashboard``: :meth:`serve` starts the web server, :meth:`destroy_node`
    stops it; the lock guards the buffers and status the server reads via :meth:`snapshot`."""

    SETTINGS = DashboardSettings
    NODE_NAME, PROG, MODULE = NODE_NAME, 'dashboard', 'bolt_vib_ros.dashboard'
    ABOUT, INTERFACE = interface.ABOUT, interface.INTERFACE
    REFERENCE = 'docs/dashboard.md of bolt_vib_ros (page, element ids, parameters, load figures).'

    def __init__(self, node_name=NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.server = None
        ns = self.settings.namespace.strip('/')
        self.prefix = f'/{ns}' if ns else ''
        bolt = f'{self.prefix}/{self.settings.bolt_node}'
        self.topics = {'clamp_force': f'{self.prefix}/clamp_force',
                       'bolt_twist': f'{self.prefix}/bolt_twist'}
        self.clamp, self.twist = Series(self.settings.history), Series(self.settings.history)
        # The bolt's latest status (dict) and its wall time; the stamp of simulated time 0.
        self.status = self.status_wall = self.sim_offset_ns = None
        self.status_count = 0
        self.monitors = {}
        drained = DrainedGroup()             # read by the drain timer only
        self._samples = [(self.create_subscription(kind, self.topics[topic], _unused, SENSOR_QOS,
                                                   raw=True, callback_group=drained),
                          topic, series) for kind, topic, series in (
            (WrenchStamped, 'clamp_force', self.clamp), (JointState, 'bolt_twist', self.twist))]
        self.create_timer(DRAIN_PERIOD, self._drain)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                 DIAG_QOS)
        self.bolt = bolt
        self._pause = self.create_client(SetBool, f'{bolt}/pause')
        self._reset = self.create_client(Trigger, f'{bolt}/reset')
        self._set = self.create_client(SetParameters, f'{bolt}/set_parameters')

    # ------------------------------------------------------------------ web server

    def serve(self):
        """Start the web server on ``bind_address``:``port`` and log its address; OSError if
        it cannot be bound."""
        s = self.settings
        server = DashboardServer(self, s.bind_address, s.port, {
            name: getattr(s, name) for name in ('allowed_hosts', 'allowed_origins', 'token')})
        server.start()
        self.server = server
        where = f"namespace '{s.namespace}'" if s.namespace else 'no namespace'
        self.get_logger().info(
            f'dashboard of {self.bolt} ({where}) at {server.url}'
            + ('' if is_loopback(s.bind_address) else
               f' (listening on {s.bind_address}: anyone with this URL can control '
               'the bolt)'))

    def destroy_node(self):
        """Close the page connections and the web server, then the node."""
        if self.server is not None:
            self.server.stop()
            self.server = None
        super().destroy_node()

    # ------------------------------------------------------------------ subscriptions

    def _drain(self):
        """Take every queued sample of both topics (timer, every :data:`DRAIN_PERIOD`)."""
        for sub, kind, series in self._samples:
            queued = []
            drain(sub, queued.append, SAMPLE_DEPTH)
            if not queued:
                continue
            stamps, values = parse_samples(queued, kind)
            with self._lock:
                series.extend(stamps, values)

    def _on_diagnostics(self, msg):
        """Keep this bolt's status (named by the bolt's fully qualified node name,
        ``<namespace>/<bolt_node>``) and those of the monitors watching its clamp force
        (hardware_id ``<namespace>/clamp_force``); other bolts' and monitors' are ignored."""
        now = time.monotonic()
        with self._lock:
            for st in msg.status:
                entry = {'name': st.name, 'level': LEVEL_TEXT.get(st.level, str(st.level)),
                         'message': st.message, 'hardware_id': st.hardware_id,
                         'values': {kv.key: kv.value for kv in st.values}}
                if st.name == self.bolt:
                    entry['values'] = {k: v for k, v in entry['values'].items()
                                       if k in STATUS_KEYS}
                    self.status, self.status_wall = entry, now
                    self.status_count += 1
                    try:
                        t = float(entry['values'].get('simulated_time', 'nan'))
                    except ValueError:
                        t = math.nan
                    if math.isfinite(t):
                        self.sim_offset_ns = _ns(msg.header.stamp) - int(round(t * 1e9))
                elif st.hardware_id == self.topics['clamp_force']:
                    self.monitors[st.name] = (entry, now)

    # ------------------------------------------------------------------ page data

    def snapshot(self, width):
        """Everything the page shows, for plots ``width`` pixels wide (JSON-ready dict)."""
        now = time.monotonic()
        with self._lock:
            self.clamp.merge()
            self.twist.merge()
            offset = self.sim_offset_ns
            if offset is None and self.clamp.stamps.size:
                offset = int(self.clamp.stamps[0])
            status = dict(self.status) if self.status else None
            age = None if self.status_wall is None else now - self.status_wall
            monitors = [dict(e, age=round(now - w, 3)) for e, w in self.monitors.values()]
            clamp_t, clamp_v = self.clamp.stamps, self.clamp.values
            twist_t, twist_v = self.twist.stamps, self.twist.values
            latest, twist_latest = self.clamp.latest, self.twist.latest
            counts = {'clamp_force': self.clamp.received, 'bolt_twist': self.twist.received,
                      'diagnostics': self.status_count}
            settings = self.settings
        window = settings.window
        stale = age is None or age > settings.stale_after
        if status is not None and stale:
            status['level'] = 'STALE'
        for m in monitors:
            if m['age'] > settings.stale_after:
                m['level'] = 'STALE'
        out = {'type': 'update', 'window': window, 'counts': counts, 'status': status,
               'status_age': age, 'monitors': sorted(monitors, key=lambda m: m['name']),
               'bolt': self.bolt, 'topics': self.topics}
        if latest is not None and offset is not None:
            end = (latest[0] - offset) * 1e-9
            out['latest'] = {'stamp_ns': str(latest[0]), 't': end, 'clamp_force': latest[1],
                             'twist': twist_latest[1] if twist_latest else None}
            out['clamp'] = self._plot(clamp_t, clamp_v, offset, end, window, width)
            out['twist'] = self._plot(twist_t, twist_v, offset, end, window, width)
        return out

    @staticmethod
    def _plot(stamps, values, offset, end, window, width):
        # Only the window (and 1 ms before it) is converted to seconds; minmax cuts exactly.
        lo = np.searchsorted(stamps, offset + int((end - window) * 1e9) - 1_000_000)
        stamps, values = stamps[lo:], values[lo:]
        t = (stamps - offset) * 1e-9
        td, yd = minmax(t, values, end - window, end, width)
        return {'t': np.round(td, 6).tolist(), 'y': yd.tolist()}

    # ------------------------------------------------------------------ controls

    def pause(self, paused):
        """Call the bolt's ``~/pause``: an rclpy Future or a reason (text)."""
        return self._call(self._pause, SetBool.Request(data=bool(paused)))

    def reset(self):
        """Call the bolt's ``~/reset``."""
        return self._call(self._reset, Trigger.Request())

    def set_parameter(self, name, text):
        """Ask the bolt to set ``name`` (one of :data:`CONTROLLED`) to ``text`` (page input):
        an rclpy Future, or a reason (text) if it cannot be sent."""
        if name not in CONTROLLED:
            return f'{name} cannot be set from the dashboard (only {", ".join(CONTROLLED)})'
        if CONTROLLED[name] is float:
            try:
                value = float(str(text).strip())
            except ValueError:
                return f'{name}: {text!r} is not a number'
        else:
            value = str(text).strip()
        request = SetParameters.Request(parameters=[Parameter(name, value=value)
                                                    .to_parameter_msg()])
        return self._call(self._set, request)

    def _call(self, client, request):
        if not client.service_is_ready():
            return (f'service {client.srv_name} is not available (is the bolt running, '
                    'namespace and bolt_node right?)')
        return client.call_async(request)


def serving_node(context=None, **kwargs):
    """A :class:`DashboardNode` with its web server started; ParameterError (exit 2) when
    ``bind_address``:``port`` cannot be listened on."""
    node = DashboardNode(context=context, **kwargs)
    try:
        node.serve()
    except OSError as exc:
        node.destroy_node()
        raise ParameterError(f'port / bind_address: {exc}') from exc
    return node


main = main_for(DashboardNode, serving_node)

if __name__ == '__main__':
    sys.exit(main())
