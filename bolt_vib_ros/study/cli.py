"""The study command: ``python -m bolt_vib_ros.study`` (console script ``study``).

Parses the options (reference: docs/study.md), builds the cases (:mod:`.spec`), runs them
on Dask (:mod:`.execute`), writes study.json and prints the report (:mod:`.report`).
"""

import argparse
import datetime
import json
import os
import subprocess
import sys

from bolt_vib_ros.core import PARAMETERS
from bolt_vib_ros.core.simulate import DEFAULT_DT, DEFAULT_METHOD, METHODS
from bolt_vib_ros.study import execute, report
from bolt_vib_ros.study.files import STATUSES, case_value, typed
from bolt_vib_ros.study.report import TABLE1_PAPER  # noqa: F401 - scripts, tests import it here
from bolt_vib_ros.study.spec import (
    ALL_NAMES, PRESETS, SpecError, build_cases, columns, parse_set, parse_sweep, parse_value,
    parse_vary)

#: Options that only say how to run (allowed beside --resume).
EXECUTION_OPTIONS = ('workers', 'scheduler', 'tls_ca_file', 'tls_cert', 'tls_key',
                     'in_process', 'progress', 'progress_interval', 'quiet', 'no_plot', 'resume',
                     'check')
#: The client's TLS files: option, ``Security`` field, Dask config key.
TLS_FILES = (('--tls-ca-file', 'tls_ca_file', 'distributed.comm.tls.ca-file'),
             ('--tls-cert', 'tls_client_cert', 'distributed.comm.tls.client.cert'),
             ('--tls-key', 'tls_client_key', 'distributed.comm.tls.client.key'))


