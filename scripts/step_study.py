"""Step-size study: steady clamp force of Table 1 rows against the integration step.

Usage: python scripts/step_study.py [--preloads 17,20,25,40,45] [--dts 4e-6,2e-6,1e-6,5e-7]
       [--cycles 6000] [--jobs 2] [--method fixed]

The default method is the plain fixed-step RK5 (the step the paper describes);
``--method hybrid`` studies the default of the library with dt as its grid.

Prints a markdown table (one row per pre-load, one column per dt) of the steady
clamp force in N (``*`` marks a run that had not settled), and the largest
difference between consecutive steps among the rows that settle.
"""

import argparse
import time

from bolt_vib_ros.core.simulate import METHODS
from bolt_vib_ros.study.cli import TABLE1_PAPER, run_study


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
    table = {}
    for dt in dts:
        results, _ = run_study(preloads, [args.level], 500.0, dt, args.cycles, args.jobs,
                               check_dt=False, early_stop=True, quiet=True,
                               method=args.method)
        for res in results:
            table[(res['preload'], dt)] = res
    print(f'| P (N) | paper (N) | ' + ' | '.join(f'dt = {dt:g} s' for dt in dts) + ' |')
    print('|---:|---:|' + '---:|' * len(dts))
    for preload in preloads:
        cells = []
        for dt in dts:
            res = table[(preload, dt)]
            st = res['steady']
            if res['diverged'] or st is None:
                cells.append('diverged')
            else:
                mark = '' if st['settled'] else '*'
                cells.append(f"{st['clamp_force']:.3f}{mark}")
        paper = TABLE1_PAPER.get(preload, (float('nan'),))[0]
        print(f'| {preload:g} | {paper:.3f} | ' + ' | '.join(cells) + ' |')
    print(f'\n(* not settled within {args.cycles} cycles) wall time '
          f'{time.perf_counter() - started:.0f} s')


if __name__ == '__main__':
    main()
