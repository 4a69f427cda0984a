"""Parameter sweeps of the bolt model: Table 1 (pre-loads) and the vibration-level study.

Usage::

    python -m bolt_vib_ros.study --preset table1 --out results/table1
    python -m bolt_vib_ros.study --preset levels --out results/levels
    python -m bolt_vib_ros.study --preloads 20,40 --levels 750 --cycles 5000 --jobs 2

Every combination of pre-load and level runs at ``--dt`` and, unless
``--no-check-dt``, again at ``dt / 2``; a row is ``converged`` when both runs
settled (see :mod:`bolt_vib_ros.core.steady`) and their steady clamp forces
agree within ``--converged-tol`` (0.1 N). Runs stop early once settled
(``--no-early-stop`` runs every cycle). Writes ``results.csv``,
``cycles_<P>N_<A>mps2.csv`` (per-cycle mean clamp force), ``clamp_force.png``
and, for pre-loads that Table 1 lists at 750 m/s^2 and 500 Hz, ``comparison.md``.
"""

import argparse
import csv
import multiprocessing as mp
import os
import sys
import time

import numpy as np

from bolt_vib_ros.core import integrator as ig
from bolt_vib_ros.core.parameters import BoltParameters, ParameterError
from bolt_vib_ros.core.simulate import DEFAULT_DT, DEFAULT_METHOD, METHODS, simulate

#: Table 1 of the paper (750 m/s^2, 500 Hz): pre-load N -> (steady clamp force N,
#: +- N, change %, cycles to steady). Used only to print the comparison; the
#: study computes its own numbers.
TABLE1_PAPER = {
    12.0: (21.014, 0.068, 75.1, 15050),
    15.0: (22.525, 0.075, 50.3, 12500),
    17.0: (23.490, 0.030, 38.2, 1700),
    20.0: (25.009, 0.007, 25.1, 2000),
    25.0: (27.479, 0.031, 11.0, 2050),
    30.0: (29.975, 0.025, 0.0, 0),
    35.0: (34.760, 0.520, -0.7, 150),
    40.0: (39.640, 0.000, -1.0, 200),
    45.0: (42.135, 0.005, -6.4, 1850),
    55.0: (47.135, 0.005, -14.4, 6800),
    75.0: (57.135, 0.005, -23.9, 15500),
    100.0: (69.633, 0.004, -30.4, 26650),
}

PRESETS = {
    'table1': dict(preloads=sorted(TABLE1_PAPER), levels=[750.0], cycles=40000,
                   dt=DEFAULT_DT),
    # The level sweep needs dt = 5e-7 s: at 10 and 600 m/s^2, dt = 1e-6 s disagrees with
    # dt/2 by 10 N and 0.2 N (README, "The vibration-level study").
    'levels': dict(preloads=[20.0], levels=[10.0, 80.0, 100.0, 250.0, 500.0, 600.0, 750.0,
                                            1000.0, 2000.0], cycles=40000, dt=5.0e-7),
}

COLUMNS = ('preload_N', 'level_mps2', 'frequency_hz', 'dt_s', 'cycles', 'steady_clamp_force_N',
           'plusminus_N', 'change_pct', 'cycles_to_steady', 'converged')

_progress_queue = None


def _init_worker(queue):
    global _progress_queue
    _progress_queue = queue


def _run_one(task):
    """Run one (pre-load, level, frequency, dt) case in a worker process."""
    key, preload, level, frequency, dt, cycles, early_stop, method = task

    def progress(done, total):
        if _progress_queue is not None:
            _progress_queue.put((key, done, total))

    params = BoltParameters(preload=preload, accel_amplitude=level, frequency=frequency)
    result = simulate(params, cycles=cycles, dt=dt, progress=progress,
                      stop_when_settled=early_stop, method=method)
    if _progress_queue is not None:
        _progress_queue.put((key, cycles, cycles))
    steady = result.steady
    return dict(
        key=key, preload=preload, level=level, frequency=frequency, dt=dt,
        cycles=int(result.cycles.shape[0]), diverged=result.diverged,
        steady=None if steady is None else steady.__dict__,
        series=result.cycle_clamp_force.copy(), wall=result.wall_time)


def _parse_list(text, name):
    try:
        values = [float(v) for v in text.split(',') if v.strip()]
    except ValueError:
        raise SystemExit(f'error: --{name} must be a comma-separated list of numbers, '
                         f'got {text!r}')
    if not values:
        raise SystemExit(f'error: --{name} is empty')
    return values


