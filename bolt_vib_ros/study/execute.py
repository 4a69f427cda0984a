"""Running a study's cases on Dask distributed, writing each result as it arrives.

Every case (see :mod:`bolt_vib_ros.study.spec`) is one or two *runs*: the
integration at ``dt`` and, with the dt/2 check, at ``dt / 2``. Each run is one
Dask task (:func:`run_one`); the client writes its per-cycle values to
``cycles/<case id>_dt<dt>.csv`` when it arrives and the case's row to
``results.csv`` once all its runs are in, so an interrupted study keeps what
was done and ``--resume`` picks up from the files. A run that raises or
diverges is recorded with its status and error; the other runs go on.

Workers load the numba kernels from the on-disk cache (``cache=True``, keyed by
the core's sources): :func:`warm_worker` is run once per worker before any
case, first on one worker (which compiles if the cache is cold) and then on the
others, and reports the per-worker start cost.
"""

import csv
import io
import json
import logging
import math
import os
import signal
import socket
import sys
import threading
import time

import numpy as np

#: Dask event topic of the per-run progress messages ``(run key, done cycles, total)``.
PROGRESS_TOPIC = 'bolt_vib_ros.study.cli.progress'

#: Per-cycle columns written for every run (names of :data:`bolt_vib_ros.core.CYCLE`).
CYCLE_COLUMNS = ('cycle', 't_end', 'mean_clamp_force', 'min_clamp_force', 'max_clamp_force',
                 'mean_x', 'contact_thread', 'contact_head', 'contact_base', 'stick_thread',
                 'slip_thread', 'stick_head', 'slip_head')

#: Case statuses: ``ok`` (the dt run finished, finite), ``diverged`` (the dt run
#: diverged), ``error`` (a run raised or its worker was lost; re-run by --resume),
#: ``invalid`` (a Monte Carlo draw outside the parameter's range).
STATUSES = ('ok', 'diverged', 'error', 'invalid')
#: Statuses that --resume keeps (``error`` is retried).
FINAL_STATUSES = ('ok', 'diverged', 'invalid')

#: Result columns of results.csv, followed by one column per study parameter.
RESULT_COLUMNS = ('case', 'id', 'status', 'error', 'sample', 'steady_clamp_force_N',
                  'plusminus_N', 'change_pct', 'cycles_to_steady', 'time_to_steady_s',
                  'settled', 'cycles', 'final_clamp_force_N', 'half_dt_clamp_force_N',
                  'half_dt_diff_N', 'half_dt_settled', 'converged', 'contact_thread_final',
                  'contact_head_final', 'slip_thread_final', 'slip_head_final', 'wall_s')

#: Per-cycle fractions averaged over the final window into the row (``<name>_final``).
FINAL_FRACTIONS = ('contact_thread', 'contact_head', 'slip_thread', 'slip_head')


