"""``python -m bolt_vib_ros.bench [COMMAND] ...``: the benchmarks (see the package)."""

import sys

from bolt_vib_ros.bench import main

if __name__ == '__main__':
    sys.exit(main())
