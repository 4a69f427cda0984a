"""The dashboard's Host, Origin and token rules (``dashboard/security.py``), without ROS.

Expected answers are written by hand from the rules in docs/dashboard.md (as Jupyter's
``check_host`` / ``check_origin``): a rebound DNS name never passes the Host check, a page of
another origin never passes the Origin check, and beyond loopback nothing passes without the
token. The bind addresses are fake (nothing listens): the rules are plain functions.
"""

import pytest

from bolt_vib_ros.core.parameters import ParameterError
from bolt_vib_ros.dashboard import security
from bolt_vib_ros.dashboard.security import Access, check_settings, parse_host, parse_origin

PORT = 8080


@pytest.mark.parametrize('text, expected', [
    ('localhost:8080', ('localhost', 8080)),
    ('LocalHost:8080', ('localhost', 8080)),
    ('127.0.0.1', ('127.0.0.1', 80)),
    ('[::1]:8080', ('::1', 8080)),
    ('[::1]', ('::1', 80)),
    ('bolt.lan', ('bolt.lan', 80)),
    ('', None), (None, None), ('::1:8080', None), ('[::1', None), ('[::1]x', None),
    ('host:port', None), ('host:0', None), ('host:70000', None), ('a/b:80', None),
    ('user@host:80', None), ('[bolt.lan]:80', None), ('host:\u00b2', None),
    ('[::1]:\u0663', None)])
def test_parse_host(text, expected):
    assert parse_host(text) == expected


@pytest.mark.parametrize('text, expected', [
    ('http://127.0.0.1:8080', ('http', '127.0.0.1', 8080)),
    ('HTTP://Bolt.LAN', ('http', 'bolt.lan', 80)),
    ('https://bolt.lan/', ('https', 'bolt.lan', 443)),
    ('http://[::1]:9', ('http', '::1', 9))])
def test_parse_origin(text, expected):
    assert parse_origin(text) == expected


@pytest.mark.parametrize('text', ['null', '', 'ftp://x', 'http://', 'http://a/path',
                                  'http://a?q=1', 'http://u@a', 'file:///tmp/x.html'])
def test_parse_origin_refuses_what_is_not_an_origin(text):
    with pytest.raises(ValueError):
        parse_origin(text)


def test_loopback_needs_no_token_and_checks_host_and_origin():
    access = Access('127.0.0.1', PORT)
    assert not access.token and access.token_valid(None)
    assert access.url() == 'http://127.0.0.1:8080/'
    for host in ('127.0.0.1:8080', 'localhost:8080', '[::1]:8080', 'LOCALHOST:8080'):
        assert access.host_refusal(host) is None, host
    # Rebound names, other ports, the default port, a non-ASCII port, nothing at all.
    for host in ('evil.example:8080', 'evil.example', '127.0.0.1:8081', '127.0.0.1',
                 'localhost.:8080', '127.0.0.2:8080', '192.0.2.7:8080', 'a:\u00b2', '', None):
        assert 'Host' in access.host_refusal(host), host
    own = 'http://127.0.0.1:8080'
    assert access.origin_refusal(own, '127.0.0.1:8080') is None
    assert access.origin_refusal('http://localhost:8080', 'localhost:8080') is None
    # The page of another port (same site for cookies!), another host, https, no Origin.
    for origin, host in (('http://127.0.0.1:9999', '127.0.0.1:8080'),
                         ('http://localhost:8080', '127.0.0.1:8080'),
                         ('https://127.0.0.1:8080', '127.0.0.1:8080'),
                         ('http://evil.example', '127.0.0.1:8080'),
                         ('null', '127.0.0.1:8080'), (None, '127.0.0.1:8080'),
                         ('', '127.0.0.1:8080')):
        assert access.origin_refusal(origin, host) is not None, (origin, host)


def test_a_given_token_is_required_on_loopback_too():
    access = Access('localhost', PORT, token='s3cret-Token')
    assert access.token and access.url() == 'http://localhost:8080/?token=s3cret-Token'
    assert not access.token_valid(None, None, None)
    assert not access.token_valid('s3cret-token', 's3cret-Token ', 'é')
    assert access.token_valid(None, 's3cret-Token', None)
    # The URL quotes what a query would misread (aiohttp gives the query back unquoted).
    assert Access('::1', PORT, token='a&b#c%').url() == 'http://[::1]:8080/?token=a%26b%23c%25'