def build_parser():
    parser = argparse.ArgumentParser(
        prog='python -m bolt_vib_ros.study',
        description='Studies of the Basava-Hess bolt model: the paper\'s Table 1 and level '
                    'sweep, any parameter grid, Monte Carlo; cases run on Dask distributed. '
                    'Parameters: ' + ', '.join(ALL_NAMES)
                    + ' (units and ranges: docs/node.md, core/parameters.py; the excitation '
                    'modes: docs/excitation.md).')
    what = parser.add_argument_group('what to run')
    what.add_argument('--preset', choices=sorted(PRESETS), help='table1 or levels')
    what.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                      help='fix a parameter (SI units; repeatable), e.g. v_min=1e-5, '
                           'lower_flank_friction=false')
    what.add_argument('--sweep', action='append', default=[], metavar='NAME=SPEC',
                      help='sweep a parameter: v1,v2,... or start:stop:num or '
                           'start:stop:num:log (repeatable: cartesian product)')
    what.add_argument('--preloads', help='pre-loads in N, comma-separated (= --sweep preload=...)')
    what.add_argument('--levels', help='acceleration levels in m/s^2, comma-separated '
                      '(= --sweep accel_amplitude=...)')
    what.add_argument('--frequency', help='Hz (= --set frequency=...; default 500)')
    what.add_argument('--vary', action='append', default=[], metavar='NAME=DIST',
                      help="Monte Carlo input: normal(mean,sd), uniform(lo,hi) or "
                           "lognormal(median,s) (repeatable)")
    what.add_argument('--samples', type=int, default=0, help='Monte Carlo samples per grid point')
    what.add_argument('--seed', type=int, default=1, help='Monte Carlo seed (default 1)')
    what.add_argument('--cycles', type=int, help='maximum cycles per run (default 40000 '
                      'for the presets, 5000 otherwise)')
    what.add_argument('--dt', help=f'integration step in s (= --set dt=...; default '
                      f'{DEFAULT_DT:g}; preset levels: 5e-7)')
    what.add_argument('--method', choices=METHODS, default=DEFAULT_METHOD,
                      help=f'integration method (default {DEFAULT_METHOD}; docs/speed.md)')
    what.add_argument('--no-check-dt', action='store_true', help='skip the dt/2 run')
    what.add_argument('--no-early-stop', action='store_true',
                      help='run every cycle even after the steady state is reached')
    what.add_argument('--converged-tol', type=float, default=0.1,
                      help='N; dt and dt/2 must agree within this (default 0.1)')
    how = parser.add_argument_group('how to run')
    how.add_argument('--out', default='results', help='output folder (default results)')
    how.add_argument('--resume', metavar='DIR', help='continue the study in DIR (its '
                     'study.json gives the cases); finished cases are skipped')
    how.add_argument('--workers', type=int, default=None,
                     help='local Dask worker processes (default: one per core)')
    how.add_argument('--scheduler', metavar='ADDRESS', help='run on an existing Dask cluster '
                     'instead of a local one: tcp://HOST:PORT, or tls://HOST:PORT with the '
                     '--tls-* files (or those of the Dask config, distributed.comm.tls)')
    how.add_argument('--tls-ca-file', metavar='PEM',
                     help='tls://: the CA certificate that signed the scheduler\'s')
    how.add_argument('--tls-cert', metavar='PEM', help='tls://: this client\'s certificate, '
                     'signed by a CA the scheduler trusts')
    how.add_argument('--tls-key', metavar='PEM',
                     help='tls://: its private key (default: in the --tls-cert file)')
    how.add_argument('--in-process', action='store_true',
                     help='local workers as threads of this process (debugging)')
    how.add_argument('--progress', choices=('auto', 'bar', 'lines', 'off'), default='auto',
                     help='progress bars on a terminal, plain lines otherwise (auto)')
    how.add_argument('--progress-interval', type=float, default=30.0,
                     help='s between plain progress lines (default 30)')
    how.add_argument('--quiet', action='store_true', help='no progress output')
    how.add_argument('--no-plot', action='store_true', help='do not write the figures')
    how.add_argument('--mcap', type=float, default=0.0, metavar='HZ',
                     help='also write each case\'s run at dt as mcap/<id>.mcap: the node\'s '
                          'topics sampled at HZ of simulated time (0: none, the default)')
    how.add_argument('--check', action='store_true',
                     help='exit 1 unless the results pass the preset\'s check against the '
                          'paper (table1: 10 of 12 rows within 0.2 N, misses only at 12 and '
                          '15 N; levels: loosening then tightening as the level rises)')
    return parser


def resolve(args):
    """Parsed options as (base values, sweeps, distributions, cycles); :class:`SpecError`
    naming the option and parameter."""
    preset = PRESETS.get(args.preset, {})
    user_set = parse_set(args.set)
    for name in ('frequency', 'dt'):
        text = getattr(args, name)
        if text is not None:
            if name in user_set:
                raise SpecError(f'--{name} and --set {name} both given')
            user_set[name] = parse_value(name, text, f'--{name}')
    sweeps = [parse_sweep(f'{name}={getattr(args, opt)}') for opt, name in
              (('preloads', 'preload'), ('levels', 'accel_amplitude'))
              if getattr(args, opt) is not None] + [parse_sweep(s) for s in args.sweep]
    dists = [parse_vary(v) for v in args.vary]
    own = set(user_set) | {s.name for s in sweeps} | {d.name for d in dists}
    # The preset's sweeps and values give way to the user's.
    sweeps = [s for s in preset.get('sweeps', []) if s.name not in own] + sweeps
    base = {k: v for k, v in preset.get('set', {}).items() if k not in own}
    base.update(user_set)
    if 'dt' not in own:
        base['dt'] = preset.get('dt', DEFAULT_DT)
    cycles = args.cycles if args.cycles is not None else preset.get('cycles', 5000)
    for bad, message in (
            (cycles < 10, '--cycles must be at least 10'),
            (args.workers is not None and args.workers < 1, '--workers must be at least 1'),
            (args.samples < 0, '--samples must be >= 0'),
            (args.converged_tol <= 0, '--converged-tol must be > 0 N'),
            (not 0.0 <= args.mcap < float('inf'),
             f'--mcap must be a sample rate in Hz >= 0 (0: no MCAP files), got {args.mcap}')):
        if bad:
            raise SpecError(message)
    return base, sweeps, dists, cycles


