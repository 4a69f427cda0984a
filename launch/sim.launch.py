"""Launch the virtual bolt: ``ros2 launch bolt_vib_ros sim.launch.py``.

Arguments:

* ``params_file``: parameters file (default: the package's ``config/params.yaml``);
* ``namespace``: namespace of the node (default: none), e.g. ``bolt_1`` to run several;
* ``node_name``: node name (default ``bolt_sim``; the params file is keyed by it);
* ``log_level``: ``debug``, ``info``, ``warn``, ``error`` (default ``info``);
* the main parameters, which override the file: ``preload`` (N, 20.0),
  ``accel_amplitude`` (m/s^2, 750.0), ``frequency`` (Hz, 500.0), ``excitation``
  (``sine`` or ``topic``), ``real_time_factor`` (1.0; 0 = as fast as possible).

Example: ``ros2 launch bolt_vib_ros sim.launch.py preload:=45.0 real_time_factor:=0.0``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

#: Main parameters exposed as launch arguments: name, default, description.
MAIN_PARAMETERS = (
    ('preload', '20.0', 'initial pre-load P in N'),
    ('accel_amplitude', '750.0', 'base acceleration amplitude in m/s^2'),
    ('frequency', '500.0', 'excitation frequency in Hz'),
    ('excitation', 'sine', "'sine' or 'topic' (base_accel)"),
    ('real_time_factor', '1.0', 'simulated s per wall s; 0 = as fast as possible'),
)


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
        *[DeclareLaunchArgument(name, default_value=default, description=text)
          for name, default, text in MAIN_PARAMETERS],
        Node(
            package='bolt_vib_ros',
            executable='sim_node',
            name=LaunchConfiguration('node_name'),
            namespace=LaunchConfiguration('namespace'),
            parameters=[LaunchConfiguration('params_file'),
                        {name: LaunchConfiguration(name) for name, _, _ in MAIN_PARAMETERS}],
            arguments=['--ros-args', '--log-level', LaunchConfiguration('log_level')],
            output='screen',
            emulate_tty=True,
        ),
    ])
