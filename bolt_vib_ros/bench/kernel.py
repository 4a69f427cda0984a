"""Speed benchmark of the bolt model: kernel, comparison integrators, node, start-up.

Every figure is the median of ``--repeats`` runs; every kernel row runs the node's load case
(its defaults, 750 m/s^2, a sample per 1 ms simulated). Speeds are grid steps of the row's dt
per wall second, whatever steps the method took; "rtf" is simulated s per wall s, "x default"
the rtf over the default method's. Options: ``bench kernel --help``; figures: docs/speed.md.
"""

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from statistics import mean, median, stdev

import numpy as np

from bolt_vib_ros.bench import node as bench_node
from bolt_vib_ros.bench._proc import (COUNT, REPO, BenchError, Session, bolt_rtf, cpu_meter,
                                      load, loopback_env, start, stop)
from bolt_vib_ros.core.layouts import COUNTER, STATE
from bolt_vib_ros.sim.interface import SPECS as SIM_SPECS
from bolt_vib_ros.core.parameters import BoltParameters, PARAMETERS
from bolt_vib_ros.core.reference import bolt_rhs, rk_solve
from bolt_vib_ros.core.simulate import (
    DEFAULT_COARSE, DEFAULT_DT, DEFAULT_METHOD, Simulator, simulate)

#: Table 1 rows that settle within 5,000 cycles (750 m/s^2).
QUICK_ROWS = (17.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0)

#: The goals of issue 20's table (:func:`issue_table`).
TARGETS = {
    'kernel_rtf': 25.0,            # 25 times real time, Table-1 accuracy
    'node_cpu_fraction_rtf1': 0.15,  # <= 15 % of one core at rtf 1
    'node_fast_vs_kernel': 0.80,   # as fast as possible >= 80 % of the kernel
    'warm_start_s': 1.0,           # <= 1 s to the first clamp_force sample, warm cache
    'cold_start_s': 10.0,          # <= 10 s with an empty numba cache
    'ci_studies_s': 60.0,          # make ci-studies (Table 1 and levels, checked), 2 cores
}

#: The load case of every kernel row and of the node rows (the node's defaults): the same
#: pre-load, level and output decimation, so that kernel and node figures compare.
BENCH_PRELOAD = PARAMETERS['preload'].default
BENCH_DECIMATION_HZ = SIM_SPECS['publish_rate'].default

_COUNTS = ('accepted', 'coarse_accepted', 'coarse_rejected', 'coarse_rejected_between')


def _speeds(wall, steps, sim_time):
    """Speed figures of ``steps`` steps over ``sim_time`` simulated s in ``wall`` s."""
    return dict(us_per_step=1e6 * wall / steps, steps_per_s=steps / wall, rtf=sim_time / wall,
                sim_time_s=sim_time)


def _timed(fn, *args, **kwargs):
    """``(wall s, value)`` of ``fn(*args, **kwargs)``."""
    started = time.perf_counter()
    value = fn(*args, **kwargs)
    return time.perf_counter() - started, value


def kernel_figure(method, dt, cycles, repeats, coarse=DEFAULT_COARSE):
    """Time :meth:`Simulator.advance` over ``cycles`` cycles after 50: a dict of figures,
    speeds in grid steps of ``dt`` per wall s, ``per_cycle`` the steps the method took per
    2 ms cycle (from ``layouts.COUNTER``)."""
    params = BoltParameters(preload=BENCH_PRELOAD)
    sim = Simulator(params, dt, method=method, coarse=coarse)
    steps_per_cycle = int(round(params.period / dt))
    decimation = max(1, int(round(1.0 / (BENCH_DECIMATION_HZ * dt))))
    n = cycles * steps_per_cycle

    def counts():
        return np.array([sim.counters[COUNTER.index(k)] for k in _COUNTS])
    sim.advance(10)   # compile / load the cache
    walls, diffs = [], []
    for _ in range(repeats):
        sim.reset(0.0)
        sim.advance(50 * steps_per_cycle, decimation)
        before = counts()
        walls.append(_timed(sim.advance, n, decimation)[0])
        diffs.append(counts() - before)
    per_cycle = dict(zip(_COUNTS, np.median(diffs, axis=0) / cycles))
    tries = sum(per_cycle[k] for k in _COUNTS[1:])
    return dict(_speeds(median(walls), n, cycles * params.period), grid_steps=n, method=method,
                dt=dt, coarse=coarse, preload=BENCH_PRELOAD, decimation=decimation,
                per_cycle=per_cycle,
                coarse_smooth_fraction=(per_cycle['coarse_accepted'] / tries) if tries else None)


