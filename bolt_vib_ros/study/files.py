"""A study's files: ``results.csv`` (a row per case), ``cycles/<id>_dt<dt>.csv`` (a run's
per-cycle values), ``mcap/<id>.mcap``; written as results arrive, read back by --resume and
the report (columns and units: docs/study.md)."""

import csv
import io
import json
import math
import os

import numpy as np

from bolt_vib_ros.core import PARAMETERS

#: Per-cycle columns written for every run (names of :data:`bolt_vib_ros.core.CYCLE`).
CYCLE_COLUMNS = ('cycle', 't_end', 'mean_clamp_force', 'min_clamp_force', 'max_clamp_force',
                 'mean_x', 'contact_thread', 'contact_head', 'contact_base', 'stick_thread',
                 'slip_thread', 'stick_head', 'slip_head')

#: Case statuses; ``error`` (a run raised or its worker was lost) is retried by --resume.
STATUSES = ('ok', 'diverged', 'error', 'invalid')
FINAL_STATUSES = ('ok', 'diverged', 'invalid')

#: Result columns of results.csv, followed by one column per study parameter.
RESULT_COLUMNS = ('case', 'id', 'status', 'error', 'sample', 'steady_clamp_force_N',
                  'plusminus_N', 'change_pct', 'cycles_to_steady', 'time_to_steady_s',
                  'settled', 'cycles', 'final_clamp_force_N', 'half_dt_clamp_force_N',
                  'half_dt_diff_N', 'half_dt_settled', 'converged', 'contact_thread_final',
                  'contact_head_final', 'slip_thread_final', 'slip_head_final', 'wall_s')
#: Their values when empty (not run, no result), which give their types: float unless listed.
_EMPTY = dict(dict.fromkeys(RESULT_COLUMNS, float('nan')), id='', status='', error='', case=-1,
              sample=-1, cycles_to_steady=-1, cycles=-1, settled=False, half_dt_settled=False,
              converged=False)

#: Per-cycle fractions averaged over the final window into the row (``<name>_final``).
FINAL_FRACTIONS = ('contact_thread', 'contact_head', 'slip_thread', 'slip_head')


