"""The output topics as a table (one :class:`Channel` per topic) and the ``/clock`` grid: a
tick's samples become serialized messages here, published by the main loop at their wall times.
A new output topic is an entry of :data:`CHANNELS` and a row of docs/node.md's topics."""

from dataclasses import dataclass
import math
import struct
from typing import Callable

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3, Vector3Stamped, Wrench, WrenchStamped
from rclpy.event_handler import PublisherEventCallbacks
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from bolt_vib_ros.core.layouts import SAMPLE
from bolt_vib_ros.ros.wire import NS, PUBLISH_QOS, time_msg

#: No QoS event handlers on the publishers: each is one more entity in every executor wait,
#: and reliable, volatile publishers match every subscriber but a transient-local one.
NO_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)

#: Marker values the templates are built with, found again in the serialized bytes.
_SEC, _NANOSEC = 0x7A5A5A5A, 987654321
_MARKS = tuple(k * 1.2345678901e-300 for k in (1.0, 2.0, 3.0, 4.0))
_STAMP = struct.Struct('<iI')
_DOUBLE = struct.Struct('<d')


@dataclass(frozen=True)
class Channel:
    """One output topic: ``build(*values)`` makes its message (header aside) from the SAMPLE
    ``columns`` (times 1 / r_p where ``scaled``: displacement -> angle); ``doc`` for --help."""

    topic: str
    msg_type: type
    build: Callable
    columns: tuple
    scaled: tuple
    doc: str


#: The sample topics, in publishing order.
CHANNELS = (
    Channel('clamp_force', WrenchStamped,
            lambda f: WrenchStamped(wrench=Wrench(force=Vector3(z=f))),
            (SAMPLE.clamp_force,), (False,), 'wrench.force.z = clamp force F_c in N'),
    Channel('bolt_twist', JointState,
            lambda x, v: JointState(name=['bolt_twist'], position=[x], velocity=[v]),
            (SAMPLE.x, SAMPLE.x_dot), (True, True),
            "joint 'bolt_twist': position theta = x / r_p in rad, velocity in rad/s "
            '(positive = loosening)'),
    Channel('contact_forces', Vector3Stamped,
            lambda x, y, z: Vector3Stamped(vector=Vector3(x=x, y=y, z=z)),
            (SAMPLE.thread_normal_force, SAMPLE.head_normal_force, SAMPLE.base_normal_force),
            (False, False, False), 'normal forces in N: x thread, y head, z component-base'),
)


def _canonical(data, msg):
    """``data`` (CDR of ``msg``) without the padding the middleware puts after a trailing empty
    sequence of doubles (JointState's ``effort``), which a strict reader (rosbags) refuses."""
    from rclpy.serialization import deserialize_message
    fields = msg.get_fields_and_field_types()
    last = list(fields)[-1]
    if (fields[last].startswith('sequence<double') and not len(getattr(msg, last))
            and len(data) % 8 == 4 and deserialize_message(data[:-4], type(msg)) == msg):
        return data[:-4]
    return data


class Encoder:
    """Serialized messages of one channel, written into a template's bytes at the offsets of
    marker values (skips building a Python message, most of a publish)."""

    def __init__(self, channel, frame_id):
        from rclpy.serialization import serialize_message
        marks = _MARKS[:len(channel.columns)]
        msg = channel.build(*marks)
        msg.header.frame_id, msg.header.stamp = frame_id, Time(sec=_SEC, nanosec=_NANOSEC)
        data = _canonical(serialize_message(msg), msg)
        self._buf = bytearray(data)
        self._stamp = self._find(data, _STAMP.pack(_SEC, _NANOSEC))
        self._values = [self._find(data, _DOUBLE.pack(m)) for m in marks]

    @staticmethod
    def _find(data, pattern):
        at = data.find(pattern)
        if at < 0 or data.find(pattern, at + 1) >= 0:
            raise ValueError('marker not found once in the serialized template')
        return at

    def encode(self, sec, nanosec, values):
        """Bytes of the message stamped (sec, nanosec) with these values."""
        buf = self._buf
        _STAMP.pack_into(buf, self._stamp, sec, nanosec)
        for off, v in zip(self._values, values):
            _DOUBLE.pack_into(buf, off, v)
        return bytes(buf)