def _resume_args(args, parser):
    """Re-parse the saved command of ``args.resume`` with this command's execution options."""
    path = os.path.join(args.resume, 'study.json')
    if not os.path.exists(path):
        raise SpecError(f'--resume {args.resume}: no study.json there (not a study folder)')
    defaults = vars(parser.parse_args([]))
    given = [k for k, v in vars(args).items()
             if k not in EXECUTION_OPTIONS and k != 'out' and v != defaults[k]]
    if given:
        raise SpecError('--resume takes the cases from the folder\'s study.json; do not give '
                        + ', '.join('--' + k.replace('_', '-') for k in given))
    with open(path) as fh:
        saved = json.load(fh)['argv']
    new = parser.parse_args(saved)
    for k in EXECUTION_OPTIONS:     # --resume DIR among them
        if getattr(args, k) != defaults[k]:
            setattr(new, k, getattr(args, k))
    new.out = args.resume
    return new, saved


def tls_security(args):
    """The ``distributed.security.Security`` of a ``--scheduler tls://`` (None otherwise): the
    --tls-* files, else the Dask config's; checked (readable, usable) before anything runs."""
    given = {field: path for option, field, _ in TLS_FILES
             if (path := getattr(args, option[2:].replace('-', '_'))) is not None}
    if not (args.scheduler or '').startswith('tls://'):
        if given:
            raise SpecError('--tls-ca-file, --tls-cert and --tls-key are for --scheduler '
                            f'tls://HOST:PORT, not {args.scheduler or "the local cluster"}')
        return None
    from distributed.security import Security
    security = Security(require_encryption=True, **given)
    for option, field, key in TLS_FILES:
        value = getattr(security, field)
        if value is None and field != 'tls_client_key':
            raise SpecError(f'--scheduler {args.scheduler}: TLS needs {option} (or {key} in '
                            'the Dask config)')
        if value is None or value.lstrip().startswith('-----BEGIN'):    # PEM text in config
            continue
        try:
            open(value, 'rb').close()
        except OSError as exc:
            raise SpecError(f"{option if field in given else key} {value}: cannot read it "
                            f'({exc.strerror})')
    try:
        security.get_connection_args('client')
    except (OSError, ValueError) as exc:         # ssl.SSLError is an OSError
        raise SpecError(f'--scheduler {args.scheduler}: the TLS files are not a PEM certificate '
                        f'and its key (--tls-key when the key is not in --tls-cert): {exc}')
    return security


def _git_commit():
    """Commit of the checkout the package runs from (``+dirty`` with local edits), or None."""
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    if not os.path.exists(os.path.join(here, '.git')):
        return None
    def git(*argv):
        return subprocess.run(['git', '-C', here, *argv], capture_output=True, text=True,
                              timeout=5).stdout.strip()
    try:
        head, dirty = git('rev-parse', 'HEAD'), git('status', '--porcelain', '--', 'bolt_vib_ros')
    except (OSError, subprocess.SubprocessError):
        return None
    return (head + ('+dirty' if dirty else '')) or None


def main(argv=None):
    """The study command; its exit status: 0, 1 (a failed --check), 2 (bad input, the message
    on stderr), 130 (interrupted)."""
    try:
        return _study(list(sys.argv[1:] if argv is None else argv))
    except SpecError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2


