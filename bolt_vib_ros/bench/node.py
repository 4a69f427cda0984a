"""What a sensor-QoS subscriber receives from sim_node, and the node's CPU (``bench node``).

    bench node --seconds 10 --rtf 1 2 --repeat 3 --ways ideal node [--json]

Each way (``node``: sim_node; ``ideal``: the machine's floor) runs as a process at 1000 Hz
with one sensor-QoS listener process per topic; per topic the received fraction and largest
arrival gap in a common window, and the node's CPU. ``--topics`` alone: CPU, no subscribers.
"""

import argparse
import json
import os
import pathlib
import signal
import sys
import tempfile
import time

from bolt_vib_ros.bench._proc import (COUNT, NON_NEGATIVE, POSITIVE, BenchError, Session,
                                      cpu_meter, cpu_seconds, loopback_env, number, stamped,
                                      start, stop)

TOPICS = ('clamp_force', 'bolt_twist', 'contact_forces')
#: Every way ``--ways`` takes.
WAYS = ('node', 'ideal')


def serve_ideal(args, rate=1000.0):
    """The ``ideal`` way: no simulation, a thread publishing each sample at its own due time
    (``1 / rate`` wall s apart, whatever ``--rtf``) with sim_node's messages and QoS, so what
    its listeners miss is the machine's floor, nothing of sim_node."""
    import functools
    import threading
    from rclpy.node import Node
    from bolt_vib_ros.core.layouts import SAMPLE
    from bolt_vib_ros.ros import process
    from bolt_vib_ros.ros.wire import SAMPLE_QOS
    from bolt_vib_ros.sim.outputs import NO_EVENTS, Outputs

    class Ideal(Node):
        def __init__(self, context):
            super().__init__('bolt_sim', context=context)
            self.outputs = Outputs(functools.partial(self.create_publisher,
                                                     event_callbacks=NO_EVENTS), SAMPLE_QOS)
            self.stop = threading.Event()
            self.start_ns = self.get_clock().now().nanoseconds
            self.thread = threading.Thread(target=self.release, daemon=True)
            self.get_logger().info('bolt_sim started (ideal publisher)')
            self.thread.start()

        def release(self):
            row = [0.0] * len(SAMPLE)
            t0, k = time.perf_counter(), 0
            while not self.stop.is_set():
                now, due = time.perf_counter(), []
                while t0 + k / rate <= now:
                    row[SAMPLE.t] = k / rate
                    due.append(list(row))
                    k += 1
                if due:
                    self.outputs.publish(due, self.start_ns, 'bolt', 1.0)
                time.sleep(max(0.0, t0 + k / rate - time.perf_counter()))

        def destroy_node(self):
            self.stop.set()
            self.thread.join(timeout=1.0)
            super().destroy_node()

    return process.run(Ideal, args, 'bolt_sim')


def arrival_listener(name, topic, context=None):
    """A node ``name`` subscribed to the output ``topic`` with sensor-data QoS, and the list
    it appends ``(wall s, stamp ns)`` to per message (rclpy already initialised)."""
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from bolt_vib_ros.sim.outputs import CHANNELS
    types = {c.topic: c.msg_type for c in CHANNELS}
    node = rclpy.create_node(name, context=context)
    return node, stamped(node, types[topic], topic, qos_profile_sensor_data)


def listen(topic, seconds, out):
    """Subscribe with sensor-data QoS for ``seconds`` after the first message; write the
    arrivals ``[[wall s, stamp ns], ...]`` as JSON to the file ``out`` (``--listen``)."""
    with Session() as session:
        node, got = arrival_listener(f'bench_listen_{topic}', topic, session.context)
        session.add(node)
        if session.spin_until(lambda: got, 60.0 + seconds, 0.05):
            session.spin_for(seconds, 0.05)
        with open(out + '.part', 'w') as f:     # before the teardown, which can hang
            json.dump(got, f)
        os.replace(out + '.part', out)


def window(arrivals, warmup, seconds):
    """The common window ``(start, end)`` (wall s): from ``warmup`` s after the last listener's
    first message (a subscriber joining stalls the others), ``seconds`` long at most."""
    start = max(a[0][0] for a in arrivals) + warmup
    return start, min(start + seconds, min(a[-1][0] for a in arrivals))


