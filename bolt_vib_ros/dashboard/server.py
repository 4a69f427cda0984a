"""Web side of the dashboard: an aiohttp server (HTTP + WebSocket) in its own thread.

``GET /`` serves the page, ``/static/`` its files (shipped, no CDN), ``/ws`` the WebSocket:
an ``update`` (:meth:`DashboardNode.snapshot`) ``update_rate`` times a second; the page sends
``view``, ``pause``, ``reset`` and ``set`` ops and gets a ``result`` with the bolt's answer.
Every request passes :meth:`DashboardServer._guard` (Host, Origin, token: 403 otherwise); a
page opened with ``?token=`` gets it as an HttpOnly SameSite=Strict cookie. The rclpy futures
of service calls are bridged into the loop's thread with ``call_soon_threadsafe``.
"""

import asyncio
import json
import os
import threading

from aiohttp import WSMsgType, hdrs, web

from bolt_vib_ros.dashboard.security import Access, header_token

STATIC = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'static')
#: Seconds to wait for the bolt to answer a service call.
CALL_TIMEOUT = 5.0
#: Plot width (px) assumed until the page says.
DEFAULT_WIDTH = 800


class DashboardServer:
    """The web server of one dashboard node on ``host``:``port`` (0: any free one, :attr:`port`
    after :meth:`start`); ``access``: ``allowed_hosts``, ``allowed_origins`` and ``token``."""

    def __init__(self, node, host, port, access=None):
        self.node, self.host, self.port = node, host, port
        self._access_settings = dict(access or {})
        self.access = self.loop = self._thread = self._runner = self._error = None
        #: Refused requests and messages of the page not understood (the first one logged).
        self.refused = self.bad_requests = 0
        self._sockets = set()
        self._started = threading.Event()

    def start(self, timeout=10.0):
        """Start the thread and listen; raises ``OSError`` if the address cannot be bound."""
        self._thread = threading.Thread(target=self._run, name='dashboard-http', daemon=True)
        self._thread.start()
        if not self._started.wait(timeout):
            raise OSError(f'web server did not start within {timeout:g} s')
        if self._error is not None:
            raise self._error

    def _run(self):
        self.loop = asyncio.new_event_loop()
        asyncio.set_event_loop(self.loop)
        try:
            self.loop.run_until_complete(self._listen())
        except OSError as exc:
            self._error = OSError(f'cannot listen on {self.host}:{self.port}: {exc.strerror}')
        self._started.set()
        if self._error is not None:
            self.loop.close()
            return
        try:
            self.loop.run_forever()
        finally:
            self.loop.run_until_complete(self._close())
            self.loop.close()

    async def _listen(self):
        app = web.Application(middlewares=[self._guard])
        app.router.add_get('/', self._index)
        app.router.add_get('/ws', self._websocket)
        app.router.add_static('/static/', STATIC, show_index=False)
        self._runner = web.AppRunner(app, handle_signals=False, access_log=None)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port, shutdown_timeout=1.0)
        await site.start()
        server = site._server
        if server is not None and server.sockets:
            self.port = server.sockets[0].getsockname()[1]
        self.access = Access(self.host, self.port, **self._access_settings)

    async def _close(self):
        for ws in list(self._sockets):
            await ws.close(code=1001, message=b'dashboard shutting down')
        if self._runner is not None:
            await self._runner.cleanup()

    def stop(self, timeout=3.0):
        """Close the connections and the server, join the thread."""
        if self.loop is not None and self._thread is not None and self._thread.is_alive():
            self.loop.call_soon_threadsafe(self.loop.stop)
            self._thread.join(timeout)

    @web.middleware
    async def _guard(self, request, handler):
        """Host, then (socket) Origin, then token; 403 with the reason, else the handler."""
        access = self.access
        host = request.headers.get(hdrs.HOST)
        reason = access.host_refusal(host)
        socket = request.path == '/ws'
        if reason is None and socket:
            reason = access.origin_refusal(request.headers.get(hdrs.ORIGIN), host)
        query = request.query.get('token')
        if reason is None and not access.token_valid(
                query, request.cookies.get(access.cookie),
                header_token(request.headers.get(hdrs.AUTHORIZATION))):
            reason = ('a valid token is required: open the address with ?token= that the '
                      'dashboard logged at start')
        if reason is not None:
            self.refused += 1
            if self.refused == 1:
                self.node.get_logger().warning(
                    f'refused {request.method} {request.path}: {reason} (later refusals '
                    'counted only)')
            return web.Response(status=403, text=f'403 Forbidden: {reason}\n')
        response = await handler(request)
        if not socket:
            # Not framed by another site (clickjacking), the token never sent as a Referer.
            response.headers['Content-Security-Policy'] = "frame-ancestors 'none'"
            response.headers['X-Frame-Options'] = 'DENY'
            response.headers['Referrer-Policy'] = 'no-referrer'
            if access.token and query:
                response.set_cookie(access.cookie, access.token, path='/', httponly=True,
                                    samesite='Strict')
        return response

    async def _index(self, request):
        return web.FileResponse(os.path.join(STATIC, 'index.html'))

    async def _websocket(self, request):
        ws = web.WebSocketResponse(heartbeat=10.0, compress=False)
        await ws.prepare(request)
        self._sockets.add(ws)
        view = {'width': DEFAULT_WIDTH}
        pusher = asyncio.ensure_future(self._push(ws, view))
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    await self._on_request(ws, view, msg.data)
                elif msg.type == WSMsgType.ERROR:
                    break
        finally:
            pusher.cancel()
            self._sockets.discard(ws)
        return ws

    async def _push(self, ws, view):
        while not ws.closed:
            data = await self.loop.run_in_executor(None, self.node.snapshot, view['width'])
            try:
                text = json.dumps(data, allow_nan=False)
            except ValueError:
                text = json.dumps(_clean(data))
            try:
                await ws.send_str(text)
            except ConnectionResetError:
                return
            await asyncio.sleep(1.0 / self.node.settings.update_rate)

    async def _on_request(self, ws, view, text):
        try:
            req = json.loads(text)
            op = req['op']
        except (ValueError, KeyError, TypeError):
            self._bad(f'not a request: {text[:80]!r}')
            return
        if op == 'view':
            try:
                view['width'] = min(max(int(req.get('width', DEFAULT_WIDTH)), 50), 4000)
            except (TypeError, ValueError):
                self._bad(f'bad view width {req.get("width")!r}')
            return
        name = str(req.get('name', ''))
        calls = {'pause': lambda: self.node.pause(bool(req.get('value'))),
                 'reset': self.node.reset,
                 'set': lambda: self.node.set_parameter(name, req.get('value', ''))}
        call = calls.get(op) if isinstance(op, str) else None     # a list is no key
        if call is None:
            self._bad(f'unknown op {op!r}')
            return
        ok, message = await self._answer(call())
        result = {'ok': ok, 'message': message}
        if op == 'set':
            result['name'] = name
        result.update(type='result', op=op)
        if not ws.closed:
            await ws.send_str(json.dumps(result))

    def _bad(self, what):
        self.bad_requests += 1
        if self.bad_requests == 1:
            self.node.get_logger().warning(f'page sent {what} (ignored; later ones counted '
                                           'only)')

    async def _answer(self, future):
        """``(ok, message)`` of a service call (or of a refusal text)."""
        if isinstance(future, str):
            return False, future
        done = self.loop.create_future()

        def on_done(f):
            self.loop.call_soon_threadsafe(lambda: done.done() or done.set_result(f))
        future.add_done_callback(on_done)
        try:
            f = await asyncio.wait_for(done, CALL_TIMEOUT)
        except asyncio.TimeoutError:
            future.cancel()
            return False, f'no answer from {self.node.bolt} within {CALL_TIMEOUT:g} s'
        response = f.result()
        if response is None:
            return False, f'call to {self.node.bolt} failed'
        if hasattr(response, 'results'):            # SetParameters
            r = response.results[0]
            return bool(r.successful), 'set' if r.successful else (r.reason or 'rejected')
        return bool(response.success), response.message


def _clean(obj):
    """Replace NaN / Inf (not valid JSON) with ``None``."""
    if isinstance(obj, float):
        return obj if obj == obj and abs(obj) != float('inf') else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj
