"""Launch virtual bolts, each with its loosening monitor.

``ros2 launch bolt_vib_ros monitored.launch.py``: every bolt runs in its own namespace:
``/<ns>/bolt_sim`` publishes ``/<ns>/clamp_force`` and ``/<ns>/bolt_monitor`` watches it
(status ``/<ns>/bolt_monitor: /<ns>/clamp_force`` on ``/diagnostics``, summary
``/<ns>/bolt_monitor/summary``).

Arguments:

* ``bolts``: namespaces separated by commas (default ``bolt_1``), e.g. ``bolt_1,bolt_2``,
  or ``count``: ``bolt_1`` .. ``bolt_<count>`` (the syntax of ``multi.launch.py``);
* ``preloads``: pre-load in N, one for all or one per bolt (default: the node's 20.0);
* ``accel_amplitudes``: m/s^2, one for all or one per bolt (default: the node's 750.0);
* ``real_time_factor``: of every bolt (default 1.0; 0 = as fast as possible);
* ``monitor_params_file``: a parameters file for the monitors (key ``/**/bolt_monitor``);
* ``log_level``: ``debug``, ``info``, ``warn``, ``error`` (default ``info``).

Example: ``ros2 launch bolt_vib_ros monitored.launch.py bolts:=bolt_1,bolt_2
preloads:=45.0,20.0 accel_amplitudes:=750.0,100.0``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

try:
    from launch_ros.actions import PushROSNamespace
except ImportError:             # before Jazzy
    from launch_ros.actions import PushRosNamespace as PushROSNamespace

from bolt_vib_ros.ros.launch_plan import UNSET, bolt_namespaces, monitored_bolts

ARGUMENTS = (
    ('bolts', UNSET, 'bolt namespaces separated by commas (default bolt_1)'),
    ('count', UNSET, 'number of bolts bolt_1 .. bolt_<count> (or bolts)'),
    ('preloads', '', 'pre-load in N: one for all or one per bolt (empty: 20.0)'),
    ('accel_amplitudes', '', 'base acceleration amplitude in m/s^2: one or one per bolt'),
    ('real_time_factor', '1.0', 'simulated s per wall s of every bolt; 0 = as fast as possible'),
    ('monitor_params_file', '', 'parameters file of the monitors (key /**/bolt_monitor)'),
    ('log_level', 'info', 'logging level'),
)


def _groups(context):
    arg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    log = ['--ros-args', '--log-level', arg['log_level']]
    monitor_files = [arg['monitor_params_file']] if arg['monitor_params_file'] else []
    groups = []
    for bolt in monitored_bolts(bolt_namespaces(arg['bolts'], arg['count']), arg['preloads'],
                                arg['accel_amplitudes'], arg['real_time_factor']):
        groups.append(GroupAction([
            PushROSNamespace(bolt['namespace']),
            Node(package='bolt_vib_ros', executable='sim_node', name='bolt_sim',
                 parameters=[bolt['sim']], arguments=log, output='screen', emulate_tty=True),
            Node(package='bolt_vib_ros', executable='monitor', name='bolt_monitor',
                 parameters=monitor_files + [bolt['monitor']], arguments=log,
                 output='screen', emulate_tty=True),
        ]))
    return groups


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, default, text in ARGUMENTS]
        + [OpaqueFunction(function=_groups)])
