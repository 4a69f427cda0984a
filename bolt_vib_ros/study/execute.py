"""A study's cases on Dask distributed: one task per run (dt, and dt/2 with the check), each
result written as it arrives (:mod:`.files`) so that an interrupted study keeps what was done.
"""

import logging
import math
import os
import signal
import socket
import sys
import threading
import time

import numpy as np

from bolt_vib_ros.study.files import (
    CYCLE_COLUMNS, FINAL_STATUSES, RESULT_COLUMNS, append_rows, case_row, final_window_means,
    format_series, read_results, rewrite_results, runs_of, saved_runs, write_mcap, write_run)
from bolt_vib_ros.study.report import fmt_value

#: Dask event topic of the per-run progress messages ``(run key, done cycles, total)``.
PROGRESS_TOPIC = 'bolt_vib_ros.study.cli.progress'


def warm_worker(method):
    """Import the core and run two cycles (loads or compiles the kernels once per worker):
    ``host``, ``pid``, ``import_s`` and ``first_run_s`` (wall s)."""
    t0 = time.perf_counter()
    from bolt_vib_ros.core import BoltParameters, simulate
    t1 = time.perf_counter()
    simulate(BoltParameters(), cycles=2, method=method)
    return dict(host=socket.gethostname(), pid=os.getpid(), import_s=t1 - t0,
                first_run_s=time.perf_counter() - t1)


def _result(task, **values):
    """A run's result dict before (or instead of) its integration."""
    return dict(dict(key=task['key'], case=task['case'], role=task['role'], dt=task['dt'],
                     status='ok', error='', steady=None, cycles=0,
                     final_clamp_force=float('nan'), body='', final={}, wall=0.0,
                     host=socket.gethostname(), pid=os.getpid(), samples=None), **values)


def run_one(task):
    """Integrate one run, a Dask task (:func:`_task` in, :func:`_result` out; ``body``: the
    per-cycle CSV text, formatted here so that the client only writes it)."""
    started = time.perf_counter()
    from distributed import get_worker
    out, worker, last = _result(task), get_worker(), [0.0]

    def progress(done, total):
        now = time.perf_counter()
        if now - last[0] > 0.5 or done >= total:
            last[0] = now
            worker.log_event(PROGRESS_TOPIC, (task['key'], int(done), int(total)))

    try:
        from bolt_vib_ros.core import BoltParameters, CYCLE, simulate
        result = simulate(BoltParameters(**task['params']), cycles=task['cycles'],
                          dt=task['dt'], progress=progress,
                          stop_when_settled=task['early_stop'], method=task['method'],
                          sample_rate=task['sample_rate'],
                          excitation=task['excitation'])
        series = np.ascontiguousarray(result.cycles[:, [CYCLE.index(n) for n in CYCLE_COLUMNS]])
        out.update(window=result.window, cycles=int(series.shape[0]),
                   samples=result.samples if task['sample_rate'] > 0 else None,
                   final=final_window_means(series), body=format_series(series))
        if out['cycles']:
            out['final_clamp_force'] = float(result.cycle_clamp_force[-1])
        if result.diverged:
            out.update(status='diverged', error=f'diverged after {out["cycles"]} cycles')
        elif result.steady is None:
            out.update(status='error', error='no complete cycle')
        else:
            out['steady'] = dict(result.steady.__dict__)
    except Exception as exc:  # noqa: BLE001 - recorded in the case's row, the study goes on
        out.update(status='error', error=f'{type(exc).__name__}: {exc}')
    out['wall'] = time.perf_counter() - started
    return out


def start_client(scheduler=None, workers=None, in_process=False, security=None):
    """(client, cluster or None): connected to ``scheduler`` (``tls://`` with ``security``),
    else to a local cluster of ``workers`` processes (threads with ``in_process``);
    ConnectionError if the scheduler cannot be used."""
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            return Client(scheduler, security=security, timeout='30s'), None
        except OSError as exc:
            hint = ('; a scheduler that requires TLS refuses a client without a certificate '
                    'its CA signed (--scheduler tls://, --tls-ca-file, --tls-cert, --tls-key)')
            raise ConnectionError(f'cannot use the Dask scheduler {scheduler}: '
                                  f'{type(exc).__name__}: {exc}{hint}') from None
    # Workers inherit SIGINT ignored: only this process should stop on a terminal's Ctrl-C.
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if not in_process else None
    try:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=not in_process, dashboard_address='127.0.0.1:0',
                               silence_logs=logging.ERROR,
                               **({} if in_process else {'host': '127.0.0.1'}))
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    return Client(cluster), cluster


