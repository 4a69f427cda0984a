"""Launch the virtual bolt: ``ros2 launch bolt_vib_ros sim.launch.py``.

Arguments:

* ``params_file``: parameters file (default: the package's ``config/params.yaml``, keyed
  ``/**`` so that it reaches any node name and namespace);
* ``namespace``: namespace of the node (default: none), e.g. ``bolt_1``;
* ``node_name``: node name (default ``bolt_sim``);
* ``log_level``: ``debug``, ``info``, ``warn``, ``error`` (default ``info``);
* the main parameters ``preload`` (N), ``accel_amplitude`` (m/s^2), ``frequency`` (Hz),
  ``excitation`` (``sine`` or ``topic``), ``real_time_factor`` (0 = as fast as possible):
  one given on the command line wins over the file; one not given leaves the file's
  value (and the package default where the file says nothing).

Example: ``ros2 launch bolt_vib_ros sim.launch.py preload:=45.0 real_time_factor:=0.0``.
Several bolts with one ``/clock``: ``multi.launch.py``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from bolt_vib_ros.ros.launch_plan import MAIN_PARAMETERS, UNSET, node_parameters
from bolt_vib_ros.sim.interface import SPECS


def _nodes(context):
    """The sim_node action, with the parameters the arguments ask for."""
    arguments = {name: LaunchConfiguration(name).perform(context)
                 for name, _ in MAIN_PARAMETERS}
    params_file = LaunchConfiguration('params_file').perform(context)
    return [Node(
        package='bolt_vib_ros',
        executable='sim_node',
        name=LaunchConfiguration('node_name'),
        namespace=LaunchConfiguration('namespace'),
        parameters=node_parameters(params_file, arguments, SPECS),
        arguments=['--ros-args', '--log-level', LaunchConfiguration('log_level')],
        output='screen',
        emulate_tty=True,
    )]


def generate_launch_description():
    default_params = PathJoinSubstitution(
        [FindPackageShare('bolt_vib_ros'), 'config', 'params.yaml'])
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameters file of sim_node'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the node'),
        DeclareLaunchArgument('node_name', default_value='bolt_sim',
                              description='name of the node'),
        DeclareLaunchArgument('log_level', default_value='info',
                              description='logging level'),
        *[DeclareLaunchArgument(name, default_value=UNSET,
                                description=f'{text} (default: the params file)')
          for name, text in MAIN_PARAMETERS],
        OpaqueFunction(function=_nodes),
    ])
