"""ROS 2 node ``bolt_sim``: the virtual bolt running in (scaled) real time.

Interface reference: ``docs/node.md``. In short, the node integrates the
Basava-Hess single-bolt model (:mod:`bolt_vib_ros.core`) in chunks paced by
the wall clock and publishes, header-stamped in simulated time,

* ``clamp_force`` (geometry_msgs/WrenchStamped, ``wrench.force.z`` = F_c in N),
* ``bolt_twist`` (sensor_msgs/JointState, joint ``bolt_twist``, theta = x / r_p),
* ``contact_forces`` (geometry_msgs/Vector3Stamped: thread, head, base normal force),
* ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) and ``/clock``.

With ``excitation = topic`` it follows ``base_accel`` samples through the
drift-free integrator of :mod:`bolt_vib_ros.base_input`.

Run with ``ros2 run bolt_vib_ros sim_node`` or ``python -m bolt_vib_ros.sim_node``.
"""

import functools
import math
import struct
import sys
import threading
import time

import rclpy
from rclpy.exceptions import (InvalidParameterTypeException,
                              InvalidParameterValueException)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import SetBool, Trigger

from bolt_vib_ros.base_input import ACCEPTED, DROP_REASONS, BaseInput
from bolt_vib_ros.core import integrator as ig
from bolt_vib_ros.core.model import MODE_OPEN, MODE_SLIP, MODE_STICK
from bolt_vib_ros.core.parameters import (
    MODEL_PARAMETER_NAMES, PARAMETER_TABLE, PARAMETERS, BoltParameters, ParameterError)
from bolt_vib_ros.core.simulate import Simulator

#: Default node name.
NODE_NAME = 'bolt_sim'
#: Period in s (wall) of the simulation timer.
TICK_PERIOD = 0.01
#: Target wall time in s of one chunk in as-fast-as-possible mode.
FAST_CHUNK_WALL = 0.015
#: Upper bound in s on the wall time of one chunk (kernel and publishing).
MAX_CHUNK_WALL = 0.02
#: Simulated lag (in wall seconds at the target factor) after which pacing gives up
#: catching up and re-anchors (counted in diagnostics as ``pacing_resyncs``).
MAX_LAG_WALL = 0.5
#: Fraction below the target real-time factor that raises WARN.
RTF_TOLERANCE = 0.05
#: Depth of the best-effort ``base_accel`` subscription (0.25 s at 4 kHz).
INPUT_DEPTH = 1000
#: Simulated seconds of base_accel the node may hold ahead of its simulation;
#: beyond it (the node cannot keep up with its input) the segment restarts at
#: the newest samples, counted in ``input_backlog_resets`` and ``input_discarded``.
MAX_INPUT_BACKLOG = 1.0

MODE_NAMES = {MODE_OPEN: 'open', MODE_STICK: 'stick', MODE_SLIP: 'slip'}
PUBLISH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: Sensor-data QoS (best effort, volatile) with a deeper queue than rclpy's preset 5.
INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=INPUT_DEPTH,
                       reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)

#: Groups of PARAMETER_TABLE rows that are parameters of this node.
NODE_GROUPS = ('model', 'run', 'node')
#: The rows declared as ROS parameters, in table order.
NODE_SPECS = tuple(spec for spec in PARAMETER_TABLE if spec.group in NODE_GROUPS)

_PARAM_TYPES = {bool: Parameter.Type.BOOL, str: Parameter.Type.STRING,
                float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER}


def descriptor_for(spec):
    """ParameterDescriptor of one PARAMETER_TABLE row (unit, range and description)."""
    kind = type(spec.default)
    unit = f' [{spec.unit}]' if spec.unit else ''
    d = ParameterDescriptor(
        name=spec.name, type=_PARAM_TYPES[kind].value,
        description=f'{spec.description}{unit}',
        additional_constraints=f'allowed: {spec.range_text()}'
        + ('' if spec.runtime else '; read-only while the node runs'),
        read_only=not spec.runtime)
    if kind is float and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return d


def _coerce(spec, value):
    """Integers are accepted for floating-point parameters."""
    if type(spec.default) is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _stamp(ns):
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


_HEADER = struct.Struct('<iII')         # stamp.sec, stamp.nanosec, len(frame_id) + 1
_VEC3 = struct.Struct('<3d')
#: Offset of Imu.linear_acceleration after the header (orientation 4, orientation_covariance
#: 9, angular_velocity 3, angular_velocity_covariance 9 doubles).
_IMU_SKIP = 25 * 8
_AXIS_INDEX = {'x': 0, 'y': 1, 'z': 2}


