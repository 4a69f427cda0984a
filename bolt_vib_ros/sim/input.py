"""``base_accel`` messages -> base motion (w, w', w'') over the steps of a tick: the
integrator, drop counters, silence timeout and input state. No node: the caller passes times
and raw messages, and moves the assembly with the base jumps ``(dw, dv)`` it gets back."""

import math
import struct

from rclpy.serialization import deserialize_message
from geometry_msgs.msg import AccelStamped
from sensor_msgs.msg import Imu

from bolt_vib_ros.core.base_input import (
    ACCEPTED, DROP_REASONS, DROPPED_MALFORMED, MIN_JUMP, BaseInput)
from bolt_vib_ros.ros.wire import read_header, stamp_ns

#: Depth of the best-effort ``base_accel`` subscription (0.25 s at 4 kHz).
INPUT_DEPTH = 1000
#: Simulated seconds of base_accel the node may hold ahead of its simulation; beyond it
#: the segment restarts at the newest samples (``input_backlog_resets``).
MAX_INPUT_BACKLOG = 1.0
#: Message types by ``input_type``.
INPUT_TYPES = {'accel_stamped': AccelStamped, 'imu': Imu}

_VEC3 = struct.Struct('<3d')
#: Offset of Imu.linear_acceleration after the header (orientation 4, orientation_covariance
#: 9, angular_velocity 3, angular_velocity_covariance 9 doubles).
_IMU_SKIP = 25 * 8


class MalformedMessage(ValueError):
    """A base_accel message that is not a valid serialized message of the input type."""


def parse_input(data, msg_type, axis):
    """Stamp (ns) and acceleration (m/s^2) of one serialized base_accel message, read
    straight from little-endian CDR (far cheaper than a Python message, docs/node.md), else
    deserialized; MalformedMessage if it is neither."""
    try:
        header = read_header(data)
        if header is not None:
            stamp, _, off, _ = header
            vec = _VEC3.unpack_from(data, off + (_IMU_SKIP if msg_type is Imu else 0))
            return stamp, vec['xyz'.index(axis)]
    except struct.error:
        pass
    try:
        msg = deserialize_message(data, msg_type)
    except Exception as exc:    # rclpy raises RCLError, TypeError or others by cause
        raise MalformedMessage(f'{len(data)} bytes that are no {msg_type.__name__} '
                               f'({type(exc).__name__}: {exc})') from None
    vec = msg.linear_acceleration if msg_type is Imu else msg.accel.linear
    return stamp_ns(msg.header.stamp), getattr(vec, axis)


class InputFollower(BaseInput):
    """Follows base_accel samples as the node's ``settings`` say (docs/node.md, "How the input
    is followed"), warning through an rclpy ``logger``; the base is held at ``w_hold`` (m)
    until the first sample (``now``: wall time in s)."""

    def __init__(self, settings, logger, now, w_hold=0.0):
        super().__init__(settings.input_highpass, settings.input_timeout)
        self.msg_type = INPUT_TYPES[settings.input_type]
        self.axis = settings.input_axis
        self.w_hold = w_hold
        self.logger = logger
        self.last_rx = now
        #: 'waiting', 'live' or 'stale'.
        self.state = 'waiting'
        #: Dropped samples since start by reason (DROP_REASONS values).
        self.drops = {reason: 0 for reason in DROP_REASONS.values()}
        self.ignored = 0            # received while paused or diverged
        self.discarded = 0          # left unused when a segment ended
        self.backlog_resets = 0
        # Of the diagnostics window (read and cleared by take_window()).
        self.window = dict(samples=0, dropped=0, limited=False, stale=False)

    def update(self, settings):
        """Apply changed ``input_axis``, ``input_timeout`` or ``input_highpass``."""
        self.axis = settings.input_axis
        self.max_gap = settings.input_timeout
        self.set_highpass(settings.input_highpass)

    def take_window(self):
        """The window counters since the last call (and restart them)."""
        out, self.window = self.window, dict(samples=0, dropped=0, limited=False, stale=False)
        return out

    #: Base displacement (m) and velocity (m/s) now.
    base_now = property(lambda self: (self.w, self.wd))

    def end_segment(self):
        """End the open segment (the base held still); return the base jump ``(dw, dv)``
        the assembly is to move with."""
        w_before, v_before = self.w, self.wd
        self.discarded += super().end_segment()
        return self.w - w_before, -v_before

    def take(self, data, start_ns, sim_time, now, blocked=False):
        """Offer one raw message (``start_ns``: stamp of simulated time 0; ``blocked``: ignore
        it); return a base jump ``(dw, dv)`` or ``None``."""
        self.last_rx = now
        if blocked:
            self.ignored += 1
            return None
        try:
            stamp, value = parse_input(data, self.msg_type, self.axis)
        except MalformedMessage as exc:
            return self._dropped(DROPPED_MALFORMED, str(exc))
        code = self.push((stamp - start_ns) * 1e-9, value, sim_time)
        if code != ACCEPTED:
            return self._dropped(code, f'stamp {stamp} ns, value {value!r}')
        self.window['samples'] += 1
        horizon = self.horizon()
        first = self.segment_start()
        since = sim_time if first is None else max(sim_time, first)
        if horizon is not None and horizon - since > MAX_INPUT_BACKLOG:
            self.backlog_resets += 1
            self.logger.warn(
                f'base_accel runs more than {MAX_INPUT_BACKLOG:g} s ahead of the simulation '
                '(the node cannot keep up): buffered samples dropped, restarting at the '
                'newest input', throttle_duration_sec=5.0)
            return self.end_segment()
        return None

    def _dropped(self, code, what):
        reason = DROP_REASONS[code]
        self.drops[reason] += 1
        self.window['dropped'] += 1
        self.logger.warn(f'dropped {reason} base_accel sample ({what}); dropped so far: '
                         f'{self.drops}', throttle_duration_sec=5.0)
        if self.resync:
            self.logger.warn(
                f'base_accel stamps jumped by more than {max(self.max_gap, MIN_JUMP):g} '
                's: holding the base, the next sample starts a new segment',
                throttle_duration_sec=5.0)
            return self.end_segment()
        return None

    def steps(self, n_steps, sim_time, dt, quantum, now):
        """Limit a tick's steps by the input and build its base motion: ``(n_steps, base
        arrays or None, base jump or None)``, ``n_steps`` 0 meaning wait for input."""
        jump = None
        silent = now - self.last_rx > self.max_gap
        if self.live and silent:
            jump = self.end_segment()
            self.logger.warn(f'base_accel silent for more than {self.max_gap:g} s: holding '
                             'the base still', throttle_duration_sec=5.0)
        if self.live:
            horizon = self.horizon()
            if horizon is None:
                self.state = 'waiting'
                return 0, None, jump
            n_in = int(math.floor((horizon - sim_time) / dt + 1e-6))
            if n_in < n_steps:
                self.window['limited'] = True
                n_steps = max(0, n_in - n_in % quantum)
            self.state = 'live'
            return n_steps, self.fill(sim_time, dt, n_steps) if n_steps else None, jump
        if silent:
            self.state = 'stale'
            self.window['stale'] = True
            return n_steps, self.hold(n_steps), jump
        self.state = 'waiting'
        self.window['limited'] = True
        return 0, None, jump
