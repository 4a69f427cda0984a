"""The study on Dask: an external scheduler gives the same numbers as the local cluster,
failed cases are recorded and re-run by --resume, Ctrl-C keeps what was done.

Everything listens on 127.0.0.1 only (``dask scheduler --no-dashboard`` still serves HTTP on
0.0.0.0:8787 unless given ``--dashboard-address``).
"""

import csv
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

import numpy as np

import bolt_vib_ros.core as core
from bolt_vib_ros.study import cli as study

from conftest import REPO, subprocess_env as _env

BIN = os.path.dirname(sys.executable)
SMALL = ['--cycles', '400', '--no-early-stop', '--quiet']


def _rows(path):
    with open(path, newline='') as fh:
        return list(csv.DictReader(fh))


def _free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _without_wall(rows):
    return [{k: v for k, v in r.items() if k != 'wall_s'} for r in rows]


def _series(folder):
    """Per-cycle values of every run file (without the metadata line: wall time, pid)."""
    out = {}
    for name in sorted(os.listdir(folder / 'cycles')):
        with open(folder / 'cycles' / name) as fh:
            out[name] = fh.read().split('\n', 1)[1]
    return out


def test_scheduler_and_worker_on_loopback_give_the_local_results(tmp_path):
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    logs = open(tmp_path / 'dask.log', 'w')
    scheduler = subprocess.Popen(
        [os.path.join(BIN, 'dask'), 'scheduler', '--host', '127.0.0.1', '--port', str(port),
         '--no-dashboard', '--dashboard-address', '127.0.0.1:0'], stdout=logs,
        stderr=subprocess.STDOUT, env=_env(), cwd=REPO)
    worker = subprocess.Popen(
        [os.path.join(BIN, 'dask'), 'worker', address, '--host', '127.0.0.1', '--nworkers', '1',
         '--nthreads', '1', '--no-dashboard', '--dashboard-address', '127.0.0.1:0'],
        stdout=logs, stderr=subprocess.STDOUT, env=_env(), cwd=REPO)
    try:
        remote = tmp_path / 'remote'
        assert study.main(['--preloads', '20,45', '--scheduler', address, '--out', str(remote)]
                          + SMALL) == 0
    finally:
        for proc in (worker, scheduler):
            proc.send_signal(signal.SIGINT)
        for proc in (worker, scheduler):
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
        logs.close()
    local = tmp_path / 'local'
    assert study.main(['--preloads', '20,45', '--workers', '1', '--out', str(local)]
                      + SMALL) == 0
    remote_rows = _rows(remote / 'results.csv')
    assert len(remote_rows) == 2 and all(r['status'] == 'ok' for r in remote_rows)
    assert _without_wall(remote_rows) == _without_wall(_rows(local / 'results.csv'))
    assert _series(remote) == _series(local)
    assert len(_series(local)) == 4    # dt and dt/2 of each case
    # One worker process ran every case (the numba kernels were loaded once, not per case).
    pids = set()
    for name in os.listdir(remote / 'cycles'):
        with open(remote / 'cycles' / name) as fh:
            pids.add(json.loads(fh.readline()[2:])['pid'])
    assert len(pids) == 1
    meta = json.loads((remote / 'study.json').read_text())
    assert len(meta['workers']) == 1 and meta['workers'][0]['pid'] in pids