def final_window_means(series):
    """Means of :data:`FINAL_FRACTIONS` over the final window of a run's per-cycle values.

    The window is the steady-state detector's default, the last max(500, n / 10) cycles
    (all of them if fewer).
    """
    n = series.shape[0]
    if n == 0:
        return {name: float('nan') for name in FINAL_FRACTIONS}
    window = min(max(500, n // 10), n)
    tail = series[n - window:]
    return {name: float(tail[:, CYCLE_COLUMNS.index(name)].mean()) for name in FINAL_FRACTIONS}


def _current_worker():
    try:
        from distributed import get_worker
        return get_worker()
    except (ImportError, ValueError):
        return None


def warm_worker(method):
    """Import the core and run two cycles: loads (or compiles) the kernels once per worker.

    :returns: dict with ``host``, ``pid``, ``import_s`` and ``first_run_s`` (wall s).
    """
    t0 = time.perf_counter()
    from bolt_vib_ros.core import BoltParameters, simulate
    t1 = time.perf_counter()
    simulate(BoltParameters(), cycles=2, method=method)
    t2 = time.perf_counter()
    return dict(host=socket.gethostname(), pid=os.getpid(), import_s=t1 - t0,
                first_run_s=t2 - t1)


def run_one(task):
    """Integrate one run of a case (a Dask task; plain values in and out).

    :param task: dict with ``key``, ``case`` (id), ``role`` (``'dt'`` or ``'dt/2'``),
        ``params`` (every model parameter), ``dt`` (s), ``cycles``, ``method``,
        ``early_stop``, optionally ``sample_rate`` (Hz of returned samples, 0: none).
    :returns: dict with ``status`` (``ok``/``diverged``/``error``), ``error``,
        ``steady`` (dict of :class:`~bolt_vib_ros.core.SteadyState` or ``None``),
        ``cycles`` (run), ``final_clamp_force``, ``series`` ((n, len(CYCLE_COLUMNS))
        array, ``None`` once formatted), ``body`` (its CSV text, :func:`format_series`),
        ``final`` (:func:`final_window_means`), ``samples`` ((n, len(SAMPLE)) array or
        ``None``), ``wall`` (s), ``host``, ``pid``.
    """
    started = time.perf_counter()
    out = dict(key=task['key'], case=task['case'], role=task['role'], dt=task['dt'],
               status='ok', error='', steady=None, cycles=0, final_clamp_force=float('nan'),
               series=np.zeros((0, len(CYCLE_COLUMNS))), wall=0.0, final={},
               host=socket.gethostname(), pid=os.getpid(), samples=None)
    worker = _current_worker()
    last = [0.0]

    def progress(done, total):
        now = time.perf_counter()
        if worker is not None and (now - last[0] > 0.5 or done >= total):
            last[0] = now
            worker.log_event(PROGRESS_TOPIC, (task['key'], int(done), int(total)))

    try:
        from bolt_vib_ros.core import BoltParameters, CYCLE, simulate
        params = BoltParameters(**task['params'])
        result = simulate(params, cycles=task['cycles'], dt=task['dt'], progress=progress,
                          stop_when_settled=task['early_stop'], method=task['method'],
                          sample_rate=task.get('sample_rate', 0.0))
        if task.get('sample_rate', 0.0) > 0:
            out['samples'] = result.samples
        cols = [CYCLE.index(name) for name in CYCLE_COLUMNS]
        out['series'] = np.ascontiguousarray(result.cycles[:, cols])
        out['cycles'] = int(result.cycles.shape[0])
        out['final'] = final_window_means(out['series'])
        # Formatted here, on the worker, so that the client only writes text; the array
        # itself is not sent back.
        out['body'] = format_series(out['series'])
        out['series'] = None
        if out['cycles']:
            out['final_clamp_force'] = float(result.cycle_clamp_force[-1])
        if result.diverged:
            out['status'] = 'diverged'
            out['error'] = f'diverged after {out["cycles"]} cycles'
        elif result.steady is None:
            out['status'] = 'error'
            out['error'] = 'no complete cycle'
        else:
            out['steady'] = dict(result.steady.__dict__)
    except Exception as exc:  # noqa: BLE001 - recorded in the case's row, the study goes on
        out['status'] = 'error'
        out['error'] = f'{type(exc).__name__}: {exc}'
    out['wall'] = time.perf_counter() - started
    return out


# --- files ----------------------------------------------------------------------------------

def run_file(out_dir, case_id, dt):
    """Path of the per-cycle file of one run."""
    return os.path.join(out_dir, 'cycles', f'{case_id}_dt{dt:g}.csv')


def format_series(series):
    """CSV text (no header) of a run's per-cycle values, 9 significant digits."""
    if not series.size:
        return ''
    buf = io.StringIO()
    np.savetxt(buf, series, fmt='%.9g', delimiter=',')
    return buf.getvalue()


def _atomic_write(path, text):
    tmp = path + '.tmp'
    with open(tmp, 'w') as fh:
        fh.write(text)
    os.replace(tmp, path)


def write_run(out_dir, res):
    """Write one run's per-cycle values; the first line is its metadata as JSON."""
    meta = {k: res.get(k) for k in ('case', 'role', 'dt', 'status', 'error', 'steady',
                                    'cycles', 'final_clamp_force', 'final', 'wall', 'host',
                                    'pid')}
    buf = io.StringIO()
    buf.write('# ' + json.dumps(meta) + '\n')
    buf.write(','.join(CYCLE_COLUMNS) + '\n')
    body = res.get('body')
    if body is None:
        body = format_series(res['series'])
    buf.write(body)
    os.makedirs(os.path.join(out_dir, 'cycles'), exist_ok=True)
    _atomic_write(run_file(out_dir, res['case'], res['dt']), buf.getvalue())


def mcap_file(out_dir, case_id):
    """Path of the MCAP file of one case (``--mcap``)."""
    return os.path.join(out_dir, 'mcap', f'{case_id}.mcap')


def write_mcap(out_dir, task, samples):
    """Write a run's samples as the node's topics (nothing when ``samples`` is empty)."""
    if samples is None or not len(samples):
        return None
    from bolt_vib_ros.core import BoltParameters
    from bolt_vib_ros.record.mcap import write_samples
    os.makedirs(os.path.join(out_dir, 'mcap'), exist_ok=True)
    path = mcap_file(out_dir, task['case'])
    write_samples(path + '.tmp', samples, BoltParameters(**task['params']))
    os.replace(path + '.tmp', path)
    return path


def read_run(path):
    """Read a file written by :func:`write_run` back into a run result dict."""
    with open(path) as fh:
        first = fh.readline()
        if not first.startswith('# '):
            raise ValueError(f'{path}: not a study run file')
        res = json.loads(first[2:])
        fh.readline()
        body = fh.read()
    series = (np.loadtxt(io.StringIO(body), delimiter=',', ndmin=2) if body.strip()
              else np.zeros((0, len(CYCLE_COLUMNS))))
    res['series'] = series.reshape(-1, len(CYCLE_COLUMNS))
    return res


def _fmt(value):
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return '' if math.isnan(value) else repr(value)
    return '' if value is None else str(value)


class ResultsWriter:
    """Append one row per finished case to ``results.csv`` (flushed at once)."""

    def __init__(self, path, columns):
        self.path = path
        self.columns = tuple(columns)
        new = not os.path.exists(path) or os.path.getsize(path) == 0
        self._fh = open(path, 'a', newline='')
        self._writer = csv.writer(self._fh)
        if new:
            self._writer.writerow(self.columns)
            self._fh.flush()

    def write(self, row):
        self._writer.writerow([_fmt(row.get(c)) for c in self.columns])
        self._fh.flush()

    def close(self):
        self._fh.close()


def read_results(path):
    """Rows of an existing results.csv as dicts of text (``[]`` if there is none)."""
    if not os.path.exists(path):
        return []
    with open(path, newline='') as fh:
        return list(csv.DictReader(fh))


def rewrite_results(path, columns, rows):
    """Rewrite results.csv with one row per case id (the last one), in case order."""
    by_id = {}
    for row in rows:
        by_id[row['id']] = row
    ordered = sorted(by_id.values(), key=lambda r: int(r['case']))
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(columns)
    for row in ordered:
        writer.writerow([_fmt(row.get(c)) for c in columns])
    _atomic_write(path, buf.getvalue())
    return ordered


# --- a case's row ---------------------------------------------------------------------------

def case_row(case, runs, tol, param_names):
    """Combine a case's runs into its results.csv row (a dict keyed by the columns).

    :param runs: ``{'dt': result, 'dt/2': result}`` (``dt/2`` only with the check).
    :param tol: N; the two steady clamp forces must agree within it for ``converged``.
    """
    nan = float('nan')
    row = dict(case=case['index'], id=case['id'], status='ok', error='', sample=case['sample'],
               steady_clamp_force_N=nan, plusminus_N=nan, change_pct=nan, cycles_to_steady=-1,
               time_to_steady_s=nan, settled=False, cycles=0, final_clamp_force_N=nan,
               half_dt_clamp_force_N=nan, half_dt_diff_N=nan, half_dt_settled=False,
               converged=False, wall_s=0.0,
               **{name + '_final': nan for name in FINAL_FRACTIONS})
    for name in param_names:
        row[name] = case['dt'] if name == 'dt' else case['params'][name]
    if case['invalid'] is not None:
        row.update(status='invalid', error=case['invalid'])
        return row
    main = runs['dt']
    row['wall_s'] = sum(r['wall'] for r in runs.values())
    row['cycles'] = main['cycles']
    row['final_clamp_force_N'] = main['final_clamp_force']
    for name, value in (main.get('final') or {}).items():
        row[name + '_final'] = value
    errors = [f"{role}: {r['error']}" for role, r in runs.items() if r['status'] == 'error']
    if errors:
        row.update(status='error', error='; '.join(errors))
        return row
    if main['status'] == 'diverged':
        row.update(status='diverged', error=main['error'])
        return row
    st = main['steady']
    row.update(steady_clamp_force_N=st['clamp_force'], plusminus_N=st['plusminus'],
               change_pct=st['change_pct'], cycles_to_steady=st['cycles_to_steady'],
               time_to_steady_s=st['time_to_steady'], settled=bool(st['settled']))
    half = runs.get('dt/2')
    if half is not None:
        if half['status'] == 'diverged':
            row['error'] = 'dt/2 run diverged'
        else:
            hst = half['steady']
            row['half_dt_clamp_force_N'] = hst['clamp_force']
            row['half_dt_diff_N'] = hst['clamp_force'] - st['clamp_force']
            row['half_dt_settled'] = bool(hst['settled'])
            row['converged'] = bool(st['settled'] and hst['settled']
                                    and abs(row['half_dt_diff_N']) <= tol)
    return row


# --- progress -------------------------------------------------------------------------------

class Progress:
    """Progress over cases and simulated cycles.

    ``mode`` ``'bar'``: two tqdm bars updated in place (a terminal); ``'lines'``: one
    plain line every ``interval`` s (a log file); ``'off'``.
    """

    def __init__(self, n_cases, n_cycles, mode='auto', interval=30.0, stream=None):
        self.stream = stream or sys.stderr
        if mode == 'auto':
            mode = 'bar' if getattr(self.stream, 'isatty', lambda: False)() else 'lines'
        self.mode = mode
        self.n_cases = n_cases
        self.n_cycles = max(int(n_cycles), 1)
        self.interval = interval
        self.cases = 0
        self.cycles = 0
        self.started = time.perf_counter()
        self._last_line = self.started
        self._bars = None
        if mode == 'bar':
            from tqdm import tqdm
            self._bars = (
                tqdm(total=n_cases, desc='cases', unit='case', position=0, file=self.stream,
                     dynamic_ncols=True),
                tqdm(total=self.n_cycles, desc='cycles', unit='cyc', unit_scale=True,
                     position=1, file=self.stream, dynamic_ncols=True))

    def set(self, cases, cycles):
        cycles = min(int(cycles), self.n_cycles)
        if self._bars is not None:
            self._bars[0].update(cases - self.cases)
            self._bars[1].update(cycles - self.cycles)
        self.cases, self.cycles = cases, cycles
        now = time.perf_counter()
        if self.mode == 'lines' and now - self._last_line >= self.interval:
            self._last_line = now
            self.line()

    def add_cycles(self, n):
        """More cycles to run (a case run again in full)."""
        self.n_cycles += int(n)
        if self._bars is not None:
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
        if self.mode == 'off':
            return
        if self._bars is not None:
            self._bars[0].write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def close(self):
        if self._bars is not None:
            for bar in self._bars:
                bar.close()
        elif self.mode == 'lines':
            self.line()


# --- the runner -----------------------------------------------------------------------------

def needs_full_run(case, runs, row):
    """Whether a case's runs stopped early and disagree, so that both must run in full.

    An early stop can take a metastable plateau for the steady state: at 250 m/s^2 the
    fixed step at dt = 5e-7 s holds 17.37 N from cycle 3,000 to 7,000 and stopped there,
    then drops to 16.86 N, where dt = 1e-6 s and 2.5e-7 s settle (docs/study.md). When the
    dt and dt/2 runs of a case do not agree (``converged`` false) and either stopped
    before the case's ``cycles``, both are run again without the early stop.

    :param runs: ``{'dt': result, 'dt/2': result}`` as for :func:`case_row`.
    :param row: the row :func:`case_row` made of them.
    """
    return bool(case['early_stop'] and case['check_dt'] and row['status'] == 'ok'
                and not row['converged'] and set(runs) == {'dt', 'dt/2'}
                and any(r['cycles'] < case['cycles'] for r in runs.values()))


def _task(case, role, dt, early_stop, mcap_rate):
    """The Dask task of one run of ``case`` (see :func:`run_one`)."""
    key = f"bolt-{case['id']}-{role.replace('/', '')}" + ('' if early_stop else '-full')
    return dict(key=key, case=case['id'], role=role, params=case['params'], dt=dt,
                cycles=case['cycles'], method=case['method'], early_stop=early_stop,
                sample_rate=mcap_rate if role == 'dt' else 0.0)


def _full_tasks(case, mcap_rate):
    return [_task(case, 'dt', case['dt'], False, mcap_rate),
            _task(case, 'dt/2', case['dt'] / 2.0, False, mcap_rate)]


def _full_run_note(case, row):
    return (f"study: case {case['index']}: dt and dt/2 differ by "
            f"{row['half_dt_diff_N']:+.3f} N after an early stop "
            f"({row['cycles']} cycles at dt); running both for all {case['cycles']} cycles")


def _describe(case, row):
    point = ', '.join(f'{n}={v:g}' if isinstance(v, float) else f'{n}={v}'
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


def start_client(scheduler=None, workers=None, in_process=False):
    """Connect to ``scheduler`` (``tcp://HOST:PORT``) or start a local cluster.

    :param workers: local worker processes (default: the machine's cores).
    :param in_process: local workers as threads of this process (debugging, tests).
    :returns: (client, cluster or None).
    """
    from distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler, timeout='30s'), None
    n = workers or os.cpu_count() or 1
    # Loopback only; the dashboard on a free port (several studies may run at once).
    where = {} if in_process else {'host': '127.0.0.1'}
    # The worker processes start with SIGINT ignored (an ignored signal stays ignored in a
    # child): a terminal's Ctrl-C goes to the whole process group, and only this process
    # should act on it (stop the study, close the cluster), not print worker tracebacks.
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if not in_process else None
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=not in_process,
                               dashboard_address='127.0.0.1:0', silence_logs=logging.ERROR,
                               **where)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    return Client(cluster), cluster


def warm_workers(client, method):
    """Run :func:`warm_worker` on one worker, then on the rest; ``{address: cost dict}``."""
    addresses = sorted(client.scheduler_info(n_workers=-1)['workers'])
    if not addresses:
        client.wait_for_workers(1, timeout=60)
        addresses = sorted(client.scheduler_info(n_workers=-1)['workers'])
    costs = client.run(warm_worker, method, workers=addresses[:1])
    if len(addresses) > 1:
        costs.update(client.run(warm_worker, method, workers=addresses[1:]))
    return costs


def execute(cases, out_dir, tol, param_names, scheduler=None, workers=None, in_process=False,
            progress_mode='auto', progress_interval=30.0, log=print, mcap_rate=0.0):
    """Run every case not already finished in ``out_dir``; write files as results arrive.

    :returns: dict with ``rows`` (every case's row, in case order, including earlier
        ones), ``wall`` (s), ``simulated`` (s integrated in this call), ``runs`` (runs
        integrated), ``skipped`` (cases kept from before), ``reused_runs``,
        ``workers`` (per-worker start costs), ``interrupted``, ``dashboard``.
    :param mcap_rate: Hz; > 0 writes each case's run at dt as ``mcap/<id>.mcap``
        (:func:`bolt_vib_ros.record.mcap.write_samples`) as it arrives.
    """
    os.makedirs(os.path.join(out_dir, 'cycles'), exist_ok=True)
    path = os.path.join(out_dir, 'results.csv')
    columns = RESULT_COLUMNS + tuple(param_names)
    old_rows = read_results(path)
    if old_rows and tuple(old_rows[0]) != columns:
        raise ValueError(f'{path} has other columns than this study writes; use a new --out')
    finished = {r['id']: r for r in old_rows if r['status'] in FINAL_STATUSES}
    writer = ResultsWriter(path, columns)
    rows = {}
    pending_runs = {}
    tasks = []
    reused = 0
    for case in cases:
        if case['id'] in finished:
            continue
        if case['invalid'] is not None:
            rows[case['id']] = case_row(case, {}, tol, param_names)
            writer.write(rows[case['id']])
            continue
        roles = [('dt', case['dt'])] + ([('dt/2', case['dt'] / 2.0)] if case['check_dt']
                                        else [])
        have = {}
        for role, dt in roles:
            fpath = run_file(out_dir, case['id'], dt)
            if os.path.exists(fpath):
                try:
                    res = read_run(fpath)
                except (ValueError, OSError, json.JSONDecodeError) as exc:
                    log(f'study: re-running {fpath}: {exc}')
                else:
                    if res['status'] != 'error':
                        have[role] = res
                        reused += 1
                        continue
            tasks.append(_task(case, role, dt, case['early_stop'], mcap_rate))
        pending_runs[case['id']] = (case, have, {r for r, _ in roles})
    # Cases whose runs were all on disk already.
    for cid, (case, have, roles) in list(pending_runs.items()):
        if set(have) == roles:
            row = case_row(case, have, tol, param_names)
            if needs_full_run(case, have, row):
                log(_full_run_note(case, row))
                have.clear()
                tasks.extend(_full_tasks(case, mcap_rate))
                continue
            rows[cid] = row
            writer.write(row)
            del pending_runs[cid]
    skipped = len(finished)
    result = dict(rows=[], wall=0.0, startup=0.0, write_s=0.0, simulated=0.0, runs=0,
                  skipped=skipped,
                  reused_runs=reused, workers={}, interrupted=False, dashboard=None)
    started = time.perf_counter()
    if tasks:
        _submit_and_collect(tasks, pending_runs, rows, writer, out_dir, tol, param_names,
                            scheduler, workers, in_process, progress_mode, progress_interval,
                            log, result, mcap_rate)
    writer.close()
    result['wall'] = time.perf_counter() - started
    all_rows = old_rows + [
        {c: _fmt(r.get(c)) for c in columns} for r in rows.values()]
    result['rows'] = rewrite_results(path, columns, all_rows) if all_rows else []
    return result


def _submit_and_collect(tasks, pending_runs, rows, writer, out_dir, tol, param_names,
                        scheduler, workers, in_process, progress_mode, progress_interval, log,
                        result, mcap_rate=0.0):
    from distributed import as_completed
    # Longest runs first (small steps, many cycles) for load balance.
    tasks.sort(key=lambda t: (-t['cycles'] / t['dt'], t['key']))
    t_start = time.perf_counter()
    client, cluster = start_client(scheduler, workers, in_process)
    try:
        result['dashboard'] = client.dashboard_link
        n_workers = len(client.scheduler_info(n_workers=-1)['workers'])
        log(f'study: Dask scheduler {client.scheduler.address}, {n_workers} worker(s), '
            f'dashboard {client.dashboard_link}')
        method = tasks[0]['method']
        costs = warm_workers(client, method)
        result['workers'] = costs
        result['startup'] = time.perf_counter() - t_start
        if costs:
            imp = [c['import_s'] for c in costs.values()]
            first = [c['first_run_s'] for c in costs.values()]
            log(f'study: per-worker start cost (import, first run incl. numba cache load): '
                f'{min(imp):.2f}-{max(imp):.2f} s, {min(first):.2f}-{max(first):.2f} s '
                f"over {len(costs)} worker(s); cluster ready in {result['startup']:.1f} s")
        done_cycles = {}
        lock = threading.Lock()

        def on_progress(event):
            _, (key, done, _total) = event
            with lock:
                done_cycles[key] = max(done_cycles.get(key, 0), done)

        client.subscribe_topic(PROGRESS_TOPIC, on_progress)
        total_cycles = sum(t['cycles'] for t in tasks)
        n_cases = len(pending_runs)
        progress = Progress(n_cases, total_cycles, progress_mode, progress_interval)
        by_key = {t['key']: t for t in tasks}
        futures = [client.submit(run_one, t, key=t['key'], pure=False,
                                 priority=len(tasks) - i)
                   for i, t in enumerate(tasks)]
        ac = as_completed(futures)
        cases_done = 0
        try:
            while not ac.is_empty():
                for fut in ac.next_batch(block=False):
                    task = by_key[fut.key]
                    if fut.status == 'finished':
                        res = fut.result()
                    else:
                        exc = fut.exception()
                        res = dict(key=task['key'], case=task['case'], role=task['role'],
                                   dt=task['dt'], status='error',
                                   error=f'{type(exc).__name__}: {exc}', steady=None,
                                   cycles=0, final_clamp_force=float('nan'),
                                   series=np.zeros((0, len(CYCLE_COLUMNS))), wall=0.0,
                                   final={}, host='', pid=-1)
                    fut.release()
                    t_write = time.perf_counter()
                    write_run(out_dir, res)
                    try:
                        write_mcap(out_dir, task, res.pop('samples', None))
                    except (OSError, ValueError) as exc:
                        log(f"study: {task['case']}: MCAP not written: {exc}")
                    result['write_s'] += time.perf_counter() - t_write
                    result['runs'] += 1
                    result['simulated'] += res['cycles'] / task['params']['frequency']
                    with lock:
                        done_cycles[task['key']] = task['cycles']
                    case, have, roles = pending_runs[task['case']]
                    have[task['role']] = res
                    if set(have) == roles:
                        row = case_row(case, have, tol, param_names)
                        if needs_full_run(case, have, row):
                            progress.note(_full_run_note(case, row))
                            have.clear()
                            for t in _full_tasks(case, mcap_rate):
                                by_key[t['key']] = t
                                futures.append(client.submit(run_one, t, key=t['key'],
                                                             pure=False, priority=len(tasks)))
                                ac.add(futures[-1])
                                progress.add_cycles(t['cycles'])
                            continue
                        rows[case['id']] = row
                        writer.write(row)
                        del pending_runs[task['case']]
                        cases_done += 1
                        progress.note(_describe(case, row))
                with lock:
                    cycles_now = sum(done_cycles.values())
                progress.set(cases_done, cycles_now)
                time.sleep(0.2)
        except KeyboardInterrupt:
            result['interrupted'] = True
            for fut in futures:
                fut.cancel()
        finally:
            progress.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
