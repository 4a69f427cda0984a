"""Entry point of the dashboard: the node in the main thread, the web server beside it."""

import sys

import rclpy
from rclpy.exceptions import (InvalidParameterTypeException,
                              InvalidParameterValueException)
from rclpy.executors import ExternalShutdownException

from bolt_vib_ros.core.parameters import ParameterError

from bolt_vib_ros.dashboard.node import NODE_NAME, DashboardNode
from bolt_vib_ros.dashboard.server import DashboardServer


def main(args=None):
    """Run ``bolt_dashboard`` until Ctrl-C or SIGTERM (exit 0; 2 on bad parameters)."""
    rclpy.init(args=args)
    log = rclpy.logging.get_logger(NODE_NAME)
    node = server = None
    code = 0
    try:
        node = DashboardNode()
        s = node.settings
        server = DashboardServer(node, s['bind_address'], s['port'])
        server.start()
        where = f"namespace '{s['namespace']}'" if s['namespace'] else 'no namespace'
        log.info(f'dashboard of {node.bolt} ({where}) at {server.url}'
                 + ('' if s['bind_address'] in ('127.0.0.1', 'localhost', '::1') else
                    f" (listening on {s['bind_address']}: anyone who reaches it can "
                    'control the bolt)'))
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, InvalidParameterTypeException,
            InvalidParameterValueException) as exc:
        log.fatal(f'invalid parameters: {exc}')
        code = 2
    except OSError as exc:
        log.fatal(str(exc))
        code = 2
    except Exception:
        # SIGINT / SIGTERM shut the context down from rclpy's signal handler beside the
        # Python thread (see sim_node.main): an rclpy call in flight then fails with
        # RCLError. That is the shutdown; anything raised while the context is valid is not.
        if rclpy.ok():
            raise
    finally:
        if server is not None:
            server.stop()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