def test_failing_case_is_recorded_and_resume_reruns_only_it(tmp_path, monkeypatch):
    real = core.simulate
    calls = []

    def failing(params, **kw):
        if kw.get('cycles') == 400:
            calls.append(params.preload)
        if params.preload == 30.0:
            raise RuntimeError('injected failure')
        return real(params, **kw)

    monkeypatch.setattr(core, 'simulate', failing)
    out = tmp_path / 'out'
    argv = ['--preloads', '20,30,40', '--workers', '1', '--in-process', '--out', str(out)]
    assert study.main(argv + SMALL) == 0
    first = _rows(out / 'results.csv')
    assert [r['status'] for r in first] == ['ok', 'error', 'ok']
    assert 'RuntimeError: injected failure' in first[1]['error']
    assert sorted(calls) == [20.0, 20.0, 30.0, 30.0, 40.0, 40.0]

    def counting(params, **kw):
        if kw.get('cycles') == 400:
            calls.append(params.preload)
        return real(params, **kw)

    monkeypatch.setattr(core, 'simulate', counting)
    calls.clear()
    assert study.main(['--resume', str(out), '--in-process', '--quiet']) == 0
    assert calls == [30.0, 30.0]
    final = _rows(out / 'results.csv')
    assert [r['status'] for r in final] == ['ok', 'ok', 'ok']
    assert final[0] == first[0] and final[2] == first[2]
    # The re-run case has what the core gives for it directly.
    direct = real(core.BoltParameters(preload=30.0), cycles=400, dt=1e-6)
    assert float(final[1]['steady_clamp_force_N']) == direct.steady.clamp_force
    # A one-parameter sweep gets a figure of the steady clamp force against it, in colour.
    import matplotlib.image
    img = matplotlib.image.imread(out / 'steady_vs_preload.png')[..., :3]
    assert (np.ptp(img, axis=-1) > 0.3).sum() > 200


def test_a_teardown_that_times_out_does_not_fail_the_study(tmp_path, monkeypatch, capsys):
    """Closing the local cluster timed out on a loaded machine (TimeoutError is an OSError,
    which the command reports as a failed study): the study ran to the end, so it exits 0
    with every row written and says that closing failed."""
    from bolt_vib_ros.study import execute
    real = execute.start_client

    def slow_to_close(*args, **kwargs):
        client, cluster = real(*args, **kwargs)
        close = cluster.close

        def timing_out():
            close()
            raise TimeoutError('cluster did not close within 1 s')
        cluster.close = timing_out
        return client, cluster
    monkeypatch.setattr(execute, 'start_client', slow_to_close)
    out = tmp_path / 'out'
    argv = ['--preloads', '20,40', '--workers', '1', '--in-process', '--out', str(out)]
    assert study.main(argv + SMALL) == 0
    assert [r['status'] for r in _rows(out / 'results.csv')] == ['ok', 'ok']
    assert 'closing the Dask LocalCluster failed (TimeoutError' in capsys.readouterr().out


def test_ctrl_c_keeps_finished_cases_and_resume_completes(tmp_path):
    out = tmp_path / 'out'
    # Ten cases of about 1.3 s each: with six, under a load of 4 on 2 cores, the worker had
    # finished them all while the starved client wrote its first row, and the Ctrl-C came after
    # the study had ended (exit 0, every row written).
    preloads = [20.0 + 3.0 * i for i in range(10)]
    # A terminal starts a foreground command with SIGINT at its default. This process may not
    # have it so: in whole-suite runs its SIGINT and SIGQUIT were ignored at the OS level
    # (SigIgn 0x81001006 in the child; Python's own table still said default_int_handler),
    # the child inherited that and ran to the end. So the child resets it first, as a shell.
    cmd = [sys.executable, '-c', 'import runpy, signal, sys; '
           'signal.signal(signal.SIGINT, signal.default_int_handler); '
           'sys.argv[0] = "study"; runpy.run_module("bolt_vib_ros.study", '
           'run_name="__main__")', '--preloads',
           ','.join(f'{p:g}' for p in preloads), '--cycles', '3000', '--no-early-stop',
           '--no-check-dt', '--workers', '1',
           '--progress', 'lines', '--progress-interval', '1', '--out', str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env(), cwd=REPO, start_new_session=True)
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:
            path = out / 'results.csv'
            if path.exists() and len(path.read_text().splitlines()) >= 2:
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.communicate()
        # What the study had written and how it handles SIGINT when the signal left (for the
        # message if it does not stop: twice in loaded suites it ran to the end, exit 0).
        with open(f'/proc/{proc.pid}/status') as fh:
            seen = dict(rows=len((out / 'results.csv').read_text().splitlines()) - 1,
                        **{k: v.strip() for k, v in (line.split(':', 1) for line in fh)
                           if k in ('SigBlk', 'SigIgn', 'SigCgt')})
        # Ctrl-C in a terminal: SIGINT to the whole process group (workers too).
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, (seen, stdout[-1500:], stderr[-1500:])
    assert f'continue with --resume {out}' in stdout
    assert 'Traceback' not in stderr, stderr
    kept = [r for r in _rows(out / 'results.csv') if r['status'] == 'ok']
    assert 1 <= len(kept) < len(preloads)
    # Plain progress lines in a log, never carriage-return fragments.
    assert '\r' not in stderr and 'study: ' in stderr
    assert study.main(['--resume', str(out), '--in-process', '--quiet']) == 0
    final = _rows(out / 'results.csv')
    assert [float(r['preload']) for r in final] == preloads
    assert all(r['status'] == 'ok' for r in final)
    by_id = {r['id']: r for r in final}
    for r in kept:
        assert by_id[r['id']] == r


