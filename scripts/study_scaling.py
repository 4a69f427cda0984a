"""Study throughput on 1, 2, ... local Dask workers, and the parallel efficiency.

Usage::

    python scripts/study_scaling.py --workers 1,2 -- --preset table1

Runs the same study (the arguments after ``--``) once per worker count, each in
a fresh temporary folder, and prints per run: wall time, cluster start time,
simulated seconds, throughput (simulated s per wall s), the summed per-run
worker time, and the parallel efficiency ``throughput(n) / (n throughput(1))``.
Timing figures: they depend on what else the machine runs (the load average
is printed before and after).
"""

import argparse
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bolt_vib_ros.study import cli as study  # noqa: E402
from bolt_vib_ros.study.files import read_results  # noqa: E402


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    rest = []
    if '--' in argv:
        i = argv.index('--')
        argv, rest = argv[:i], argv[i + 1:]
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--workers', default='1,2', help='worker counts, comma-separated')
    args = parser.parse_args(argv)
    counts = [int(n) for n in args.workers.split(',')]
    load = ' '.join(open('/proc/loadavg').read().split()[:3]) if os.path.exists(
        '/proc/loadavg') else 'n/a'
    print(f'study_scaling: {" ".join(rest)}; workers {counts}; {os.cpu_count()} cpus; '
          f'load average {load}')
    lines = []
    base = None
    for n in counts:
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, 'out')
            code = study.main(rest + ['--out', out, '--workers', str(n), '--quiet',
                                      '--no-plot'])
            if code != 0:
                print(f'study_scaling: the study with {n} worker(s) exited {code}')
                return code
            with open(os.path.join(out, 'study.json')) as fh:
                meta = json.load(fh)
            busy = sum(float(r['wall_s']) for r in read_results(os.path.join(out,
                                                                             'results.csv')))
        thr = meta['throughput_sim_s_per_wall_s']
        if base is None:
            base = thr / counts[0]
        lines.append(f"{n:>7} {meta['wall_s']:>8.1f} {meta['startup_s']:>9.1f} "
                     f"{meta['simulated_s']:>9.1f} {thr:>10.2f} {busy:>11.1f} "
                     f'{thr / (n * base):>10.2f}')
    load = ' '.join(open('/proc/loadavg').read().split()[:3]) if os.path.exists(
        '/proc/loadavg') else 'n/a'
    print(f'\nload average after: {load}')
    print('workers   wall s  startup s  sim s     sim s/s  worker s   efficiency')
    print('\n'.join(lines))
    return 0


if __name__ == '__main__':
    sys.exit(main())