class Outputs:
    """Publishers of :data:`CHANNELS` and, given ``clock_rate`` (Hz of simulated time), the
    ``/clock`` grid, whose publisher only a bolt that publishes the clock makes."""

    def __init__(self, create_publisher, qos, clock_rate=None):
        self._create = create_publisher
        self._pubs = [create_publisher(c.msg_type, c.topic, qos) for c in CHANNELS]
        self._work = (None, None)   # ((frame_id, inv_r), per-channel publishing work)
        #: ``(samples published since start, simulated time in s of the newest of them)``,
        #: one tuple so that a reader on another thread sees both of one moment.
        self.sent = (0, math.nan)
        self._pub_clock = None
        self.clock_grid = None if clock_rate is None else ClockGrid(clock_rate)

    def enable_clock(self, enabled):
        """Make the ``/clock`` publisher the first time ``enabled`` is true (then kept:
        destroying it could race the main loop's publishing)."""
        if enabled and self._pub_clock is None and self.clock_grid is not None:
            self._pub_clock = self._create(Clock, '/clock', PUBLISH_QOS)

    def messages(self, tick, settings, start_ns, r_p):
        """A :class:`~bolt_vib_ros.sim.run.Tick`'s ``[(simulated times s, items, tag)]`` for
        the main loop (``start_ns``: stamp of simulated time 0; ``r_p``: pitch radius in m)."""
        out = []
        if tick.samples.shape[0]:
            out.append((tick.samples[:, SAMPLE.t], self.encode(
                tick.samples.tolist(), start_ns, settings.frame_id, 1.0 / r_p), 'samples'))
        if settings.publish_clock and self._pub_clock is not None:
            grid = self.clock_grid
            msgs = [Clock(clock=time_msg(grid.stamp_ns(k, start_ns)))
                    for k in grid.ticks(tick.t_before, tick.t_after)]
            out.append((np.full(len(msgs), tick.t_after), msgs, None))
        return out

    def publish_items(self, tag, items):
        """Publish encoded samples (``tag`` 'samples') or Clock messages (``None``)."""
        if tag is None:
            for msg in items:
                self._pub_clock.publish(msg)
        else:
            self.send(items)

    def encode(self, rows, start_ns, frame_id, inv_r):
        """Per SAMPLE row ``(t, [bytes per channel])``, stamped ``start_ns + round(t 1e9)``
        (encoded with the chunk, so a wake-up of the main loop only publishes)."""
        key, work = self._work
        if key != (frame_id, inv_r):            # built once per frame_id and r_p
            work = [(Encoder(c, frame_id).encode,
                     tuple(zip(c.columns, (inv_r if s else 1.0 for s in c.scaled))))
                    for c in CHANNELS]
            self._work = ((frame_id, inv_r), work)
        t_col = SAMPLE.t
        out = []
        for row in rows:
            ns = start_ns + int(round(row[t_col] * 1e9))
            sec, nanosec = divmod(ns, NS)
            out.append((row[t_col], [encode(sec, nanosec, [row[i] * f for i, f in scaled])
                                     for encode, scaled in work]))
        return out

    def send(self, encoded):
        """Publish rows encoded by :meth:`encode`, each on every channel."""
        pubs = [p.publish for p in self._pubs]
        for _, msgs in encoded:
            for publish, data in zip(pubs, msgs):
                publish(data)
        if encoded:
            self.sent = (self.sent[0] + len(encoded), encoded[-1][0])

    def publish(self, rows, start_ns, frame_id, inv_r):
        """:meth:`encode` and :meth:`send` at once."""
        self.send(self.encode(rows, start_ns, frame_id, inv_r))


class ClockGrid:
    """``/clock`` ticks at the multiples k / rate of simulated time (integer arithmetic for a
    whole number of Hz: they never leave the grid)."""

    #: Most ticks published after one chunk (the newest; a subscriber only needs the last).
    MAX_PER_CHUNK = 100

    def __init__(self, rate, t=0.0):
        self.set_rate(rate, t)

    def set_rate(self, rate, t):
        """New rate; the next tick is the first grid point after ``t`` s."""
        self.rate = float(rate)
        self._next = math.floor(t * self.rate + 1e-9) + 1

    def stamp_ns(self, k, start_ns=0):
        """Stamp in ns of tick ``k``."""
        if self.rate.is_integer():
            r = int(self.rate)
            return start_ns + (k * NS + r // 2) // r
        return start_ns + int(round(k * 1e9 / self.rate))

    def ticks(self, t_before, t_after):
        """Indices of the ticks in (t_before - 1 / rate, t_after], the newest
        :attr:`MAX_PER_CHUNK` at most; skips ahead after a jump (pause, time changes)."""
        if self._next < t_before * self.rate - 1.0:
            self.set_rate(self.rate, t_before)
        last = math.floor(t_after * self.rate + 1e-9)
        if last < self._next:
            return range(0)
        first = max(self._next, last - self.MAX_PER_CHUNK + 1)
        self._next = last + 1
        return range(first, last + 1)
