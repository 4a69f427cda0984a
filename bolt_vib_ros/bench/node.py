"""What a sensor-QoS subscriber receives from sim_node, and the node's CPU, old way vs new.

    python -m bolt_vib_ros.bench.node                 # both ways, 10 s each
    python -m bolt_vib_ros.bench.node --seconds 20 --rtf 1 2 --json
    python -m bolt_vib_ros.bench.node --seconds 10 --rtf 1 --repeat 3    # interleaved
    python -m bolt_vib_ros.bench.node --ways ideal spread burst --repeat 2

For each way of publishing the node runs as its own process (``python -m
bolt_vib_ros.bench.node --serve``) at ``publish_rate`` 1000 Hz, and one listener process
per output topic (``--listen``) subscribes with ``rclpy.qos.qos_profile_sensor_data``
(best effort, keep last 5: what ``ros2 topic echo`` / ``hz`` and most plotters use). Per
topic it prints the received fraction (unique stamps received / stamps the node published
in the window, from the first to the last received stamp at 1 ms spacing) and the largest
gap between arrivals (wall ms); and the node's CPU over the window in cores (utime + stime
of its process). The window is common to the three listeners: it starts ``--warmup`` s
after the last of them received its first message (a subscriber joining stalls the
others' stream, see :func:`window`).

* ``burst``: the old way, each 10 ms executor timer tick publishing its 10 samples per
  topic at once (``BoltSimNode(spread=False)``);
* ``spread``: the node's default, 5 ms ticks run by the release thread, which publishes
  each sample at its own wall time (:mod:`bolt_vib_ros.sim.loop`);
* ``ideal`` (``--ways ideal spread burst``): no simulation, a thread publishing each
  sample at its own time, 1 ms apart (:func:`serve_ideal`): what its listeners miss and
  their largest gaps are this machine's floor, whatever the node does.

``--topics clamp_force`` listens to one topic only; ``--topics`` alone starts no listener
and measures the node's CPU without subscribers.

The ways run in the same invocation, one after the other (``--repeat``: alternating), on
the same machine state. Figures
are wall-clock measurements: on a loaded machine they are noisy (the listeners and the node
share the cores); the load average is printed with them.
"""

import argparse
import functools
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

TOPICS = ('clamp_force', 'bolt_twist', 'contact_forces')
WAYS = ('burst', 'spread')
#: Every way ``--ways`` takes: also ``ideal``, the floor of this machine.
ALL_WAYS = WAYS + ('ideal',)


def _env():
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 101 + 1))
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env['PYTHONPATH'] = repo + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH')
                                else '')
    return env


def _cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def serve(way, args):
    """Run sim_node publishing one way (the ``--serve`` role)."""
    from bolt_vib_ros.sim import node as sim_node
    if way == 'ideal':
        return serve_ideal(args)
    for name, value in _constants(os.environ.get('BENCH_NODE_CONSTANTS', '')):
        module, attr = name.split('.')
        setattr(_CONSTANT_MODULES[module](), attr, value)
    return sim_node.main(args, node_factory=sim_node.BoltSimNode)


def _sim_node():
    from bolt_vib_ros.sim import node as sim_node
    return sim_node


def _releaser():
    from bolt_vib_ros.sim import loop as releaser
    return releaser


#: Modules whose numeric constants ``--constant`` may set in the serving node.
_CONSTANT_MODULES = {'sim_node': _sim_node, 'releaser': _releaser}


def _constants(text):
    """``[(module.NAME, value)]`` of ``'sim_node.TICK_PERIOD=0.01;releaser.MAX_BATCH=4'``,
    each value of the constant's own type (int or float).

    :raises ValueError: for an unknown module or constant, or a value that is no number
        of that type.
    """
    out = []
    for item in filter(None, text.split(';')):
        name, _, value = item.partition('=')
        module, _, attr = name.partition('.')
        if name == 'releaser.GRANULARITY':
            raise ValueError(f'--constant {item!r}: the release period is the node\'s '
                             f'parameter: --param release_period:={value}')
        current = (getattr(_CONSTANT_MODULES[module](), attr or '-', None)
                   if module in _CONSTANT_MODULES else None)
        if type(current) not in (int, float):
            raise ValueError(f'--constant {item!r}: not a numeric constant of '
                             f'{sorted(_CONSTANT_MODULES)} (e.g. releaser.MAX_BATCH=4)')
        try:
            out.append((name, type(current)(value)))
        except ValueError:
            raise ValueError(f'--constant {item!r}: {value!r} is not a number of type '
                             f'{type(current).__name__}') from None
    return out