def parse_input(data, msg_type, axis):
    """Stamp (ns) and acceleration (m/s^2) of one serialized base_accel message.

    The subscription takes messages raw (a Python message costs 27 us to build, the raw
    take 3 us; at 10 kHz that is a quarter of a core): the two fields are read straight
    from the little-endian CDR (XCDR1, 8-byte alignment of doubles, or XCDR2, 4-byte),
    anything else goes through ``rclpy.serialization.deserialize_message``.
    """
    enc = data[:4]
    align = 8 if enc == b'\x00\x01\x00\x00' else 4 if enc == b'\x00\x07\x00\x00' else 0
    if align:
        try:
            sec, nanosec, n = _HEADER.unpack_from(data, 4)
            off = 12 + n
            off = (off + align - 1) // align * align
            if msg_type is Imu:
                off += _IMU_SKIP
            vec = _VEC3.unpack_from(data, 4 + off)
            return sec * 1_000_000_000 + nanosec, vec[_AXIS_INDEX[axis]]
        except struct.error:
            pass
    msg = deserialize_message(data, msg_type)
    vec = msg.linear_acceleration if msg_type is Imu else msg.accel.linear
    stamp = msg.header.stamp
    return stamp.sec * 1_000_000_000 + stamp.nanosec, getattr(vec, axis)


