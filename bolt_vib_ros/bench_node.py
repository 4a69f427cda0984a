"""What a sensor-QoS subscriber receives from sim_node, and the node's CPU, old way vs new.

    python -m bolt_vib_ros.bench_node                 # both ways, 10 s each
    python -m bolt_vib_ros.bench_node --seconds 20 --rtf 1 2 --json
    python -m bolt_vib_ros.bench_node --seconds 10 --rtf 1 --repeat 3    # interleaved

For each way of publishing the node runs as its own process (``python -m
bolt_vib_ros.bench_node --serve``) at ``publish_rate`` 1000 Hz, and one listener process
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
  each sample at its own wall time (:mod:`bolt_vib_ros.node.releaser`).

Both run in the same invocation, one after the other (``--repeat``: alternating), on the
same machine state. Figures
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


def _env():
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 101 + 1))
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env['PYTHONPATH'] = repo + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH')
                                else '')
    return env


def _cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def serve(way, args):
    """Run sim_node publishing one way (the ``--serve`` role)."""
    from bolt_vib_ros import sim_node
    return sim_node.main(args, node_factory=functools.partial(sim_node.BoltSimNode,
                                                              spread=way == 'spread'))


def arrival_listener(name, topic):
    """A node ``name`` subscribed to the output ``topic`` with sensor-data QoS, and the list
    it appends ``(wall s, stamp ns)`` to per message (rclpy already initialised)."""
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from bolt_vib_ros.node.outputs import CHANNELS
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


def measure(way, rtf=1.0, seconds=10.0, warmup=2.0, timeout=90.0):
    """Run the node one way and its listeners; return the figures (dict)."""
    from bolt_vib_ros.node.pacer import BURST_TICK_PERIOD, TICK_PERIOD
    env = _env()
    node = subprocess.Popen(
        [sys.executable, '-m', 'bolt_vib_ros.bench_node', '--serve', way,
         '--ros-args', '-p', f'real_time_factor:={rtf}', '-p', 'publish_rate:=1000.0',
         '-p', 'status_period:=0.0'],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    listeners = []
    try:
        line = ''
        deadline = time.monotonic() + timeout
        while 'bolt_sim started' not in line:
            line = node.stderr.readline()
            if not line and node.poll() is not None or time.monotonic() > deadline:
                return dict(error=f'node did not start: {line}')
        # Each listener records long enough to cover the others' start-up (up to 5 s).
        tmp = tempfile.mkdtemp(prefix='bench_node_')
        paths = [os.path.join(tmp, topic + '.json') for topic in TOPICS]
        listeners = [subprocess.Popen(
            [sys.executable, '-m', 'bolt_vib_ros.bench_node', '--listen', topic,
             '--seconds', str(seconds + warmup + 5.0), '--out', path], env=env)
            for topic, path in zip(TOPICS, paths)]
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
               for topic, a in zip(TOPICS, arrivals)}
        (w0, c0), (w1, c1) = [min(cpu, key=lambda wc: abs(wc[0] - t)) for t in (start, end)]
        out['node_cpu_cores'] = (c1 - c0) / max(w1 - w0, 1e-9)
        out['window_s'] = end - start
        out['tick_period_s'] = TICK_PERIOD if way == 'spread' else BURST_TICK_PERIOD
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


def run(seconds=10.0, rtfs=(1.0,), warmup=2.0, repeat=1):
    """Both ways at each factor: ``{'rtf1_burst': {...}, 'rtf1_spread': {...}, ...}``
    (with ``repeat`` > 1 the keys end in ``_1``, ``_2``, ...: the ways alternate)."""
    result = {'loadavg_start': os.getloadavg()}
    for rtf in rtfs:
        for i in range(repeat):
            for way in WAYS:
                key = f'rtf{rtf:g}_{way}' + (f'_{i + 1}' if repeat > 1 else '')
                result[key] = measure(way, rtf, seconds, warmup)
    result['loadavg_end'] = os.getloadavg()
    return result


def report(result):
    """The figures as text lines."""
    lines = [f'sim_node to sensor-QoS subscribers (best effort, keep last 5), publish_rate '
             f'1000 Hz; load average {result["loadavg_start"][0]:.2f} -> '
             f'{result["loadavg_end"][0]:.2f}, {os.cpu_count()} cpus',
             f'{"run":<18}{"tick ms":>8}{"node cpu":>10}  ' + '  '.join(
                 f'{t + " recv / max gap ms":>34}' for t in TOPICS)]
    for key, r in result.items():
        if not key.startswith('rtf'):
            continue
        if 'error' in r:
            lines.append(f'{key:<18}{r["error"]}')
            continue
        cells = '  '.join(f'{r[t]["fraction"]:>26.2%} / {r[t]["max_gap_ms"]:5.1f}'
                          for t in TOPICS)
        lines.append(f'{key:<18}{1e3 * r["tick_period_s"]:>8.0f}{r["node_cpu_cores"]:>10.3f}  '
                     + cells)
    return lines


def main(argv=None):
    argv = sys.argv if argv is None else argv
    if '--serve' in argv:
        i = argv.index('--serve')
        return serve(argv[i + 1], [argv[0]] + argv[i + 2:])
    ap = argparse.ArgumentParser(prog='python -m bolt_vib_ros.bench_node',
                                 description=__doc__.split('\n\n')[0])
    ap.add_argument('--listen', help=argparse.SUPPRESS)
    ap.add_argument('--out', help=argparse.SUPPRESS)
    ap.add_argument('--seconds', type=float, default=10.0, help='measured window per run, s')
    ap.add_argument('--warmup', type=float, default=2.0,
                    help='s dropped after the last listener received its first message')
    ap.add_argument('--rtf', type=float, nargs='+', default=[1.0], help='real-time factors')
    ap.add_argument('--repeat', type=int, default=1,
                    help='runs of each way per factor, alternating')
    ap.add_argument('--json', action='store_true', help='print the result as JSON')
    args = ap.parse_args(argv[1:])
    if args.listen:
        listen(args.listen, args.seconds, args.out)
        return 0
    result = run(args.seconds, args.rtf, args.warmup, args.repeat)
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        print('\n'.join(report(result)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
