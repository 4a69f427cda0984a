"""ROS side of the dashboard, node ``bolt_dashboard``: one bolt's samples (best effort, in bulk
by a timer: a slow page never holds the bolt back) and ``/diagnostics`` (its status and its
monitors'), kept ``history`` s, for :meth:`DashboardNode.snapshot`; controls call the bolt's
services."""

import math
import struct
import sys
import time

import numpy as np
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.qos import QoSProfile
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
from bolt_vib_ros.ros.wire import drain, read_header, sensor_qos, stamp_ns

#: Period (s) of the timer that takes the queued samples of both topics in bulk.
DRAIN_PERIOD = 0.02
#: Queue depth of the sample topics (50 drain periods at 1 kHz).
SAMPLE_DEPTH = 1000
SENSOR_QOS = sensor_qos(SAMPLE_DEPTH)
DIAG_QOS = QoSProfile(depth=100)               # reliable, volatile

LEVEL_TEXT = {getattr(DiagnosticStatus, n): n for n in ('OK', 'WARN', 'ERROR', 'STALE')}
#: Keys of the bolt's status the page shows (the rest stays in /diagnostics).
STATUS_KEYS = (
    'simulated_time', 'clamp_force', 'twist', 'real_time_factor', 'real_time_factor_target',
    'preload', 'accel_amplitude', 'frequency', 'excitation', 'paused', 'diverged',
    'input_state', 'thread_mode', 'head_mode', 'base_contact',
    'contact_fraction_thread', 'contact_fraction_head', 'contact_fraction_base',
    'stick_fraction_thread', 'slip_fraction_thread', 'stick_fraction_head',
    'slip_fraction_head', 'publish_rate', 'samples_published')


_U32 = struct.Struct('<I')
_F64 = struct.Struct('<d')


def _align(off, n):
    return (off + n - 1) // n * n


def parse_sample(data, kind):
    """Stamp (ns) and value of one serialized message: ``force.z`` (``kind='clamp_force'``) or
    ``position[0]`` (``'bolt_twist'``, NaN if empty), read straight from little-endian CDR
    (cheaper than a Python message), else deserialized."""
    try:
        header = read_header(data)
        if header is not None:
            stamp, _, off, align = header
            if kind == 'clamp_force':
                return stamp, _F64.unpack_from(data, off + 16)[0]
            body = memoryview(data)[4:]              # CDR aligns relative to its start
            off = _align(12 + _U32.unpack_from(body, 8)[0], 4)     # after frame_id: names
            (names,) = _U32.unpack_from(body, off)
            off += 4
            for _ in range(names):
                off = _align(off, 4)
                off += 4 + _U32.unpack_from(body, off)[0]
            off = _align(off, 4)
            if _U32.unpack_from(body, off)[0] == 0:
                return stamp, math.nan
            return stamp, _F64.unpack_from(body, _align(off + 4, align))[0]
    except struct.error:
        pass
    if kind == 'clamp_force':
        msg = deserialize_message(bytes(data), WrenchStamped)
        return stamp_ns(msg.header.stamp), msg.wrench.force.z
    msg = deserialize_message(bytes(data), JointState)
    return stamp_ns(msg.header.stamp), msg.position[0] if len(msg.position) else math.nan


class Series:
    """Samples of one topic: header stamps (ns) and one value, newest ``history`` s kept."""

    def __init__(self, history):
        self.history_ns = int(history * 1e9)
        self.stamps, self.values = np.zeros(0, dtype=np.int64), np.zeros(0)
        self._new = []                       # (stamp ns, value) not merged yet
        self.latest = None                   # (stamp ns, value)
        self.received = 0

    def extend(self, samples):
        """``[(stamp ns, value)]`` in arrival order, under the node's lock: a stamp not after
        the latest kept is dropped; one over 1 s before it (the bolt restarted) starts the
        buffer over."""
        for sample in samples:
            if self.latest is not None and sample[0] < self.latest[0] - 1_000_000_000:
                self.stamps, self.values = self.stamps[:0], self.values[:0]
                self._new.clear()
                self.latest = None
            if self.latest is None or sample[0] > self.latest[0]:
                self._new.append(sample)
                self.latest = sample
                self.received += 1

    def merge(self):
        """Move the new samples into the arrays and drop those older than ``history``."""
        if self._new:
            stamps, values = zip(*self._new)
            self.stamps = np.concatenate((self.stamps, np.array(stamps, np.int64)))
            self.values = np.concatenate((self.values, np.array(values, np.float64)))
            self._new.clear()
        if self.stamps.size:
            cut = np.searchsorted(self.stamps, self.stamps[-1] - self.history_ns)
            self.stamps, self.values = self.stamps[cut:], self.values[cut:]


