"""ROS side of the dashboard: node ``bolt_dashboard``, its parameters, buffers and controls.

The node subscribes to one bolt's ``clamp_force`` and ``bolt_twist`` (sensor-data QoS: best
effort, so a slow page can never hold the bolt back; read in bulk by a 50 Hz timer, not by one
executor callback per message) and to ``/diagnostics`` (the bolt's own
status and every ``bolt_monitor`` status), keeps ``history`` s of samples, and offers
:meth:`DashboardNode.snapshot` (decimated for a plot of a given width) and the controls
(pause/resume and reset through the bolt's services, parameters through its SetParameters
service) to the web server, which runs in another thread.
"""

import math
import struct
import threading
import time

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.srv import SetParameters
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from bolt_vib_ros.core.parameters import PARAMETERS, ParameterSpec
from bolt_vib_ros.dashboard.decimate import minmax
from bolt_vib_ros.dashboard.security import check_settings, is_loopback
from bolt_vib_ros.dashboard.server import DashboardServer
from bolt_vib_ros.sim.changes import change_text
from bolt_vib_ros.ros.params import LockedParameters, ParameterBridge, locked
from bolt_vib_ros.ros.wire import DrainedGroup, drain, sensor_qos

NODE_NAME = 'bolt_dashboard'

#: The dashboard's parameters (one table: name, default, unit, description, range).
DASHBOARD_PARAMETERS = (
    ParameterSpec('namespace', '', '', 'namespace of the bolt\'s topics and node (\'\': none)',
                  runtime=False, group='dashboard'),
    ParameterSpec('bolt_node', 'bolt_sim', '', 'name of the bolt node (its services, '
                  'parameters and /diagnostics status)', runtime=False, group='dashboard'),
    ParameterSpec('port', 8080, '', 'TCP port of the web page (0: any free port, logged)',
                  0, 65535, runtime=False, group='dashboard'),
    ParameterSpec('bind_address', '127.0.0.1', '', 'address the web server listens on; '
                  'loopback by default: anyone who reaches the page can pause the bolt and '
                  'change its parameters', runtime=False, group='dashboard'),
    ParameterSpec('allowed_hosts', '', '', 'comma list of further Host names the page may be '
                  'opened by (name: any port, name:port), beside the bind address, localhost, '
                  '127.0.0.1 and [::1] with the port', runtime=False, group='dashboard'),
    ParameterSpec('allowed_origins', '', '', 'comma list of further origins '
                  '(scheme://host[:port]) whose pages may open the WebSocket, beside the '
                  'dashboard\'s own', runtime=False, group='dashboard'),
    ParameterSpec('token', '', '', 'access token required by every request (\'\': none on '
                  'a loopback bind_address, else a random one, logged in the URL)',
                  runtime=False, group='dashboard'),
    ParameterSpec('window', 10.0, 's', 'simulated time shown in the plots', 0.1, 600.0,
                  group='dashboard'),
    ParameterSpec('history', 60.0, 's', 'simulated time of samples kept (the largest window)',
                  1.0, 3600.0, runtime=False, group='dashboard'),
    ParameterSpec('update_rate', 5.0, 'Hz', 'page updates per second', 0.5, 30.0,
                  group='dashboard'),
    ParameterSpec('stale_after', 3.0, 's', 'wall time without /diagnostics from the bolt '
                  'after which its level shows STALE', 0.5, 60.0, group='dashboard'),
)
#: Declares, coerces and validates the dashboard's parameters (the one table; a valid set
#: is its ``{name: value}`` dict once the access lists and the token parse).
BRIDGE = ParameterBridge(DASHBOARD_PARAMETERS, check_settings)

#: Bolt parameters the page can set, in the bolt's own table (type from its default).
CONTROLLED = ('preload', 'accel_amplitude', 'frequency', 'real_time_factor', 'excitation')

