"""Who can drive the bolt through the dashboard: pages of other origins, forged Host, token.

Processes as a user runs them (sim_node, the dashboard; ``python -m``); the bolt's state is
read from its own ``/diagnostics`` (``paused``; ``cycles``, which a reset starts from 0 again),
never from the dashboard's internals. The attacking page is served by a second HTTP server
on another port of 127.0.0.1 (another origin, but the same site for cookies) and opened in
headless Chromium, which sends the handshake's ``Origin`` as any browser does.
"""

import http.client
import http.server
import re
import shutil
import signal
import socket
import tempfile
import threading
import time

import pytest

from conftest import start, stop
from test_dashboard import CHROMIUM, CHROMIUM_ARGS, _chromium

#: The hijacking script: opens the dashboard's socket (``%(ws)s``) and tries to reset and
#: pause the bolt; ``window.events`` records what the browser saw.
HIJACK = '''
window.events = [];
const ws = new WebSocket(%(ws)s);
ws.onopen = () => {
  window.events.push('open');
  ws.send(JSON.stringify({op: 'reset'}));
  ws.send(JSON.stringify({op: 'pause', value: true}));
};
ws.onmessage = (e) => {
  const d = JSON.parse(e.data);
  if (d.type === 'result') window.events.push('result ' + d.op + ' ' + d.ok);
};
ws.onerror = () => window.events.push('error');
ws.onclose = () => window.events.push('close');
'''
#: True once the attempt is over: refused (closed) or both requests answered.
ATTEMPT_OVER = ("() => window.events && (window.events.includes('close') || "
                "window.events.filter((e) => e.startsWith('result')).length === 2)")


