"""``python -m bolt_vib_ros.monitor``: the monitor node."""

import sys

from bolt_vib_ros.monitor.node import main

if __name__ == '__main__':
    sys.exit(main())