_BASELINE_CODE = """
import json, statistics, sys, time
sys.path.insert(0, sys.argv[1])
from bolt_vib_ros.core import BoltParameters, Simulator
method, dt, cycles, repeats, preload, decimation = (sys.argv[2], float(sys.argv[3]),
    int(sys.argv[4]), int(sys.argv[5]), float(sys.argv[6]), int(sys.argv[7]))
params = BoltParameters(preload=preload)
sim = Simulator(params, dt, method=method)
spc = int(round(params.period / dt))
sim.advance(10)
walls = []
for _ in range(repeats):
    sim.reset(0.0)
    sim.advance(50 * spc, decimation)
    t = time.perf_counter()
    sim.advance(cycles * spc, decimation)
    walls.append(time.perf_counter() - t)
print(json.dumps(dict(wall=statistics.median(walls), sim_time_s=cycles * params.period,
                      grid_steps=cycles * spc)))
"""


def baseline_figure(path, method, dt, cycles, repeats):
    """The same kernel row for another checkout of the package (``path``: its top folder,
    e.g. a ``git worktree`` of an older commit), in a subprocess with its own numba cache,
    through the public API only; for before/after figures measured in one bench run."""
    decimation = max(1, int(round(1.0 / (BENCH_DECIMATION_HZ * dt))))
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        args = [sys.executable, '-c', _BASELINE_CODE, path, method, repr(dt), str(cycles),
                '1', repr(BENCH_PRELOAD), str(decimation)]
        subprocess.run(args, env=env, capture_output=True, text=True, check=True)  # compile
        args[-3] = str(repeats)
        r = subprocess.run(args, env=env, capture_output=True, text=True, check=True)
    out = json.loads(r.stdout.strip().splitlines()[-1])
    return dict(_speeds(out['wall'], out['grid_steps'], out['sim_time_s']),
                grid_steps=out['grid_steps'], method=method, dt=dt, preload=BENCH_PRELOAD,
                decimation=decimation, per_cycle={}, coarse_smooth_fraction=None,
                baseline=path)


def _warm_state(cycles=20):
    """State (t, s) of the bench's load case after ``cycles`` cycles of the fixed kernel."""
    sim = Simulator(BoltParameters(preload=BENCH_PRELOAD), DEFAULT_DT, method='fixed')
    sim.advance(int(round(cycles * sim.params.period / sim.dt)))
    return sim.time, np.array(sim.state[:6])


def _sim_at(params, method, dt, t, y):
    """A Simulator at time ``t`` s and state ``y``, as if a cycle started there."""
    sim = Simulator(params, dt, method=method)
    sim.state[:6] = y
    sim.state[STATE.t] = sim.state[STATE.cycle_t0] = t
    sim.state[STATE.k1_valid] = 0.0
    return sim


def _run_span(params, method, dt, t0, y0, span):
    """Wall s of ``span`` s by ``method`` from ``(t0, y0)``, and the end state."""
    sim = _sim_at(params, method, dt, t0, y0)
    return _timed(sim.advance, int(round(span / dt)))[0], np.array(sim.state[:6])