#: Period (s) of the timer that takes the queued samples of both topics in bulk.
DRAIN_PERIOD = 0.02
#: Queue depth of the sample topics (1 s at 1 kHz: 50 drain periods; every queued sample is
#: taken each period, so none is lost to the min/max decimation below 50 kHz of samples).
SAMPLE_DEPTH = 1000
#: Subscription QoS of the sample topics: sensor data (best effort), :data:`SAMPLE_DEPTH`.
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
    """Stamp (ns) and value of one serialized ``clamp_force`` or ``bolt_twist`` message.

    Read straight from little-endian CDR (XCDR1: doubles 8-aligned, XCDR2: 4-aligned), which
    is about ten times cheaper than building the Python message: ``force.z`` of a
    WrenchStamped (``kind='clamp_force'``) or ``position[0]`` of a JointState
    (``kind='bolt_twist'``, NaN if empty). Any other encoding goes through
    ``rclpy.serialization.deserialize_message``.
    """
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
    """Stamps (ns, int64 array) and values (float array) of serialized samples, in order.

    :param messages: serialized ``clamp_force`` or ``bolt_twist`` messages (bytes).
    :param kind: as for :func:`parse_sample`, which reads each of them.
    """
    parsed = [parse_sample(m, kind) for m in messages]
    return (np.fromiter((p[0] for p in parsed), np.int64, len(parsed)),
            np.fromiter((p[1] for p in parsed), np.float64, len(parsed)))


def _unused(data):
    raise RuntimeError('sample subscriptions are read by the drain timer, not the executor')


class Series:
    """Samples of one topic: header stamps (ns) and one value, newest ``history`` s kept."""

    def __init__(self, history):
        self.history_ns = int(history * 1e9)
        self.stamps = np.zeros(0, dtype=np.int64)
        self.values = np.zeros(0)
        self._new = []                       # (stamps, values) array pairs not merged yet
        self.latest = None                   # (stamp ns, value)
        self.received = 0

    def extend(self, stamps, values):
        """Samples in arrival order; called by the drain timer under the node's lock.

        :param stamps: header stamps (ns), 1-D int64 array.
        :param values: their values, float array of the same shape.

        The same rules as taking them one by one: a stamp not after the latest one kept is
        dropped (duplicate or reordered: the stream stays sorted); one more than 1 s before
        it means the bolt restarted (its clock began again): the buffer is cleared and
        starts over with that sample.
        """
        while stamps.size:
            last = self.latest[0] if self.latest is not None else stamps[0] - 1
            # Latest stamp before each sample: the running maximum (a dropped stamp is never
            # above it, so it is also the latest one kept).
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
        self.stamps = self.stamps[:0]
        self.values = self.values[:0]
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
                self.stamps = self.stamps[cut:]
                self.values = self.values[cut:]


