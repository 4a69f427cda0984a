"""Compare study results of the fixed step and the default (hybrid), as Markdown.

Usage: python scripts/compare_results.py [BEFORE] AFTER {table1,levels}

Each folder holds ``<preset>_fixed`` and ``<preset>_hybrid`` written by ``python -m
bolt_vib_ros.study --preset <preset> --method {fixed,hybrid} --no-check-dt --out <folder>``
(``results.csv`` in each). With one folder: a row per load case with the paper's steady clamp
force (Table 1 only), the fixed step and the default with their +- (half the band of the last
cycles), and the differences in N. With two (before and after a change of the core): the
fixed step and the hybrid before and after, and their differences.
"""

import argparse
import csv
import os

from bolt_vib_ros.study.cli import TABLE1_PAPER


def _column(row, *names):
    for name in names:
        if name in row:
            return float(row[name])
    raise KeyError(f'none of {names} in results.csv')


def load(folder):
    """{(preload N, level m/s^2): (steady clamp force N, +- N)} of a study's results.csv
    (the column names of before and after issue 17)."""
    with open(os.path.join(folder, 'results.csv')) as fh:
        return {(_column(r, 'preload', 'preload_N'), _column(r, 'accel_amplitude', 'level_mps2')):
                (float(r['steady_clamp_force_N']), float(r.get('plusminus_N') or 'nan'))
                for r in csv.DictReader(fh)}


def one(folder, preset):
    fixed, default = (load(os.path.join(folder, f'{preset}_{m}')) for m in ('fixed', 'hybrid'))
    paper = preset == 'table1'
    print('| P (N) | level (m/s^2) | ' + ('paper (N) | ' if paper else '')
          + 'fixed (N) | default (N) | default - fixed (N) |'
          + (' fixed - paper (N) | default - paper (N) |' if paper else ''))
    print('|---:|---:|' + ('---:|' if paper else '') + '---:|' * 3 + ('---:|---:|' if paper else ''))
    for key in sorted(fixed):
        (f, fpm), (d, dpm) = fixed[key], default[key]
        row = f'| {key[0]:g} | {key[1]:g} | '
        if paper:
            row += f'{TABLE1_PAPER[key[0]][0]:.3f} | '
        row += f'{f:.3f} +- {fpm:.3f} | {d:.3f} +- {dpm:.3f} | {d - f:+.3f} |'
        if paper:
            p = TABLE1_PAPER[key[0]][0]
            row += f' {f - p:+.3f} | {d - p:+.3f} |'
        print(row)
    print(f'\nlargest |default - fixed| {max(abs(default[k][0] - fixed[k][0]) for k in fixed):.3f} N'
          + (f'; rows within 0.2 N of the paper: fixed '
             f'{sum(abs(fixed[k][0] - TABLE1_PAPER[k[0]][0]) <= 0.2 for k in fixed)}, default '
             f'{sum(abs(default[k][0] - TABLE1_PAPER[k[0]][0]) <= 0.2 for k in fixed)} '
             f'of {len(fixed)}' if paper else ''))


def two(before, after, preset):
    bf, bh, af, ah = ({k: v[0] for k, v in load(os.path.join(d, f'{preset}_{m}')).items()}
                      for d in (before, after) for m in ('fixed', 'hybrid'))
    paper = preset == 'table1'
    print('| P (N) | level (m/s^2) | ' + ('paper (N) | ' if paper else '')
          + 'fixed before | fixed after | after - before | hybrid before | '
          'default (hybrid) after | default - fixed after |'
          + (' default - paper |' if paper else ''))
    print('|---:|---:|' + ('---:|' if paper else '') + '---:|' * 6 + ('---:|' if paper else ''))
    for key in sorted(bf):
        row = f'| {key[0]:g} | {key[1]:g} | '
        if paper:
            row += f'{TABLE1_PAPER[key[0]][0]:.3f} | '
        row += (f'{bf[key]:.3f} | {af[key]:.3f} | {af[key] - bf[key]:+.3f} | {bh[key]:.3f} | '
                f'{ah[key]:.3f} | {ah[key] - af[key]:+.3f} |')
        if paper:
            row += f' {ah[key] - TABLE1_PAPER[key[0]][0]:+.3f} |'
        print(row)
    print(f'\nlargest |fixed after - before| {max(abs(af[k] - bf[k]) for k in bf):.3f} N, '
          f'largest |default - fixed after| {max(abs(ah[k] - af[k]) for k in bf):.3f} N')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('folders', nargs='+', metavar='FOLDER', help='[BEFORE] AFTER')
    ap.add_argument('preset', choices=('table1', 'levels'))
    args = ap.parse_args()
    if len(args.folders) > 2:
        ap.error('give one folder, or two (before and after)')
    if len(args.folders) == 1:
        one(args.folders[0], args.preset)
    else:
        two(*args.folders, args.preset)


if __name__ == '__main__':
    main()