def span_figures(cycles, repeats, solvers=(('RK45', 1e-3, 1e-7), ('RK45', 1e-5, 1e-9),
                                           ('DOP853', 1e-5, 1e-9))):
    """The default method, the fixed step and SciPy over ``cycles`` cycles from the state
    after 20; each row's error is its end clamp force (eq 9) against the fixed step at
    dt = 2.5e-7 s, so SciPy's speed is read at the accuracy the project's methods reach."""
    from scipy.integrate import solve_ivp
    params = BoltParameters(preload=BENCH_PRELOAD)
    t0, y0 = _warm_state()
    span = cycles * params.period

    def clamp(y):
        return _sim_at(params, 'fixed', DEFAULT_DT, t0 + span, y).clamp_force()
    ref_clamp = clamp(_run_span(params, 'fixed', 2.5e-7, t0, y0, span)[1])

    def row(walls, end, **extra):
        wall = median(walls)
        return dict(rtf=span / wall, sim_time_s=span, grid_steps=span / DEFAULT_DT,
                    steps_per_s=span / DEFAULT_DT / wall,
                    clamp_error_N=abs(clamp(end) - ref_clamp), **extra)
    rows = {}
    for name, method, dt in (('default', DEFAULT_METHOD, DEFAULT_DT),
                             ('fixed_dt_1e-6', 'fixed', 1e-6)):
        _run_span(params, method, dt, t0, y0, 2 * dt * 64)   # compile
        walls, ends = zip(*[_run_span(params, method, dt, t0, y0, span)
                            for _ in range(repeats)])
        rows[name] = row(walls, ends[-1])
    f = bolt_rhs(params, jitted=True)
    f(t0, y0)
    for solver, rtol, atol in solvers:
        walls, sols = zip(*[_timed(solve_ivp, f, (t0, t0 + span), y0, method=solver,
                                   rtol=rtol, atol=atol) for _ in range(repeats)])
        rows[f'scipy_{solver}_rtol{rtol:g}'] = row(
            walls, sols[-1].y[:, -1], solver_steps=int(sols[-1].t.size - 1), rtol=rtol,
            atol=atol)
    return rows


def python_figure(n_steps, repeats, dt=DEFAULT_DT):
    """Pure-Python fixed-step RK5 (core/reference.py) for ``n_steps`` steps."""
    f = bolt_rhs(BoltParameters(preload=BENCH_PRELOAD))
    t0, y0 = _warm_state()
    walls = [_timed(rk_solve, f, t0, y0, dt, n_steps)[0] for _ in range(repeats)]
    return dict(_speeds(median(walls), n_steps, n_steps * dt), steps=n_steps)


def jit_figures(repeats):
    """Cold (empty NUMBA_CACHE_DIR) and warm import + first chunk, in subprocesses."""
    code = ('import time; t = time.perf_counter(); '
            'from bolt_vib_ros.core import Simulator; '
            f'Simulator(method={DEFAULT_METHOD!r}).advance(10); '
            'print(time.perf_counter() - t)')
    cold, warm = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            for out in (cold, warm):
                r = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                                   text=True, check=True)
                out.append(float(r.stdout.strip().splitlines()[-1]))
    return dict(cold_compile_s=median(cold), warm_load_s=median(warm))


#: The node's module: the forwarder, which a ``--baseline`` checkout has too.
NODE_MODULE = 'bolt_vib_ros.sim_node'


@contextlib.contextmanager
def _node_started(session, arrivals, path, timeout, args=(), **env):
    """Run sim_node (of the checkout ``path``, else this package; ``env``: more variables)
    after 1 s dropping a previous node's messages: ``(process, wall s to its first
    clamp_force arrival)``; BenchError if none comes. SIGTERM at the end."""
    session.spin_for(1.0)
    n0, started = len(arrivals), time.perf_counter()
    proc = start([NODE_MODULE, *args], env=loopback_env(path, **env), cwd=path or REPO)
    try:
        session.spin_until(lambda: len(arrivals) > n0 or proc.poll() is not None, timeout)
        if len(arrivals) == n0:
            raise BenchError(f'no clamp_force sample within {timeout:g} s' if proc.poll() is None
                             else f'the node exited with code {proc.returncode}')
        yield proc, arrivals[n0][0] - started
    finally:
        stop(proc, signal.SIGTERM)


def node_figures(repeats, settle=4.0, window=6.0, timeout=60.0, path=None):
    """Warm start, achieved rtf and CPU of the node as a subprocess (of the checkout ``path``,
    else this package), as fast as possible (``fast``) and at rtf 1 (``rtf1``)."""
    with Session() as session:
        probe, arrivals = bench_node.arrival_listener('bolt_vib_bench_probe', 'clamp_force',
                                                      session.context)
        session.add(probe)
        rtfs = bolt_rtf(probe)

        def run(rtf):
            try:
                with _node_started(session, arrivals, path, timeout, [
                        '--ros-args', '-p', f'real_time_factor:={rtf}']) as (proc, first):
                    session.spin_for(settle, 0.05)
                    w0, cores = time.perf_counter(), cpu_meter(proc.pid)
                    session.spin_for(window, 0.05)
                    cpu, achieved = cores(), [v for t, v in rtfs if t >= w0]
                    return dict(first_sample_s=first, cpu_fraction=cpu,
                                achieved_rtf=median(achieved) if achieved else float('nan'))
            except BenchError as exc:
                return dict(error=str(exc))

        all_runs = {name: [run(rtf) for _ in range(repeats)]
                    for name, rtf in (('fast', 0.0), ('rtf1', 1.0))}
    out = dict(available=True)
    for name, runs in all_runs.items():
        bad = [r['error'] for r in runs if 'error' in r]
        out[name] = dict(error=bad[0]) if bad else {k: median([r[k] for r in runs])
                                                    for k in runs[0]}
    return out


