"""Load and soak runs of sim_node, measured from outside (``bench soak``, ``make soak``).

    bench soak [--quick] [--load-seconds 60 --soak-seconds 600 --input-rate 10000]

Each phase runs the node, an input publisher (``--role publisher``, a sine on ``base_accel``;
none with ``--input-rate 0``) and this process as a reliable deep-queue probe. A PASS/FAIL
line per criterion (exit 1 if one fails): stamps, real-time factor, soak drift and RSS
growth, clean exit on SIGINT; also the CPU of the processes and the node's diagnostics.
"""

import argparse
import math
import os
import pathlib
import signal
import statistics
import subprocess
import time

from bolt_vib_ros.bench._proc import (NON_NEGATIVE, POSITIVE, BenchError, Session, cpu_meter,
                                      folder, load, loopback_env, number, stamped, start, stop)

#: Pass criteria.
RTF_TOLERANCE = 0.02
DRIFT_LIMIT = 1.0e-3
RSS_GROWTH_LIMIT_MB = 5.0


def _rss_mb(pid):
    with open(f'/proc/{pid}/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def run_publisher(rate, seconds, amplitude=750.0, frequency=500.0):
    """Publish a base_accel sine at ``rate`` Hz for ``seconds`` s (until SIGINT/SIGTERM)."""
    from geometry_msgs.msg import AccelStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from bolt_vib_ros.ros.process import StopFlag

    with Session() as session:
        node = session.node('soak_input')
        pub = node.create_publisher(AccelStamped, 'base_accel', QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
        clock, msg, flag, k = node.get_clock(), AccelStamped(), StopFlag(), 0
        t0 = clock.now().nanoseconds
        end = t0 + int(seconds * 1e9)
        msg.header.frame_id = 'base'
        flag.install()
        while not flag.set:             # every 2 ms, the samples due by now
            now = clock.now().nanoseconds
            while (stamp := t0 + int(round(k * 1e9 / rate))) <= min(now, end):
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
                msg.accel.linear.z = -amplitude * math.sin(2.0 * math.pi * frequency * k / rate)
                pub.publish(msg)
                k += 1
            if now > end:
                break
            time.sleep(0.002)
        flag.ignore_further()
        print(f'published {k}', flush=True)
    return 0


def probe(session):
    """Reliable deep-queue subscriptions of the node's outputs, spun by the session's thread:
    ``arrivals[topic]`` lists ``(wall time.time(), stamp ns)``, ``diag`` the node's status."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from bolt_vib_ros.sim.outputs import CHANNELS
    node = session.node('soak_probe')
    qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    arrivals = {c.topic: stamped(node, c.msg_type, c.topic, qos, time.time) for c in CHANNELS}
    diag = []
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diag.append(m.status[0]),
                             qos)
    session.spin_in_thread()
    return arrivals, diag


def stamp_figures(stamps, period_ns):
    """Lost, duplicated and out-of-order samples of one stream of header stamps."""
    gaps = [b - a for a, b in zip(stamps, stamps[1:]) if b - a != period_ns]
    return {'received': len(stamps),
            'lost': sum(d // period_ns - 1 for d in gaps if d > 0 and d % period_ns == 0),
            'duplicated': gaps.count(0), 'out_of_order': sum(d < 0 for d in gaps),
            'irregular': sum(d > 0 and d % period_ns != 0 for d in gaps)}


def run_phase(name, seconds, input_rate, warmup, log_dir, publish_rate=1000.0):
    """Run one phase (node, input publisher, probe) and return its figures (dict)."""
    loopback_env()
    node_log = os.path.join(log_dir, f'soak_{name}_node.log')
    params = ['-p', f'publish_rate:={float(publish_rate)}', '-p', 'real_time_factor:=1.0',
              '-p', 'status_period:=0.0', '-p', 'diagnostics_rate:=1.0']
    if input_rate > 0:
        params += ['-p', 'excitation:=topic']
    rss, meters, publisher = [], {}, None      # rss: the node's in MB, every second
    result = {'phase': name, 'seconds': seconds, 'input_rate': input_rate,
              'publish_rate': publish_rate}
    with Session() as session:
        arrivals, diag = probe(session)
        node = start(['bolt_vib_ros.sim.node', '--ros-args'] + params, node_log)
        try:
            deadline = time.monotonic() + 120.0
            while not diag and time.monotonic() < deadline and node.poll() is None:
                time.sleep(0.1)
            if not diag:
                raise BenchError(f'node did not come up, see {node_log}')
            if input_rate > 0:
                publisher = start(['bolt_vib_ros.bench', 'soak', '--role', 'publisher',
                                   '--input-rate', str(input_rate), '--seconds',
                                   str(seconds + warmup + 5.0)],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            t_start = time.monotonic()
            while time.monotonic() - t_start < seconds + warmup:
                time.sleep(1.0)
                rss.append(_rss_mb(node.pid))
                if not meters and time.monotonic() - t_start >= warmup:
                    rss_start = rss[-1]
                    meters = dict(node_cpu=cpu_meter(node.pid), probe_cpu=cpu_meter())
                    if publisher is not None:
                        meters['publisher_cpu'] = cpu_meter(publisher.pid)
                if node.poll() is not None:
                    raise BenchError(f'node exited early ({node.returncode}), see {node_log}')
            result.update({key: meter() for key, meter in meters.items()})
            if publisher is not None:
                publisher.send_signal(signal.SIGINT)
                out, _ = publisher.communicate(timeout=10.0)
                result['input_published'] = (int(out.split('published')[-1].split()[0])
                                             if 'published' in out else None)
            time.sleep(0.2)
            last = diag[-1]
            result['diagnostics'] = {kv.key: kv.value for kv in last.values}
            result['diagnostics_level'] = ord(last.level)      # a byte field: bytes
            t_sig = time.monotonic()
            result.update(node_exit=stop(node), node_exit_seconds=time.monotonic() - t_sig)
            time.sleep(1.0)              # let the probe drain its queues
        finally:
            for proc in (publisher, node):
                if proc is not None:
                    stop(proc, signal.SIGKILL)
    result.update(rss_first=rss[0], rss_start=rss_start, rss_end=rss[-1], rss_max=max(rss),
                  rss_growth=rss[-1] - rss_start,
                  node_traceback='Traceback' in pathlib.Path(node_log).read_text(errors='replace'))

    period = int(round(1e9 / publish_rate))
    result['streams'] = {t: stamp_figures([s for _, s in a], period)
                         for t, a in arrivals.items()}
    arrival = arrivals['clamp_force']
    window = [a for a in arrival if a[0] >= arrival[0][0] + warmup]
    if len(window) < 2:
        raise BenchError(f'too few clamp_force samples after the warm-up, see {node_log}')
    wall = window[-1][0] - window[0][0]
    late0 = statistics.median(a[0] - a[1] * 1e-9 for a in window if a[0] < window[0][0] + 5.0)
    late1 = statistics.median(a[0] - a[1] * 1e-9 for a in window if a[0] > window[-1][0] - 5.0)
    result.update(rtf=(window[-1][1] - window[0][1]) * 1e-9 / wall, measured_wall=wall,
                  lateness_start=late0, lateness_end=late1, drift=(late1 - late0) / wall)
    return result


def report(r, soak):
    """Print the figures of a phase, a PASS/FAIL line per criterion; whether all passed."""
    lines = [f"== {r['phase']}: {r['measured_wall']:.1f} s measured (after warm-up), input "
             + (f"{r['input_rate']:g} Hz on base_accel" if r['input_rate'] else 'sine (internal)')
             + f", output {r['publish_rate']:g} Hz"]
    for topic, f in r['streams'].items():
        lines.append(f"  {topic:15s} received {f['received']:7d}  lost {f['lost']}  "
                     f"duplicated {f['duplicated']}  out-of-order {f['out_of_order']}  "
                     f"irregular {f['irregular']}")

    def check(label, passed):
        lines.append(f"  {'PASS' if passed else 'FAIL'}  {label}")
    bad = sum(f['lost'] + f['duplicated'] + f['out_of_order'] + f['irregular']
              for f in r['streams'].values())
    check(f'no lost/duplicated samples (consecutive stamps exactly '
          f"{1e3 / r['publish_rate']:g} ms apart): {bad} bad gaps", bad == 0)
    check(f"achieved real-time factor {r['rtf']:.4f} (1.00 +- {RTF_TOLERANCE:.0%})",
          abs(r['rtf'] - 1.0) <= RTF_TOLERANCE)
    drift_label = (f"pacing drift {r['drift'] * 100:+.4f} % (lateness "
                   f"{r['lateness_start'] * 1e3:.1f} -> {r['lateness_end'] * 1e3:.1f} ms)")
    growth_label = (f"node RSS {r['rss_first']:.1f} MB at start, {r['rss_start']:.1f} MB after "
                    f"warm-up, {r['rss_end']:.1f} MB at end (max {r['rss_max']:.1f}): growth "
                    f"{r['rss_growth']:+.2f} MB")
    if soak:
        check(drift_label + f' (< {DRIFT_LIMIT:.1%})', abs(r['drift']) < DRIFT_LIMIT)
        check(growth_label + f' (< {RSS_GROWTH_LIMIT_MB:g} MB)',
              r['rss_growth'] < RSS_GROWTH_LIMIT_MB)
    else:
        lines += ['  ' + drift_label, '  ' + growth_label]
    lines.append(f"  CPU (cores): node {r['node_cpu']:.2f}" + (
        f", input publisher {r['publisher_cpu']:.2f}" if 'publisher_cpu' in r else '')
        + f", probe {r['probe_cpu']:.2f}")
    d = r['diagnostics']
    drops = {k[len('input_dropped_'):]: v for k, v in d.items() if k.startswith('input_dropped_')}
    lines.append(f"  node diagnostics: level {r['diagnostics_level']}, real_time_factor "
                 f"{d.get('real_time_factor')}, pacing_resyncs {d.get('pacing_resyncs')}, "
                 f"diverged {d.get('diverged')}"
                 + (f", input_accepted {d.get('input_accepted')} of {r.get('input_published')}"
                    f" published, dropped {drops}" if r['input_rate'] else ''))
    check(f"node exit on SIGINT: code {r['node_exit']} after {r['node_exit_seconds']:.2f} s, "
          f"traceback {r['node_traceback']}",
          r['node_exit'] == 0 and r['node_exit_seconds'] < 2.0 and not r['node_traceback'])
    print('\n'.join(lines), flush=True)
    return not any(line.startswith('  FAIL') for line in lines)


def main(argv=None):
    """``bench soak``: see the module docstring; exit 0 PASS, 1 FAIL, 2 bad arguments."""
    ap = argparse.ArgumentParser(prog='bench soak', description=__doc__.split('\n\n')[0])
    ap.add_argument('--load-seconds', type=NON_NEGATIVE, default=60.0,
                    help='length of the load phase, s (>= 0; 0 skips it)')
    ap.add_argument('--soak-seconds', type=NON_NEGATIVE, default=600.0,
                    help='length of the soak phase, s (>= 0; 0 skips it)')
    ap.add_argument('--input-rate', type=number(float, 0.0, 100000.0), default=10000.0,
                    help='base_accel rate in Hz, in [0, 100000]; 0 runs the internal sine')
    ap.add_argument('--warmup', type=NON_NEGATIVE, default=5.0,
                    help='s excluded from the start of each phase (>= 0)')
    ap.add_argument('--quick', action='store_true', help='10 s load run, no soak')
    ap.add_argument('--log-dir', type=folder, default='/tmp',
                    help='folder of the node logs (created if missing)')
    ap.add_argument('--role', choices=('probe', 'publisher'), default='probe',
                    help=argparse.SUPPRESS)
    ap.add_argument('--seconds', type=POSITIVE, default=60.0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role == 'publisher':
        return run_publisher(args.input_rate, args.seconds)
    if args.quick:
        args.load_seconds, args.soak_seconds = 10.0, 0.0
    for option, value in (('--load-seconds', args.load_seconds),
                          ('--soak-seconds', args.soak_seconds)):
        if 0 < value < 2:
            ap.error(f'{option} must be 0 (skip) or >= 2 s, got {value:g}')
    if not (args.load_seconds or args.soak_seconds):
        ap.error('--load-seconds and --soak-seconds are both 0: nothing to run')
    print(f"soak: ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}, discovery "
          f"{os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}, {os.cpu_count()} cores, load "
          f'{load()}', flush=True)
    ok = True
    for phase, seconds, warmup in (('load', args.load_seconds, args.warmup),
                                   ('soak', args.soak_seconds, max(args.warmup, 30.0))):
        if seconds > 0:
            r = run_phase(phase, seconds, args.input_rate, warmup, args.log_dir)
            ok = report(r, soak=phase == 'soak') and ok
    print('soak: ' + ('PASS' if ok else 'FAIL'), flush=True)
    return 0 if ok else 1
