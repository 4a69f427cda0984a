"""Run virtual bolts and their monitors in one process, without ``ros2 launch``.

``python -m bolt_vib_ros.monitor.run --bolts bolt_1,bolt_2 --preloads 45,20`` (or
``--count 2``; ``make run-monitored``) starts, per namespace, the nodes that
``launch/monitored.launch.py`` starts (the same plan, :mod:`bolt_vib_ros.ros.launch_plan`),
all spun by one executor, until Ctrl-C. Arguments after ``--ros-args`` go to rclpy.
"""

import argparse
import functools
import sys

from rclpy.parameter import Parameter

from bolt_vib_ros.monitor.node import BoltMonitorNode
from bolt_vib_ros.ros import process
from bolt_vib_ros.ros.launch_plan import bolt_namespaces, monitored_bolts
from bolt_vib_ros.sim.node import BoltSimNode


def build_nodes(plan, context=None):
    """Create the nodes of ``plan`` (see :func:`monitored_bolts`): ``[sim, monitor, ...]``."""
    nodes = []
    try:
        for bolt in plan:
            for make, key in ((functools.partial(BoltSimNode, 'bolt_sim'), 'sim'),
                              (BoltMonitorNode, 'monitor')):
                nodes.append(make(namespace=bolt['namespace'], context=context,
                                  parameter_overrides=[Parameter(k, value=v)
                                                       for k, v in bolt[key].items()]))
    except Exception:
        for node in nodes:
            node.destroy_node()
        raise
    return nodes


def main(argv=None):
    """Entry point (exit 0 on Ctrl-C and SIGTERM, also repeated; 2 on invalid arguments or
    parameters; see :func:`bolt_vib_ros.ros.process.run`)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    i = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    parser = argparse.ArgumentParser(prog='python -m bolt_vib_ros.monitor.run',
                                     description=__doc__.split('\n')[0])
    for option, text in (('--bolts', 'namespaces separated by commas (default bolt_1)'),
                         ('--count', 'bolt_1 .. bolt_<count> (or --bolts)'),
                         ('--preloads', 'N: one for all or one per bolt'),
                         ('--accel-amplitudes', 'm/s^2: one for all or one per bolt'),
                         ('--real-time-factor', 'of every bolt (default 1)')):
        parser.add_argument(option, default='', help=text)
    args = parser.parse_args(argv[:i])
    try:
        plan = monitored_bolts(bolt_namespaces(args.bolts, args.count), args.preloads,
                               args.accel_amplitudes, args.real_time_factor)
    except ValueError as exc:
        print(f'monitor_run: {exc}', file=sys.stderr)
        return 2
    return process.run(functools.partial(build_nodes, plan), ['monitor_run'] + argv[i:],
                       'monitor_run')


if __name__ == '__main__':
    sys.exit(main())