def first_sample_figures(path=None, timeout=300.0):
    """Seconds from starting sim_node (of the checkout ``path``, else this package) to its
    first clamp_force sample at a sensor-QoS subscriber: ``cold`` with an empty
    ``NUMBA_CACHE_DIR`` (numba compiles), then ``warm`` with the same folder. The wall time
    includes the ROS wheels' re-exec of Python."""
    out = {}
    with tempfile.TemporaryDirectory() as cache, Session() as session:
        probe, arrivals = bench_node.arrival_listener('bolt_vib_bench_first_sample',
                                                      'clamp_force', session.context)
        session.add(probe)
        for name in ('cold', 'warm'):
            try:
                with _node_started(session, arrivals, path, timeout,
                                   NUMBA_CACHE_DIR=cache) as (_, first):
                    out[f'{name}_s'] = first
            except BenchError as exc:
                out['error'] = f'{name}: {exc}'
                break
    return out


#: The CI studies step (``make ci-studies``): each preset run and checked against the paper.
STUDY_PRESETS = ('table1', 'levels')


def studies_figure(path=None):
    """Wall s of ``make ci-studies``'s two commands (``study --preset P --check``, a fresh
    output folder, the numba cache warm as in CI), for this package or the checkout ``path``;
    ``ok`` is False when a check failed."""
    walls, ok = {}, True
    with tempfile.TemporaryDirectory() as out:
        for preset in STUDY_PRESETS:
            walls[preset], code = _timed(lambda: start(
                ['bolt_vib_ros.study', '--preset', preset, '--out', os.path.join(out, preset),
                 '--check', '--progress', 'off'], env=loopback_env(path), cwd=path or REPO).wait())
            ok = ok and code == 0
    return dict(wall_s=sum(walls.values()), ok=ok, **{f'{p}_s': w for p, w in walls.items()})


#: A figure is labelled "loaded" when the 1-min load average at its start or end is above
#: this (the bench itself is one job; the reference machine has 2 cores).
LOADED_ABOVE = 1.5


def _measured(into, loads, key, fn, *args, **kwargs):
    """``into[key] = fn(*args, **kwargs)``; ``loads[key]``: the 1-min load average before and
    after it."""
    before = os.getloadavg()[0]
    into[key] = fn(*args, **kwargs)
    loads[key] = (before, os.getloadavg()[0])


def _load_note(load):
    return (f'load {load[0]:.1f}-{load[1]:.1f}'
            + (' LOADED' if max(load) > LOADED_ABOVE else ''))


