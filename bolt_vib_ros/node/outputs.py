"""The output topics as a table: one :class:`Channel` per topic, and the ``/clock`` grid.

Adding an output topic is adding an entry to :data:`CHANNELS` (its message type, how a
sample row fills it) and a row to the topics table of docs/node.md.
"""

import array
from dataclasses import dataclass
import math
from typing import Callable

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from bolt_vib_ros.core.layouts import SAMPLE

_NS = 1_000_000_000


def _new_twist():
    msg = JointState()
    msg.name = ['bolt_twist']
    msg.position = array.array('d', [0.0])
    msg.velocity = array.array('d', [0.0])
    return msg


def _fill_clamp(msg, row, inv_r):
    msg.wrench.force.z = row[SAMPLE.clamp_force]


def _fill_twist(msg, row, inv_r):
    msg.position[0] = row[SAMPLE.x] * inv_r         # in place: no per-sample list
    msg.velocity[0] = row[SAMPLE.x_dot] * inv_r


def _fill_contact(msg, row, inv_r):
    v = msg.vector
    v.x = row[SAMPLE.thread_normal_force]
    v.y = row[SAMPLE.head_normal_force]
    v.z = row[SAMPLE.base_normal_force]


@dataclass(frozen=True)
class Channel:
    """One output topic: a message per decimated sample.

    :ivar topic: relative topic name.
    :ivar msg_type: message class.
    :ivar new: makes the message that is reused for every sample.
    :ivar fill: ``fill(msg, row, inv_r)`` writes one sample row into it (``inv_r`` = 1 / r_p
        in 1/m).
    :ivar doc: what it carries (units), for ``--help``.
    """

    topic: str
    msg_type: type
    new: Callable
    fill: Callable
    doc: str


#: The sample topics, in publishing order.
CHANNELS = (
    Channel('clamp_force', WrenchStamped, WrenchStamped, _fill_clamp,
            'wrench.force.z = clamp force F_c in N'),
    Channel('bolt_twist', JointState, _new_twist, _fill_twist,
            "joint 'bolt_twist': position theta = x / r_p in rad, velocity in rad/s "
            '(positive = loosening)'),
    Channel('contact_forces', Vector3Stamped, Vector3Stamped, _fill_contact,
            'normal forces in N: x thread, y head, z component-base'),
)


def set_stamp(stamp, ns):
    """Write ``ns`` (int) into a builtin_interfaces/Time in place."""
    stamp.sec = ns // _NS
    stamp.nanosec = ns % _NS


class Outputs:
    """Publishers of :data:`CHANNELS` and the samples -> messages loop.

    :param create_publisher: the node's ``create_publisher``.
    :param qos: QoS profile of every channel.
    """

    def __init__(self, create_publisher, qos, channels=CHANNELS):
        self.channels = channels
        self._pubs = [create_publisher(c.msg_type, c.topic, qos) for c in channels]
        self._msgs = [c.new() for c in channels]
        self.published = 0          # samples since start

    def publish(self, samples, start_ns, frame_id, inv_r):
        """Publish every row of ``samples`` (SAMPLE layout) on every channel.

        :param start_ns: node stamp (ns) of simulated time 0; each message is stamped
            ``start_ns + round(t * 1e9)``.
        """
        if samples.shape[0] == 0:
            return
        work = [(c.fill, m, p.publish) for c, m, p in zip(self.channels, self._msgs,
                                                          self._pubs)]
        for _, m, _ in work:
            m.header.frame_id = frame_id
        t_col = SAMPLE.t
        for row in samples.tolist():
            ns = start_ns + int(round(row[t_col] * 1e9))
            sec, nanosec = ns // _NS, ns % _NS
            for fill, m, publish in work:
                stamp = m.header.stamp
                stamp.sec = sec
                stamp.nanosec = nanosec
                fill(m, row, inv_r)
                publish(m)
        self.published += samples.shape[0]


class ClockGrid:
    """``/clock`` ticks at the multiples k / rate of simulated time, from an integer index.

    Stamps are ``start_ns + round(k * 1e9 / rate)`` in integer arithmetic where the rate is
    a whole number of Hz, so they never leave the grid however long the run (an
    accumulated ``t += 1 / rate`` does).

    :param rate: ticks per simulated second.
    """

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
            return start_ns + (k * _NS + r // 2) // r
        return start_ns + int(round(k * 1e9 / self.rate))

    def ticks(self, t_before, t_after):
        """Indices of the ticks in (t_before - 1 / rate, t_after], the newest at most
        :attr:`MAX_PER_CHUNK`; the grid skips ahead after a jump (pause, time changes)."""
        if self._next < t_before * self.rate - 1.0:
            self._next = math.floor(t_before * self.rate + 1e-9) + 1
        last = math.floor(t_after * self.rate + 1e-9)
        if last < self._next:
            return range(0)
        first = max(self._next, last - self.MAX_PER_CHUNK + 1)
        self._next = last + 1
        return range(first, last + 1)


def clock_messages(grid, t_before, t_after, start_ns):
    """``rosgraph_msgs/Clock`` messages of the ticks of one chunk."""
    out = []
    for k in grid.ticks(t_before, t_after):
        msg = Clock()
        set_stamp(msg.clock, grid.stamp_ns(k, start_ns))
        out.append(msg)
    return out
