"""bolt_dashboard's interface as data: its parameter table, settings and ``--help`` text."""

from bolt_vib_ros.core.parameters import ParameterSpec
from bolt_vib_ros.dashboard.security import check_settings
from bolt_vib_ros.ros.settings import Settings


def _spec(*args, runtime=False, **kwargs):
    return ParameterSpec(*args, runtime=runtime, group='dashboard', **kwargs)


#: The dashboard's parameters (one table: name, default, unit, description, range).
DASHBOARD_PARAMETERS = (
    _spec('namespace', '', '', 'namespace of the bolt\'s topics and node (\'\': none)'),
    _spec('bolt_node', 'bolt_sim', '', 'name of the bolt node without namespace (its services, '
          'parameters and /diagnostics status, named <namespace>/<bolt_node>)'),
    _spec('port', 8080, '', 'TCP port of the web page (0: any free port, logged)', 0, 65535),
    _spec('bind_address', '127.0.0.1', '', 'address the web server listens on; loopback by '
          'default: anyone who reaches the page can pause the bolt and change its parameters'),
    _spec('allowed_hosts', '', '', 'comma list of further Host names the page may be opened '
          'by (name: any port, name:port), beside the bind address, localhost, 127.0.0.1 and '
          '[::1] with the port'),
    _spec('allowed_origins', '', '', 'comma list of further origins (scheme://host[:port]) '
          'whose pages may open the WebSocket, beside the dashboard\'s own'),
    _spec('token', '', '', 'access token required by every request (\'\': none on a loopback '
          'bind_address, else a random one, logged in the URL)'),
    _spec('window', 10.0, 's', 'simulated time shown in the plots', 0.1, 600.0, runtime=True),
    _spec('history', 60.0, 's', 'simulated time of samples kept (the largest window)', 1.0,
          3600.0),
    _spec('update_rate', 5.0, 'Hz', 'page updates per second', 0.5, 30.0, runtime=True),
    _spec('stale_after', 3.0, 's', 'wall time without /diagnostics from the bolt after which '
          'its level shows STALE', 0.5, 60.0, runtime=True),
)
#: Bolt parameters the page can set, with the type of each in the bolt's table.
CONTROLLED = {'preload': float, 'accel_amplitude': float, 'frequency': float,
              'real_time_factor': float, 'excitation': str}


class DashboardSettings(Settings):
    """The dashboard's parameter values; the access lists and the token must parse."""

    specs = DASHBOARD_PARAMETERS

    def check(self):
        check_settings(self.as_dict())


ABOUT = ('The live dashboard of a virtual bolt: one web page (served by this node, nothing',
         'from a CDN) plotting clamp force and bolt twist with min/max decimation, the',
         "bolt's diagnostics and any loosening monitor's verdict, with its controls.")
INTERFACE = (
    'subscribed (relative to namespace; sensor-data QoS):',
    '  clamp_force   geometry_msgs/WrenchStamped: force.z, N',
    '  bolt_twist    sensor_msgs/JointState: position[0], rad',
    "  /diagnostics  diagnostic_msgs/DiagnosticArray: the bolt's status and those of the",
    '                monitors of its clamp_force (hardware_id <namespace>/clamp_force)',
    'calls (of bolt_node): ~/pause (std_srvs/SetBool), ~/reset (std_srvs/Trigger),',
    f'  ~/set_parameters (rcl_interfaces/SetParameters: {", ".join(CONTROLLED)})')