def close_client(client, cluster):
    """Close the client, then the local cluster. A failure to close (a timeout) is logged, not
    raised: every result is on disk by then, and the exit code is about the study alone."""
    for part in (p for p in (client, cluster) if p is not None):
        try:
            part.close()
        except Exception as exc:        # noqa: BLE001 (any teardown error, logged)
            print(f'study: closing the Dask {type(part).__name__} failed ({type(exc).__name__}: '
                  f'{exc}); the results are written')


def warm_workers(client, method):
    """:func:`warm_worker` on one worker (it compiles a cold kernel cache), then on the rest
    (they load that cache); ``{address: cost dict}``."""
    client.wait_for_workers(1, timeout=60)
    addresses = sorted(client.scheduler_info(n_workers=-1)['workers'])
    costs = client.run(warm_worker, method, workers=addresses[:1])
    if len(addresses) > 1:
        costs.update(client.run(warm_worker, method, workers=addresses[1:]))
    return costs


class Progress:
    """Progress over cases and simulated cycles: two tqdm bars (``'bar'``, a terminal), a
    plain line every ``interval`` s (``'lines'``, a log) or nothing (``'off'``)."""

    def __init__(self, n_cases, n_cycles, mode='auto', interval=30.0, stream=None):
        self.stream = stream or sys.stderr
        if mode == 'auto':
            mode = 'bar' if getattr(self.stream, 'isatty', lambda: False)() else 'lines'
        self.mode, self.n_cases, self.interval = mode, n_cases, interval
        self.n_cycles = max(int(n_cycles), 1)
        self.cases = self.cycles = 0
        self.started = self._last_line = time.perf_counter()
        self._bars = ()
        if mode == 'bar':
            from tqdm import tqdm
            kw = dict(file=self.stream, dynamic_ncols=True)
            self._bars = (tqdm(total=n_cases, desc='cases', unit='case', position=0, **kw),
                          tqdm(total=self.n_cycles, desc='cycles', unit='cyc', unit_scale=True,
                               position=1, **kw))

    def set(self, cases, cycles):
        cycles = min(int(cycles), self.n_cycles)
        for bar, n in zip(self._bars, (cases - self.cases, cycles - self.cycles)):
            bar.update(n)
        self.cases, self.cycles = cases, cycles
        now = time.perf_counter()
        if self.mode == 'lines' and now - self._last_line >= self.interval:
            self._last_line = now
            self.line()

    def add_cycles(self, n):
        """More cycles to run (a case run again in full)."""
        self.n_cycles += int(n)
        if self._bars:
            self._bars[1].total = self.n_cycles
            self._bars[1].refresh()

    def line(self):
        elapsed = time.perf_counter() - self.started
        frac = self.cycles / self.n_cycles
        eta = f', about {elapsed * (1 - frac) / frac:.0f} s left' if frac > 0.01 else ''
        print(f'study: {self.cases}/{self.n_cases} cases, {self.cycles}/{self.n_cycles} '
              f'cycles ({100 * frac:.0f} %), {elapsed:.0f} s{eta}', file=self.stream,
              flush=True)

    def note(self, text):
        if self._bars:
            self._bars[0].write(text, file=self.stream)
        elif self.mode != 'off':
            print(text, file=self.stream, flush=True)

    def close(self):
        for bar in self._bars:
            bar.close()
        if self.mode == 'lines':
            self.line()


def _task(case, role, dt, early_stop, mcap_rate):
    """The Dask task of one run of ``case`` (see :func:`run_one`)."""
    key = f"bolt-{case['id']}-{role.replace('/', '')}" + ('' if early_stop else '-full')
    return dict(key=key, case=case['id'], role=role, params=case['params'], dt=dt,
                cycles=case['cycles'], method=case['method'], early_stop=early_stop,
                sample_rate=mcap_rate if role == 'dt' else 0.0,
                excitation=case.get('excitation') or None)