def issue_table(result):
    """The rows of issue 20's table from a bench ``result``: ``(measure, this, baseline,
    goal)``, each figure a text with the load average it was measured at."""
    k, loads = result['kernels'], result['loads']

    def kernel_cell(name):
        return (f'{k[name]["rtf"]:.2f}x ({_load_note(loads[name])})' if name in k else '-')

    def node_cells(key):
        node = result.get(key) or {}
        if not node.get('available'):
            return (node.get('reason', '-'),) * 2
        fast, rt1, load = node.get('fast', {}), node.get('rtf1', {}), loads[key]
        ratio = (f'{node["fast_vs_kernel"]:.0%} ({fast["achieved_rtf"]:.2f}x; '
                 f'{_load_note(load)})' if 'fast_vs_kernel' in node else
                 fast.get('error', '-'))
        cpu = (f'{rt1["cpu_fraction"]:.1%} ({_load_note(load)})' if 'cpu_fraction' in rt1
               else rt1.get('error', '-'))
        return ratio, cpu

    def start_cell(key):
        st = result.get(key, {'error': '-'})
        return st.get('error') or (f'{st["cold_s"]:.1f} s / {st["warm_s"]:.2f} s '
                                   f'({_load_note(loads[key])})')

    def studies_cell(key):
        st = result.get(key)
        return '- (--studies)' if st is None else (f'{st["wall_s"]:.0f} s'
                                                   f'{"" if st["ok"] else " CHECK FAILED"} '
                                                   f'({_load_note(loads[key])})')

    this_node, base_node = node_cells('node'), node_cells('baseline_node')
    return [
        (f'default integrator, {BENCH_PRELOAD:g} N / 750 m/s^2, rtf', kernel_cell('default'),
         kernel_cell('baseline_hybrid'), f'>= {TARGETS["kernel_rtf"]:g}x'),
        ('node as fast as possible / kernel', this_node[0], base_node[0],
         f'>= {TARGETS["node_fast_vs_kernel"]:.0%}'),
        ('node at rtf 1, CPU of one core', this_node[1], base_node[1],
         f'<= {TARGETS["node_cpu_fraction_rtf1"]:.0%}'),
        ('make ci-studies wall time', studies_cell('studies'), studies_cell('baseline_studies'),
         f'<= {TARGETS["ci_studies_s"]:g} s'),
        ('first sample after start, cold / warm cache', start_cell('first_sample'),
         start_cell('baseline_first_sample'),
         f'<= {TARGETS["cold_start_s"]:g} s / <= {TARGETS["warm_start_s"]:g} s'),
    ]


def _print_issue_table(rows, baseline):
    print(f'issue 20 table (this checkout | {baseline or "no --baseline"}); LOADED: 1-min '
          f'load average above {LOADED_ABOVE:g} while measured')
    rows = [('measure', 'this', 'baseline', 'goal')] + rows
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    for row in rows:
        print(' | '.join(f'{c:<{w}s}' for c, w in zip(row, widths)))


def accuracy_table(methods, cycles=5000):
    """Steady clamp force of the quick Table 1 rows by each method and the reference."""
    rows = []
    for preload in QUICK_ROWS:
        params = BoltParameters(preload=preload)
        ref = simulate(params, cycles=cycles, dt=1e-6, method='fixed', stop_when_settled=True)
        row = dict(preload=preload, reference=ref.steady.clamp_force,
                   reference_settled=ref.steady.settled, reference_wall_s=ref.wall_time)
        for name, kw in methods:
            r = simulate(params, cycles=cycles, stop_when_settled=True, **kw)
            row[name] = r.steady.clamp_force
            row[name + '_diff'] = r.steady.clamp_force - ref.steady.clamp_force
            row[name + '_settled'] = r.steady.settled
            row[name + '_wall_s'] = r.wall_time
        rows.append(row)
        print(f'  {preload:5.1f} N  ref {ref.steady.clamp_force:8.3f}  '
              + '  '.join(f'{n} {row[n]:8.3f} ({row[n + "_diff"]:+.3f})' for n, _ in methods),
              file=sys.stderr, flush=True)
    return rows


#: The methods ``--accuracy`` compares with the reference: (name, :func:`simulate` options).
ACCURACY_METHODS = (('default', dict()), ('hybrid_4', dict(method='hybrid', coarse=4)),
                    ('hybrid_16', dict(method='hybrid', coarse=16)),
                    ('fixed_5e-7', dict(method='fixed', dt=5e-7)))

#: The ensemble's rows (pre-load N, level m/s^2, dt s): the sensitive Table 1 rows and the
#: levels rows that move most (docs/speed.md).
ENSEMBLE_ROWS = ((17.0, 750.0, 1e-6), (20.0, 750.0, 1e-6), (25.0, 750.0, 1e-6),
                 (30.0, 750.0, 1e-6), (20.0, 750.0, 5e-7), (20.0, 1000.0, 5e-7))
#: Relative perturbations of the pre-load (a change of the steady force of ~1e-8 N).
ENSEMBLE_EPS = (0.0, 1e-9, -1e-9, 2e-9, -2e-9, 3e-9, -3e-9, 4e-9)
ENSEMBLE_METHODS = (('fixed', dict(method='fixed')), ('default', dict()))