def build_parser():
    parser = argparse.ArgumentParser(
        prog='python -m bolt_vib_ros.study',
        description='Sweep pre-load and vibration level of the Basava-Hess bolt model and '
                    'report steady clamp forces in the form of the paper\'s Table 1.')
    parser.add_argument('--preset', choices=sorted(PRESETS), help='table1 or levels')
    parser.add_argument('--preloads', help='pre-loads in N, comma-separated')
    parser.add_argument('--levels', help='acceleration levels in m/s^2, comma-separated')
    parser.add_argument('--frequency', type=float, default=500.0, help='Hz (default 500)')
    parser.add_argument('--cycles', type=int, help='maximum cycles per run (default 40000 '
                        'for the presets, 5000 otherwise)')
    parser.add_argument('--dt', type=float, default=None,
                        help=f'integration step in s (default {DEFAULT_DT:g}; preset levels: '
                             '5e-7)')
    parser.add_argument('--method', choices=METHODS, default=DEFAULT_METHOD,
                        help=f'integration method (default {DEFAULT_METHOD}; docs/speed.md)')
    parser.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                        help='parallel worker processes (default: all cores)')
    parser.add_argument('--out', default='results', help='output folder (default results)')
    parser.add_argument('--no-check-dt', action='store_true',
                        help='skip the dt/2 convergence run')
    parser.add_argument('--no-early-stop', action='store_true',
                        help='run every cycle even after the steady state is reached')
    parser.add_argument('--converged-tol', type=float, default=0.1,
                        help='N; dt and dt/2 must agree within this (default 0.1)')
    parser.add_argument('--no-plot', action='store_true', help='do not write the PNG')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')
    return parser


def _cases(args):
    preset = PRESETS.get(args.preset, {})
    preloads = (_parse_list(args.preloads, 'preloads') if args.preloads
                else preset.get('preloads', [20.0]))
    levels = (_parse_list(args.levels, 'levels') if args.levels
              else preset.get('levels', [750.0]))
    cycles = args.cycles if args.cycles is not None else preset.get('cycles', 5000)
    if args.dt is None:
        args.dt = preset.get('dt', DEFAULT_DT)
    return preloads, levels, cycles


def _validate(preloads, levels, args, cycles):
    if cycles < 10:
        raise SystemExit('error: --cycles must be at least 10')
    if args.jobs < 1:
        raise SystemExit('error: --jobs must be at least 1')
    dts = [args.dt] if args.no_check_dt else [args.dt, args.dt / 2.0]
    for preload in preloads:
        for level in levels:
            try:
                params = BoltParameters(preload=preload, accel_amplitude=level,
                                        frequency=args.frequency)
                for dt in dts:
                    params.check_dt(dt)
            except ParameterError as exc:
                raise SystemExit(f'error: {exc}')


class _Progress:
    """A progress bar over simulated cycles (tqdm when available)."""

    def __init__(self, total, quiet):
        self.bar = None
        self.quiet = quiet
        self.total = total
        self.done = 0
        if quiet:
            return
        try:
            from tqdm import tqdm
            self.bar = tqdm(total=total, unit='cyc', unit_scale=True, file=sys.stderr,
                            dynamic_ncols=True)
        except ImportError:
            self.bar = None

    def update(self, n):
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
        elif not self.quiet:
            print(f'\r{self.done}/{self.total} cycles', end='', file=sys.stderr)

    def note(self, text):
        if self.bar is not None:
            self.bar.write(text)
        elif not self.quiet:
            print('\n' + text, file=sys.stderr)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run_study(preloads, levels, frequency, dt, cycles, jobs, check_dt=True, early_stop=True,
              quiet=False, method=DEFAULT_METHOD):
    """Run every (pre-load, level) case at dt (and dt/2).

    :returns: list of per-run dicts (see :func:`_run_one`).
    """
    dts = [dt] if not check_dt else [dt, dt / 2.0]
    tasks = []
    for preload in preloads:
        for level in levels:
            for d in dts:
                tasks.append(((preload, level, d), preload, level, frequency, d, cycles,
                              early_stop, method))
    # Longest runs (small steps, extreme pre-loads) first, for load balance.
    tasks.sort(key=lambda t: (t[4], -abs(t[1] - 30.0)))
    progress = _Progress(cycles * len(tasks), quiet)
    done_by_key = {}
    results = []
    ctx = mp.get_context('fork') if sys.platform.startswith('linux') else mp.get_context()
    queue = ctx.Manager().Queue() if jobs > 1 else None
    started = time.perf_counter()
    if jobs == 1:
        _init_worker(None)
        for task in tasks:
            res = _run_one(task)
            progress.update(cycles)
            results.append(res)
            progress.note(_describe(res))
    else:
        with ctx.Pool(jobs, initializer=_init_worker, initargs=(queue,)) as pool:
            pending = [pool.apply_async(_run_one, (task,)) for task in tasks]
            while pending:
                while not queue.empty():
                    key, done, total = queue.get()
                    delta = done - done_by_key.get(key, 0)
                    if delta > 0:
                        done_by_key[key] = done
                        progress.update(delta)
                still = []
                for job in pending:
                    if job.ready():
                        res = job.get()
                        key = res['key']
                        rest = cycles - done_by_key.get(key, 0)
                        if rest > 0:
                            done_by_key[key] = cycles
                            progress.update(rest)
                        results.append(res)
                        progress.note(_describe(res))
                    else:
                        still.append(job)
                pending = still
                time.sleep(0.2)
    progress.close()
    wall = time.perf_counter() - started
    return results, wall


