"""Fixed-step reference runs shared by the core tests (computed once per test session)."""

import functools

from bolt_vib_ros.core import BoltParameters, simulate


@functools.lru_cache(maxsize=None)
def fixed_reference(preload, level=750.0, cycles=4000):
    """The fixed dt = 1e-6 s run of a load case, with early stop (:func:`simulate`)."""
    return simulate(BoltParameters(preload=preload, accel_amplitude=level), cycles=cycles,
                    method='fixed', stop_when_settled=True)