def figures(window, period_ns=1_000_000):
    """Received fraction, largest arrival gap and achieved real-time factor (simulated s
    of the stamps per wall s of their arrivals) of ``[(wall s, stamp ns)]``."""
    if len(window) < 2:
        return dict(received=len(window), expected=0, fraction=0.0, max_gap_ms=float('nan'),
                    achieved_rtf=float('nan'))
    stamps = sorted({s for _, s in window})
    expected = (stamps[-1] - stamps[0]) // period_ns + 1
    walls = [w for w, _ in window]
    return dict(received=len(stamps), expected=int(expected), fraction=len(stamps) / expected,
                max_gap_ms=1e3 * max(b - a for a, b in zip(walls, walls[1:])),
                wall_s=walls[-1] - walls[0],
                achieved_rtf=(stamps[-1] - stamps[0]) * 1e-9 / max(walls[-1] - walls[0], 1e-9))


def measure(way, rtf=1.0, seconds=10.0, warmup=2.0, timeout=90.0, topics=TOPICS,
            params=()):
    """Figures (dict) of the node run one way with a listener per topic; ``params``: more
    ``name:=value`` parameters of sim_node."""
    from bolt_vib_ros.sim.pacer import TICK_PERIOD
    env, listeners, tick = loopback_env(), [], TICK_PERIOD if way == 'node' else None
    params = [a for p in (params if way != 'ideal' else ()) for a in ('-p', p)]
    with tempfile.TemporaryDirectory(prefix='bench_node_') as tmp:
        try:
            node = start(['bolt_vib_ros.bench', 'node', '--serve', way, '--ros-args', '-p',
                          f'real_time_factor:={rtf}', '-p', 'publish_rate:=1000.0', '-p',
                          'status_period:=0.0', *params], os.path.join(tmp, 'node.log'),
                         'bolt_sim started', timeout, env=env)
        except BenchError as exc:
            return dict(error=str(exc))
        try:
            if not topics:                  # the node's CPU without any subscriber
                time.sleep(warmup)
                cores = cpu_meter(node.pid)
                time.sleep(seconds)
                return dict(node_cpu_cores=cores(), window_s=seconds, way=way, rtf=rtf,
                            tick_period_s=tick)
            # Each listener records long enough to cover the others' start-up (up to 5 s).
            paths = [os.path.join(tmp, topic + '.json') for topic in topics]
            listeners = [start(['bolt_vib_ros.bench', 'node', '--listen', topic, '--seconds',
                                str(seconds + warmup + 5.0), '--out', path], env=env,
                               stdout=None, stderr=None) for topic, path in zip(topics, paths)]
            cpu = []                        # (wall s, node cpu s), every 0.1 s
            while any(p.poll() is None and not os.path.exists(path)
                      for p, path in zip(listeners, paths)):
                cpu.append((time.perf_counter(), cpu_seconds(node.pid)))
                time.sleep(0.1)
            if not all(os.path.exists(path) for path in paths):
                return dict(error='a listener exited without its figures')
            arrivals = [json.loads(pathlib.Path(path).read_text()) for path in paths]
        finally:
            for proc in listeners:
                stop(proc, signal.SIGKILL)
            stop(node)
    if not all(arrivals):
        return dict(error='a listener received nothing')
    t0, t1 = window(arrivals, warmup, seconds)
    out = {topic: figures([(w, st) for w, st in a if t0 <= w <= t1])
           for topic, a in zip(topics, arrivals)}
    (w0, c0), (w1, c1) = [min(cpu, key=lambda wc: abs(wc[0] - t)) for t in (t0, t1)]
    return dict(out, node_cpu_cores=(c1 - c0) / max(w1 - w0, 1e-9), window_s=t1 - t0,
                tick_period_s=tick, way=way, rtf=rtf)


def run(seconds=10.0, rtfs=(1.0,), warmup=2.0, repeat=1, topics=TOPICS, ways=('node',),
        params=()):
    """Each way at each factor: ``{'rtf1_node': {...}, 'rtf1_ideal': {...}, ...}``
    (with ``repeat`` > 1 the keys end in ``_1``, ``_2``, ...: the ways alternate)."""
    result = {'loadavg_start': os.getloadavg()}
    for rtf in rtfs:
        for i in range(repeat):
            for way in ways:
                key = f'rtf{rtf:g}_{way}' + (f'_{i + 1}' if repeat > 1 else '')
                result[key] = measure(way, rtf, seconds, warmup, topics=topics,
                                      params=params)
    result['loadavg_end'] = os.getloadavg()
    return result


