"""The dashboard: min/max decimation, and the page in a real headless Chromium.

The browser test runs sim_node and the dashboard as processes (``python -m``) on the test's
domain, reads what the node publishes with its own reliable subscriber (the oracle must not
lose the sample the page shows: a best-effort one did on a loaded CI machine, and a neighbour
1-5 ms away differs by up to 2 N at this excitation), and checks what the page shows through
its stable element ids. The screenshot is saved as
``out/test-artifacts/dashboard.png``.
"""

import os
import re
import shutil
import signal
import tempfile
import threading
import time

import numpy as np
import pytest

from conftest import REPO, start, stop

CHROMIUM = '/usr/bin/chromium'
CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
                 '--no-first-run', '--disable-background-networking',
                 '--disable-component-update', '--disable-sync']


# ---------------------------------------------------------------------- decimation

def _brute_force(t, y, t0, t1, bins):
    """Per-bin min and max by a plain loop (the reference)."""
    out = []
    for b in range(bins):
        lo, hi = t0 + (t1 - t0) * b / bins, t0 + (t1 - t0) * (b + 1) / bins
        m = (t >= lo) & ((t < hi) if b < bins - 1 else (t <= hi))
        if m.any():
            out.append((y[m].min(), y[m].max()))
    return out


def test_minmax_keeps_every_extreme():
    from bolt_vib_ros.dashboard.decimate import minmax
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0.0, 10.0, 20000))
    y = np.sin(40 * t) + 0.1 * rng.standard_normal(t.size)
    y[[17, 5000, 12345]] = [9.0, -7.0, 5.5]          # single-sample spikes
    td, yd = minmax(t, y, 0.0, 10.0, 300)
    assert td.size <= 600 and np.all(np.diff(td) > 0)
    assert {9.0, -7.0, 5.5} <= set(yd.tolist())
    ref = _brute_force(t, y, 0.0, 10.0, 300)
    which = np.minimum((td / 10.0 * 300).astype(int), 299)
    got = [(yd[which == b].min(), yd[which == b].max()) for b in np.unique(which)]
    assert got == ref
    # The output samples are samples of the input (same time, same value).
    idx = np.searchsorted(t, td)
    assert np.array_equal(t[idx], td) and np.array_equal(y[idx], yd)


def test_minmax_window_and_short_input():
    from bolt_vib_ros.dashboard.decimate import minmax
    t = np.arange(100) * 0.1
    td, yd = minmax(t, t * 2, 2.0, 5.0, 400)
    assert np.allclose(td, t[(t >= 2.0) & (t <= 5.0)]) and np.allclose(yd, td * 2)
    td, yd = minmax(t[:0], t[:0], 0.0, 1.0, 10)
    assert td.size == 0 and yd.size == 0


def test_minmax_nan_bins_keep_their_gap():
    """A NaN (no value: a gap in the plot) counts as the largest sample of its bin."""
    from bolt_vib_ros.dashboard.decimate import minmax
    t = np.arange(12.0)
    nan = np.nan
    y = np.array([1.0, nan, 3.0, 0.0, 5.0, 2.0, nan, nan, nan, nan, nan, nan])
    td, yd = minmax(t, y, 0.0, 12.0, 2)               # bins [0, 6) and [6, 12]
    # Bin 0: smallest 0.0 (t 3) and the NaN (t 1); bin 1 (all NaN): its first and last.
    assert td.tolist() == [1.0, 3.0, 6.0, 11.0]
    assert np.array_equal(yd, [nan, 0.0, nan, nan], equal_nan=True)


# ---------------------------------------------------------------------- the page

def _chromium():
    if not os.path.exists(CHROMIUM):
        pytest.fail(f'{CHROMIUM} missing: apt-get install chromium (.ci/run does)')
    from playwright.sync_api import sync_playwright
    return sync_playwright