def test_diverging_case_is_recorded_and_the_others_finish(tmp_path):
    # 20,000 m/s^2 at 50 Hz (w_0 = 0.2 m) diverges in the first cycle (docs/node.md).
    out = tmp_path / 'out'
    assert study.main(['--levels', '750,20000', '--frequency', '50', '--cycles', '20',
                       '--no-check-dt', '--workers', '1', '--in-process', '--quiet',
                       '--out', str(out)]) == 0
    rows = _rows(out / 'results.csv')
    assert [r['status'] for r in rows] == ['ok', 'diverged']
    assert rows[1]['error'].startswith('diverged after') and rows[1]['steady_clamp_force_N'] == ''
    assert float(rows[0]['steady_clamp_force_N']) > 0 and int(rows[0]['cycles']) == 20
    # A diverged case is final: --resume does not run it again.
    assert study.main(['--resume', str(out), '--in-process', '--quiet']) == 0
    assert _rows(out / 'results.csv') == rows


def test_early_stop_on_a_plateau_is_run_again_in_full(tmp_path, monkeypatch, capsys):
    """dt and dt/2 disagreeing after an early stop: both run again for all cycles.

    The injected early stop at dt is the 250 m/s^2 case in miniature: it stops after 300 of
    400 cycles on a value 0.5 N above where the full run settles (the real one held
    17.37 N for 4,500 cycles at dt = 5e-7 s, then dropped to 16.86 N).
    """
    from dataclasses import replace
    real = core.simulate
    calls = []

    def plateau(params, **kw):
        if kw.get('cycles') != 400:                   # the workers' warm-up run
            return real(params, **kw)
        calls.append((kw['dt'], kw['stop_when_settled']))
        res = real(params, **dict(kw, stop_when_settled=False))
        if kw['stop_when_settled'] and kw['dt'] == 1e-6:
            return replace(res, cycles=res.cycles[:300],
                           steady=replace(res.steady, clamp_force=res.steady.clamp_force + 0.5))
        return res

    monkeypatch.setattr(core, 'simulate', plateau)
    out = tmp_path / 'out'
    assert study.main(['--preloads', '20', '--cycles', '400', '--workers', '1', '--in-process',
                       '--out', str(out)]) == 0
    assert sorted(calls) == sorted([(1e-6, True), (5e-7, True), (1e-6, False), (5e-7, False)])
    assert re.search(r'differ by -0\.5\d\d N after an early stop \(300 cycles',
                     capsys.readouterr().err)
    (row,) = _rows(out / 'results.csv')
    assert int(row['cycles']) == 400 and abs(float(row['half_dt_diff_N'])) < 0.1
    direct = real(core.BoltParameters(preload=20.0), cycles=400, dt=1e-6)
    assert float(row['steady_clamp_force_N']) == direct.steady.clamp_force
