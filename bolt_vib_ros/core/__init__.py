"""Pure numerical core of bolt_vib_ros: the Basava-Hess single-bolt assembly model.

Nothing in this subpackage imports rclpy (a test enforces it), so it can be
used from plain Python::

    from bolt_vib_ros.core import BoltParameters, simulate
"""

from bolt_vib_ros.core import _cache

_cache.install()

from bolt_vib_ros.core.layouts import (  # noqa: E402
    COUNTER, CYCLE, Field, Layout, PARAMETER, SAMPLE, STATE)
from bolt_vib_ros.core.parameters import (  # noqa: E402
    BoltParameters, PARAMETER_TABLE, PARAMETERS, ParameterError, ParameterSpec)
from bolt_vib_ros.core.simulate import (  # noqa: E402
    Chunk, DEFAULT_DT, SimulationResult, Simulator, simulate)
from bolt_vib_ros.core.steady import SteadyState, detect_steady_state  # noqa: E402

__all__ = [
    'BoltParameters', 'COUNTER', 'CYCLE', 'Chunk', 'DEFAULT_DT', 'Field', 'Layout', 'PARAMETER',
    'PARAMETERS', 'PARAMETER_TABLE', 'ParameterError', 'ParameterSpec', 'SAMPLE', 'STATE',
    'SimulationResult', 'Simulator', 'SteadyState', 'detect_steady_state', 'simulate',
]