class Probe:
    """The test's own reliable subscriber of clamp_force (keep last 1000), spun in a thread."""

    def __init__(self, context):
        import rclpy
        from geometry_msgs.msg import WrenchStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        self.node = rclpy.create_node('dashboard_probe', context=context)
        self.samples = {}
        self.lock = threading.Lock()
        self.node.create_subscription(WrenchStamped, 'clamp_force', self._on,
                                      QoSProfile(depth=1000,
                                                 reliability=ReliabilityPolicy.RELIABLE))
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on(self, msg):
        with self.lock:
            self.samples[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = \
                msg.wrench.force.z

    def _spin(self):
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def value_at(self, stamp_ns, timeout=5.0):
        """The published clamp force with exactly this stamp.

        Waits (bounded) until the probe has received samples up to ``stamp_ns``; fails if
        that stamp never arrived (no nearest-neighbour guess).
        """
        deadline = time.monotonic() + timeout
        while True:
            with self.lock:
                if stamp_ns in self.samples:
                    return self.samples[stamp_ns]
                last = max(self.samples) if self.samples else None
            if (last is not None and last > stamp_ns) or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert last is not None, 'the test subscriber received no clamp_force'
        pytest.fail(f'the page shows a sample stamped {stamp_ns} that the test subscriber '
                    f'never received (latest received {last})')

    def first_stamp(self, count=50, timeout=20.0):
        """Stamp of the first sample received, once ``count`` have arrived."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if len(self.samples) >= count:
                    return min(self.samples)
            time.sleep(0.05)
        pytest.fail('the test subscriber received no clamp_force')

    def publisher(self, msg_type, topic):
        from rclpy.qos import QoSProfile
        return self.node.create_publisher(msg_type, topic, QoSProfile(depth=10))

    def close(self):
        self._stop.set()
        self.thread.join(2.0)
        self.executor.shutdown()
        self.node.destroy_node()


def _page_value(page):
    """``(clamp force as shown, its stamp in ns)``, read together in one evaluation.

    Two separate reads can straddle a page update (text of one update, stamp of the next: in
    a CI run 23.000 N was paired with a stamp whose sample was 23.908 N).
    """
    text, stamp = page.evaluate(
        "() => { const e = document.getElementById('clamp-force');"
        " return [e.textContent, e.dataset.stampNs]; }")
    return float(text), int(stamp)


def test_dashboard_in_chromium(ros_context, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    sync_playwright = _chromium()
    sim = start(['bolt_vib_ros.sim.node'], tmp_path / 'sim.log', 'bolt_sim started')
    dash = start(['bolt_vib_ros.dashboard', '--ros-args', '-p', 'port:=0'],
                 tmp_path / 'dash.log', 'dashboard of')
    url = re.search(r'at (http://\S+)', (tmp_path / 'dash.log').read_text()).group(1)
    assert url.startswith('http://127.0.0.1:')
    probe = Probe(ros_context)
    errors = []
    profile = tempfile.mkdtemp(prefix='chromium-')
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS,
                viewport={'width': 1100, 'height': 1000})
            page = browser.new_page()
            page.on('console', lambda m: m.type == 'error' and errors.append(m.text))
            page.on('pageerror', lambda e: errors.append(str(e)))
            page.goto(url)
            # 1. Within a few seconds the page shows what the node publishes.
            first = probe.first_stamp()
            page.wait_for_function(
                "Number(document.getElementById('clamp-force').dataset.stampNs || 0) > "
                f'{first}', timeout=15000)
            shown, stamp = _page_value(page)
            published = probe.value_at(stamp)
            print(f'page {shown:.3f} N at stamp {stamp}, published {published:.6f} N')
            assert abs(shown - published) < 0.5
            page.wait_for_function("document.getElementById('rtf').textContent !== '-'",
                                   timeout=10000)
            assert page.text_content('#level') in ('OK', 'WARN')
            float(page.text_content('#rtf'))
            assert page.text_content('#preload') == '20'
            # 2. It changes over time (new stamps, new values: the joint tightens).
            page.wait_for_function(
                f"Number(document.getElementById('clamp-force').dataset.stampNs) > {stamp}"
                " + 500000000", timeout=10000)
            later, _ = _page_value(page)
            assert later != shown
            # 3. Pause stops it.
            page.click('#pause')
            page.wait_for_function(
                "document.getElementById('control-result').textContent === 'pause: paused'",
                timeout=10000)
            page.wait_for_function(
                "document.getElementById('run-state').textContent === 'paused'", timeout=10000)
            frozen = _page_value(page)
            n = int(page.text_content('#received'))
            # Nothing new while paused (1.5 s of wall time: 1500 samples at real time).
            page.wait_for_timeout(1500)
            assert _page_value(page) == frozen, 'clamp force changed while paused'
            assert int(page.text_content('#received')) == n
            # 4. Let it climb, then reset: back near the pre-load.
            page.click('#resume')
            page.wait_for_function(
                "Number(document.getElementById('clamp-force').textContent) > 21.2",
                timeout=30000)
            high, _ = _page_value(page)
            page.click('#reset')
            page.wait_for_function(
                "document.getElementById('control-result').textContent.startsWith("
                "'reset: restarted')", timeout=10000)
            page.wait_for_function(
                "Number(document.getElementById('clamp-force').textContent) < 20.6",
                timeout=10000)
            after, stamp = _page_value(page)
            print(f'before reset {high:.3f} N, after {after:.3f} N')
            assert abs(after - 20.0) < 0.6 and abs(after - probe.value_at(stamp)) < 0.5
            # 5. An invalid preload shows the node's own reason.
            page.fill('#param-preload', '-5')
            page.click('#set-preload')
            page.wait_for_function(
                "document.getElementById('param-result').textContent.startsWith('preload:')",
                timeout=10000)
            shown_reason = page.text_content('#param-result')
            client = probe.node.create_client(SetParameters, '/bolt_sim/set_parameters')
            assert client.wait_for_service(timeout_sec=5.0)
            req = SetParameters.Request(parameters=[
                Parameter('preload', value=-5.0).to_parameter_msg()])
            reply = client.call(req, timeout_sec=5.0)
            node_reason = reply.results[0].reason
            print(f'page: {shown_reason!r}; node: {node_reason!r}')
            assert not reply.results[0].successful
            assert shown_reason == f'preload: {node_reason}'
            assert 'bad' in page.get_attribute('#param-result', 'class')
            # 6. A loosening monitor's verdict appears.
            pub = probe.publisher(DiagnosticArray, '/diagnostics')
            verdict = 'loosening: -12.5 % in 40 s, alarm in 3 min'
            msg = DiagnosticArray(status=[DiagnosticStatus(
                level=DiagnosticStatus.WARN, name='/bolt_monitor: /clamp_force',
                hardware_id='/clamp_force', message=verdict,
                values=[KeyValue(key='change_percent', value='-12.5')])])
            assert _publish_until_seen(page, pub, msg)
            assert verdict in page.text_content('#monitor-list')
            assert 'WARN' in page.text_content('#monitor-list')
            # A valid change goes through, too.
            page.fill('#param-preload', '25')
            page.click('#set-preload')
            page.wait_for_function(
                "document.getElementById('param-result').textContent === 'preload: set'",
                timeout=10000)
            page.wait_for_function("document.getElementById('preload').textContent === '25'",
                                   timeout=10000)
            artifacts = os.path.join(REPO, 'out', 'test-artifacts')
            os.makedirs(artifacts, exist_ok=True)
            page.screenshot(path=os.path.join(artifacts, 'dashboard.png'))
            browser.close()
    finally:
        probe.close()
        dash_code, _ = stop(dash, signal.SIGTERM)
        sim_code, _ = stop(sim)
        shutil.rmtree(profile, ignore_errors=True)
    assert errors == [], errors
    log = (tmp_path / 'dash.log').read_text()
    assert dash_code == 0 and 'Traceback' not in log, log
    assert sim_code == 0


def _publish_until_seen(page, pub, msg, tries=50):
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
    """Publish the monitor status every 0.2 s until the page shows it (True if it did)."""
    for _ in range(tries):
        pub.publish(msg)
        try:
            page.wait_for_function(
                "document.getElementById('monitor-list').textContent.includes('loosening')",
                timeout=200)
            return True
        except PlaywrightTimeout:
            pass
    return False


@pytest.mark.parametrize('frame_id', ['', 'b', 'bolt', 'a_longer_frame'])
def test_parse_sample_reads_what_rclpy_serializes(frame_id):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from bolt_vib_ros.dashboard.node import parse_sample
    m = WrenchStamped()
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 12, 345, frame_id
    m.wrench.force.x, m.wrench.force.z, m.wrench.torque.z = 3.0, 21.5, -1.0
    assert parse_sample(serialize_message(m), 'clamp_force') == (12_000_000_345, 21.5)
    j = JointState()
    j.header.stamp.sec, j.header.frame_id = 7, frame_id
    j.name, j.position, j.velocity = ['bolt_twist', 'xyz'], [-0.42, 1.0], [3.0, 1.0]
    assert parse_sample(serialize_message(j), 'bolt_twist') == (7_000_000_000, -0.42)
    stamp, value = parse_sample(serialize_message(JointState()), 'bolt_twist')
    assert stamp == 0 and np.isnan(value)


def test_dashboard_refuses_bad_parameters_and_a_busy_port():
    import socket
    import subprocess
    import sys
    from conftest import subprocess_env as env
    busy = socket.socket()
    busy.bind(('127.0.0.1', 0))
    busy.listen()
    try:
        for args, reason in (
                (['-p', 'port:=70000'], 'port = 70000 is outside the allowed range [0, 65535]'),
                (['-p', 'window:=0.0'], 'Parameter window out of range Min: 0.1'),
                (['-p', f'port:={busy.getsockname()[1]}'], 'address already in use')):
            proc = subprocess.run([sys.executable, '-m', 'bolt_vib_ros.dashboard',
                                   '--ros-args'] + args, cwd=REPO, env=env(),
                                  capture_output=True, text=True, timeout=60)
            assert proc.returncode == 2, proc.stderr
            assert reason in proc.stderr and 'Traceback' not in proc.stderr, proc.stderr
    finally:
        busy.close()


def test_dashboard_parameters_are_checked_before_and_applied_after_they_are_stored(
        ros_context):
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.parameter import Parameter
    from bolt_vib_ros.dashboard.node import DashboardNode
    node = DashboardNode(context=ros_context, parameter_overrides=[
        Parameter('window', value=5), Parameter('update_rate', value='2.5')])
    try:
        # Integers and number text are taken for floating-point parameters.
        assert node.settings.window == 5.0 and node.settings.update_rate == 2.5
        assert node.snapshot(100)['window'] == 5.0
        for name, value, reason in (
                ('window', 0.01, 'window out of range Min: 0.1'),
                ('stale_after', 'soon', 'Wrong parameter type'),
                ('port', 9000, 'read-only parameter: port')):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and reason in result.reason, (name, result.reason)
        assert node.settings.window == 5.0 and node.settings.port == 8080
        assert node.set_parameters([Parameter('stale_after', value='12')])[0].successful
        assert node.settings.stale_after == 12.0
        # A change the node accepts but a later check refuses is not applied.
        node.remove_on_set_parameters_callback(node.check_parameters)
        node.add_on_set_parameters_callback(
            lambda params: SetParametersResult(successful=False, reason='vetoed'))
        node.add_on_set_parameters_callback(node.check_parameters)
        result = node.set_parameters([Parameter('window', value=20.0)])[0]
        assert not result.successful and result.reason == 'vetoed'
        assert node.settings.window == 5.0
        assert node.get_parameter('window').value == 5.0
    finally:
        node.destroy_node()


def test_dashboard_help_and_a_repeated_ctrl_c(tmp_path):
    import subprocess
    import sys
    import urllib.request
    from conftest import subprocess_env as env
    proc = subprocess.run([sys.executable, '-m', 'bolt_vib_ros.dashboard', '--help'],
                          cwd=REPO, env=env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'usage: ros2 run bolt_vib_ros dashboard' in proc.stdout
    assert "  port = 8080: [0, 65535] (read-only while running); TCP port" in proc.stdout
    assert '  window = 10.0: [0.1, 600] s; simulated time shown' in proc.stdout
    dash = start(['bolt_vib_ros.dashboard', '--ros-args', '-p', 'port:=0'],
                 tmp_path / 'dash.log', 'dashboard of')
    try:
        url = re.search(r'at (http://\S+)', (tmp_path / 'dash.log').read_text()).group(1)
        with urllib.request.urlopen(url, timeout=10) as reply:
            assert 'id="clamp-force"' in reply.read().decode()
        dash.send_signal(signal.SIGINT)
        time.sleep(0.05)
    finally:
        code, _ = stop(dash, signal.SIGINT)
    log = (tmp_path / 'dash.log').read_text()
    assert code == 0 and 'Traceback' not in log, log


def test_series_extend_keeps_order_and_restarts_like_one_by_one():
    from bolt_vib_ros.dashboard.node import Series
    s = Series(60.0)
    # Hand-made stream in two batches: a duplicate (2 ms) and a reordered sample (1.5 ms,
    # less than 1 s back) are dropped.
    ms = 1_000_000
    s.extend([(1 * ms, 10.0), (2 * ms, 20.0), (2 * ms, 21.0), (3 * ms, 30.0)])
    s.extend([(3 * ms // 2, 15.0), (4 * ms, 40.0)])
    s.merge()
    assert s.stamps.tolist() == [ms, 2 * ms, 3 * ms, 4 * ms]
    assert s.values.tolist() == [10.0, 20.0, 30.0, 40.0] and s.received == 4
    # The bolt restarts at 5 s -> 0.002 s: more than 1 s back, so the buffer starts over.
    s.extend([(5000 * ms, 50.0), (2 * ms, 1.0), (3 * ms, 2.0), (3 * ms, 9.0), (4 * ms, 3.0)])
    s.merge()
    assert s.stamps.tolist() == [2 * ms, 3 * ms, 4 * ms] and s.values.tolist() == [1.0, 2.0, 3.0]
    assert s.latest == (4 * ms, 3.0) and s.received == 8


def test_dashboard_takes_every_queued_sample_without_executor_callbacks(ros_context):
    """Samples reach the buffers through the drain timer: all of them, the spike included."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from bolt_vib_ros.dashboard.node import SENSOR_QOS, DashboardNode
    from conftest import spin_until
    node = DashboardNode(context=ros_context)
    pub_node = rclpy.create_node('fake_bolt', context=ros_context)
    pub = pub_node.create_publisher(WrenchStamped, 'clamp_force', SENSOR_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(pub_node)
    try:
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0)
        sent = 0
        for burst in range(3):
            for _ in range(200):                      # 200 in a row: many per drain period
                sent += 1
                m = WrenchStamped()
                m.header.stamp.sec, m.header.stamp.nanosec = divmod(sent * 1_000_000, 10**9)
                m.wrench.force.z = 99.0 if sent == 317 else 20.0 + 1e-3 * sent
                pub.publish(m)
            assert spin_until(executor, lambda: node.clamp.received >= sent, 10.0), \
                (node.clamp.received, sent)
        assert node.clamp.received == sent == 600
        snap = node.snapshot(50)                      # 600 samples on 50 px: decimated
        assert len(snap['clamp']['y']) <= 100 and 99.0 in snap['clamp']['y']
        assert snap['latest']['clamp_force'] == pytest.approx(20.6)
        assert snap['counts']['clamp_force'] == 600
    finally:
        executor.shutdown()
        pub_node.destroy_node()
        node.destroy_node()