def _ensemble_run(task):
    (preload, level, dt), eps, kw, early_stop = task
    r = simulate(BoltParameters(preload=preload * (1.0 + eps), accel_amplitude=level), dt=dt,
                 cycles=40000, stop_when_settled=early_stop, **kw)
    return r.steady.clamp_force


def ensemble_table(workers=2, rows=ENSEMBLE_ROWS, early_stop=True):
    """Steady clamp force of each method on ``rows`` ((pre-load N, level m/s^2, dt s)) with
    the pre-load perturbed by ``ENSEMBLE_EPS``: how far the fixed reference itself moves
    under a perturbation of 1e-9, and whether a method's mean stays on the reference's mean
    (``early_stop`` False: every run for all its 40,000 cycles)."""
    from multiprocessing import Pool
    tasks = [(row, eps, kw, early_stop) for row in rows for _, kw in ENSEMBLE_METHODS
             for eps in ENSEMBLE_EPS]
    with Pool(workers) as pool:
        values = pool.map(_ensemble_run, tasks, chunksize=1)
    n = len(ENSEMBLE_EPS)
    runs = iter(values[i:i + n] for i in range(0, len(values), n))
    return [dict(zip(('preload', 'level', 'dt'), row), **{name: next(runs) for name, _ in
                                                           ENSEMBLE_METHODS}) for row in rows]


def _print_ensemble(rows):
    names = [n for n, _ in ENSEMBLE_METHODS]
    print(f'pre-load perturbed by {", ".join(f"{e:g}" for e in ENSEMBLE_EPS)} (relative); '
          'steady clamp force in N, mean +- sd (min..max)')
    print('| row | ' + ' | '.join(names) + ' | '
          + ' | '.join(f'{n} - fixed (means)' for n in names[1:]) + ' |')
    print('|---' * (2 * len(names)) + '|')
    for r in rows:
        cells = [f'{mean(r[n]):.3f} +- {stdev(r[n]):.3f} '
                 f'({min(r[n]):.3f}..{max(r[n]):.3f})' for n in names]
        diffs = [f'{mean(r[n]) - mean(r["fixed"]):+.3f}' for n in names[1:]]
        print(f'| {r["preload"]:g} N, {r["level"]:g} m/s^2, dt {r["dt"]:g} | '
              + ' | '.join(cells + diffs) + ' |')


def _node_rows(repeats, qos_seconds=10.0):
    """Node figures: warm start, rtf and CPU (:func:`node_figures`), and what sensor-QoS
    subscribers receive (:func:`bolt_vib_ros.bench.node.run`)."""
    out = node_figures(repeats)
    out['sensor_qos'] = bench_node.run(seconds=qos_seconds, rtfs=(1.0, 2.0))
    return out


def _print_kernels(kernels):
    print(f'{"integrator":<22s} {"us/grid step":>12s} {"grid steps/s":>12s} {"rtf":>8s} '
          f'{"x default":>9s} {"window s":>8s} {"steps/cycle":>11s} {"coarse ok":>9s} '
          f'{"coarse rej":>10s} {"rej betw.":>9s} {"smooth":>6s}')
    for name, k in kernels.items():
        pc, smooth = k.get('per_cycle') or {}, k.get('coarse_smooth_fraction')
        counts = ' '.join(f'{pc[c]:{w}.1f}' if c in pc else f'{"-":>{w}s}'
                          for c, w in zip(_COUNTS, (11, 9, 10, 9)))
        print(f'{name:<22s} {k["us_per_step"]:12.4f} {k["steps_per_s"]:12.3g} {k["rtf"]:8.3g} '
              f'{k["x_kernel"]:9.3g} {k["sim_time_s"]:8.3g} {counts} '
              + (f'{smooth:6.1%}' if smooth is not None else f'{"-":>6s}'))