class DashboardNode(LockedParameters, Node):
    """Node ``bolt_dashboard`` (see the module docstring and ``docs/dashboard.md``).

    :attr:`settings` (``{name: value}`` of :data:`DASHBOARD_PARAMETERS`) changes only after
    rclpy has stored an accepted change; :meth:`serve` starts the web server, which
    :meth:`destroy_node` stops.
    """

    def __init__(self, node_name=NODE_NAME, **kwargs):
        #: Guards the buffers, the status and the settings: the subscriptions, snapshot()
        #: and the whole of set_parameters hold it. Re-entrant: set_parameters() calls the
        #: on-set and post-set callbacks.
        self._lock = threading.RLock()
        super().__init__(node_name, **kwargs)
        self.settings = BRIDGE.validate(BRIDGE.declare(self))
        self.add_pre_set_parameters_callback(BRIDGE.pre_set)
        self.add_on_set_parameters_callback(self.check_parameters)
        self.add_post_set_parameters_callback(self._post_set)
        self.server = None
        ns = self.settings['namespace'].strip('/')
        self.prefix = f'/{ns}' if ns else ''
        bolt = f"{self.prefix}/{self.settings['bolt_node']}"
        self.topics = {'clamp_force': f'{self.prefix}/clamp_force',
                       'bolt_twist': f'{self.prefix}/bolt_twist'}
        self.clamp = Series(self.settings['history'])
        self.twist = Series(self.settings['history'])
        self.status = None                   # the bolt's latest DiagnosticStatus as a dict
        self.status_wall = None
        self.status_count = 0
        self.sim_offset_ns = None            # header stamp of simulated time 0
        self.monitors = {}                   # name -> dict, wall time
        # Read by the drain timer only (DrainedGroup: never by the executor, so no wake-up
        # and no Python callback per message).
        drained = DrainedGroup()
        self._samples = [
            (self.create_subscription(WrenchStamped, self.topics['clamp_force'], _unused,
                                      SENSOR_QOS, raw=True, callback_group=drained),
             'clamp_force', self.clamp),
            (self.create_subscription(JointState, self.topics['bolt_twist'], _unused,
                                      SENSOR_QOS, raw=True, callback_group=drained),
             'bolt_twist', self.twist)]
        self.create_timer(DRAIN_PERIOD, self._drain)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                 DIAG_QOS)
        self.bolt = bolt
        self._pause = self.create_client(SetBool, f'{bolt}/pause')
        self._reset = self.create_client(Trigger, f'{bolt}/reset')
        self._set = self.create_client(SetParameters, f'{bolt}/set_parameters')

    # ------------------------------------------------------------------ web server

    def serve(self):
        """Start the web server on ``bind_address``:``port`` and log its address.

        :raises OSError: if the address cannot be bound (the server is not left running).
        """
        s = self.settings
        server = DashboardServer(self, s['bind_address'], s['port'], {
            name: s[name] for name in ('allowed_hosts', 'allowed_origins', 'token')})
        server.start()
        self.server = server
        where = f"namespace '{s['namespace']}'" if s['namespace'] else 'no namespace'
        self.get_logger().info(
            f'dashboard of {self.bolt} ({where}) at {server.url}'
            + ('' if is_loopback(s['bind_address']) else
               f" (listening on {s['bind_address']}: anyone with this URL can control "
               'the bolt)'))

    def destroy_node(self):
        """Close the page connections and the web server, then the node."""
        if self.server is not None:
            self.server.stop()
            self.server = None
        super().destroy_node()

    # ------------------------------------------------------------------ parameters

    @locked
    def check_parameters(self, parameters):
        """The on-set callback: validate a change; nothing is applied here."""
        return BRIDGE.on_set(self.settings, parameters)

    @locked
    def _post_set(self, parameters):
        """Apply an accepted change (rclpy calls this after storing the values)."""
        old = self.settings
        values, changed = BRIDGE.changed_values(old, parameters)
        if changed:
            self.settings = BRIDGE.validate(values)
            self.get_logger().info(change_text(old, values, changed))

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
        now = time.monotonic()
        with self._lock:
            for st in msg.status:
                entry = {'name': st.name, 'level': LEVEL_TEXT.get(st.level, str(st.level)),
                         'message': st.message, 'hardware_id': st.hardware_id,
                         'values': {kv.key: kv.value for kv in st.values}}
                if st.name == self.settings['bolt_node']:
                    entry['values'] = {k: v for k, v in entry['values'].items()
                                       if k in STATUS_KEYS}
                    self.status = entry
                    self.status_wall = now
                    self.status_count += 1
                    try:
                        t = float(entry['values'].get('simulated_time', 'nan'))
                    except ValueError:
                        t = math.nan
                    if math.isfinite(t):
                        self.sim_offset_ns = _ns(msg.header.stamp) - int(round(t * 1e9))
                elif st.name.startswith('bolt_monitor'):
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
            latest = self.clamp.latest
            twist_latest = self.twist.latest
            counts = {'clamp_force': self.clamp.received, 'bolt_twist': self.twist.received,
                      'diagnostics': self.status_count}
            settings = self.settings
        window = settings['window']
        stale = age is None or age > settings['stale_after']
        if status is not None and stale:
            status['level'] = 'STALE'
        for m in monitors:
            if m['age'] > settings['stale_after']:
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
        """Call the bolt's ``~/pause``; returns an rclpy Future or a reason (text)."""
        return self._call(self._pause, SetBool.Request(data=bool(paused)))

    def reset(self):
        """Call the bolt's ``~/reset``."""
        return self._call(self._reset, Trigger.Request())

    def set_parameter(self, name, text):
        """Ask the bolt to set ``name`` (one of :data:`CONTROLLED`) to ``text`` (page input).

        :returns: an rclpy Future of the SetParameters response, or a reason (text) if the
            value cannot even be sent (unknown name, not a number).
        """
        if name not in CONTROLLED:
            return f'{name} cannot be set from the dashboard (only {", ".join(CONTROLLED)})'
        kind = type(PARAMETERS[name].default)
        if kind is float:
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
