"""The fixed step's and the default's own spread on Table 1 rows run in full (no early stop).

``bench --ensemble`` perturbs the pre-load by 1e-9 and stops each run when it settles; this
runs the given rows for all ``--cycles`` cycles, as ``python -m bolt_vib_ros.study
--no-early-stop`` does, so that a difference between two full runs can be set against the
spread of each method's own ensemble. Prints a Markdown table (N):

    PYTHONPATH=. .venv/bin/python scripts/ensemble_full.py --preloads 17 30 --workers 2
"""

import argparse
from multiprocessing import Pool
import statistics

from bolt_vib_ros.bench.kernel import ENSEMBLE_EPS
from bolt_vib_ros.core import BoltParameters, simulate


def run(task):
    preload, level, dt, cycles, eps, method = task
    r = simulate(BoltParameters(preload=preload * (1.0 + eps), accel_amplitude=level), dt=dt,
                 cycles=cycles, stop_when_settled=False, method=method)
    return r.steady.clamp_force


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--preloads', type=float, nargs='+', default=[17.0, 30.0])
    ap.add_argument('--level', type=float, default=750.0)
    ap.add_argument('--dt', type=float, default=1e-6)
    ap.add_argument('--cycles', type=int, default=40000)
    ap.add_argument('--workers', type=int, default=2)
    args = ap.parse_args()
    methods = ('fixed', 'hybrid')
    tasks = [(p, args.level, args.dt, args.cycles, eps, m)
             for p in args.preloads for m in methods for eps in ENSEMBLE_EPS]
    with Pool(args.workers) as pool:
        values = pool.map(run, tasks, chunksize=1)
    n = len(ENSEMBLE_EPS)
    print(f'pre-load perturbed by {", ".join(f"{e:g}" for e in ENSEMBLE_EPS)} (relative), '
          f'{args.cycles} cycles each, no early stop; steady clamp force in N, mean +- sd '
          '(min..max), each value in eps order')
    print('| row | fixed | default | default - fixed (means) |')
    print('|---|---|---|---:|')
    for i, p in enumerate(args.preloads):
        fixed = values[2 * i * n:(2 * i + 1) * n]
        default = values[(2 * i + 1) * n:(2 * i + 2) * n]
        cells = [f'{statistics.mean(v):.3f} +- {statistics.stdev(v):.3f} '
                 f'({min(v):.3f}..{max(v):.3f})' for v in (fixed, default)]
        print(f'| {p:g} N, {args.level:g} m/s^2, dt {args.dt:g} | ' + ' | '.join(cells)
              + f' | {statistics.mean(default) - statistics.mean(fixed):+.3f} |')
        print('|  values | ' + ' '.join(f'{v:.3f}' for v in fixed) + ' | '
              + ' '.join(f'{v:.3f}' for v in default) + ' | |')


if __name__ == '__main__':
    main()