class BoltStatus:
    """The bolt's own ``/diagnostics`` status (``paused``, ``cycles``), spun in a thread."""

    def __init__(self, context, name='bolt_sim'):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        self.node = rclpy.create_node('access_probe', context=context)
        self.name = name
        self.seen = []                                  # (wall time, paused, cycles)
        self.lock = threading.Lock()
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on, 10)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on(self, msg):
        for st in msg.status:
            if st.name.rsplit('/', 1)[-1] == self.name:
                v = {kv.key: kv.value for kv in st.values}
                with self.lock:
                    self.seen.append((time.monotonic(), v['paused'] == 'True',
                                      int(v['cycles'])))

    def _spin(self):
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def after(self, since, count=2, timeout=15.0):
        """The first ``count`` statuses received after the wall time ``since`` (bounded)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                later = [s[1:] for s in self.seen if s[0] > since]
            if len(later) >= count:
                return later[:count]
            time.sleep(0.05)
        pytest.fail(f'fewer than {count} bolt statuses within {timeout} s')

    def latest(self):
        """``(paused, cycles)`` of the latest status."""
        with self.lock:
            return self.seen[-1][1:]

    def close(self):
        self._stop.set()
        self.thread.join(2.0)
        self.executor.shutdown()
        self.node.destroy_node()


class OtherSite:
    """A second local HTTP server (another port: another origin) serving ``/page.html``."""

    def __init__(self, html):
        body = html.encode()

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self):
                self.send_response(200)
                self.send_header('Content-Type', 'text/html')
                self.send_header('Content-Length', str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):
                """Quiet (the test reads nothing from it)."""

        self.server = http.server.ThreadingHTTPServer(('127.0.0.1', 0), Handler)
        self.url = f'http://127.0.0.1:{self.server.server_address[1]}/page.html'
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()


def _dashboard(tmp_path, *params):
    """Start the dashboard (port 0 and ``params``); ``(process, logged URL, port)``."""
    args = ['bolt_vib_ros.dashboard', '--ros-args', '-p', 'port:=0']
    for p in params:
        args += ['-p', p]
    log = tmp_path / 'dash.log'
    proc = start(args, log, 'dashboard of')
    url = re.search(r'at (http://\S+)', log.read_text()).group(1)
    return proc, url, int(re.search(r':(\d+)/', url).group(1))


def _get(address, port, path, host=None, headers=()):
    """Status of ``GET path`` sent to ``address``:``port`` with the ``Host`` header ``host``."""
    conn = http.client.HTTPConnection(address, port, timeout=10)
    try:
        conn.putrequest('GET', path, skip_host=True, skip_accept_encoding=True)
        conn.putheader('Host', host or f'{address}:{port}')
        for name, value in headers:
            conn.putheader(name, value)
        conn.endheaders()
        return conn.getresponse().status
    finally:
        conn.close()


def _handshake(address, port, path='/ws', host=None, origin=None, headers=()):
    """Status of a WebSocket handshake (101: the socket is open) from ``origin``."""
    ws = [('Connection', 'Upgrade'), ('Upgrade', 'websocket'),
          ('Sec-WebSocket-Version', '13'), ('Sec-WebSocket-Key', 'dGhlIHNhbXBsZSBub25jZQ==')]
    if origin is not None:
        ws.append(('Origin', origin))
    return _get(address, port, path, host, ws + list(headers))


def _stop_all(dash, sim, tmp_path):
    dash_code, _ = stop(dash, signal.SIGTERM)
    sim_code = stop(sim)[0] if sim is not None else 0
    log = (tmp_path / 'dash.log').read_text()
    assert dash_code == 0 and sim_code == 0 and 'Traceback' not in log, log


def test_a_page_of_another_origin_cannot_drive_the_bolt(ros_context, tmp_path):
    """The hijacking page on another port opens the socket and asks for reset and pause:
    refused, and the bolt's own status goes on unpaused, its cycles not started again.
    The same script in the dashboard's own page does pause and reset it."""
    sync_playwright = _chromium()
    sim = start(['bolt_vib_ros.sim.node', '--ros-args', '-p', 'diagnostics_rate:=5.0'],
                tmp_path / 'sim.log', 'bolt_sim started')
    dash, url, port = _dashboard(tmp_path)
    bolt = BoltStatus(ros_context)
    ws_url = f"'ws://127.0.0.1:{port}/ws'"
    other = OtherSite(f'<!DOCTYPE html><html><body><script>{HIJACK % {"ws": ws_url}}'
                      '</script></body></html>')
    profile = tempfile.mkdtemp(prefix='chromium-')
    try:
        running = bolt.after(0.0)
        assert not any(paused for paused, _ in running), running
        with sync_playwright() as pw:
            browser = pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            page = browser.new_page()
            # 1. Another origin: the handshake is refused, nothing reaches the bolt.
            cycles = bolt.latest()[1]
            page.goto(other.url)
            page.wait_for_function(ATTEMPT_OVER, timeout=15000)
            events = page.evaluate('window.events')
            later = bolt.after(time.monotonic())
            print(f'foreign page: {events}; bolt (paused, cycles) after it: {later}, before '
                  f'{cycles} cycles')
            assert not any(paused for paused, _ in later), 'a foreign page paused the bolt'
            assert later[0][1] >= cycles, 'a foreign page reset the bolt'
            assert 'open' not in events, events
            # 2. The dashboard's own page: the same script pauses and resets the bolt.
            page.goto(url)
            cycles = bolt.after(time.monotonic())[-1][1]
            assert cycles > 500, cycles                 # 1 s at the default 500 Hz
            page.evaluate('() => {' + HIJACK % {'ws': ws_url} + '}')
            page.wait_for_function(ATTEMPT_OVER, timeout=15000)
            events = page.evaluate('window.events')
            done = time.monotonic()
            later = bolt.after(done)
            print(f'own page: {events}; bolt (paused, cycles) after it: {later}, before '
                  f'{cycles} cycles')
            assert events[:3] == ['open', 'result reset true', 'result pause true'], events
            assert all(paused for paused, _ in later)
            assert later[0][1] < cycles // 2, 'the reset did not start the cycles again'
            browser.close()
    finally:
        other.close()
        bolt.close()
        shutil.rmtree(profile, ignore_errors=True)
        _stop_all(dash, sim, tmp_path)


