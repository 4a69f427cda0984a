"""Load figures of the dashboard: ``bench dashboard``.

    bench dashboard [--seconds 20] [--screenshot docs/img/dashboard.png]

Starts ``sim_node`` (defaults: 1 kHz, real_time_factor 1) as a process and measures, from
this process, for ``--seconds`` s each:

1. the node alone: its real-time factor (mean of ``real_time_factor`` in its /diagnostics),
   the sensor-QoS loss of ``clamp_force`` (a best-effort subscriber here: samples missing
   between consecutive stamps, in % of the expected 1 kHz) and its CPU;
2. the same with the dashboard (a process) and its page open in headless Chromium, plus the
   dashboard's own CPU (user + system time of its process over the phase, in cores).

Loopback discovery, the ROS_DOMAIN_ID of the environment. Timing figures depend on what else
the machine runs; the load average is printed with them.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

from bolt_vib_ros.bench._proc import (POSITIVE, REPO, BenchError, Session, cpu_seconds, number,
                                      stop)

PERIOD_NS = 1_000_000
CHROMIUM = '/usr/bin/chromium'
CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
                 '--no-first-run', '--disable-background-networking',
                 '--disable-component-update', '--disable-sync']


def _start(args, log_path, ready, timeout=90.0):
    log = open(log_path, 'w')
    proc = subprocess.Popen([sys.executable, '-m'] + args, cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=log)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = open(log_path).read()
        if ready in text:
            return proc, text
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    stop(proc)
    raise BenchError(f'{args[0]} did not start: {open(log_path).read()}')


class Probe:
    """Best-effort clamp_force stamps and the bolt's diagnostics real-time factor."""

    def __init__(self, session):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import qos_profile_sensor_data
        node = session.node('dashboard_bench')
        self.lock = threading.Lock()
        self.stamps, self.rtf = [], []
        node.create_subscription(WrenchStamped, 'clamp_force', self._on_clamp,
                                 qos_profile_sensor_data)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        session.spin_in_thread()

    def _on_clamp(self, msg):
        with self.lock:
            self.stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name == 'bolt_sim':
                values = {kv.key: kv.value for kv in st.values}
                with self.lock:
                    self.rtf.append(float(values['real_time_factor']))

    def take(self):
        with self.lock:
            stamps, rtf = self.stamps, self.rtf
            self.stamps, self.rtf = [], []
        return stamps, rtf


def measure(probe, seconds, pids):
    """Figures of one phase: ``{'rtf', 'received', 'lost', 'loss_pct', 'cpu': {name: cores}}``."""
    probe.take()
    cpu0 = {name: cpu_seconds(pid) for name, pid in pids.items()}
    wall0 = time.monotonic()
    time.sleep(seconds)
    wall = time.monotonic() - wall0
    cpu = {name: (cpu_seconds(pid) - cpu0[name]) / wall for name, pid in pids.items()}
    stamps, rtf = probe.take()
    stamps = sorted(set(stamps))
    expected = (stamps[-1] - stamps[0]) // PERIOD_NS + 1 if stamps else 0
    lost = expected - len(stamps)
    return {'rtf': sum(rtf[1:]) / max(len(rtf) - 1, 1) if rtf else float('nan'),
            'rtf_min': min(rtf[1:] or rtf or [float('nan')]), 'received': len(stamps),
            'lost': lost, 'loss_pct': 100.0 * lost / expected if expected else float('nan'),
            'cpu': cpu}


def _line(name, f):
    cpu = ', '.join(f'{k} {v:.2f}' for k, v in f['cpu'].items())
    return (f"{name:26s} node RTF {f['rtf']:.3f} (min {f['rtf_min']:.3f}), clamp_force "
            f"received {f['received']}, lost {f['lost']} ({f['loss_pct']:.2f} %), "
            f'CPU cores: {cpu}')


