"""Step-size study: steady clamp force of Table 1 rows against the integration step.

Usage: python scripts/step_study.py [--preloads 17,20,25,40,45] [--dts 4e-6,2e-6,1e-6,5e-7]
       [--cycles 6000] [--jobs 2] [--method fixed]

The default method is the plain fixed-step RK5 (the step the paper describes); ``--method
hybrid`` studies the library's default with dt as its grid. Prints a Markdown table (one row
per pre-load, one column per dt) of the steady clamp force in N (``*``: not settled).
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
import itertools
import time

from bolt_vib_ros.core import BoltParameters, simulate
from bolt_vib_ros.core.simulate import METHODS
from bolt_vib_ros.study.report import TABLE1_PAPER


def _run(job):
    preload, dt, level, cycles, method = job
    res = simulate(BoltParameters(preload=preload, accel_amplitude=level), cycles=cycles,
                   dt=dt, method=method, stop_when_settled=True)
    st = res.steady
    if res.diverged or st is None:
        return 'diverged'
    return f'{st.clamp_force:.3f}' + ('' if st.settled else '*')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--preloads', default='17,20,25,40,45')
    parser.add_argument('--dts', default='4e-6,2e-6,1e-6,5e-7')
    parser.add_argument('--level', type=float, default=750.0)
    parser.add_argument('--cycles', type=int, default=6000)
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--method', default='fixed', choices=METHODS)
    args = parser.parse_args()
    preloads = [float(v) for v in args.preloads.split(',')]
    dts = [float(v) for v in args.dts.split(',')]
    started = time.perf_counter()
    jobs = [(p, dt, args.level, args.cycles, args.method)
            for p, dt in itertools.product(preloads, dts)]
    with ProcessPoolExecutor(args.jobs) as pool:
        cells = dict(zip([(j[0], j[1]) for j in jobs], pool.map(_run, jobs)))
    print('| P (N) | paper (N) | ' + ' | '.join(f'dt = {dt:g} s' for dt in dts) + ' |')
    print('|---:|---:|' + '---:|' * len(dts))
    for p in preloads:
        paper = TABLE1_PAPER.get(p, (float('nan'),))[0]
        print(f'| {p:g} | {paper:.3f} | ' + ' | '.join(cells[(p, dt)] for dt in dts) + ' |')
    print(f'\n(* not settled within {args.cycles} cycles) wall time '
          f'{time.perf_counter() - started:.0f} s')


if __name__ == '__main__':
    main()