def final_window_means(series):
    """Means of :data:`FINAL_FRACTIONS` over the last max(500, n / 10) cycles (the steady-state
    detector's final window) of a run's (n, len(CYCLE_COLUMNS)) per-cycle values."""
    n = series.shape[0]
    if n == 0:
        return {name: float('nan') for name in FINAL_FRACTIONS}
    tail = series[n - min(max(500, n // 10), n):]
    return {name: float(tail[:, CYCLE_COLUMNS.index(name)].mean()) for name in FINAL_FRACTIONS}


def format_series(series):
    """CSV text (no header) of a run's per-cycle values, 9 significant digits."""
    buf = io.StringIO()
    np.savetxt(buf, series, fmt='%.9g', delimiter=',')
    return buf.getvalue()


def atomic_write(path, text):
    """Write ``text`` to ``path`` through a temporary file: never a half-written file."""
    with open(path + '.tmp', 'w') as fh:
        fh.write(text)
    os.replace(path + '.tmp', path)


def run_file(out_dir, case_id, dt):
    return os.path.join(out_dir, 'cycles', f'{case_id}_dt{dt:g}.csv')


def runs_of(case):
    """``[(role, dt)]`` of a case's runs: at dt, and at dt/2 with the check."""
    return [('dt', case['dt'])] + ([('dt/2', case['dt'] / 2.0)] if case['check_dt'] else [])


def write_run(out_dir, res):
    """Write one run (a ``run_one`` result) into cycles/: JSON metadata, header, values."""
    meta = {k: res.get(k) for k in ('case', 'role', 'dt', 'status', 'error', 'steady',
                                    'cycles', 'final_clamp_force', 'final', 'wall', 'host',
                                    'pid')}
    atomic_write(run_file(out_dir, res['case'], res['dt']),
                  '# ' + json.dumps(meta) + '\n' + ','.join(CYCLE_COLUMNS) + '\n'
                  + res['body'])


def read_run(path):
    """A file of :func:`write_run` as its metadata dict plus ``series`` (an array)."""
    with open(path) as fh:
        first = fh.readline()
        if not first.startswith('# '):
            raise ValueError(f'{path}: not a study run file')
        res = json.loads(first[2:])
        fh.readline()
        body = fh.read()
    res['series'] = (np.loadtxt(io.StringIO(body), delimiter=',', ndmin=2) if body.strip()
                     else np.zeros((0, len(CYCLE_COLUMNS))))
    return res


def saved_runs(out_dir, case):
    """The runs of ``case`` already on disk (``{role: result}``, errors left out) and the
    ``(role, dt)`` pairs still to run: what --resume re-uses."""
    have, todo = {}, []
    for role, dt in runs_of(case):
        path = run_file(out_dir, case['id'], dt)
        if os.path.exists(path):
            try:
                res = read_run(path)
            except (ValueError, OSError) as exc:     # json.JSONDecodeError is a ValueError
                print(f'study: re-running {path}: {exc}')
            else:
                if res['status'] != 'error':
                    have[role] = res
                    continue
        todo.append((role, dt))
    return have, todo


def write_mcap(out_dir, task, samples):
    """Write a run's samples (if any) as the node's topics to ``mcap/<case id>.mcap``."""
    if samples is None or not len(samples):
        return
    from bolt_vib_ros.core import BoltParameters
    from bolt_vib_ros.record.mcap import write_samples
    os.makedirs(os.path.join(out_dir, 'mcap'), exist_ok=True)
    path = os.path.join(out_dir, 'mcap', f"{task['case']}.mcap")
    write_samples(path + '.tmp', samples, BoltParameters(**task['params']))
    os.replace(path + '.tmp', path)


def _fmt(value):
    """CSV text of a value: floats exact (repr), NaN and None empty, booleans lower case."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return '' if math.isnan(value) else repr(value)
    return '' if value is None else str(value)


def append_rows(path, columns, rows):
    """Append ``rows`` to results.csv (a new or empty file gets the header first)."""
    new = not os.path.exists(path) or os.path.getsize(path) == 0
    with open(path, 'a', newline='') as fh:
        out = csv.writer(fh)
        if new:
            out.writerow(columns)
        out.writerows([_fmt(r.get(c)) for c in columns] for r in rows)


def read_results(path):
    """Rows of an existing results.csv as dicts of text (``[]`` if there is none)."""
    if not os.path.exists(path):
        return []
    with open(path, newline='') as fh:
        return list(csv.DictReader(fh))


def rewrite_results(path, columns, rows):
    """Rewrite results.csv with one row per case id (the last given), in case order; those rows
    as text."""
    text = {row['id']: {c: _fmt(row.get(c)) for c in columns} for row in rows}
    ordered = sorted(text.values(), key=lambda r: int(r['case']))
    buf = io.StringIO()
    csv.writer(buf).writerows([columns] + [[row[c] for c in columns] for row in ordered])
    atomic_write(path, buf.getvalue())
    return ordered


def typed(row, param_names):
    """One results.csv row (text) as Python values (the parameters' types: their defaults')."""
    out = dict(row)
    for c, empty in _EMPTY.items():
        text = row.get(c)
        if isinstance(empty, bool):
            out[c] = text == 'true'
        elif not isinstance(empty, str):
            out[c] = type(empty)(text) if text not in (None, '') else empty
    for name in param_names:
        kind = type(PARAMETERS[name].default)
        out[name] = row[name] == 'true' if kind is bool else kind(row[name])
    return out


def read_series(out_dir, row):
    """(t_end s, mean clamp force N) of a row's dt run, or ``None``."""
    path = run_file(out_dir, row['id'], row['dt'])
    if not os.path.exists(path):
        return None
    s = read_run(path)['series']
    return s[:, CYCLE_COLUMNS.index('t_end')], s[:, CYCLE_COLUMNS.index('mean_clamp_force')]


def case_value(case, name):
    """The value of ``name`` in ``case``: dt, a model parameter or an excitation setting
    (its default when the study does not give it)."""
    if name == 'dt':
        return case['dt']
    if name in case['params']:
        return case['params'][name]
    return case['excitation'].get(name, PARAMETERS[name].default)


def case_row(case, runs, tol, param_names):
    """A case's results.csv row (dict) from its ``runs`` (``{'dt': result, 'dt/2': result}``);
    ``converged`` needs the two steady clamp forces within ``tol`` N."""
    row = dict(_EMPTY, case=case['index'], id=case['id'], status='ok', sample=case['sample'],
               cycles=0, wall_s=0.0, **{name: case_value(case, name) for name in param_names})
    if case['invalid'] is not None:
        row.update(status='invalid', error=case['invalid'])
        return row
    main = runs['dt']
    row.update({name + '_final': value for name, value in main['final'].items()},
               wall_s=sum(r['wall'] for r in runs.values()), cycles=main['cycles'],
               final_clamp_force_N=main['final_clamp_force'])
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
            diff = hst['clamp_force'] - st['clamp_force']
            row.update(half_dt_clamp_force_N=hst['clamp_force'], half_dt_diff_N=diff,
                       half_dt_settled=bool(hst['settled']),
                       converged=bool(st['settled'] and hst['settled'] and abs(diff) <= tol))
    return row
