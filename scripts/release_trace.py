"""Where the arrival gaps of sim_node's samples come from: node side vs listener side.

    python scripts/release_trace.py --seconds 10 [--rtf 1] [--way spread] [--json out.json]

Runs the node (``--serve``) and one sensor-QoS listener per topic (``--listen``) as
processes, as ``bolt_vib_ros.bench.node`` does, with the node instrumented: for every
released sample its due wall time, the wall time its chunk was computed (queued) and the
wall time it was published; every tick's start and end; every garbage collection (gc
callbacks). The listeners record each arrival's wall time. All wall times are
``time.perf_counter()`` (CLOCK_MONOTONIC, comparable between processes). Prints, per topic,
the largest arrival gaps and for each what the node did around it (was the sample published
late? computed late? a gc? a tick running?).
"""

import argparse
import gc
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np

REPO = os.environ.get('TRACE_REPO',
                      os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, REPO)

TOPICS = ('clamp_force', 'bolt_twist', 'contact_forces')


def _cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _env():
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    repo = os.environ.get('TRACE_REPO', REPO)
    env['PYTHONPATH'] = repo + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH') else '')
    return env


class Trace:
    """Per-process event lists, dumped as JSON at exit."""

    def __init__(self):
        self.pub = []       # (stamp_s, due, put_wall, pub_wall_start, pub_wall_end)
        self.ticks = []     # (start, end)
        self.gcs = []       # (start, end, generation)
        self._gc_start = None
        gc.callbacks.append(self._on_gc)

    def _on_gc(self, phase, info):
        now = time.perf_counter()
        if phase == 'start':
            self._gc_start = now
        elif self._gc_start is not None:
            self.gcs.append((self._gc_start, now, info['generation']))


def serve(way, path, args):
    from bolt_vib_ros.sim import node as sim_node
    trace = Trace()
    made = []

    def factory(**kw):
        node = sim_node.BoltSimNode(**kw)        # the node's one way (the burst way is gone)
        if 'TRACE_MARGIN' in os.environ:
            node.pacer.release_margin = float(os.environ['TRACE_MARGIN'])
        if 'TRACE_GRANULARITY' in os.environ:       # the node's release_period
            node.loop.granularity = float(os.environ['TRACE_GRANULARITY'])
        made.append(node)
        rel = node.loop
        tick = node._tick

        def traced_tick():
            t0, c0 = time.perf_counter(), time.thread_time()
            tick()
            trace.ticks.append((t0, time.perf_counter(), time.thread_time() - c0))
        # The timer holds the bound method: swap the callback of the timer.
        if rel is None or not hasattr(rel, 'set_tick'):      # ticks on the executor
            raise RuntimeError('sim_node has no executor tick any more')
        else:
            rel.set_tick(traced_tick, rel._schedule.period)
        if rel is not None:
            put, publish = rel.put, rel._publish
            meta = {}

            def traced_put(dues, items, tag=None):
                now = time.perf_counter()
                if tag is not None:
                    for d, row in zip(dues, items):
                        meta[row[0]] = (float(d), now)
                put(dues, items, tag)

            def traced_publish(tag, items):
                t0 = time.perf_counter()
                publish(tag, items)
                t1 = time.perf_counter()
                if tag is not None:
                    for row in items:
                        d, p = meta.pop(row[0], (float('nan'), float('nan')))
                        trace.pub.append((row[0], d, p, t0, t1))
            rel.put = traced_put
            rel._publish = traced_publish
        else:
            pub = node.outputs.publish_items

            def traced_items(tag, items):
                t0 = time.perf_counter()
                pub(tag, items)
                t1 = time.perf_counter()
                if tag is not None:
                    for row in items:
                        trace.pub.append((row[0], t0, t0, t0, t1))
            node.outputs.publish_items = traced_items
        return node
    try:
        return sim_node.main(args, node_factory=factory)
    finally:
        with open(path, 'w') as f:
            json.dump(dict(pub=trace.pub, ticks=trace.ticks, gcs=trace.gcs,
                           start_ns=made[0].start_stamp_ns if made else 0), f)


