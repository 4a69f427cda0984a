"""Entry point of the dashboard: the node in the main thread, the web server beside it.

Run through :func:`bolt_vib_ros.ros.process.run`, as sim_node and the monitor are: its
signal handling only sets a flag, so the executor loop ends, :meth:`DashboardNode.destroy_node`
closes the sockets and the server thread, and the context is shut down in order.
"""

import sys

from bolt_vib_ros.core.parameters import ParameterError
from bolt_vib_ros.dashboard.node import BRIDGE, CONTROLLED, NODE_NAME, DashboardNode
from bolt_vib_ros.ros import process


def serving_node(context=None, **kwargs):
    """A :class:`DashboardNode` with its web server started.

    :raises ParameterError: when ``bind_address``:``port`` cannot be listened on (the node
        is destroyed first), so that :func:`process.run` exits 2 with the reason.
    """
    node = DashboardNode(context=context, **kwargs)
    try:
        node.serve()
    except OSError as exc:
        node.destroy_node()
        raise ParameterError(f'port / bind_address: {exc}') from exc
    return node


def usage():
    """The ``--help`` text: how to run, the parameters (table), topics, services, docs."""
    return process.usage('dashboard', 'bolt_vib_ros.dashboard', [
        'The live dashboard of a virtual bolt: one web page (served by this node, nothing',
        'from a CDN) plotting clamp force and bolt twist with min/max decimation, the',
        "bolt's diagnostics and any loosening monitor's verdict, with its controls."], [
        'subscribed (relative to namespace; sensor-data QoS):',
        '  clamp_force   geometry_msgs/WrenchStamped: force.z, N',
        '  bolt_twist    sensor_msgs/JointState: position[0], rad',
        '  /diagnostics  diagnostic_msgs/DiagnosticArray: the bolt and bolt_monitor statuses',
        'calls (of bolt_node): ~/pause (std_srvs/SetBool), ~/reset (std_srvs/Trigger),',
        f'  ~/set_parameters (rcl_interfaces/SetParameters: {", ".join(CONTROLLED)})'], BRIDGE,
        'docs/dashboard.md of bolt_vib_ros (page, element ids, parameters, load figures).')


def main(args=None, node_factory=serving_node):
    """Entry point of ``dashboard`` (see :func:`bolt_vib_ros.ros.process.run`): Ctrl-C and
    SIGTERM exit 0, also repeated; invalid parameters or a busy port exit 2; ``--help``."""
    return process.run(node_factory, args, NODE_NAME, usage)


if __name__ == '__main__':
    sys.exit(main())
