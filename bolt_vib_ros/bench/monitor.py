"""How fast the loosening monitor flags a loosening bolt, and its CPU (``bench monitor``).

First a loosening bolt and the monitor at its defaults, as fast as possible: the simulated
times of its WARNs and ERROR, and the projected crossing against the recorded one; then the
monitor as a process fed at ``--rate`` Hz: its CPU idle (5 s) and under input.
"""

import argparse
import math
import os
import signal
import sys
import time

from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped

from bolt_vib_ros.bench._proc import POSITIVE, Session, cpu_meter, load, start, stop

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                 reliability=ReliabilityPolicy.RELIABLE)
LEVELS = {getattr(DiagnosticStatus, name): name for name in ('OK', 'WARN', 'ERROR', 'STALE')}


def _seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def flag(timeout=300.0):
    """Run the 20 N, 100 m/s^2 case to ERROR (within ``timeout`` wall s) and print when the
    monitor flagged it."""
    from bolt_vib_ros.monitor.node import BoltMonitorNode
    from bolt_vib_ros.sim.node import BoltSimNode
    with Session() as session:
        ctx = session.context
        sim = session.add(BoltSimNode('bolt_sim', context=ctx, parameter_overrides=[
            Parameter('preload', value=20.0), Parameter('accel_amplitude', value=100.0),
            Parameter('real_time_factor', value=0.0), Parameter('status_period', value=0.0)]))
        session.add(BoltMonitorNode(context=ctx, parameter_overrides=[
            Parameter('reference', value=20.0), Parameter('diagnostics_rate', value=5.0)]))
        probe = session.node('bench_probe')
        statuses, raw = [], []
        t0 = sim.start_stamp_ns * 1e-9
        probe.create_subscription(DiagnosticArray, '/diagnostics', lambda msg: statuses.extend(
            (_seconds(msg.header.stamp) - t0, st) for st in msg.status
            if st.name == '/bolt_monitor: /clamp_force'), QOS)
        probe.create_subscription(WrenchStamped, 'clamp_force', raw.append, QOS, raw=True)
        started = time.monotonic()
        print(f'flag: 20 N at 100 m/s^2, monitor defaults (reference 20 N, WARN -10 % or alarm '
              f'within 60 s, ERROR -30 %), rtf 0; load average {load()}', flush=True)

        def first(level, word=''):
            return next(((t, st) for t, st in statuses if st.level == level
                         and word in st.message), None)
        ok = session.spin_until(lambda: first(DiagnosticStatus.ERROR) is not None, timeout)
        wall = time.monotonic() - started
        if not ok:
            print(f'  no ERROR within {timeout:g} s wall')
            return 1
        warn, loss = first(DiagnosticStatus.WARN), first(DiagnosticStatus.WARN, 'loosening:')
        error = first(DiagnosticStatus.ERROR)
        # The probe takes one message per executor cycle and lags behind: let it catch up.
        sim.set_parameters([Parameter('real_time_factor', value=1.0)])
        stamp_end = t0 + error[0] + 0.2
        session.spin_until(lambda: raw and _seconds(
            deserialize_message(raw[-1], WrenchStamped).header.stamp) > stamp_end, 60.0)
    # The recorded stream: first 0.1 s bin whose mean clamp force is below 14 N.
    bins = {}
    for m in (deserialize_message(d, WrenchStamped) for d in raw):
        bins.setdefault(int((_seconds(m.header.stamp) - t0) // 0.1), []).append(m.wrench.force.z)
    crossing = next(((b + 0.5) * 0.1 for b in sorted(bins) if sum(bins[b]) / len(bins[b]) < 14.0),
                    math.nan)
    tta = float({v.key: v.value for v in warn[1].values}['time_to_alarm_s'])
    print(f'  first WARN   at {warn[0]:6.2f} s simulated: {warn[1].message}')
    if loss is not None:
        print(f'  loss WARN    at {loss[0]:6.2f} s simulated: {loss[1].message}')
    print(f'  first ERROR  at {error[0]:6.2f} s simulated: {error[1].message}')
    print(f'  projected crossing of 14 N at the first WARN: {warn[0] + tta:.2f} s; recorded '
          f'stream crosses at {crossing:.2f} s (error {warn[0] + tta - crossing:+.2f} s)')
    print(f'  {wall:.1f} s wall for {error[0]:.1f} s simulated; load average {load()}')
    return 0


def cpu(rate, seconds, idle_seconds=5.0):
    """Feed a separate monitor process at ``rate`` Hz and print its CPU use."""
    proc = start(['bolt_vib_ros.monitor.node', '--ros-args', '-r', '__node:=bolt_monitor', '-p',
                  'topic:=bench_clamp_force', '-p', 'diagnostics_rate:=1.0', '--log-level',
                  'warn'], stderr=None)
    try:
        with Session() as session:
            node = session.node('monitor_bench')
            pub = node.create_publisher(WrenchStamped, 'bench_clamp_force', QOS)
            last = {}

            def on_diag(msg):
                for st in msg.status:
                    if st.name == '/bolt_monitor: /bench_clamp_force':
                        last.update({v.key: v.value for v in st.values}, level=LEVELS[st.level])
            node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, QOS)
            if not session.spin_until(lambda: pub.get_subscription_count() > 0, 60.0):
                print('cpu: the monitor process did not subscribe within 60 s')
                return 1
            session.spin_for(1.0)                           # start-up done
            idle = cpu_meter(proc.pid)
            session.spin_for(idle_seconds)
            idle = idle()
            msg = WrenchStamped()
            msg.header.frame_id = 'bench'
            sent, stamp0, period = 0, time.time_ns(), 0.01
            batch = max(1, int(round(rate * period)))

            def publish():
                nonlocal sent
                for _ in range(batch):
                    t = sent / rate
                    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
                        stamp0 + int(sent * 1e9 / rate), 1_000_000_000)
                    msg.wrench.force.z = 20.0 - 0.01 * t + 0.05 * math.sin(2 * math.pi * 37 * t)
                    pub.publish(msg)
                    sent += 1
            timer = node.create_timer(period, publish)
            session.spin_for(3.0)                           # warm-up at full rate
            busy, w1, s1 = cpu_meter(proc.pid), time.monotonic(), sent
            session.spin_for(seconds)
            busy, achieved = busy(), (sent - s1) / (time.monotonic() - w1)
            node.destroy_timer(timer)
            session.spin_until(lambda: int(last.get('samples_accepted', 0)) >= sent, 5.0)
            accepted = int(last.get('samples_accepted', 0))
    finally:
        stop(proc, signal.SIGTERM)
    print(f'cpu: monitor process ({sys.executable} -m bolt_vib_ros.monitor.node), '
          f'load average {load()}, {os.cpu_count()} cpus')
    print(f'  idle                 : {100 * idle:5.1f} % of one core over {idle_seconds:g} s')
    print(f'  input {achieved:6.0f} Hz      : {100 * busy:5.1f} % of one core over {seconds:g} s')
    print(f'  samples sent {sent}, accepted {accepted} (lost {sent - accepted}), monitor '
          f"sample_rate_Hz {last.get('sample_rate_Hz', 'n/a')}, level {last.get('level', 'n/a')}")
    return 0


def main(argv=None):
    """``bench monitor``: see the module docstring; bad arguments exit 2."""
    parser = argparse.ArgumentParser(prog='bench monitor', description=__doc__.split('\n')[0])
    parser.add_argument('--rate', type=POSITIVE, default=1000.0,
                        help='input rate in Hz (cpu), > 0')
    parser.add_argument('--seconds', type=POSITIVE, default=20.0,
                        help='wall seconds of the CPU measurement under input, > 0')
    args = parser.parse_args(argv)
    return flag() | cpu(args.rate, args.seconds)