def _tick_period(way):
    """The way's tick period in s (``None``: no ticks), ``--constant`` included."""
    from bolt_vib_ros.sim.pacer import TICK_PERIOD
    if way == 'spread':
        return dict(_constants(os.environ.get('BENCH_NODE_CONSTANTS', ''))).get(
            'sim_node.TICK_PERIOD', TICK_PERIOD)
    return 0.01 if way == 'burst' else None     # the burst way is gone from the node


def serve_ideal(args, rate=1000.0):
    """The best a Python publisher can do here (the ``ideal`` way): no simulation, a thread
    that sleeps until each sample's own due time (``1 / rate`` apart) and publishes it on
    the three topics, the same serialized messages and QoS as sim_node. What its listeners
    miss, and their largest gaps, are the machine's floor for this measurement: the
    listener processes' and the publisher's scheduling, nothing of sim_node. It publishes
    at 1000 samples per wall second whatever ``--rtf`` says."""
    import threading
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from bolt_vib_ros.core.layouts import SAMPLE
    from bolt_vib_ros.sim.outputs import Outputs
    from bolt_vib_ros.sim.outputs import NO_EVENTS
    from bolt_vib_ros.ros.wire import SAMPLE_QOS
    rclpy.init(args=args)
    node = rclpy.create_node('bolt_sim')
    outputs = Outputs(functools.partial(node.create_publisher, event_callbacks=NO_EVENTS),
                      SAMPLE_QOS)
    stop = threading.Event()
    start_ns = node.get_clock().now().nanoseconds

    def release():
        row = [0.0] * len(SAMPLE)
        t0, k = time.perf_counter(), 0
        while not stop.is_set():
            now = time.perf_counter()
            due = []
            while t0 + k / rate <= now:
                row[SAMPLE.t] = k / rate
                due.append(list(row))
                k += 1
            if due:
                outputs.publish(due, start_ns, 'bolt', 1.0)
            time.sleep(max(0.0, t0 + k / rate - time.perf_counter()))

    thread = threading.Thread(target=release, daemon=True)
    node.get_logger().info('bolt_sim started (ideal publisher)')
    thread.start()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass                                # SIGINT from measure(): stop
    finally:
        stop.set()
        thread.join(timeout=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def arrival_listener(name, topic):
    """A node ``name`` subscribed to the output ``topic`` with sensor-data QoS, and the list
    it appends ``(wall s, stamp ns)`` to per message (rclpy already initialised)."""
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from bolt_vib_ros.sim.outputs import CHANNELS
    types = {c.topic: c.msg_type for c in CHANNELS}
    node = rclpy.create_node(name)
    got = []
    node.create_subscription(types[topic], topic, lambda m: got.append(
        (time.perf_counter(), m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)),
        qos_profile_sensor_data)
    return node, got


def listen(topic, seconds, out):
    """Subscribe with sensor-data QoS for ``seconds`` after the first message; write the
    arrivals ``[[wall s, stamp ns], ...]`` as JSON to the file ``out`` (``--listen``)."""
    import rclpy
    rclpy.init()
    node, got = arrival_listener(f'bench_listen_{topic}', topic)
    deadline = None
    started = time.perf_counter()
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.perf_counter()
        if deadline is None and got:
            deadline = now + seconds
        if deadline is not None and now > deadline:
            break
        if now - started > 60.0 + seconds:
            break
    with open(out + '.part', 'w') as f:     # before the teardown (which once hung)
        json.dump(got, f)
    os.replace(out + '.part', out)
    node.destroy_node()
    rclpy.try_shutdown()


def window(arrivals, warmup, seconds):
    """The common measuring window ``(start, end)`` (wall s) of several listeners: from
    ``warmup`` s after the last of them received its first message, ``seconds`` long (cut
    to the earliest last arrival). A subscriber joining stalls the node's publishing to
    the others (a 0.34 s tick in a trace, ``scripts/release_trace.py``), so no window
    starts before every listener is there."""
    start = max(a[0][0] for a in arrivals) + warmup
    return start, min(start + seconds, min(a[-1][0] for a in arrivals))


def figures(window, period_ns=1_000_000):
    """Received fraction and largest arrival gap of ``[(wall s, stamp ns)]``."""
    if len(window) < 2:
        return dict(received=len(window), expected=0, fraction=0.0, max_gap_ms=float('nan'))
    stamps = sorted({s for _, s in window})
    expected = (stamps[-1] - stamps[0]) // period_ns + 1
    walls = [w for w, _ in window]
    gaps = [b - a for a, b in zip(walls, walls[1:])]
    return dict(received=len(stamps), expected=int(expected),
                fraction=len(stamps) / expected, max_gap_ms=1e3 * max(gaps),
                wall_s=walls[-1] - walls[0])


def measure(way, rtf=1.0, seconds=10.0, warmup=2.0, timeout=90.0, topics=TOPICS,
            params=()):
    """Run the node one way and one listener per topic of ``topics``; return the figures
    (dict). ``params``: more ``name:=value`` ROS parameters of sim_node (not of ``ideal``)."""
    env = _env()
    if way != 'spread':
        env.pop('BENCH_NODE_CONSTANTS', None)
    node = subprocess.Popen(
        [sys.executable, '-m', 'bolt_vib_ros.bench.node', '--serve', way,
         '--ros-args', '-p', f'real_time_factor:={rtf}', '-p', 'publish_rate:=1000.0',
         '-p', 'status_period:=0.0']
        + [a for p in (params if way != 'ideal' else ()) for a in ('-p', p)],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    listeners = []
    try:
        line = ''
        deadline = time.monotonic() + timeout
        while 'bolt_sim started' not in line:
            line = node.stderr.readline()
            if not line and node.poll() is not None or time.monotonic() > deadline:
                return dict(error=f'node did not start: {line}')
        if not topics:                      # the node's CPU without any subscriber
            time.sleep(warmup)
            w0, c0 = time.perf_counter(), _cpu_seconds(node.pid)
            time.sleep(seconds)
            w1, c1 = time.perf_counter(), _cpu_seconds(node.pid)
            return dict(node_cpu_cores=(c1 - c0) / (w1 - w0), window_s=w1 - w0, way=way,
                        rtf=rtf, tick_period_s=_tick_period(way))
        # Each listener records long enough to cover the others' start-up (up to 5 s).
        tmp = tempfile.mkdtemp(prefix='bench_node_')
        paths = [os.path.join(tmp, topic + '.json') for topic in topics]
        listeners = [subprocess.Popen(
            [sys.executable, '-m', 'bolt_vib_ros.bench.node', '--listen', topic,
             '--seconds', str(seconds + warmup + 5.0), '--out', path], env=env)
            for topic, path in zip(topics, paths)]
        cpu = []                            # (wall s, node cpu s), every 0.1 s
        while any(p.poll() is None and not os.path.exists(path)
                  for p, path in zip(listeners, paths)):
            cpu.append((time.perf_counter(), _cpu_seconds(node.pid)))
            time.sleep(0.1)
        if not all(os.path.exists(path) for path in paths):
            return dict(error='a listener exited without its figures')
        arrivals = []
        for path in paths:
            with open(path) as f:
                arrivals.append(json.load(f))
            os.remove(path)
        os.rmdir(tmp)
        if not all(arrivals):
            return dict(error='a listener received nothing')
        start, end = window(arrivals, warmup, seconds)
        out = {topic: figures([(w, st) for w, st in a if start <= w <= end])
               for topic, a in zip(topics, arrivals)}
        (w0, c0), (w1, c1) = [min(cpu, key=lambda wc: abs(wc[0] - t)) for t in (start, end)]
        out['node_cpu_cores'] = (c1 - c0) / max(w1 - w0, 1e-9)
        out['window_s'] = end - start
        out['tick_period_s'] = _tick_period(way)
        out['way'] = way
        out['rtf'] = rtf
        return out
    finally:
        for proc in listeners:
            if proc.poll() is None:
                proc.kill()
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
            try:
                node.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                node.kill()


def run(seconds=10.0, rtfs=(1.0,), warmup=2.0, repeat=1, topics=TOPICS, ways=WAYS,
        params=()):
    """Both ways at each factor: ``{'rtf1_burst': {...}, 'rtf1_spread': {...}, ...}``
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
    topics = [t for t in TOPICS if any(t in r for k, r in result.items() if k.startswith('rtf'))]
    lines = [f'sim_node to sensor-QoS subscribers (best effort, keep last 5), publish_rate '
             f'1000 Hz; load average {result["loadavg_start"][0]:.2f} -> '
             f'{result["loadavg_end"][0]:.2f}, {os.cpu_count()} cpus',
             f'{"run":<18}{"tick ms":>8}{"node cpu":>10}  ' + '  '.join(
                 f'{t + " recv / max gap ms":>34}' for t in topics)]
    for key, r in result.items():
        if not key.startswith('rtf'):
            continue
        if 'error' in r:
            lines.append(f'{key:<18}{r["error"]}')
            continue
        cells = '  '.join(f'{r[t]["fraction"]:>26.2%} / {r[t]["max_gap_ms"]:5.1f}'
                          for t in topics)
        tick = '-' if r['tick_period_s'] is None else f'{1e3 * r["tick_period_s"]:.0f}'
        lines.append(f'{key:<18}{tick:>8}{r["node_cpu_cores"]:>10.3f}  '
                     + cells)
    return lines


def main(argv=None):
    argv = sys.argv if argv is None else argv
    if '--serve' in argv:
        i = argv.index('--serve')
        return serve(argv[i + 1], [argv[0]] + argv[i + 2:])
    ap = argparse.ArgumentParser(prog='python -m bolt_vib_ros.bench.node',
                                 description=__doc__.split('\n\n')[0])
    ap.add_argument('--listen', help=argparse.SUPPRESS)
    ap.add_argument('--out', help=argparse.SUPPRESS)
    ap.add_argument('--seconds', type=float, default=10.0, help='measured window per run, s')
    ap.add_argument('--warmup', type=float, default=2.0,
                    help='s dropped after the last listener received its first message')
    ap.add_argument('--rtf', type=float, nargs='+', default=[1.0], help='real-time factors')
    ap.add_argument('--repeat', type=int, default=1,
                    help='runs of each way per factor, alternating')
    ap.add_argument('--topics', nargs='*', choices=TOPICS, default=list(TOPICS),
                    help='output topics to listen to, one listener process each (none: '
                    'the node\'s CPU without subscribers)')
    ap.add_argument('--ways', nargs='+', choices=ALL_WAYS, default=list(WAYS),
                    help='ways of publishing to compare (ideal: a publisher without '
                    'simulation, each sample at its own time: the floor of the machine)')
    ap.add_argument('--param', action='append', default=[], metavar='NAME:=VALUE',
                    help='a ROS parameter of sim_node in both ways, e.g. '
                    'release_period:=0.001; repeatable')
    ap.add_argument('--constant', action='append', default=[], metavar='MODULE.NAME=VALUE',
                    help='set a constant of sim_node or node.releaser in the spread way\'s '
                    'node (an experiment, e.g. sim_node.TICK_PERIOD=0.01 or '
                    'releaser.MAX_BATCH=4); repeatable')
    ap.add_argument('--json', action='store_true', help='print the result as JSON')
    args = ap.parse_args(argv[1:])
    if args.listen:
        listen(args.listen, args.seconds, args.out)
        return 0
    try:
        _constants(';'.join(args.constant))
    except ValueError as exc:
        ap.error(str(exc))
    if args.constant:
        os.environ['BENCH_NODE_CONSTANTS'] = ';'.join(args.constant)
    result = run(args.seconds, args.rtf, args.warmup, args.repeat, tuple(args.topics),
                 tuple(args.ways), tuple(args.param))
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        print('\n'.join(report(result)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