def report(result):
    """The figures as text lines."""
    runs = {key: r for key, r in result.items() if key.startswith('rtf')}
    topics = [t for t in TOPICS if any(t in r for r in runs.values())]
    lines = [f'sim_node to sensor-QoS subscribers (best effort, keep last 5), publish_rate '
             f'1000 Hz; load average {result["loadavg_start"][0]:.2f} -> '
             f'{result["loadavg_end"][0]:.2f}, {os.cpu_count()} cpus',
             f'{"run":<18}{"tick ms":>8}{"node cpu":>10}{"sim/wall":>10}  ' + '  '.join(
                 f'{t + " recv / max gap ms":>34}' for t in topics)]
    for key, r in runs.items():
        if 'error' in r:
            lines.append(f'{key:<18}{r["error"]}')
            continue
        cells = '  '.join(f'{r[t]["fraction"]:>26.2%} / {r[t]["max_gap_ms"]:5.1f}'
                          for t in topics)
        tick = '-' if r['tick_period_s'] is None else f'{1e3 * r["tick_period_s"]:.0f}'
        achieved = r[topics[0]]['achieved_rtf'] if topics else float('nan')
        lines.append(f'{key:<18}{tick:>8}{r["node_cpu_cores"]:>10.3f}{achieved:>10.3f}  '
                     + cells)
    return lines


def _param(text):
    """``--param``: ``NAME:=VALUE`` (sim_node checks the value when it starts)."""
    name, sep, _ = text.partition(':=')
    if not (sep and name.isidentifier()):
        raise argparse.ArgumentTypeError(f'{text!r} is not NAME:=VALUE')
    return text


def main(argv=None):
    """``bench node``: see the module docstring; bad arguments exit 2."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ['--serve'] and argv[1:2] and argv[1] in WAYS:   # the served process
        from bolt_vib_ros.sim.node import main as serve_node
        return (serve_ideal if argv[1] == 'ideal' else serve_node)([sys.argv[0]] + argv[2:])
    ap = argparse.ArgumentParser(prog='bench node', description=__doc__.split('\n\n')[0])
    ap.add_argument('--listen', choices=TOPICS, help=argparse.SUPPRESS)
    ap.add_argument('--out', help=argparse.SUPPRESS)
    ap.add_argument('--seconds', type=POSITIVE, default=10.0,
                    help='measured window per run, s (> 0)')
    ap.add_argument('--warmup', type=NON_NEGATIVE, default=2.0,
                    help='s dropped after the last listener received its first message')
    ap.add_argument('--rtf', type=number(float, 0.0, 1000.0), nargs='+', default=[1.0],
                    help='real-time factors, each in [0, 1000] (0: as fast as possible)')
    ap.add_argument('--repeat', type=COUNT, default=1,
                    help='runs of each way per factor, alternating, >= 1')
    ap.add_argument('--topics', nargs='*', choices=TOPICS, default=list(TOPICS),
                    help='output topics to listen to, one listener process each (none: '
                    'the node\'s CPU without subscribers)')
    ap.add_argument('--ways', nargs='+', choices=WAYS, default=['node'],
                    help='ways of publishing to compare (ideal: a publisher without '
                    'simulation, each sample at its own time: the floor of the machine)')
    ap.add_argument('--param', action='append', default=[], metavar='NAME:=VALUE',
                    type=_param, help='a ROS parameter of sim_node, e.g. '
                    'release_period:=0.001; repeatable')
    ap.add_argument('--json', action='store_true', help='print the result as JSON')
    args = ap.parse_args(argv)
    if args.listen:
        listen(args.listen, args.seconds, args.out)
        return 0
    result = run(args.seconds, args.rtf, args.warmup, args.repeat, tuple(args.topics),
                 tuple(args.ways), tuple(args.param))
    print(json.dumps(result, indent=1) if args.json else '\n'.join(report(result)))
    return 0