def listen(topic, seconds, path):
    import rclpy
    from bolt_vib_ros.bench.node import arrival_listener
    trace = Trace()
    rclpy.init()
    node, got = arrival_listener(f'trace_listen_{topic}', topic)
    end = time.perf_counter() + seconds
    while rclpy.ok() and time.perf_counter() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()
    with open(path, 'w') as f:
        json.dump(dict(got=got, gcs=trace.gcs), f)


def run(seconds, rtf, way, tmp):
    env = _env()
    npath = os.path.join(tmp, f'node_{way}.json')
    node = subprocess.Popen(
        [sys.executable, __file__, '--serve', way, npath, '--ros-args',
         '-p', f'real_time_factor:={rtf}', '-p', 'publish_rate:=1000.0',
         '-p', 'status_period:=0.0'], env=env, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True)
    line = ''
    while 'bolt_sim started' not in line:
        line = node.stderr.readline()
        if not line and node.poll() is not None:
            raise SystemExit('node did not start')
    paths = {t: os.path.join(tmp, f'listen_{way}_{t}.json') for t in TOPICS}
    listeners = [subprocess.Popen([sys.executable, __file__, '--listen', t, paths[t],
                                   '--seconds', str(seconds + 3.0)], env=env)
                 for t in TOPICS]
    time.sleep(3.0)
    c0, w0 = _cpu_seconds(node.pid), time.perf_counter()
    for p in listeners:
        p.wait(timeout=seconds + 60)
    cpu = (_cpu_seconds(node.pid) - c0) / (time.perf_counter() - w0)
    node.send_signal(signal.SIGINT)
    node.wait(timeout=20)
    with open(npath) as f:
        nd = json.load(f)
    out = {'cpu': cpu}
    for t in TOPICS:
        with open(paths[t]) as f:
            out[t] = json.load(f)
    return nd, out


