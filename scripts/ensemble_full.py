"""The fixed step's and the default's own spread on Table 1 rows run in full (no early stop).

``bench --ensemble`` perturbs the pre-load by 1e-9 and stops each run when it settles; this
runs its ensemble (:func:`bolt_vib_ros.bench.kernel.ensemble_table`) on the given rows for all
40,000 cycles, as ``python -m bolt_vib_ros.study --no-early-stop`` does, so that a difference
between two full runs can be set against each method's own spread. Prints the bench's table
and each run's value (N, in the order of ``ENSEMBLE_EPS``):

    PYTHONPATH=. .venv/bin/python scripts/ensemble_full.py --preloads 17 30 --workers 2
"""

import argparse

from bolt_vib_ros.bench.kernel import ENSEMBLE_METHODS, _print_ensemble, ensemble_table


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--preloads', type=float, nargs='+', default=[17.0, 30.0])
    ap.add_argument('--level', type=float, default=750.0)
    ap.add_argument('--dt', type=float, default=1e-6)
    ap.add_argument('--workers', type=int, default=2)
    args = ap.parse_args()
    rows = ensemble_table(args.workers, [(p, args.level, args.dt) for p in args.preloads],
                          early_stop=False)
    print('no early stop: every run 40,000 cycles')
    _print_ensemble(rows)
    for r in rows:
        for name, _ in ENSEMBLE_METHODS:
            print(f'{r["preload"]:g} N {name}: ' + ' '.join(f'{v:.3f}' for v in r[name]))


if __name__ == '__main__':
    main()
