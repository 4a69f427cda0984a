"""Interleaved A/B of the default kernel of several checkouts (issue 20).

    PYTHONPATH=. python scripts/kernel_ab.py [--rounds 3] [--cpus 0 1] CHECKOUT...

Each round runs every checkout once per CPU (``taskset``), each in a subprocess with its own
numba cache, through the public API (bench's ``baseline_figure`` code: 200 cycles after 50 at
the bench's load case, median of 3). On a shared machine one run can be 30 % off; the
interleaving and the medians over rounds are what make two checkouts comparable.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

from bolt_vib_ros.bench.kernel import _BASELINE_CODE, BENCH_PRELOAD


def rtf(path, cpu, cache):
    """Real-time factor of ``path``'s default kernel pinned to ``cpu``."""
    args = ['taskset', '-c', str(cpu), sys.executable, '-c', _BASELINE_CODE, path, 'hybrid',
            '1e-06', '200', '3', repr(BENCH_PRELOAD), '1000']
    r = subprocess.run(args, env=dict(os.environ, NUMBA_CACHE_DIR=cache), capture_output=True,
                       text=True, check=True)
    out = json.loads(r.stdout.strip().splitlines()[-1])
    return out['sim_time_s'] / out['wall']


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('checkouts', nargs='+')
    ap.add_argument('--rounds', type=int, default=3)
    ap.add_argument('--cpus', type=int, nargs='+', default=[0, 1])
    args = ap.parse_args()
    figures = {p: [] for p in args.checkouts}
    with tempfile.TemporaryDirectory() as tmp:
        caches = {p: os.path.join(tmp, str(i)) for i, p in enumerate(args.checkouts)}
        for p in args.checkouts:                # compile each once, untimed
            rtf(p, args.cpus[0], caches[p])
        for k in range(args.rounds):
            for cpu in args.cpus:
                for p in args.checkouts:
                    figures[p].append(rtf(p, cpu, caches[p]))
                    print(f'round {k} cpu {cpu} {p}: rtf {figures[p][-1]:.2f} (load '
                          f'{os.getloadavg()[0]:.2f})', flush=True)
    for p, f in figures.items():
        print(f'{p}: median rtf {statistics.median(f):.2f} over {len(f)} runs '
              f'(min {min(f):.2f}, max {max(f):.2f})')


if __name__ == '__main__':
    main()
