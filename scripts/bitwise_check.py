"""Bitwise fingerprint of the core's runs, to compare two commits (issue 8 and 17's check).

Runs the default (hybrid) and the fixed step for 400,000 steps of dt at 17 N / 750 m/s^2
and 20 N / 1000 m/s^2, in chunks of 50,000 steps with a sample every 100 steps, and hashes
the state, the samples, the cycle rows and the counters (by column name, so a layout that
loses a column still compares on the rest).

    python scripts/bitwise_check.py --write before.json     # on the old commit
    python scripts/bitwise_check.py --compare before.json   # on the new one: IDENTICAL or not
"""

import argparse
import hashlib
import json
import sys

import numpy as np

from bolt_vib_ros.core import BoltParameters
from bolt_vib_ros.core.layouts import COUNTER, CYCLE, SAMPLE, STATE
from bolt_vib_ros.core.simulate import Simulator

CASES = {'17N_750': (17.0, 750.0), '20N_1000': (20.0, 1000.0)}
STEPS, CHUNK, DECIMATION = 400_000, 50_000, 100


def _digest(array):
    return hashlib.sha256(np.ascontiguousarray(array, dtype=np.float64).tobytes()).hexdigest()


def fingerprint():
    """``{case/method/part: sha256}`` of every run."""
    out = {}
    for case, (preload, accel) in CASES.items():
        for method in ('hybrid', 'fixed'):
            sim = Simulator(BoltParameters(preload=preload, accel_amplitude=accel),
                            method=method)
            samples, cycles = [], []
            for _ in range(STEPS // CHUNK):
                chunk = sim.advance(CHUNK, DECIMATION)
                samples.append(chunk.samples)
                cycles.append(chunk.cycles)
            key = f'{case}/{method}'
            for name in STATE.names:
                out[f'{key}/state/{name}'] = _digest(sim.state[STATE.index(name)])
            for name in COUNTER.names:
                out[f'{key}/counter/{name}'] = _digest(sim.counters[COUNTER.index(name)])
            for layout, rows in ((SAMPLE, np.concatenate(samples)),
                                 (CYCLE, np.concatenate(cycles))):
                out[f'{key}/{layout.title}/rows'] = str(rows.shape[0])
                for name in layout.names:
                    out[f'{key}/{layout.title}/{name}'] = _digest(rows[:, layout.index(name)])
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument('--write', metavar='JSON')
    group.add_argument('--compare', metavar='JSON')
    args = parser.parse_args(argv)
    now = fingerprint()
    if args.write:
        with open(args.write, 'w') as f:
            json.dump(now, f, indent=1, sort_keys=True)
        print(f'wrote {len(now)} hashes to {args.write}')
        return 0
    with open(args.compare) as f:
        before = json.load(f)
    common = sorted(set(before) & set(now))
    differ = [k for k in common if before[k] != now[k]]
    only = sorted(set(before) ^ set(now))
    print(f'{len(common)} hashes compared; only on one side: {only or "none"}')
    for k in differ:
        print(f'DIFFERENT {k}')
    print('IDENTICAL' if not differ else f'{len(differ)} DIFFERENT')
    return 0 if not differ else 1


if __name__ == '__main__':
    sys.exit(main())