def _study(argv):
    parser = build_parser()
    args = parser.parse_args(argv)
    saved_argv = argv
    if args.resume:
        args, saved_argv = _resume_args(args, parser)
    base, sweeps, dists, cycles = resolve(args)
    security = tls_security(args)
    cases = build_cases(base, sweeps, dists, args.samples, args.seed, cycles, args.method,
                        not args.no_early_stop, not args.no_check_dt)
    out = args.out
    os.makedirs(out, exist_ok=True)
    if not args.resume and os.path.exists(os.path.join(out, 'results.csv')):
        raise SpecError(f'{out} already holds a study (results.csv); use --resume {out} to '
                        'continue it or another --out')
    swept = [s.name for s in sweeps]
    varied = [d.name for d in dists]
    names = columns(cases)
    meta = dict(
        argv=saved_argv, started=datetime.datetime.now(datetime.timezone.utc).isoformat(),
        git_commit=_git_commit(), method=args.method, cycles=cycles,
        check_dt=not args.no_check_dt, early_stop=not args.no_early_stop,
        converged_tol_N=args.converged_tol,
        base={n: case_value(cases[0], n) for n in names if n not in swept + varied},
        units={n: PARAMETERS[n].unit for n in names},
        sweeps={s.name: s.values for s in sweeps},
        distributions={d.name: d.text() for d in dists}, samples=args.samples,
        seed=args.seed, cases=len(cases))
    meta_path = os.path.join(out, 'study.json')
    if args.resume:     # its study.json exists (_resume_args)
        with open(meta_path) as fh:
            meta = dict(json.load(fh), resumed=meta['started'])
    _write_json(meta_path, meta)
    what = ' x '.join(f'{len(s.values)} {s.name}' for s in sweeps) or 'one point'
    if dists:
        what += f' x {args.samples} samples of ' + ', '.join(varied)
    print(f"study: {len(cases)} case(s) ({what}), method {args.method}, "
          f"{'dt and dt/2' if not args.no_check_dt else 'dt only'}, up to {cycles} cycles, "
          f'{len(cases) * (1 if args.no_check_dt else 2)} runs; output {out}', flush=True)
    try:
        rows, session = execute.execute(cases, out, names, args, security)
    except (OSError, ValueError) as exc:
        raise SpecError(f'{type(exc).__name__}: {exc}')
    except KeyboardInterrupt:
        print(f'\nstudy: interrupted while starting; continue with --resume {out}', flush=True)
        return 130
    rows = [typed(r, names) for r in rows]
    # The first session's figures stay at the top level; every session is listed.
    meta.setdefault('sessions', []).append(session)
    if session['runs'] or 'wall_s' not in meta:
        meta.update(session)
    _write_json(meta_path, meta)
    where = os.path.join(out, 'results.csv')
    if session['interrupted']:
        print(f'\nstudy: interrupted; {len(rows)} of {len(cases)} cases are in {where}; '
              f'continue with --resume {out}', flush=True)
        return 130
    print('\n' + report.results_table(rows, swept + varied))
    if not args.no_plot:
        report.figures(rows, out, sweeps, varied, meta['units'])
    table = report.comparison(rows, out)
    if table:
        print('\n' + table)
    if dists:
        print('\n' + report.montecarlo(rows, out, swept, dists, args.no_plot))
    status = {s: sum(r['status'] == s for r in rows) for s in STATUSES}
    print(f"\nstatus: {', '.join(f'{v} {k}' for k, v in status.items() if v)}; "
          f"{sum(r['converged'] for r in rows)} of {len(rows)} converged")
    if session['runs']:
        print('wall time {wall_s:.1f} s for {simulated_s:.1f} s simulated over {runs} runs on '
              '{n} worker(s): {throughput_sim_s_per_wall_s:.2f} simulated s per wall s '
              '({throughput_after_startup:.2f} after the {startup_s:.1f} s cluster start)'
              .format(n=len(session['workers']), **session)
              + (f"; {session['skipped_cases']} case(s) kept from before"
                 if session['skipped_cases'] else '') + f'; results in {where}')
    else:
        print(f'nothing to run: all {len(rows)} cases were finished before; results in {where}')
    return report.check(args.preset, rows) if args.check else 0


def _write_json(path, meta):
    with open(path, 'w') as fh:
        json.dump(meta, fh, indent=1)