def _describe(case, row):
    point = ', '.join(f'{n}={fmt_value(v)}'
                      for n, v in {**case['swept'], **case['varied']}.items())
    head = f"case {case['index']} ({point or 'base'})"
    if row['status'] != 'ok':
        return f"{head}: {row['status'].upper()}: {row['error']}"
    half = ('' if math.isnan(row['half_dt_clamp_force_N'])
            else f", dt/2 {row['half_dt_clamp_force_N']:.3f} N"
                 f"{' converged' if row['converged'] else ' NOT converged'}")
    return (f"{head}: F_ss {row['steady_clamp_force_N']:.3f} +- {row['plusminus_N']:.3f} N "
            f"({row['change_pct']:+.1f} %), steady after {row['cycles_to_steady']} of "
            f"{row['cycles']} cycles{half}, {row['wall_s']:.1f} s")


class _Book:
    """The cases still waiting for runs; a case's row is written once all its runs are in."""

    def __init__(self, path, tol, param_names, mcap_rate):
        self.path, self.tol, self.names, self.mcap_rate = path, tol, param_names, mcap_rate
        self.columns = RESULT_COLUMNS + tuple(param_names)
        self.rows, self.pending = {}, {}     # pending: case id -> (case, {role: result})

    def record(self, case, row):
        self.rows[case['id']] = row
        append_rows(self.path, self.columns, [row])
        self.pending.pop(case['id'], None)

    def settle(self, case_id, note):
        """(row, []) once all the case's runs are in, (None, []) before; (None, tasks) when dt
        and dt/2 disagree after an early stop (maybe a metastable plateau): both run in full."""
        case, have = self.pending[case_id]
        if len(have) < len(runs_of(case)):
            return None, []
        row = case_row(case, have, self.tol, self.names)
        if (case['early_stop'] and case['check_dt'] and row['status'] == 'ok'
                and not row['converged'] and any(r['cycles'] < case['cycles']
                                                 for r in have.values())):
            note(f"study: case {case['index']}: dt and dt/2 differ by "
                 f"{row['half_dt_diff_N']:+.3f} N after an early stop ({row['cycles']} cycles "
                 f"at dt); running both for all {case['cycles']} cycles")
            have.clear()
            return None, [_task(case, role, dt, False, self.mcap_rate)
                          for role, dt in runs_of(case)]
        self.record(case, row)
        return row, []


def execute(cases, out_dir, param_names, args, security=None):
    """Run every case not already finished in ``out_dir`` as the command's options ``args``
    say, writing files as results arrive. Returns (every case's row as text, earlier ones
    included; the session: times, counts, throughputs, workers' start costs, interrupted)."""
    os.makedirs(os.path.join(out_dir, 'cycles'), exist_ok=True)
    path = os.path.join(out_dir, 'results.csv')
    book = _Book(path, args.converged_tol, param_names, args.mcap)
    old_rows = read_results(path)
    if old_rows and tuple(old_rows[0]) != book.columns:
        raise ValueError(f'{path} has other columns than this study writes; use a new --out')
    append_rows(path, book.columns, [])     # the header of a new study
    finished = {r['id'] for r in old_rows if r['status'] in FINAL_STATUSES}
    tasks, reused = [], 0
    for case in cases:
        if case['id'] in finished:
            continue
        if case['invalid'] is not None:
            book.record(case, case_row(case, {}, book.tol, param_names))
            continue
        have, todo = saved_runs(out_dir, case)
        reused += len(have)
        tasks += [_task(case, role, dt, case['early_stop'], args.mcap) for role, dt in todo]
        book.pending[case['id']] = (case, have)
    for cid in list(book.pending):     # the cases whose runs were all on disk already
        tasks += book.settle(cid, print)[1]
    nan = float('nan')
    session = dict(wall_s=0.0, simulated_s=0.0, runs=0, throughput_sim_s_per_wall_s=nan,
                   startup_s=0.0, throughput_after_startup=nan, client_write_s=0.0,
                   skipped_cases=len(finished), reused_runs=reused, workers=[],
                   dashboard=None, interrupted=False)
    started = time.perf_counter()
    client = cluster = None
    try:
        if tasks:
            client, cluster = start_client(args.scheduler, args.workers, args.in_process,
                                           security)
            _collect(client, tasks, book, out_dir, args, session, started)
    finally:
        close_client(client, cluster)
    wall, simulated = time.perf_counter() - started, session['simulated_s']
    busy = wall - session['startup_s']
    session.update(wall_s=wall, throughput_sim_s_per_wall_s=simulated / wall if wall > 0 else nan,
                   throughput_after_startup=simulated / busy if busy > 0 else nan)
    all_rows = old_rows + list(book.rows.values())
    return (rewrite_results(path, book.columns, all_rows) if all_rows else []), session


