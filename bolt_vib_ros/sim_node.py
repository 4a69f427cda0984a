"""``python -m bolt_vib_ros.sim_node``: kept where users type it; the node is :mod:`.sim.node`."""

import sys

from bolt_vib_ros.sim.node import main

if __name__ == '__main__':
    sys.exit(main())
