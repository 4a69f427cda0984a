"""What the nodes share on the wire: QoS profiles, stamps, CDR header, bulk intake, diagnostics.
No node: functions take the subscription or bytes they work on."""

import struct

from builtin_interfaces.msg import Time
from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidHandle
from rclpy.qos import QoSProfile, ReliabilityPolicy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

#: Reliable, volatile, keep last 10 (rclpy's defaults): /diagnostics, /clock, the monitor's
#: summary.
PUBLISH_QOS = QoSProfile(depth=10)
#: The sample topics keep 1 s at 1 kHz: a lost sample is resent to reliable subscribers only
#: while still in the history.
SAMPLE_QOS = QoSProfile(depth=1000)

#: Nanoseconds per second, of builtin_interfaces/Time.
NS = 1_000_000_000
_HEADER = struct.Struct('<iII')         # stamp.sec, stamp.nanosec, len(frame_id) + 1
_ALIGN = {b'\x00\x01\x00\x00': 8, b'\x00\x07\x00\x00': 4}   # XCDR1, XCDR2 little-endian


def sensor_qos(depth):
    """Sensor-data QoS (best effort, volatile) with a deeper queue than rclpy's preset 5."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)


def stamp_ns(stamp):
    """The integer ns of a builtin_interfaces/Time."""
    return stamp.sec * NS + stamp.nanosec


def time_msg(ns):
    """The builtin_interfaces/Time of ``ns`` (int)."""
    sec, nanosec = divmod(ns, NS)
    return Time(sec=sec, nanosec=nanosec)


def diagnostic_status(level, name, message, hardware_id, pairs):
    """A ``diagnostic_msgs/DiagnosticStatus``: ``level`` 0-3 (OK, WARN, ERROR, STALE),
    ``pairs`` the key-values ``[(key, text)]`` in order."""
    return DiagnosticStatus(level=bytes([level]), name=name, message=message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=v) for k, v in pairs])


def read_header(data):
    """The std_msgs/Header at the start of a serialized message, read straight from CDR:
    ``(stamp ns, frame_id bytes, offset of the next field aligned for a double, alignment)``;
    ``None`` if not little-endian XCDR1/2, struct.error if too short."""
    align = _ALIGN.get(bytes(data[:4]))
    if align is None:
        return None
    sec, nanosec, n = _HEADER.unpack_from(data, 4)
    off = (12 + n + align - 1) // align * align
    return sec * NS + nanosec, bytes(data[16:15 + n]) if n else b'', 4 + off, align


class DrainedGroup(CallbackGroup):
    """Callback group of subscriptions read in bulk with :func:`drain`, never by the
    executor (left out of its wait set: no wake-up and no callback per message)."""

    def can_execute(self, entity):
        return False

    def beginning_execution(self, entity):
        return False

    def ending_execution(self, entity):
        pass


def drain(sub, take, limit):
    """Hand every message queued on a raw subscription to ``take`` (at most ``limit``; the
    executor takes one per wait cycle). A destroyed subscription ends it quietly."""
    try:
        with sub.handle:
            for _ in range(limit):
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    return
                take(taken[0])
    except InvalidHandle:
        return
