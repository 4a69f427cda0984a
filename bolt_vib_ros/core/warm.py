"""Compile the core's kernels into the numba cache ahead of the first run.

Else the first ``ros2 run``, study or bench after a build waits for numba. :func:`warm` runs
every kernel signature the package calls; the content-keyed cache (:mod:`._cache`) serves
every build of the same sources. ``make venv`` and ``make run`` call it, never failing::

    python -m bolt_vib_ros.core.warm       # prints the cache folder and the time taken
"""

import argparse
import sys
import time

from bolt_vib_ros.core import _cache
from bolt_vib_ros.core.base_input import BaseInput
from bolt_vib_ros.core.parameters import BoltParameters
from bolt_vib_ros.core.simulate import METHODS, Simulator


def warm():
    """Compile or load every kernel signature the package calls (a few grid steps each)."""
    params = BoltParameters()
    for method in METHODS:
        sim = Simulator(params, method=method)
        sim.advance(16, 1)
        sim.clamp_force()
        base = BaseInput()
        for i in range(6):
            base.push(i * 1e-4, 0.0, 0.0)
        sim.advance(16, 1, base.fill(sim.time, sim.dt, 16))


def main(argv=None):
    """Warm the cache; exit 0 (also when there is nothing to compile)."""
    argparse.ArgumentParser(prog='python -m bolt_vib_ros.core.warm',
                            description=__doc__.splitlines()[0]).parse_args(argv)
    started = time.perf_counter()
    warm()
    print(f'bolt_vib_ros kernels ready in {_cache.cache_dir() or "numba default"} '
          f'({time.perf_counter() - started:.1f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
