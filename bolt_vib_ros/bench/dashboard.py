"""The load of the dashboard and its page on sim_node (``bench dashboard``; docs/dashboard.md).

sim_node's real-time factor, clamp_force loss and CPU for ``--seconds`` s alone, then with the
dashboard process and its page open in headless Chromium (and the dashboard's CPU).
"""

import argparse
import os
import pathlib
import re
import shutil
import tempfile
import time

from bolt_vib_ros.bench._proc import (POSITIVE, Session, bolt_rtf, cpu_meter, number, stamped,
                                      start, stop)

PERIOD_NS = 1_000_000
CHROMIUM = '/usr/bin/chromium'
CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
                 '--no-first-run', '--disable-background-networking',
                 '--disable-component-update', '--disable-sync']


def measure(probe, seconds, pids):
    """Figures of one phase: ``{'rtf', 'received', 'lost', 'loss_pct', 'cpu': {name: cores}}``
    (``probe``: the clamp_force arrivals and the bolt's rtf, lists the executor thread fills)."""
    starts = [len(got) for got in probe]
    meters = {name: cpu_meter(pid) for name, pid in pids.items()}
    time.sleep(seconds)
    cpu = {name: meter() for name, meter in meters.items()}
    clamp, rtf = [[v for _, v in got[n:]] for got, n in zip(probe, starts)]
    stamps = sorted(set(clamp))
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
    """Re-save a screenshot as a smaller palette PNG (pillow via matplotlib)."""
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
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import qos_profile_sensor_data
    tmp = tempfile.mkdtemp(prefix='dashboard-bench-')
    load0 = os.getloadavg()
    procs = {}
    try:
        with Session() as session:
            node = session.node('dashboard_bench')
            probe = (stamped(node, WrenchStamped, 'clamp_force', qos_profile_sensor_data),
                     bolt_rtf(node))
            session.spin_in_thread()
            sim = procs['sim.log'] = start(['bolt_vib_ros.sim.node'],
                                           os.path.join(tmp, 'sim.log'), 'bolt_sim started')
            time.sleep(2.0)                               # discovery, pacing settles
            alone = measure(probe, opts.seconds, {'node': sim.pid})
            dash = procs['dash.log'] = start(
                ['bolt_vib_ros.dashboard', '--ros-args', '-p', f'port:={opts.port}'],
                os.path.join(tmp, 'dash.log'), 'dashboard of')
            text = pathlib.Path(tmp, 'dash.log').read_text(errors='replace')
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
        codes = [stop(proc, timeout=5.0) for proc in reversed(procs.values())]
        for name, code in zip(reversed(procs), codes):
            if code != 0:
                text = pathlib.Path(tmp, name).read_text(errors='replace')
                print(f'{name} (exit {code}):\n' + text[-3000:])
        shutil.rmtree(tmp, ignore_errors=True)
    print(f'bolt_vib_ros dashboard bench: {opts.seconds:g} s per phase, sim_node at '
          f'real_time_factor 1, 1 kHz; load average {load0[0]:.2f} -> {os.getloadavg()[0]:.2f}, '
          f'{os.cpu_count()} cpus')
    print(_line('node alone', alone))
    print(_line('node + dashboard + page', shown))
    print(f"dashboard CPU {shown['cpu']['dashboard']:.3f} cores; node RTF change "
          f"{shown['rtf'] - alone['rtf']:+.3f}; loss change "
          f"{shown['loss_pct'] - alone['loss_pct']:+.2f} points; exit codes {codes}")
    if opts.screenshot:
        print(f'screenshot: {opts.screenshot}')
    return 0
