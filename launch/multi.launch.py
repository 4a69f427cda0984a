"""Several virtual bolts on one graph: ``ros2 launch bolt_vib_ros multi.launch.py count:=3``.

Starts ``count`` sim_nodes in the namespaces ``bolt_1`` .. ``bolt_<count>``, or one per
namespace of ``bolts:=bolt_1,rig/bolt_2`` (the syntax of ``monitored.launch.py``; topics
``/bolt_1/clamp_force`` etc.; ``/diagnostics`` is shared, each status named after its
node). ``/clock`` is one topic of the whole graph, so one bolt at most publishes it:
``clock:=first`` (default) lets the first bolt publish it, ``clock:=none`` none. Each bolt is
paced by the wall clock and stamps its messages in its own simulated time (its start
stamp plus t); at real_time_factor 1 they agree with ``/clock`` within the start-up offset.

Arguments: ``count`` (default 2) or ``bolts``, ``clock``, ``params_file``, ``log_level`` and
the main parameters of ``sim.launch.py`` (given ones win over the file, for every bolt).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from bolt_vib_ros.ros.launch_plan import (MAIN_PARAMETERS, UNSET, bolt_namespaces,
                                          multi_bolt_nodes)
from bolt_vib_ros.sim.interface import SPECS


def _nodes(context):
    def arg(name):
        return LaunchConfiguration(name).perform(context)
    arguments = {name: arg(name) for name, _ in MAIN_PARAMETERS}
    bolts = multi_bolt_nodes(bolt_namespaces(arg('bolts'), arg('count'), default_count=2),
                             arg('params_file'), arguments, SPECS, clock=arg('clock'))
    return [Node(package='bolt_vib_ros', executable='sim_node', name='bolt_sim',
                 namespace=namespace, parameters=parameters,
                 arguments=['--ros-args', '--log-level', LaunchConfiguration('log_level')],
                 output='screen', emulate_tty=True)
            for namespace, parameters in bolts]


def generate_launch_description():
    default_params = PathJoinSubstitution(
        [FindPackageShare('bolt_vib_ros'), 'config', 'params.yaml'])
    return LaunchDescription([
        DeclareLaunchArgument('count', default_value=UNSET,
                              description='number of bolts (default 2)'),
        DeclareLaunchArgument('bolts', default_value=UNSET,
                              description='bolt namespaces separated by commas (or count)'),
        DeclareLaunchArgument('clock', default_value='first',
                              description="who publishes /clock: 'first' (bolt_1) or 'none'"),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameters file of every sim_node'),
        DeclareLaunchArgument('log_level', default_value='info', description='logging level'),
        *[DeclareLaunchArgument(name, default_value=UNSET,
                                description=f'{text} (default: the params file)')
          for name, text in MAIN_PARAMETERS],
        OpaqueFunction(function=_nodes),
    ])