def _checkout(path):
    """``--baseline``: the top folder of a checkout (it holds ``bolt_vib_ros/core``)."""
    if not os.path.isdir(os.path.join(path, 'bolt_vib_ros', 'core')):
        raise argparse.ArgumentTypeError(f'{path} is no checkout of the package (no '
                                         'bolt_vib_ros/core in it)')
    return os.path.abspath(path)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='bench [kernel]', description=__doc__.split('\n')[0])
    ap.add_argument('--smoke', action='store_true', help='short run, no node, no JIT rows')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    ap.add_argument('--accuracy', action='store_true',
                    help='compare methods with the fixed dt = 1e-6 reference on the quick rows')
    ap.add_argument('--repeats', type=COUNT, default=None,
                    help='runs per figure, >= 1 (default 3, --smoke 1)')
    ap.add_argument('--cycles', type=COUNT, default=None,
                    help='kernel window in cycles, >= 1 (default 200, --smoke 20)')
    ap.add_argument('--no-node', action='store_true')
    ap.add_argument('--ensemble', action='store_true',
                    help='sensitive rows, the pre-load perturbed by 1e-9: fixed and default')
    ap.add_argument('--studies', action='store_true',
                    help='also time the CI studies step (make ci-studies; with --baseline '
                         'for both checkouts)')
    ap.add_argument('--baseline', metavar='PATH', default=None, type=_checkout,
                    help='also time the fixed and hybrid kernels of another checkout '
                         '(e.g. git worktree add /tmp/before <commit>) in the same run')
    args = ap.parse_args(argv)
    repeats = args.repeats or (1 if args.smoke else 3)
    cycles = args.cycles or (20 if args.smoke else 200)
    result = dict(loadavg=os.getloadavg(), cpus=os.cpu_count(), default_method=DEFAULT_METHOD,
                  default_dt=DEFAULT_DT, repeats=repeats, targets=TARGETS,
                  preload=BENCH_PRELOAD, output_rate_hz=BENCH_DECIMATION_HZ)

    if args.ensemble:
        result['ensemble'] = ensemble_table()
    elif args.accuracy:
        result['accuracy'] = accuracy_table(ACCURACY_METHODS)
    else:
        _measure(result, args, repeats, cycles)
    if args.json:
        print(json.dumps(result, indent=1))
    elif args.ensemble:
        print(f'load average {load(result["loadavg"])}')
        _print_ensemble(result['ensemble'])
    elif args.accuracy:
        _print_accuracy(result['accuracy'], result['loadavg'])
    else:
        _print_result(result, args, cycles)
    return 0


def _measure(result, args, repeats, cycles):
    kernels, loads = {}, {}
    result['loads'] = loads
    _measured(kernels, loads, 'default', kernel_figure, DEFAULT_METHOD, DEFAULT_DT, cycles,
              repeats)
    kernels['fixed_dt_1e-6'] = kernel_figure('fixed', 1e-6, cycles, repeats)
    kernels['fixed_dt_4e-6'] = kernel_figure('fixed', 4e-6, cycles, repeats)
    kernels['hybrid_4'] = kernel_figure('hybrid', 1e-6, cycles, repeats, coarse=4)
    kernels['hybrid_16'] = kernel_figure('hybrid', 1e-6, cycles, repeats, coarse=16)
    if args.baseline:
        for method in ('fixed', 'hybrid'):
            _measured(kernels, loads, f'baseline_{method}', baseline_figure, args.baseline,
                      method, 1e-6, cycles, repeats)
        kernels['again_default'] = kernel_figure(DEFAULT_METHOD, DEFAULT_DT, cycles, repeats)
        kernels['again_fixed_dt_1e-6'] = kernel_figure('fixed', 1e-6, cycles, repeats)
    kernels['python_rk5'] = python_figure(200 if args.smoke else 1000, repeats)
    result['kernels'] = kernels
    result['span'] = span_figures(1 if args.smoke else 5, repeats)
    for rows in (kernels, result['span']):
        for k in rows.values():
            k['x_kernel'] = k['rtf'] / rows['default']['rtf']
    if args.smoke or args.no_node:
        result['node'] = dict(available=False, reason='skipped (--smoke/--no-node)')
    else:
        _measured(result, loads, 'node', _node_rows, repeats)
        _measured(result, loads, 'first_sample', first_sample_figures)
        if args.baseline:
            _measured(result, loads, 'baseline_node', node_figures, repeats, path=args.baseline)
            _measured(result, loads, 'baseline_first_sample', first_sample_figures, args.baseline)
        for key, kernel in (('node', 'default'), ('baseline_node', 'baseline_hybrid')):
            node = result.get(key, {})
            if node.get('available') and 'achieved_rtf' in node.get('fast', {}):
                node['fast_vs_kernel'] = node['fast']['achieved_rtf'] / kernels[kernel]['rtf']
    if args.studies:
        _measured(result, loads, 'studies', studies_figure)
        if args.baseline:
            _measured(result, loads, 'baseline_studies', studies_figure, args.baseline)
    if not args.smoke:
        result['jit'] = jit_figures(1 if repeats < 3 else 2)
    result['loadavg_end'] = os.getloadavg()
    result['issue_table'] = issue_table(result)