def test_beyond_loopback_a_random_token_is_required():
    access = Access('10.1.2.3', PORT)
    other = Access('10.1.2.3', PORT)
    assert access.token and access.token != other.token
    assert len(access.token) >= 40                  # token_urlsafe(32): 256 bits
    assert access.url() == f'http://10.1.2.3:8080/?token={access.token}'
    assert not access.token_valid(None, '', None)
    assert not access.token_valid(other.token)
    assert not access.token_valid(access.token[:-1])
    assert access.token_valid(None, None, access.token)
    assert access.host_refusal('10.1.2.3:8080') is None
    assert access.host_refusal('localhost:8080') is None
    assert access.host_refusal('10.1.2.4:8080') is not None
    assert access.origin_refusal('http://10.1.2.3:8080', '10.1.2.3:8080') is None
    assert access.cookie == 'bolt_dashboard_token_8080'


def test_tokens_are_compared_in_constant_time(monkeypatch):
    seen = []

    def compare(a, b):
        seen.append((a, b))
        return a == b
    monkeypatch.setattr(security.hmac, 'compare_digest', compare)
    access = Access('10.1.2.3', PORT, token='abc')
    assert access.token_valid('abd', 'abc') and seen == [(b'abd', b'abc'), (b'abc', b'abc')]


def test_a_wildcard_bind_takes_typed_addresses_but_not_names():
    access = Access('0.0.0.0', PORT)
    assert access.token
    assert access.url().startswith('http://127.0.0.1:8080/?token=')
    assert Access('::', PORT).url().startswith('http://[::1]:8080/?token=')
    for host in ('192.0.2.7:8080', '[fd00::2]:8080', 'localhost:8080'):
        assert access.host_refusal(host) is None, host
    for host in ('192.0.2.7:8081', 'bolt.lan:8080', 'evil.example:8080'):
        assert access.host_refusal(host) is not None, host


def test_listed_hosts_and_origins():
    access = Access('127.0.0.1', PORT, allowed_hosts=' bolt.lan , proxy.lan:443,,',
                    allowed_origins='https://proxy.lan, http://friend.example:3000')
    assert access.host_refusal('bolt.lan:8080') is None
    assert access.host_refusal('bolt.lan') is None           # a bare name: any port
    assert access.host_refusal('proxy.lan:443') is None
    assert access.host_refusal('proxy.lan:8080') is not None
    assert access.host_refusal('evil.example:8080') is not None
    assert access.origin_refusal('https://proxy.lan', 'proxy.lan:443') is None
    assert access.origin_refusal('https://proxy.lan:443', 'bolt.lan') is None
    assert access.origin_refusal('http://friend.example:3000', '127.0.0.1:8080') is None
    assert access.origin_refusal('http://friend.example', '127.0.0.1:8080') is not None
    assert access.origin_refusal('http://proxy.lan', '127.0.0.1:8080') is not None


def _settings(**kw):
    return dict({'allowed_hosts': '', 'allowed_origins': '', 'token': ''}, **kw)


@pytest.mark.parametrize('values, reason', [
    (_settings(allowed_hosts='ok.lan, bad/host'), "allowed_hosts: 'bad/host' is not a host"),
    (_settings(allowed_origins='http://a:1,ftp://b'), "allowed_origins: 'ftp://b' is not an"),
    (_settings(allowed_origins='*'), "allowed_origins: '*' is not an origin"),
    (_settings(token='two words'), 'token must be printable ASCII without spaces')])
def test_check_settings_names_the_parameter(values, reason):
    with pytest.raises(ParameterError, match='^' + reason.replace('*', r'\*')):
        check_settings(values)
    good = _settings(allowed_hosts='a.lan,b.lan:81', allowed_origins='https://x', token='t-1')
    assert check_settings(good) is good


def test_header_token():
    assert security.header_token('token abc') == 'abc'
    assert security.header_token('Bearer abc') == 'abc'
    assert security.header_token('Basic abc') is None
    assert security.header_token(None) is None and security.header_token('token ') is None