class DashboardNode(TableNode):
    """Node ``bolt_dashboard``: :meth:`serve` starts the web server, :meth:`destroy_node`
    stops it; the lock guards the buffers and status the server reads via :meth:`snapshot`."""

    SETTINGS = DashboardSettings
    NODE_NAME, PROG, MODULE = 'bolt_dashboard', 'dashboard', 'bolt_vib_ros.dashboard'
    ABOUT, INTERFACE = interface.ABOUT, interface.INTERFACE
    REFERENCE = 'docs/dashboard.md of bolt_vib_ros (page, element ids, parameters, load figures).'

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.server = None
        ns = self.settings.namespace.strip('/')
        prefix = f'/{ns}' if ns else ''
        self.bolt = bolt = f'{prefix}/{self.settings.bolt_node}'
        self.topics = {t: f'{prefix}/{t}' for t in ('clamp_force', 'bolt_twist')}
        self.clamp, self.twist = Series(self.settings.history), Series(self.settings.history)
        # The bolt's latest status (dict) and its wall time; the stamp of simulated time 0.
        self.status = self.status_wall = self.sim_offset_ns = None
        self.status_count = 0
        self.monitors = {}
        self._samples = [(self.drained_subscription(kind, self.topics[topic], SENSOR_QOS),
                          topic, series) for kind, topic, series in (
            (WrenchStamped, 'clamp_force', self.clamp), (JointState, 'bolt_twist', self.twist))]
        self.create_timer(DRAIN_PERIOD, self._drain)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                 DIAG_QOS)
        self._pause = self.create_client(SetBool, f'{bolt}/pause')
        self._reset = self.create_client(Trigger, f'{bolt}/reset')
        self._set = self.create_client(SetParameters, f'{bolt}/set_parameters')

    def serve(self):
        """Start the web server on ``bind_address``:``port``, log its address; OSError if not."""
        s = self.settings
        server = DashboardServer(self, s.bind_address, s.port, {
            name: getattr(s, name) for name in ('allowed_hosts', 'allowed_origins', 'token')})
        server.start()
        self.server = server
        where = f"namespace '{s.namespace}'" if s.namespace else 'no namespace'
        self.get_logger().info(
            f'dashboard of {self.bolt} ({where}) at {server.access.url()}'
            + ('' if is_loopback(s.bind_address) else
               f' (listening on {s.bind_address}: anyone with this URL can control '
               'the bolt)'))

    def destroy_node(self):
        """Close the page connections and the web server, then the node."""
        if self.server is not None:
            self.server.stop()
            self.server = None
        super().destroy_node()

    def _drain(self):
        """Take every queued sample of both topics (timer, every :data:`DRAIN_PERIOD`)."""
        for sub, kind, series in self._samples:
            queued = []
            drain(sub, queued.append, SAMPLE_DEPTH)
            samples = [parse_sample(m, kind) for m in queued]
            with self._lock:
                series.extend(samples)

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
                        self.sim_offset_ns = stamp_ns(msg.header.stamp) - int(round(t * 1e9))
                elif st.hardware_id == self.topics['clamp_force']:
                    self.monitors[st.name] = (entry, now)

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
            plots = {'clamp': (self.clamp.stamps, self.clamp.values),
                     'twist': (self.twist.stamps, self.twist.values)}
            latest, twist_latest = self.clamp.latest, self.twist.latest
            counts = {'clamp_force': self.clamp.received, 'bolt_twist': self.twist.received,
                      'diagnostics': self.status_count}
            settings = self.settings
        window = settings.window
        if status is not None and age > settings.stale_after:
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
            # Only the window (and 1 ms before it) is converted to seconds; minmax cuts exactly.
            lo_ns = offset + int((end - window) * 1e9) - 1_000_000
            for name, (stamps, values) in plots.items():
                lo = np.searchsorted(stamps, lo_ns)
                td, yd = minmax((stamps[lo:] - offset) * 1e-9, values[lo:], end - window, end,
                                width)
                out[name] = {'t': np.round(td, 6).tolist(), 'y': yd.tolist()}
        return out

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
        value = str(text).strip()
        if CONTROLLED[name] is float:
            try:
                value = float(value)
            except ValueError:
                return f'{name}: {text!r} is not a number'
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