def test_a_forged_host_is_refused(tmp_path):
    """DNS rebinding: a name that resolves to 127.0.0.1 sends its own name as Host."""
    dash, url, port = _dashboard(tmp_path, 'allowed_hosts:=bolt.lan,proxy.lan:8',
                                 'allowed_origins:=http://friend.example:3000')
    own = f'127.0.0.1:{port}'
    try:
        assert url == f'http://{own}/'
        for path in ('/', '/static/app.js'):
            assert _get('127.0.0.1', port, path, f'evil.example:{port}') == 403
            assert _get('127.0.0.1', port, path, f'127.0.0.1:{port + 1}') == 403
            assert _get('127.0.0.1', port, path, 'proxy.lan:9') == 403
            for host in (own, f'localhost:{port}', 'bolt.lan', 'proxy.lan:8'):
                assert _get('127.0.0.1', port, path, host) == 200, (path, host)
        # The rebound page's socket: its Origin matches its (forged) Host; still refused.
        evil = f'evil.example:{port}'
        assert _handshake('127.0.0.1', port, host=evil, origin=f'http://{evil}') == 403
        # Origins: the page's own and the listed one open the socket; others do not.
        assert _handshake('127.0.0.1', port, host=own, origin=f'http://{own}') == 101
        assert _handshake('127.0.0.1', port, host='bolt.lan', origin='http://bolt.lan') == 101
        assert _handshake('127.0.0.1', port, host=own,
                          origin='http://friend.example:3000') == 101
        for origin in (None, 'null', f'http://localhost:{port}', 'http://127.0.0.1:9',
                       f'https://{own}', 'http://friend.example'):
            assert _handshake('127.0.0.1', port, host=own, origin=origin) == 403, origin
    finally:
        _stop_all(dash, None, tmp_path)
    assert 'refused GET /' in (tmp_path / 'dash.log').read_text()


def _own_address():
    """A non-loopback IPv4 address of this machine, or ``None`` (no packet is sent)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.connect(('192.0.2.1', 9))                 # TEST-NET-1: only picks the route
        address = s.getsockname()[0]
    except OSError:
        return None
    finally:
        s.close()
    return None if address.startswith('127.') else address


def test_beyond_loopback_the_token_is_required(tmp_path):
    """Bound to this machine's own address: no token, 403 (page, script, socket); the
    logged URL with ``?token=`` opens a working page in Chromium (cookie for the rest)."""
    address = _own_address()
    if address is None:
        pytest.skip('no non-loopback address on this machine (the rule is unit-tested in '
                    'test_security.py with a fake bind address)')
    sync_playwright = _chromium()
    dash, url, port = _dashboard(tmp_path, f'bind_address:={address}')
    base = f'http://{address}:{port}/'
    token = url.partition('?token=')[2]
    errors = []
    profile = tempfile.mkdtemp(prefix='chromium-')
    try:
        assert url == f'{base}?token={token}' and len(token) >= 40, url
        origin = f'http://{address}:{port}'
        for path in ('/', '/static/app.js', '/ws', '/?token=' + token[:-1] + 'x'):
            assert _get(address, port, path) == 403, path
        assert _handshake(address, port, origin=origin) == 403
        assert _handshake(address, port, '/ws?token=wrong', origin=origin) == 403
        assert _handshake(address, port, f'/ws?token={token}', origin=origin) == 101
        assert _get(address, port, '/static/app.js',
                    headers=[('Authorization', f'token {token}')]) == 200
        with sync_playwright() as pw:
            browser = pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            refused = browser.new_page()
            assert refused.goto(base).status == 403
            refused.close()
            # A page of its own: the refused one's console error may come late.
            page = browser.new_page()
            page.on('response', lambda r: r.status >= 400 and errors.append(
                f'{r.status} {r.url}'))
            page.on('console', lambda m: m.type == 'error' and errors.append(m.text))
            page.on('pageerror', lambda e: errors.append(str(e)))
            assert page.goto(url).status == 200
            # The script ran (static file), its socket is open and updates arrive.
            page.wait_for_function(
                "document.getElementById('connection').textContent === 'connected' && "
                "document.getElementById('bolt-name').textContent === '/bolt_sim'",
                timeout=15000)
            # The cookie: the page without the token in its address works too.
            assert page.goto(base).status == 200
            page.wait_for_function(
                "document.getElementById('connection').textContent === 'connected'",
                timeout=15000)
            cookies = browser.cookies()
            assert [(c['httpOnly'], c['sameSite']) for c in cookies] == [(True, 'Strict')]
            browser.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)
        _stop_all(dash, None, tmp_path)
    assert errors == [], errors
