"""The worked example of docs/excitation.md: does this joint loosen faster under random vibration
than under a sine of the same RMS? Two studies (the sine, and random over three seeds), then
the figure docs/img/random_vs_sine.png of the clamp force per 2 ms window and the printed
loss rates.

    PYTHONPATH=. .venv/bin/python scripts/random_vs_sine.py [--seconds 1.0] [--out DIR]
"""

import argparse
import csv
import glob
import json
import math
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Sine of 300 m/s^2 at 500 Hz: RMS 300 / sqrt 2 = 212.1 m/s^2. Flat random 100-1000 Hz at
#: 50 m2/s3: RMS sqrt(50 x 900) = 212.1 m/s^2, unclipped, so both carry the same RMS.
AMPLITUDE, FREQUENCY, PSD, WINDOW = 300.0, 500.0, '100:50, 1000:50', 0.002
#: Monte Carlo over the noise: one random run per seed.
SEEDS = (1, 2, 3)
# initial_motion base: the analytic sine's base starts at its velocity A / omega and the bolt
# with it; with 'rest' the bolt would take that velocity step as a shock at t = 0 and loosen
# more than under the same sine started smoothly. A generated base starts at rest either way.


def study(out, cycles, extra):
    cmd = [sys.executable, '-m', 'bolt_vib_ros.study', '--set', f'accel_amplitude={AMPLITUDE:g}',
           '--set', f'frequency={FREQUENCY:g}', '--set', f'statistics_period={WINDOW:g}',
           '--set', 'initial_motion=base',
           '--cycles', str(cycles), '--no-check-dt', '--no-early-stop', '--no-plot',
           '--quiet', '--in-process', '--out', out] + extra
    subprocess.run(cmd, check=True, cwd=REPO)


def series(out):
    """``[(seed or None, t_end, mean clamp force)]`` of every run of a study, by seed."""
    with open(os.path.join(out, 'results.csv')) as fh:
        seed = {r['id']: int(r['random_seed']) if r.get('random_seed') else None
                for r in csv.DictReader(fh)}
    runs = []
    for path in glob.glob(os.path.join(out, 'cycles', '*.csv')):
        with open(path) as fh:
            head = json.loads(fh.readline()[1:])
            rows = list(csv.DictReader(fh))
        runs.append((seed[head['case']], [float(r['t_end']) for r in rows],
                     [float(r['mean_clamp_force']) for r in rows]))
    return sorted(runs, key=lambda r: r[0] or 0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=1.0, help='simulated s per run')
    ap.add_argument('--out', default='/tmp/random_vs_sine', help='study output folder')
    args = ap.parse_args()
    cycles = int(round(args.seconds / WINDOW))
    sine_out, random_out = args.out + '/sine', args.out + '/random'
    for d in (sine_out, random_out):
        subprocess.run(['rm', '-rf', d], check=True)
    study(sine_out, cycles, [])
    study(random_out, cycles, ['--set', 'excitation=random', '--set', f'psd={PSD}',
                               '--set', 'random_clip=0', '--sweep',
                               'random_seed=' + ','.join(map(str, SEEDS))])
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    print(f'same RMS {AMPLITUDE / math.sqrt(2):.1f} m/s^2; clamp force loss over '
          f'{args.seconds:g} s (mean of the last 10 windows against 20 N):')
    for label, out, style in (('sine 300 m/s^2, 500 Hz', sine_out, '-'),
                              ('random 100-1000 Hz, 50 m2/s3', random_out, '--')):
        for i, (seed, t, f) in enumerate(series(out)):
            name = label + ('' if seed is None else f', seed {seed}')
            ax.plot(t, f, style, lw=1, color='C0' if seed is None else f'C{i + 1}', label=name)
            end = sum(f[-10:]) / len(f[-10:])
            print(f'  {name:<38}: {20.0 - end:.3f} N ({(20.0 - end) / t[-1]:.3f} N/s)')
    ax.set_xlabel('simulated time (s)')
    ax.set_ylabel('clamp force, mean per 2 ms window (N)')
    ax.set_title('Loosening under a sine and under random vibration of the same RMS')
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(REPO, 'docs', 'img', 'random_vs_sine.png')
    fig.savefig(path, dpi=110)
    print('figure', os.path.relpath(path, REPO))


if __name__ == '__main__':
    main()