def _print_accuracy(rows, load0):
    names = [n for n, _ in ACCURACY_METHODS]
    print(f'load average {load(load0)}; reference: fixed dt = 1e-6 s; default '
          f'{DEFAULT_METHOD} coarse {DEFAULT_COARSE}')
    print('preload_N  reference_N  ' + '  '.join(f'{n:>12s}  {"diff":>7s}' for n in names)
          + '  settled')
    for r in rows:
        print(f'{r["preload"]:9.1f}  {r["reference"]:11.3f}  '
              + '  '.join(f'{r[n]:12.3f}  {r[n + "_diff"]:+7.3f}' for n in names)
              + '  ' + ''.join('y' if r[k] else 'n' for k in
                               ['reference_settled'] + [n + '_settled' for n in names]))
    print('worst |diff| N: ' + ', '.join(f'{n} {max(abs(r[n + "_diff"]) for r in rows):.3f}'
                                         for n in names) + ' (criterion 0.05 N)')


def _print_result(result, args, cycles):
    kernels = result['kernels']
    print(f'bolt_vib_ros bench: default method {DEFAULT_METHOD} (coarse {DEFAULT_COARSE}), '
          f'dt {DEFAULT_DT:g} s, {BENCH_PRELOAD:g} N, 750 m/s^2, a sample every '
          f'{1.0 / BENCH_DECIMATION_HZ:g} s, {cycles} cycles after 50, {result["repeats"]} '
          f'repeats (median), load average {load(result["loadavg"])} -> '
          f'{result["loadavg_end"][0]:.2f}, {os.cpu_count()} cpus')
    print('speeds in grid steps of 1e-6 s of simulated time (fixed_dt_4e-6: of 4e-6 s); '
          'steps/cycle = steps the method took per 2 ms cycle')
    _print_kernels(kernels)
    print(f'target: kernel >= {TARGETS["kernel_rtf"]:g}x real time at Table-1 accuracy: '
          f'default {kernels["default"]["rtf"]:.2f}x')
    print(f'same span ({1 if args.smoke else 5} cycles from the state after 20), end clamp '
          'force error against fixed dt = 2.5e-7 s:')
    for name, k in result['span'].items():
        extra = f', {k["solver_steps"]} solver steps' if 'solver_steps' in k else ''
        print(f'  {name:<24s} rtf {k["rtf"]:9.3g} ({k["x_kernel"]:.3g} x default), clamp '
              f'error {k["clamp_error_N"]:.2e} N{extra}')
    node = result['node']
    if not node.get('available'):
        print(node['reason'])
    else:
        fast, rt1 = node.get('fast', {}), node.get('rtf1', {})
        print('node as fast as possible: ' + (fast.get('error') or (
            f'achieved rtf {fast["achieved_rtf"]:.2f} ({node["fast_vs_kernel"]:.0%} of the '
            f'kernel, target >= {TARGETS["node_fast_vs_kernel"]:.0%}), cpu '
            f'{fast["cpu_fraction"]:.0%}')))
        print('node at rtf 1: ' + (rt1.get('error') or (
            f'achieved rtf {rt1["achieved_rtf"]:.3f}, cpu {rt1["cpu_fraction"]:.1%} of one '
            f'core (target <= {TARGETS["node_cpu_fraction_rtf1"]:.0%}), warm start to first '
            f'clamp_force {rt1["first_sample_s"]:.2f} s (target <= '
            f'{TARGETS["warm_start_s"]:g} s)')))
        if 'sensor_qos' in node:
            print('\n'.join(bench_node.report(node['sensor_qos'])))
    if 'jit' in result:
        print(f'JIT: cold cache import + compile {result["jit"]["cold_compile_s"]:.1f} s, '
              f'warm cache {result["jit"]["warm_load_s"]:.2f} s')
    _print_issue_table(result['issue_table'], args.baseline)
