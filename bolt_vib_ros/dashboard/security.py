"""Who may use the dashboard: Host, Origin and access-token checks (no ROS, no aiohttp).

Browsers apply no same-origin policy to WebSockets: any page the user visits may open
``ws://127.0.0.1:PORT/ws`` and drive the bolt (cross-site WebSocket hijacking), and a DNS
name that re-resolves to 127.0.0.1 gets a foreign page served as if it were the dashboard
(DNS rebinding). So, as Jupyter does: every request's ``Host`` must be one the dashboard
answers to, the WebSocket handshake's ``Origin`` must be the dashboard's own (or listed), and
beyond loopback every request needs the access token. ``docs/dashboard.md`` has the rules.
"""

import hmac
import ipaddress
import secrets
from urllib.parse import quote, urlsplit

from bolt_vib_ros.core.parameters import ParameterError

#: Host names always accepted (with the dashboard's port).
LOOPBACK_HOSTS = ('localhost', '127.0.0.1', '::1')
#: Bind addresses meaning every interface.
WILDCARDS = ('0.0.0.0', '::', '')
#: Default port of each scheme (an ``Origin`` or ``Host`` without a port means it).
DEFAULT_PORTS = {'http': 80, 'https': 443}


def split_list(text):
    """The entries of a comma-separated list (stripped, empty ones dropped), in order."""
    return tuple(e.strip() for e in text.split(',') if e.strip())


def parse_host(text, default_port=80):
    """``(host, port)`` of a ``Host`` header (``name``, ``name:port``, ``[v6]:port``).

    The host is lower-case, an IPv6 address without brackets; ``port`` is ``default_port``
    when the header names none. ``None`` when the text is not a host.
    """
    text = (text or '').strip().lower()
    if text.startswith('['):
        host, sep, rest = text[1:].partition(']')
        if not sep or rest[:1] not in ('', ':') or ':' not in host or _ip(host) is None:
            return None
        port = rest[1:] if rest else None
    else:
        host, sep, port = text.partition(':')
        if ':' in port:
            return None
        port = port if sep else None
    if not host or any(c in host for c in '/\\@?#% '):
        return None
    if port is None:
        return host, default_port
    if not (port.isascii() and port.isdigit()) or not 0 < int(port) < 65536:
        return None
    return host, int(port)


def parse_origin(text):
    """``(scheme, host, port)`` of an origin ``scheme://host[:port]`` (http or https).

    :raises ValueError: naming what is wrong (the text is not an http(s) origin).
    """
    parts = urlsplit(text.strip().lower())
    if parts.scheme not in DEFAULT_PORTS:
        raise ValueError(f'{text!r} is not an origin http(s)://host[:port]')
    if parts.path not in ('', '/') or parts.query or parts.fragment or '@' in parts.netloc:
        raise ValueError(f'{text!r} is not an origin (scheme://host[:port], no path)')
    host = parse_host(parts.netloc, DEFAULT_PORTS[parts.scheme])
    if host is None:
        raise ValueError(f'{text!r} is not an origin http(s)://host[:port]')
    return (parts.scheme,) + host


def _ip(text):
    try:
        return ipaddress.ip_address(text)
    except ValueError:
        return None


def is_loopback(address):
    """Whether the bind address ``address`` is loopback only (``localhost``, 127/8, ::1)."""
    ip = _ip(address)
    return address.lower() == 'localhost' or (ip is not None and ip.is_loopback)


def check_settings(values):
    """``values`` (the dashboard's ``{name: value}``) if the lists and the token parse, else
    ParameterError naming the parameter and the offending entry."""
    for entry in split_list(values['allowed_hosts']):
        if parse_host(entry) is None:
            raise ParameterError(f'allowed_hosts: {entry!r} is not a host name[:port]')
    for entry in split_list(values['allowed_origins']):
        try:
            parse_origin(entry)
        except ValueError as exc:
            raise ParameterError(f'allowed_origins: {exc}') from None
    token = values['token']
    if token and (not token.isascii() or not token.isprintable() or ' ' in token):
        raise ParameterError('token must be printable ASCII without spaces')
    return values