def _describe(res):
    st = res['steady']
    if res['diverged'] or st is None:
        return f"P={res['preload']:g} N A={res['level']:g} dt={res['dt']:g}: DIVERGED"
    return (f"P={res['preload']:g} N A={res['level']:g} m/s^2 dt={res['dt']:g} s: "
            f"F_ss={st['clamp_force']:.3f} +- {st['plusminus']:.3f} N "
            f"({st['change_pct']:+.1f} %), steady after {st['cycles_to_steady']} of "
            f"{res['cycles']} cycles, settled={st['settled']}, wall {res['wall']:.1f} s")


def summarize(results, dt, check_dt, tol):
    """Combine the dt and dt/2 runs into result rows (dicts keyed by COLUMNS)."""
    by_case = {}
    for res in results:
        by_case.setdefault((res['preload'], res['level']), {})[res['dt']] = res
    rows = []
    for (preload, level), runs in sorted(by_case.items()):
        main = runs[dt]
        st = main['steady']
        row = dict(preload_N=preload, level_mps2=level, frequency_hz=main['frequency'],
                   dt_s=dt, cycles=main['cycles'])
        if main['diverged'] or st is None:
            row.update(steady_clamp_force_N=float('nan'), plusminus_N=float('nan'),
                       change_pct=float('nan'), cycles_to_steady=-1, converged=False)
            rows.append(row)
            continue
        converged = bool(st['settled'])
        half_diff = float('nan')
        if check_dt:
            half = runs[dt / 2.0]
            hst = half['steady']
            if half['diverged'] or hst is None:
                converged = False
            else:
                half_diff = hst['clamp_force'] - st['clamp_force']
                converged = converged and bool(hst['settled']) and abs(half_diff) <= tol
        row.update(steady_clamp_force_N=st['clamp_force'], plusminus_N=st['plusminus'],
                   change_pct=st['change_pct'], cycles_to_steady=st['cycles_to_steady'],
                   converged=converged)
        row['_half_diff'] = half_diff
        row['_settled'] = bool(st['settled'])
        rows.append(row)
    return rows


def write_csv(rows, path):
    with open(path, 'w', newline='') as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for r in rows:
            writer.writerow([
                f"{r['preload_N']:g}", f"{r['level_mps2']:g}", f"{r['frequency_hz']:g}",
                f"{r['dt_s']:g}", r['cycles'], f"{r['steady_clamp_force_N']:.4f}",
                f"{r['plusminus_N']:.4f}", f"{r['change_pct']:.2f}", r['cycles_to_steady'],
                str(r['converged']).lower()])


def write_series(results, out):
    for res in results:
        name = (f"cycles_{res['preload']:g}N_{res['level']:g}mps2_dt{res['dt']:g}.csv")
        np.savetxt(os.path.join(out, name), res['series'], fmt='%.6f',
                   header='per-cycle mean clamp force in N, one row per cycle')


def comparison_table(rows):
    """Markdown table paper against this project for the Table 1 pre-loads (750 m/s^2)."""
    lines = ['| P (N) | paper F_ss (N) | this F_ss (N) | diff (N) | paper % | this % | '
             'paper cycles | this cycles | dt/2 - dt (N) | converged | within 0.2 N |',
             '|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|:---:|']
    hits = 0
    count = 0
    for r in rows:
        if r['level_mps2'] != 750.0 or r['frequency_hz'] != 500.0:
            continue
        paper = TABLE1_PAPER.get(r['preload_N'])
        if paper is None:
            continue
        count += 1
        diff = r['steady_clamp_force_N'] - paper[0]
        ok = abs(diff) <= 0.2 and np.sign(r['change_pct']) * np.sign(paper[2]) >= 0
        hits += ok
        lines.append(
            f"| {r['preload_N']:g} | {paper[0]:.3f} +- {paper[1]:.3f} | "
            f"{r['steady_clamp_force_N']:.3f} +- {r['plusminus_N']:.3f} | {diff:+.3f} | "
            f"{paper[2]:+.1f} | {r['change_pct']:+.1f} | {paper[3]} | {r['cycles_to_steady']} | "
            f"{r.get('_half_diff', float('nan')):+.3f} | {'yes' if r['converged'] else 'no'} | "
            f"{'yes' if ok else 'no'} |")
    lines.append('')
    lines.append(f'{hits} of {count} rows within 0.2 N of the paper with the sign of change '
                 'right.')
    return '\n'.join(lines), hits, count