def _collect(client, tasks, book, out_dir, args, session, started):
    """Warm the workers, submit ``tasks`` (longest first), write each result as it arrives."""
    from distributed import as_completed
    session['dashboard'] = client.dashboard_link
    print(f'study: Dask scheduler {client.scheduler.address}, '
          f"{len(client.scheduler_info(n_workers=-1)['workers'])} worker(s), "
          f'dashboard {client.dashboard_link}')
    tasks.sort(key=lambda t: (-t['cycles'] / t['dt'], t['key']))
    costs = warm_workers(client, tasks[0]['method'])
    session.update(workers=list(costs.values()), startup_s=time.perf_counter() - started)
    imp, first = ([c[k] for c in costs.values()] for k in ('import_s', 'first_run_s'))
    print(f'study: per-worker start cost (import, first run incl. numba cache load): '
          f'{min(imp):.2f}-{max(imp):.2f} s, {min(first):.2f}-{max(first):.2f} s '
          f"over {len(costs)} worker(s); cluster ready in {session['startup_s']:.1f} s")
    done_cycles = {}
    lock = threading.Lock()

    def on_progress(event):
        _, (key, done, _total) = event
        with lock:
            done_cycles[key] = max(done_cycles.get(key, 0), done)

    client.subscribe_topic(PROGRESS_TOPIC, on_progress)
    progress = Progress(len(book.pending), sum(t['cycles'] for t in tasks),
                        'off' if args.quiet else args.progress, args.progress_interval)
    submitted, ac = {}, as_completed()      # task key -> (task, future)

    def submit(task, priority):
        fut = client.submit(run_one, task, key=task['key'], pure=False, priority=priority)
        submitted[task['key']] = task, fut
        ac.add(fut)

    for i, task in enumerate(tasks):
        submit(task, len(tasks) - i)
    try:
        while not ac.is_empty():
            for fut in ac.next_batch(block=False):
                task = submitted[fut.key][0]
                if fut.status == 'finished':
                    res = fut.result()
                else:
                    exc = fut.exception()
                    res = _result(task, status='error', error=f'{type(exc).__name__}: {exc}',
                                  host='', pid=-1)
                fut.release()
                t_write = time.perf_counter()
                write_run(out_dir, res)
                try:
                    write_mcap(out_dir, task, res.pop('samples', None))
                except (OSError, ValueError) as exc:
                    print(f"study: {task['case']}: MCAP not written: {exc}")
                session['client_write_s'] += time.perf_counter() - t_write
                session['runs'] += 1
                session['simulated_s'] += res['cycles'] * res.get(
                    'window', 1.0 / task['params']['frequency'])
                with lock:
                    done_cycles[task['key']] = task['cycles']
                case, have = book.pending[task['case']]
                have[task['role']] = res
                row, again = book.settle(case['id'], progress.note)
                for t in again:
                    submit(t, len(tasks))
                    progress.add_cycles(t['cycles'])
                if row is not None:
                    progress.note(_describe(case, row))
            with lock:
                cycles_now = sum(done_cycles.values())
            progress.set(progress.n_cases - len(book.pending), cycles_now)
            time.sleep(0.2)
    except KeyboardInterrupt:
        session['interrupted'] = True
        for _, fut in submitted.values():
            fut.cancel()
    finally:
        progress.close()
