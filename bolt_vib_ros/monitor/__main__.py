"""``python -m bolt_vib_ros.monitor``: the monitor node."""

import sys

from bolt_vib_ros.monitor.node import main

sys.exit(main())