def _shrink(path, colors=64):
    """Re-save a screenshot as a palette PNG (a third of the size; pillow via matplotlib)."""
    from PIL import Image
    with Image.open(path) as im:
        small = im.convert('RGB').quantize(colors=colors)
    small.save(path, optimize=True)


def _png(path):
    """``--screenshot``: a .png file in a folder that exists."""
    folder = os.path.dirname(os.path.abspath(path))
    if not path.endswith('.png') or not os.path.isdir(folder):
        raise argparse.ArgumentTypeError(f'{path}: must be a .png file in a folder that exists')
    return path


def main(argv=None):
    """``bench dashboard``: see the module docstring; bad arguments exit 2."""
    parser = argparse.ArgumentParser(prog='bench dashboard', description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=POSITIVE, default=20.0,
                        help='length of each phase, s (> 0)')
    parser.add_argument('--screenshot', type=_png, default=None,
                        help='save the page as this PNG')
    parser.add_argument('--port', type=number(int, 0, 65535), default=0,
                        help='port of the dashboard, in [0, 65535] (0: any free one)')
    opts = parser.parse_args(argv)
    if not os.path.exists(CHROMIUM):
        parser.error(f'{CHROMIUM} not found: the page is opened in headless Chromium')
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        parser.error(f'the page is opened with playwright: {exc}')
    tmp = tempfile.mkdtemp(prefix='dashboard-bench-')
    load0 = os.getloadavg()
    procs = {}
    try:
        with Session() as session:
            probe = Probe(session)
            sim, _ = procs['sim.log'] = _start(['bolt_vib_ros.sim.node'],
                                               os.path.join(tmp, 'sim.log'), 'bolt_sim started')
            time.sleep(2.0)                               # discovery, pacing settles
            alone = measure(probe, opts.seconds, {'node': sim.pid})
            dash, text = procs['dash.log'] = _start(
                ['bolt_vib_ros.dashboard', '--ros-args', '-p', f'port:={opts.port}'],
                os.path.join(tmp, 'dash.log'), 'dashboard of')
            url = re.search(r'at (http://\S+)', text).group(1)
            with sync_playwright() as pw:
                browser = pw.chromium.launch_persistent_context(
                    os.path.join(tmp, 'profile'), executable_path=CHROMIUM, headless=True,
                    args=CHROMIUM_ARGS, viewport={'width': 1100, 'height': 1000})
                page = browser.new_page()
                page.goto(url)
                page.wait_for_function("document.getElementById('clamp-force')"
                                       ".dataset.stampNs !== ''", timeout=20000)
                time.sleep(2.0)
                shown = measure(probe, opts.seconds, {'node': sim.pid, 'dashboard': dash.pid})
                if opts.screenshot:
                    page.screenshot(path=opts.screenshot)
                    _shrink(opts.screenshot)
                browser.close()
    finally:
        codes = [stop(proc, timeout=5.0) for proc, _ in reversed(procs.values())]
        for name, code in zip(reversed(procs), codes):
            if code != 0:
                print(f'{name} (exit {code}):\n' + open(os.path.join(tmp, name)).read()[-3000:])
        shutil.rmtree(tmp, ignore_errors=True)
    load1 = os.getloadavg()
    print(f'bolt_vib_ros dashboard bench: {opts.seconds:g} s per phase, sim_node at '
          f'real_time_factor 1, 1 kHz; load average {load0[0]:.2f} -> {load1[0]:.2f}, '
          f'{os.cpu_count()} cpus')
    print(_line('node alone', alone))
    print(_line('node + dashboard + page', shown))
    print(f"dashboard CPU {shown['cpu']['dashboard']:.3f} cores; node RTF change "
          f"{shown['rtf'] - alone['rtf']:+.3f}; loss change "
          f"{shown['loss_pct'] - alone['loss_pct']:+.2f} points; exit codes {codes}")
    if opts.screenshot:
        print(f'screenshot: {opts.screenshot}')
    return 0
