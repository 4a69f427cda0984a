"""Launch the virtual bolt: ``ros2 launch bolt_vib_ros sim.launch.py``.

Arguments:

* ``params_file``: parameters file (default: the package's ``config/params.yaml``);
* ``namespace``: namespace of the node (default: none), e.g. ``bolt_1`` to run several;
* ``node_name``: node name (default ``bolt_sim``; the params file is keyed by it);
* ``log_level``: ``debug``, ``info``, ``warn``, ``error`` (default ``info``).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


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
        Node(
            package='bolt_vib_ros',
            executable='sim_node',
            name=LaunchConfiguration('node_name'),
            namespace=LaunchConfiguration('namespace'),
            parameters=[LaunchConfiguration('params_file')],
            arguments=['--ros-args', '--log-level', LaunchConfiguration('log_level')],
            output='screen',
            emulate_tty=True,
        ),
    ])