def plot(results, dt, path):
    """Clamp force against cycles in the style of the paper's Figures 4-6."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    runs = sorted((r for r in results if r['dt'] == dt), key=lambda r: (r['level'],
                                                                       r['preload']))
    levels = sorted({r['level'] for r in runs})
    styles = ['-', ':', '--', '-.', (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1)), (0, (8, 2))]
    if len(levels) == 1:
        loosening = [r for r in runs if r['preload'] >= 30.0]
        tightening = [r for r in runs if r['preload'] <= 30.0]
        panels = [(p, t) for p, t in ((loosening, 'Loosening for different pre-loads'),
                                      (tightening, 'Tightening for different pre-loads'))
                  if p]
        label = (lambda r: f"{r['preload']:g} N")
        suffix = f" ({levels[0]:g} m/s$^2$, dt = {dt:g} s)"
    else:
        panels = [(runs, 'Clamp force for different vibration levels')]
        label = (lambda r: f"{r['level']:g} m/s$^2$" if len({x['preload'] for x in runs}) == 1
                 else f"{r['preload']:g} N, {r['level']:g} m/s$^2$")
        suffix = f" (dt = {dt:g} s)"
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 4.2 * len(panels)), squeeze=False)
    for ax, (group, title) in zip(axes[:, 0], panels):
        for i, r in enumerate(group):
            cyc = np.arange(1, r['series'].size + 1)
            ax.plot(cyc, r['series'], linestyle=styles[i % len(styles)], color='k',
                    linewidth=1.0, label=label(r))
        ax.set_title(title + suffix, fontsize=10)
        ax.set_xlabel('Cycles of vibration')
        ax.set_ylabel('Clamping force (N)')
        ax.legend(fontsize=8, ncol=2)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    args = build_parser().parse_args(argv)
    preloads, levels, cycles = _cases(args)
    _validate(preloads, levels, args, cycles)
    os.makedirs(args.out, exist_ok=True)
    check_dt = not args.no_check_dt
    n_runs = len(preloads) * len(levels) * (2 if check_dt else 1)
    print(f'study: {len(preloads)} pre-load(s) x {len(levels)} level(s) at '
          f'{args.frequency:g} Hz, method {args.method}, dt = {args.dt:g} s'
          f"{' and dt/2' if check_dt else ''}, up to {cycles} cycles, {n_runs} runs on "
          f'{args.jobs} worker(s)', flush=True)
    results, wall = run_study(preloads, levels, args.frequency, args.dt, cycles, args.jobs,
                              check_dt, not args.no_early_stop, args.quiet, args.method)
    rows = summarize(results, args.dt, check_dt, args.converged_tol)
    write_csv(rows, os.path.join(args.out, 'results.csv'))
    write_series(results, args.out)
    if not args.no_plot:
        plot(results, args.dt, os.path.join(args.out, 'clamp_force.png'))
    print()
    print('| P (N) | A (m/s^2) | F_ss (N) | +- (N) | change % | cycles to steady | cycles run '
          '| converged |')
    print('|---:|---:|---:|---:|---:|---:|---:|:---:|')
    for r in rows:
        print(f"| {r['preload_N']:g} | {r['level_mps2']:g} | {r['steady_clamp_force_N']:.3f} | "
              f"{r['plusminus_N']:.3f} | {r['change_pct']:+.1f} | {r['cycles_to_steady']} | "
              f"{r['cycles']} | {'yes' if r['converged'] else 'no'} |")
    table, hits, count = comparison_table(rows)
    if count:
        with open(os.path.join(args.out, 'comparison.md'), 'w') as fh:
            fh.write(table + '\n')
        print()
        print(table)
    total_sim = sum(r['cycles'] for r in results) / args.frequency
    print(f'\nwall time {wall:.1f} s for {total_sim:.1f} s simulated over {len(results)} runs; '
          f"results in {os.path.join(args.out, 'results.csv')}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
