"""``python -m bolt_vib_ros.dashboard``: the dashboard node and its web page."""

import sys

if __name__ == '__main__':
    from bolt_vib_ros.dashboard.node import main
    sys.exit(main())