def _locked(method):
    """Run a callback under the node's state lock (see ``BoltSimNode._lock``)."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)
    return wrapper


def validate(values):
    """Check a complete parameter set.

    :returns: ``(BoltParameters, dt)``.
    :raises ParameterError: naming the first offending parameter.
    """
    for spec in NODE_SPECS:
        reason = spec.check(values[spec.name])
        if reason is not None:
            raise ParameterError(reason)
    model = BoltParameters(**{n: values[n] for n in MODEL_PARAMETER_NAMES})
    dt = model.check_dt(values['dt'])
    return model, dt


class BoltSimNode(Node):
    """The virtual bolt node (see the module docstring and ``docs/node.md``)."""

    def __init__(self, node_name=NODE_NAME, **kwargs):
        #: Guards the simulator and run state: every callback that reads or changes them
        #: (tick, input, services, diagnostics) and the whole of set_parameters (validation,
        #: store, apply) hold it, so a multi-threaded executor, or set_parameters() from
        #: another thread, cannot interleave with a chunk or with another change.
        #: Re-entrant: set_parameters() calls _on_set and _post_set.
        self._lock = threading.RLock()
        super().__init__(node_name, **kwargs)
        self._coerce_overrides()
        for spec in NODE_SPECS:   # the one declaration loop
            self.declare_parameter(spec.name, _coerce(spec, spec.default), descriptor_for(spec))
        self._values = {s.name: self.get_parameter(s.name).value for s in NODE_SPECS}
        model, dt = validate(self._values)

        # Warm the jitted kernels (compiles, or loads the cache) before any timer exists.
        warm = Simulator(model, dt)
        warm.advance(10, 1)
        warm_input = BaseInput(self._values['input_highpass'])
        for i in range(6):
            warm_input.push(i * 1e-4, 0.0, 0.0)
        warm.advance(10, 1, warm_input.fill(0.0, dt, 10))

        self._sim = Simulator(model, dt)
        #: Header stamp (ns, node clock) of simulated time 0.
        self.start_stamp_ns = self.get_clock().now().nanoseconds
        self._input = None
        self._input_sub = None
        self._decimation = 1
        self._update_decimation()

        # Run state.
        self.paused = False
        self.diverged = False
        self._divergence_logged = False
        self._last_row = None
        self._cycles = 0
        self._last_cycle_mean = float('nan')
        self._samples_published = 0
        self._next_clock = 0.0
        self._step_cost = 1.0e-6       # wall s per step (kernel + publishing), adapted
        self._anchor_wall = time.perf_counter()
        self._anchor_sim = 0.0
        self._pacing_resyncs = 0
        self._input_limited = False
        self._input_state = 'n/a'
        self._input_drops = {reason: 0 for reason in DROP_REASONS.values()}
        self._input_backlog_resets = 0
        self._input_discarded = 0
        self._input_ignored = 0
        self._last_rx_wall = time.perf_counter()
        self._window = None
        self._reset_window()

        self._pub_clamp = self.create_publisher(WrenchStamped, 'clamp_force', PUBLISH_QOS)
        self._pub_twist = self.create_publisher(JointState, 'bolt_twist', PUBLISH_QOS)
        self._pub_contact = self.create_publisher(Vector3Stamped, 'contact_forces', PUBLISH_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', PUBLISH_QOS)
        self._pub_clock = self.create_publisher(Clock, '/clock', PUBLISH_QOS)
        self._input_msg_type = Imu if self._values['input_type'] == 'imu' else AccelStamped
        if self._values['excitation'] == 'topic':
            self._start_input()

        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/pause', self._on_pause)

        self.add_pre_set_parameters_callback(self._pre_set)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._post_set)

        self._tick_timer = self.create_timer(TICK_PERIOD, self._tick)
        self._diag_timer = None
        self._status_timer = None
        self._make_diag_timer()
        self._make_status_timer()
        v = self._values
        rtf = v['real_time_factor']
        self.get_logger().info(
            f"bolt_sim started: excitation {v['excitation']}"
            + (f" ({v['accel_amplitude']:g} m/s^2 at {v['frequency']:g} Hz)"
               if v['excitation'] == 'sine' else
               f" (base_accel {v['input_type']} axis {v['input_axis']}, high-pass "
               f"{v['input_highpass']:g} Hz)")
            + f", preload {v['preload']:g} N, dt {dt:g} s, real_time_factor "
            + (f'{rtf:g}' if rtf > 0 else '0 (as fast as possible)')
            + f", publishing at {1.0 / (self._decimation * dt):g} Hz of simulated time"
            + f", diagnostics at {v['diagnostics_rate']:g} Hz, /clock "
            + (f"at {v['clock_rate']:g} Hz" if v['publish_clock'] else 'off'))

    # ------------------------------------------------------------------ parameters

    def _coerce_overrides(self):
        """Turn integer overrides of floating-point parameters into doubles.

        A params file with ``preload: 40`` would otherwise fail the declaration with a
        type error. rclpy has no public API for overrides, hence the private dict.
        """
        overrides = getattr(self, '_parameter_overrides', None)
        if not overrides:
            return
        for name, param in list(overrides.items()):
            spec = PARAMETERS.get(name)
            if spec is not None and param.type_ == Parameter.Type.INTEGER \
                    and type(spec.default) is float:
                overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(param.value))

    def set_parameters(self, parameter_list):
        """rclpy's set_parameters under the state lock (validate, store, apply as one)."""
        with self._lock:
            return super().set_parameters(parameter_list)

    def set_parameters_atomically(self, parameter_list):
        """rclpy's set_parameters_atomically under the state lock."""
        with self._lock:
            return super().set_parameters_atomically(parameter_list)

    def _pre_set(self, parameters):
        out = []
        for p in parameters:
            spec = PARAMETERS.get(p.name)
            if spec is not None and p.type_ == Parameter.Type.INTEGER \
                    and type(spec.default) is float:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            out.append(p)
        return out

    @_locked
    def _on_set(self, parameters):
        """Validate a change (type, range, model consistency and step stability)."""
        candidate = dict(self._values)
        for p in parameters:
            spec = PARAMETERS.get(p.name)
            if spec is None or spec.group not in NODE_GROUPS:
                continue
            if not spec.runtime:
                return SetParametersResult(
                    successful=False, reason=f'{p.name} is read-only while the node runs')
            value = _coerce(spec, p.value)
            reason = spec.check(value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
            candidate[p.name] = value
        try:
            validate(candidate)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    @_locked
    def _post_set(self, parameters):
        """Apply an accepted change (called by rclpy after the values are stored)."""
        new = dict(self._values)
        for p in parameters:
            if p.name in new:
                new[p.name] = _coerce(PARAMETERS[p.name], p.value)
        changed = {n for n in new if new[n] != self._values[n]}
        if not changed:
            return
        old = self._values
        model, dt = validate(new)
        sim = self._sim
        t = sim.time
        w_old, v_old = self._base_now()
        self._values = new
        if changed & (set(MODEL_PARAMETER_NAMES) | {'dt'}):
            sim.set_params(model, dt)
        if 'excitation' in changed:
            if new['excitation'] == 'topic':
                self._start_input(w_hold=w_old)
            else:
                self._stop_input()
        if self.diverged:
            self._reset_state('parameter change')
        elif 'preload' in changed:
            self._retighten()
        else:
            # Keep the relative state continuous where the base motion jumps (a new
            # amplitude, frequency or excitation source): move the assembly with it.
            w_new, v_new = self._base_now()
            self._shift_assembly(w_new - w_old, v_new - v_old)
        if changed & {'dt', 'publish_rate'}:
            self._update_decimation()
        if 'real_time_factor' in changed:
            self._reanchor()
        if 'input_highpass' in changed and self._input is not None:
            self._input.set_highpass(new['input_highpass'])
        if 'input_timeout' in changed and self._input is not None:
            self._input.max_gap = new['input_timeout']
        if 'diagnostics_rate' in changed:
            self._make_diag_timer()
        if 'status_period' in changed:
            self._make_status_timer()
        if 'clock_rate' in changed or 'publish_clock' in changed:
            self._next_clock = self._clock_after(t)
        self.get_logger().info(
            'parameters changed: ' + ', '.join(f'{n} {old[n]!r} -> {new[n]!r}'
                                               for n in sorted(changed)))

    def _update_decimation(self):
        self._decimation = max(1, int(round(1.0 / (self._values['publish_rate']
                                                   * self._sim.dt))))

    def _make_diag_timer(self):
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
        self._diag_timer = self.create_timer(1.0 / self._values['diagnostics_rate'],
                                             self._publish_diagnostics)

    def _make_status_timer(self):
        if self._status_timer is not None:
            self.destroy_timer(self._status_timer)
            self._status_timer = None
        if self._values['status_period'] > 0:
            self._status_timer = self.create_timer(self._values['status_period'],
                                                   self._log_status)

    # ------------------------------------------------------------------ base and state

    def _base_now(self):
        """Base displacement (m) and velocity (m/s) at the current simulated time."""
        if self._values['excitation'] == 'topic' and self._input is not None:
            return self._input.w, self._input.wd
        w, wd, _ = self._sim.base_motion(self._sim.time)
        return w, wd

    def _shift_assembly(self, dw, dv):
        """Translate bolt and component rigidly by the base jump (dw m, dv m/s).

        The model only depends on relative positions and velocities, so this
        keeps every contact and friction state while the base jumps.
        """
        if dw == 0.0 and dv == 0.0:
            return
        beta = self._sim.params.beta
        sb, cb = math.sin(beta), math.cos(beta)
        s = self._sim.state
        s[0] += dw * sb
        s[1] += dw * cb
        s[2] += dw
        s[3] += dv * sb
        s[4] += dv * cb
        s[5] += dv

    def _retighten(self):
        """Back to the pre-load at the current base position (and velocity for 'base')."""
        w, wd = self._base_now()
        self._sim.retighten(w)
        if self._sim.params.initial_motion == 'base':
            self._shift_assembly(0.0, wd - self._sim.state[5])

    def _reset_state(self, why):
        self._sim.reset()
        self._retighten()
        self.diverged = False
        self._divergence_logged = False
        self._cycles = 0
        self._last_cycle_mean = float('nan')
        self._last_row = None
        self._reset_window()
        self._reanchor()
        self.get_logger().info(
            f'reset ({why}): pre-loaded state P = {self._sim.params.preload:g} N at '
            f't = {self._sim.time:.6f} s')

    def _reanchor(self):
        self._anchor_wall = time.perf_counter()
        self._anchor_sim = self._sim.time

    def _clock_after(self, t):
        rate = self._values['clock_rate']
        return (math.floor(t * rate + 1e-9) + 1) / rate

    # ------------------------------------------------------------------ input

    def _start_input(self, w_hold=0.0):
        self._input = BaseInput(self._values['input_highpass'], self._values['input_timeout'])
        self._input.w_hold = w_hold
        self._last_rx_wall = time.perf_counter()
        self._input_state = 'waiting'
        if self._input_sub is None:
            self._input_sub = self.create_subscription(
                self._input_msg_type, 'base_accel', self._on_input, INPUT_QOS, raw=True)

    def _stop_input(self):
        if self._input_sub is not None:
            self.destroy_subscription(self._input_sub)
        self._input_sub = None
        self._input = None
        self._input_state = 'n/a'

    @_locked
    def _on_input(self, msg):
        self._take_input(msg)
        self._drain_input()

    def _drain_input(self):
        """Take every queued base_accel message at once.

        The executor hands over one message per wait cycle, which is too slow at
        several kHz; this reads the rest of the queue directly.
        """
        sub = self._input_sub
        if sub is None:
            return
        try:
            with sub.handle:
                for _ in range(INPUT_DEPTH):
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
                    if taken is None:
                        break
                    self._take_input(taken[0])
        except Exception:   # pragma: no cover - destroyed subscription
            pass

    def _take_input(self, msg):
        inp = self._input
        if inp is None:
            return
        self._last_rx_wall = time.perf_counter()
        if self.paused or self.diverged:
            self._input_ignored += 1
            return
        stamp_ns, value = parse_input(msg, self._input_msg_type, self._values['input_axis'])
        code = inp.push((stamp_ns - self.start_stamp_ns) * 1e-9, value, self._sim.time)
        if code == ACCEPTED:
            horizon = inp.horizon()
            first = inp.segment_start()
            since = self._sim.time if first is None else max(self._sim.time, first)
            if horizon is not None and horizon - since > MAX_INPUT_BACKLOG:
                self._input_backlog_resets += 1
                self._end_segment()
                self.get_logger().warn(
                    f'base_accel runs more than {MAX_INPUT_BACKLOG:g} s ahead of the '
                    'simulation (the node cannot keep up): buffered samples dropped, '
                    'restarting at the newest input', throttle_duration_sec=5.0)
                return
        if code != ACCEPTED:
            reason = DROP_REASONS[code]
            self._input_drops[reason] += 1
            self._window['input_dropped'] += 1
            self.get_logger().warn(
                f'dropped {reason} base_accel sample (stamp {stamp_ns} ns, value {value!r}); '
                f'dropped so far: {self._input_drops}', throttle_duration_sec=5.0)
            if inp.resync:
                self._end_segment()
                self.get_logger().warn(
                    f'base_accel stamps jumped by more than {max(inp.max_gap, 1.0):g} s: '
                    'holding the base, the next sample starts a new segment',
                    throttle_duration_sec=5.0)
        else:
            self._window['input_samples'] += 1

    def _end_segment(self):
        """End the open input segment: hold the base still."""
        inp = self._input
        w_before, v_before = inp.w, inp.wd
        self._input_discarded += inp.end_segment()
        # The base stops: move the assembly with it (see _shift_assembly).
        self._shift_assembly(inp.w - w_before, -v_before)

    def _input_steps(self, n_steps):
        """Limit a chunk by the input and build its base motion.

        :returns: ``(n_steps, base arrays or None)``; ``n_steps`` 0 means wait.
        """
        inp = self._input
        sim = self._sim
        wall = time.perf_counter()
        silent = wall - self._last_rx_wall > self._values['input_timeout']
        if inp.live and silent:
            self._end_segment()
            self.get_logger().warn(
                f"base_accel silent for more than {self._values['input_timeout']:g} s: "
                'holding the base still', throttle_duration_sec=5.0)
        if inp.live:
            horizon = inp.horizon()
            if horizon is None:
                self._input_state = 'waiting'
                return 0, None
            n_in = int(math.floor((horizon - sim.time) / sim.dt + 1e-6))
            if n_in < n_steps:
                self._window['input_limited'] = True
                n_steps = max(0, n_in - n_in % sim.step_quantum)
            self._input_state = 'live'
            if n_steps == 0:
                return 0, None
            return n_steps, inp.fill(sim.time, sim.dt, n_steps)
        if silent:
            self._input_state = 'stale'
            self._window['stale'] = True
            return n_steps, inp.hold(n_steps)
        self._input_state = 'waiting'
        self._window['input_limited'] = True
        self._reanchor()
        return 0, None

    # ------------------------------------------------------------------ simulation

    @_locked
    def _tick(self):
        """Advance one chunk, paced by the wall clock, and publish its samples."""
        started = time.perf_counter()
        if self._input_sub is not None:
            self._drain_input()
        if self.paused or self.diverged:
            self._window['paused'] = True
            self._reanchor()
            return
        sim = self._sim
        dt = sim.dt
        rtf = self._values['real_time_factor']
        if rtf > 0.0:
            max_steps = int(MAX_CHUNK_WALL / self._step_cost)
            lag = self._anchor_sim + (started - self._anchor_wall) * rtf - sim.time
            if lag > MAX_LAG_WALL * rtf:
                # Too far behind to catch up: re-anchor, and report it unless the lag
                # is only the wait for base_accel samples.
                if not self._input_limited:
                    self._pacing_resyncs += 1
                    self._window['behind'] = True
                self._anchor_wall = started
                self._anchor_sim = sim.time
                lag = min(lag, TICK_PERIOD * rtf)
            n_steps = int(lag / dt)
            if n_steps > max_steps:
                n_steps = max_steps
                self._window['behind'] = True
        else:
            n_steps = max(sim.step_quantum, int(FAST_CHUNK_WALL / self._step_cost))
        # Whole quanta of the hybrid step, so that the stream equals one long run.
        n_steps -= n_steps % sim.step_quantum
        if n_steps <= 0:
            return
        base = None
        if self._input is not None:
            wanted = n_steps
            n_steps, base = self._input_steps(n_steps)
            self._input_limited = n_steps < wanted
            if n_steps <= 0:
                return
        t_before = sim.time
        k0 = time.perf_counter()
        chunk = sim.advance(n_steps, self._decimation, base)
        kernel = time.perf_counter() - k0
        self._window['kernel_wall'] += kernel
        self._window['steps'] += chunk.steps
        if chunk.cycles.shape[0]:
            self._cycles += chunk.cycles.shape[0]
            self._last_cycle_mean = float(chunk.cycles[-1, ig.Y_MEAN_CLAMP])
        if chunk.diverged:
            self._on_divergence(t_before)
            return
        self._publish_samples(chunk.samples)
        self._publish_clock(t_before, sim.time)
        spent = time.perf_counter() - started
        if spent > self._window['chunk_wall_max']:
            self._window['chunk_wall_max'] = spent
        if chunk.steps > 0:
            cost = spent / chunk.steps
            self._step_cost = 0.8 * self._step_cost + 0.2 * cost

    def _on_divergence(self, t_before):
        self.diverged = True
        self._window['diverged'] = True
        if self._input is not None and self._input.live:
            # Input is ignored until recovery; the next sample starts a new segment.
            self._input_discarded += self._input.end_segment()
        if not self._divergence_logged:
            self._divergence_logged = True
            self.get_logger().error(
                f'integration diverged between t = {t_before:.6f} s and '
                f't = {self._sim.time:.6f} s (preload {self._sim.params.preload:g} N, '
                f'accel_amplitude {self._sim.params.accel_amplitude:g} m/s^2, dt '
                f'{self._sim.dt:g} s): publishing stopped; call ~/reset or change a '
                'parameter to recover')

    def _publish_samples(self, samples):
        if samples.shape[0] == 0:
            return
        self._last_row = samples[-1].copy()
        start = self.start_stamp_ns
        frame = self._values['frame_id']
        inv_r = 1.0 / self._sim.params.r_p
        clamp = WrenchStamped()
        clamp.header.frame_id = frame
        twist = JointState()
        twist.header.frame_id = frame
        twist.name = ['bolt_twist']
        contact = Vector3Stamped()
        contact.header.frame_id = frame
        for row in samples.tolist():
            stamp = _stamp(start + int(round(row[ig.S_T] * 1e9)))
            clamp.header.stamp = stamp
            clamp.wrench.force.z = row[ig.S_CLAMP]
            self._pub_clamp.publish(clamp)
            twist.header.stamp = stamp
            twist.position = [row[ig.S_X] * inv_r]
            twist.velocity = [row[ig.S_XD] * inv_r]
            self._pub_twist.publish(twist)
            contact.header.stamp = stamp
            contact.vector.x = row[ig.S_THREAD_N]
            contact.vector.y = row[ig.S_HEAD_N]
            contact.vector.z = row[ig.S_BASE_N]
            self._pub_contact.publish(contact)
        self._samples_published += samples.shape[0]
        self._window['samples'] += samples.shape[0]

    def _publish_clock(self, t_before, t_after):
        if not self._values['publish_clock']:
            return
        rate = self._values['clock_rate']
        if self._next_clock <= t_before - 1.0 / rate:
            self._next_clock = self._clock_after(t_before)
        ticks = []
        while self._next_clock <= t_after + 1e-12 and len(ticks) < 1000:
            ticks.append(self._next_clock)
            self._next_clock += 1.0 / rate
        if len(ticks) >= 1000:
            self._next_clock = self._clock_after(t_after)
        msg = Clock()
        for t in ticks[-100:]:
            msg.clock = _stamp(self.start_stamp_ns + int(round(t * 1e9)))
            self._pub_clock.publish(msg)

    # ------------------------------------------------------------------ services

    @_locked
    def _on_reset(self, request, response):
        self._reset_state('~/reset')
        response.success = True
        response.message = (f'restarted from the pre-loaded state (P = '
                            f'{self._sim.params.preload:g} N) at t = {self._sim.time:.6f} s')
        return response

    @_locked
    def _on_pause(self, request, response):
        self.paused = bool(request.data)
        if not self.paused:
            self._reanchor()
        elif self._input is not None and self._input.live:
            self._input_discarded += self._input.end_segment()
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        self.get_logger().info(f'simulation {response.message} at t = {self._sim.time:.6f} s')
        return response

    # ------------------------------------------------------------------ diagnostics

    def _reset_window(self):
        self._window = {
            'wall': time.perf_counter(), 'sim': self._sim.time,
            'counters': self._sim.counters.copy(), 'steps': 0, 'kernel_wall': 0.0,
            'samples': 0, 'chunk_wall_max': 0.0, 'input_samples': 0, 'input_dropped': 0,
            'input_limited': False,
            'paused': False, 'behind': False, 'stale': False, 'diverged': False,
        }

    def _sim_stamp(self):
        return _stamp(self.start_stamp_ns + int(round(self._sim.time * 1e9)))

    def diagnostics_status(self):
        """Build the DiagnosticStatus of the window since the last report (and restart it)."""
        win = self._window
        now = time.perf_counter()
        wall = max(now - win['wall'], 1e-9)
        sim = self._sim
        k = sim.counters
        k0 = win['counters']
        d = k - k0 if k[ig.K_STEPS] >= k0[ig.K_STEPS] else k.copy()
        steps = int(d[ig.K_STEPS])
        achieved = (sim.time - win['sim']) / wall
        target = self._values['real_time_factor']
        row = self._last_row

        def frac(index):
            return f'{d[index] / steps:.6f}' if steps else 'n/a'

        values = []

        def kv(key, value):
            values.append(KeyValue(key=key, value=str(value)))

        level = DiagnosticStatus.OK
        problems = []
        if self.diverged or win['diverged']:
            level = DiagnosticStatus.ERROR
            problems.append('integration diverged: publishing stopped, call ~/reset')
        separations = int(d[ig.K_SEPARATIONS_THREAD] + d[ig.K_SEPARATIONS_HEAD]
                          + d[ig.K_SEPARATIONS_BASE])
        open_steps = steps and min(d[ig.K_CONTACT_THREAD], d[ig.K_CONTACT_HEAD],
                                   d[ig.K_CONTACT_BASE]) < steps
        if separations or open_steps:
            problems.append('joint separates (contact: thread ' + frac(ig.K_CONTACT_THREAD)
                            + ', head ' + frac(ig.K_CONTACT_HEAD) + ', base '
                            + frac(ig.K_CONTACT_BASE) + ')')
        if self._input is not None and (self._input_state == 'stale' or win['stale']):
            problems.append(f"base_accel stale (> {self._values['input_timeout']:g} s "
                            'silent): base held still')
        if (target > 0 and not (win['paused'] or win['input_limited'] or self.paused)
                and achieved < (1.0 - RTF_TOLERANCE) * target):
            problems.append(f'behind real time: real_time_factor {achieved:.3f} of {target:g}')
        if self.paused:
            problems.append('paused')
        if level != DiagnosticStatus.ERROR and len(problems) > (1 if self.paused else 0):
            level = DiagnosticStatus.WARN
        message = '; '.join(problems) if problems else 'OK'

        kv('simulated_time', f'{sim.time:.6f}')
        kv('cycles', self._cycles)
        kv('clamp_force', f'{row[ig.S_CLAMP]:.6f}' if row is not None else 'n/a')
        kv('twist', f'{row[ig.S_X] / sim.params.r_p:.6e}' if row is not None else 'n/a')
        kv('cycle_mean_clamp_force', f'{self._last_cycle_mean:.6f}')
        kv('thread_mode', MODE_NAMES.get(int(row[ig.S_THREAD_MODE]), '?')
           if row is not None else 'n/a')
        kv('head_mode', MODE_NAMES.get(int(row[ig.S_HEAD_MODE]), '?')
           if row is not None else 'n/a')
        kv('base_contact', ('closed' if row[ig.S_BASE_N] > 0 else 'open')
           if row is not None else 'n/a')
        kv('contact_fraction_thread', frac(ig.K_CONTACT_THREAD))
        kv('contact_fraction_head', frac(ig.K_CONTACT_HEAD))
        kv('contact_fraction_base', frac(ig.K_CONTACT_BASE))
        kv('stick_fraction_thread', frac(ig.K_STICK_THREAD))
        kv('slip_fraction_thread', frac(ig.K_SLIP_THREAD))
        kv('stick_fraction_head', frac(ig.K_STICK_HEAD))
        kv('slip_fraction_head', frac(ig.K_SLIP_HEAD))
        kv('lower_flank_fraction', frac(ig.K_LOWER_FLANK))
        kv('separations_thread', int(d[ig.K_SEPARATIONS_THREAD]))
        kv('separations_head', int(d[ig.K_SEPARATIONS_HEAD]))
        kv('separations_base', int(d[ig.K_SEPARATIONS_BASE]))
        kv('transitions_thread', int(d[ig.K_TRANSITIONS_THREAD]))
        kv('transitions_head', int(d[ig.K_TRANSITIONS_HEAD]))
        kv('separations_total', int(k[ig.K_SEPARATIONS_THREAD] + k[ig.K_SEPARATIONS_HEAD]
                                    + k[ig.K_SEPARATIONS_BASE]))
        kv('transitions_total', int(k[ig.K_TRANSITIONS_THREAD] + k[ig.K_TRANSITIONS_HEAD]))
        kv('real_time_factor', f'{achieved:.4f}')
        kv('real_time_factor_target', f'{target:g}')
        kv('steps_per_second', f'{win["steps"] / wall:.1f}')
        kv('kernel_load', f'{win["kernel_wall"] / wall:.4f}')
        kv('chunk_wall_max', f'{win["chunk_wall_max"]:.4f}')
        kv('pacing_resyncs', self._pacing_resyncs)
        kv('publish_rate', f'{win["samples"] / wall:.1f}')
        kv('samples_published', self._samples_published)
        kv('dt', f'{sim.dt:g}')
        kv('preload', f'{sim.params.preload:g}')
        kv('accel_amplitude', f'{sim.params.accel_amplitude:g}')
        kv('frequency', f'{sim.params.frequency:g}')
        kv('excitation', self._values['excitation'])
        kv('paused', self.paused)
        kv('diverged', self.diverged)
        if self._input is not None:
            inp = self._input
            kv('input_state', self._input_state)
            kv('input_rate', f'{win["input_samples"] / wall:.1f}')
            kv('input_accepted', inp.accepted)
            kv('input_buffered', inp.buffered)
            kv('input_age', f'{now - self._last_rx_wall:.3f}')
            kv('input_offset', f'{inp.offset:.6f}')
            kv('input_segments', inp.segments)
            for reason, count in self._input_drops.items():
                kv('input_dropped_' + reason.replace('-', '_'), count)
            kv('input_discarded', self._input_discarded + self._input_ignored)
            kv('input_backlog_resets', self._input_backlog_resets)
        self._reset_window()
        return DiagnosticStatus(level=level, name=self.get_name(), message=message,
                                hardware_id=f"bolt_vib_ros/{self._values['frame_id']}",
                                values=values)

    @_locked
    def _publish_diagnostics(self):
        msg = DiagnosticArray()
        msg.header.stamp = self._sim_stamp()
        msg.header.frame_id = self._values['frame_id']
        msg.status = [self.diagnostics_status()]
        self._pub_diag.publish(msg)
        self._last_status = msg.status[0]

    @_locked
    def _log_status(self):
        sim = self._sim
        row = self._last_row
        if row is None:
            state = 'no samples yet'
        else:
            state = (f'F_c {row[ig.S_CLAMP]:.3f} N, twist {row[ig.S_X] / sim.params.r_p:+.3e} '
                     f'rad, thread {MODE_NAMES.get(int(row[ig.S_THREAD_MODE]), "?")}, head '
                     f'{MODE_NAMES.get(int(row[ig.S_HEAD_MODE]), "?")}, base '
                     f'{"closed" if row[ig.S_BASE_N] > 0 else "open"}')
        wall = time.perf_counter()
        last = getattr(self, '_status_mark', None)
        self._status_mark = (wall, sim.time)
        rtf = 'n/a' if last is None else f'{(sim.time - last[1]) / max(wall - last[0], 1e-9):.2f}'
        flags = ''.join([' PAUSED' if self.paused else '', ' DIVERGED' if self.diverged else '',
                         f' input {self._input_state}' if self._input is not None else ''])
        self.get_logger().info(f't {sim.time:.3f} s: {state}; RTF {rtf} (target '
                               f"{self._values['real_time_factor']:g}){flags}")


def main(args=None):
    """Entry point of ``sim_node`` (Ctrl-C and SIGTERM exit 0, also mid-callback)."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = BoltSimNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, InvalidParameterTypeException, InvalidParameterValueException) as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(f'invalid parameters: {exc}')
        code = 2
    except Exception:
        # SIGINT / SIGTERM shut the context down from rclpy's signal handler, which runs
        # beside the Python thread: a callback that was publishing at that moment fails
        # with "publisher's context is invalid" (RCLError). That is the shutdown, not a
        # fault; anything raised while the context is still valid is.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
