"""The study on a Dask cluster that requires TLS: a scheduler and a worker on 127.0.0.1 with a
self-signed certificate made here (openssl). With the certificate the study's results are
those of a local run; a client without it is refused with a message, and a missing or
unreadable TLS file stops the command before anything runs (exit status 2).
"""

import os
import shutil
import socket
import subprocess
import sys

import dask
import pytest

from bolt_vib_ros.study import cli as study

from conftest import REPO, subprocess_env as _env
from test_study_dask import _rows, _series, _without_wall

BIN = os.path.dirname(sys.executable)
SMALL = ['--preloads', '20', '--cycles', '300', '--no-early-stop', '--quiet', '--no-plot']


def _certificate(folder, name):
    """A self-signed certificate and its key (PEM files), as `Security.temporary` makes."""
    cert, key = str(folder / f'{name}.pem'), str(folder / f'{name}.key')
    subprocess.run(['openssl', 'req', '-x509', '-newkey', 'ec', '-pkeyopt',
                    'ec_paramgen_curve:prime256v1', '-nodes', '-days', '1', '-subj',
                    f'/CN={name}', '-keyout', key, '-out', cert], check=True,
                   capture_output=True, timeout=60)
    return cert, key


@pytest.fixture(scope='module')
def tls_cluster(tmp_path_factory):
    """(address, CA file, certificate, key) of a scheduler and one worker requiring TLS."""
    if shutil.which('openssl') is None:
        pytest.skip('openssl (the command) is needed to make the test certificates')
    folder = tmp_path_factory.mktemp('tls')
    cert, key = _certificate(folder, 'bolt-cluster')
    tls = ['--tls-ca-file', cert, '--tls-cert', cert, '--tls-key', key]
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    address = f'tls://127.0.0.1:{port}'
    quiet = ['--no-dashboard', '--dashboard-address', '127.0.0.1:0']   # its HTTP server too
    logs = open(folder / 'dask.log', 'w')
    procs = [subprocess.Popen(cmd, stdout=logs, stderr=subprocess.STDOUT, env=_env(), cwd=REPO)
             for cmd in ([os.path.join(BIN, 'dask'), 'scheduler', '--host', '127.0.0.1',
                          '--port', str(port), '--protocol', 'tls'] + quiet + tls,
                         [os.path.join(BIN, 'dask'), 'worker', address, '--host', '127.0.0.1',
                          '--nworkers', '1', '--nthreads', '1'] + quiet + tls)]
    try:
        yield address, cert, cert, key
    finally:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        logs.close()


def test_tls_cluster_gives_the_local_results(tls_cluster, tmp_path):
    address, ca, cert, key = tls_cluster
    remote = tmp_path / 'remote'
    assert study.main(SMALL + ['--scheduler', address, '--tls-ca-file', ca, '--tls-cert', cert,
                               '--tls-key', key, '--out', str(remote)]) == 0
    local = tmp_path / 'local'
    assert study.main(SMALL + ['--in-process', '--out', str(local)]) == 0
    rows = _rows(remote / 'results.csv')
    assert len(rows) == 1 and rows[0]['status'] == 'ok'
    assert _without_wall(rows) == _without_wall(_rows(local / 'results.csv'))
    assert _series(remote) == _series(local) and len(_series(local)) == 2


@pytest.mark.parametrize('how, cause', [
    ('tcp', 'Connection reset'),               # no TLS at all
    ('foreign', 'SSL'),                        # a certificate the cluster's CA did not sign
])
def test_client_without_the_certificate_is_refused(tls_cluster, tmp_path, capsys, how, cause):
    address, ca, _, _ = tls_cluster
    if how == 'tcp':
        argv = ['--scheduler', address.replace('tls://', 'tcp://')]
    else:
        cert, key = _certificate(tmp_path, 'intruder')
        argv = ['--scheduler', address, '--tls-ca-file', ca, '--tls-cert', cert,
                '--tls-key', key]
    # Client(timeout='30s') bounds a hang; a refusal is told by its cause, not a time-out.
    assert study.main(SMALL + argv + ['--out', str(tmp_path / 'out')]) == 2
    message = capsys.readouterr().err
    assert f'cannot use the Dask scheduler {argv[1]}' in message and cause in message, message
    assert 'Timed out' not in message
    assert not os.path.exists(tmp_path / 'out' / 'cycles') or not os.listdir(
        tmp_path / 'out' / 'cycles')


def test_tls_files_are_checked_before_anything_runs(tmp_path, capsys):
    def refused(argv):
        assert study.main(SMALL + argv + ['--out', str(tmp_path / 'out')]) == 2
        assert not (tmp_path / 'out' / 'results.csv').exists()
        return capsys.readouterr().err

    tls = 'tls://127.0.0.1:1'
    with dask.config.set({'distributed.comm.tls.ca-file': None,
                          'distributed.comm.tls.client.cert': None}):
        assert 'TLS needs --tls-ca-file (or distributed.comm.tls.ca-file in the Dask config)' \
            in refused(['--scheduler', tls])
    assert '--tls-ca-file nothing.pem: cannot read it (No such file or directory)' in refused(
        ['--scheduler', tls, '--tls-ca-file', 'nothing.pem', '--tls-cert', 'nothing.pem'])
    assert 'are for --scheduler tls://HOST:PORT, not tcp://127.0.0.1:1' in refused(
        ['--scheduler', 'tcp://127.0.0.1:1', '--tls-cert', 'x.pem'])
    not_pem = tmp_path / 'x.pem'
    not_pem.write_text('not a certificate\n')
    assert 'not a PEM certificate and its key' in refused(
        ['--scheduler', tls, '--tls-ca-file', str(not_pem), '--tls-cert', str(not_pem)])


def test_tls_files_come_from_the_dask_config_when_not_given(tmp_path):
    cert, key = _certificate(tmp_path, 'configured') if shutil.which('openssl') else (None, None)
    if cert is None:
        pytest.skip('openssl (the command) is needed to make the test certificates')
    config = {'distributed.comm.tls.ca-file': cert, 'distributed.comm.tls.client.cert': cert,
              'distributed.comm.tls.client.key': key}
    args = study.build_parser().parse_args(['--scheduler', 'tls://127.0.0.1:1'])
    with dask.config.set(config):
        security = study.tls_security(args)
    assert (security.tls_ca_file, security.tls_client_cert, security.tls_client_key) == (
        cert, cert, key)
    assert security.require_encryption
    args = study.build_parser().parse_args(['--scheduler', 'tls://127.0.0.1:1',
                                            '--tls-key', key])
    with dask.config.set(dict(config, **{'distributed.comm.tls.client.key': 'elsewhere'})):
        assert study.tls_security(args).tls_client_key == key      # the option wins