def analyse(nd, lis, warmup=2.0, worst=8):
    """Text lines: node-side timing, then per topic the largest arrival gaps explained."""
    pub = np.array(nd['pub']) if nd['pub'] else np.zeros((0, 5))
    ticks = np.array(nd['ticks'])
    gcs = np.array(nd['gcs']) if nd['gcs'] else np.zeros((0, 3))
    lines = [f'node cpu {lis["cpu"]:.3f} cores']
    by_stamp = {int(round(r[0] * 1e6)): r for r in pub}    # us of sim time
    if pub.shape[0]:
        t0 = pub[0, 3] + warmup
        w = pub[pub[:, 3] > t0]
        late = w[:, 3] - w[:, 1]
        put_margin = w[:, 1] - w[:, 2]
        pg = np.diff(np.unique(w[:, 3]))
        lines.append(f'node: {w.shape[0]} samples; publish - due ms: median '
                     f'{1e3 * np.median(late):.2f}, p99 {1e3 * np.percentile(late, 99):.2f}, '
                     f'max {1e3 * late.max():.2f}; due - computed ms: min '
                     f'{1e3 * put_margin.min():.2f}, p1 {1e3 * np.percentile(put_margin, 1):.2f}'
                     f'; largest gap between publish calls {1e3 * pg.max():.2f} ms; '
                     f'publish call > 4 ms apart: {(pg > 0.004).sum()}')
        tk = ticks[ticks[:, 0] > t0]
        td = np.diff(tk[:, 0])
        lines.append(f'ticks: {tk.shape[0]}, duration ms median '
                     f'{1e3 * np.median(tk[:, 1] - tk[:, 0]):.2f} max '
                     f'{1e3 * (tk[:, 1] - tk[:, 0]).max():.2f}; period ms max {1e3 * td.max():.2f}'
                     f', > 15 ms: {(td > 0.015).sum()}')
        for i in np.argsort(tk[:, 1] - tk[:, 0])[::-1][:5]:
            lines.append(f'   long tick at {tk[i, 0] - t0:7.3f} s: wall '
                         f'{1e3 * (tk[i, 1] - tk[i, 0]):7.2f} ms, thread cpu '
                         f'{1e3 * tk[i, 2]:6.2f} ms')
        g = gcs[gcs[:, 0] > t0] if gcs.shape[0] else gcs
        if g.shape[0]:
            lines.append(f'node gc: {g.shape[0]} collections, gen2 {(g[:, 2] == 2).sum()}, '
                         f'longest {1e3 * (g[:, 1] - g[:, 0]).max():.2f} ms')
    for topic in TOPICS:
        got = np.array(lis[topic]['got'], dtype=float)
        if got.shape[0] < 10:
            lines.append(f'{topic}: {got.shape[0]} received')
            continue
        got = got[got[:, 0] > got[0, 0] + warmup]
        stamps = np.unique(got[:, 1])
        expected = (stamps[-1] - stamps[0]) // 1_000_000 + 1
        gaps = np.diff(got[:, 0])
        lg = np.array(lis[topic]['gcs']) if lis[topic]['gcs'] else np.zeros((0, 3))
        lines.append(f'{topic}: {stamps.size / expected:.2%} received, max gap '
                     f'{1e3 * gaps.max():.2f} ms, gaps > 4 ms: {(gaps > 0.004).sum()}, '
                     f'listener gcs {lg.shape[0]}')
        for i in np.argsort(gaps)[::-1][:worst]:
            a, b = got[i], got[i + 1]
            r = by_stamp.get(int(round((b[1] - nd['start_ns']) / 1e3)))
            if r is None:
                lines.append(f'   gap {1e3 * gaps[i]:6.2f} ms (stamp not traced)')
                continue
            prev = by_stamp.get(int(round((a[1] - nd['start_ns']) / 1e3)))
            ngap = r[3] - prev[3] if prev is not None else float('nan')
            intick = ((ticks[:, 0] < b[0]) & (ticks[:, 1] > a[0])
                      & (ticks[:, 1] - ticks[:, 0] > 0.004)).any()
            ingc = gcs.shape[0] and ((gcs[:, 0] < b[0]) & (gcs[:, 1] > a[0])).any()
            lgc = lg.shape[0] and ((lg[:, 0] < b[0]) & (lg[:, 1] > a[0])).any()
            lines.append(f'   gap {1e3 * gaps[i]:6.2f} ms: node publish gap {1e3 * ngap:6.2f}, '
                         f'pub-due {1e3 * (r[3] - r[1]):6.2f}, due-computed '
                         f'{1e3 * (r[1] - r[2]):6.2f}, arrival-pub {1e3 * (b[0] - r[3]):6.2f} '
                         f'ms; tick > 4 ms {bool(intick)}, node gc {bool(ingc)}, '
                         f'listener gc {bool(lgc)}')
    return lines


def main():
    if sys.argv[1:2] == ['--serve']:
        return serve(sys.argv[2], sys.argv[3], [sys.argv[0]] + sys.argv[4:])
    if sys.argv[1:2] == ['--listen']:
        ap = argparse.ArgumentParser()
        ap.add_argument('--listen', nargs=2)
        ap.add_argument('--seconds', type=float)
        a = ap.parse_args()
        return listen(a.listen[0], a.seconds, a.listen[1])
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--rtf', type=float, default=1.0)
    ap.add_argument('--way', default='spread')
    ap.add_argument('--tmp', default='/tmp/release_trace')
    ap.add_argument('--repo', default=REPO, help='the sim_node to trace (a checkout)')
    ap.add_argument('--worst', type=int, default=8, help='largest gaps listed per topic')
    a = ap.parse_args()
    os.environ['TRACE_REPO'] = a.repo
    os.makedirs(a.tmp, exist_ok=True)
    nd, lis = run(a.seconds, a.rtf, a.way, a.tmp)
    print(f'way {a.way}, rtf {a.rtf:g}, load average {os.getloadavg()[0]:.2f}')
    print('\n'.join(analyse(nd, lis, worst=a.worst)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