class Access:
    """The checks of one running dashboard on ``bind_address``:``port`` (the real port, after
    binding port 0); ``allowed_hosts``, ``allowed_origins`` and ``token`` are the parameters
    (docs/dashboard.md): a given token is required on any address, ``''`` means none on
    loopback and a new :func:`secrets.token_urlsafe` one otherwise."""

    def __init__(self, bind_address, port, allowed_hosts='', allowed_origins='', token=''):
        self.bind_address = bind_address.lower()
        self.port = port
        self.wildcard = self.bind_address in WILDCARDS
        self.hosts = {(h, port) for h in LOOPBACK_HOSTS}
        if not self.wildcard:
            self.hosts.add((self.bind_address.strip('[]'), port))
        self.any_port = set()
        for entry in split_list(allowed_hosts):
            host, p = parse_host(entry, None)
            if p is None:
                self.any_port.add(host)
            else:
                self.hosts.add((host, p))
        self.origins = {parse_origin(o) for o in split_list(allowed_origins)}
        if not token and not is_loopback(self.bind_address):
            token = secrets.token_urlsafe(32)
        #: The token ('' when none is required).
        self.token = token
        #: Name of the cookie that carries the token (cookies ignore ports: one per port).
        self.cookie = f'bolt_dashboard_token_{port}'

    def url(self):
        """The address to open (with ``?token=`` when a token is required)."""
        host = {'0.0.0.0': '127.0.0.1', '': '127.0.0.1', '::': '::1'}.get(
            self.bind_address, self.bind_address)
        host = f'[{host}]' if ':' in host else host
        query = f'?token={quote(self.token, safe="")}' if self.token else ''
        return f'http://{host}:{self.port}/{query}'

    def host_refusal(self, header):
        """``None`` if the ``Host`` header names this dashboard, else the reason (text)."""
        parsed = parse_host(header)
        if parsed is None:
            return f'bad or missing Host header {header!r}'
        host, port = parsed
        if parsed in self.hosts or host in self.any_port:
            return None
        if self.wildcard and port == self.port and _ip(host) is not None:
            return None                # an address typed by the user: not a rebound name
        return (f'Host {header!r} is not this dashboard (allowed: the bind address, '
                'localhost, 127.0.0.1, [::1] with its port, or a name in allowed_hosts)')

    def origin_refusal(self, origin, host_header):
        """``None`` if a WebSocket handshake from ``origin`` may drive the bolt: ``http://`` +
        the request's own (checked) ``Host`` (a page this dashboard served) or one listed in
        ``allowed_origins``; no ``Origin`` (not a browser, or a script) and ``null`` are not."""
        if not origin:
            return 'WebSocket handshake without an Origin header'
        try:
            parsed = parse_origin(origin)
        except ValueError:
            return f'Origin {origin!r} is not this dashboard'
        own = parse_host(host_header)
        if (own is not None and parsed == ('http',) + own) or parsed in self.origins:
            return None
        return f'Origin {origin!r} is not this dashboard (nor listed in allowed_origins)'

    def token_valid(self, *given):
        """Whether one of the ``given`` texts (query, cookie, header; ``None`` if absent)
        is the token (constant-time comparison); always true when none is required."""
        if not self.token:
            return True
        # A list, not a generator: every given text is compared.
        return any([hmac.compare_digest(text.encode('utf-8', 'replace'), self.token.encode())
                    for text in given if text])


def header_token(authorization):
    """The token of an ``Authorization: token <t>`` (or ``Bearer <t>``) header, or ``None``."""
    scheme, _, value = (authorization or '').partition(' ')
    return value.strip() if scheme.lower() in ('token', 'bearer') and value.strip() else None
