"""MCAP files in the rosbag2 layout: the bolt's topics, live or from a core sample array.

What ``ros2 bag record -s mcap`` writes (profile ``ros2``, ``ros2msg`` schemas, CDR, log and
publish times in ns), so ``ros2 bag info``, Foxglove and PlotJuggler open it: messages as they
came from DDS (:class:`McapRos2Writer`, ``record``) or a core sample array as the node's
messages (:func:`write_samples`), so an offline run scrubs like a live one. No rclpy: schemas
and CDR from ``rosbags``, the container from ``mcap``.
"""

import functools

import numpy as np
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType, Writer

from bolt_vib_ros.core.layouts import SAMPLE

#: Message type of each topic the bolt publishes (relative names as the node uses them).
TOPIC_TYPES = {
    'clamp_force': 'geometry_msgs/msg/WrenchStamped',
    'bolt_twist': 'sensor_msgs/msg/JointState',
    'contact_forces': 'geometry_msgs/msg/Vector3Stamped',
    'base_accel': 'geometry_msgs/msg/AccelStamped',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
}

#: QoS the bolt's publishers offer (reliable, volatile, keep last 10), in rosbag2's
#: ``offered_qos_profiles`` channel metadata form (Jazzy).
OFFERED_QOS = ('- history: keep_last\n  depth: 10\n  reliability: reliable\n'
               '  durability: volatile\n  deadline:\n    sec: 2147483647\n'
               '    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n'
               '    nsec: 4294967295\n  liveliness: automatic\n'
               '  liveliness_lease_duration:\n    sec: 2147483647\n'
               '    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n')


@functools.cache
def typestore():
    """The rosbags ROS 2 Jazzy type store (loaded once)."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def resolve(topic, namespace=''):
    """Fully qualified name of a (relative or absolute) topic under ``namespace``."""
    if topic.startswith('/'):
        return topic
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return f'{ns}/{topic}'


class McapRos2Writer:
    """An MCAP file in the rosbag2 layout at ``path`` (overwritten); ``compression``: ``'zstd'``
    (rosbag2's default), ``'lz4'`` or ``'none'``; each chunk of 1 MB is written at once."""

    def __init__(self, path, compression='zstd'):
        self._stream = open(path, 'wb')
        self._writer = Writer(self._stream, chunk_size=1024 * 1024,
                              compression=CompressionType[compression.upper()])
        self._writer.start(profile=Profile.ROS2, library='bolt_vib_ros (mcap)')
        self._schemas, self._channels = {}, {}
        #: Messages written per topic (the last one's sequence number).
        self.counts = {}

    def add_topic(self, topic, typename):
        """Register ``topic`` (fully qualified, once) of ROS type ``typename`` (pkg/msg/Name)."""
        if typename not in self._schemas:
            text, _ = typestore().generate_msgdef(typename, ros_version=2)
            self._schemas[typename] = self._writer.register_schema(
                typename, SchemaEncoding.ROS2, text.encode())
        self._channels[topic] = self._writer.register_channel(
            topic, MessageEncoding.CDR, self._schemas[typename],
            {'offered_qos_profiles': OFFERED_QOS})
        self.counts[topic] = 0

    def write_raw(self, topic, data, log_time, publish_time):
        """Append one CDR-serialized message of a registered topic (receive and send times, ns)."""
        self.counts[topic] += 1
        self._writer.add_message(self._channels[topic], log_time=int(log_time), data=data,
                                 publish_time=int(publish_time), sequence=self.counts[topic])

    def close(self):
        """Write the summary and close the file."""
        try:
            self._writer.finish()
        finally:
            self._stream.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ---------------------------------------------------------------------- core samples

def _header(ts, ns, frame_id):
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    stamp = ts.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)
    return ts.types['std_msgs/msg/Header'](stamp=stamp, frame_id=frame_id)


def _vector(ts, x=0.0, y=0.0, z=0.0):
    return ts.types['geometry_msgs/msg/Vector3'](x=float(x), y=float(y), z=float(z))


def _clamp_force(ts, header, row, params):
    wrench = ts.types['geometry_msgs/msg/Wrench'](
        force=_vector(ts, z=row[SAMPLE.clamp_force]), torque=_vector(ts))
    return ts.types['geometry_msgs/msg/WrenchStamped'](header=header, wrench=wrench)


def _bolt_twist(ts, header, row, params):
    return ts.types['sensor_msgs/msg/JointState'](
        header=header, name=['bolt_twist'],
        position=np.array([row[SAMPLE.x] / params.r_p]),
        velocity=np.array([row[SAMPLE.x_dot] / params.r_p]),
        effort=np.array([], dtype=np.float64))


def _contact_forces(ts, header, row, params):
    return ts.types['geometry_msgs/msg/Vector3Stamped'](
        header=header, vector=_vector(ts, row[SAMPLE.thread_normal_force],
                                      row[SAMPLE.head_normal_force],
                                      row[SAMPLE.base_normal_force]))


#: How one SAMPLE row becomes the node's messages (as sim_node fills them; the fields:
#: docs/recording.md): topic -> builder ``(typestore, header, row, params) -> message``.
SAMPLE_MESSAGES = {'clamp_force': _clamp_force, 'bolt_twist': _bolt_twist,
                   'contact_forces': _contact_forces}


def write_samples(path, samples, params, namespace='', start_ns=0):
    """Write ``samples`` (``(n, len(SAMPLE))``, time strictly increasing) of a run with
    ``params`` to ``path`` as the node's topics (frame 'bolt') under ``namespace``, simulated
    time 0 stamped ``start_ns``; ``{topic: messages written}``, ValueError for a bad array."""
    samples = np.asarray(samples, dtype=np.float64)
    if samples.ndim != 2 or samples.shape[1] < len(SAMPLE):
        raise ValueError(f'samples must have shape (n, {len(SAMPLE)}) in the SAMPLE layout, '
                         f'got {samples.shape}')
    if not np.all(np.diff(samples[:, SAMPLE.t]) > 0.0):
        raise ValueError('samples: simulated time (column t) must be strictly increasing')
    ts = typestore()
    with McapRos2Writer(path) as out:
        topics = [(resolve(t, namespace), TOPIC_TYPES[t], build)
                  for t, build in SAMPLE_MESSAGES.items()]
        for name, typename, _ in topics:
            out.add_topic(name, typename)
        for row in samples:
            ns = int(start_ns) + int(round(row[SAMPLE.t] * 1e9))
            header = _header(ts, ns, 'bolt')
            for name, typename, build in topics:
                msg = build(ts, header, row, params)
                out.write_raw(name, ts.serialize_cdr(msg, typename), ns, ns)
        return dict(out.counts)
