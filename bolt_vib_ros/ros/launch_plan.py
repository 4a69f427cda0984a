"""Launch arguments -> node parameters (the logic of ``launch/*.launch.py``, without launch).

ROS 2 applies a node's ``parameters`` entries in order, later ones winning. So the
params file comes first, and only the main parameters *given on the command line* follow
it: an argument given wins over the file, one not given leaves the file's value, and a
name the file does not set keeps the package default of the parameter table.
"""

import yaml

from bolt_vib_ros.core.parameters import PARAMETERS

#: Main parameters exposed as launch arguments: name and description (the default is the
#: params file's value, or the table's).
MAIN_PARAMETERS = (
    ('preload', 'initial pre-load P in N'),
    ('accel_amplitude', 'base acceleration amplitude in m/s^2'),
    ('frequency', 'excitation frequency in Hz'),
    ('excitation', "'sine' or 'topic' (base_accel)"),
    ('real_time_factor', 'simulated s per wall s; 0 = as fast as possible'),
)
#: Launch-argument default that means "not given".
UNSET = ''


def typed(name, text):
    """The value of launch argument text ``text`` for parameter ``name``.

    Read as YAML (as ``ros2 launch`` reads ``name:=value``), with numbers taken as floats
    for floating-point parameters (``preload:=40`` and ``dt:=1e-6`` included).

    :raises ValueError: for a value of the wrong kind, naming the parameter.
    """
    spec = PARAMETERS[name]
    kind = type(spec.default)
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    if kind is float:
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise ValueError(f'launch argument {name}:={text} is not a number '
                                 f'({spec.unit})') from None
        elif isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
    elif kind is str and not isinstance(value, str):
        value = str(text)
    if type(value) is not kind:
        raise ValueError(f'launch argument {name}:={text} must be a {kind.__name__}')
    return value


def node_parameters(params_file, arguments):
    """The ``parameters`` list of the sim_node ``Node`` action.

    :param params_file: path of the params file.
    :param arguments: ``{name: text}`` of the MAIN_PARAMETERS launch arguments; ``UNSET``
        (empty) means not given on the command line.
    :returns: ``[params_file, {name: value of the given ones}]`` (the dict left out if
        none is given).
    """
    given = {name: typed(name, text) for name, text in arguments.items()
             if text != UNSET and name in dict(MAIN_PARAMETERS)}
    return [params_file] + ([given] if given else [])


def bolt_namespaces(count):
    """Namespaces of ``count`` bolts: ``bolt_1`` .. ``bolt_<count>``."""
    count = int(count)
    if count < 1:
        raise ValueError(f'count must be at least 1, got {count}')
    return [f'bolt_{i}' for i in range(1, count + 1)]


def multi_bolt_nodes(count, params_file, arguments, clock='first'):
    """``[(namespace, parameters)]`` of several bolts in one graph.

    ``/clock`` is one topic of the whole graph: with ``clock: first`` only ``bolt_1``
    publishes it (the others get ``publish_clock: false``), with ``clock: none`` no bolt
    does. Two publishers of ``/clock`` would interleave two simulated times.
    """
    if clock not in ('first', 'none'):
        raise ValueError(f"clock must be 'first' or 'none', got {clock!r}")
    out = []
    for i, ns in enumerate(bolt_namespaces(count)):
        params = node_parameters(params_file, arguments)
        params.append({'publish_clock': clock == 'first' and i == 0})
        out.append((ns, params))
    return out
