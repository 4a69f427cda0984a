"""Compare two sets of study results (before/after a change of the core), as Markdown.

Usage: python scripts/compare_results.py BEFORE AFTER {table1,levels}

BEFORE and AFTER each hold the folders ``<preset>_fixed`` and ``<preset>_hybrid`` written by
``python -m bolt_vib_ros.study.cli --preset <preset> --method {fixed,hybrid} --no-check-dt
--out <folder>`` (``results.csv`` in each). Prints one row per load case: the paper's steady
clamp force (Table 1 only), the fixed step before and after, the hybrid before and the
default (hybrid) after, and their differences in N.
"""

import argparse
import csv
import os

from bolt_vib_ros.study.cli import TABLE1_PAPER


def load(folder):
    """{(preload N, level m/s^2): steady clamp force N} of a study's results.csv."""
    with open(os.path.join(folder, 'results.csv')) as fh:
        return {(float(r['preload_N']), float(r['level_mps2'])):
                float(r['steady_clamp_force_N']) for r in csv.DictReader(fh)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('before')
    ap.add_argument('after')
    ap.add_argument('preset', choices=('table1', 'levels'))
    args = ap.parse_args()
    bf, bh, af, ah = (load(os.path.join(d, f'{args.preset}_{m}'))
                      for d in (args.before, args.after) for m in ('fixed', 'hybrid'))
    paper = args.preset == 'table1'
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


if __name__ == '__main__':
    main()
