"""sim_node's parameters as data: its own rows (pacing, publishing, input) and settings.
The table is the core's model, integration and excitation rows, then these. No rclpy, so
other packages (studies, launch files) may read it."""

import functools

from bolt_vib_ros.core.parameters import (MODEL_PARAMETER_NAMES, PARAMETER_TABLE, BoltParameters,
                                          ParameterSpec)
from bolt_vib_ros.core.excitation import profile_from_settings
from bolt_vib_ros.ros.settings import Settings

#: The node's own rows (group 'node').
_spec = functools.partial(ParameterSpec, group='node')
NODE_ROWS = (
    _spec('real_time_factor', 1.0, '', 'simulated seconds per wall second; 0 means as fast '
          'as possible', 0.0, 1000.0),
    _spec('publish_rate', 1000.0, 'Hz', 'rate (in simulated time) of clamp_force, bolt_twist '
          'and contact_forces samples, decimated from the integration steps', 1.0, 100000.0),
    _spec('diagnostics_rate', 1.0, 'Hz', 'rate (wall time) of /diagnostics', 0.1, 100.0),
    _spec('release_period', 0.0025, 's', 'shortest wall time between two publishing '
          'wake-ups of the release thread (each sample leaves at its own time, those that '
          'came due since the last wake-up together): shorter gives best-effort subscribers '
          'smaller gaps for more CPU (docs/node.md, Pacing)', 0.0005, 0.01),
    _spec('publish_clock', True, '', 'publish rosgraph_msgs/Clock on /clock in simulated time'),
    _spec('clock_rate', 100.0, 'Hz', 'rate (simulated time) of /clock messages', 1.0, 10000.0),
    _spec('frame_id', 'bolt', '', 'header.frame_id of every published message'),
    _spec('input_type', 'accel_stamped', '', "message type on base_accel: 'accel_stamped' "
          "(geometry_msgs/AccelStamped) or 'imu' (sensor_msgs/Imu)",
          choices=('accel_stamped', 'imu'), runtime=False),
    _spec('input_axis', 'z', '', 'axis of the input acceleration along the bolt',
          choices=('x', 'y', 'z')),
    _spec('input_timeout', 0.5, 's', 'input silence after which the base is held still and '
          'diagnostics warn', 0.001, 3600.0),
    _spec('input_highpass', 5.0, 'Hz', 'corner frequency of the drift-free double integrator '
          'that turns base_accel into base velocity and displacement', 0.01, 1000.0),
    _spec('status_period', 5.0, 's', 'period (wall time) of the status log line; 0 disables',
          0.0, 3600.0),
)
#: Every parameter of the node, in table order: the core's model and run rows, then its own.
NODE_SPECS = PARAMETER_TABLE + NODE_ROWS
#: Rows by name.
SPECS = {spec.name: spec for spec in NODE_SPECS}
#: Reason given when ``use_sim_time`` is set to true.
SIM_TIME_REASON = (
    'use_sim_time is not supported: sim_node is paced by the wall clock and is itself the '
    'source of simulated time (/clock, publish_clock); with use_sim_time its timers would '
    'wait for a /clock that only its own timer publishes')
GUARDS = {'use_sim_time': lambda value: SIM_TIME_REASON if value is True else None}


class SimSettings(Settings):
    """sim_node's parameter values; a set is valid when its model is consistent and its
    step ``dt`` stable (:meth:`~bolt_vib_ros.core.parameters.BoltParameters.check_dt`)."""

    specs = NODE_SPECS

    def model(self):
        """The :class:`BoltParameters` of these settings."""
        return BoltParameters(**{n: getattr(self, n) for n in MODEL_PARAMETER_NAMES})

    def check(self):
        self.model().check_dt(self.dt)
        self.profile()

    def profile(self):
        """The excitation profile of these settings (``None``: sine, analytic, or topic),
        checked at ``excitation_rate`` (ExcitationError naming the parameter)."""
        if self.excitation in ('sine', 'topic'):
            return None
        return profile_from_settings(self.as_dict())
