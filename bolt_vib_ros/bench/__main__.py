"""``python -m bolt_vib_ros.bench``: the benchmarks."""

import sys

from bolt_vib_ros.bench.kernel import main

sys.exit(main())
